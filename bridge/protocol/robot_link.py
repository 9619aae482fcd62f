"""The robot's side of protocol v1, sans-I/O: the Python reference robot.

:class:`RobotLink` is what a robot does per ``docs/protocol.md``, with no clock and no port of its
own: the caller passes the bytes that arrived from the host with the robot time they arrived, asks
which sampling instants are due, supplies the readings for each, and sends whatever
:meth:`RobotLink.data_to_send` returns at the robot time now (the frames its transmitter has taken
by then). The 68HC11 firmware implements the same behaviour.

Robot time is the robot's free-running millisecond counter since power-on, as an integer that
does not wrap (the 16-bit wrap happens only on the wire). Power-on is construction: a robot that
resets is a new :class:`RobotLink`.

Behaviour, per protocol v1:

* ``HELLO`` with reason 1 at power-on; ``HELLO`` with reason 0 for every ``HELLO_REQ``, which also
  clears the ``RESET`` flag.
* A sampling instant every ``sample_period_ms``, the first one period after power-on; one
  ``SENSORS`` frame per instant, stamped with it, whatever the host does, as long as the line
  carries them.
* One transmitter at the baud rate, one frame at a time, replies (``HELLO``, ``CONFIG_ACK``,
  ``STATUS``, in the order asked) before the sample. A sample that finds the previous one still
  waiting for the line takes its place (latest sample wins, counted in ``samples_replaced``, its
  ``RX_ERROR`` handed on); replies are never dropped. At 10 ms sampling and 9600 baud a four-sensor
  frame (15.6 ms) cannot follow every instant, so ``time_ms`` steps by 10 or 20 ms, never a backlog.
* ``WHEELS`` and ``STOP`` applied at once (latest wins, ``-128`` taken as ``-127``), their ``seq``
  echoed as ``cmd_seq``; each feeds the link watchdog.
* The watchdog: no ``WHEELS`` or ``STOP`` for ``watchdog_ms`` (from power-on, or from the last one)
  stops the motors at that instant, sets ``WATCHDOG`` and counts a trip; ``0`` turns it off. It runs
  on the robot's own timer: :attr:`RobotLink.watchdog_due_ms` is the instant it will trip, and a
  caller that runs the robot's time (:meth:`RobotLink.tick`) to that instant stops the motors there,
  whether or not a byte or a sampling instant falls then. A command that arrives within millisecond
  ``k`` (``now_ms = k``) is answered by a trip at ``k + watchdog_ms``: between ``watchdog_ms - 1`` and
  ``watchdog_ms`` after its last byte.
* ``CONFIG`` answered by ``CONFIG_ACK``; ``STATUS_REQ`` by ``STATUS`` (counters saturate at ``FFFF``).
* ``RX_ERROR`` in a ``SENSORS`` frame when a received frame was dropped since the previous one.
  ``OVERRUN`` is never set: this robot has no serial receiver to overrun.

>>> link = RobotLink(sensors=4)
>>> link.receive(encode_frame(Wheels(left=127, right=-127), seq=0), now_ms=10)
>>> link.wheels
(127, -127)
>>> link.sample_due(now_ms=60)
50
>>> link.send_sample((10, 20, 30, 40))
>>> decoder = FrameDecoder(Direction.ROBOT_TO_HOST)
>>> [f.message for f in decoder.feed(link.data_to_send(), now=0.0)]  # doctest: +NORMALIZE_WHITESPACE
[Hello(version=1, firmware_id=256, sensors=4, sample_period_ms=50, watchdog_ms=500, reason=1),
 Sensors(time_ms=50, cmd_seq=0, flags=2, readings=(10, 20, 30, 40))]
>>> link.sample_due(now_ms=99) is None
True

At 10 ms sampling the line sets the pace (a four-sensor frame takes 15.6 ms at 9600 baud):

>>> fast, sent = RobotLink(sensors=4, sample_period_ms=10), bytearray()
>>> for now in range(96):
...     while fast.sample_due(now) is not None:
...         fast.send_sample((1, 2, 3, 4))
...     sent += fast.data_to_send(now)
>>> frames = FrameDecoder(Direction.ROBOT_TO_HOST).feed(bytes(sent), now=0.0)
>>> [f.message.time_ms for f in frames if isinstance(f.message, Sensors)], fast.samples_replaced
([10, 30, 40, 60, 70, 90], 3)
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

from bridge.protocol.codec import FrameDecoder, encode_frame, wire_time
from bridge.protocol.messages import (
    DEFAULT_SAMPLE_PERIOD_MS,
    DEFAULT_WATCHDOG_MS,
    FIRMWARE_EMULATED,
    MAX_SENSORS,
    PROTOCOL_VERSION,
    Config,
    ConfigAck,
    ConfigKey,
    ConfigResult,
    Direction,
    Flags,
    Hello,
    HelloReason,
    HelloRequest,
    Message,
    RobotMessage,
    Sensors,
    Status,
    StatusRequest,
    Stop,
    Wheels,
    config_in_range,
)

__all__ = ["TAKE_AHEAD_BYTES", "RobotLink"]

TAKE_AHEAD_BYTES = 2
"""How early the transmitter takes its next frame, in byte times before the line frees.

