"""Benchmark 2, batched throughput: B = 1024, 16384 and 131072 paper-size filters in one call, beside NumPy.

Each case steps ``B`` independent copies of the paper's filter (12 units, 6-dim inputs; see
:mod:`benchmarks.reference`) on inputs that cycle through a few noisy patterns per filter, in float32, and
reports million filter-steps (samples) per second, for 1 and 2 torch threads. The NumPy reference is the same
filter batched the same way (its elementwise code runs on one thread whatever the setting). Before timing, both
are checked in float64 on a smaller batch to choose the same winners and report the same novelty. Where a CUDA
device is present the same cases also run on it (synchronised before each timing ends).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence

import numpy as np
import torch

from benchmarks.reference import NumpyFilter, check_same, paper_filter, repeating_stream
from benchmarks.report import Result, Target
from benchmarks.timing import cycling, median_seconds

UNITS, DIM = 12, 6
BATCHES = (1024, 16384, 131072)
STEPS = 8  # distinct inputs cycled through per case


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


def run(quick: bool = False) -> Result:
    """Check on 256 filters, then time every batch size with 1 and 2 threads (quick: the two smaller ones)."""
    check_filters, check_steps = 256, 200 if quick else 500
    model = paper_filter(UNITS, DIM, check_filters, torch.float64)
    ties = check_same("throughput", model, NumpyFilter(model.clusterer.weight.numpy()),
                      repeating_stream(check_steps, check_filters, DIM, seed=3))  # fmt: skip
    batches = BATCHES[:2] if quick else BATCHES
    result = Result("throughput", f"B paper-size filters ({UNITS} units, {DIM}-dim) per call, float32",
                    ["B", "device", "threads", "neotorch M samples/s", "NumPy M samples/s", "neotorch / NumPy"])  # fmt: skip
    devices = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])
    for batch in batches:
        calls = max(2, (256 if quick else 2048) // (batch // 256))
        rounds = 5 if quick else 9
        numpy_case = _numpy_case(batch)
        for threads in (1, 2):
            torch.set_num_threads(threads)
            cases = {"numpy": numpy_case, **{device: _torch_case(batch, device) for device in devices}}
            if threads == 2:  # the NumPy code is single-threaded: time it once per batch size
                cases.pop("numpy")
            timed = median_seconds(cases, calls=calls, rounds=rounds, warmup=max(2, calls // 4))
            if "numpy" in timed:
                reference = timed["numpy"]
            for device in devices:
                if device == "cuda" and threads == 2:
                    continue
                rate = batch / timed[device] / 1e6
                result.rows.append([batch, device, threads if device == "cpu" else "-", rate,
                                    batch / reference / 1e6, reference / timed[device]])  # fmt: skip
                if (batch, device, threads) == (16384, "cpu", 2):
                    result.targets.append(Target("B = 16384, 2 threads: neotorch throughput / NumPy's",
                                                 reference / timed[device], 1.5, at_least=True))  # fmt: skip
    torch.set_num_threads(1)
    result.notes += [
        (f"checked against the NumPy reference on {check_filters} filters over {check_steps} steps in float64: "
        f"same winners, new flags and novelty ({ties} winners decided by rounding between tied units)"),
        ("NumPy reference: single-threaded elementwise code, timed with the 1-thread cases and reused for the "
        "2-thread ratio"),
        "inputs cycle through 8 steps of a per-filter pattern stream; no compile: eager torch only",
    ]
    return result


def main(argv: Sequence[str] = ()) -> None:
    parser = argparse.ArgumentParser(prog="python -m benchmarks throughput", description=__doc__)
    parser.add_argument("--quick", action="store_true")
    print(run(parser.parse_args(list(argv)).quick).text())


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])
