"""The messages of protocol v1 and version 2 (``docs/protocol.md``), as frozen dataclasses.

Version 2 (the onboard firmware's: telemetry, the learned state) adds five message types to v1's
(:data:`V2_MESSAGE_TYPES`); a v1 link knows only :data:`MESSAGE_TYPES`.

Each message class knows its ``TYPE`` byte, its direction and its payload layout; constructing one
checks every field against its wire range (an :class:`ValueError` naming the field, the range and
the value), so that a message that exists can always be encoded. Multi-byte fields are big-endian.

>>> Wheels(left=100, right=-100).payload().hex(" ")
'64 9c'
>>> Sensors.from_payload(bytes.fromhex("04 d2 07 01 0a 14 1e 28"))
Sensors(time_ms=1234, cmd_seq=7, flags=1, readings=(10, 20, 30, 40))
>>> Wheels(left=200, right=0)
Traceback (most recent call last):
...
ValueError: Wheels.left: expected an integer in [-128, 127], got 200
"""

from __future__ import annotations

import dataclasses
import enum
import struct
from dataclasses import dataclass
from typing import ClassVar, Self, TypeAlias

__all__ = [
    "DEFAULT_SAMPLE_PERIOD_MS",
    "DEFAULT_WATCHDOG_MS",
    "FIRMWARE_EMULATED",
    "FIRMWARE_HC11",
    "MAX_SENSORS",
    "MESSAGE_TYPES",
    "PROTOCOL_VERSION",
    "STATE_BYTES",
    "V2_MESSAGE_TYPES",
    "Config",
    "ConfigAck",
    "ConfigKey",
    "ConfigResult",
    "Direction",
    "Flags",
    "Hello",
    "HelloReason",
    "HelloRequest",
    "HostMessage",
    "Message",
    "RobotMessage",
    "Sensors",
    "State",
    "StateAck",
    "StateRequest",
    "StateResult",
    "StateWrite",
    "Status",
    "StatusRequest",
    "Stop",
    "Telemetry",
    "Wheels",
    "config_in_range",
    "message_types",
]

PROTOCOL_VERSION = 1
MAX_SENSORS = 24
DEFAULT_SAMPLE_PERIOD_MS = 50
DEFAULT_WATCHDOG_MS = 500
FIRMWARE_EMULATED = 0x0100
FIRMWARE_HC11 = 0x6811
#: bytes of the onboard firmware's learned state (version 2's STATE and STATE_WRITE address it)
STATE_BYTES = 384

#: struct code of a field -> its inclusive range
_RANGES = {"b": (-128, 127), "B": (0, 255), "H": (0, 0xFFFF)}


class Direction(enum.Enum):
    """Who sends a message: host-to-robot types are ``01``-``7F``, robot-to-host ``81``-``FF``."""

    HOST_TO_ROBOT = "host to robot"
    ROBOT_TO_HOST = "robot to host"


class Flags(enum.IntFlag):
    """The ``flags`` byte of a :class:`Sensors` frame."""

    WATCHDOG = 0x01  #: the link watchdog stopped the motors; cleared by the next WHEELS or STOP
    RESET = 0x02  #: the robot has reset and not yet answered a HELLO_REQ
    RX_ERROR = 0x04  #: the robot dropped a received frame since its last SENSORS frame
    OVERRUN = 0x08  #: the robot's serial receiver overran since its last SENSORS frame


class HelloReason(enum.IntEnum):
    """Why the robot sent a :class:`Hello`."""

    REQUESTED = 0  #: the answer to a HELLO_REQ
    RESET = 1  #: sent unasked after a power-on or reset


class ConfigKey(enum.IntEnum):
    """The keys a :class:`Config` can set."""

    SAMPLE_PERIOD_MS = 1
    WATCHDOG_MS = 2
    MODE = 3  #: version 2: 0 the host drives, 1 the robot decides (onboard)
    RELEARN = 4  #: version 2: value ``5A`` makes the robot's filters forget
    EEPROM = 0x40  #: version 2: keys ``40`` + n set byte n of the robot's parameter block


class ConfigResult(enum.IntEnum):
    """The ``result`` of a :class:`ConfigAck`."""

    APPLIED = 0
    UNKNOWN_KEY = 1
    OUT_OF_RANGE = 2
    NOT_PROGRAMMED = 4  #: version 2: the EEPROM byte read back is not the value sent


