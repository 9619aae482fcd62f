"""The onboard image's protocol v2 on the emulated board: the link's version follows the host's HELLO_REQ,
telemetry every sample, modes, the parameter block programmed into the EEPROM, the learned state read and
written (docs/onboard.md, "Protocol v2"). Frames are built and read here from the wire format itself."""

from __future__ import annotations

import pytest

from bridge.firmware import ONBOARD_IMAGE, ONBOARD_RAM_SYMBOLS
from bridge.hc11.robot import Hc11Robot
from bridge.hc11.srecord import load_srecords
from bridge.protocol import Config, HelloRequest, cobs, encode_frame
from bridge.protocol.codec import frame_check
from neotorch.neotaxis.onboard import HOLD, OnboardParams

STATE_BYTES, STATE_CHUNK, WRITE_CHUNK = 384, 12, 8
T_STATE_REQ, T_STATE_WRITE, T_HELLO, T_ACK, T_STATE, T_STATE_ACK, T_TELEMETRY = 7, 8, 0x81, 0x83, 0x85, 0x86, 0x87


class Link:
    """A host of either protocol version on the chip's serial line, reading whole frames back."""

    def __init__(self, params: OnboardParams) -> None:
        self.robot = Hc11Robot(load_srecords(ONBOARD_IMAGE), eeprom=params.to_eeprom())
        self.seq = 0
        self._pending = b""
        self.frames: list[tuple[int, bytes]] = []  # (version, body without the CRC)

    def send(self, body: bytes, version: int = 2) -> None:
        crc = frame_check(bytes([body[0], self.seq]) + body[1:], version)
        payload = bytes([body[0], self.seq]) + body[1:] + bytes([crc & 0xFF, crc >> 8])
        self.robot.receive(b"\0" + cobs.encode(payload) + b"\0")
        self.seq = (self.seq + 1) % 256

    def message(self, message: object, version: int = 2) -> None:
        self.robot.receive(encode_frame(message, self.seq, version=version))  # type: ignore[arg-type]
        self.seq = (self.seq + 1) % 256

    def run(self, seconds: float) -> list[tuple[int, bytes]]:
        self.robot.run_until(self.robot.seconds + seconds)
        data = self._pending + self.robot.take_output()
        *whole, self._pending = data.split(b"\0")
        new = []
        for chunk in whole:
            if chunk:
                body = cobs.decode(chunk)
                crc = body[-2] | body[-1] << 8
                (version,) = [v for v in (1, 2) if frame_check(body[:-2], v) == crc]
                new.append((version, body[:-2]))
        self.frames += new
        return new

    def until(self, kind: int, timeout: float = 0.3) -> bytes:
        """Run until a frame of ``kind`` arrives; its body."""
        waited = 0.0
        while waited < timeout:
            found = self.of_type(kind, self.run(0.002))
            if found:
                return found[-1][1]
            waited += 0.002
        raise AssertionError(f"no frame of type {kind:02x} within {timeout} s")

    def request(self, body: bytes, kind: int) -> bytes:
        """Send ``body`` (stop and wait) and return the body of the answer of ``kind``."""
        self.send(body)
        return self.until(kind)

    def config(self, key: int, value: int, version: int = 2) -> bytes:
        self.message(Config(key=key, value=value), version=version)
        return self.until(T_ACK)[2:]

    def of_type(self, kind: int, frames: list[tuple[int, bytes]] | None = None) -> list[tuple[int, bytes]]:
        return [f for f in (self.frames if frames is None else frames) if f[1][0] == kind]

    def state(self) -> bytes:
        memory = self.robot.board.cpu.mem
        start = ONBOARD_RAM_SYMBOLS["state"]
        return bytes(memory[start : start + STATE_BYTES])


