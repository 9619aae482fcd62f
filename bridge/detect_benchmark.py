"""``neotaxis detect-benchmark``: score detectors on a labelled collection with the window rule of the public benchmarks.

::

    neotaxis detect-benchmark DATA_DIR [--labels FILE.json] [--detector NAME ...] [--profile standard]
                              [--set key=value ...] [--seed N] [--json]

``DATA_DIR`` holds the collection in the layout of the public anomaly benchmarks (NAB): ``DATA_DIR/data/GROUP/NAME.csv``
files with a ``timestamp`` column and one or more value columns (``value``, or every column but the timestamp),
and ``DATA_DIR/labels/combined_windows.json`` (or ``--labels``) mapping ``"GROUP/NAME.csv"`` to its windows,
``[["2014-02-19 10:50:00", "2014-02-20 03:30:00"], ...]``; a window's ends are snapped to the first reading at or
after its start and the last at or before its end. Every file the labels name is scored (a file they do not name is
left out and reported).

Each detector scores every reading of every file, online, in one pass (scoring each reading before learning it),
and the collection is scored by :mod:`neotorch.detection_score`: one threshold per detector (its best on the whole
collection), the normalised score (0 = never detecting, 100 = perfect), windows detected, false alarms, earliness,
the score per group (folder), and the time per reading. Detectors:

* ``neotaxis``: :class:`neotorch.NoveltyDetector` with its defaults (``--set detector.KEY=VALUE`` changes one);
* ``hst``: River's ``MinMaxScaler | HalfSpaceTrees`` (River's advice: the trees expect features in [0, 1]);
* ``loda``: River's ``LODA``;
* ``gaussian``: River's ``GaussianScorer`` on each channel, the largest score (it is univariate).

The River detectors need the ``bench`` extra (``pip install neotaxis[bench]``). Exit codes: 0, or 2 for a
collection or a setting that cannot be used (the message says which file or key).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import torch

from neotorch.detection_score import PROFILES, CollectionScore, LabelledStream, score_collection
from neotorch.novelty_detector import DetectorConfig, NoveltyDetector

__all__ = ["DETECTORS", "Evaluation", "configure", "evaluate", "read_collection", "run", "score_streams"]

FloatArray = npt.NDArray[np.float64]


class CollectionError(ValueError):
    """A collection that cannot be read; the message names the file."""


# ---------------------------------------------------------------------------------------------- detectors


def neotaxis_scores(streams: Sequence[LabelledStream], config: DetectorConfig, seed: int) -> list[FloatArray]:
    """:class:`~neotorch.NoveltyDetector` scores of every stream, each stream an independent series.

    Each stream's time unit (unless ``config`` gives one) is the median interval between its readings. Streams with
    the same number of channels and time unit are scored side by side as the series of one detector (float64),
    each padded at its end to the longest with its last reading; the series are independent, so a stream's scores
    are those it would get alone, and the padding is dropped.
    """
    from bridge.detect import sampling_interval

    out: list[FloatArray | None] = [None] * len(streams)
    groups: dict[tuple[int, float | None], list[int]] = {}
    for i, item in enumerate(streams):
        unit = config.time_unit if config.time_unit is not None else sampling_interval(item.times)
        groups.setdefault((item.values.shape[1], unit), []).append(i)
    for (channels, unit), members in groups.items():
        length = max(len(streams[i].times) for i in members)
        values = np.stack([_pad(streams[i].values, length) for i in members])
        times = np.stack([_pad_times(streams[i].times, length) for i in members])
        detector = NoveltyDetector(channels, series=len(members), config=replace(config, time_unit=unit),
                                   dtype=torch.float64, generator=torch.Generator().manual_seed(seed))  # fmt: skip
        scores = detector.score_series(values, times).numpy()
        for row, i in enumerate(members):
            out[i] = scores[row, : len(streams[i].times)].copy()
    return [scores for scores in out if scores is not None]


def _pad(values: FloatArray, length: int) -> FloatArray:
    return np.concatenate((values, np.repeat(values[-1:], length - len(values), axis=0)))


def _pad_times(times: FloatArray, length: int) -> FloatArray:
    step = float(times[-1] - times[-2]) if len(times) > 1 else 1.0
    return np.concatenate((times, times[-1] + step * np.arange(1, length - len(times) + 1)))


def river_scores(make: Callable[[], Any], streams: Sequence[LabelledStream]) -> list[FloatArray]:
    """Scores of a River anomaly detector made by ``make``: ``score_one`` then ``learn_one`` on each reading."""
    out = []
    for item in streams:
        model = make()
        names = [f"value_{c}" for c in range(item.values.shape[1])]
        scores = np.empty(len(item.times))
        for i, row in enumerate(item.values.tolist()):
            x = dict(zip(names, row, strict=True))
            scores[i] = model.score_one(x)
            model.learn_one(x)
        out.append(scores)
    return out


class PerChannelGaussian:
    """River's univariate ``GaussianScorer`` on each channel of a dict reading; the score is the largest."""

    def __init__(self) -> None:
        self.scorers: dict[str, Any] = {}

    def _scorer(self, name: str) -> Any:
        from river import anomaly

        if name not in self.scorers:
            self.scorers[name] = anomaly.GaussianScorer()  # type: ignore[no-untyped-call]
        return self.scorers[name]

    def score_one(self, x: dict[str, float]) -> float:
        return max(float(self._scorer(name).score_one(None, value)) for name, value in x.items())

    def learn_one(self, x: dict[str, float]) -> None:
        for name, value in x.items():
            self._scorer(name).learn_one(None, value)


