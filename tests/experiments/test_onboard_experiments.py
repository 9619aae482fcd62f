"""The chip's networks in the experiments (``--network onboard-*``): the simulator's robots are driven by the
onboard firmware's reference, the same system the firmware is held against bit for bit."""

from __future__ import annotations

import json
import math

import pytest
import torch

from bridge.cli import main
from neotorch.neotaxis import AgentConfig, SensorFrame
from neotorch.neotaxis.onboard import Onboard
from sims.experiments.runner import for_batch, profile, simulate
from sims.scenario import load_scenario
from sims.sim_robot import SimRobot

SHORT = ["--set", "timing.stage=6.0", "--set", "timing.lead_in=2.0", "--set", "timing.window=3.0"]


def test_a_batch_of_onboard_robots_decides_as_the_chips_reference_fed_what_they_read() -> None:
    scenario = load_scenario(overrides=["timing.stage=5.0"])
    variant = scenario.variants()[0]
    config = for_batch(profile("default"), "onboard-kmeans", True)
    seeds = [3, 4]
    rec = simulate(scenario, [variant.lights] * 2, seeds, config, 14.0)
    assert bool((rec.decision >= 0).any()) and bool((rec.turn != 0).any())  # the robots turned
    assert torch.equal(rec.novelty * 255, (rec.novelty * 255).round())  # the chip's bytes
    robot = SimRobot(scenario.make_world([variant.lights], [0]))
    agent = AgentConfig(turn_rate_dps=math.degrees(robot.turn_rate))
    chip = Onboard.for_robots(config.system, agent, seeds, sensor_bearings=robot.sensor_bearings)
    for k in range(rec.time.shape[0]):
        step = chip.step(SensorFrame(readings=rec.readings[k], timestamp=rec.time[k]))
        assert torch.equal(step.decision, rec.decision[k]) and torch.equal(step.mode, rec.mode[k]), k


def test_table1_reports_the_onboard_networks(capsys: pytest.CaptureFixture[str]) -> None:
    args = ["experiment", "table1", "--network", "onboard-som", "--forgetting", "off", "--seeds", "1", "--json"]
    assert main([*args, *SHORT]) == 0
    captured = capsys.readouterr()
    rows = json.loads(captured.out)
    assert len(rows) == 12 and {r["network"] for r in rows} == {"onboard-som"}
    assert "onboard-som" in captured.err


def test_an_onboard_network_refuses_what_the_chip_cannot_run(capsys: pytest.CaptureFixture[str]) -> None:
    args = ["experiment", "table1", "--network", "onboard-kmeans", "--set", "agent.scan_on_novelty=true"]
    assert main([*args, "--seeds", "1", *SHORT]) == 2
    assert "scan_on_novelty: the chip runs False only, got True" in capsys.readouterr().err
