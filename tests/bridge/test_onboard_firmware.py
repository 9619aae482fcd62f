"""The onboard image on the emulated board: bit for bit its reference (neotorch.neotaxis.onboard), within its cycle,
RAM and stack budgets, untethered from reset, and still a protocol v1 robot in host mode.

The long check (10^4 random cycles per network and every Table 1 stream) is a command:
``python -m bridge.firmware.bitexact --cycles 10000 --table1``; these tests run a few hundred cycles each.
"""

from __future__ import annotations

import pytest
from vectors import ACCEPTED, DROPPED  # read from docs/protocol.md

from bridge.firmware import ONBOARD_IMAGE, ONBOARD_RAM_SYMBOLS, ONBOARD_STACK
from bridge.firmware.bitexact import Comparison, compare, random_stream, table1_params, table1_streams
from bridge.hc11.registers import E_CLOCK_HZ
from bridge.hc11.robot import Hc11Robot
from bridge.hc11.srecord import load_srecords
from bridge.protocol import (
    Config,
    ConfigAck,
    Direction,
    FrameDecoder,
    Hello,
    HelloRequest,
    Sensors,
    Status,
    StatusRequest,
    Wheels,
    encode_frame,
)
from bridge.protocol.robot_link import RobotLink
from neotorch.neotaxis.onboard import HOLD, READY, TURN, OnboardParams
from sims.scenario import load_scenario
from sims.sim_robot import SimRobot

#: 25 % of a 50 ms sample period at a 2 MHz E clock
CYCLE_BUDGET = E_CLOCK_HZ // 20 // 4
PAINT = 0x5A


def assert_agrees(result: Comparison, cycles: int) -> None:
    assert result.cycles == cycles
    assert result.mismatches == 0, result.first
    assert result.decisions >= 1 and result.turns >= 1  # the stream exercised the comparator and a turn
    assert result.costs and max(result.costs) <= CYCLE_BUDGET


@pytest.mark.parametrize(
    ("network", "forgetting"), [("som", True), ("kmeans", False), ("tkm", True)], ids=["som", "kmeans", "tkm"]
)
def test_random_stream_bit_for_bit_within_the_cycle_budget(network: str, forgetting: bool) -> None:
    params = OnboardParams.for_network(network, forgetting=forgetting, seed=11)
    assert_agrees(compare(params, random_stream(3, 90)), 90)


def test_table1_stream_bit_for_bit_through_a_turn() -> None:
    """Experiment 1 to the first turn and its settle period, as the simulated robot's sensors saw them with the reference driving."""
    stream = table1_streams("som", True, [0], variants=[0])[0][:150]
    robot = SimRobot(load_scenario(None, [], name="table1").make_world([[]], [0]))
    assert_agrees(compare(table1_params("som", True, robot, seed=0), stream), 150)


def run(robot: Hc11Robot, seconds: float) -> None:
    robot.run_until(robot.seconds + seconds)


def test_untethered_from_reset_it_turns_by_its_own_clock_and_the_stack_fits() -> None:
    """No host: after reset the chip holds still, then turns towards a light for exactly the turn's time."""
    params = OnboardParams.for_network("kmeans", seed=5)
    robot = Hc11Robot(load_srecords(ONBOARD_IMAGE), eeprom=params.to_eeprom(), ram_fill=PAINT)
    memory = robot.board.cpu.mem
    at = ONBOARD_RAM_SYMBOLS

    def word(name: str) -> int:
        return int.from_bytes(memory[at[name] : at[name] + 2], "big")

    robot.set_sensors([0.1, 0.1, 0.1, 0.1])
    run(robot, 3.0)
    assert memory[at["omode"]] == READY and robot.wheels() == (0.0, 0.0)
    robot.set_sensors([0.1, 0.9, 0.1, 0.1])  # a light on the left sensor
    for _ in range(60):
        run(robot, 0.05)
        if memory[at["omode"]] == TURN:
            break
    assert memory[at["omode"]] == TURN and memory[at["decision"]] == 1
    deadline = word("until")
    assert robot.wheels() == pytest.approx((-1.0, 1.0), abs=1e-3)  # counter-clockwise, full speed
    while word("ms") != deadline - 1:
        run(robot, 0.0005)
    run(robot, 0.0002)
    assert robot.wheels() != (0.0, 0.0)
    while word("ms") != deadline:
        run(robot, 0.0005)
    run(robot, 0.0002)
    assert robot.wheels() == (0.0, 0.0)  # stopped on the deadline's tick
    run(robot, 0.1)
    assert memory[at["omode"]] == HOLD
    board = robot.board
    assert board.unmapped_writes == 0 and board.resets.total() == 1 and board.cop.timeouts == 0


