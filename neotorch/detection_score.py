r"""A window-based score of detections on labelled streams: detections inside windows, earliness, false alarms.

The rule is the one the public Numenta Anomaly Benchmark (NAB) defines, written out here so that any detector's
scores can be scored the same way on any labelled collection:

* **Windows.** Each stream carries labelled windows ``(first, last)`` of reading indices (inclusive). A public
  collection gives them as timestamps; its windows are about ``0.1 * length / anomalies`` readings wide, centred on
  each anomaly, so a detection up to half a window early counts.
* **Detections.** A reading is a detection when the detector's score is ``>= threshold``. The first
  ``probation(length) = min(floor(0.15 * length), 750)`` readings are not scored (a detector is learning there).
* **Inside a window** only the earliest detection counts, as a true positive worth
  ``A_TP * sigma(p) / sigma(-1)``, where ``p = -(last - i + 1) / width`` runs from ``-1`` at the window's first
  reading to just below 0 at its last, and :math:`\sigma(p) = 2 / (1 + e^{5p}) - 1`: about ``A_TP`` at the
  start, ``0.85 A_TP`` halfway, near 0 at the end. That is the earliness.
* **A window without a detection** costs ``A_FN``.
* **Every detection outside the windows** is a false alarm worth ``A_FP * sigma(q)`` (negative), where ``q`` is its
  distance past the end of the previous window in units of that window's width (``sigma(q) = -1`` beyond
  ``q = 3``, and ``-1`` before the first window): a late detection just after a window costs little, one far
  from any window costs ``A_FP``.
* **Normalised score.** ``100 * (raw - null) / (perfect - null)``, summed over a collection's streams, where ``null``
  is the raw score of a detector that never detects (``-A_FN`` per window) and ``perfect`` that of one detecting
  every window at its first reading and nothing else (``A_TP`` per window). 0 = never detecting, 100 = perfect;
  a detector that alarms all the time goes far below 0.
* **Threshold.** One threshold per detector and collection: the one that maximises the collection's score (the
  best over every distinct score value), so detectors with differently scaled scores compare fairly.

Profiles (``A_TP``, ``A_FP``, ``A_FN``): ``standard`` (1, 0.11, 1), ``reward_low_fp`` (1, 0.22, 1),
``reward_low_fn`` (1, 0.11, 2).

Example (one stream of 100 readings, one window over readings 50 to 59)::

    >>> import numpy as np
    >>> weights = point_weights(100, [(50, 59)])
    >>> scores = np.zeros(100); scores[52] = 0.9; scores[80] = 0.5
    >>> result = score_collection([scores], [weights])
    >>> round(result.threshold, 2), result.detected, result.false_alarms
    (0.9, 1, 0)
    >>> round(result.normalised, 1)
    98.9
    >>> round(score_collection([scores], [weights], threshold=0.5).normalised, 1)
    93.4
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = [
    "PROFILES",
    "CollectionScore",
    "LabelledStream",
    "PointWeights",
    "Profile",
    "point_weights",
    "probation",
    "score_collection",
    "sigma",
]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class LabelledStream:
    """One labelled stream of a collection.

    Attributes:
        name: unique in its collection (a public collection's file path, ``"realKnownCause/nyc_taxi.csv"``).
        times: ``(T,)`` seconds (since the epoch, for a collection with dates), increasing.
        values: ``(T, channels)`` raw readings.
        windows: the labelled windows, ``(first, last)`` reading indices, inclusive, in order.
        kind: a group the stream belongs to, for scores per group (the synthetic streams' anomaly kind; a
            public collection's folder).
    """

    name: str
    times: FloatArray
    values: FloatArray
    windows: tuple[tuple[int, int], ...]
    kind: str = ""

    def weights(self) -> PointWeights:
        """The stream's :class:`PointWeights`."""
        return point_weights(len(self.times), self.windows)


@dataclass(frozen=True)
class Profile:
    """The weights of a true positive, a false alarm and a missed window."""

    tp: float = 1.0
    fp: float = 0.11
    fn: float = 1.0


#: the public benchmark's three profiles
PROFILES = {
    "standard": Profile(),
    "reward_low_fp": Profile(fp=0.22),
    "reward_low_fn": Profile(fn=2.0),
}


def sigma(position: float) -> float:
    """The scaled sigmoid of a relative position: ``2 / (1 + exp(5 p)) - 1``, and ``-1`` beyond ``p = 3``.

    >>> round(sigma(-1.0), 5), sigma(0.0), round(sigma(1.0), 5), sigma(3.5)
    (0.98661, 0.0, -0.98661, -1.0)
    """
    if position > 3.0:
        return -1.0
    return 2.0 / (1.0 + math.exp(5.0 * position)) - 1.0


def probation(length: int) -> int:
    """The readings at the start of a stream of ``length`` that are not scored: ``min(floor(0.15 L), 750)``.

    >>> probation(1000), probation(10000)
    (150, 750)
    """
    return min(math.floor(0.15 * length), 750)


@dataclass(frozen=True)
class PointWeights:
    """What a detection at each reading of one stream is worth, before the profile's weights.

    Attributes:
        window: ``(T,)`` the index of the window the reading lies in, ``-1`` outside every window, ``-2`` in the
            probation (not scored).
        value: ``(T,)`` ``sigma(p) / sigma(-1)`` inside a window (a true positive's worth per ``A_TP``),
            ``sigma(q)`` outside (a false alarm's worth per ``A_FP``, negative).
        windows: the number of scored windows (those with a reading after the probation).
    """

    window: IntArray
    value: FloatArray
    windows: int


def point_weights(length: int, windows: Sequence[tuple[int, int]], *, probation_length: int | None = None) -> PointWeights:
    """The :class:`PointWeights` of a stream of ``length`` readings with ``windows`` (inclusive index pairs, in order).

    ``probation_length`` defaults to :func:`probation`.

    Raises:
        ValueError: a window is empty, out of the stream, or overlaps or precedes the one before it.
    """
    skip = probation(length) if probation_length is None else probation_length
    window = np.full(length, -1, dtype=np.int64)
    value = np.empty(length, dtype=np.float64)
    top = sigma(-1.0)
    previous_end, previous_width = -1, 0
    bounds = list(windows)
    for number, (first, last) in enumerate(bounds):
        if not 0 <= first <= last < length or first <= previous_end:
            raise ValueError(
                f"window {number}: expected first <= last inside the stream (0..{length - 1}) and after the "
                f"window before (ending at {previous_end}), got ({first}, {last})"
            )
        previous_end = last
    previous_end = -1
    cursor = 0
    for number, (first, last) in enumerate([*bounds, (length, length)]):
        for i in range(cursor, min(first, length)):
            if previous_end < 0:
                value[i] = -1.0
            else:
                value[i] = sigma(abs(i - previous_end) / max(previous_width - 1, 1))
        if first >= length:
            break
        width = last - first + 1
        for i in range(first, last + 1):
            value[i] = sigma(-(last - i + 1) / width) / top
        window[first : last + 1] = number
        previous_end, previous_width, cursor = last, width, last + 1
    # a window that lies wholly in the probation is not scored: the scored ones are numbered 0..n-1
    scored = np.unique(window[skip:][window[skip:] >= 0])
    renumber = np.full(len(bounds) + 1, -2, dtype=np.int64)
    renumber[scored] = np.arange(len(scored))
    window = np.where(window >= 0, renumber[window], window)
    window[:skip] = -2
    return PointWeights(window, value, len(scored))


@dataclass(frozen=True)
class CollectionScore:
    """The score of one detector on a collection at one threshold.

    Attributes:
        threshold: the threshold used (``inf``: no detections).
        normalised: ``100 * (raw - null) / (perfect - null)``.
        raw: the raw score; ``null`` and ``perfect`` those of the never-detecting and the perfect detector.
        windows: scored windows; ``detected`` how many have a detection.
        false_alarms: detections outside every window (after the probations).
        earliness: mean, over detected windows, of the first detection's position in its window (0 = its first
            reading, 1 = its last); ``nan`` if none is detected.
        per_stream: each stream's ``(raw, null, perfect)``, for scores over subsets (:meth:`subset`).
    """

    threshold: float
    normalised: float
    raw: float
    null: float
    perfect: float
    windows: int
    detected: int
    false_alarms: int
    earliness: float
    per_stream: tuple[tuple[float, float, float], ...]

    def subset(self, indices: Sequence[int]) -> float:
        """The normalised score of the streams ``indices`` alone, at this threshold."""
        raw, null, perfect = (sum(self.per_stream[i][k] for i in indices) for k in range(3))
        return normalise(raw, null, perfect)


def normalise(raw: float, null: float, perfect: float) -> float:
    """``100 * (raw - null) / (perfect - null)`` (0 for a collection without windows)."""
    return 100.0 * (raw - null) / (perfect - null) if perfect > null else 0.0


def _stream_score(
    scores: FloatArray, weights: PointWeights, threshold: float, profile: Profile
) -> tuple[float, float, float, int, int, list[float]]:
    """``(raw, null, perfect, detected, false_alarms, positions)`` of one stream at ``threshold``."""
    flagged = (scores >= threshold) & (weights.window != -2)
    outside = flagged & (weights.window == -1)
    false_alarm = float(np.sum(weights.value[outside])) * profile.fp
    null = -profile.fn * weights.windows
    raw = null + false_alarm
    detected = 0
    positions: list[float] = []
    for w in range(weights.windows):
        hits = np.flatnonzero(flagged & (weights.window == w))
        members = np.flatnonzero(weights.window == w)
        if len(hits):
            detected += 1
            raw += profile.fn + profile.tp * float(weights.value[hits[0]])
            positions.append((hits[0] - members[0]) / max(len(members) - 1, 1))
    return raw, null, profile.tp * weights.windows, detected, int(np.sum(outside)), positions


def best_threshold(scores: Sequence[FloatArray], weights: Sequence[PointWeights], profile: Profile) -> float:
    """The threshold that maximises the collection's raw score (ties: the highest such threshold).

    Every distinct score after the probations is a candidate, and so is ``inf`` (no detections). One pass over the
    readings sorted by score: a false alarm adds its worth where it is first flagged; a window's worth rises to
    that of its earliest flagged reading (the largest, since the worth falls along the window).
    """
    values, gains = [], []
    for stream_scores, stream_weights in zip(scores, weights, strict=True):
        keep = stream_weights.window != -2
        s = np.asarray(stream_scores, dtype=np.float64)[keep]
        w = stream_weights.window[keep]
        v = stream_weights.value[keep]
        gain = np.where(w == -1, v * profile.fp, 0.0)
        for number in range(stream_weights.windows):
            members = np.flatnonzero(w == number)
            order = members[np.argsort(-s[members], kind="stable")]
            best = np.maximum.accumulate(np.concatenate(([-profile.fn], profile.tp * v[order])))
            gain[order] = np.diff(best)
        values.append(s)
        gains.append(gain)
    if not values:
        return math.inf
    every = np.concatenate(values)
    gain_all = np.concatenate(gains)
    order = np.argsort(-every, kind="stable")
    sorted_scores = every[order]
    total = np.cumsum(gain_all[order])
    # the score after taking every reading >= a distinct value: at the last reading of each run of equal scores
    last_of_run = np.flatnonzero(np.append(sorted_scores[1:] != sorted_scores[:-1], True))
    candidates = np.concatenate(([0.0], total[last_of_run]))
    thresholds = np.concatenate(([math.inf], sorted_scores[last_of_run]))
    return float(thresholds[int(np.argmax(candidates))])


def score_collection(
    scores: Sequence[FloatArray],
    weights: Sequence[PointWeights],
    *,
    threshold: float | None = None,
    profile: Profile | str = "standard",
) -> CollectionScore:
    """Score one detector's ``scores`` (one ``(T,)`` array per stream) on streams with ``weights``.

    ``threshold=None`` uses the collection's best threshold (:func:`best_threshold`).
    """
    chosen = PROFILES[profile] if isinstance(profile, str) else profile
    if threshold is None:
        threshold = best_threshold(scores, weights, chosen)
    per_stream = []
    detected = false_alarms = windows = 0
    positions: list[float] = []
    for stream_scores, stream_weights in zip(scores, weights, strict=True):
        raw, null, perfect, hit, false, where = _stream_score(
            np.asarray(stream_scores, dtype=np.float64), stream_weights, threshold, chosen
        )
        per_stream.append((raw, null, perfect))
        detected, false_alarms, windows = detected + hit, false_alarms + false, windows + stream_weights.windows
        positions += where
    raw, null, perfect = (sum(part[k] for part in per_stream) for k in range(3))
    earliness = float(np.mean(positions)) if positions else math.nan
    return CollectionScore(threshold, normalise(raw, null, perfect), raw, null, perfect, windows, detected,
                           false_alarms, earliness, tuple(per_stream))  # fmt: skip
