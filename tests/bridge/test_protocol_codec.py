"""The codec against the vectors of ``docs/protocol.md``, and its unit cases."""

from __future__ import annotations

import pytest
from vectors import ACCEPTED, ACCEPTED_IDS, DROPPED

from bridge import protocol
from bridge.protocol import (
    MAX_ENCODED,
    Config,
    Direction,
    Frame,
    FrameDecoder,
    Hello,
    HelloRequest,
    Message,
    Sensors,
    Stop,
    Wheels,
    cobs,
    encode_frame,
    frame_timeout,
)
from bridge.protocol.crc import crc16_mcrf4xx


def decoder_for(message: Message) -> FrameDecoder:
    return FrameDecoder(message.DIRECTION)


def test_vectors_cover_every_message_type() -> None:
    assert {type(m) for m, _, _ in ACCEPTED} == set(protocol.MESSAGE_TYPES.values())
    assert any(0 in cobs.decode(wire[1:-1]) for _, _, wire in ACCEPTED)
    assert any("version mismatch" in case for case, *_ in DROPPED)


@pytest.mark.parametrize(
    ("message", "seq", "wire"), ACCEPTED, ids=ACCEPTED_IDS
)
def test_vector_encodes(message: Message, seq: int, wire: bytes) -> None:
    assert encode_frame(message, seq) == wire


@pytest.mark.parametrize(("message", "seq", "wire"), ACCEPTED)
def test_vector_decodes_whole_and_byte_at_a_time(message: Message, seq: int, wire: bytes) -> None:
    whole = decoder_for(message)
    assert whole.feed(wire, now=0.0) == [Frame(seq, message)]
    single = decoder_for(message)
    frames = [frame for index in range(len(wire)) for frame in single.feed(wire[index : index + 1], now=0.0)]
    assert frames == [Frame(seq, message)]
    assert whole.counters.drops() == single.counters.drops() == 0


@pytest.mark.parametrize(("message", "seq", "wire"), ACCEPTED)
def test_vector_decodes_with_garbage_around(message: Message, seq: int, wire: bytes) -> None:
    decoder = decoder_for(message)
    garbage = bytes([0x55, 0x00, 0x13, 0x37, 0xFF])
    assert decoder.feed(garbage + wire + garbage + wire, now=0.0) == [Frame(seq, message)] * 2
    assert decoder.counters.frames == 2
    assert decoder.counters.drops() >= 1  # the bytes between the two frames are a damaged candidate


@pytest.mark.parametrize(("case", "direction", "wire", "counter"), DROPPED, ids=[row[0] for row in DROPPED])
def test_dropped_vector_is_counted(case: str, direction: Direction, wire: bytes, counter: str) -> None:
    decoder = FrameDecoder(direction)
    assert decoder.feed(wire, now=0.0) == []
    counts = decoder.counters.as_dict()
    assert counts[counter] == 1, counts
    assert sum(counts.values()) == 1, counts


def test_crc_check_value() -> None:
    assert crc16_mcrf4xx(b"123456789") == 0x6F91
    assert crc16_mcrf4xx(b"56789", crc16_mcrf4xx(b"1234")) == 0x6F91


@pytest.mark.parametrize(
    ("data", "encoded"),
    [
        (b"", "01"),
        (b"\x00", "01 01"),
        (b"\x00\x00", "01 01 01"),
        (b"\x11\x22\x00\x33", "03 11 22 02 33"),
        (b"\x11\x22\x33\x44", "05 11 22 33 44"),
        (bytes(range(1, 255)), "ff " + bytes(range(1, 255)).hex(" ") + " 01"),
    ],
)
def test_cobs_cases(data: bytes, encoded: str) -> None:
    assert cobs.encode(data) == bytes.fromhex(encoded)
    assert cobs.decode(bytes.fromhex(encoded)) == data
    assert len(cobs.encode(data)) <= cobs.encoded_size(len(data))


@pytest.mark.parametrize("bad", ["", "00", "03 11", "02 11 00", "05 11 22"])
def test_cobs_rejects_invalid(bad: str) -> None:
    with pytest.raises(cobs.CobsError):
        cobs.decode(bytes.fromhex(bad))


@pytest.mark.parametrize(
    ("factory", "match"),
    [
        (lambda: Wheels(left=128, right=0), r"Wheels\.left: expected an integer in \[-128, 127\], got 128"),
        (lambda: Wheels(left=0, right=1.5), r"Wheels\.right"),  # type: ignore[arg-type]
        (lambda: Wheels(left=True, right=0), r"Wheels\.left"),
        (lambda: Config(key=256, value=0), r"Config\.key"),
        (lambda: Config(key=1, value=-1), r"Config\.value: expected an integer in \[0, 65535\]"),
        (
            lambda: Hello(1, 0x100, 25, 50, 500, 0),
            r"Hello\.sensors: expected an integer in \[1, 24\], got 25",
        ),
        (lambda: Sensors(0, 0, 0, ()), r"Sensors\.readings: expected a tuple of 1 to 24"),
        (lambda: Sensors(0, 0, 0, [1, 2]), r"Sensors\.readings"),  # type: ignore[arg-type]
        (
            lambda: Sensors(0, 0, 0, (1, 256)),
            r"Sensors\.readings\[1\]: expected an integer in \[0, 255\], got 256",
        ),
        (lambda: Sensors(65536, 0, 0, (1,)), r"Sensors\.time_ms"),
    ],
)
def test_messages_validate_fields(factory: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        factory()  # type: ignore[operator]


def test_encode_frame_validates_seq() -> None:
    with pytest.raises(ValueError, match=r"expected seq as an integer in \[0, 255\], got 256"):
        encode_frame(Stop(), 256)


def test_decoder_rejects_bad_arguments() -> None:
    with pytest.raises(TypeError, match="HOST_TO_ROBOT, ROBOT_TO_HOST"):
        FrameDecoder("robot")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="positive integer baud rate, got 0"):
        FrameDecoder(Direction.ROBOT_TO_HOST, baudrate=0)


