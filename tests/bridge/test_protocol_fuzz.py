"""Fuzzing the frame decoder: random bytes, and valid streams damaged on purpose.

The decoder promises: no exception on any input, a bounded buffer, no damaged frame accepted, and
every intact frame accepted. Runs are derandomised, so a pass is reproducible (a damaged frame
that happens to pass the CRC, one chance in 65536 per candidate, would fail the same way every time).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

from hypothesis import given, settings
from hypothesis import strategies as st

from bridge.protocol import (
    MAX_ENCODED,
    MAX_SENSORS,
    Config,
    ConfigAck,
    Direction,
    Frame,
    FrameDecoder,
    Hello,
    HelloRequest,
    Message,
    Sensors,
    Status,
    StatusRequest,
    Stop,
    Wheels,
    encode_frame,
)

FUZZ = settings(derandomize=True, max_examples=300, deadline=None)

u8 = st.integers(0, 255)
u16 = st.integers(0, 0xFFFF)
i8 = st.integers(-128, 127)

HOST_MESSAGES: st.SearchStrategy[Message] = st.one_of(
    st.just(HelloRequest()),
    st.builds(Wheels, i8, i8),
    st.just(Stop()),
    st.builds(Config, u8, u16),
    st.just(StatusRequest()),
)
ROBOT_MESSAGES: st.SearchStrategy[Message] = st.one_of(
    st.builds(Hello, u8, u16, st.integers(1, MAX_SENSORS), u16, u16, u8),
    st.builds(Sensors, u16, u8, u8, st.lists(u8, min_size=1, max_size=MAX_SENSORS).map(tuple)),
    st.builds(ConfigAck, u8, u16, u8),
    st.builds(Status, u16, u16, u16, u16, u16, u16),
)


@dataclass(frozen=True)
class Damage:
    """What happens to one frame's body on the way: nothing, a flipped bit, a lost byte, or the rest cut off."""

    kind: str
    position: int
    bit: int


damage = st.builds(
    Damage,
    st.sampled_from(["intact", "intact", "flip", "drop", "cut"]),
    st.integers(0, 1000),
    st.integers(0, 7),
)


def damaged(wire: bytes, how: Damage) -> bytes:
    body = bytearray(wire[1:-1])
    at = how.position % len(body)
    if how.kind == "flip":
        body[at] ^= 1 << how.bit
    elif how.kind == "drop":
        del body[at]
    elif how.kind == "cut":
        return b"\x00" + bytes(body[:at])
    return b"\x00" + bytes(body) + b"\x00"


def feed_in_chunks(decoder: FrameDecoder, stream: bytes, cuts: list[int]) -> list[Frame]:
    edges = sorted({0, len(stream), *(c % (len(stream) + 1) for c in cuts)})
    return [frame for a, b in itertools.pairwise(edges) for frame in decoder.feed(stream[a:b], now=0.0)]


@FUZZ
@given(data=st.binary(max_size=600), cuts=st.lists(st.integers(0, 600), max_size=20))
def test_random_bytes_never_raise(data: bytes, cuts: list[int]) -> None:
    for direction in Direction:
        decoder = FrameDecoder(direction)
        frames = feed_in_chunks(decoder, data, cuts)
        assert all(frame.message.DIRECTION is direction for frame in frames)
        assert len(decoder._buffer) <= MAX_ENCODED
        assert decoder.counters.frames == len(frames)


@FUZZ
@given(
    robot=st.booleans(),
    data=st.data(),
    garbage=st.lists(st.binary(max_size=40), min_size=1, max_size=30),
    cuts=st.lists(st.integers(0, 2000), max_size=30),
)
def test_damaged_streams_accept_exactly_the_intact_frames(
    robot: bool, data: st.DataObject, garbage: list[bytes], cuts: list[int]
) -> None:
    direction = Direction.ROBOT_TO_HOST if robot else Direction.HOST_TO_ROBOT
    messages = data.draw(st.lists(ROBOT_MESSAGES if robot else HOST_MESSAGES, min_size=1, max_size=30))
    stream = bytearray()
    intact: list[Frame] = []
    for seq, message in enumerate(messages):
        how = data.draw(damage)
        stream += garbage[seq % len(garbage)]
        stream += damaged(encode_frame(message, seq), how)
        if how.kind == "intact":
            intact.append(Frame(seq, message))
    decoder = FrameDecoder(direction)
    assert feed_in_chunks(decoder, bytes(stream), cuts) == intact