def config_in_range(key: ConfigKey, value: int) -> bool:
    """Whether ``value`` is allowed for ``key``: sample period 10-1000 ms, watchdog 0 or 50-10000 ms."""
    if key is ConfigKey.SAMPLE_PERIOD_MS:
        return 10 <= value <= 1000
    return value == 0 or 50 <= value <= 10000


class _Message:
    """What every message shares: the type byte, the direction and a fixed struct layout.

    ``FORMAT`` holds one struct code per dataclass field, in field order (``b`` i8, ``B`` u8,
    ``H`` u16), so that checking, packing and unpacking are written once for all messages.
    """

    TYPE: ClassVar[int]
    DIRECTION: ClassVar[Direction]
    FORMAT: ClassVar[str] = ""

    def __post_init__(self) -> None:
        for field, code in zip(dataclasses.fields(self), self.FORMAT, strict=False):  # type: ignore[arg-type]
            _check_int(self, field.name, getattr(self, field.name), *_RANGES[code])

    def payload(self) -> bytes:
        """The payload bytes of this message (without type, seq and CRC)."""
        values = [getattr(self, field.name) for field in dataclasses.fields(self)]  # type: ignore[arg-type]
        return struct.pack(">" + self.FORMAT, *values)

    @classmethod
    def payload_sizes(cls) -> range:
        """The payload lengths this type may have."""
        size = struct.calcsize(">" + cls.FORMAT)
        return range(size, size + 1)

    @classmethod
    def from_payload(cls, payload: bytes) -> Self:
        """The message whose payload is ``payload``.

        Raises:
            ValueError: the payload has the wrong length for this type, or a field out of its range.
        """
        sizes = cls.payload_sizes()
        if len(payload) not in sizes:
            expected = f"{sizes[0]}" if len(sizes) == 1 else f"{sizes[0]} to {sizes[-1]}"
            raise ValueError(f"{cls.__name__}: expected a payload of {expected} bytes, got {len(payload)}")
        return cls(*cls._unpack(payload))

    @classmethod
    def _unpack(cls, payload: bytes) -> tuple[object, ...]:
        return struct.unpack(">" + cls.FORMAT, payload)


def _check_int(message: object, name: str, value: object, low: int, high: int) -> None:
    if not isinstance(value, int) or isinstance(value, bool) or not low <= value <= high:
        raise ValueError(
            f"{type(message).__name__}.{name}: expected an integer in [{low}, {high}], got {value!r}"
        )


@dataclass(frozen=True)
class HelloRequest(_Message):
    """``HELLO_REQ`` (``01``): asks the robot for a :class:`Hello`; sent after opening the port."""

    TYPE: ClassVar[int] = 0x01
    DIRECTION: ClassVar[Direction] = Direction.HOST_TO_ROBOT


@dataclass(frozen=True)
class Wheels(_Message):
    """``WHEELS`` (``02``): wheel speeds as signed fractions ``value / 127`` of full speed.

    ``-128`` is accepted on the wire and treated as ``-127`` by the robot.
    """

    TYPE: ClassVar[int] = 0x02
    DIRECTION: ClassVar[Direction] = Direction.HOST_TO_ROBOT
    FORMAT: ClassVar[str] = "bb"
    left: int
    right: int


@dataclass(frozen=True)
class Stop(_Message):
    """``STOP`` (``03``): both wheels to 0."""

    TYPE: ClassVar[int] = 0x03
    DIRECTION: ClassVar[Direction] = Direction.HOST_TO_ROBOT


@dataclass(frozen=True)
class Config(_Message):
    """``CONFIG`` (``04``): set one key (see :class:`ConfigKey`); any ``u8`` key can be sent."""

    TYPE: ClassVar[int] = 0x04
    DIRECTION: ClassVar[Direction] = Direction.HOST_TO_ROBOT
    FORMAT: ClassVar[str] = "BH"
    key: int
    value: int


@dataclass(frozen=True)
class StatusRequest(_Message):
    """``STATUS_REQ`` (``05``): asks the robot for a :class:`Status`."""

    TYPE: ClassVar[int] = 0x05
    DIRECTION: ClassVar[Direction] = Direction.HOST_TO_ROBOT


@dataclass(frozen=True)
class Hello(_Message):
    """``HELLO`` (``81``): the robot's protocol version, firmware id, sensor count and timing."""

    TYPE: ClassVar[int] = 0x81
    DIRECTION: ClassVar[Direction] = Direction.ROBOT_TO_HOST
    FORMAT: ClassVar[str] = "BHBHHB"
    version: int
    firmware_id: int
    sensors: int
    sample_period_ms: int
    watchdog_ms: int
    reason: int

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_int(self, "sensors", self.sensors, 1, MAX_SENSORS)


