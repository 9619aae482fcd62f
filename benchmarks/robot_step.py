"""The robot's per-cycle step: four lag vectors and four novelty filters, neotorch against plain NumPy.

Per sensor: ``LagVector(6)`` feeding ``NoveltyFilter(RingSOM(12 units, 6-dim, lr 0.25, radius 1),
Habituation(tau 3.33, alpha 1.05, recovery_tau 150, forgetting on, exact step))``, the four sensors as one call
with ``filters=4``. The NumPy reference implements the same filter from the paper's equations (its own ring
table and habituation coefficients, not neotorch's) and is first checked, in float64, to give the same winners,
``new`` flags and novelty on a stream of simulated light readings. Timings are in float32, one thread.
"""

from __future__ import annotations

import argparse
import itertools
import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import torch

from benchmarks.timing import median_seconds
from neotorch import Habituation, LagVector, NoveltyFilter, RingSOM

SENSORS = 4
UNITS = 12
LENGTH = 6
LR = 0.25
TAU, ALPHA, RECOVERY_TAU, Y0 = 3.33, 1.05, 150.0, 1.0

Array = npt.NDArray[np.float64]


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


class NumpyRobotFilter:
    """The same four-sensor filter in plain NumPy: the reference."""

    def __init__(self, weight: Array) -> None:
        self.weight = weight.copy()
        filters, units, _ = weight.shape
        apart = np.abs(np.arange(units)[:, None] - np.arange(units)[None, :])
        ring = np.minimum(apart, units - apart) <= 1
        self.rates = (LR * ring)[:, :, None].astype(weight.dtype)
        winner_decay, rest_decay = math.exp(-ALPHA / TAU), math.exp(-ALPHA / RECOVERY_TAU)
        self.decay = np.full((units, units), rest_decay, dtype=weight.dtype)
        np.fill_diagonal(self.decay, winner_decay)
        self.offset = np.full((units, units), Y0 * (1 - rest_decay), dtype=weight.dtype)
        np.fill_diagonal(self.offset, (Y0 - 1 / ALPHA) * (1 - winner_decay))
        self.efficacy = np.full((filters, units), Y0, dtype=weight.dtype)
        self.fired = np.zeros((filters, units), dtype=bool)
        self.window = np.zeros((filters, LENGTH), dtype=weight.dtype)
        self.primed = False
        self.rows = np.arange(filters)

    def step(self, reading: Array) -> tuple[Array, npt.NDArray[np.intp], npt.NDArray[np.bool_]]:
        diff, d2 = self.distances(reading)
        return self.learn(diff, d2.argmin(1))

    def distances(self, reading: Array) -> tuple[Array, Array]:
        """Push ``reading`` into the lag vectors; ``(x - w, ||x - w||^2)`` for every unit."""
        if self.primed:
            self.window = np.concatenate((reading[:, None], self.window[:, :-1]), axis=1)
        else:
            self.window = np.repeat(reading[:, None], LENGTH, axis=1)
            self.primed = True
        diff = self.window[:, None, :] - self.weight
        return diff, np.einsum("fud,fud->fu", diff, diff)

    def learn(
        self, diff: Array, winner: npt.NDArray[np.intp]
    ) -> tuple[Array, npt.NDArray[np.intp], npt.NDArray[np.bool_]]:
        """Report the winner's novelty and ``new`` flag, then learn and habituate."""
        novelty = self.efficacy[self.rows, winner]
        new = ~self.fired[self.rows, winner]
        self.fired[self.rows, winner] = True
        self.weight += self.rates[winner] * diff
        self.efficacy *= self.decay[winner]
        self.efficacy += self.offset[winner]
        return novelty, winner, new


class TorchRobotFilter:
    """The four-sensor filter built from neotorch modules."""

    def __init__(self, filters: int, dtype: torch.dtype, *, validate: bool) -> None:
        generator = torch.Generator().manual_seed(0)
        self.lag = LagVector(LENGTH, filters, dtype=dtype)
        self.filter = NoveltyFilter(
            RingSOM(UNITS, LENGTH, LR, radius=1, filters=filters, generator=generator, dtype=dtype),
            Habituation(UNITS, tau=TAU, alpha=ALPHA, recovery_tau=RECOVERY_TAU, filters=filters, dtype=dtype),
        )
        self.validate = validate

    def step(self, reading: torch.Tensor) -> object:
        return self.filter(self.lag(reading, validate=self.validate), validate=self.validate)


