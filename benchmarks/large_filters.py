"""Benchmark 4, large filters: 100 x 64 and 1000 x 512 (units x dim), B = 1 and 64, beside NumPy and MiniSom.

The paper's filter grown in size (a camera's feature vectors rather than six light readings), stepped through
the public API in float32 on uniform inputs. The NumPy reference runs it two ways, moving every row by its rate
(dense) and moving only the winner's three ring rows (sparse, the fast way to write it); both are checked in
float64 against neotorch before timing (same winners, ``new`` and novelty). MiniSom (``winner`` + ``update``,
a ``1 x units`` map, B = 1 only) runs its own algorithm, timed for its cost.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence

import numpy as np
import torch

from benchmarks import peers
from benchmarks.reference import NumpyFilter, check_same, paper_filter, uniform_stream
from benchmarks.report import Result, Target
from benchmarks.timing import cycling, median_seconds

SIZES = ((100, 64), (1000, 512))
BATCHES = (1, 64)
STEPS = 16


def run(quick: bool = False) -> Result:
    torch.set_num_threads(1)
    result = Result("large_filters", "units x dim filters, one step per call, float32",
                    ["units x dim", "B", "case", "us / call", "us / filter-step", "/ NumPy sparse"])  # fmt: skip
    checked = []
    for units, dim in SIZES:
        for sparse in (False, True):
            model = paper_filter(units, dim, 2, torch.float64)
            check_same("large_filters", model, NumpyFilter(model.clusterer.weight.numpy(), sparse=sparse),
                       uniform_stream(30 if quick else 100, 2, dim, seed=units))  # fmt: skip
        checked.append(f"{units} x {dim}")
        for batch in BATCHES:
            if (units, batch) == (1000, 64) and quick:
                continue
            xs32 = uniform_stream(STEPS, batch, dim, seed=batch, dtype=np.float32)
            model = paper_filter(units, dim, batch, torch.float32)
            weight = model.clusterer.weight.numpy()
            cases: dict[str, Callable[[], object]] = {"neotorch": cycling(model, torch.from_numpy(xs32))}
            for sparse in (False, True):
                cases[f"NumPy {'sparse' if sparse else 'dense'}"] = cycling(NumpyFilter(weight, sparse=sparse).step, xs32)
            if batch == 1:
                cases["MiniSom winner + update"] = peers.minisom_step(units, xs32[:, 0].astype(np.float64))
            cost = units * dim * batch
            calls = max(3, min(300, 3_000_000 // cost))
            timed = median_seconds(cases, calls=calls // (3 if quick else 1) or 1, rounds=5 if quick else 9,
                                   warmup=max(2, calls // 4))  # fmt: skip
            for label, seconds in timed.items():
                result.rows.append([f"{units} x {dim}", batch, label, seconds * 1e6, seconds * 1e6 / batch,
                                    seconds / timed["NumPy sparse"]])  # fmt: skip
            if (units, batch) == (1000, 1):
                result.targets.append(Target("1000 x 512 at B = 1: neotorch time / NumPy's (sparse)",
                                             timed["neotorch"] / timed["NumPy sparse"], 1.5))  # fmt: skip
    result.notes += [
        "torch threads 1; NumPy single-threaded (elementwise code and einsum without BLAS); MiniSom uses NumPy",
        (f"checked against both NumPy references in float64 ({', '.join(checked)}, 2 filters, "
        f"{30 if quick else 100} steps): same winners, new flags and novelty"),
    ] + (["quick: 1000 x 512 at B = 64 left out"] if quick else [])
    return result


def main(argv: Sequence[str] = ()) -> None:
    parser = argparse.ArgumentParser(prog="python -m benchmarks large_filters", description=__doc__)
    parser.add_argument("--quick", action="store_true")
    print(run(parser.parse_args(list(argv)).quick).text())


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])
