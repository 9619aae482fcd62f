"""Benchmark 1, the robot's per-cycle step: four lag vectors and four novelty filters, beside NumPy and the peers.

Per sensor: ``LagVector(6)`` feeding the paper's filter (:func:`benchmarks.reference.paper_filter`, 12 units,
6-dim), the four sensors as one call with ``filters=4``, through the public API with input checks on (the path
users write), and the same without checks. The NumPy reference implements the same lag vectors and filter from
the paper's equations and is first checked, in float64, to give the same winners, ``new`` flags and novelty on
a stream of simulated light readings. The peers (MiniSom ``winner`` + ``update``, River ``KMeans`` and
``HalfSpaceTrees``) step one sensor's lag vectors, one sample per call. Timings are in float32, one thread,
every case called with grad mode on and again inside one ``torch.no_grad()`` per batch of calls (as an agent
loop runs), all interleaved round-robin.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence

import numpy as np
import torch

from benchmarks import peers
from benchmarks.reference import Array, NumpyFilter, check_same, paper_filter
from benchmarks.report import Result, Target
from benchmarks.timing import cycling, median_seconds
from neotorch import LagVector, NoveltyFilter, NoveltyResult

SENSORS = 4
UNITS = 12
LENGTH = 6
CHECK_STEPS = 3000



def light_readings(steps: int, seed: int = 0) -> Array:
    """``(steps, SENSORS)`` readings in [0, 1] (8-bit counts / 255): each sensor sees darkness, a constant
    light, a slow (4 on / 4 off) or a fast (2 / 2) flashing light, changing every 150 steps, plus noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(steps)
    out = np.empty((steps, SENSORS))
    for sensor in range(SENSORS):
        kinds = rng.integers(0, 4, size=steps // 150 + 1)[t // 150]
        flash = np.where(kinds == 2, (t // 4) % 2 == 0, (t // 2) % 2 == 0)
        lit = np.where(kinds == 0, False, np.where(kinds == 1, True, flash))
        out[:, sensor] = np.where(lit, 0.9, 0.1) + rng.normal(0, 0.01, steps)
    return np.clip(np.round(out * 255), 0, 255) / 255


class NumpyRobotFilter(NumpyFilter):
    """The reference filter behind NumPy lag vectors (newest reading first, primed with the first reading)."""

    def __init__(self, weight: Array) -> None:
        super().__init__(weight)
        self.window = np.zeros((weight.shape[0], LENGTH), dtype=weight.dtype)
        self.primed = False

    def distances(self, reading: Array) -> tuple[Array, Array]:
        """Push ``reading`` ``(filters,)`` into the lag vectors; ``(x - w, ||x - w||^2)`` for every unit."""
        if self.primed:
            self.window = np.concatenate((reading[:, None], self.window[:, :-1]), axis=1)
        else:
            self.window = np.repeat(reading[:, None], LENGTH, axis=1)
            self.primed = True
        return super().distances(self.window)


class TorchRobotFilter:
    """The four-sensor filter built from neotorch modules, stepped through their public calls."""

    def __init__(self, filters: int, dtype: torch.dtype, *, validate: bool) -> None:
        self.lag = LagVector(LENGTH, filters, dtype=dtype)
        self.filter: NoveltyFilter = paper_filter(UNITS, LENGTH, filters, dtype)
        self.validate = validate

    def step(self, reading: torch.Tensor) -> NoveltyResult:
        result: NoveltyResult = self.filter(self.lag(reading, validate=self.validate), validate=self.validate)
        return result


def check_same_filter(steps: int = CHECK_STEPS) -> int:
    """Raise SystemExit unless neotorch and the reference agree step by step, in float64; returns the ties
    decided by rounding (see :func:`benchmarks.reference.check_same`)."""
    ours = TorchRobotFilter(SENSORS, torch.float64, validate=True)
    reference = NumpyRobotFilter(ours.filter.clusterer.weight.numpy())
    return check_same("robot_step", ours.step, reference, light_readings(steps, seed=1))


def run(quick: bool = False) -> Result:
    """Check against the reference, then time every case; the table is per call and per sample."""
    torch.set_num_threads(1)
    ties = check_same_filter(1000 if quick else CHECK_STEPS)
    readings = light_readings(4096, seed=2).astype(np.float32)
    cases: dict[str, Callable[[], object]] = {}
    samples: dict[str, int] = {}
    for filters in (SENSORS, 1):
        plural = "s" if filters > 1 else ""
        stream = [torch.from_numpy(r[:filters].copy()) for r in readings]
        for validate in (True, False):
            model = TorchRobotFilter(filters, torch.float32, validate=validate)
            label = f"neotorch, {filters} filter{plural}, {'checked' if validate else 'bare (validate=False)'}"
            cases[label] = cycling(model.step, stream)
            samples[label] = filters
        weight = TorchRobotFilter(filters, torch.float32, validate=False).filter.clusterer.weight.numpy()
        label = f"NumPy reference, {filters} filter{plural}"
        cases[label] = cycling(NumpyRobotFilter(weight).step, [r[:filters].copy() for r in readings])
        samples[label] = filters
    lags = np.stack([np.roll(readings[:, 0], k) for k in range(LENGTH)], axis=1)  # one sensor's lag vectors
    peer_cases = {
        "MiniSom 1x12 winner + update": peers.minisom_step(UNITS, lags.astype(np.float64)),
        "River KMeans(12) learn_one + predict_one": peers.river_kmeans_step(UNITS, lags),
        "River HalfSpaceTrees score_one + learn_one": peers.river_half_space_trees_step(lags),
    }
    calls, rounds = (200, 7) if quick else (500, 21)
    timed = median_seconds(
        {**cases, **{f"{label} (no_grad)": case for label, case in cases.items()}, **peer_cases},
        calls=calls, rounds=rounds, warmup=200,
        around={f"{label} (no_grad)": torch.no_grad for label in cases},
    )  # fmt: skip
    result = Result(
        "robot_step",
        f"LagVector({LENGTH}) + NoveltyFilter(RingSOM({UNITS} units, {LENGTH}-dim), Habituation), float32",
        ["case", "us / call", "us / sample", "no_grad: us / call", "no_grad: us / sample"],
    )
    for label, case_samples in samples.items():
        on, off = timed[label] * 1e6, timed[f"{label} (no_grad)"] * 1e6
        result.rows.append([label, on, on / case_samples, off, off / case_samples])
    for label in peer_cases:
        result.rows.append([label, timed[label] * 1e6, timed[label] * 1e6, "", ""])
    fastest = min(peer_cases, key=timed.__getitem__)
    ours = timed[f"neotorch, {SENSORS} filters, checked"] / SENSORS
    result.notes += [
        "torch threads 1; NumPy and the peers single-threaded (elementwise and pure-Python code)",
        (f"checked against the NumPy reference over {1000 if quick else CHECK_STEPS} steps in float64: same winners, "
        f"new flags and novelty ({ties} winners decided by rounding between tied units)"),
        (f"medians of {rounds} round-robin rounds of {calls} calls; 'no_grad': the calls run inside one "
        "torch.no_grad() per batch of calls"),
        f"fastest peer: {fastest}, {timed[fastest] * 1e6:.1f} us / sample",
    ]
    result.targets.append(Target(f"neotorch {SENSORS}-filter step (checked, public API) per sample / fastest peer",
                                 ours / timed[fastest], 0.5, aim=0.3))  # fmt: skip
    return result


def main(argv: Sequence[str] = ()) -> None:
    """Print the table (``--quick``: fewer rounds)."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks robot_step", description=__doc__)
    parser.add_argument("--quick", action="store_true")
    print(run(parser.parse_args(list(argv)).quick).text())


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])
