"""The emulated serial robot's front: the line, its pacing, robot time at ``--speed``, faults, recording.

:class:`Emulator` runs a :class:`~bridge.emulator.backend.RobotBackend` behind an
:class:`~bridge.emulator.transport.End`. Robot time is the robot's own clock: where the backend has
run to. It follows the wall clock at ``speed`` robot seconds per wall second, so the sample period, the
watchdog and the byte pacing all speed up together and nothing on the wire shows the speed. Each turn
of the loop:

1. host bytes that arrived go, after the host-to-robot faults, to the backend at the robot time now:
   the backend's receiver (a UART's line) takes them in at the baud rate in robot time, however many
   came at once, so none is lost whatever the robot's pace against the wall clock;
2. the backend runs one slice (at most :data:`SLICE_S` of robot time, or :data:`SLICE_WALL_S` of wall
   time's worth at a fast clock) towards the wall clock's robot time; what it sent is recorded (before faults), then passes the robot-to-host faults into the
   :class:`~bridge.emulator.pacing.Pacer`;
3. the bytes due by the robot time now are written to the line, each frame whole (up to its closing
   delimiter), so that a stall of this process never cuts a frame in two for the host;
4. every ``disconnect`` seconds of robot time the end is closed and reopened, and bytes still queued
   are lost; every ``reset`` seconds the robot is powered off and on (while unplugged, if both fall due
   together: its power-on ``HELLO`` goes to a line nobody has opened yet);
5. it waits for host bytes, or the next byte due, or at most 10 ms of robot time (5 ms of wall time):
   the robot's frames are stamped at their sampling instants whatever the wait, which only bounds
   how late an idle robot notices that an instant has come.

**A robot that falls behind.** When the backend cannot keep up with the wall clock (a busy machine, a
stopped process, an instruction-level board slower than the chip, ``throttle``), robot time slips:
once it is more than :data:`MAX_LAG_S` behind the wall clock's robot time (or :data:`MAX_LAG_WALL_S`
of wall time's worth, at a fast clock, where the host's own latency is longer) it goes on from where it is,
not in a burst to catch up (a burst would pass robot time with no chance for the host to answer, and
trip the watchdog of a robot whose host did nothing wrong). Bytes keep their baud rate in robot time;
the robot runs slower than ``speed``, and says so: :attr:`Emulator.behind_s` adds up the robot time
it slipped (the ``behind_ms`` of every ``--record`` line), and ``warn`` is called the first time.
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
from bridge.protocol.codec import MAX_FRAME

__all__ = [
    "MAX_LAG_S",
    "MAX_LAG_WALL_S",
    "MAX_SPEED",
    "SLICE_S",
    "SLICE_WALL_S",
    "Emulator",
    "check_speed",
    "check_throttle",
]

_MAX_WAIT_WALL_S = 0.005
_MAX_WAIT_ROBOT_S = 0.01
#: robot seconds the backend runs at most in one turn of the loop, between two looks at the line ...
SLICE_S = 0.02
#: ... or this much wall time's worth of them at a fast clock (at ``--speed 16``: 32 ms)
SLICE_WALL_S = 0.002
#: how far robot time may fall behind the wall clock's before it slips (robot seconds) ...
MAX_LAG_S = 0.05
#: ... or this much wall time's worth (at ``--speed 16``: 160 ms, a few of the host's own latencies)
MAX_LAG_WALL_S = 0.01


#: the fastest robot clock ``--speed`` asks for, robot seconds per wall-clock second: what one free core can
#: give. The Python robot's simulated world costs 1 to 1.5 ms of CPU a sample (one world's step and sensor
#: reading; ``benchmarks.daemon_link``'s third figure), which tops out at 35 to 50 times real time, and the
#: daemon's cycle about 1.5 ms a frame (about 30);
#: the 68HC11 board runs at 0.6 to 1.5 times. Above what the machine gives, robot time slips (see above).
MAX_SPEED = 32.0


def check_speed(speed: float) -> float:
    """``speed`` (robot seconds per wall-clock second) if it is a positive number up to :data:`MAX_SPEED`.

    >>> check_speed(float("inf"))
    Traceback (most recent call last):
    ...
    ValueError: --speed: expected a positive finite number up to 32, got inf

    Raises:
        ValueError: it is not.
    """
    if not (0 < speed <= MAX_SPEED):
        raise ValueError(f"--speed: expected a positive finite number up to {MAX_SPEED:g}, got {speed}")
    return speed


def check_throttle(throttle: float | None) -> float | None:
    """``throttle`` (the most robot seconds the backend may run per wall second of its work) if positive.

    >>> check_throttle(0.0)
    Traceback (most recent call last):
    ...
    ValueError: --throttle: expected a positive finite number up to 32, got 0.0

    Raises:
        ValueError: it is not a positive number up to :data:`MAX_SPEED` (``None``: no throttle).
    """
    if throttle is not None and not (0 < throttle <= MAX_SPEED):
        raise ValueError(f"--throttle: expected a positive finite number up to {MAX_SPEED:g}, got {throttle}")
    return throttle


def _next_of(due: float | None, every: float | None, t: float) -> float | None:
    """The next instant of a schedule every ``every`` robot seconds after ``due``, past ``t`` (missed ones skipped)."""
    if due is None or every is None:
        return None
    return due + every * (1 + (t - due) // every)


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
        throttle: a slow robot on purpose: the backend runs at most this many robot seconds per wall
            second of its own work (the turn sleeps to make it so), as on a busy machine (``None``: as
            fast as it can).
        warn: told, once, when the robot first falls behind the wall clock (a line for stderr).
        clock: wall clock, monotonic seconds.

    Attributes:
        t: robot time now, seconds since the robot's power-on.
        disconnects: how many times the end was closed and reopened.
        resets: how many times the robot was reset (the ``reset`` fault).
        behind_s: robot seconds the robot fell behind the wall clock's robot time (slipped) so far.
        slips: how many times it slipped.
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
        throttle: float | None = None,
        warn: Callable[[str], None] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.backend = backend
        self.end = end
        self.speed = check_speed(speed)
        self.throttle = check_throttle(throttle)
        self.faults = faults or FaultSpec()
        self.to_robot = FaultInjector(self.faults, seed)
        self.to_host = FaultInjector(self.faults, seed + 1)
        self.pacer = Pacer(baudrate)
        self.recorder = recorder
        self.warn = warn
        self.t = 0.0
        self.disconnects = 0
        self.resets = 0
        self.behind_s = 0.0
        self.slips = 0
        self._clock = clock
        self._start = clock()  # wall time at robot time 0, moved on by each slip
        self._next_disconnect = self.faults.disconnect
        self._next_reset = self.faults.reset
        self._slice = max(SLICE_S, SLICE_WALL_S * self.speed)
        self._max_lag = max(MAX_LAG_S, MAX_LAG_WALL_S * self.speed)
        self._unsent = bytearray()  # bytes due but held until their frame's closing delimiter is due

    def __repr__(self) -> str:
        return f"Emulator(t={self.t:.3f}, speed={self.speed:g}, behind_s={self.behind_s:.3f}, disconnects={self.disconnects})"

    def robot_time(self) -> float:
        """The robot time the wall clock asks for now: ``speed`` times the wall time since start, less the slips."""
        return (self._clock() - self._start) * self.speed

    def run(self, stop: Callable[[], bool]) -> None:
        """Run until ``stop()`` is true."""
        while not stop():
            self.turn()

    def turn(self) -> None:
        """One turn of the loop (see the module docstring)."""
        data = self.end.read()
        if data:
            self.backend.receive(self.to_robot.corrupt(data), self.t)
        t = max(self.t, min(self.robot_time(), self.t + self._slice))
        began = self._clock()
        sent = self.backend.advance(t)
        if self.throttle is not None:  # a slow robot on purpose: its slice takes this long
            time.sleep(max(0.0, (t - self.t) / self.throttle - (self._clock() - began)))
        self.t = t
        truths = self.backend.truths()
        if self.recorder is not None:
            self.recorder.tap(sent, truths, t, behind_ms=round(self.behind_s * 1000))
        if sent:
            self.pacer.push(self.to_host.corrupt(sent), t)
        self._send(self.pacer.pop_due(t))
        if self._next_disconnect is not None and t >= self._next_disconnect:
            self.end.reopen()
            self.pacer.clear()
            self._unsent.clear()
            self.disconnects += 1
            self._next_disconnect = _next_of(self._next_disconnect, self.faults.disconnect, t)
        if self._next_reset is not None and t >= self._next_reset:
            self.backend.reset()  # (after a reopening in the same turn: its power-on HELLO meets no host yet)
            self.resets += 1
            self._next_reset = _next_of(self._next_reset, self.faults.reset, t)
        self._keep_pace()
        self._wait(t)

    def _send(self, due: bytes) -> None:
        """Write the bytes due, up to the last delimiter among them: frames go out whole."""
        self._unsent += due
        cut = self._unsent.rfind(0) + 1
        if len(self._unsent) > MAX_FRAME:
            cut = len(self._unsent)  # no delimiter for longer than a frame (garbage, faults): out as it is
        if cut:
            self.end.write(bytes(self._unsent[:cut]))
            del self._unsent[:cut]

    def _keep_pace(self) -> None:
        """Slip robot time against the wall clock once it is further behind than the lag allowed."""
        lag = self.robot_time() - self.t
        if lag <= self._max_lag:
            return
        self._start += lag / self.speed
        self.behind_s += lag
        self.slips += 1
        if self.slips == 1 and self.warn is not None:
            self.warn(
                f"the robot fell behind the wall clock at robot time {self.t:.3f} s (it cannot run at --speed "
                f"{self.speed:g} here): robot time runs slower; bytes keep their baud rate in robot time "
                "(behind_ms in the record)"
            )

    def _wait(self, t: float) -> None:
        if self.robot_time() - t >= self._slice:
            wait = 0.0  # behind: run on, only a look at the line in between
        else:
            wait = min(_MAX_WAIT_WALL_S, _MAX_WAIT_ROBOT_S / self.speed)
            next_due = self.pacer.next_due()
            if next_due is not None:
                wait = min(wait, max(0.0, (next_due - t) / self.speed))
        select.select([self.end.fileno()], [], [], wait)
