"""The shared timing helper: every case timed round-robin in one process after a warm-up, medians reported."""

from __future__ import annotations

import contextlib
import itertools
import statistics
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import AbstractContextManager
from typing import TypeVar

import torch

T = TypeVar("T")


def median_seconds(
    cases: Mapping[str, Callable[[], object]],
    *,
    calls: int = 500,
    rounds: int = 21,
    warmup: int = 200,
    around: Mapping[str, Callable[[], AbstractContextManager[object]]] | None = None,
) -> dict[str, float]:
    """Median seconds per call of each case.

    Each case is called ``warmup`` times first; then, ``rounds`` times, every case in turn is called ``calls``
    times in a row and timed. Interleaving the cases spreads slow phases of a shared machine over all of them,
    so compare cases only within one run (between processes the same case can move by 25%). ``around`` names,
    per case, a context (such as ``torch.no_grad``) entered once around each of its timed batches.
    """
    contexts = dict(around or {})

    def batch(name: str, count: int) -> float:
        case = cases[name]
        with contexts.get(name, contextlib.nullcontext)():
            start = time.perf_counter()
            for _ in range(count):
                case()
            return time.perf_counter() - start

    for name in cases:
        batch(name, warmup)
    samples: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(rounds):
        for name in cases:
            samples[name].append(batch(name, calls) / calls)
    return {name: statistics.median(values) for name, values in samples.items()}


def cycling(step: Callable[[T], object], items: Iterable[T]) -> Callable[[], object]:
    """A case for :func:`median_seconds`: each call steps on the next of ``items``, round and round."""
    inputs = itertools.cycle(items)
    return lambda: step(next(inputs))


@contextlib.contextmanager
def threads(count: int) -> Iterator[None]:
    """Run the block with ``count`` torch threads (intra-op), restoring the setting after it."""
    before = torch.get_num_threads()
    torch.set_num_threads(count)
    try:
        yield
    finally:
        torch.set_num_threads(before)
