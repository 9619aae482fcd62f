"""The filter every benchmark times, built three ways: neotorch, NumPy and plain Python, and the check that they agree.

The filter is the paper's: ``NoveltyFilter(RingSOM(units, dim, lr 0.25, radius 1), Habituation(tau 3.33,
alpha 1.05, recovery_tau 150, forgetting on, exact step))`` with ``filters`` independent copies. The NumPy and
plain-Python references implement it from the paper's equations (their own ring and habituation tables, not
neotorch's), so agreeing with them checks neotorch as well as timing it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt
import torch

from neotorch import Habituation, NoveltyFilter, RingSOM

LR, RADIUS = 0.25, 1
TAU, ALPHA, RECOVERY_TAU, Y0 = 3.33, 1.05, 150.0, 1.0

Array = npt.NDArray[Any]
Winners = npt.NDArray[np.intp]
Outcome = tuple[Array, Winners, npt.NDArray[np.bool_]]  # novelty, winner, new


def paper_filter(units: int, dim: int, filters: int, dtype: torch.dtype, *, seed: int = 0) -> NoveltyFilter:
    """The neotorch filter, weights drawn from ``torch.Generator().manual_seed(seed)``."""
    generator = torch.Generator().manual_seed(seed)
    return NoveltyFilter(
        RingSOM(units, dim, LR, radius=RADIUS, filters=filters, generator=generator, dtype=dtype),
        Habituation(units, tau=TAU, alpha=ALPHA, recovery_tau=RECOVERY_TAU, filters=filters, dtype=dtype),
    )


def ring_apart(units: int) -> npt.NDArray[np.intp]:
    """``(units, units)``: how many steps apart units ``k`` and ``i`` are on the ring."""
    apart = np.abs(np.arange(units)[:, None] - np.arange(units)[None, :])
    steps: npt.NDArray[np.intp] = np.minimum(apart, units - apart)
    return steps


def habituation_tables(units: int, dtype: type[np.floating]) -> tuple[Array, Array]:
    """``(decay, offset)`` ``(units, units)``: row ``k`` is the step ``y <- y * decay + offset`` when ``k`` wins.

    The winner follows the exact step of ``tau dy/dt = alpha (y0 - y) - 1``; the others recover with
    ``recovery_tau`` (``S = 0``).
    """
    winner_decay, rest_decay = math.exp(-ALPHA / TAU), math.exp(-ALPHA / RECOVERY_TAU)
    decay = np.full((units, units), rest_decay, dtype=dtype)
    np.fill_diagonal(decay, winner_decay)
    offset = np.full((units, units), Y0 * (1 - rest_decay), dtype=dtype)
    np.fill_diagonal(offset, (Y0 - 1 / ALPHA) * (1 - winner_decay))
    return decay, offset


class Reference(Protocol):
    """A reference filter, stepped in two halves so that a check can follow neotorch through rounding ties."""

    def distances(self, x: Array) -> tuple[Any, Array]: ...

    def learn(self, diff: Any, winner: Winners) -> Outcome: ...


class NumpyFilter:
    """The filter in NumPy, batched over a leading filter dimension like neotorch.

    ``sparse``: move only the winner's ``2 * RADIUS + 1`` ring rows (fancy indexing) instead of multiplying every
    row by its rate; the same arithmetic on the rows that move, cheaper when ``units x dim`` is large.
    """

    def __init__(self, weight: Array, *, sparse: bool = False) -> None:
        self.weight = weight.copy()
        filters, units, _ = weight.shape
        near = ring_apart(units) <= RADIUS
        self.rates = (LR * near)[:, :, None].astype(weight.dtype)
        self.moving = np.array([np.flatnonzero(row) for row in near])  # (units, 2 * RADIUS + 1)
        self.lr = weight.dtype.type(LR)
        self.decay, self.offset = habituation_tables(units, weight.dtype.type)
        self.efficacy = np.full((filters, units), Y0, dtype=weight.dtype)
        self.fired = np.zeros((filters, units), dtype=bool)
        self.rows = np.arange(filters)
        self.sparse = sparse

    def step(self, x: Array) -> Outcome:
        diff, d2 = self.distances(x)
        return self.learn(diff, d2.argmin(1))

    def distances(self, x: Array) -> tuple[Array, Array]:
        """``(x - w, ||x - w||^2)`` for every unit."""
        diff = x[:, None, :] - self.weight
        return diff, np.einsum("fud,fud->fu", diff, diff)

    def learn(self, diff: Array, winner: Winners) -> Outcome:
        """Report the winner's novelty and ``new`` flag, then learn and habituate."""
        novelty = self.efficacy[self.rows, winner]
        new = ~self.fired[self.rows, winner]
        self.fired[self.rows, winner] = True
        if self.sparse:
            rows, moving = self.rows[:, None], self.moving[winner]
            self.weight[rows, moving] += self.lr * diff[rows, moving]
        else:
            self.weight += self.rates[winner] * diff
        self.efficacy *= self.decay[winner]
        self.efficacy += self.offset[winner]
        return novelty, winner, new


