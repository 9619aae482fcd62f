"""Emulated time locked to the wall clock: never ahead of it, with the headroom measured.

At ``speed`` 1 the emulation may reach emulated time ``speed x (wall time since start)`` and no
further, so frames never leave faster than the line would carry them. The headroom is how many times
faster than real time the emulator could have run: emulated seconds advanced divided by the wall
seconds spent computing them (waits in WAI are skipped, so an idle firmware costs almost nothing).

>>> ticks = iter([0.0, 0.5, 0.5, 0.6])
>>> pacer = Pacer(speed=2.0, clock=lambda: next(ticks))
>>> pacer.allowed()          # wall 0.5 s at speed 2
1.0
>>> with pacer.busy(emulated=1.0): pass
>>> pacer.headroom()         # 1 emulated second in 0.1 wall seconds
10.0
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager


class Pacer:
    """Locks emulated time to ``clock`` at ``speed`` and measures the headroom.

    Args:
        speed: emulated seconds per wall second (1: real time; larger for tests), > 0.
        clock: monotonic wall clock in seconds (``time.monotonic``).
    """

    def __init__(self, speed: float = 1.0, clock: Callable[[], float] = time.monotonic) -> None:
        if not speed > 0:
            raise ValueError(f"speed must be > 0, got {speed!r}")
        self.speed = speed
        self.clock = clock
        self._start = clock()
        self._busy = 0.0
        self._emulated = 0.0

    def allowed(self) -> float:
        """The emulated time the emulation may run up to now."""
        return (self.clock() - self._start) * self.speed

    @contextmanager
    def busy(self, emulated: float) -> Iterator[None]:
        """Time the enclosed work, which advances emulated time by ``emulated`` seconds."""
        began = self.clock()
        yield
        self._busy += self.clock() - began
        self._emulated += emulated

    def headroom(self) -> float:
        """Emulated seconds per busy wall second so far (inf before any busy time)."""
        return self._emulated / self._busy if self._busy > 0 else float("inf")