def check_same_filter(steps: int = 3000) -> int:
    """Raise SystemExit unless neotorch and the reference agree step by step, in float64.

    Ring neighbours converge onto the winner's prototype, so some distances tie to within rounding, and the
    two implementations sum the six squared differences in different orders. Where the winners differ only
    between units whose reference distances agree to 1e-12 relative, the reference follows neotorch's choice;
    returns how many such ties there were.
    """
    readings = light_readings(steps, seed=1)
    ours = TorchRobotFilter(SENSORS, torch.float64, validate=True)
    reference = NumpyRobotFilter(ours.filter.clusterer.weight.numpy())
    ties = 0
    for t, reading in enumerate(readings):
        result = ours.step(torch.from_numpy(reading))
        assert isinstance(result, tuple)
        diff, d2 = reference.distances(reading)
        winner = result[1].numpy()
        own = d2.argmin(1)
        rows = reference.rows
        tied = np.isclose(d2[rows, winner], d2[rows, own], rtol=1e-12, atol=0)
        if not np.all(tied):
            raise SystemExit(f"robot_step: neotorch and the NumPy reference choose different winners at step {t}")
        ties += int(np.sum(winner != own))
        novelty, _, new = reference.learn(diff, winner)
        if not (np.array_equal(result[2].numpy(), new) and np.allclose(result[0].numpy(), novelty, rtol=0, atol=1e-12)):
            raise SystemExit(f"robot_step: neotorch and the NumPy reference disagree at step {t}")
    return ties


def main(argv: Sequence[str] = ()) -> None:
    """Check against the reference, then print the timing table (no flags of its own)."""
    argparse.ArgumentParser(prog="python -m benchmarks robot_step", description=__doc__).parse_args(list(argv))
    torch.set_num_threads(1)
    ties = check_same_filter()
    readings = light_readings(4096, seed=2).astype(np.float32)
    cases = {}
    for filters in (SENSORS, 1):
        stream = [torch.from_numpy(r[:filters].copy()) for r in readings]
        for validate in (True, False):
            model = TorchRobotFilter(filters, torch.float32, validate=validate)
            inputs = itertools.cycle(stream)
            label = f"neotorch, {filters} filter{'s' if filters > 1 else ''}, validate={validate}"
            cases[label, filters] = lambda model=model, inputs=inputs: model.step(next(inputs))
        reference = NumpyRobotFilter(TorchRobotFilter(filters, torch.float32, validate=False)
                                     .filter.clusterer.weight.numpy().astype(np.float32))
        rows = itertools.cycle([r[:filters].copy() for r in readings])
        label = f"NumPy reference, {filters} filter{'s' if filters > 1 else ''}"
        cases[label, filters] = lambda reference=reference, rows=rows: reference.step(next(rows))
    # every case twice, interleaved: called with grad mode on, and inside one torch.no_grad() per batch of
    # calls, as an agent loop runs (the modules then skip entering no_grad themselves)
    plain = {label: case for (label, _), case in cases.items()}
    timed = median_seconds(
        {**plain, **{f"{label} (no_grad)": case for label, case in plain.items()}},
        around={f"{label} (no_grad)": torch.no_grad for label in plain},
    )
    grad_on = {label: timed[label] for label in plain}
    grad_off = {label: timed[f"{label} (no_grad)"] for label in plain}
    print(f"robot_step: LagVector({LENGTH}) + NoveltyFilter(RingSOM({UNITS} units, {LENGTH}-dim), Habituation), "
          f"torch {torch.__version__}, NumPy {np.__version__}, 1 thread")
    print(f"checked against the reference over 3000 steps, float64: same winners, new flags and novelty "
          f"({ties} winners decided by rounding between tied units)")
    print("microseconds, medians of round-robin rounds; called with grad mode on, and inside one torch.no_grad()")
    print(f"{'case':<40} {'per call':>9} {'per sample':>11} {'no_grad: call':>14} {'per sample':>11}")
    for label, filters in cases:
        on, off = grad_on[label] * 1e6, grad_off[label] * 1e6
        print(f"{label:<40} {on:>9.2f} {on / filters:>11.2f} {off:>14.2f} {off / filters:>11.2f}")