def test_a_host_talking_during_the_cycles_loses_nothing_frames_leave_on_time_and_the_stack_fits() -> None:
    """WHEELS at 20 Hz and bursts of requests while the chip learns and decides: every frame whole, every
    sample's frame sent, the deepest stack byte inside .stack (RAM painted at power-on)."""
    params = OnboardParams.for_network("som", warmup_ms=500, settle_ms=1000, seed=2)
    robot = Hc11Robot(load_srecords(ONBOARD_IMAGE), eeprom=params.to_eeprom(), ram_fill=PAINT)
    decoder = FrameDecoder(Direction.ROBOT_TO_HOST)
    wheels_seq, samples, seq = 0, [], 0
    for k in range(60):
        robot.set_sensors([0.1, 0.9 if k >= 20 else 0.1, 0.1 if k < 40 else 0.8, 0.1])
        data, wheels_seq = encode_frame(Wheels(left=20, right=20), seq), seq
        seq += 1
        if k % 10 == 5:  # requests arriving in the middle of a cycle, back to back
            for message in (StatusRequest(), HelloRequest(), Config(key=2, value=500)):
                data += encode_frame(message, seq)
                seq += 1
        robot.receive(data)
        run(robot, 0.05)
        samples += [f.message for f in decoder.feed(robot.take_output(), 0.0) if isinstance(f.message, Sensors)]
    memory, board = robot.board.cpu.mem, robot.board
    assert decoder.counters.drops() == 0 and board.sci.overruns == 0
    assert [s.time_ms for s in samples] == list(range(50, 50 * (len(samples) + 1), 50)) and len(samples) >= 58
    assert samples[-1].cmd_seq in (wheels_seq - 1, wheels_seq) and not any(s.flags & 0x0C for s in samples)
    assert memory[ONBOARD_RAM_SYMBOLS["omode"]] in (TURN, HOLD, READY) and robot.wheels() != (20 / 127, 20 / 127)
    deepest = next(a for a in ONBOARD_STACK if memory[a] != PAINT)
    assert ONBOARD_STACK.start < deepest  # at least one byte of .stack never used


def test_host_mode_is_protocol_v1_and_an_invalid_block_falls_back_to_it() -> None:
    for eeprom in (OnboardParams(start_mode=0).to_eeprom(), bytes([0xFF]) * 512):
        robot = Hc11Robot(load_srecords(ONBOARD_IMAGE), eeprom=eeprom)
        decoder = FrameDecoder(Direction.ROBOT_TO_HOST)
        robot.receive(encode_frame(HelloRequest(), 0) + encode_frame(Wheels(left=64, right=-64), 1))
        run(robot, 0.12)
        messages = [f.message for f in decoder.feed(robot.take_output(), 0.0)]
        hellos = [m for m in messages if isinstance(m, Hello)]
        assert [h.reason for h in hellos] == [1, 0] and hellos[0].version == 1
        assert [m.cmd_seq for m in messages if isinstance(m, Sensors)][-1] == 1
        assert robot.wheels() == pytest.approx((64 / 127, -64 / 127), abs=1e-3)
        assert robot.board.cpu.mem[ONBOARD_RAM_SYMBOLS["omode"]] == 0x80  # host mode


HOST_VECTORS = [(m, w) for m, _, w in ACCEPTED if m.DIRECTION is Direction.HOST_TO_ROBOT]
#: the v1 vectors of a frame a v1 robot drops; the onboard image takes protocol v2's frames (docs/onboard.md)
V1_DROPS = [(case, direction, wire, counter) for case, direction, wire, counter in DROPPED if "protocol-2" not in case]
DROP_COUNTERS = ("crc_errors", "framing_errors", "oversize", "unknown_type")


@pytest.mark.parametrize(("message", "wire"), HOST_VECTORS, ids=[repr(v[0]) for v in HOST_VECTORS])
def test_in_host_mode_a_v1_vector_has_the_python_robots_effect(message: object, wire: bytes) -> None:
    robot = Hc11Robot(load_srecords(ONBOARD_IMAGE), eeprom=OnboardParams(start_mode=0).to_eeprom())
    robot.receive(wire)
    run(robot, 0.06)
    robot.receive(encode_frame(StatusRequest(), 200))
    run(robot, 0.06)
    link = RobotLink(sensors=4, firmware_id=0x6812)
    link.receive(wire, now_ms=5)
    link.receive(encode_frame(StatusRequest(), 200), now_ms=70)
    kinds = (Hello, ConfigAck, Status)

    def replies(data: bytes) -> list[object]:
        messages = [f.message for f in FrameDecoder(Direction.ROBOT_TO_HOST).feed(data, 0.0)]
        return [m for m in messages if isinstance(m, kinds) and not (isinstance(m, Hello) and m.reason == 1)]

    assert replies(robot.take_output()) == replies(link.data_to_send())
    assert (round(robot.wheels()[0] * 127), round(robot.wheels()[1] * 127)) == link.wheels


@pytest.mark.parametrize(("case", "direction", "wire", "counter"), V1_DROPS, ids=[row[0] for row in V1_DROPS])
def test_in_host_mode_a_v1_drop_is_counted(case: str, direction: Direction, wire: bytes, counter: str) -> None:
    robot = Hc11Robot(load_srecords(ONBOARD_IMAGE), eeprom=OnboardParams(start_mode=0).to_eeprom())
    robot.receive(wire + encode_frame(StatusRequest(), 0))
    run(robot, 0.1)
    messages = [f.message for f in FrameDecoder(Direction.ROBOT_TO_HOST).feed(robot.take_output(), 0.0)]
    (status,) = [m for m in messages if isinstance(m, Status)]
    assert sum(getattr(status, name) for name in DROP_COUNTERS) == 1  # dropped once, nothing acted on
    if direction is Direction.HOST_TO_ROBOT:
        assert getattr(status, counter) == 1
