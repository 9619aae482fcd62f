r"""Novelty detection on any stream: raw readings in, one graded novelty score per reading out.

:class:`NoveltyDetector` composes the library's modules, in this order, for ``series`` streams of ``channels``
readings each:

1. :class:`~neotorch.stream_scaler.StreamScaler`: each channel's raw readings into ``[0, 1]`` (a running range
   with a warm-up, a robust quantile estimate, or a given range);
2. :class:`~neotorch.LagVector`: the delay embedding, ``[z(t), z(t - delay), ..., z(t - (lag - 1) delay)]`` per
   channel (for a recorded series one ``unfold`` of the whole series);
3. :class:`~neotorch.NoveltyFilter`: a clustering network whose winner signals through a habituable synapse, one
   filter per channel (``joint=False``, batched) or one per series over all channels' lag vectors together
   (``joint=True``);
4. the score below, and for independent channels the largest channel score of each series.

The score
---------

Two things make an input novel: no prototype lies near it (nothing *covers* it), or the prototype that wins it has
rarely won lately (its synapse has not habituated). The input is the delay line: the newest reading in the context
of the ones before it. The prototype nearest to the whole input is what the detector knows of that context, and
its newest component is what it expects now; with ``e`` the squared error of the newest reading against it (in
scaled units, before the step learns; for a joint filter, the mean over the channels), ``\bar e`` the running mean
of ``e`` over the last ``recovery_tau`` readings, ``y`` the winner's efficacy before the step and
``y_\infty = y_0 - 1/\alpha`` the level a synapse that keeps winning falls to:

.. math::

    m = \frac{e}{e + c^2 \bar e}, \qquad h = \frac{y - y_\infty}{y_0 - y_\infty}, \qquad
    \mathrm{score} = 1 - (1 - \lambda h)(1 - m).

``m`` (the *mismatch*) is 0 for an input on a prototype, 1/2 for one ``c`` times (``contrast``) farther than
inputs usually are, and tends to 1 for inputs nothing covers; it is scale-free, as it compares the input with the
stream's own usual distance. ``h`` (the *habituation*) is 1 for a winner that has never fired (or has fully
recovered) and 0 for one that keeps winning. The score is monotone in both, in ``[0, 1]``: a familiar input on a
habituated prototype scores 0, a never-fired winner that covers its input well scores ``lambda``
(``habituation_weight``, 1/2), and an input that nothing covers scores near 1 whatever the winner's habituation.
So the never-fired winners no longer make a block of equal scores at the top: how far the input lies from them
grades it.

The first ``warmup`` readings score 0: the range, the prototypes and the usual distance are still being learnt
from them (as River's detectors score 0 during their grace period).

Time
----

Without timestamps every reading is one step. With timestamps ``t`` (any unit, non-decreasing), a reading that
comes ``dt`` after the one before is a step of ``dt / time_unit`` steps: the synapses first recover, with no
stimulus, for the ``dt / time_unit - 1`` steps in which nothing was read (the novelty filter's ``idle`` time, see
:meth:`~neotorch.NoveltyFilter.forward`: a gap lets every synapse recover by exactly as much as that time allows,
and a reading after a long gap is more novel), then the reading stimulates its winner for one step. ``time_unit`` is the sampling interval (``None``: each series' first interval between two
readings). ``tau`` and ``recovery_tau`` stay counted in steps of ``time_unit``.

Choosing ``tau`` and ``recovery_tau`` for a series' time scale
-------------------------------------------------------------

``tau`` (in steps) sets how fast a repeated input stops being novel: a winner falls below half its range in about
``0.7 * tau`` consecutive wins. ``recovery_tau`` sets how long the detector remembers: a prototype that has not won
for ``recovery_tau`` steps has recovered about two thirds of the way to novel. Make it several times longer than
the slowest regular cycle of the series (a day of 5-minute readings is 288 steps), so that a pattern that comes
back every cycle stays familiar; it is also the horizon of the usual distance ``\bar e``.

Example (a sine with one spike: the spike scores near 1, the familiar cycle far lower)::

    >>> import math
    >>> detector = NoveltyDetector(generator=torch.Generator().manual_seed(0))
    >>> readings = [math.sin(2 * math.pi * k / 50) for k in range(600)]
    >>> readings[500] = 4.0
    >>> scores = detector.score_series(readings)
    >>> round(float(scores[500]), 2), round(float(scores[400:500].max()), 2)
    (0.88, 0.27)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np
import numpy.typing as npt
import torch
from torch import Tensor, nn

from neotorch._fixed import Fixed
from neotorch._grad_mode import without_grad
from neotorch._validation import check_count, check_non_negative, check_positive
from neotorch.clusterer import Clusterer, squared_distances
from neotorch.grow_when_required import GrowWhenRequired
from neotorch.habituation import Habituation
from neotorch.lag_vector import LagVector
from neotorch.neural_gas import NeuralGas
from neotorch.novelty_filter import NoveltyFilter
from neotorch.online_kmeans import OnlineKMeans
from neotorch.ring_som import RingSOM
from neotorch.stream_scaler import METHODS, StreamScaler

__all__ = ["DETECTOR_NETWORKS", "DetectorConfig", "NoveltyDetector"]

#: the clustering networks a detector can use: name -> ``build(units, dim, filters, lr, generator, device, dtype)``
DETECTOR_NETWORKS: dict[str, Callable[..., Clusterer]] = {
    "kmeans": lambda units, dim, lr, **common: OnlineKMeans(units, dim, **({} if lr is None else {"lr": lr}), **common),
    "gas": lambda units, dim, lr, **common: NeuralGas(units, dim, **({} if lr is None else {"lr": lr}), **common),
    "som": lambda units, dim, lr, **common: RingSOM(units, dim, **({} if lr is None else {"lr": lr}), **common),
    "gwr": lambda units, dim, lr, **common: GrowWhenRequired(
        units, dim, activity_threshold=gwr_activity_threshold(dim),
        **({} if lr is None else {"lr_winner": lr}), **common
    ),
}

#: GWR inserts a node for an input farther than this from its best node, root mean square per component, in
#: units of the scaled range (see :func:`gwr_activity_threshold`)
GWR_INSERTION_DISTANCE = 0.1


def gwr_activity_threshold(dim: int) -> float:
    """GWR's activity threshold for inputs of ``dim`` components scaled to ``[0, 1]``: ``exp(-0.1 * sqrt(dim))``.

    GWR inserts a node where the best node's activity ``exp(-||x - w||)`` falls below its threshold, an absolute
    distance. The detector sets it relative to the data's own scale: the scaler maps the series' range to
    ``[0, 1]``, and the threshold is :data:`GWR_INSERTION_DISTANCE` (a tenth of that range) per component, root mean
    square, so that the same rule holds for any lag length and any number of joint channels.

    >>> round(gwr_activity_threshold(6), 4), round(gwr_activity_threshold(24), 4)
    (0.7827, 0.6126)
    """
    return math.exp(-GWR_INSERTION_DISTANCE * math.sqrt(dim))

#: the ways a detector's prototypes can start
INITS = ("data", "random")

#: the smallest usual squared distance ``\bar e`` the score divides by (a thousandth of the range, squared)
MIN_REFERENCE = 1e-6

#: readings of a series, as the detector accepts them
Readings = Tensor | npt.ArrayLike | float


@dataclass(frozen=True)
class DetectorConfig:
    """The settings of a :class:`NoveltyDetector`; every one has a default chosen by a rule, not by a data set.

    Args:
        network: the clustering network, a name in :data:`DETECTOR_NETWORKS`: ``"gwr"`` (Grow When Required,
            the default: it starts from the first readings and adds a node where an input lies farther than a
            tenth of the range from every node, see :func:`gwr_activity_threshold`), ``"kmeans"`` (online
            K-means), ``"gas"`` (Neural Gas) or ``"som"`` (the ring SOM).
        units: prototypes per filter (a growing network's capacity). More units cover a series' rarer normal
            shapes (the edges of a duty cycle) finely; on the detection benchmark the score rises up to about 50
            units and levels off beyond, while the cost per step hardly grows at these sizes.
        lr: the network's learning rate; ``None`` takes the network's own default.
        joint: one filter over all channels' lag vectors together (it learns how the channels move together, so
            a channel that breaks step with the others is novel) instead of one filter per channel.
        lag: readings per channel in the delay embedding (the paper's robot: 6).
        delay: readings between two taps of the delay line (1: consecutive readings). The embedding spans
            ``(lag - 1) * delay`` readings; a slowly sampled cycle is seen better with a span of a tenth of its
            period or more.
        tau: the habituation time constant, in steps (see the module docstring for choosing it).
        recovery_tau: the recovery time constant, in steps, and the horizon of the usual distance.
        alpha: Stanley's alpha; a synapse that keeps winning falls to ``1 - 1/alpha``.
        forgetting: whether synapses that do not fire recover (off: once familiar, always familiar).
        habituation_weight: ``lambda`` in ``[0, 1]``, the score of a never-fired winner that covers its input
            exactly; 0 scores the mismatch alone.
        contrast: ``c`` (> 0), how many times the usual distance makes the mismatch 1/2.
        scaler: ``"range"`` (running range over the warm-up, then fixed), ``"quantile"`` (then robust running
            quantiles) or ``"fixed"`` (``low`` and ``high`` given); see :class:`~neotorch.stream_scaler.StreamScaler`.
        warmup: readings over which the range is learned and, with ``init="data"``, the prototypes are placed.
        low, high: the given range of every channel's readings (``scaler="fixed"``, required there).
        margin: how far outside ``[0, 1]`` a scaled reading is clipped.
        init: ``"data"``: the prototypes start on the readings (all on the first, then prototype ``k`` moves to
            the input of step ``k * max(warmup, units) // units`` after that step, afresh), so nothing depends on a
            random draw; ``"random"``:
            uniform draws in ``[0, 1)`` from the generator. (A growing network starts from its first readings
            either way.)
        time_unit: the sampling interval, in the timestamps' unit; ``None``: each series' first interval.
        resolution, vigilance: the novelty filter's twins and vigilance rules (>= 0, in scaled units per
            component, 0: off; see :class:`~neotorch.NoveltyFilter`). Off by default: the graded score already
            separates an input a never-fired winner covers well (``lambda``) from one nothing covers (near 1).
    """

    network: str = "gwr"
    units: int = 48
    lr: float | None = None
    joint: bool = False
    lag: int = 6
    delay: int = 1
    tau: float = 10.0
    recovery_tau: float = 1000.0
    alpha: float = 1.05
    forgetting: bool = True
    habituation_weight: float = 0.5
    contrast: float = 3.0
    scaler: str = "range"
    warmup: int = 256
    low: float | None = None
    high: float | None = None
    margin: float = 0.5
    init: str = "data"
    time_unit: float | None = None
    resolution: float = 0.0
    vigilance: float = 0.0

    def __post_init__(self) -> None:
        if self.network not in DETECTOR_NETWORKS:
            raise ValueError(f"network: expected one of {', '.join(DETECTOR_NETWORKS)}, got {self.network!r}")
        for name in ("units", "lag", "delay", "warmup"):
            check_count(name, getattr(self, name))
        for name in ("tau", "recovery_tau", "alpha", "contrast"):
            check_positive(name, getattr(self, name))
        for name in ("margin", "resolution", "vigilance"):
            check_non_negative(name, getattr(self, name))
        if not 0.0 <= self.habituation_weight <= 1.0:
            raise ValueError(f"habituation_weight: expected a number in [0, 1], got {self.habituation_weight!r}")
        if self.lr is not None and not 0 < self.lr <= 1:
            raise ValueError(f"lr: expected a rate in (0, 1] or None, got {self.lr!r}")
        if self.scaler not in METHODS:
            raise ValueError(f"scaler: expected one of {METHODS}, got {self.scaler!r}")
        given = (self.low is not None, self.high is not None)
        if (self.scaler == "fixed") != all(given) or any(given) != all(given):
            raise ValueError(
                f"low and high: expected both with scaler='fixed' and neither otherwise, got low={self.low!r}, "
                f"high={self.high!r} with scaler={self.scaler!r}"
            )
        if self.init not in INITS:
            raise ValueError(f"init: expected one of {INITS}, got {self.init!r}")
        if self.time_unit is not None:
            check_positive("time_unit", self.time_unit)

    def to_dict(self) -> dict[str, Any]:
        """The settings as plain data."""
        return asdict(self)


class NoveltyDetector(nn.Module):
    r"""A novelty detector for ``series`` streams of ``channels`` readings (see the module docstring).

    Args:
        channels: readings per step of one series.
        series: independent series scored side by side (each with its own filters, range and clock).
        config: a :class:`DetectorConfig` (``None``: the defaults), updated by ``settings``.
        generator: draws the initial prototypes with ``init="random"`` (``None``: the global generator).
        device, dtype: where and in what precision the modules keep their state.
        settings: any fields of :class:`DetectorConfig` (``network="gas"``), applied on top of ``config``.

    Online, one step at a time:

    * :meth:`update` ``(x, t=None) -> score``: score the reading, then learn from it (in training mode).
    * :meth:`score` ``(x, t=None) -> score``: what :meth:`update` would return now, with no side effects.

    ``x`` is a float or a ``(channels,)`` reading of the one series (``series=1``; the score is 0-d), or
    ``(series, channels)`` (the scores are ``(series,)``); tensors of any dtype, NumPy arrays, lists and floats
    are accepted and converted. ``t``: the reading's time (a number, or one per series).

    Recorded: :meth:`score_series` ``(values, times=None)`` takes ``(T,)`` or ``(T, channels)`` for one series,
    ``(series, T, channels)`` for all, and returns ``(T,)`` or ``(series, T)``: the same scores, bit for bit, and
    the same final state as ``T`` calls of :meth:`update`, with the scaling and the delay embedding done on the
    whole series at once.

    In eval mode nothing learns or moves: :meth:`update` is :meth:`score`, and :meth:`score_series` scores each
    reading of the series (with the series' own delay embedding) against the frozen state.

    State besides the buffers, saved in the ``state_dict`` as extra state: the number of readings learned, the
    last reading's time of each series (kept as Python floats: timestamps need float64's precision whatever the
    modules' dtype) and time unit.

    Buffers:
        - ``reference`` ``(filters,)``: the running mean ``\bar e`` of the newest reading's squared error.
        - the scaler's, the delay line's and the filter's (see those modules).
    """

    reference: Tensor
    _taps: Tensor
    _newest: Tensor
    #: settings, fixed at construction (the modules' shapes and constants are derived from them)
    channels = Fixed[int]()
    series = Fixed[int]()
    filters = Fixed[int]()
    dim = Fixed[int]()
    config = Fixed[DetectorConfig]()

    def __init__(
        self,
        channels: int = 1,
        *,
        series: int = 1,
        config: DetectorConfig | None = None,
        generator: torch.Generator | None = None,
        device: torch.device | str | None = None,
        dtype: torch.dtype | None = None,
        **settings: Any,
    ) -> None:
        super().__init__()
        self.channels = check_count("channels", channels)
        self.series = check_count("series", series)
        known = {field.name for field in fields(DetectorConfig)}
        unknown = sorted(set(settings) - known)
        if unknown:
            raise ValueError(f"unknown setting {unknown[0]!r}; valid settings: {', '.join(sorted(known))}")
        config = replace(config or DetectorConfig(), **settings)
        self.config = config
        readings = series * channels
        self.filters = series if config.joint else readings
        self.dim = config.lag * (channels if config.joint else 1)
        span = (config.lag - 1) * config.delay + 1
        value_range = None if config.low is None or config.high is None else (config.low, config.high)
        self.scaler = StreamScaler(readings, method=config.scaler, warmup=config.warmup, value_range=value_range,
                                   margin=config.margin, horizon=config.recovery_tau, device=device, dtype=dtype)  # fmt: skip
        self.lag = LagVector(span, readings, device=device, dtype=dtype)
        clusterer = DETECTOR_NETWORKS[config.network](
            config.units, self.dim, config.lr, filters=self.filters, generator=generator, device=device, dtype=dtype
        )
        synapses = Habituation(config.units, tau=config.tau, alpha=config.alpha, recovery_tau=config.recovery_tau,
                               forgetting=config.forgetting, filters=self.filters, device=device, dtype=dtype)  # fmt: skip
        self.filter = NoveltyFilter(clusterer, synapses, resolution=config.resolution, vigilance=config.vigilance)
        self.register_buffer("reference", torch.zeros(self.filters, device=device, dtype=dtype))
        taps = torch.arange(0, span, config.delay, device=device)
        self.register_buffer("_taps", taps, persistent=False)
        # where each channel's newest reading sits in the filter's input (channel-major, newest first)
        newest = torch.arange(0, self.dim, config.lag, device=device)
        self.register_buffer("_newest", newest, persistent=False)
        # steps at which a prototype is placed on the current reading (init="data", networks of fixed size)
        slots = max(config.warmup, config.units)
        placing = config.init == "data" and not clusterer.grows
        self._placements = {k * slots // config.units: k for k in range(config.units)} if placing else {}
        self._resting = synapses.resting_level(1.0)
        self.steps = 0
        self.last_time: list[float] | None = None
        self.time_unit: list[float | None] | None = None

    # ------------------------------------------------------------------------------------------ public API

    def forward(self, x: Readings, t: float | Sequence[float] | Tensor | None = None) -> Tensor:
        """:meth:`update`."""
        return self.update(x, t)

    @without_grad
    def update(self, x: Readings, t: float | Sequence[float] | Tensor | None = None) -> Tensor:
        """Score one reading (per series), then learn from it in training mode; see the class docstring."""
        readings, single = self._readings(x)
        stamps = self._times(t, 1)
        if not self.training:
            return self._finish(self._peek(readings, stamps), single)
        gap = self._advance_clock(stamps)
        z = self.scaler(readings, validate=False)
        window = self.lag(z, validate=False)
        taps = window if self.config.delay == 1 else window.index_select(1, self._taps)
        return self._finish(self._learn(taps, gap), single)

    @without_grad
    def score(self, x: Readings, t: float | Sequence[float] | Tensor | None = None) -> Tensor:
        """What :meth:`update` would return for ``x`` (at ``t``) now, with no side effects."""
        readings, single = self._readings(x)
        return self._finish(self._peek(readings, self._times(t, 1)), single)

    @without_grad
    def score_series(
        self, values: Readings, times: npt.ArrayLike | Tensor | None = None, *, per_channel: bool = False
    ) -> Tensor:
        """Score a recorded stream; see the class docstring. ``per_channel=True`` returns each channel's scores,
        ``(T, channels)`` or ``(series, T, channels)`` (independent channels only)."""
        if per_channel and self.config.joint:
            raise ValueError("per_channel: a joint filter scores all channels together; expected joint=False")
        xs, single = self._series(values)
        steps = len(xs)
        stamps = None if times is None else self._times(times, steps)
        z = self.scaler.series(xs, validate=False) if steps else xs
        history = self._history(z)
        windows = torch.cat((history, z)).unfold(0, self.lag.length, 1).flip(-1).index_select(-1, self._taps)
        windows = windows.contiguous()  # (T, readings, lag)
        scores = []
        if self.training:
            gaps = [None] * steps if stamps is None else [self._advance_clock(stamps[i : i + 1]) for i in range(steps)]
            for taps, gap in zip(windows, gaps, strict=True):
                scores.append(self._learn(taps, gap))
            if steps:
                self.lag.window.copy_(torch.cat((history, z))[-self.lag.length :].flip(0).t())
                self.lag.primed = True
        else:
            scores = [self._grade(taps, None) for taps in windows]
        out = torch.stack(scores) if scores else z.new_empty(0, self.filters)  # (T, filters)
        return self._finish_series(out, single, per_channel)

    @without_grad
    def reset_state(self) -> None:
        """Forget the stream (range, delay line, habituation, fired units, usual distance, clock); prototypes stay."""
        self.scaler.reset_state()
        self.lag.reset_state()
        self.filter.reset_state()
        self.reference.zero_()
        self.steps = 0
        self.last_time = None
        self.time_unit = None

    def get_extra_state(self) -> dict[str, Any]:
        """The state besides the buffers: readings learned, each series' last time and time unit."""
        return {"steps": self.steps, "last_time": self.last_time, "time_unit": self.time_unit}

    def set_extra_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_extra_state` saved."""
        self.steps = int(state["steps"])
        self.last_time = None if state["last_time"] is None else [float(v) for v in state["last_time"]]
        units = state["time_unit"]
        self.time_unit = None if units is None else [None if u is None else float(u) for u in units]

    def extra_repr(self) -> str:
        c = self.config
        return (
            f"channels={self.channels}, series={self.series}, filters={self.filters}, network={c.network!r}, "
            f"units={c.units}, joint={c.joint}, lag={c.lag}, delay={c.delay}, tau={c.tau}, "
            f"recovery_tau={c.recovery_tau}, init={c.init!r}, scaler={c.scaler!r}"
        )

    # ---------------------------------------------------------------------------------------- the step

    def _learn(self, taps: Tensor, gap: Tensor | None) -> Tensor:
        """One training step from the delay line's taps ``(readings, lag)``: the scores ``(filters,)``."""
        x = taps.reshape(self.filters, self.dim)
        nf = self.filter
        if self.steps == 0 and self._placements:  # init="data": every prototype starts on the first input
            nf.clusterer.weight.copy_(x.unsqueeze(1).expand_as(nf.clusterer.weight))
        e = self._distance(x)
        # the time in which nothing was read is idle time: every synapse recovers, with no stimulus, first
        result = nf(x, idle=gap, validate=False)
        score = self._combine(result.novelty, self._mismatch(e))
        if self.steps < self.config.warmup:
            score.zero_()  # still learning what is usual: the warm-up's readings score 0
        self._learn_reference(e)
        self._place(x)
        self.steps += 1
        return score

    def _grade(self, taps: Tensor, gap: Tensor | None) -> Tensor:
        """What :meth:`_learn` would score for ``taps`` after ``gap``, with no side effects."""
        x = taps.reshape(self.filters, self.dim)
        novelty = self.filter.score(x, idle=gap, validate=False).novelty
        score = self._combine(novelty, self._mismatch(self._distance(x)))
        return score.zero_() if self.steps < self.config.warmup else score

    def _peek(self, readings: Tensor, stamps: Tensor | None) -> Tensor:
        """The scores ``(filters,)`` :meth:`update` would give ``readings`` at ``stamps``, with no side effects."""
        z = self.scaler.transform(readings, validate=False)
        lag = self.lag
        window = torch.cat((z.unsqueeze(1), lag.window[:, :-1]), 1) if lag.primed else z.unsqueeze(1).repeat(1, lag.length)
        gap = self._gap(stamps, commit=False) if self.training else None
        return self._grade(window.index_select(1, self._taps), gap)

    def _distance(self, x: Tensor) -> Tensor:
        """``e`` ``(filters,)``: the squared error of the newest reading (the mean over channels of a joint filter)
        against the prototype nearest to the whole input ``x``; ``inf`` where no prototype is active."""
        clusterer = self.filter.clusterer
        diff, d2 = squared_distances(x, clusterer.weight)
        if clusterer.grows:
            d2 = torch.where(clusterer.active, d2, math.inf)
        nearest = d2.argmin(1, keepdim=True)
        if self.config.joint:
            newest = diff.index_select(2, self._newest)
            e = newest.gather(1, nearest.unsqueeze(2).expand(-1, 1, len(self._newest))).squeeze(1).square_().mean(1)
        else:  # one channel per filter: its newest reading is the first component
            e = diff.select(2, 0).gather(1, nearest).squeeze(1).square_()
        if self._empty_possible():
            e = torch.where(torch.isinf(d2.amin(1)), math.inf, e)
        return e

    def _empty_possible(self) -> bool:
        """Whether a filter may have no active prototype: a growing network before its first reading (it keeps
        two nodes or more once it has them)."""
        return self.steps == 0 and self.filter.clusterer.grows

    def _mismatch(self, e: Tensor) -> Tensor:
        """``m = e / (e + c^2 ebar)`` for distances ``e`` ``(filters,)``; 1 where no prototype is active yet."""
        usual = self.reference.clamp_min(MIN_REFERENCE).mul_(self.config.contrast**2)
        m = e / usual.add_(e)
        if self._empty_possible():
            m = torch.where(torch.isinf(e), 1.0, m)
        return m

    def _combine(self, novelty: Tensor, mismatch: Tensor) -> Tensor:
        """``1 - (1 - lambda h)(1 - m) = m + lambda h (1 - m)``, with ``h`` the efficacy's place between the
        resting level and ``y0``."""
        y0 = self.filter.habituation.y0
        h = novelty.sub(self._resting).div_(y0 - self._resting).clamp_(0.0, 1.0)
        return torch.addcmul(mismatch, h, 1.0 - mismatch, value=self.config.habituation_weight)

    def _learn_reference(self, e: Tensor) -> None:
        """``ebar``: the mean of ``e`` over the readings so far, then a running mean over ``recovery_tau``."""
        if self._empty_possible():
            e = torch.where(torch.isinf(e), self.reference, e)
        self.reference.lerp_(e, 1.0 / min(self.steps + 1, self.config.recovery_tau))

    def _place(self, x: Tensor) -> None:
        """``init="data"``: after step ``k * max(warmup, units) // units``, prototype ``k`` (> 0) moves onto the input
        and starts afresh (never fired, synapse at ``y0``)."""
        unit = self._placements.get(self.steps)
        if not unit:
            return
        clusterer, synapses = self.filter.clusterer, self.filter.habituation
        clusterer.weight[:, unit] = x
        clusterer.fired[:, unit] = False
        synapses.efficacy[:, unit] = synapses.y0

    # ------------------------------------------------------------------------------------------- time

    def _advance_clock(self, stamps: Tensor | None) -> Tensor | None:
        """The recovery before the next reading at ``stamps`` ``(1, series)``, and the clock moved to it."""
        return None if stamps is None else self._gap(stamps, commit=True)

    def _gap(self, stamps: Tensor | None, *, commit: bool) -> Tensor | None:
        """Steps without readings before ``stamps[0]`` ``(series,)``, per filter (``None``: none anywhere)."""
        if stamps is None:
            return None
        now = [float(v) for v in stamps[0].tolist()]
        units = list(self.time_unit) if self.time_unit is not None else [self.config.time_unit] * self.series
        gaps = [0.0] * self.series
        if self.last_time is not None:
            for s, (before, after) in enumerate(zip(self.last_time, now, strict=True)):
                if after < before:
                    raise ValueError(
                        f"times: expected times that do not decrease, got {after!r} after {before!r} (series {s})"
                    )
                unit = units[s]
                if unit is None and after > before:
                    units[s] = unit = after - before  # the first interval sets the series' unit
                if unit is not None:
                    gaps[s] = max((after - before) / unit - 1.0, 0.0)
        if commit:
            self.last_time, self.time_unit = now, units
        if not any(gap > 0 for gap in gaps):
            return None
        per_series = torch.tensor(gaps, dtype=self.reference.dtype, device=self.reference.device)
        return per_series.repeat_interleave(self.filters // self.series)

    def _times(self, t: float | Sequence[float] | npt.ArrayLike | Tensor | None, steps: int) -> Tensor | None:
        """``t`` as a float64 CPU tensor ``(steps, series)`` of finite times, or ``None``."""
        if t is None:
            return None
        stamps = torch.as_tensor(t.detach().cpu() if isinstance(t, Tensor) else np.asarray(t, dtype=np.float64),
                                 dtype=torch.float64)  # fmt: skip
        expected = (steps, self.series)
        if stamps.dim() == 0 and steps == 1:
            stamps = stamps.expand(expected)
        elif stamps.dim() == 1 and self.series == 1 and len(stamps) == steps:
            stamps = stamps.unsqueeze(1)
        elif stamps.dim() == 1 and steps == 1 and len(stamps) == self.series:
            stamps = stamps.unsqueeze(0)
        elif stamps.dim() == 2 and tuple(stamps.shape) == (self.series, steps):
            stamps = stamps.t()
        else:
            shape = "(T,) or (series, T)" if steps != 1 else "a number or one per series"
            raise ValueError(f"times: expected {shape} for {steps} readings of {self.series} series, got shape "
                             f"{tuple(stamps.shape)}")  # fmt: skip
        if not bool(torch.isfinite(stamps).all()):
            raise ValueError("times: expected finite times, got NaN or infinite values")
        if steps > 1 and bool((stamps[1:] < stamps[:-1]).any()):
            row, column = (stamps[1:] < stamps[:-1]).nonzero()[0].tolist()
            raise ValueError(f"times: expected times that do not decrease, got {float(stamps[row + 1, column])!r} "
                             f"after {float(stamps[row, column])!r} (series {column}, reading {row + 1})")  # fmt: skip
        return stamps.contiguous()

    # ---------------------------------------------------------------------------------- readings in, scores out

    def _readings(self, x: Readings) -> tuple[Tensor, bool]:
        """``x`` as a checked ``(series * channels,)`` tensor, and whether it was one series' reading."""
        value = self._tensor(x, "reading")
        shape = tuple(value.shape)
        if shape == (self.series, self.channels):
            return value.reshape(-1), False
        if self.series == 1 and (shape == (self.channels,) or (shape == () and self.channels == 1)):
            return value.reshape(-1), True
        accepted = f"({self.series}, {self.channels}) (series, channels)"
        if self.series == 1:
            accepted = f"({self.channels},) (channels,), {accepted}" + (" or a number" if self.channels == 1 else "")
        raise ValueError(f"NoveltyDetector reading: expected shape {accepted}, got {shape}")

    def _series(self, values: Readings) -> tuple[Tensor, bool]:
        """``values`` as a checked ``(T, series * channels)`` tensor, and whether it was one series'."""
        value = self._tensor(values, "series")
        shape = tuple(value.shape)
        if value.dim() == 3 and (shape[0], shape[2]) == (self.series, self.channels):
            return value.transpose(0, 1).reshape(shape[1], -1), False
        if self.series == 1 and value.dim() == 2 and shape[1] == self.channels:
            return value, True
        if self.series == 1 and self.channels == 1 and value.dim() == 1:
            return value.unsqueeze(1), True
        if self.series > 1 and self.channels == 1 and value.dim() == 2 and shape[0] == self.series:
            return value.t(), False
        accepted = f"({self.series}, T, {self.channels}) (series, T, channels)"
        if self.series > 1 and self.channels == 1:
            accepted += f" or ({self.series}, T)"
        if self.series == 1:
            accepted = f"(T, {self.channels}) (T, channels), {accepted}" + (" or (T,)" if self.channels == 1 else "")
        raise ValueError(f"NoveltyDetector series: expected shape {accepted}, got {shape}")

    def _tensor(self, x: Readings, what: str) -> Tensor:
        like = self.reference
        if isinstance(x, float | int) and not isinstance(x, bool):  # the common live reading: no NumPy round trip
            if not math.isfinite(x):
                raise ValueError(f"NoveltyDetector {what}: expected finite values, got NaN or infinite values")
            return torch.tensor(float(x), dtype=like.dtype, device=like.device)
        try:
            if isinstance(x, Tensor):
                value = x.detach().to(like.device, like.dtype)
            else:
                value = torch.as_tensor(np.asarray(x, dtype=np.float64), device=like.device).to(like.dtype)
        except (TypeError, ValueError) as error:
            raise ValueError(f"NoveltyDetector {what}: expected numbers, got {type(x).__name__} ({error})") from error
        if value.numel() and not bool(torch.isfinite(value).all()):
            raise ValueError(f"NoveltyDetector {what}: expected finite values, got NaN or infinite values")
        return value

    def _history(self, z: Tensor) -> Tensor:
        """The ``span - 1`` scaled readings before a series, oldest first: the delay line's, or the first reading's."""
        lag = self.lag
        if lag.primed:
            return lag.window[:, :-1].flip(1).t()
        first = z[:1] if len(z) else lag.window[:, 0].unsqueeze(0)
        return first.expand(lag.length - 1, -1)

    def _channel_max(self, scores: Tensor) -> Tensor:
        """``(..., filters)`` -> ``(..., series)``: each series' largest channel score."""
        if self.config.joint or self.channels == 1:
            return scores
        return scores.reshape(*scores.shape[:-1], self.series, self.channels).amax(-1)

    def _finish(self, scores: Tensor, single: bool) -> Tensor:
        merged = self._channel_max(scores)
        return merged[0] if single else merged

    def _finish_series(self, scores: Tensor, single: bool, per_channel: bool) -> Tensor:
        """``(T, filters)`` -> ``(T,)``, ``(series, T)`` or, per channel, ``(T, channels)``, ``(series, T, channels)``."""
        if per_channel:
            out = scores.reshape(len(scores), self.series, self.channels).transpose(0, 1)
            return out[0] if single else out
        merged = self._channel_max(scores).t()
        return merged[0] if single else merged

