"""Benchmark 3, a recorded stream: ``NoveltyFilter.forward_sequence`` over T = 10000 steps, B = 1 and 4 filters.

The paper's filter (12 units, 6-dim; :mod:`benchmarks.reference`) takes a recorded ``(T, B, 6)`` stream in one
call, beside a plain-Python loop of the same filter over the same stream (lists of floats, as someone would
write it without torch or NumPy) and beside ``T`` calls of the filter's ``forward``. Both are first checked in
float64: ``forward_sequence``'s winners, ``new`` flags and novelty must match the plain-Python filter's step by
step. Timed in float32 (the Python loop in float64, its only float), one thread, whole streams per call,
interleaved round-robin; reported per step of the stream.
"""

from __future__ import annotations

import argparse
import functools
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch

from benchmarks.reference import PythonFilter, check_same, paper_filter, repeating_stream
from benchmarks.report import Result, Target
from benchmarks.timing import median_seconds

UNITS, DIM = 12, 6


def check_sequence(filters: int, steps: int) -> int:
    """Raise SystemExit unless ``forward_sequence`` agrees with the plain-Python filter; returns rounding ties."""
    model = paper_filter(UNITS, DIM, filters, torch.float64)
    reference = PythonFilter(model.clusterer.weight.numpy())
    xs = repeating_stream(steps, filters, DIM, seed=filters)
    results = iter(zip(*model.forward_sequence(torch.from_numpy(xs)), strict=True))
    return check_same("sequence", lambda x: next(results), reference, xs)


def _each(step: Callable[[Any], object], inputs: Sequence[Any]) -> None:
    for x in inputs:
        step(x)


def run(quick: bool = False) -> Result:
    steps = 2000 if quick else 10000
    ties = sum(check_sequence(filters, 2000 if quick else 5000) for filters in (1, 4))
    result = Result("sequence", f"forward_sequence over a recorded stream of T = {steps} steps, float32",
                    ["B", "case", "us / step", "us / filter-step", "/ plain Python"])  # fmt: skip
    torch.set_num_threads(1)
    for filters in (1, 4):
        xs = repeating_stream(steps, filters, DIM, seed=10 + filters)
        model = paper_filter(UNITS, DIM, filters, torch.float32)
        stepped = paper_filter(UNITS, DIM, filters, torch.float32)
        python = PythonFilter(model.clusterer.weight.numpy())
        stream = torch.from_numpy(xs.astype(np.float32))
        rows = xs.tolist()
        cases: dict[str, Callable[[], object]] = {
            "forward_sequence": functools.partial(model.forward_sequence, stream),
            "forward, once per step": functools.partial(_each, stepped, list(stream)),
            "plain-Python loop": functools.partial(_each, python.step, rows),
        }
        timed = median_seconds(cases, calls=1, rounds=3 if quick else 5, warmup=1)
        baseline = timed["plain-Python loop"]
        for label, seconds in timed.items():
            per_step = seconds / steps * 1e6
            result.rows.append([filters, label, per_step, per_step / filters, seconds / baseline])
        if filters == 1:
            result.targets.append(Target("forward_sequence at B = 1, time per step / plain-Python loop's",
                                         timed["forward_sequence"] / baseline, 2.0))  # fmt: skip
    result.notes += [
        "torch threads 1; the plain-Python loop is single-threaded by nature",
        (f"forward_sequence checked against the plain-Python filter in float64 (B = 1 and 4, "
        f"{2000 if quick else 5000} steps): same winners, new flags and novelty ({ties} rounding ties)"),
        "eager torch, no compile step (forward_sequence's chunked path: the clusterer over a chunk, then the synapses)",
    ]
    return result


def main(argv: Sequence[str] = ()) -> None:
    parser = argparse.ArgumentParser(prog="python -m benchmarks sequence", description=__doc__)
    parser.add_argument("--quick", action="store_true")
    print(run(parser.parse_args(list(argv)).quick).text())


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])
