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
    Config,
    ConfigAck,
    ConfigKey,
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
from bridge.protocol.host_link import ConfigDone, RequestFailed, StateReply
from bridge.protocol.state_transfer import MODE_HOST, MODE_ONBOARD, StateTransfer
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


def test_a_v2_host_decoder_also_takes_v1_frames_of_v1_types_only() -> None:
    decoder = FrameDecoder(Direction.ROBOT_TO_HOST, version=2, also_v1=True)
    hello = Hello(version=1, firmware_id=FIRMWARE_HC11 + 1, sensors=4, sample_period_ms=50, watchdog_ms=500, reason=1)
    state = State(offset=0, data=bytes(12))
    wire = encode_frame(hello, 0) + encode_frame(state, 1, version=1) + encode_frame(state, 2, version=2)
    frames = decoder.feed(wire, now=0.0)
    assert [(f.message, f.version) for f in frames] == [(hello, 1), (state, 2)]
    assert decoder.counters.unknown_type == 1  # a v2 message in a v1 frame
    assert FrameDecoder(Direction.ROBOT_TO_HOST, version=2).feed(encode_frame(hello, 0), now=0.0) == []
    with pytest.raises(ValueError, match="also_v1 goes with a version above 1"):
        FrameDecoder(Direction.ROBOT_TO_HOST, also_v1=True)


def restore_answers(transfer: StateTransfer, mode: int) -> list[object]:
    """What a robot in ``mode`` answers to a restore's requests, all taken."""
    requests = transfer.start()
    for event in [ConfigDone(ConfigAck(key=3, value=mode, result=2))]:
        requests = transfer.take(event)
    assert [type(r).__name__ for r in requests[:2]] == ["Config", "StateWrite"] and len(requests) == 49
    return requests


def test_a_restore_writes_in_host_mode_and_goes_back_to_the_mode_it_found() -> None:
    data = bytes(range(256)) + bytes(128)
    transfer = StateTransfer.restore(data)
    requests = restore_answers(transfer, MODE_ONBOARD)
    assert requests[0] == Config(ConfigKey.MODE, MODE_HOST)
    assert b"".join(r.data for r in requests[1:] if isinstance(r, StateWrite)) == data
    assert transfer.take(ConfigDone(ConfigAck(key=3, value=0, result=0))) == []
    for request in requests[1:]:
        assert isinstance(request, StateWrite)
        transfer.take(StateReply(StateAck(offset=request.offset + 8 if request.offset < 376 else 0, result=0)))
        last = transfer.take(StateReply(StateAck(offset=request.offset, result=0)))  # (the first is not its answer)
    assert last == [Config(ConfigKey.MODE, MODE_ONBOARD)] and not transfer.finished
    transfer.take(ConfigDone(ConfigAck(key=3, value=1, result=0)))
    assert transfer.done and transfer.mode == MODE_ONBOARD and transfer.outstanding() == []


@pytest.mark.parametrize(
    ("answer", "why"),
    [
        (StateReply(StateAck(offset=0, result=3)), "refused the write at 0: result 3"),
        (ConfigDone(ConfigAck(key=3, value=1, result=2)), "refused mode 0: value 1, result 2"),
        (RequestFailed(Config(ConfigKey.MODE, MODE_HOST), 4), "no answer to Config"),
    ],
)
def test_a_refusal_ends_a_restore_and_says_why(answer: object, why: str) -> None:
    transfer = StateTransfer.restore(bytes(STATE_BYTES))
    requests = restore_answers(transfer, MODE_HOST)
    if isinstance(answer, StateReply):
        transfer.take(ConfigDone(ConfigAck(key=3, value=0, result=0)))
    if isinstance(answer, RequestFailed):
        answer = RequestFailed(requests[0], 4)  # (the request object itself)
    transfer.take(answer)
    assert transfer.finished and not transfer.done and why in str(transfer.failure)
    assert len(transfer.outstanding()) in (48, 49)  # what to cancel on the link


def test_a_read_out_of_range_or_a_bad_mode_answer_fails_and_others_answers_are_passed_over() -> None:
    read = StateTransfer.read()
    read.start()
    read.take(StateReply(State(offset=24, data=bytes(12))))  # not the one asked first: passed over
    read.take(ConfigDone(ConfigAck(key=1, value=50, result=0)))
    assert not read.finished
    read.take(StateReply(StateAck(offset=0, result=1)))
    assert read.failure == "the robot refused to read 12 bytes at 0: result 1"
    query = StateTransfer.restore(bytes(STATE_BYTES))
    query.start()
    query.take(ConfigDone(ConfigAck(key=3, value=7, result=2)))
    assert query.failure is not None and "mode query: value 7" in query.failure
    with pytest.raises(ValueError, match="expected the learned state as 384 bytes, got 12 bytes"):
        StateTransfer.restore(bytes(12))
