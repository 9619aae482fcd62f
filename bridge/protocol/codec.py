"""Frames of protocol v1: encoding, and a sans-I/O decoder that never raises.

A frame on the wire is ``00 | COBS(type | seq | payload | crc_lo | crc_hi) | 00``; the CRC is
CRC-16/MCRF4XX over ``type | seq | payload | version`` (the version byte is not sent).

:class:`FrameDecoder` takes bytes as they arrive, with the time they arrived, and returns the
frames that are whole and intact. Everything else is dropped and counted in its
:class:`DecoderCounters`; it keeps at most one maximum encoded frame in memory.

>>> from bridge.protocol.messages import Direction, Wheels
>>> wire = encode_frame(Wheels(left=100, right=-100), seq=7)
>>> wire.hex(" ")
'00 07 02 07 64 9c 79 b6 00'
>>> decoder = FrameDecoder(Direction.HOST_TO_ROBOT)
>>> decoder.feed(b"\\x13\\x37" + wire, now=0.0)
[Frame(seq=7, message=Wheels(left=100, right=-100))]
>>> decoder.feed(wire[:5] + b"\\xff" + wire[6:], now=0.1)
[]
>>> decoder.counters.crc_errors
1
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from bridge.protocol import cobs
from bridge.protocol.crc import crc16_mcrf4xx
from bridge.protocol.messages import (
    PROTOCOL_VERSION,
    Direction,
    Hello,
    HelloRequest,
    Message,
    message_types,
)

__all__ = [
    "BITS_PER_BYTE",
    "MAX_BODY",
    "MAX_ENCODED",
    "MAX_FRAME",
    "MIN_FRAME_TIMEOUT_S",
    "DecoderCounters",
    "Frame",
    "FrameDecoder",
    "encode_frame",
    "frame_timeout",
    "wire_time",
]

MAX_BODY = 32  #: type, seq, payload and CRC
MAX_ENCODED = cobs.encoded_size(MAX_BODY)  #: 33: the most bytes between two delimiters
MAX_FRAME = MAX_ENCODED + 2  #: 35: with both delimiters
BITS_PER_BYTE = 10  #: 8N1: start bit, 8 data bits, stop bit
#: the shortest frame timeout: a USB serial adapter hands bytes over in packets up to 16 ms apart, and a busy
#: host reads late; twice a frame's wire time falls below it above 14000 baud
MIN_FRAME_TIMEOUT_S = 0.05
_MIN_BODY = 4  #: type, seq and the two CRC bytes
_MAX_SEQ_STEP = 128  #: the largest step forward of ``seq`` taken as frames lost; a larger one is a frame behind


def wire_time(size: int, baudrate: int) -> float:
    """Seconds that ``size`` bytes take on an 8N1 line at ``baudrate``."""
    return size * BITS_PER_BYTE / baudrate


def frame_timeout(baudrate: int) -> float:
    """How long a half-received frame may go without a byte: twice a maximum frame's wire time, and at
    least :data:`MIN_FRAME_TIMEOUT_S` (at fast lines, where twice a frame is shorter than a host's delays).

    >>> round(frame_timeout(9600), 4), frame_timeout(115200)
    (0.0729, 0.05)
    """
    return max(2 * wire_time(MAX_FRAME, baudrate), MIN_FRAME_TIMEOUT_S)


def frame_check(body: bytes, version: int = PROTOCOL_VERSION) -> int:
    """The CRC of a frame body (type, seq, payload), with the protocol ``version`` folded in."""
    return crc16_mcrf4xx(body + bytes([version]))


def encode_frame(message: Message, seq: int, *, version: int = PROTOCOL_VERSION) -> bytes:
    """The bytes on the wire for ``message`` sent with sequence number ``seq``, both delimiters included.

    Args:
        message: any message of :mod:`bridge.protocol.messages`.
        seq: the sender's 8-bit sequence number, 0 to 255.
        version: the protocol version folded into the CRC; only for making mismatched frames in tests.

    Raises:
        ValueError: ``seq`` or ``version`` is not in 0 to 255.
    """
    for name, value in (("seq", seq), ("version", version)):
        if not isinstance(value, int) or not 0 <= value <= 255:
            raise ValueError(f"encode_frame: expected {name} as an integer in [0, 255], got {value!r}")
    body = bytes([message.TYPE, seq]) + message.payload()
    crc = frame_check(body, version)
    return b"\x00" + cobs.encode(body + bytes([crc & 0xFF, crc >> 8])) + b"\x00"


@dataclass(frozen=True)
class Frame:
    """An intact frame: its sequence number and its message (and the protocol version its CRC was made with)."""

    seq: int
    message: Message
    version: int = dataclasses.field(default=PROTOCOL_VERSION, repr=False, compare=False)


@dataclass
class DecoderCounters:
    """What a :class:`FrameDecoder` dropped, by cause (see ``docs/protocol.md``), and what it accepted."""

    crc_errors: int = 0
    framing_errors: int = 0
    oversize: int = 0
    unknown_type: int = 0
    seq_gaps: int = 0
    frames: int = 0

    def as_dict(self) -> dict[str, int]:
        """The counters by name."""
        return dataclasses.asdict(self)

    def drops(self) -> int:
        """Frames dropped for any reason (sequence gaps are frames that never arrived, so not included)."""
        return self.crc_errors + self.framing_errors + self.oversize + self.unknown_type


class FrameDecoder:
    """Turns a byte stream from one direction into intact frames; sans-I/O, never raises.

    Bytes before the first ``00`` are skipped (the stream may start half way through a frame).
    Then every run of bytes between two ``00`` is one frame candidate, checked in this order:
    more than 33 bytes (oversize), COBS, a body of at least 4 bytes (framing), the CRC, the type
    known for this direction (unknown type), the payload length and field ranges (framing). A
    candidate that stops arriving half way, no byte for :func:`frame_timeout`, is dropped as
    framing and the rest of it skipped up to the next ``00``. The sequence number of every frame
    that passes the CRC is compared with the previous one, except for ``HELLO`` and ``HELLO_REQ``
    frames (sent after a reset or reconnect), which restart the comparison: a step forward of 2 to
    128 counts the frames missing in between as a gap; the same number again (a repeat) or one
    behind (a late frame) counts none and leaves the comparison where it was, until two frames in a
    row behind it follow each other (a sender that started again).

    Args:
        direction: which direction this decoder reads; the other direction's types are unknown here.
        baudrate: the line's baud rate, for the frame timeout.
        version: the protocol version folded into the CRC; it also decides the message types known
            (:func:`~bridge.protocol.messages.message_types`).
        also_v1: a version 2 receiver that also takes v1 frames (with v1's message types only), as a v2
            host must: a robot speaks v1 after a reset until the host's v2 ``HELLO_REQ`` (``docs/protocol.md``).

    Attributes:
        counters: what was dropped and accepted so far.
    """

    def __init__(
        self, direction: Direction, baudrate: int = 9600, *, version: int = PROTOCOL_VERSION, also_v1: bool = False
    ) -> None:
        if not isinstance(direction, Direction):
            options = ", ".join(d.name for d in Direction)
            raise TypeError(f"FrameDecoder: expected a Direction ({options}), got {direction!r}")
        if not isinstance(baudrate, int) or baudrate <= 0:
            raise ValueError(f"FrameDecoder: expected a positive integer baud rate, got {baudrate!r}")
        if also_v1 and version == PROTOCOL_VERSION:
            raise ValueError(f"FrameDecoder: also_v1 goes with a version above {PROTOCOL_VERSION}, got version {version}")
        self.direction = direction
        self.baudrate = baudrate
        self.version = version
        self.timeout = frame_timeout(baudrate)
        self.counters = DecoderCounters()
        #: version -> type byte -> message class, the versions taken, this decoder's own first
        self._types = {
            v: {t: cls for t, cls in message_types(v).items() if cls.DIRECTION is direction}
            for v in ((version, PROTOCOL_VERSION) if also_v1 else (version,))
        }
        self._buffer = bytearray()
        self._synced = False
        self._last_byte_at = 0.0
        self._last_seq: int | None = None
        self._behind: int | None = None  # seq of the last frame behind ``_last_seq``, if the frame before was

    def __repr__(self) -> str:
        return f"FrameDecoder({self.direction.name}, baudrate={self.baudrate}, counters={self.counters})"

    def reset(self) -> None:
        """Forget any partial frame and the last sequence number (after a reconnect); counters are kept."""
        self._buffer.clear()
        self._synced = False
        self._last_seq = self._behind = None

    def feed(self, data: bytes, now: float) -> list[Frame]:
        """The intact frames completed by ``data``, which arrived at time ``now`` (seconds, any clock).

        Feeding ``b""`` only lets a half-received frame time out.
        """
        if self._buffer and now - self._last_byte_at > self.timeout:
            self.counters.framing_errors += 1
            self._buffer.clear()
            self._synced = False
        if data:
            self._last_byte_at = now
        frames: list[Frame] = []
        for byte in data:
            if byte == 0:
                if self._synced and self._buffer:
                    frame = self._decode(bytes(self._buffer))
                    if frame is not None:
                        frames.append(frame)
                self._buffer.clear()
                self._synced = True
            elif self._synced:
                if len(self._buffer) == MAX_ENCODED:
                    self.counters.oversize += 1
                    self._buffer.clear()
                    self._synced = False
                else:
                    self._buffer.append(byte)
        return frames

    def _decode(self, encoded: bytes) -> Frame | None:
        try:
            body = cobs.decode(encoded)
        except cobs.CobsError:
            self.counters.framing_errors += 1
            return None
        if len(body) < _MIN_BODY:
            self.counters.framing_errors += 1
            return None
        content, crc = body[:-2], body[-2] | body[-1] << 8
        version = next((v for v in self._types if frame_check(content, v) == crc), None)
        if version is None:
            self.counters.crc_errors += 1
            return None
        kind, seq = content[0], content[1]
        self._count_gap(kind, seq)
        cls = self._types[version].get(kind)
        if cls is None:
            self.counters.unknown_type += 1
            return None
        try:
            message = cls.from_payload(content[2:])
        except ValueError:
            self.counters.framing_errors += 1
            return None
        self.counters.frames += 1
        return Frame(seq, message, version)

    def _count_gap(self, kind: int, seq: int) -> None:
        behind, self._behind = self._behind, None
        if self._last_seq is not None and kind not in (Hello.TYPE, HelloRequest.TYPE):
            step = (seq - self._last_seq) % 256
            if step == 0:
                return  # a repeat
            if step > _MAX_SEQ_STEP and (behind is None or (seq - behind) % 256 != 1):
                self._behind = seq  # a late frame: the next in order is still last + 1
                return
            if step <= _MAX_SEQ_STEP:
                self.counters.seq_gaps += step - 1
        self._last_seq = seq