def half_space_trees(seed: int) -> Callable[[], Any]:
    def make() -> Any:
        from river import anomaly, preprocessing

        return preprocessing.MinMaxScaler() | anomaly.HalfSpaceTrees(seed=seed)

    return make


def loda(seed: int) -> Callable[[], Any]:
    def make() -> Any:
        from river import anomaly

        return anomaly.LODA(seed=seed)

    return make


#: detector name -> scores(streams, config, seed)
DETECTORS: dict[str, Callable[[Sequence[LabelledStream], DetectorConfig, int], list[FloatArray]]] = {
    "neotaxis": neotaxis_scores,
    "hst": lambda streams, config, seed: river_scores(half_space_trees(seed), streams),
    "loda": lambda streams, config, seed: river_scores(loda(seed), streams),
    "gaussian": lambda streams, config, seed: river_scores(PerChannelGaussian, streams),
}


# ---------------------------------------------------------------------------------------------- scoring


@dataclass(frozen=True)
class Evaluation:
    """One detector's result on a collection.

    Attributes:
        detector: its name.
        score: the collection's :class:`~neotorch.detection_score.CollectionScore` at the detector's best threshold.
        groups: the normalised score of each group (``LabelledStream.kind``), at that threshold.
        seconds_per_reading: wall time of scoring divided by the readings scored.
    """

    detector: str
    score: CollectionScore
    groups: dict[str, float] = field(default_factory=dict)
    seconds_per_reading: float = math.nan

    def as_json(self) -> dict[str, Any]:
        s = self.score
        return {"detector": self.detector, "score": s.normalised, "threshold": s.threshold, "windows": s.windows,
                "detected": s.detected, "false_alarms": s.false_alarms, "earliness": s.earliness,
                "groups": self.groups, "us_per_reading": self.seconds_per_reading * 1e6}  # fmt: skip


def score_streams(streams: Sequence[LabelledStream], scores: Sequence[FloatArray], profile: str = "standard",
                  detector: str = "", seconds: float = math.nan) -> Evaluation:  # fmt: skip
    """The :class:`Evaluation` of ``scores`` (one array per stream) on ``streams``."""
    result = score_collection(scores, [item.weights() for item in streams], profile=profile)
    kinds = sorted({item.kind for item in streams})
    groups = {kind: result.subset([i for i, item in enumerate(streams) if item.kind == kind]) for kind in kinds}
    readings = sum(len(item.times) for item in streams)
    return Evaluation(detector, result, groups, seconds / max(readings, 1))


def evaluate(streams: Sequence[LabelledStream], detectors: Sequence[str], *, config: DetectorConfig | None = None,
             seed: int = 0, profile: str = "standard") -> list[Evaluation]:  # fmt: skip
    """Run every detector of ``detectors`` over ``streams`` and score it."""
    settings = config or DetectorConfig()
    out = []
    for name in detectors:
        start = time.perf_counter()
        scores = DETECTORS[name](streams, settings, seed)
        out.append(score_streams(streams, scores, profile, name, time.perf_counter() - start))
    return out


# ---------------------------------------------------------------------------------------------- a collection


