"""The shared timing helper: every case timed round-robin in one process after a warm-up, medians reported."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Mapping


def median_seconds(
    cases: Mapping[str, Callable[[], object]], *, calls: int = 500, rounds: int = 21, warmup: int = 200
) -> dict[str, float]:
    """Median seconds per call of each case.

    Each case is called ``warmup`` times first; then, ``rounds`` times, every case in turn is called ``calls``
    times in a row and timed. Interleaving the cases spreads slow phases of a shared machine over all of them,
    so compare cases only within one run (between processes the same case can move by 25%).
    """
    for case in cases.values():
        for _ in range(warmup):
            case()
    samples: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(rounds):
        for name, case in cases.items():
            start = time.perf_counter()
            for _ in range(calls):
                case()
            samples[name].append((time.perf_counter() - start) / calls)
    return {name: statistics.median(values) for name, values in samples.items()}

