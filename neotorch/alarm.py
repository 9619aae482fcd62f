"""Alarms from a novelty score: a threshold with hysteresis and a refractory period, in steps or in time."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
import torch
from torch import Tensor

from neotorch._validation import check_non_negative


class AlarmSeries(NamedTuple):
    """What :meth:`Alarm.series` reports for a stream of scores.

    Attributes:
        onset: ``(T,)`` bool, the readings at which an alarm starts.
        active: ``(T,)`` bool, the readings during which an alarm is on.
    """

    onset: npt.NDArray[np.bool_]
    active: npt.NDArray[np.bool_]


class Alarm:
    """Turns a stream of scores into alarms.

    * An alarm **starts** at a reading whose score is ``>= threshold`` while no alarm is on, unless it falls within
      ``refractory`` of the previous start (then it waits for a reading outside that span whose score still
      reaches the threshold).
    * It **stays on** until a reading scores below ``release`` (hysteresis: ``release < threshold`` keeps one
      alarm from flickering on and off around the threshold; ``None`` is ``threshold``, no hysteresis).

    ``refractory`` counts readings, or time in the timestamps' unit when readings come with times (``t``); 0 (the
    default) lets an alarm start at the first reading after the one before has ended.

    Args:
        threshold: the score at or above which an alarm starts (finite).
        release: the score below which an alarm ends (``<= threshold``), or ``None`` for ``threshold``.
        refractory: the shortest span (>= 0) between two alarms' starts.

    Example (hysteresis keeps the dip to 0.7 inside one alarm; the refractory period of 5 readings keeps the
    second excursion at reading 5 from starting another)::

        >>> alarm = Alarm(0.8, release=0.5, refractory=5)
        >>> [alarm.update(s) for s in (0.1, 0.9, 0.7, 0.2, 0.1, 0.95, 0.3, 0.1, 0.9)]
        [False, True, False, False, False, False, False, False, True]
        >>> Alarm(0.8, release=0.5, refractory=5).series([0.1, 0.9, 0.7, 0.2]).active.tolist()
        [False, True, True, False]
    """

    def __init__(self, threshold: float, *, release: float | None = None, refractory: float = 0.0) -> None:
        self.threshold = float(threshold)
        if not math.isfinite(self.threshold):
            raise ValueError(f"threshold: expected a finite number, got {threshold!r}")
        self.release = self.threshold if release is None else float(release)
        if not (math.isfinite(self.release) and self.release <= self.threshold):
            raise ValueError(f"release: expected a finite number <= threshold ({self.threshold}), got {release!r}")
        self.refractory = check_non_negative("refractory", refractory)
        self.reset()

    def reset(self) -> None:
        """Forget the stream so far: no alarm on, no previous start."""
        self.active = False
        self._last_start = -math.inf
        self._clock = 0.0
        self._last_time: float | None = None

    def update(self, score: float, t: float | None = None) -> bool:
        """Take the next reading's score (at time ``t``, or one step after the last); True if an alarm starts."""
        value = float(score)
        if math.isnan(value):
            raise ValueError("score: expected a number, got NaN")
        if t is None:
            now = self._clock
            self._clock += 1.0
        else:
            now = float(t)
            if not math.isfinite(now) or (self._last_time is not None and now < self._last_time):
                raise ValueError(f"t: expected finite times that do not decrease, got {t!r} after {self._last_time!r}")
            self._last_time = now
        if self.active:
            self.active = value >= self.release
            return False
        if value >= self.threshold and now - self._last_start >= self.refractory:
            self.active = True
            self._last_start = now
            return True
        return False

    def series(self, scores: npt.ArrayLike | Tensor, times: npt.ArrayLike | Tensor | None = None) -> AlarmSeries:
        """Run a fresh copy of these settings over ``scores`` ``(T,)`` (with ``times`` ``(T,)``, or steps)."""
        values = _as_numpy(scores).reshape(-1)
        stamps = None if times is None else _as_numpy(times).reshape(-1)
        if stamps is not None and len(stamps) != len(values):
            raise ValueError(f"times: expected one per score ({len(values)}), got {len(stamps)}")
        fresh = Alarm(self.threshold, release=self.release, refractory=self.refractory)
        onset = np.zeros(len(values), dtype=bool)
        active = np.zeros(len(values), dtype=bool)
        for i, value in enumerate(values.tolist()):
            onset[i] = fresh.update(value, None if stamps is None else float(stamps[i]))
            active[i] = fresh.active
        return AlarmSeries(onset, active)

    def __repr__(self) -> str:
        return f"Alarm(threshold={self.threshold}, release={self.release}, refractory={self.refractory})"


def _as_numpy(values: Tensor | npt.ArrayLike) -> npt.NDArray[np.float64]:
    """``values`` as a float64 NumPy array (a tensor is detached and moved to the CPU)."""
    if isinstance(values, Tensor):
        return values.detach().to("cpu", torch.float64).numpy()
    return np.asarray(values, dtype=np.float64)
