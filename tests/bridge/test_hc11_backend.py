"""Hc11Backend: the firmware on the board as the emulator front's robot, tied to a simulated light world."""

from __future__ import annotations

import pytest
import torch

from bridge.emulator.backend import RobotBackend
from bridge.emulator.hc11 import Hc11Backend
from bridge.emulator.simulated import SimulatedRobot, experiment_world
from bridge.protocol import Direction, FrameDecoder, Sensors, Wheels, encode_frame


def frames_of(data: bytes) -> list[Sensors]:
    return [
        f.message
        for f in FrameDecoder(Direction.ROBOT_TO_HOST).feed(data, 0.0)
        if isinstance(f.message, Sensors)
    ]


def test_is_a_robot_backend_run_to_the_fronts_robot_time() -> None:
    backend = Hc11Backend(experiment_world(seed=0))
    assert isinstance(backend, RobotBackend)
    backend.advance(0.013)
    assert backend.robot.seconds == pytest.approx(0.013, abs=1e-5)
    backend.advance(0.033)  # the front's next slice
    assert backend.robot.seconds == pytest.approx(0.033, abs=1e-5)
    backend.advance(0.001)  # the past: nothing to do
    assert backend.robot.seconds == pytest.approx(0.033, abs=1e-5)


def test_samples_are_the_worlds_counts_at_the_firmwares_instants() -> None:
    world = experiment_world(seed=3)
    backend = Hc11Backend(world)
    data = b"".join(backend.advance(k * 0.01) for k in range(1, 40))
    samples = frames_of(data)
    truths = backend.truths()
    assert [s.time_ms for s in samples] == [t.robot_ms for t in truths][: len(samples)]
    assert [s.time_ms for s in samples][:3] == [50, 100, 150]
    twin = experiment_world(seed=3)  # the same world sampled at the same instants gives the same counts
    for sample in samples:
        twin.step(sample.time_ms / 1000 + 0.0011 - float(twin.time[0]))
        expected = tuple(int(c) for c in twin.counts()[0].tolist())
        with torch.no_grad():
            twin.samples += 1
        assert sample.readings == pytest.approx(expected, abs=1)


def test_wheel_commands_turn_the_simulated_robot() -> None:
    world = experiment_world(seed=0)
    backend = Hc11Backend(world)
    backend.advance(0.01)
    backend.receive(encode_frame(Wheels(left=-64, right=64), seq=0), 0.01)
    t = 0.01
    while t < 0.4:
        t += 0.01
        backend.advance(t)
    assert world.wheels[0].tolist() == pytest.approx([-64 / 127, 64 / 127], abs=1e-3)
    assert float(world.true_heading[0]) > 0.2  # turned counter-clockwise
    assert backend.truths()[-1].wheels == pytest.approx((-64 / 127, 64 / 127), abs=1e-3)


def test_firmware_line_and_headroom() -> None:
    backend = Hc11Backend(experiment_world(seed=0), clock=iter([0.0, 0.05]).__next__)
    backend.advance(0.02)
    assert backend.headroom() == pytest.approx(0.02 / 0.05)
    line = backend.firmware_line()
    assert line.startswith(f"firmware sha256={backend.robot.image.sha256()} instructions=")
    assert line.endswith(f"cycles={backend.robot.board.cpu.cycles}")


def test_rejects_a_world_it_cannot_be() -> None:
    with pytest.raises(ValueError, match="B = 2"):
        Hc11Backend(experiment_world(seed=0).__class__([[], []]))


def test_a_reset_restarts_the_clock_the_truths_carry() -> None:
    backend = Hc11Backend(experiment_world(seed=0))
    backend.advance(0.02)
    for k in range(1, 13):
        backend.advance(k * 0.02)
    backend.robot.board.reset()  # as the COP or the reset pin would
    data = b"".join(backend.advance(0.24 + k * 0.02) for k in range(1, 10))
    messages = [f.message for f in FrameDecoder(Direction.ROBOT_TO_HOST).feed(data, 0.0)]
    assert type(messages[0]).__name__ == "Hello" and getattr(messages[0], "reason", None) == 1
    times = [m.time_ms for m in messages if isinstance(m, Sensors)]
    assert times[:2] == [50, 100]
    assert [t.robot_ms for t in backend.truths()][-len(times) :] == times


def test_firmware_and_python_robot_send_the_same_samples_in_the_same_world() -> None:
    def run(backend: RobotBackend) -> list[Sensors]:
        out, seq = b"", 0
        for k in range(1, 301):
            t = k * 0.01
            if k % 5 == 2:  # mid-period, so both have applied it by the next sampling instant
                command = Wheels(left=30, right=-30) if k < 150 else Wheels(left=0, right=0)
                backend.receive(encode_frame(command, seq), t)
                seq += 1
            out += backend.advance(t)
        return frames_of(out)

    python = run(SimulatedRobot(experiment_world(seed=5)))
    firmware = run(Hc11Backend(experiment_world(seed=5)))
    assert len(firmware) >= 58
    assert firmware == python[: len(firmware)]
    assert len({s.readings for s in firmware}) > 10  # the robot turned: the readings changed