def test_a_v2_host_gets_v2_frames_and_telemetry_and_a_v1_host_v1_again() -> None:
    link = Link(OnboardParams.for_network("som", warmup_ms=300))
    link.robot.set_sensors([0.1, 0.9, 0.1, 0.1])
    first = link.run(0.12)
    assert {version for version, _ in first} == {1}  # after reset: v1, the reset HELLO and SENSORS
    link.message(HelloRequest(), version=2)
    frames = link.run(0.2)
    (hello,) = link.of_type(T_HELLO, frames)
    assert hello[0] == 2 and hello[1][2] == 2 and hello[1][3:5] == bytes.fromhex("6812")  # version, firmware
    telemetry = link.of_type(T_TELEMETRY, frames)
    assert len(telemetry) >= 3 and {v for v, _ in telemetry} == {2}
    body = link.until(T_TELEMETRY)  # the frame of the last cycle: its RAM is the chip's until the next
    memory, at = link.robot.board.cpu.mem, ONBOARD_RAM_SYMBOLS
    assert body[5:9] == bytes([26, 230, 26, 26])  # the readings
    novelty = bytes(memory[at["nov"] : at["nov"] + 4])
    assert body[9:13] == novelty
    winners = [memory[at["win"] + s] | (0x80 if novelty[s] == 255 else 0) for s in range(4)]
    assert list(body[13:17]) == winners
    assert body[17] >> 4 in (HOLD, 0) and body[17] & 7 == (memory[at["decision"]] + 1) % 256
    link.message(HelloRequest(), version=1)
    later = link.run(0.12)
    assert {version for version, _ in later} == {1} and not link.of_type(T_TELEMETRY, later)


def test_the_learned_state_is_read_and_written_in_host_mode_only() -> None:
    params = OnboardParams.for_network("kmeans", warmup_ms=200)
    source, target = Link(params), Link(OnboardParams.for_network("kmeans", seed=9))
    for link in (source, target):
        link.robot.set_sensors([0.1, 0.5, 0.2, 0.3])
        link.message(HelloRequest())
    source.run(1.0)  # it learns for a while
    target.run(0.1)
    refused = target.request(bytes([T_STATE_WRITE, 0, 0]) + bytes(WRITE_CHUNK), T_STATE_ACK)
    assert refused[2:] == bytes([0, 0, 3])  # onboard: the filters run, nothing written
    for link in (source, target):
        assert link.config(3, 0) == bytes([3, 0, 0, 0])  # host mode: the filters stop
    snapshot = b""
    for offset in range(0, STATE_BYTES, STATE_CHUNK):
        reply = source.request(bytes([T_STATE_REQ]) + offset.to_bytes(2, "big"), T_STATE)
        assert reply[2:4] == offset.to_bytes(2, "big")
        snapshot += reply[4:]
    assert snapshot == source.state() and target.state() != snapshot
    for offset in range(0, STATE_BYTES, WRITE_CHUNK):
        chunk = snapshot[offset : offset + WRITE_CHUNK]
        ack = target.request(bytes([T_STATE_WRITE]) + offset.to_bytes(2, "big") + chunk, T_STATE_ACK)
        assert ack[2:] == offset.to_bytes(2, "big") + b"\0"
    assert target.state() == snapshot
    past = (STATE_BYTES - STATE_CHUNK + 1).to_bytes(2, "big")
    assert target.request(bytes([T_STATE_REQ]) + past, T_STATE_ACK)[4] == 1


def test_a_parameter_is_programmed_into_the_eeprom_with_its_checksum_and_v1_does_not_know_the_keys() -> None:
    link = Link(OnboardParams.for_network("som"))
    link.message(HelloRequest(), version=1)
    assert link.config(0x40 + 6, 32, version=1) == bytes([0x46, 0, 0, 1])  # v1: unknown, as on the host image
    link.message(HelloRequest())
    assert link.config(0x40 + 6, 32) == bytes([0x46, 0, 32, 0])  # the learning rate: 32/256
    assert link.config(0x40 + 6, 300) == bytes([0x46, 0, 32, 2])  # not a byte: refused, the byte in force
    eeprom = bytes(link.robot.board.cpu.mem[0xB600:0xB800])
    assert OnboardParams.from_eeprom(eeprom) == OnboardParams.for_network("som", lr=32)
    assert link.robot.board.eeprom.short_pulses == 0
    assert link.config(4, 0x5A) == bytes([4, 0, 0x5A, 0])  # relearn: the filters start from the seed again


@pytest.mark.parametrize("value", [2, 0xFFFF])
def test_an_unknown_mode_is_refused_and_the_mode_reported(value: int) -> None:
    link = Link(OnboardParams.for_network("tkm"))
    link.message(HelloRequest())
    assert link.config(3, value) == bytes([3, 0, 1, 2])  # onboard (1), out of range