class PythonFilter:
    """The filter in plain Python (lists of floats, ``math``), as someone would hand-write it without NumPy."""

    def __init__(self, weight: Array) -> None:
        self.weight: list[list[list[float]]] = weight.astype(float).tolist()
        units = weight.shape[1]
        self.moving = [[int(i) for i in np.flatnonzero(row)] for row in ring_apart(units) <= RADIUS]
        self.winner_decay, self.rest_decay = math.exp(-ALPHA / TAU), math.exp(-ALPHA / RECOVERY_TAU)
        self.winner_offset = (Y0 - 1 / ALPHA) * (1 - self.winner_decay)
        self.rest_offset = Y0 * (1 - self.rest_decay)
        self.efficacy = [[Y0] * units for _ in self.weight]
        self.fired = [[False] * units for _ in self.weight]

    def step(self, x: list[list[float]]) -> list[tuple[float, int, bool]]:
        """One step of every filter: ``(novelty, winner, new)`` per filter."""
        out = []
        for f, xf in enumerate(x):
            d2 = self._squared_distances(f, xf)
            out.append(self._learn(f, xf, d2.index(min(d2))))
        return out

    def distances(self, x: Array) -> tuple[Any, Array]:
        rows = x.tolist()
        return rows, np.array([self._squared_distances(f, xf) for f, xf in enumerate(rows)])

    def _squared_distances(self, f: int, x: list[float]) -> list[float]:
        return [sum((a - b) * (a - b) for a, b in zip(x, w, strict=True)) for w in self.weight[f]]

    def learn(self, diff: Any, winner: Winners) -> Outcome:
        out = [self._learn(f, diff[f], int(k)) for f, k in enumerate(winner)]
        return np.array([o[0] for o in out]), np.array([o[1] for o in out]), np.array([o[2] for o in out])

    def _learn(self, f: int, x: list[float], k: int) -> tuple[float, int, bool]:
        efficacy, fired = self.efficacy[f], self.fired[f]
        novelty, new = efficacy[k], not fired[k]
        fired[k] = True
        for i in self.moving[k]:
            w = self.weight[f][i]
            for j, a in enumerate(x):
                w[j] += LR * (a - w[j])
        rest_decay, rest_offset = self.rest_decay, self.rest_offset
        self.efficacy[f] = [y * rest_decay + rest_offset for y in efficacy]
        self.efficacy[f][k] = efficacy[k] * self.winner_decay + self.winner_offset
        return novelty, k, new


def check_same(
    name: str, ours: Callable[[torch.Tensor], tuple[torch.Tensor, ...]], reference: Reference, xs: Array
) -> int:
    """Raise SystemExit unless ``ours`` and ``reference`` agree on winners, ``new`` and novelty over ``xs``.

    ``xs`` is ``(T, filters, dim)`` float64; ``ours(x)`` returns ``(novelty, winner, new)`` for one step.
    Ring neighbours converge onto the winner's prototype, so some distances tie to within rounding, and the
    implementations sum the squared differences in different orders. Where the winners differ only between
    units whose reference distances agree to 1e-12 relative, the reference follows neotorch's choice; returns
    how many such ties there were.
    """
    ties = 0
    for t, x in enumerate(xs):
        novelty, winner, new = (value.numpy() for value in ours(torch.from_numpy(x))[:3])
        diff, d2 = reference.distances(x)
        own = d2.argmin(1)
        rows = np.arange(len(winner))
        if not np.all(np.isclose(d2[rows, winner], d2[rows, own], rtol=1e-12, atol=0)):
            raise SystemExit(f"{name}: neotorch and the reference choose different winners at step {t}")
        ties += int(np.sum(winner != own))
        ref_novelty, _, ref_new = reference.learn(diff, winner)
        if not (np.array_equal(new, ref_new) and np.allclose(novelty, ref_novelty, rtol=0, atol=1e-12)):
            raise SystemExit(f"{name}: neotorch and the reference disagree on novelty or new at step {t}")
    return ties


def uniform_stream(steps: int, filters: int, dim: int, *, seed: int, dtype: type[np.floating] = np.float64) -> Array:
    """``(steps, filters, dim)`` inputs, uniform on ``[0, 1)``: the filters keep meeting new inputs."""
    return np.random.default_rng(seed).random((steps, filters, dim)).astype(dtype)


def repeating_stream(steps: int, filters: int, dim: int, *, seed: int, patterns: int = 5) -> Array:
    """``(steps, filters, dim)``: each filter cycles through a few noisy patterns, changing every 25 steps, so
    its units settle and habituate as on the robot."""
    rng = np.random.default_rng(seed)
    centres = rng.random((filters, patterns, dim))
    which = (np.arange(steps) // 25) % patterns
    xs = centres[:, which].transpose(1, 0, 2) + rng.normal(0, 0.01, (steps, filters, dim))
    return np.asarray(xs, dtype=np.float64)
