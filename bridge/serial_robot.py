"""A robot on a serial line, as the neotaxis agent sees it: :class:`neotorch.neotaxis.Robot` with ``B = 1``.

:class:`SerialRobot` speaks protocol v1 (or version 2, ``docs/protocol.md``) through :class:`~bridge.serial_port.SerialPort`
and :class:`~bridge.protocol.host_link.HostLink`. Opening it opens the port and waits for the
handshake. :meth:`SerialRobot.read` returns the robot's next ``SENSORS`` frame as a :class:`SerialFrame`
(readings as counts / 255, the timestamp on the robot's unwrapped clock, in seconds, and the frame's
own ``seq``, robot time, flags and raw counts); :meth:`SerialRobot.drive` sends ``WHEELS``
(``round(fraction * 127)``, clamped), :meth:`SerialRobot.stop` sends ``STOP``, :meth:`SerialRobot.request`
queues a request (its answer comes back as an event).

When the port goes away (a USB adapter unplugged, an emulator that closed its end) or the link goes
*down*, it closes the port and reopens it with a backoff, and sends ``STOP`` before anything else
after every reconnect (then ``HELLO_REQ``, once the robot's first frame has shown whether it reset
meanwhile). A robot that reset is handshaken again, ``STOP`` first (by the host link). Link events
(:mod:`bridge.protocol.host_link`) and :class:`Reconnect` events queue up for telemetry in
:meth:`SerialRobot.pop_events`; :meth:`SerialRobot.counters` has the drops and reconnects.

Nothing waits without a bound. Reopening the port happens only inside :meth:`SerialRobot.read`, within
its timeout; a command while the port is gone is dropped and counted (``commands_dropped``: there is no
line to say it on, and the robot's watchdog holds its motors), and a write waits at most the port's
read timeout (``write_timeouts`` counts those that could not go out), so a caller that reads with a
timeout gets control back on time through any outage.

>>> SerialRobot("loop://", handshake_timeout_s=0.0)  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
bridge.serial_port.Disconnected: loop://: no HELLO from the robot within 0.0 s (...)
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Self

import torch
from torch import Tensor

from bridge.protocol.host_link import (
    Handshake,
    HostLink,
    LinkChange,
    LinkEvent,
    LinkState,
    Request,
    RequestFailed,
    RobotReset,
    Sample,
)
from bridge.protocol.messages import Flags, HelloRequest, Stop, Wheels
from bridge.serial_port import Backoff, Disconnected, NotASerialPort, WriteTimeout, open_with_backoff
from neotorch.neotaxis.robot import SensorFrame
from sims.sensors import FULL_SCALE

__all__ = ["Reconnect", "SerialFrame", "SerialRobot", "wheel_command"]

WHEEL_SCALE = 127  #: a WHEELS value at full speed


def wheel_command(fraction: float) -> int:
    """The ``WHEELS`` value for a wheel speed ``fraction`` of full speed: ``round(127 f)``, clamped to ±127.

    >>> [wheel_command(f) for f in (1.0, -1.0, 0.5, 2.0, -0.003)]
    [127, -127, 64, 127, 0]
    """
    if not math.isfinite(fraction):
        raise ValueError(f"wheel_command: expected a finite wheel speed in [-1, 1], got {fraction}")
    return max(-WHEEL_SCALE, min(WHEEL_SCALE, round(fraction * WHEEL_SCALE)))


@dataclass(frozen=True)
class SerialFrame(SensorFrame):
    """A :class:`~neotorch.neotaxis.robot.SensorFrame` of the serial robot, with the ``SENSORS`` frame it came in.

    Attributes:
        sample: the frame as the host link took it: its ``seq``, robot time (ms, unwrapped), the
            ``cmd_seq`` it echoes, the robot's flags and the raw 8-bit counts.
    """

    sample: Sample


@dataclass(frozen=True)
class Reconnect:
    """The port went away at host time ``at``, because of ``reason``, and is being opened again.

    One event per outage, however many tries (and :meth:`SerialRobot.read` calls) the reopening takes.
    """

    at: float
    reason: str


RobotEvent = LinkEvent | Reconnect


class SerialRobot:
    """One robot (``B = 1``) on a serial line, speaking protocol v1 (or ``version`` 2).

    Args:
        url: the port: a device path (``/dev/ttyUSB0``, a pty or its ``--link``), ``socket://``,
            ``rfc2217://``, ``loop://``.
        baudrate: line speed; 9600 for the paper's robot.
        sensor_bearings: each sensor's direction, radians counter-clockwise from the heading
            (default: the robot's sensors evenly spaced, sensor 0 forwards).
        handshake_timeout_s: how long opening waits for the robot's ``HELLO`` (default 3 s).
        open_timeout_s: how long opening keeps trying a port that will not open (default 10 s).
        reconnect_timeout_s: how long a reconnect keeps trying before :class:`Disconnected` is raised
            (``None``: until it works). A :meth:`read` with a timeout stops trying when its time is up
            (``TimeoutError``) and the next call goes on.
        read_timeout_s: how long the port waits for bytes in one read (default 20 ms), and at most for
            room to write; a :meth:`read` with a timeout waits no longer than its time left.
        stale_periods, down_after_s: host-side liveness (see :class:`~bridge.protocol.host_link.HostLink`).
        backoff: delays between tries to open the port.
        clock: the host clock (monotonic seconds).
        dtype: floating dtype of the readings.
        version: the protocol version to offer, 1 or 2 (a version 2 link speaks v1 to a robot that speaks
            nothing else: :attr:`link` ``.version``, and the ``HELLO``'s).

    Raises:
        NotASerialPort: ``url`` can never be a serial port (refused at once).
        Disconnected: the port would not open, or the robot did not answer the handshake.
    """

    def __init__(
        self,
        url: str,
        baudrate: int = 9600,
        *,
        sensor_bearings: Sequence[float] | None = None,
        handshake_timeout_s: float = 3.0,
        open_timeout_s: float = 10.0,
        reconnect_timeout_s: float | None = None,
        read_timeout_s: float = 0.02,
        stale_periods: float = 3.0,
        down_after_s: float = 1.0,
        backoff: Backoff | None = None,
        clock: Callable[[], float] = time.monotonic,
        dtype: torch.dtype | None = None,
        version: int = 1,
    ) -> None:
        self.url = url
        self.baudrate = baudrate
        self.read_timeout_s = read_timeout_s
        self.reconnect_timeout_s = reconnect_timeout_s
        self.dtype = dtype or torch.get_default_dtype()
        self._clock = clock
        self._backoff = backoff or Backoff()
        self.link = HostLink(
            baudrate=baudrate, stale_periods=stale_periods, down_after_s=down_after_s, version=version
        )
        self._samples: deque[Sample] = deque()
        self._events: deque[RobotEvent] = deque()
        self._counts = {
            "reconnects": 0,
            "robot_resets": 0,
            "wrong_sensor_count": 0,
            "watchdog_trips": 0,
            "commands_dropped": 0,
            "write_timeouts": 0,
        }
        self._flag_counts = {Flags.RX_ERROR: 0, Flags.OVERRUN: 0}
        self._previous_flags = Flags(0)
        self._sensors = 0  # known from the first HELLO
        self._down_since: float | None = None  # host time the port went away, until it is open again
        self._port = open_with_backoff(
            url,
            baudrate,
            timeout=read_timeout_s,
            give_up_after_s=open_timeout_s,
            backoff=self._backoff,
            clock=clock,
        )
        self._start_link()
        deadline = clock() + handshake_timeout_s
        while not self._sensors:
            if clock() >= deadline:
                self._port.close()
                raise Disconnected(
                    f"{url}: no HELLO from the robot within {handshake_timeout_s} s "
                    f"(is it a protocol-v{version} robot at {baudrate} baud? receiver counters: {self.link.counters})"
                )
            self._pump(deadline)
        if sensor_bearings is None:
            sensor_bearings = [2 * math.pi * k / self._sensors for k in range(self._sensors)]
        if len(sensor_bearings) != self._sensors:
            raise ValueError(
                f"SerialRobot: the robot has {self._sensors} sensors, got {len(sensor_bearings)} sensor_bearings"
            )
        self._bearings = torch.tensor(list(sensor_bearings), dtype=torch.float64)

    def __repr__(self) -> str:
        return f"SerialRobot({self.url!r}, baudrate={self.baudrate}, sensors={self._sensors}, link={self.link.state.value})"

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def batch_size(self) -> int:
        """1: one robot on one line."""
        return 1

    @property
    def sensors(self) -> int:
        """The robot's sensor count, from its ``HELLO``."""
        return self._sensors

    @property
    def sensor_bearings(self) -> Tensor:
        """``(sensors,)`` float64, radians counter-clockwise from the heading."""
        return self._bearings

    def read(self, timeout_s: float | None = None) -> SerialFrame:
        """The robot's next sensor frame: readings ``(1, sensors)`` as counts / 255, timestamp ``(1,)`` in s,
        and the ``SENSORS`` frame it came in (:attr:`SerialFrame.sample`).

        Waits as long as it takes (reconnecting on the way), or ``timeout_s`` if given: the timeout
        bounds a reconnect too, so a caller with housekeeping to do gets control back while the port
        is gone (the next call goes on reopening it).

        Raises:
            TimeoutError: no frame within ``timeout_s``.
            Disconnected: the port went away and did not open again within ``reconnect_timeout_s``.
        """
        deadline = None if timeout_s is None else self._clock() + timeout_s
        while not self._samples:
            if deadline is not None and self._clock() >= deadline:
                state = "port gone, reopening" if self._down_since is not None else f"link {self.link.state.value}"
                raise TimeoutError(f"{self.url}: no sensor frame within {timeout_s} s ({state})")
            self._pump(deadline)
        sample = self._samples.popleft()
        readings = torch.tensor([sample.readings], dtype=self.dtype) / FULL_SCALE
        return SerialFrame(readings, torch.tensor([sample.robot_s], dtype=torch.float64), sample)

    def drive(self, wheels: Tensor) -> None:
        """Send ``WHEELS`` for wheel speeds ``(1, 2)`` ``(left, right)`` in ``[-1, 1]`` (never waits for a
        port that is gone: the command is dropped and counted).

        Raises:
            ValueError: ``wheels`` is not of shape ``(1, 2)`` or holds a value that is not finite.
        """
        if tuple(wheels.shape) != (1, 2):
            raise ValueError(f"SerialRobot.drive: expected wheels of shape (1, 2), got {tuple(wheels.shape)}")
        left, right = (wheel_command(float(value)) for value in wheels[0])
        self._command(Wheels(left=left, right=right))

    def stop(self) -> None:
        """Send ``STOP`` (dropped and counted if the port is gone)."""
        self._command(Stop())

    def request(self, message: Request) -> None:
        """Queue a request (stop and wait, :class:`~bridge.protocol.host_link.HostLink`); its answer, or its
        :class:`~bridge.protocol.host_link.RequestFailed`, comes in :meth:`pop_events`. While the port is
        gone it is given up at once (``RequestFailed`` with 0 attempts): there is no line to ask on."""
        if self._down_since is not None:
            self._events.append(RequestFailed(message, 0))
            return
        self.link.request(message, self._clock())
        self._flush()

    def close(self) -> None:
        """Send ``STOP`` (if the port is still there) and close the port."""
        try:
            self._command(Stop())
        finally:
            self._port.close()

    def pop_events(self) -> list[RobotEvent]:
        """Link events and reconnects since the last call, oldest first."""
        events = list(self._events)
        self._events.clear()
        return events

    def counters(self) -> dict[str, int]:
        """Integer counters: the receiver's drops, reconnects, robot resets and the robot's flags.

        ``robot_flags`` is the flags byte of the last ``SENSORS`` frame; ``watchdog_trips``,
        ``robot_rx_errors`` and ``robot_overruns`` count frames that raised ``WATCHDOG`` (rising
        edges), ``RX_ERROR`` and ``OVERRUN``; ``duplicates`` and ``out_of_order`` intact frames dropped
        for their stamps; ``commands_dropped`` commands while the port was gone, ``write_timeouts``
        writes that could not go out in time.
        """
        return {
            **self.link.counters.as_dict(),
            **self.link.samples_dropped.as_dict(),
            **self._counts,
            "robot_rx_errors": self._flag_counts[Flags.RX_ERROR],
            "robot_overruns": self._flag_counts[Flags.OVERRUN],
            "robot_flags": int(self.link.flags),
        }

    def _command(self, message: Wheels | Stop) -> None:
        if self._down_since is not None:
            self._counts["commands_dropped"] += 1  # no port to say it on; the next read reopens it
            return
        self.link.send(message)
        self._flush()

    def _flush(self) -> None:
        """Write what the link has queued (a port that went away is reopened by the next read)."""
        try:
            self._write(self.link.data_to_send())
        except Disconnected as error:
            self._lose_port(str(error))

    def _write(self, data: bytes) -> None:
        """Write ``data``, waiting at most the port's timeout (what does not go out in time is counted)."""
        try:
            self._port.write(data)
        except WriteTimeout:
            self._counts["write_timeouts"] += 1

    def _start_link(self) -> None:
        self.link.connect(self._clock())
        self._write(self.link.data_to_send())

    def _pump(self, deadline: float | None = None) -> None:
        """Read what has arrived (or wait a read timeout), and handle the link's events.

        With the port gone, go on reopening it instead, until ``deadline`` (host time) if given.
        """
        if self._down_since is not None:
            # the host link's liveness goes on while the port is gone (stale, then down, reported once)
            for event in self.link.tick(self._clock()):
                self._handle(event, deadline)
            self._reopen(deadline)
            return
        try:
            data = self._port.read(None if deadline is None else deadline - self._clock())
            now = self._clock()
            events = self.link.receive(data, now) if data else self.link.tick(now)
            outgoing = self.link.data_to_send()
            if outgoing:
                self._write(outgoing)
        except Disconnected as error:
            self._lose_port(str(error))
            self._reopen(deadline)
            return
        for event in events:
            self._handle(event, deadline)

    def _handle(self, event: LinkEvent, deadline: float | None) -> None:
        if isinstance(event, Sample):
            self._sample(event)
            return
        self._events.append(event)
        if isinstance(event, Handshake) and not self._sensors:
            self._sensors = event.hello.sensors
        elif isinstance(event, RobotReset):
            self._counts["robot_resets"] += 1
        elif isinstance(event, RequestFailed) and isinstance(event.request, HelloRequest):
            self.link.ask_hello(self._clock())  # keep asking until the robot answers
        elif isinstance(event, LinkChange) and event.state is LinkState.DOWN and self._down_since is None:
            self._lose_port(f"link down: no valid frame for {self.link.down_after_s} s")
            self._reopen(deadline)

    def _sample(self, sample: Sample) -> None:
        if not self._sensors:
            return  # sampled before the first handshake: stale, and of a robot not yet known
        if len(sample.readings) != self._sensors:
            self._counts["wrong_sensor_count"] += 1
            return
        if sample.flags & Flags.WATCHDOG and not self._previous_flags & Flags.WATCHDOG:
            self._counts["watchdog_trips"] += 1
        for flag in self._flag_counts:
            if sample.flags & flag:
                self._flag_counts[flag] += 1
        self._previous_flags = sample.flags
        self._samples.append(sample)

    def _lose_port(self, reason: str) -> None:
        """The port went away: close it, count and report the outage (reopening it is left to the reads)."""
        self._port.close()
        self._counts["reconnects"] += 1
        self._events.append(Reconnect(self._clock(), reason))
        self._down_since = self._clock()

    def _reopen(self, deadline: float | None) -> None:
        """Open the port again and restart the link, until it works or ``deadline`` (host time) passes.

        Raises:
            Disconnected: ``reconnect_timeout_s`` has passed since the port went away.
        """
        while self._down_since is not None:
            given_up_at = None if self.reconnect_timeout_s is None else self._down_since + self.reconnect_timeout_s
            ends = [end for end in (deadline, given_up_at) if end is not None]
            give_up = max(0.0, min(ends) - self._clock()) if ends else None
            try:
                self._port = open_with_backoff(
                    self.url,
                    self.baudrate,
                    timeout=self.read_timeout_s,
                    give_up_after_s=give_up,
                    backoff=self._backoff,
                    clock=self._clock,
                )
            except Disconnected:
                if deadline is None or (given_up_at is not None and self._clock() >= given_up_at):
                    raise
                return  # the caller's time is up; the next call goes on
            except NotASerialPort as error:  # for now (a link being replaced): wait as for a port that will not open
                delay = self._backoff.next_delay()
                time.sleep(delay if give_up is None else min(delay, give_up))
                if given_up_at is not None and self._clock() >= given_up_at:
                    raise Disconnected(str(error)) from error
                if deadline is not None and self._clock() >= deadline:
                    return
            try:
                self._start_link()
            except Disconnected:
                self._port.close()  # gone again at once: try again
            else:
                self._down_since = None
