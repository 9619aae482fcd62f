"""The emulated serial robot's front: the line, its pacing, robot time at ``--speed``, faults, recording.

:class:`Emulator` runs a :class:`~bridge.emulator.backend.RobotBackend` behind an
:class:`~bridge.emulator.transport.End`. Robot time is ``speed`` times the wall-clock time since
start, so the sample period, the watchdog and the byte pacing all speed up together and nothing on
the wire shows the speed. Each turn of the loop:

1. host bytes that arrived go, after the host-to-robot faults, to the backend at the robot time now;
2. the backend runs to now; what it sent is recorded (before faults), then passes the robot-to-host
   faults into the :class:`~bridge.emulator.pacing.Pacer`;
3. the bytes due by now are written to the line;
4. every ``disconnect`` seconds of robot time the end is closed and reopened, and bytes still queued
   are lost (once, after a stall that spanned several periods);
5. it waits for host bytes, or the next byte due, or at most 10 ms of robot time (5 ms of wall time):
   the robot's frames are stamped at their sampling instants whatever the wait, which only bounds
   how late an idle robot notices that an instant has come.
"""

from __future__ import annotations

import select
import time
from collections.abc import Callable

from bridge.emulator.backend import RobotBackend
from bridge.emulator.faults import FaultInjector, FaultSpec
from bridge.emulator.pacing import Pacer
from bridge.emulator.recorder import Recorder
from bridge.emulator.transport import End

__all__ = ["MAX_SPEED", "Emulator", "check_speed"]

_MAX_WAIT_WALL_S = 0.005
_MAX_WAIT_ROBOT_S = 0.01


#: the fastest robot time the emulator runs: robot seconds per wall-clock second. Each turn of the loop catches
#: up on every sampling instant since the last, so at far higher speeds one turn holds a burst of thousands of
#: samples and the emulator stops answering (signals included) until it has worked through them.
MAX_SPEED = 1000.0


def check_speed(speed: float) -> float:
    """``speed`` (robot seconds per wall-clock second) if it is a positive number up to :data:`MAX_SPEED`.

    >>> check_speed(float("inf"))
    Traceback (most recent call last):
    ...
    ValueError: --speed: expected a positive finite number up to 1000, got inf

    Raises:
        ValueError: it is not.
    """
    if not (0 < speed <= MAX_SPEED):
        raise ValueError(f"--speed: expected a positive finite number up to {MAX_SPEED:g}, got {speed}")
    return speed


class Emulator:
    """A robot backend on an emulated line.

    Args:
        backend: the robot behind the line.
        end: the emulator's end of the line.
        baudrate: line speed for pacing the robot's bytes (robot time).
        speed: robot seconds per wall-clock second (1: real time).
        faults: what goes wrong on the line.
        seed: seeds the faults (host-to-robot ``seed``, robot-to-host ``seed + 1``).
        recorder: where the ground truth goes (``None``: nowhere).
        clock: wall clock, monotonic seconds.

    Attributes:
        disconnects: how many times the end was closed and reopened.
    """

    def __init__(
        self,
        backend: RobotBackend,
        end: End,
        *,
        baudrate: int = 9600,
        speed: float = 1.0,
        faults: FaultSpec | None = None,
        seed: int = 0,
        recorder: Recorder | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.backend = backend
        self.end = end
        self.speed = check_speed(speed)
        self.faults = faults or FaultSpec()
        self.to_robot = FaultInjector(self.faults, seed)
        self.to_host = FaultInjector(self.faults, seed + 1)
        self.pacer = Pacer(baudrate)
        self.recorder = recorder
        self.disconnects = 0
        self._clock = clock
        self._start = clock()
        self._next_disconnect = self.faults.disconnect

    def robot_time(self) -> float:
        """Robot seconds since start."""
        return (self._clock() - self._start) * self.speed

    def run(self, stop: Callable[[], bool]) -> None:
        """Run until ``stop()`` is true."""
        while not stop():
            self.turn()

    def turn(self) -> None:
        """One turn of the loop (see the module docstring)."""
        t = self.robot_time()
        data = self.end.read()
        if data:
            self.backend.receive(self.to_robot.corrupt(data), t)
        sent = self.backend.advance(t)
        truths = self.backend.truths()
        if self.recorder is not None:
            self.recorder.tap(sent, truths, t)
        if sent:
            self.pacer.push(self.to_host.corrupt(sent), t)
        due = self.pacer.pop_due(t)
        if due:
            self.end.write(due)
        if self._next_disconnect is not None and t >= self._next_disconnect:
            self.end.reopen()
            self.pacer.clear()
            self.disconnects += 1
            every = self.faults.disconnect or 0.0
            self._next_disconnect += every * (1 + (t - self._next_disconnect) // every)  # periods missed: skipped
        self._wait(t)

    def _wait(self, t: float) -> None:
        wait = min(_MAX_WAIT_WALL_S, _MAX_WAIT_ROBOT_S / self.speed)
        next_due = self.pacer.next_due()
        if next_due is not None:
            wait = min(wait, max(0.0, (next_due - t) / self.speed))
        select.select([self.end.fileno()], [], [], wait)