A UART with a transmit register in front of its shift register asks for the next frame once the
last byte of the one before is in the register: two byte times before that byte has left the line
(the 68HC11 firmware's ``tx_kick``, when ``tx_left`` reaches 0).
"""


def _saturated(count: int) -> int:
    """A counter as a ``u16`` that stops at ``FFFF``."""
    return min(count, 0xFFFF)


class RobotLink:
    """The protocol state of one robot, from power-on.

    Args:
        sensors: readings per ``SENSORS`` frame, 1 to 24 (4 on the paper's robot).
        firmware_id: sent in ``HELLO``; ``0100`` names the Python emulated robot.
        sample_period_ms: the initial sampling period, 10 to 1000 ms (default 50 ms, 20 Hz).
        watchdog_ms: the initial watchdog time, 0 (off) or 50 to 10000 ms (default 500 ms: ten
            missed commands at 20 Hz, short enough that a robot whose host died stops within a body length).
        baudrate: the line's baud rate, for the receiver's frame timeout and the transmitter's pace.

    Attributes:
        samples_replaced: samples that gave way to a newer one while waiting for the line.

    Raises:
        ValueError: an argument is out of its range.
    """

    def __init__(
        self,
        sensors: int = 4,
        *,
        firmware_id: int = FIRMWARE_EMULATED,
        sample_period_ms: int = DEFAULT_SAMPLE_PERIOD_MS,
        watchdog_ms: int = DEFAULT_WATCHDOG_MS,
        baudrate: int = 9600,
    ) -> None:
        if not isinstance(sensors, int) or not 1 <= sensors <= MAX_SENSORS:
            raise ValueError(f"RobotLink: expected sensors in [1, {MAX_SENSORS}], got {sensors!r}")
        for key, value in (
            (ConfigKey.SAMPLE_PERIOD_MS, sample_period_ms),
            (ConfigKey.WATCHDOG_MS, watchdog_ms),
        ):
            if not isinstance(value, int) or not config_in_range(key, value):
                raise ValueError(
                    f"RobotLink: {key.name.lower()} {value!r} is out of range (docs/protocol.md, CONFIG)"
                )
        self.sensors = sensors
        self.firmware_id = firmware_id
        self.sample_period_ms = sample_period_ms
        self.watchdog_ms = watchdog_ms
        self.decoder = FrameDecoder(Direction.HOST_TO_ROBOT, baudrate)
        self.baudrate = baudrate
        self.samples_replaced = 0
        self.wheels: tuple[int, int] = (0, 0)
        self.cmd_seq = 0
        self.watchdog_tripped = False
        self.watchdog_trips = 0
        self.reset_pending = True
        self._last_command_ms = 0
        self._last_sample_ms = 0
        self._drops_reported = 0
        self._seq = 0
        self._outbox = bytearray()
        self._replies: deque[RobotMessage] = deque()
        self._sample: Sensors | None = None
        self._clock_ms = 0.0
        self._line_free_ms = 0.0
        self._send(
            Hello(PROTOCOL_VERSION, firmware_id, sensors, sample_period_ms, watchdog_ms, HelloReason.RESET)
        )

    def __repr__(self) -> str:
        return (
            f"RobotLink(sensors={self.sensors}, sample_period_ms={self.sample_period_ms}, "
            f"watchdog_ms={self.watchdog_ms}, wheels={self.wheels}, flags={self.flags!r})"
        )

    @property
    def flags(self) -> Flags:
        """The flags the next ``SENSORS`` frame will carry."""
        flags = Flags(0)
        if self.watchdog_tripped:
            flags |= Flags.WATCHDOG
        if self.reset_pending:
            flags |= Flags.RESET
        if self.decoder.counters.drops() != self._drops_reported:
            flags |= Flags.RX_ERROR
        return flags

    def receive(self, data: bytes, now_ms: int) -> None:
        """Handle the host bytes ``data`` that arrived at robot time ``now_ms``."""
        self.tick(now_ms)
        for frame in self.decoder.feed(data, now_ms / 1000):
            self._handle(frame.seq, frame.message, now_ms)

    def tick(self, now_ms: int) -> None:
        """Let robot time pass until ``now_ms``: the watchdog trips if it is due by then (at its instant)."""
        self._run_watchdog(now_ms)
        self._transmit(now_ms)

    @property
    def watchdog_due_ms(self) -> int | None:
        """The robot time the watchdog will trip at if no command comes first (``None``: off, or tripped)."""
        if not self.watchdog_ms or self.watchdog_tripped:
            return None
        return self._last_command_ms + self.watchdog_ms

    @property
    def next_sample_ms(self) -> int:
        """The robot time of the next sampling instant."""
        return self._last_sample_ms + self.sample_period_ms

    def sample_due(self, now_ms: int) -> int | None:
        """The next sampling instant if it is at or before ``now_ms``, else ``None``.

        Call :meth:`send_sample` with the readings at that instant, then ask again: after a
        long gap several instants may be due.
        """
        due = self.next_sample_ms
        return due if due <= now_ms else None

    def send_sample(self, readings: Sequence[int]) -> None:
        """Send the ``SENSORS`` frame of the next sampling instant (see :meth:`sample_due`).

        Args:
            readings: one 8-bit A/D count (0 to 255) per sensor, sensor 0 first.

        Raises:
            ValueError: not one count in ``[0, 255]`` per sensor.
        """
        if len(readings) != self.sensors:
            raise ValueError(f"RobotLink.send_sample: expected {self.sensors} readings, got {len(readings)}")
        at = self.next_sample_ms
        self.tick(at)
        flags = self.flags
        if self._sample is not None:  # still waiting for the line: the newer sample takes its place
            flags |= Flags(self._sample.flags) & Flags.RX_ERROR
            self.samples_replaced += 1
        self._sample = Sensors(at & 0xFFFF, self.cmd_seq, int(flags), tuple(readings))
        self._drops_reported = self.decoder.counters.drops()
        self._last_sample_ms = at
        self._transmit(at)

    def data_to_send(self, now_ms: int | None = None) -> bytes:
        """The bytes to transmit to the host, in order; each call returns what was taken since the last.

        Args:
            now_ms: the robot time now: the frames the transmitter has taken by then, one frame
                at a time at the baud rate. ``None``: every frame queued, as if the line took them
                back to back (for a caller that does not pace the line).
        """
        self._transmit(now_ms if now_ms is not None else math.inf)
        data = bytes(self._outbox)
        self._outbox.clear()
        return data

    def status(self) -> Status:
        """The robot's own counters since power-on, as a ``STATUS`` message."""
        counts = self.decoder.counters
        return Status(
            crc_errors=_saturated(counts.crc_errors),
            framing_errors=_saturated(counts.framing_errors),
            oversize=_saturated(counts.oversize),
            unknown_type=_saturated(counts.unknown_type),
            overruns=0,
            watchdog_trips=_saturated(self.watchdog_trips),
        )

    def _send(self, message: RobotMessage) -> None:
        self._replies.append(message)
        self._transmit(self._clock_ms)

    def _transmit(self, now_ms: float) -> None:
        """Hand the transmitter every frame it takes by ``now_ms``: replies first, then the sample.

        The transmitter takes the next frame once the last byte of the one before is in the
        UART, ``TAKE_AHEAD_BYTES`` byte times before the line frees; a frame is numbered when taken.
        """
        byte_ms = 1000 * wire_time(1, self.baudrate)
        while True:
            taken = max(self._line_free_ms - TAKE_AHEAD_BYTES * byte_ms, self._clock_ms)
            if taken > now_ms:
                break
            message: RobotMessage
            if self._replies:
                message = self._replies.popleft()
            elif self._sample is not None:
                message, self._sample = self._sample, None
            else:
                break
            frame = encode_frame(message, self._seq)
            self._seq = (self._seq + 1) % 256
            self._outbox += frame
            self._line_free_ms = max(self._line_free_ms, taken) + len(frame) * byte_ms
            self._clock_ms = taken
        if math.isfinite(now_ms):
            self._clock_ms = max(self._clock_ms, now_ms)

    def _run_watchdog(self, now_ms: int) -> None:
        if (
            self.watchdog_ms
            and not self.watchdog_tripped
            and now_ms - self._last_command_ms >= self.watchdog_ms
        ):
            self.watchdog_tripped = True
            self.watchdog_trips += 1
            self.wheels = (0, 0)

    def _handle(self, seq: int, message: Message, now_ms: int) -> None:
        if isinstance(message, Wheels | Stop):
            if isinstance(message, Wheels):
                self.wheels = (max(message.left, -127), max(message.right, -127))
            else:
                self.wheels = (0, 0)
            self.cmd_seq = seq
            self.watchdog_tripped = False
            self._last_command_ms = now_ms
        elif isinstance(message, HelloRequest):
            self.reset_pending = False
            self._send(
                Hello(
                    PROTOCOL_VERSION,
                    self.firmware_id,
                    self.sensors,
                    self.sample_period_ms,
                    self.watchdog_ms,
                    HelloReason.REQUESTED,
                )
            )
        elif isinstance(message, Config):
            self._send(self._configure(message, now_ms))
        elif isinstance(message, StatusRequest):
            self._send(self.status())

    def _configure(self, config: Config, now_ms: int) -> ConfigAck:
        if config.key not in set(ConfigKey):
            return ConfigAck(config.key, 0, ConfigResult.UNKNOWN_KEY)
        key = ConfigKey(config.key)
        current = self.sample_period_ms if key is ConfigKey.SAMPLE_PERIOD_MS else self.watchdog_ms
        if not config_in_range(key, config.value):
            return ConfigAck(key, current, ConfigResult.OUT_OF_RANGE)
        if key is ConfigKey.SAMPLE_PERIOD_MS:
            self.sample_period_ms = config.value
            # The next instant is one new period after the last one, never in the past.
            self._last_sample_ms = max(self._last_sample_ms, now_ms - config.value)
        else:
            self.watchdog_ms = config.value
        return ConfigAck(key, config.value, ConfigResult.APPLIED)