@dataclass(frozen=True)
class Sensors(_Message):
    """``SENSORS`` (``82``): one sample of every sensor, taken on the robot's timer."""

    TYPE: ClassVar[int] = 0x82
    DIRECTION: ClassVar[Direction] = Direction.ROBOT_TO_HOST
    FORMAT: ClassVar[str] = "HBB"
    time_ms: int
    cmd_seq: int
    flags: int
    readings: tuple[int, ...]

    def __post_init__(self) -> None:
        super().__post_init__()
        if not isinstance(self.readings, tuple) or not 1 <= len(self.readings) <= MAX_SENSORS:
            raise ValueError(
                f"Sensors.readings: expected a tuple of 1 to {MAX_SENSORS} counts, got {self.readings!r}"
            )
        for index, reading in enumerate(self.readings):
            _check_int(self, f"readings[{index}]", reading, 0, 255)

    def payload(self) -> bytes:
        return struct.pack(">HBB", self.time_ms, self.cmd_seq, self.flags) + bytes(self.readings)

    @classmethod
    def payload_sizes(cls) -> range:
        return range(5, 5 + MAX_SENSORS)

    @classmethod
    def _unpack(cls, payload: bytes) -> tuple[object, ...]:
        return (*struct.unpack(">HBB", payload[:4]), tuple(payload[4:]))


@dataclass(frozen=True)
class ConfigAck(_Message):
    """``CONFIG_ACK`` (``83``): the value now in force for ``key`` and a :class:`ConfigResult`."""

    TYPE: ClassVar[int] = 0x83
    DIRECTION: ClassVar[Direction] = Direction.ROBOT_TO_HOST
    FORMAT: ClassVar[str] = "BHB"
    key: int
    value: int
    result: int


@dataclass(frozen=True)
class Status(_Message):
    """``STATUS`` (``84``): the robot's own counters since power-on, each saturating at ``FFFF``."""

    TYPE: ClassVar[int] = 0x84
    DIRECTION: ClassVar[Direction] = Direction.ROBOT_TO_HOST
    FORMAT: ClassVar[str] = "HHHHHH"
    crc_errors: int
    framing_errors: int
    oversize: int
    unknown_type: int
    overruns: int
    watchdog_trips: int


class StateResult(enum.IntEnum):
    """The ``result`` of a :class:`StateAck` (version 2)."""

    WRITTEN = 0
    OUT_OF_RANGE = 1  #: the piece would reach past the state's last byte
    RUNNING = 3  #: the robot's filters are running (onboard mode): the state is written in host mode only


class _StatePiece(_Message):
    """A message carrying ``offset: u16`` and a fixed number of bytes of the learned state."""

    DATA_BYTES: ClassVar[int]
    offset: int
    data: bytes

    def __post_init__(self) -> None:
        _check_int(self, "offset", self.offset, 0, STATE_BYTES - 1)
        if not isinstance(self.data, bytes) or len(self.data) != self.DATA_BYTES:
            raise ValueError(f"{type(self).__name__}.data: expected {self.DATA_BYTES} bytes, got {self.data!r}")

    def payload(self) -> bytes:
        return struct.pack(">H", self.offset) + self.data

    @classmethod
    def payload_sizes(cls) -> range:
        return range(2 + cls.DATA_BYTES, 3 + cls.DATA_BYTES)

    @classmethod
    def _unpack(cls, payload: bytes) -> tuple[object, ...]:
        return (struct.unpack(">H", payload[:2])[0], bytes(payload[2:]))


@dataclass(frozen=True)
class StateRequest(_Message):
    """``STATE_REQ`` (``07``, version 2): asks for the 12 bytes of the learned state from ``offset``."""

    TYPE: ClassVar[int] = 0x07
    DIRECTION: ClassVar[Direction] = Direction.HOST_TO_ROBOT
    FORMAT: ClassVar[str] = "H"
    offset: int


@dataclass(frozen=True)
class StateWrite(_StatePiece):
    """``STATE_WRITE`` (``08``, version 2): 8 bytes of the learned state from ``offset`` (host mode only)."""

    TYPE: ClassVar[int] = 0x08
    DIRECTION: ClassVar[Direction] = Direction.HOST_TO_ROBOT
    DATA_BYTES: ClassVar[int] = 8
    offset: int
    data: bytes


