"""Protocol v1 between the host and the robot (``docs/protocol.md``), sans-I/O.

Messages are frozen dataclasses (:mod:`.messages`); :func:`encode_frame` and :class:`FrameDecoder`
turn them into bytes and back (:mod:`.codec`, on :mod:`.cobs` and :mod:`.crc`); :class:`HostLink`
and :class:`RobotLink` are the two ends of a link (:mod:`.host_link`, :mod:`.robot_link`).
Nothing here does I/O or reads a clock: bytes and times go in, messages and bytes come out.

>>> from bridge.protocol import Direction, FrameDecoder, Stop, encode_frame
>>> FrameDecoder(Direction.HOST_TO_ROBOT).feed(encode_frame(Stop(), seq=1), now=0.0)
[Frame(seq=1, message=Stop())]
"""

from bridge.protocol.codec import (
    MAX_BODY,
    MAX_ENCODED,
    MAX_FRAME,
    DecoderCounters,
    Frame,
    FrameDecoder,
    encode_frame,
    frame_timeout,
    wire_time,
)
from bridge.protocol.host_link import HostLink, LinkEvent, LinkState
from bridge.protocol.messages import (
    DEFAULT_SAMPLE_PERIOD_MS,
    DEFAULT_WATCHDOG_MS,
    FIRMWARE_EMULATED,
    FIRMWARE_HC11,
    MAX_SENSORS,
    MESSAGE_TYPES,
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
    HostMessage,
    Message,
    RobotMessage,
    Sensors,
    Status,
    StatusRequest,
    Stop,
    Wheels,
    config_in_range,
)
from bridge.protocol.robot_link import RobotLink

__all__ = [
    "DEFAULT_SAMPLE_PERIOD_MS",
    "DEFAULT_WATCHDOG_MS",
    "FIRMWARE_EMULATED",
    "FIRMWARE_HC11",
    "MAX_BODY",
    "MAX_ENCODED",
    "MAX_FRAME",
    "MAX_SENSORS",
    "MESSAGE_TYPES",
    "PROTOCOL_VERSION",
    "Config",
    "ConfigAck",
    "ConfigKey",
    "ConfigResult",
    "DecoderCounters",
    "Direction",
    "Flags",
    "Frame",
    "FrameDecoder",
    "Hello",
    "HelloReason",
    "HelloRequest",
    "HostLink",
    "HostMessage",
    "LinkEvent",
    "LinkState",
    "Message",
    "RobotLink",
    "RobotMessage",
    "Sensors",
    "Status",
    "StatusRequest",
    "Stop",
    "Wheels",
    "config_in_range",
    "encode_frame",
    "frame_timeout",
    "wire_time",
]
