"""The host's side of protocol v1 (and version 2), sans-I/O: handshake, sequence numbers, robot time,
liveness, requests.

:class:`HostLink` holds no port and reads no clock. The caller passes the bytes read from the
robot with the host time they were read (any monotonic clock, in seconds), calls :meth:`HostLink.tick`
now and then to let time pass, and writes whatever :meth:`HostLink.data_to_send` returns. Out come
:class:`LinkEvent` objects: sensor samples on the robot's unwrapped clock, the robot's ``HELLO``,
detected resets, link state changes, request results.

* **Sequence numbers**: every frame sent gets the next 8-bit ``seq``; :meth:`HostLink.connect` starts again
  from 0 (as after opening the port).
* **Robot time** (:class:`~bridge.protocol.robot_clock.RobotClock`): the robot's 16-bit millisecond counter
  is unwrapped, ``t += (time_ms - last) mod 65536``, so it never goes back; a duplicate or out-of-order
  ``SENSORS`` frame is dropped and counted (:attr:`HostLink.samples_dropped`), and after a robot reset
  robot time continues from where it was.
* **Liveness**: any valid frame counts. *up* while frames arrive, *stale* after ``stale_periods``
  sample periods without one, *down* after ``down_after_s``; each change is one :class:`LinkChange`
  event (and one log line). A frame after *stale* or *down* brings the link back *up*.
* **Resets**: a ``HELLO`` with reason 1 after an earlier ``HELLO``, a ``SENSORS`` frame with the
  ``RESET`` flag after the handshake or as the first frame on a reopened port, or a clock that went
  back, is a :class:`RobotReset`; the host then sends ``STOP`` and asks for a ``HELLO``. (The
  power-on ``HELLO`` of the first robot seen is not a reset.) On a reopened port the host sends
  ``STOP`` and asks for the ``HELLO`` only once the robot's first frame has come, so that a robot that
  reset while the port was gone still shows its ``RESET`` flag (the ``HELLO_REQ`` clears it).
* **Requests** (``HELLO_REQ``, ``CONFIG``, ``STATUS_REQ``; with version 2 ``STATE_REQ`` and
  ``STATE_WRITE``) are stop-and-wait: one at a time, sent again after ``request_timeout_s`` without an
  answer, given up after ``request_retries`` more tries (:class:`RequestFailed`). A robot that reset has
  forgotten what it was asked: the request in flight and those queued are given up at once (one
  :class:`RequestFailed` each, after the :class:`RobotReset`), and the handshake comes first.
  ``WHEELS`` and ``STOP`` are never retried: the latest wins.
* **Versions**: ``HostLink(version=2)`` speaks version 2 (``docs/protocol.md``): its frames carry ``02`` in
  their CRC, it takes the robot's v1 frames too (a robot speaks v1 after a reset, until the host's v2
  ``HELLO_REQ``), and ``TELEMETRY`` frames are samples as ``SENSORS`` frames are (:attr:`Sample.telemetry`).
  A robot that hears the v2 ``HELLO_REQ`` out but goes on in v1 (a v1 robot: its frames keep coming, its
  CRC check refuses ours) is spoken to in v1 once that request is given up: the :class:`Handshake` then
  carries ``version = 1``, and :attr:`HostLink.version` is 1 until the next :meth:`HostLink.connect`.

>>> from bridge.protocol.robot_link import RobotLink
>>> host = HostLink()
>>> host.connect(now=0.0)
>>> robot = RobotLink(sensors=4)
>>> robot.receive(host.data_to_send(), now_ms=0)
>>> robot.send_sample((1, 2, 3, 4))
>>> for event in host.receive(robot.data_to_send(), now=0.06):
...     print(type(event).__name__)
LinkChange
Handshake
Sample
>>> host.handshaken, host.state
(True, <LinkState.UP: 'up'>)
>>> [type(e).__name__ for e in host.tick(now=0.3)], host.state
(['LinkChange'], <LinkState.STALE: 'stale'>)
"""