@dataclass(frozen=True)
class State(_StatePiece):
    """``STATE`` (``85``, version 2): 12 bytes of the learned state from ``offset``."""

    TYPE: ClassVar[int] = 0x85
    DIRECTION: ClassVar[Direction] = Direction.ROBOT_TO_HOST
    DATA_BYTES: ClassVar[int] = 12
    offset: int
    data: bytes


@dataclass(frozen=True)
class StateAck(_Message):
    """``STATE_ACK`` (``86``, version 2): the answer to a :class:`StateWrite` (a :class:`StateResult`)."""

    TYPE: ClassVar[int] = 0x86
    DIRECTION: ClassVar[Direction] = Direction.ROBOT_TO_HOST
    FORMAT: ClassVar[str] = "HB"
    offset: int
    result: int


@dataclass(frozen=True)
class Telemetry(_Message):
    """``TELEMETRY`` (``87``, version 2): what the onboard robot made of one sample, sent instead of
    ``SENSORS`` in onboard mode.

    ``winner`` bit 7: the winning unit had never fired (new); ``decided`` bits 0-2: the sensor acted on
    plus 1 (0: none), bits 4-5: the mode (0 ready, 1 turning, 2 holding still, 3 starting).
    """

    TYPE: ClassVar[int] = 0x87
    DIRECTION: ClassVar[Direction] = Direction.ROBOT_TO_HOST
    FORMAT: ClassVar[str] = "HBBBBBBBBBBBBBB"
    time_ms: int
    flags: int
    readings: tuple[int, int, int, int]
    novelty: tuple[int, int, int, int]
    winner: tuple[int, int, int, int]
    decided: int

    def __post_init__(self) -> None:
        _check_int(self, "time_ms", self.time_ms, 0, 0xFFFF)
        _check_int(self, "flags", self.flags, 0, 255)
        _check_int(self, "decided", self.decided, 0, 255)
        for name in ("readings", "novelty", "winner"):
            values = getattr(self, name)
            if not isinstance(values, tuple) or len(values) != 4:
                raise ValueError(f"Telemetry.{name}: expected a tuple of 4 bytes, got {values!r}")
            for index, value in enumerate(values):
                _check_int(self, f"{name}[{index}]", value, 0, 255)

    def payload(self) -> bytes:
        return struct.pack(">HB", self.time_ms, self.flags) + bytes(
            (*self.readings, *self.novelty, *self.winner, self.decided)
        )

    @classmethod
    def _unpack(cls, payload: bytes) -> tuple[object, ...]:
        time_ms, flags = struct.unpack(">HB", payload[:3])
        rest = tuple(payload[3:])
        return (time_ms, flags, rest[0:4], rest[4:8], rest[8:12], rest[12])

    @property
    def decision(self) -> int:
        """The sensor acted on at this sample, -1 for none."""
        return (self.decided & 0x07) - 1

    @property
    def mode(self) -> int:
        """The robot's mode after this sample (0 ready, 1 turning, 2 holding still, 3 starting)."""
        return (self.decided >> 4) & 0x03


HostMessage: TypeAlias = HelloRequest | Wheels | Stop | Config | StatusRequest | StateRequest | StateWrite
RobotMessage: TypeAlias = Hello | Sensors | ConfigAck | Status | State | StateAck | Telemetry
Message: TypeAlias = HostMessage | RobotMessage

#: type byte -> message class, for every message of protocol v1
MESSAGE_TYPES: dict[int, type[Message]] = {
    cls.TYPE: cls
    for cls in (HelloRequest, Wheels, Stop, Config, StatusRequest, Hello, Sensors, ConfigAck, Status)
}
#: type byte -> message class, for every message of version 2 (v1's and the onboard firmware's)
V2_MESSAGE_TYPES: dict[int, type[Message]] = {
    **MESSAGE_TYPES,
    **{cls.TYPE: cls for cls in (StateRequest, StateWrite, State, StateAck, Telemetry)},
}


def message_types(version: int) -> dict[int, type[Message]]:
    """The message types a link of protocol ``version`` knows (1: v1's; 2: with version 2's).

    >>> sorted(set(message_types(2)) - set(message_types(1)))
    [7, 8, 133, 134, 135]
    """
    return V2_MESSAGE_TYPES if version >= 2 else MESSAGE_TYPES