def test_frame_timeout_follows_baud_rate() -> None:
    assert frame_timeout(9600) == pytest.approx(2 * 35 * 10 / 9600)
    assert frame_timeout(4800) == pytest.approx(frame_timeout(9600) * 2)
    assert frame_timeout(115200) == frame_timeout(4_000_000) == 0.05  # never less than a host's delays


def test_frame_cut_off_by_timeout_is_framing_and_its_rest_skipped() -> None:
    wire = encode_frame(Wheels(left=1, right=2), seq=0)
    decoder = FrameDecoder(Direction.HOST_TO_ROBOT, baudrate=9600)
    late = frame_timeout(9600) * 1.01
    assert decoder.feed(wire[:4], now=1.0) == []
    assert decoder.feed(b"", now=1.0 + late) == []
    assert decoder.counters.framing_errors == 1
    # The rest of the cut frame arrives later: skipped up to its closing 00, not counted again.
    assert decoder.feed(wire[4:], now=2.0) == []
    assert decoder.feed(wire, now=2.0) == [Frame(0, Wheels(left=1, right=2))]
    assert decoder.counters.as_dict() == {**decoder.counters.as_dict(), "framing_errors": 1, "frames": 1}


def test_frame_within_timeout_is_kept() -> None:
    wire = encode_frame(Wheels(left=1, right=2), seq=0)
    decoder = FrameDecoder(Direction.HOST_TO_ROBOT, baudrate=9600)
    decoder.feed(wire[:4], now=1.0)
    assert decoder.feed(wire[4:], now=1.0 + frame_timeout(9600) * 0.99) == [Frame(0, Wheels(left=1, right=2))]


def test_oversize_run_is_counted_once_and_buffer_stays_bounded() -> None:
    decoder = FrameDecoder(Direction.ROBOT_TO_HOST)
    decoder.feed(b"\x00" + b"\x11" * 10_000, now=0.0)
    assert decoder.counters.oversize == 1
    assert len(decoder._buffer) <= MAX_ENCODED
    wire = encode_frame(Stop(), 0)
    assert FrameDecoder(Direction.HOST_TO_ROBOT).feed(b"\x00" + b"\x11" * 40 + wire, now=0.0) == [
        Frame(0, Stop())
    ]


def test_sequence_gaps() -> None:
    decoder = FrameDecoder(Direction.HOST_TO_ROBOT)
    stream = b"".join(encode_frame(Stop(), seq) for seq in (254, 255, 2, 3))
    decoder.feed(stream, now=0.0)
    assert decoder.counters.seq_gaps == 2  # 0 and 1 are missing
    decoder.feed(encode_frame(HelloRequest(), 0) + encode_frame(Stop(), 1), now=0.0)
    assert decoder.counters.seq_gaps == 2  # a HELLO_REQ restarts the comparison
    decoder.reset()
    decoder.feed(encode_frame(Stop(), 100), now=0.0)
    assert decoder.counters.seq_gaps == 2  # so does a reset (a reconnect)
    assert decoder.counters.frames == 7


@pytest.mark.parametrize(
    ("seqs", "gaps"),
    [
        ((10, 11, 11, 12), 0),  # a repeated frame
        ((10, 11, 5, 12), 0),  # a late (or replayed) frame
        ((10, 11, 5, 12, 14), 1),  # ... and the comparison goes on from 12
        ((10, 11, 138), 126),  # 126 missing: a step forward of 127
        ((200, 201, 100, 101, 102), 0),  # a sender that started again: two frames in a row behind, one after the other
        ((200, 201, 100, 101, 103), 1),
    ],
)
def test_repeated_and_late_frames_are_not_gaps(seqs: tuple[int, ...], gaps: int) -> None:
    decoder = FrameDecoder(Direction.HOST_TO_ROBOT)
    frames = decoder.feed(b"".join(encode_frame(Stop(), seq) for seq in seqs), now=0.0)
    assert len(frames) == len(seqs)  # the decoder counts; what is done with such frames is the link's business
    assert decoder.counters.seq_gaps == gaps


def test_version_mismatch_fails_every_frame() -> None:
    decoder = FrameDecoder(Direction.HOST_TO_ROBOT, version=2)
    stream = b"".join(
        encode_frame(m, seq)
        for seq, (m, _, _) in enumerate(ACCEPTED)
        if m.DIRECTION is Direction.HOST_TO_ROBOT
    )
    assert decoder.feed(stream, now=0.0) == []
    assert decoder.counters.crc_errors == 8
