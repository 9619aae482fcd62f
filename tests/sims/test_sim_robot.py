"""SimRobot: the Robot protocol over a light world."""

from __future__ import annotations

import math

import pytest
import torch

from neotorch.neotaxis.robot import Robot, SensorFrame
from sims.lights import LightSpec
from sims.sim_robot import SimRobot
from sims.world import LightWorld


def make(batch: int = 3, **kwargs: object) -> SimRobot:
    lamp = LightSpec(bearing_deg=90.0, distance=1.0)
    return SimRobot(LightWorld([[lamp]] * batch, **kwargs))  # type: ignore[arg-type]


def test_satisfies_the_robot_protocol() -> None:
    robot = make()
    assert isinstance(robot, Robot)
    assert (robot.batch_size, robot.sensors) == (3, 4)
    assert robot.sensor_bearings.tolist() == pytest.approx([0.0, math.pi / 2, math.pi, 3 * math.pi / 2])
    assert "SimRobot(batch_size=3" in repr(robot)


def test_read_advances_time_and_holds_the_command() -> None:
    robot = make(batch=2, sample_period=0.1)
    frame = robot.read()
    assert isinstance(frame, SensorFrame)
    assert frame.readings.shape == (2, 4) and frame.timestamp.tolist() == pytest.approx([0.1, 0.1])
    robot.drive(torch.tensor([[-1.0, 1.0], [0.0, 0.0]]))
    turn_time = (math.pi / 2) / robot.turn_rate
    while float(robot.world.time[0]) + 1e-9 < 0.1 + turn_time - 0.05:
        robot.read()
    robot.stop()
    heading_at_stop = robot.world.true_heading.clone()
    robot.read()
    assert torch.equal(robot.world.true_heading, heading_at_stop)  # stopped: no motion over the next sample
    assert float(heading_at_stop[1]) == 0.0
    assert abs(float(heading_at_stop[0]) - math.pi / 2) <= robot.turn_rate * 0.1  # within one sample's turn


def test_open_loop_quarter_turn_faces_the_light() -> None:
    robot = make(batch=1, sample_period=math.pi / 2 / 3.3333333333333335 / 10)
    before = robot.read().readings
    robot.drive(torch.tensor([[-1.0, 1.0]]))
    for _ in range(10):
        robot.read()
    robot.stop()
    after = robot.read().readings
    assert int(before.argmax()) == 1 and int(after.argmax()) == 0
    assert float(robot.world.light_angles()[0, 0]) == pytest.approx(0.0, abs=1e-9)