def read_collection(data_dir: str | Path, labels: str | Path | None = None) -> tuple[list[LabelledStream], list[str]]:
    """The labelled streams of a collection in the public benchmarks' layout, and the files the labels leave out.

    Raises:
        CollectionError: a file or the labels cannot be read, or a window lies outside its file.
    """
    from bridge.detect import read_table, timestamp_seconds

    root = Path(data_dir)
    data = root / "data" if (root / "data").is_dir() else root
    label_path = Path(labels) if labels is not None else root / "labels" / "combined_windows.json"
    try:
        windows = json.loads(label_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise CollectionError(f"labels {str(label_path)!r}: cannot be read as JSON ({error})") from error
    if not isinstance(windows, dict):
        raise CollectionError(f"labels {str(label_path)!r}: expected an object mapping file names to windows")
    streams = []
    for name in sorted(windows):
        path = data / name
        try:
            table = read_table(path, time_column="timestamp")
        except ValueError as error:
            raise CollectionError(str(error)) from error
        assert table.times is not None
        spans = windows[name]
        if not isinstance(spans, list) or not all(isinstance(w, list) and len(w) == 2 for w in spans):
            raise CollectionError(f"labels {str(label_path)!r}: {name}: expected a list of [start, end] timestamps")
        indices = []
        for start, end in spans:
            first = int(np.searchsorted(table.times, timestamp_seconds(str(start)), side="left"))
            last = int(np.searchsorted(table.times, timestamp_seconds(str(end)), side="right")) - 1
            if first > last:
                raise CollectionError(f"{name}: the window [{start}, {end}] holds no reading")
            indices.append((first, last))
        group = name.split("/")[0] if "/" in name else ""
        streams.append(LabelledStream(name, table.times, table.values, tuple(sorted(indices)), group))
    listed = {str(p.relative_to(data)) for p in data.rglob("*.csv")}
    return streams, sorted(listed - set(windows))


# ---------------------------------------------------------------------------------------------- the command


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the flags of ``neotaxis detect-benchmark``."""
    parser.add_argument("data", type=Path, metavar="DATA_DIR", help="the collection (DATA_DIR/data/..., labels/)")
    parser.add_argument("--labels", type=Path, metavar="FILE.json",
                        help="the windows (default DATA_DIR/labels/combined_windows.json)")  # fmt: skip
    parser.add_argument("--detector", action="append", choices=list(DETECTORS), metavar="NAME",
                        help=f"a detector to score (repeatable; default all): {', '.join(DETECTORS)}")  # fmt: skip
    parser.add_argument("--profile", choices=list(PROFILES), default="standard", help="the weights (standard)")
    parser.add_argument("--set", action="append", default=[], metavar="detector.KEY=VALUE",
                        help="change one detector setting (repeatable)")  # fmt: skip
    parser.add_argument("--seed", type=int, default=0, help="seed of the detectors' random draws (0)")
    parser.add_argument("--json", action="store_true", help="print one JSON document instead of a table")


def run(args: argparse.Namespace) -> int:
    """Score the collection; returns the exit code."""
    from bridge.detect import SettingsError, detector_config

    try:
        config, _ = detector_config(args.set)
        streams, unlabelled = read_collection(args.data, args.labels)
    except (SettingsError, CollectionError) as error:
        print(f"neotaxis detect-benchmark: {error}", file=sys.stderr)
        return 2
    if not streams:
        print(f"neotaxis detect-benchmark: {args.data}: the labels name no file", file=sys.stderr)
        return 2
    detectors = args.detector or list(DETECTORS)
    torch.set_num_threads(1)
    results = evaluate(streams, detectors, config=config, seed=args.seed, profile=args.profile)
    if args.json:
        json.dump({"files": len(streams), "unlabelled": unlabelled, "profile": args.profile,
                   "results": [r.as_json() for r in results]}, sys.stdout, indent=1)  # fmt: skip
        print()
        return 0
    print(table(results, streams))
    if unlabelled:
        print(f"\n{len(unlabelled)} files without labels were left out: {', '.join(unlabelled[:5])}"
              f"{' ...' if len(unlabelled) > 5 else ''}")  # fmt: skip
    return 0


def table(results: Sequence[Evaluation], streams: Sequence[LabelledStream]) -> str:
    """A Markdown table: one row per detector, the overall and per-group scores, counts and time."""
    groups = sorted({item.kind for item in streams})
    columns = ["detector", "score", *groups, "detected", "false alarms", "earliness", "us / reading"]
    lines = ["| " + " | ".join(columns) + " |", "|" + "|".join(" --- " for _ in columns) + "|"]
    for r in results:
        s = r.score
        cells = [r.detector, f"{s.normalised:.1f}", *(f"{r.groups[g]:.1f}" for g in groups),
                 f"{s.detected}/{s.windows}", str(s.false_alarms), f"{s.earliness:.2f}",
                 f"{r.seconds_per_reading * 1e6:.0f}"]  # fmt: skip
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