from __future__ import annotations

import dataclasses
import enum
import logging
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass

from bridge.protocol.codec import DecoderCounters, FrameDecoder, encode_frame
from bridge.protocol.messages import (
    DEFAULT_SAMPLE_PERIOD_MS,
    PROTOCOL_VERSION,
    Config,
    ConfigAck,
    Direction,
    Flags,
    Hello,
    HelloReason,
    HelloRequest,
    HostMessage,
    Message,
    Sensors,
    State,
    StateAck,
    StateRequest,
    StateWrite,
    Status,
    StatusRequest,
    Stop,
    Telemetry,
    Wheels,
)
from bridge.protocol.robot_clock import Drop, RobotClock, unwrap_ms

__all__ = [
    "ConfigDone",
    "Handshake",
    "HostLink",
    "LinkChange",
    "LinkEvent",
    "LinkState",
    "Request",
    "RequestFailed",
    "RobotReset",
    "Sample",
    "SampleDrops",
    "StateReply",
    "StatusReport",
    "unwrap_ms",
]

logger = logging.getLogger(__name__)

#: the messages that wait for an answer
Request = HelloRequest | Config | StatusRequest | StateRequest | StateWrite
#: the protocol versions a host speaks
VERSIONS = (1, 2)


class LinkState(enum.Enum):
    """How the host sees the link."""

    DOWN = "down"  #: no valid frame for ``down_after_s`` (or none yet)
    UP = "up"  #: valid frames arriving
    STALE = "stale"  #: no valid frame for ``stale_periods`` sample periods


@dataclass(frozen=True)
class Sample:
    """One ``SENSORS`` frame (or version 2's ``TELEMETRY``), its stamp unwrapped to robot milliseconds.

    ``telemetry`` is the ``TELEMETRY`` frame of an onboard robot (what it made of the sample: novelty,
    winners, its decision and mode), ``None`` for ``SENSORS``; such a frame echoes no command
    (``cmd_seq`` 0).
    """

    seq: int
    robot_ms: int
    cmd_seq: int
    flags: Flags
    readings: tuple[int, ...]
    telemetry: Telemetry | None = None

    @property
    def robot_s(self) -> float:
        """The robot time of the sample, in seconds."""
        return self.robot_ms / 1000


@dataclass(frozen=True)
class Handshake:
    """The robot answered a ``HELLO_REQ``: its version, firmware, sensor count and timing."""

    hello: Hello


@dataclass(frozen=True)
class RobotReset:
    """The robot reset under the host: ``hello`` is its ``HELLO`` with reason 1, or ``None`` if only its
    ``RESET`` flag showed it."""

    hello: Hello | None


@dataclass(frozen=True)
class LinkChange:
    """The link went from ``previous`` to ``state`` at host time ``at``."""

    state: LinkState
    previous: LinkState
    at: float


@dataclass(frozen=True)
class ConfigDone:
    """The robot answered a ``CONFIG``: ``ack.result`` says whether it was applied."""

    ack: ConfigAck


@dataclass(frozen=True)
class StateReply:
    """Version 2: the robot answered a ``STATE_REQ`` (a ``STATE``: 12 bytes of its learned state) or a
    ``STATE_WRITE`` (a ``STATE_ACK``; also the answer to a ``STATE_REQ`` out of range)."""

    answer: State | StateAck


@dataclass(frozen=True)
class StatusReport:
    """The robot's own counters, the answer to a ``STATUS_REQ``."""

    status: Status


@dataclass(frozen=True)
class RequestFailed:
    """``request`` got no answer after ``attempts`` sends."""

    request: Request
    attempts: int


