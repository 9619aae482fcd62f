"""The host's version 2 against the firmware on the emulated board, in process: the version negotiated (and a
v1 robot spoken to in v1), telemetry as samples, the learned state read and restored across a reset
(:class:`~bridge.protocol.host_link.HostLink`, :class:`~bridge.protocol.state_transfer.StateTransfer`)."""

from __future__ import annotations

import pytest

from bridge.firmware import ONBOARD_IMAGE, ONBOARD_RAM_SYMBOLS
from bridge.hc11.robot import Hc11Robot
from bridge.hc11.srecord import load_srecords
from bridge.protocol import FIRMWARE_HC11, STATE_BYTES, Config, ConfigKey
from bridge.protocol.host_link import (
    ConfigDone,
    Handshake,
    HostLink,
    LinkEvent,
    RequestFailed,
    RobotReset,
    Sample,
)
from bridge.protocol.state_transfer import MODE_HOST, MODE_ONBOARD, StateTransfer
from neotorch.neotaxis.onboard import HOLD, OnboardParams

DARK = [0.1, 0.1, 0.1, 0.1]


class Wire:
    """A host link and the emulated board, bytes moved between them every ``step`` seconds of board time."""

    def __init__(self, robot: Hc11Robot, version: int = 2) -> None:
        self.robot = robot
        self.link = HostLink(version=version)
        self.link.connect(now=0.0)
        self.events: list[LinkEvent] = []

    def run(self, seconds: float, step: float = 0.004) -> list[LinkEvent]:
        new: list[LinkEvent] = []
        end = self.robot.seconds + seconds
        while self.robot.seconds < end - 1e-6:  # (to the nearest E cycle)
            self.robot.run_until(min(end, self.robot.seconds + step))
            now, data = self.robot.seconds, self.robot.take_output()
            new += self.link.receive(data, now) if data else self.link.tick(now)
            self.robot.receive(self.link.data_to_send())
        self.events += new
        return new

    def transfer(self, transfer: StateTransfer, timeout: float = 6.0) -> StateTransfer:
        """Carry ``transfer`` out to its end (or ``timeout`` seconds of board time)."""
        for request in transfer.start():
            self.link.request(request, self.robot.seconds)
        waited = 0.0
        while not transfer.finished and waited < timeout:
            for event in self.run(0.02):
                for request in transfer.take(event):
                    self.link.request(request, self.robot.seconds)
            waited += 0.02
        assert transfer.finished, f"{transfer} within {timeout} s"
        return transfer

    def state(self) -> bytes:
        start = ONBOARD_RAM_SYMBOLS["state"]
        return bytes(self.robot.board.cpu.mem[start : start + STATE_BYTES])

    def samples(self, events: list[LinkEvent] | None = None) -> list[Sample]:
        return [e for e in (self.events if events is None else events) if isinstance(e, Sample)]


def onboard(network: str = "kmeans", **params: int) -> Hc11Robot:
    robot = Hc11Robot(load_srecords(ONBOARD_IMAGE), eeprom=OnboardParams.for_network(network, **params).to_eeprom())
    robot.set_sensors(DARK)
    return robot


def test_a_v2_host_gets_the_onboard_robots_telemetry_as_samples() -> None:
    wire = Wire(onboard())
    wire.run(0.5)
    (handshake,) = [e for e in wire.events if isinstance(e, Handshake)]
    assert (handshake.hello.version, handshake.hello.firmware_id, wire.link.version) == (2, FIRMWARE_HC11 + 1, 2)
    samples = wire.samples()
    telemetry = [s.telemetry for s in samples if s.telemetry is not None]
    assert len(telemetry) >= 5 and samples[-1].telemetry is not None  # v1 SENSORS before the handshake only
    assert all(t.readings == (26, 26, 26, 26) and t.mode == HOLD for t in telemetry)  # the warm-up: holding still
    assert [s.robot_ms for s in samples] == sorted(s.robot_ms for s in samples)
    assert wire.link.counters.drops() == 0


