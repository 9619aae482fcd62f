"""Detection quality on the project's synthetic labelled streams: the detector's defaults beside River's detectors.

For each seed, a corpus of :func:`benchmarks.detection_streams.corpus` (``--per-kind`` streams of each anomaly kind,
default 4) is scored by every detector (:data:`bridge.detect_benchmark.DETECTORS`: ``neotaxis``, the
:class:`neotorch.NoveltyDetector` with its defaults, and River's ``hst``, ``loda`` and ``gaussian``), online, each
reading scored before it is learnt, and scored by the window rule of :mod:`neotorch.detection_score` (standard
profile, each detector at its best threshold on that seed's corpus). The table gives, per kind and overall, the mean
over the seeds of the normalised score (0 = never detecting, 100 = perfect), with the overall score of each seed, the
windows detected, false alarms and earliness summed or averaged over the seeds. A last row scores the detector's
default alarm threshold (``AlarmSettings.threshold``), untuned: what a user gets without any labels.

Then the cost per reading, one stream, one reading at a time, median of round-robin batches in one process: the
detector's ``update`` beside each River detector's ``score_one`` + ``learn_one``; the detector's ``score_series``
per reading of the whole stream with Grow When Required and with K-means; and the bare novelty filters' sequence
path (``forward_sequence``, 48 units, 6-dim inputs), Grow When Required's against K-means' (target: at most 5
times).

Run: ``python -m benchmarks detection`` or ``python -m benchmarks.detection [--seeds 0 1 2] [--per-kind 4]
[--detector NAME ...] [--json] [--write DIR] [--docs FILE]`` (``--write`` also writes each seed's corpus in the
public benchmarks' layout, to score with ``neotaxis detect-benchmark DIR/seed-N``; ``--docs docs/streams.md``
writes the tables into that file's benchmark block).
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from benchmarks.detection_streams import KINDS, corpus, write_collection
from benchmarks.timing import median_seconds
from bridge.detect import AlarmSettings
from bridge.detect_benchmark import (
    DETECTORS,
    Evaluation,
    PerChannelGaussian,
    evaluate,
    half_space_trees,
    loda,
)
from neotorch.detection_score import score_collection
from neotorch.novelty_detector import DetectorConfig, NoveltyDetector


def quality(seeds: Sequence[int], per_kind: int, detectors: Sequence[str], write: Path | None = None
            ) -> dict[str, Any]:  # fmt: skip
    """Every detector's evaluation on each seed's corpus, and the default alarm's score."""
    results: dict[str, list[Evaluation]] = {name: [] for name in detectors}
    alarm: list[float] = []
    for seed in seeds:
        streams = corpus(seed, per_kind)
        if write is not None:
            write_collection(streams, write / f"seed-{seed}")
        for evaluation in evaluate(streams, detectors, seed=seed):
            results[evaluation.detector].append(evaluation)
        if "neotaxis" in detectors:
            scores = DETECTORS["neotaxis"](streams, DetectorConfig(), seed)
            fixed = score_collection(scores, [s.weights() for s in streams], threshold=AlarmSettings().threshold)
            alarm.append(fixed.normalised)
        print(f"detection: seed {seed}: " + ", ".join(f"{name} {results[name][-1].score.normalised:.1f}"
                                                    for name in detectors), file=sys.stderr, flush=True)  # fmt: skip
    return {"results": results, "default_alarm": alarm}


def table(seeds: Sequence[int], results: dict[str, list[Evaluation]], default_alarm: list[float]) -> str:
    kinds = [kind for kind in KINDS if any(kind in e.groups for runs in results.values() for e in runs)]
    columns = ["detector", "mean", *kinds, "per seed", "detected", "false alarms", "earliness", "us / reading (batch)"]
    lines = ["| " + " | ".join(columns) + " |", "|" + "|".join(" --- " for _ in columns) + "|"]
    for name, runs in results.items():
        overall = [r.score.normalised for r in runs]
        cells = [name, f"{np.mean(overall):.1f}", *(f"{np.mean([r.groups[k] for r in runs]):.1f}" for k in kinds),
                 " / ".join(f"{v:.1f}" for v in overall),
                 f"{sum(r.score.detected for r in runs)}/{sum(r.score.windows for r in runs)}",
                 str(sum(r.score.false_alarms for r in runs)),
                 f"{np.nanmean([r.score.earliness for r in runs]):.2f}",
                 f"{np.mean([r.seconds_per_reading for r in runs]) * 1e6:.1f}"]  # fmt: skip
        lines.append("| " + " | ".join(cells) + " |")
    if default_alarm:
        threshold = AlarmSettings().threshold
        lines.append(f"| neotaxis, alarm at {threshold} (untuned) | {np.mean(default_alarm):.1f} | "
                     + " | ".join("" for _ in kinds) + f" | {' / '.join(f'{v:.1f}' for v in default_alarm)} | | | | |")
    return "\n".join(lines)


