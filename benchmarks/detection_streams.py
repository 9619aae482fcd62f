"""Synthetic labelled streams for the detection benchmark: a normal signal with anomalies of one kind each.

Every stream is drawn from a seed alone (NumPy's ``default_rng``), so a corpus is reproducible and new seeds give
new streams of the same kinds. A stream has ``3000`` to ``5000`` readings, five minutes apart (the sampling of most
public server-metric collections), in raw units of a random offset and scale (``10**U(-1, 3)`` and
``10**U(-1, 2)``): nothing about the units can be relied on.

The normal signal is one of five shapes, each with a random period ``P`` of 48 to 300 readings, unit amplitude
and white noise of ``0.03`` to ``0.15`` of the amplitude:

* ``sine``: a sine; ``harmonics``: a sine with its second and third harmonics at random phases;
* ``pulses``: a duty cycle (on for 20 to 60 % of each period) with rounded edges;
* ``sawtooth``: a slow ramp and a fast fall;
* ``noise``: no cycle, an AR(1) process (coefficient 0.9 to 0.99) scaled to unit standard deviation.

The anomalies, one or two per stream (onsets at least a quarter of the stream apart, the first after the first
quarter):

* ``level_shift``: the signal moves by 0.5 to 1.5 amplitudes (up or down) from the onset on;
* ``spike``: one to three consecutive readings 3 to 6 amplitudes away;
* ``period``: for 3 to 6 normal periods the cycle runs at half or twice its period (a ``noise`` stream is
  redrawn for this kind as a ``sine``: it has no period to change);
* ``amplitude``: for 3 to 6 periods the cycle's amplitude is 0.2 to 0.4 or 1.8 to 2.5 times normal;
* ``drift``: from the onset a ramp that reaches 1 to 2 amplitudes within half a window, then holds;
* ``stuck``: the sensor repeats its last reading (no noise) for 0.5 to 2 periods;
* ``gap``: no readings for 0.5 to 3 periods (the timestamps jump), after which the signal goes on at the phase the
  elapsed time gives;
* ``multi``: three channels (the same shape at three phases, each with its own noise); one channel, chosen at
  random, takes one of the univariate anomalies above.

Labels follow the public anomaly benchmarks' rule: a window of ``0.1 * length / anomalies`` readings centred on
each onset (the first reading after a gap is the gap's onset), windows kept inside the stream.
:func:`write_collection` writes a corpus in their directory layout (``data/KIND/NAME.csv`` with ``timestamp`` and
``value`` columns, ``labels/combined_windows.json``), for ``neotaxis detect-benchmark``.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import numpy.typing as npt

from neotorch.detection_score import LabelledStream

Array = npt.NDArray[np.float64]

#: the anomaly kinds, in table order
KINDS = ("level_shift", "spike", "period", "amplitude", "drift", "stuck", "gap", "multi")
#: the shapes of the normal signal
SHAPES = ("sine", "harmonics", "pulses", "sawtooth", "noise")
#: seconds between readings
SAMPLE_PERIOD = 300.0
#: the first timestamp (2021-01-01 00:00 UTC)
START = 1609459200.0


@dataclass(frozen=True)
class _Shape:
    """A normal signal of unit amplitude as a function of the phase (in periods), its random details drawn once."""

    name: str
    second: float
    third: float
    duty: float
    ar: Array

    @classmethod
    def draw(cls, name: str, length: int, rng: np.random.Generator) -> _Shape:
        second, third = rng.uniform(0, 2 * np.pi, 2)
        coefficient = rng.uniform(0.9, 0.99)
        shocks = rng.normal(size=length) * np.sqrt(1 - coefficient**2)
        ar = np.empty(length)
        ar[0] = rng.normal()
        for k in range(1, length):
            ar[k] = coefficient * ar[k - 1] + shocks[k]
        return cls(name, float(second), float(third), float(rng.uniform(0.2, 0.6)), ar)

    def __call__(self, phase: Array) -> Array:
        angle = 2 * np.pi * phase
        within = np.mod(phase, 1.0)
        if self.name == "sine":
            return np.sin(angle)
        if self.name == "harmonics":
            return (np.sin(angle) + 0.5 * np.sin(2 * angle + self.second) + 0.25 * np.sin(3 * angle + self.third)) / 1.3
        if self.name == "pulses":
            edge = 0.04
            return 2 * np.minimum(np.clip(within / edge, 0, 1), np.clip((self.duty - within) / edge, 0, 1)) - 1
        if self.name == "sawtooth":
            return np.where(within < 0.85, within / 0.85, (1 - within) / 0.15) * 2 - 1
        if self.name == "noise":
            return self.ar[: len(phase)].copy()
        raise ValueError(f"unknown shape {self.name!r}; expected one of {SHAPES}")


def _onsets(length: int, count: int, rng: np.random.Generator) -> list[int]:
    """``count`` onsets after the first quarter, at least a quarter of the stream apart."""
    if count == 1:
        return [int(rng.uniform(0.3, 0.85) * length)]
    first = int(rng.uniform(0.3, 0.45) * length)
    return [first, int(rng.uniform(first / length + 0.25, 0.9) * length)]


def _channel(kind: str | None, shape: _Shape, rate: Array, onsets: Sequence[int], period: float, noise: float,
             half_window: int, rng: np.random.Generator) -> Array:  # fmt: skip
    """One channel: ``shape`` at the phase the per-reading phase steps ``rate`` give, with anomalies of ``kind``
    (``None``: none; ``gap`` is in ``rate`` already) at ``onsets``, plus white noise of ``noise``."""
    length = len(rate)
    rate = rate.copy()
    episodes = [slice(onset, min(length, onset + int(rng.uniform(3, 6) * period))) for onset in onsets]
    if kind == "period":
        for episode in episodes:
            rate[episode] *= rng.choice([0.5, 2.0])
    signal = shape(np.cumsum(rate))
    stuck = np.zeros(length, dtype=bool)
    for onset, episode in zip(onsets, episodes, strict=True):
        if kind == "level_shift":
            signal[onset:] += rng.choice([-1, 1]) * rng.uniform(0.5, 1.5)
        elif kind == "spike":
            signal[onset : onset + int(rng.integers(1, 4))] += rng.choice([-1, 1]) * rng.uniform(3, 6)
        elif kind == "amplitude":
            signal[episode] *= rng.uniform(0.2, 0.4) if rng.random() < 0.5 else rng.uniform(1.8, 2.5)
        elif kind == "drift":
            ramp = np.clip(np.arange(length - onset) / max(half_window, 1), 0, 1)
            signal[onset:] += rng.choice([-1, 1]) * rng.uniform(1, 2) * ramp
        elif kind == "stuck":
            stuck[onset : min(length, onset + int(rng.uniform(0.5, 2) * period))] = True
    noisy = signal + rng.normal(scale=noise, size=length)
    for k in np.flatnonzero(stuck):
        noisy[k] = noisy[k - 1]
    return noisy


def stream(kind: str, seed: int, index: int = 0) -> LabelledStream:
    """The labelled stream ``index`` of ``kind`` for ``seed`` (the same arguments give the same stream)."""
    if kind not in KINDS:
        raise ValueError(f"unknown kind {kind!r}; expected one of {KINDS}")
    rng = np.random.default_rng([seed, KINDS.index(kind), index])
    length = int(rng.integers(3000, 5001))
    channels = 3 if kind == "multi" else 1
    anomaly = str(rng.choice(KINDS[:-1])) if kind == "multi" else kind
    name = str(rng.choice(SHAPES))
    if anomaly == "period" and name == "noise":
        name = "sine"  # no period to change
    period = float(rng.uniform(48, 300))
    target = int(rng.integers(channels))
    count = int(rng.integers(1, 3))
    onsets = _onsets(length, count, rng)
    half_window = max(int(0.1 * length / count) // 2, 1)
    gaps = np.zeros(length)
    if anomaly == "gap":
        for onset in onsets:
            gaps[onset] = rng.uniform(0.5, 3) * period
    elapsed = np.cumsum(1.0 + gaps) - 1.0
    rate = np.diff(elapsed, prepend=-1.0) / period
    values = np.empty((length, channels))
    for c in range(channels):
        shape = _Shape.draw(name, length, rng)
        rate_c = rate.copy()
        rate_c[0] += c / channels  # the channels' phases
        values[:, c] = _channel(anomaly if c == target else None, shape, rate_c, onsets, period,
                                float(rng.uniform(0.03, 0.15)), half_window, rng)  # fmt: skip
    scale, offset = 10 ** rng.uniform(-1, 2), 10 ** rng.uniform(-1, 3)
    windows = tuple(_window(onset, half_window, length) for onset in onsets)
    return LabelledStream(f"{kind}/{name}_{seed}_{index}", START + elapsed * SAMPLE_PERIOD, offset + scale * values,
                          windows, kind)  # fmt: skip


def _window(onset: int, half: int, length: int) -> tuple[int, int]:
    first = max(onset - half, 0)
    last = min(first + 2 * half, length - 1)
    return first, last


def corpus(seed: int, per_kind: int = 4, kinds: Sequence[str] = KINDS) -> list[LabelledStream]:
    """``per_kind`` streams of each kind for ``seed``."""
    return [stream(kind, seed, index) for kind in kinds for index in range(per_kind)]


def _timestamp(seconds: float) -> str:
    return datetime.fromtimestamp(seconds, UTC).strftime("%Y-%m-%d %H:%M:%S")


def write_collection(streams: Sequence[LabelledStream], root: str | Path) -> Path:
    """Write ``streams`` in the public benchmarks' layout under ``root``; returns the labels file.

    ``data/KIND/NAME.csv`` holds ``timestamp,value`` (or ``timestamp,value_0,value_1,...`` for several channels);
    ``labels/combined_windows.json`` maps ``KIND/NAME.csv`` to its windows as ``[first, last]`` timestamps.
    """
    root = Path(root)
    labels: dict[str, list[list[str]]] = {}
    for item in streams:
        relative = f"{item.name}.csv"
        path = root / "data" / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        channels = item.values.shape[1]
        header = ["value"] if channels == 1 else [f"value_{c}" for c in range(channels)]
        lines = [",".join(["timestamp", *header])]
        lines += [",".join([_timestamp(t), *(repr(float(v)) for v in row)]) for t, row in zip(item.times, item.values,
                                                                                              strict=True)]
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        labels[relative] = [[_timestamp(item.times[a]), _timestamp(item.times[b])] for a, b in item.windows]
    label_file = root / "labels" / "combined_windows.json"
    label_file.parent.mkdir(parents=True, exist_ok=True)
    label_file.write_text(json.dumps(labels, indent=1) + "\n", encoding="utf-8")
    return label_file