@dataclass
class SampleDrops:
    """Intact ``SENSORS`` frames the host dropped because of their stamps (see :mod:`bridge.protocol.robot_clock`)."""

    duplicates: int = 0  #: the last sample's stamp again
    out_of_order: int = 0  #: a stamp behind the last sample's

    def as_dict(self) -> dict[str, int]:
        """The counters by name."""
        return dataclasses.asdict(self)


LinkEvent = Sample | Handshake | RobotReset | LinkChange | ConfigDone | StatusReport | StateReply | RequestFailed


@dataclass
class _Pending:
    request: Request
    attempts: int
    deadline: float


def _answers(request: Request, message: Message) -> bool:
    if isinstance(request, HelloRequest):
        return isinstance(message, Hello) and message.reason == HelloReason.REQUESTED
    if isinstance(request, Config):
        return isinstance(message, ConfigAck) and message.key == request.key
    if isinstance(request, StateRequest):
        return isinstance(message, State | StateAck) and message.offset == request.offset
    if isinstance(request, StateWrite):
        return isinstance(message, StateAck) and message.offset == request.offset
    return isinstance(message, Status)


class HostLink:
    """The protocol state of the host's end of one link.

    Args:
        baudrate: the line's baud rate, for the frame timeout.
        stale_periods: sample periods without a frame before the link is *stale* (default 3).
        down_after_s: seconds without a frame before the link is *down* (default 1 s; keep it
            above ``stale_periods`` sample periods).
        request_timeout_s: how long to wait for the answer to a request before sending it again
            (default 0.25 s: a few frame times and a sample period, the robot answers at once).
        request_retries: sends after the first before a request is given up (default 3).
        version: the protocol version to speak, 1 or 2 (see "Versions" above).

    Attributes:
        version: the version spoken now (a version 2 link falls back to 1 for a v1 robot).
        state: the :class:`LinkState`.
        hello: the last ``HELLO`` received (``None`` before any).
        handshaken: a ``HELLO`` answered our ``HELLO_REQ`` since the last connect or reset.
        flags: the robot's flags in the last ``SENSORS`` frame taken.
        counters: what the receiver dropped (shared with its :class:`FrameDecoder`).
        clock: the robot's time (:class:`~bridge.protocol.robot_clock.RobotClock`).
        samples_dropped: intact ``SENSORS`` frames dropped for their stamps (duplicates, out of order).
    """

    def __init__(
        self,
        *,
        baudrate: int = 9600,
        stale_periods: float = 3.0,
        down_after_s: float = 1.0,
        request_timeout_s: float = 0.25,
        request_retries: int = 3,
        version: int = PROTOCOL_VERSION,
    ) -> None:
        if version not in VERSIONS:
            raise ValueError(f"HostLink: expected version 1 or 2, got {version!r}")
        for name, value in (
            ("stale_periods", stale_periods),
            ("down_after_s", down_after_s),
            ("request_timeout_s", request_timeout_s),
        ):
            if not value > 0:
                raise ValueError(f"HostLink: expected {name} > 0, got {value!r}")
        if not isinstance(request_retries, int) or request_retries < 0:
            raise ValueError(
                f"HostLink: expected request_retries as an integer >= 0, got {request_retries!r}"
            )
        self.decoder = FrameDecoder(Direction.ROBOT_TO_HOST, baudrate, version=version, also_v1=version > 1)
        self.preferred_version = version
        self.version = version
        self._heard_version = version  # the version of the robot's last intact frame
        self.stale_periods = stale_periods
        self.down_after_s = down_after_s
        self.request_timeout_s = request_timeout_s
        self.request_retries = request_retries
        self.state = LinkState.DOWN
        self.hello: Hello | None = None
        self.handshaken = False
        self.flags = Flags(0)
        self._seq = 0
        self._outbox = bytearray()
        self._requests: deque[Request] = deque()
        self._pending: _Pending | None = None
        self._last_frame_at: float | None = None
        self._listening = False  # on a reopened port, until the robot's first frame: no HELLO_REQ yet
        self.clock = RobotClock()
        self.samples_dropped = SampleDrops()

    def __repr__(self) -> str:
        return (
            f"HostLink(version={self.version}, state={self.state.value}, handshaken={self.handshaken}, "
            f"counters={self.counters})"
        )

    @property
    def counters(self) -> DecoderCounters:
        return self.decoder.counters

    @property
    def stale_after_s(self) -> float:
        """Seconds without a frame before *stale*: ``stale_periods`` of the robot's sample period."""
        period_ms = self.hello.sample_period_ms if self.hello else DEFAULT_SAMPLE_PERIOD_MS
        return self.stale_periods * period_ms / 1000

    def connect(self, now: float) -> None:
        """Start over on a freshly opened port: ``STOP`` first, then a ``HELLO_REQ``.

        On a port reopened after an outage (a robot was known), the ``HELLO_REQ`` waits for the robot's
        first frame, whose ``RESET`` flag says whether it reset meanwhile, and silence counts from ``now``:
        the robot has ``down_after_s`` to be heard on the new port before the link is down again.
        """
        if self._last_frame_at is not None:
            self._last_frame_at = now
        self.decoder.reset()
        self.clock.rejoin()
        self.version = self._heard_version = self.preferred_version
        self._seq = 0
        self._outbox.clear()
        self._requests.clear()
        self._pending = None
        self.handshaken = False
        self.send(Stop())
        self._listening = self.hello is not None
        if not self._listening:
            self.request(HelloRequest(), now)

    def send(self, message: Wheels | Stop) -> None:
        """Queue a latest-wins command (never retried)."""
        self._send(message)

    def request(self, message: Request, now: float) -> None:
        """Queue a request; it is sent when the ones before it are answered or given up."""
        self._requests.append(message)
        self._next_request(now)

    def cancel(self, requests: Iterable[Request]) -> None:
        """Drop ``requests`` (these objects) from the queue if not sent yet; one in flight is waited for as usual."""
        dropped = [id(request) for request in requests]
        self._requests = deque(r for r in self._requests if id(r) not in dropped)

    def data_to_send(self) -> bytes:
        """The bytes to write to the robot, in order; each call returns what was queued since the last."""
        data = bytes(self._outbox)
        self._outbox.clear()
        return data

    def receive(self, data: bytes, now: float) -> list[LinkEvent]:
        """The events brought by ``data``, read from the robot at host time ``now``."""
        frames = self.decoder.feed(data, now)
        events: list[LinkEvent] = []
        if frames:
            self._last_frame_at = now
            self._change(LinkState.UP, now, events)
        for frame in frames:
            self._heard_version = frame.version
            self._handle(frame.seq, frame.message, now, events)
        events += self.tick(now)
        return events

    def tick(self, now: float) -> list[LinkEvent]:
        """The events of time passing until host time ``now``: liveness changes, request retries."""
        events: list[LinkEvent] = []
        self.decoder.feed(b"", now)
        if self._last_frame_at is not None and self.state is not LinkState.DOWN:  # down stays down until a frame
            silent = now - self._last_frame_at
            if silent >= self.down_after_s:
                self._change(LinkState.DOWN, now, events)
            elif silent >= self.stale_after_s:
                self._change(LinkState.STALE, now, events)
        pending = self._pending
        if pending is not None and now >= pending.deadline:
            if pending.attempts > self.request_retries:
                self._pending = None
                events.append(RequestFailed(pending.request, pending.attempts))
                logger.warning("no answer to %s after %d tries", pending.request, pending.attempts)
                self._next_request(now)
                if isinstance(pending.request, HelloRequest) and self._heard_version < self.version:
                    logger.warning("the robot speaks protocol v%d only: speaking v%d", self._heard_version, self._heard_version)
                    self.version = self._heard_version
                    self.ask_hello(now)
            else:
                self._send_request(pending, now)
        return events

    def _send(self, message: HostMessage) -> None:
        self._outbox += encode_frame(message, self._seq, version=self.version)
        self._seq = (self._seq + 1) % 256

    def _next_request(self, now: float) -> None:
        if self._pending is None and self._requests:
            self._pending = _Pending(self._requests.popleft(), attempts=0, deadline=now)
            self._send_request(self._pending, now)

    def _send_request(self, pending: _Pending, now: float) -> None:
        self._send(pending.request)
        pending.attempts += 1
        pending.deadline = now + self.request_timeout_s

    def _change(self, state: LinkState, now: float, events: list[LinkEvent]) -> None:
        if state is not self.state:
            events.append(LinkChange(state, self.state, now))
            logger.info("link %s -> %s", self.state.value, state.value)
            self.state = state
            if state is LinkState.DOWN:
                self.clock.rejoin()

    def _handle(self, seq: int, message: Message, now: float, events: list[LinkEvent]) -> None:
        pending = self._pending
        if pending is not None and _answers(pending.request, message):
            self._pending = None
            self._next_request(now)
        listening = self._listening and isinstance(message, Sensors | Telemetry | Hello)
        if listening:
            self._listening = False
        if isinstance(message, Sensors | Telemetry):
            if message.flags & Flags.RESET and (self.handshaken or listening):
                self._reset(None, now, events)
            elif listening:
                self.ask_hello(now)  # no reset while the port was gone: rejoin, and handshake again
            self._sample(seq, message, now, events)
        elif isinstance(message, Hello):
            known, self.hello = self.hello is not None, message
            if message.reason == HelloReason.RESET and known:
                self._reset(message, now, events)
            elif message.reason == HelloReason.RESET:
                self.ask_hello(now)  # the first robot seen, just powered on: not a reset under us
            else:
                self.handshaken = True
                events.append(Handshake(message))
        elif isinstance(message, ConfigAck):
            events.append(ConfigDone(message))
        elif isinstance(message, Status):
            events.append(StatusReport(message))
        elif isinstance(message, State | StateAck):
            events.append(StateReply(message))

    def _sample(self, seq: int, message: Sensors | Telemetry, now: float, events: list[LinkEvent]) -> None:
        robot_ms = self.clock.take(seq, message.time_ms)
        if robot_ms is Drop.WENT_BACK:
            self._reset(None, now, events)
            robot_ms = self.clock.take(seq, message.time_ms)
        if robot_ms is Drop.DUPLICATE:
            self.samples_dropped.duplicates += 1
        elif robot_ms is Drop.OUT_OF_ORDER:
            self.samples_dropped.out_of_order += 1
        elif isinstance(robot_ms, int):
            self.flags = Flags(message.flags)
            if isinstance(message, Telemetry):
                events.append(Sample(seq, robot_ms, 0, self.flags, message.readings, message))
            else:
                events.append(Sample(seq, robot_ms, message.cmd_seq, self.flags, message.readings))

    def _reset(self, hello: Hello | None, now: float, events: list[LinkEvent]) -> None:
        events.append(RobotReset(hello))
        logger.warning("the robot reset")
        forgotten = [RequestFailed(self._pending.request, self._pending.attempts)] if self._pending else []
        forgotten += [RequestFailed(request, 0) for request in self._requests]
        self._pending = None
        self._requests.clear()
        events += [failed for failed in forgotten if not isinstance(failed.request, HelloRequest)]
        self.handshaken = False
        self.version = self.preferred_version  # a robot that reset may be another one: offer the version again
        self.clock.restart()  # its counter restarted from 0: robot time goes on from the last sample
        self.send(Stop())
        self.ask_hello(now)

    def ask_hello(self, now: float) -> None:
        """Queue a ``HELLO_REQ`` unless one is already on its way or waiting."""
        asked = [self._pending.request] if self._pending else []
        if not any(isinstance(request, HelloRequest) for request in [*asked, *self._requests]):
            self.request(HelloRequest(), now)