def cost(seed: int = 0, readings: int = 2000) -> dict[str, float]:
    """Seconds per reading of one univariate stream, one reading at a time (and ``score_series``), round-robin."""
    stream = corpus(seed, 1, ("level_shift",))[0]
    values = stream.values[:readings, 0]
    rows = [{"value_0": float(v)} for v in values]
    detector = NoveltyDetector(dtype=torch.float32)
    detector.score_series(torch.tensor(values, dtype=torch.float32))  # warmed up, learning on
    stream_values = torch.tensor(values, dtype=torch.float32)
    models = {"hst": half_space_trees(seed)(), "loda": loda(seed)(), "gaussian": PerChannelGaussian()}
    for model in models.values():
        for x in rows[:300]:
            model.score_one(x)
            model.learn_one(x)
    counter = iter(range(1 << 62))

    def ours() -> object:
        return detector.update(float(values[next(counter) % len(values)]))

    def river(model: Any) -> object:
        x = rows[next(counter) % len(rows)]
        score = model.score_one(x)
        model.learn_one(x)
        return score

    cases = {"neotaxis update": ours, **{f"{name} score_one + learn_one": functools.partial(river, model)
                                          for name, model in models.items()}}  # fmt: skip
    timed = median_seconds(cases, calls=200, rounds=7, warmup=100)
    # recorded streams, whole series per call: the detector with each network, and the bare filters' sequence path
    steps = torch.rand(len(values), 1, 6, generator=torch.Generator().manual_seed(seed))
    filters = {name: NoveltyDetector(network=name, dtype=torch.float32).filter for name in ("gwr", "kmeans")}
    whole = {f"neotaxis score_series ({name}), per reading": functools.partial(
        NoveltyDetector(network=name, dtype=torch.float32).score_series, stream_values) for name in ("gwr", "kmeans")}
    whole |= {f"NoveltyFilter({name}).forward_sequence, per step": functools.partial(f.forward_sequence, steps)
              for name, f in filters.items()}  # fmt: skip
    stepped = NoveltyDetector(network="kmeans", dtype=torch.float32).filter
    whole["NoveltyFilter(kmeans) forward step by step, per step"] = lambda: [stepped(x) for x in steps]
    for name, seconds in median_seconds(whole, calls=1, rounds=3, warmup=1).items():
        timed[name] = seconds / len(values)
    return timed


def main(argv: Sequence[str] = ()) -> None:
    parser = argparse.ArgumentParser(prog="python -m benchmarks detection", description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--per-kind", type=int, default=4)
    parser.add_argument("--detector", action="append", choices=list(DETECTORS))
    parser.add_argument("--no-cost", action="store_true", help="skip the cost per reading")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--write", type=Path, metavar="DIR", help="also write each seed's corpus under DIR")
    parser.add_argument("--docs", type=Path, metavar="FILE",
                        help="also write the tables into FILE's benchmark block (docs/streams.md)")
    args = parser.parse_args(list(argv))
    torch.set_num_threads(1)
    detectors = args.detector or list(DETECTORS)
    found = quality(args.seeds, args.per_kind, detectors, args.write)
    timed = {} if args.no_cost else cost()
    if args.json:
        document = {"seeds": args.seeds, "per_kind": args.per_kind, "default_alarm": found["default_alarm"],
                    "results": {name: [e.as_json() for e in runs] for name, runs in found["results"].items()},
                    "us_per_reading": {name: seconds * 1e6 for name, seconds in timed.items()}}  # fmt: skip
        json.dump(document, sys.stdout, indent=1)
        print()
        return
    text = report(args.seeds, args.per_kind, found, timed)
    print(text)
    if args.docs is not None:
        write_docs(args.docs, text)


#: the lines around the benchmark's block in a Markdown file (``--docs``), which the command rewrites
DOCS_BEGIN = "<!-- detection benchmark: written by `python -m benchmarks.detection --docs FILE` -->"
DOCS_END = "<!-- end of the detection benchmark -->"


def report(seeds: Sequence[int], per_kind: int, found: dict[str, Any], timed: dict[str, float]) -> str:
    """The benchmark's Markdown: the quality table, then (if measured) the cost per reading and GWR's ratio."""
    lines = [(f"Seeds {', '.join(map(str, seeds))}, {len(KINDS)} kinds x {per_kind} streams per seed, torch "
             f"{torch.__version__}; normalised score (standard profile, each detector at its best threshold per seed), "
             "mean over the seeds; windows detected, false alarms and earliness over all seeds."), "",
             table(seeds, found["results"], found["default_alarm"])]  # fmt: skip
    if timed:
        lines += ["", "Time per reading (one stream, median of round-robin batches in one process, float32, one thread):",
                  "", "| case | us / reading |", "| --- | --- |"]  # fmt: skip
        for name, seconds in timed.items():
            lines.append(f"| {name} | {seconds * 1e6:.1f} |" if math.isfinite(seconds) else f"| {name} | - |")
        ratio = timed["NoveltyFilter(gwr).forward_sequence, per step"] / timed[
            "NoveltyFilter(kmeans).forward_sequence, per step"]
        by_step = timed["NoveltyFilter(gwr).forward_sequence, per step"] / timed[
            "NoveltyFilter(kmeans) forward step by step, per step"]
        lines += ["", (f"GWR's sequence path per step / K-means' sequence path: {ratio:.3g} (target <= 5: "
                      f"{'met' if ratio <= 5 else 'missed'}); / K-means step by step: {by_step:.3g}; 48 units, "
                      "6-dim inputs.")]  # fmt: skip
    return "\n".join(lines)


def write_docs(path: Path, text: str) -> None:
    """Replace the block between :data:`DOCS_BEGIN` and :data:`DOCS_END` in ``path`` with ``text``."""
    document = path.read_text(encoding="utf-8")
    start, end = document.find(DOCS_BEGIN), document.find(DOCS_END)
    if start < 0 or end < start:
        raise SystemExit(f"{path}: expected a block between the lines {DOCS_BEGIN!r} and {DOCS_END!r}")
    path.write_text(document[: start + len(DOCS_BEGIN)] + "\n\n" + text + "\n\n" + document[end:], encoding="utf-8")
    print(f"wrote the benchmark's block in {path}", file=sys.stderr)


if __name__ == "__main__":
    main(sys.argv[1:])