def test_a_v2_host_speaks_v1_to_a_robot_that_knows_nothing_else() -> None:
    robot = Hc11Robot()  # the host image: protocol v1 only
    wire = Wire(robot)
    wire.run(1.6)
    failed = [e for e in wire.events if isinstance(e, RequestFailed)]
    (handshake,) = [e for e in wire.events if isinstance(e, Handshake)]
    assert len(failed) == 1 and handshake.hello.version == 1 and wire.link.version == 1
    assert wire.samples() and all(s.telemetry is None for s in wire.samples())


def test_the_state_read_in_host_mode_is_the_robots_and_a_restore_writes_it_exactly() -> None:
    source = Wire(onboard(start_mode=0))
    source.run(0.3)
    wanted = bytes((7 * k + 3) % 256 for k in range(STATE_BYTES))
    target = Wire(onboard(start_mode=0, seed=5))
    target.run(0.3)
    restore = target.transfer(StateTransfer.restore(wanted))
    assert restore.done and restore.mode == MODE_HOST and target.state() == wanted  # host mode: it stays there
    read = target.transfer(StateTransfer.read())
    assert read.done and read.data == wanted
    assert source.transfer(StateTransfer.read()).data == source.state() != wanted


def test_a_reset_robot_gets_back_exactly_what_it_learned_and_decides_from_it() -> None:
    wire = Wire(onboard("som"))
    wire.run(3.0)  # warm-up, then the dark becomes familiar
    wire.link.request(Config(ConfigKey.MODE, MODE_HOST), wire.robot.seconds)
    wire.run(0.2)
    read = wire.transfer(StateTransfer.read())  # host mode: the filters stand still, one state
    assert read.data == wire.state()
    wire.link.request(Config(ConfigKey.MODE, MODE_ONBOARD), wire.robot.seconds)
    learned = [s.telemetry for s in wire.samples(wire.run(0.3)) if s.telemetry is not None]
    wire.robot.board.reset()
    fresh = wire.run(0.4)
    assert any(isinstance(e, RobotReset) for e in fresh)
    forgot = [s.telemetry for s in wire.samples(fresh) if s.telemetry is not None]
    assert forgot and forgot[0].novelty == (255,) * 4  # every winner new: it forgot
    wire.link.request(Config(ConfigKey.MODE, MODE_HOST), wire.robot.seconds)
    wire.run(0.2)
    restore = wire.transfer(StateTransfer.restore(read.data))
    assert restore.done and restore.mode == MODE_HOST and wire.state() == read.data  # every byte back
    wire.link.request(Config(ConfigKey.MODE, MODE_ONBOARD), wire.robot.seconds)
    after = [s.telemetry for s in wire.samples(wire.run(0.3)) if s.telemetry is not None]
    assert [t.novelty for t in after] == [t.novelty for t in learned][: len(after)]  # it goes on as it went


def test_a_reset_during_a_read_ends_it_and_the_handshake_comes_first() -> None:
    wire = Wire(onboard())
    wire.run(0.3)
    read = StateTransfer.read()
    for request in read.start():
        wire.link.request(request, wire.robot.seconds)
    for event in wire.run(0.3):
        read.take(event)
    assert not read.finished
    wire.robot.board.reset()
    for event in wire.run(0.4):
        read.take(event)
    assert read.failure is not None and "no answer" in read.failure
    assert wire.link.handshaken and wire.link.version == 2  # the HELLO_REQ went first, not behind 30 requests
    wire.link.cancel(read.outstanding())
    assert wire.transfer(StateTransfer.read()).done


@pytest.mark.parametrize("value", [2, 0xFFFF])
def test_the_mode_query_changes_nothing(value: int) -> None:
    wire = Wire(onboard())
    wire.run(0.3)
    wire.link.request(Config(ConfigKey.MODE, value), wire.robot.seconds)
    (done,) = [e for e in wire.run(0.2) if isinstance(e, ConfigDone)]
    assert (done.ack.value, done.ack.result) == (MODE_ONBOARD, 2)
    assert all(s.telemetry is not None for s in wire.samples(wire.run(0.2)))
