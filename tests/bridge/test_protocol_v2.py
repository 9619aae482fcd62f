"""Protocol version 2 (``docs/protocol.md``, "Version 2"): its vectors against the codec, a v1 link that does
not know them, and the onboard firmware on the emulated board answering them as the codec reads them."""

from __future__ import annotations

import pytest
from vectors import V2_ACCEPTED, V2_ACCEPTED_IDS

from bridge.firmware import ONBOARD_IMAGE
from bridge.hc11.robot import Hc11Robot
from bridge.hc11.srecord import load_srecords
from bridge.protocol import (
    FIRMWARE_HC11,
    STATE_BYTES,
    ConfigAck,
    Direction,
    Frame,
    FrameDecoder,
    Hello,
    Message,
    State,
    StateAck,
    StateRequest,
    StateWrite,
    Telemetry,
    encode_frame,
    message_types,
)
from neotorch.neotaxis.onboard import OnboardParams


def test_the_vectors_cover_every_message_version_2_adds() -> None:
    added = set(message_types(2).values()) - set(message_types(1).values())
    assert {StateRequest, StateWrite, State, StateAck, Telemetry} == added
    assert added <= {type(m) for m, _, _ in V2_ACCEPTED}


@pytest.mark.parametrize(("message", "seq", "wire"), V2_ACCEPTED, ids=V2_ACCEPTED_IDS)
def test_a_version_2_vector_encodes_and_decodes_whole_and_byte_at_a_time(message: Message, seq: int, wire: bytes) -> None:
    assert encode_frame(message, seq, version=2) == wire
    whole = FrameDecoder(message.DIRECTION, version=2)
    assert whole.feed(wire, now=0.0) == [Frame(seq, message)]
    single = FrameDecoder(message.DIRECTION, version=2)
    assert [f for k in range(len(wire)) for f in single.feed(wire[k : k + 1], now=0.0)] == [Frame(seq, message)]
    v1 = FrameDecoder(message.DIRECTION)  # another version's CRC: a v1 link drops every v2 frame
    assert v1.feed(wire, now=0.0) == [] and v1.counters.crc_errors == 1


def test_a_v1_link_does_not_know_version_2s_types() -> None:
    decoder = FrameDecoder(Direction.HOST_TO_ROBOT)
    assert decoder.feed(encode_frame(StateRequest(offset=0), 1), now=0.0) == []
    assert decoder.counters.unknown_type == 1


def test_telemetry_reads_its_decision_and_mode() -> None:
    (telemetry,) = [m for m, _, _ in V2_ACCEPTED if isinstance(m, Telemetry)]
    assert (telemetry.decision, telemetry.mode) == (1, 1)  # the left sensor, turning
    idle = Telemetry(time_ms=0, flags=0, readings=(0,) * 4, novelty=(0,) * 4, winner=(0,) * 4, decided=0x20)
    assert (idle.decision, idle.mode) == (-1, 2)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: StateWrite(offset=0, data=bytes(7)), "StateWrite.data: expected 8 bytes"),
        (lambda: StateRequest(offset=0x10000), r"StateRequest.offset: expected an integer in \[0, 65535\]"),
        (lambda: State(offset=STATE_BYTES, data=bytes(12)), r"State.offset: expected an integer in \[0, 383\]"),
        (lambda: Telemetry(time_ms=0, flags=0, readings=(0,) * 3, novelty=(0,) * 4, winner=(0,) * 4, decided=0),
         "Telemetry.readings: expected a tuple of 4 bytes"),
    ],
)
def test_a_version_2_message_out_of_its_wire_range_is_refused(make: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        make()  # type: ignore[operator]


def test_the_onboard_firmware_answers_the_host_vectors_as_the_codec_reads_them() -> None:
    """Each host-to-robot vector, as it is on the wire, to the onboard image in host mode; the answers read by
    the host's version 2 decoder."""
    robot = Hc11Robot(
        load_srecords(ONBOARD_IMAGE), eeprom=OnboardParams.for_network("som", start_mode=0).to_eeprom()
    )
    sent = {type(m).__name__ + str(getattr(m, "key", getattr(m, "offset", ""))): w for m, _, w in V2_ACCEPTED}
    decoders = [FrameDecoder(Direction.ROBOT_TO_HOST, version=2)]
    robot.run_until(0.2)
    robot.take_output()

    def answer(name: str) -> list[Message]:
        decoder = decoders[-1]
        robot.receive(sent[name])
        robot.run_until(robot.seconds + 0.1)
        frames = decoder.feed(robot.take_output(), now=robot.seconds)
        return [f.message for f in frames if not isinstance(f.message, (Hello, Telemetry)) or name == "HelloRequest"]

    (hello,) = [m for m in answer("HelloRequest") if isinstance(m, Hello)]
    assert (hello.version, hello.firmware_id) == (2, FIRMWARE_HC11 + 1)
    decoders.append(FrameDecoder(Direction.ROBOT_TO_HOST, version=2))  # v2 from here on, each frame whole
    decoder = decoders[-1]
    assert next(m for m in answer("StateRequest0") if isinstance(m, State)).offset == 0
    assert next(m for m in answer("StateRequest372") if isinstance(m, State)).offset == 372
    assert StateAck(offset=8, result=0) in answer("StateWrite8")  # host mode: written
    assert ConfigAck(key=70, value=32, result=0) in answer("Config70")  # the learning rate, programmed
    assert ConfigAck(key=4, value=90, result=0) in answer("Config4")  # relearn
    assert ConfigAck(key=3, value=1, result=0) in answer("Config3")  # onboard from now on
    robot.run_until(robot.seconds + 0.2)
    telemetry = [f.message for f in decoder.feed(robot.take_output(), now=robot.seconds)]
    assert telemetry and all(isinstance(m, Telemetry) for m in telemetry)
    assert decoder.counters.drops() == 0
