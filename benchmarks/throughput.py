"""Benchmark 2, batched throughput: B = 1024, 16384 and 131072 paper-size filters in one call, beside NumPy.

Each case steps ``B`` independent copies of the paper's filter (12 units, 6-dim inputs; see
:mod:`benchmarks.reference`) on inputs that cycle through a few noisy patterns per filter, in float32, and
reports million filter-steps (samples) per second, for 1 and 2 torch threads. The NumPy reference is the same
filter batched the same way (its elementwise code runs on one thread whatever the setting). Before timing, both
are checked in float64 on a smaller batch to choose the same winners and report the same novelty. Where a CUDA
device is present the same cases also run on it (synchronised before each timing ends). In a full run,
``torch.compile`` of the step at B = 16384 is timed beside them, its compile time reported separately.
"""

from __future__ import annotations

import argparse
import contextlib
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import AbstractContextManager
from functools import partial

import numpy as np
import torch

from benchmarks.reference import NumpyFilter, check_same, paper_filter, repeating_stream
from benchmarks.report import Result, Target
from benchmarks.timing import cycling, median_seconds, threads

UNITS, DIM = 12, 6
BATCHES = (1024, 16384, 131072)
STEPS = 8  # distinct inputs cycled through per case
COMPILED_AT = 16384  # the batch size with a torch.compile case (full runs only)


def _torch_case(batch: int, device: str) -> Callable[[], object]:
    model = paper_filter(UNITS, DIM, batch, torch.float32).to(device)
    xs = torch.from_numpy(repeating_stream(STEPS, batch, DIM, seed=batch).astype(np.float32)).to(device)
    if device == "cpu":
        return cycling(model, xs)

    def step(x: torch.Tensor) -> object:
        out = model(x)
        torch.cuda.synchronize()
        return out

    return cycling(step, xs)


def _numpy_case(batch: int) -> Callable[[], object]:
    weight = paper_filter(UNITS, DIM, batch, torch.float32).clusterer.weight.numpy()
    return cycling(NumpyFilter(weight).step, repeating_stream(STEPS, batch, DIM, seed=batch).astype(np.float32))


def _compiled_case(batch: int) -> tuple[Callable[[], object], float]:
    """``torch.compile`` of the filter's bare step (inductor, static shapes), and its compile time in seconds."""
    model = paper_filter(UNITS, DIM, batch, torch.float32)
    xs = torch.from_numpy(repeating_stream(STEPS, batch, DIM, seed=batch).astype(np.float32))
    compiled = torch.compile(model._step, dynamic=False)
    start = time.perf_counter()
    with torch.no_grad():
        compiled(xs[0])
    return cycling(compiled, xs), time.perf_counter() - start


def run(quick: bool = False) -> Result:
    """Check on 256 filters, then time every batch size with 1 and 2 threads (quick: the two smaller ones)."""
    check_filters, check_steps = 256, 200 if quick else 500
    model = paper_filter(UNITS, DIM, check_filters, torch.float64)
    ties = check_same("throughput", model, NumpyFilter(model.clusterer.weight.numpy()),
                      repeating_stream(check_steps, check_filters, DIM, seed=3))  # fmt: skip
    result = Result("throughput", f"B paper-size filters ({UNITS} units, {DIM}-dim) per call, float32",
                    ["B", "case", "torch threads", "M samples/s", "/ NumPy"])  # fmt: skip
    compile_notes = []
    torch.set_num_threads(1)
    for batch in BATCHES[:2] if quick else BATCHES:
        cases: dict[str, Callable[[], object]] = {"NumPy reference": _numpy_case(batch)}
        around: dict[str, Callable[[], AbstractContextManager[object]]] = {}
        thread_counts = {"NumPy reference": "-"}
        for count in (1, 2):
            label = f"neotorch eager, {count} thread{'s' if count > 1 else ''}"
            cases[label], around[label], thread_counts[label] = _torch_case(batch, "cpu"), partial(threads, count), str(count)
        if torch.cuda.is_available():
            cases["neotorch eager, CUDA"], thread_counts["neotorch eager, CUDA"] = _torch_case(batch, "cuda"), "-"
        if batch == COMPILED_AT and not quick:
            step, seconds = _compiled_case(batch)
            compile_notes.append(f"torch.compile of the step at B = {batch}: {seconds:.1f} s to compile (first "
                                 "call), timed separately from the steady state below; not a neotorch fast path: "
                                 "inductor fuses the multiply-adds, so novelty differs from eager in the last bit")  # fmt: skip
            for count in (1, 2):
                label = f"torch.compile(step), {count} thread{'s' if count > 1 else ''}"
                cases[label], thread_counts[label] = step, str(count)
                around[label] = partial(_compiled_context, count)
        calls = max(2, (256 if quick else 2048) // (batch // 256))
        timed = median_seconds(cases, calls=calls, rounds=5 if quick else 9, warmup=max(2, calls // 4), around=around)
        reference = timed["NumPy reference"]
        for label, seconds in timed.items():
            result.rows.append([batch, label, thread_counts[label], batch / seconds / 1e6, reference / seconds])
        if batch == 16384:
            result.targets.append(Target("B = 16384, 2 threads: neotorch eager throughput / NumPy's",
                                         reference / timed["neotorch eager, 2 threads"], 1.5, at_least=True))  # fmt: skip
    result.notes += [
        (f"checked against the NumPy reference on {check_filters} filters over {check_steps} steps in float64: "
         f"same winners, new flags and novelty ({ties} winners decided by rounding between tied units)"),
        "NumPy reference: single-threaded elementwise code; all cases of one B interleaved round-robin",
        "inputs cycle through 8 steps of a per-filter pattern stream; eager torch through the public API",
        *compile_notes,
    ]
    return result


@contextlib.contextmanager
def _compiled_context(count: int) -> Iterator[None]:
    with threads(count), torch.no_grad():
        yield


def main(argv: Sequence[str] = ()) -> None:
    parser = argparse.ArgumentParser(prog="python -m benchmarks throughput", description=__doc__)
    parser.add_argument("--quick", action="store_true")
    print(run(parser.parse_args(list(argv)).quick).text())


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])
