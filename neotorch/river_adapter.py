"""The novelty detector as a River anomaly detector: ``learn_one`` / ``score_one`` on dict readings.

Needs River (the ``river`` extra: ``pip install neotaxis[river]``); importing this module imports it.

:class:`RiverNoveltyDetector` keeps one single-channel :class:`~neotorch.NoveltyDetector` per feature, made when
the feature first comes, so that readings may gain, lose or reorder features from one call to the next, as River's
conventions ask. ``score_one(x)`` is the largest of the scores of the features in ``x`` (a feature not learnt yet
scores 0, as every feature does during its warm-up); it changes nothing. ``learn_one(x)`` scores and learns each
feature's reading. Readings are one step each (River passes no time); a feature's detector sees only the readings
that hold it.

Example::

    >>> import math
    >>> model = RiverNoveltyDetector(warmup=50, seed=0)
    >>> for k in range(300):
    ...     model.learn_one({"temperature": math.sin(k / 5), "load": math.cos(k / 7)})
    >>> model.score_one({"temperature": math.sin(300 / 5), "load": math.cos(300 / 7)}) < 0.5
    True
    >>> model.score_one({"temperature": 6.0, "load": math.cos(300 / 7)}) > 0.7
    True
"""

from __future__ import annotations

from typing import Any

import torch
from river import base

from neotorch.novelty_detector import DetectorConfig, NoveltyDetector

__all__ = ["RiverNoveltyDetector"]

_DEFAULTS = DetectorConfig()


class RiverNoveltyDetector(base.AnomalyDetector):
    """Habituation-based novelty detection for River: one :class:`~neotorch.NoveltyDetector` per feature.

    Parameters
    ----------
    network, units, lr, lag, delay, tau, recovery_tau, alpha, forgetting, habituation_weight, contrast, scaler,
    warmup, low, high, margin, init
        The :class:`~neotorch.DetectorConfig` settings of every feature's detector (the same defaults).
    seed
        Seeds the prototypes' initial draws (``init="random"``); every feature's detector gets the same seed.
        ``None``: torch's global generator.
    """

    def __init__(
        self,
        network: str = _DEFAULTS.network,
        units: int = _DEFAULTS.units,
        lr: float | None = _DEFAULTS.lr,
        lag: int = _DEFAULTS.lag,
        delay: int = _DEFAULTS.delay,
        tau: float = _DEFAULTS.tau,
        recovery_tau: float = _DEFAULTS.recovery_tau,
        alpha: float = _DEFAULTS.alpha,
        forgetting: bool = _DEFAULTS.forgetting,
        habituation_weight: float = _DEFAULTS.habituation_weight,
        contrast: float = _DEFAULTS.contrast,
        scaler: str = _DEFAULTS.scaler,
        warmup: int = _DEFAULTS.warmup,
        low: float | None = _DEFAULTS.low,
        high: float | None = _DEFAULTS.high,
        margin: float = _DEFAULTS.margin,
        init: str = _DEFAULTS.init,
        seed: int | None = None,
    ) -> None:
        self.network = network
        self.units = units
        self.lr = lr
        self.lag = lag
        self.delay = delay
        self.tau = tau
        self.recovery_tau = recovery_tau
        self.alpha = alpha
        self.forgetting = forgetting
        self.habituation_weight = habituation_weight
        self.contrast = contrast
        self.scaler = scaler
        self.warmup = warmup
        self.low = low
        self.high = high
        self.margin = margin
        self.init = init
        self.seed = seed
        # checked now, so that a bad setting fails here and not at the first reading
        self.config = DetectorConfig(network=network, units=units, lr=lr, lag=lag, delay=delay, tau=tau,
                                     recovery_tau=recovery_tau, alpha=alpha, forgetting=forgetting,
                                     habituation_weight=habituation_weight, contrast=contrast, scaler=scaler,
                                     warmup=warmup, low=low, high=high, margin=margin, init=init)  # fmt: skip
        self.detectors: dict[Any, NoveltyDetector] = {}

    def _detector(self, feature: Any) -> NoveltyDetector:
        if feature not in self.detectors:
            generator = None if self.seed is None else torch.Generator().manual_seed(self.seed)
            self.detectors[feature] = NoveltyDetector(config=self.config, generator=generator, dtype=torch.float64)
        return self.detectors[feature]

    def learn_one(self, x: dict[Any, Any]) -> None:
        """Learn one reading of each feature in ``x``."""
        for feature, value in x.items():
            self._detector(feature).update(float(value))

    def score_one(self, x: dict[Any, Any]) -> float:
        """The largest novelty score, in ``[0, 1]``, of the features in ``x``; no side effects."""
        scores = [float(self.detectors[f].score(float(v))) for f, v in x.items() if f in self.detectors]
        return max(scores, default=0.0)

    @classmethod
    def _unit_test_params(cls) -> Any:
        yield {"warmup": 32, "seed": 0}
