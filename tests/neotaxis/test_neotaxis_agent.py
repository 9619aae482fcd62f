"""The agent loop: open-loop turns timed by the robot's timestamps, settle, scan, state."""

from __future__ import annotations

import math

import pytest
import torch

from neotorch.angles import wrap_angle
from neotorch.neotaxis import Neotaxis, NeotaxisConfig
from neotorch.neotaxis.agent import DWELL, HOLD, READY, TURN, Agent, AgentConfig, run
from neotorch.neotaxis.robot import Robot, SensorFrame
from sims.lights import LightSpec
from sims.sim_robot import SimRobot
from sims.world import LightWorld

BEARINGS = torch.tensor([0.0, 90.0, 180.0, 270.0], dtype=torch.float64).deg2rad()


def agent_for(batch: int = 1, **config: object) -> Agent:
    """A K-means agent; acting on a decision at once and settling as a whole robot unless told otherwise."""
    system = Neotaxis(batch, 4, NeotaxisConfig(network="kmeans"), seeds=list(range(batch)))
    settings: dict[str, object] = {"dwell": 0.0, "calm": 0, **config}
    return Agent(system, BEARINGS, AgentConfig(**settings))  # type: ignore[arg-type]


def frame(readings: list[float], t: float) -> SensorFrame:
    return SensorFrame(torch.tensor([readings]), torch.tensor([t], dtype=torch.float64))


def test_wrap_angle() -> None:
    angles = wrap_angle(torch.tensor([0.0, 3 * math.pi / 2, -math.pi / 2, math.pi, -math.pi]))
    assert torch.allclose(angles, torch.tensor([0.0, -math.pi / 2, -math.pi / 2, math.pi, math.pi]))


def test_turns_are_timed_by_the_robots_timestamps_not_by_frames() -> None:
    """Irregular frame times: the turn stops at the first frame at or after start + angle / rate."""
    agent = agent_for(turn_rate_dps=100.0, settle=0.5)
    times = [0.0]
    for k in range(400):
        times.append(times[-1] + (0.03 if k % 3 else 0.08))  # jittered sampling
    dark, light = [0.1, 0.1, 0.1, 0.1], [0.1, 0.1, 0.1, 0.7]  # light on the right sensor
    steps = [agent.step(frame(light if t >= 3.0 else dark, t)) for t in times]
    started = [k for k, s in enumerate(steps) if s.turn[0] != 0]
    assert len(started) >= 1
    k0 = started[0]
    assert float(steps[k0].turn[0]) == -math.pi / 2  # the right sensor: turn clockwise by 90 degrees
    deadline = times[k0] + 0.9  # 90 degrees at 100 degrees/s
    stop = next(k for k, s in enumerate(steps) if k > k0 and s.turn_done[0])
    assert times[stop] >= deadline - 1e-6 and times[stop - 1] < deadline
    # clockwise: left wheel forwards, right backwards; full speed until the last interval
    assert steps[k0].wheels[0].tolist() == [1.0, -1.0]
    # on the last frame the command covers only what is left of the turn in one more interval
    last = stop - 1
    remaining = deadline - times[last]
    interval = times[last] - times[last - 1]
    expected = min(1.0, remaining / interval)
    assert abs(float(steps[last].wheels[0, 0]) - expected) < 1e-6
    assert int(steps[stop].mode[0]) == HOLD and float(steps[stop].wheels.abs().sum()) == 0.0


def test_the_robot_is_blind_while_turning_and_holds_still_before_deciding() -> None:
    agent = agent_for(turn_rate_dps=90.0, settle=1.0)
    modes = []
    for k in range(200):
        readings = [0.1, 0.7 if k >= 60 else 0.1, 0.1, 0.1]
        before = {n: v.clone() for n, v in agent.system.filter.state_dict().items()}
        step = agent.step(frame(readings, 0.05 * k))
        if int(step.mode[0]) == TURN and modes and modes[-1] == TURN:
            after = agent.system.filter.state_dict()
            assert all(torch.equal(before[n], after[n]) for n in before)
        modes.append(int(step.mode[0]))
    assert modes[:20] == [HOLD] * 20  # the start-up settle period
    assert READY in modes and TURN in modes


def test_a_dwell_keeps_the_robot_watching_between_its_decision_and_the_turn() -> None:
    """The same frames as without a dwell decide at the same frame; the turn starts dwell seconds later."""
    runs = {}
    for dwell in (0.0, 0.5):
        agent = agent_for(turn_rate_dps=90.0, settle=1.0, dwell=dwell)
        steps = [agent.step(frame([0.1, 0.9 if k >= 40 else 0.1, 0.1, 0.1], 0.05 * k)) for k in range(80)]
        runs[dwell] = steps, agent
    (plain, _), (dwelling, agent) = runs[0.0], runs[0.5]
    decided = [k for k, s in enumerate(plain) if int(s.decision[0]) >= 0]
    assert decided == [k for k, s in enumerate(dwelling) if int(s.decision[0]) >= 0] == [45]
    started = [(k, round(float(s.turn[0]), 3)) for k, s in enumerate(dwelling) if s.turn[0] != 0]
    assert started == [(55, 1.571)]  # 0.5 s = 10 frames after the decision, the turn it decided on
    assert [int(s.mode[0]) for s in dwelling[45:55]] == [DWELL] * 10
    assert all(float(s.wheels.abs().max()) == 0.0 for s in dwelling[45:55])  # standing still
    # the filters learn while dwelling: the detecting sensor's novelty falls frame by frame
    novelty = [float(s.novelty[0, 1]) for s in dwelling[45:55]]
    assert novelty == sorted(novelty, reverse=True) and novelty[-1] < novelty[0]
    assert [k for k, s in enumerate(dwelling) if s.turn_done[0]] == [75]  # 90 degrees at 90 degrees/s
    assert agent.dwell == 0.5 and "dwell=0.5" in repr(agent)
    assert Agent(Neotaxis(1, 4, NeotaxisConfig(network="gas")), BEARINGS).dwell == 0.0  # the Neural Gas's own
    gwr = Neotaxis(1, 4, NeotaxisConfig(network="gwr"))
    assert Agent(gwr, BEARINGS).dwell == 2.0 and Agent(gwr, BEARINGS, AgentConfig.paper()).dwell == 0.0
    # the configuration is kept with the settings it leaves to the network filled in
    tkm = Agent(Neotaxis(1, 4, NeotaxisConfig(network="tkm")), BEARINGS, AgentConfig(dwell=0.25))
    assert (tkm.config.settle, tkm.config.dwell, tkm.settle) == (10.0, 0.25, 10.0)


def test_a_more_novel_decision_while_dwelling_replaces_the_waiting_one() -> None:
    """A light on the left sensor decides at frame 45 (novelty 1: its lag vectors are new); a light on the back
    sensor from frame 48 decides at 53. It replaces the waiting decision only if it is more novel than that one
    was when it was made, and only with ``redirect``; the dwell then starts again on it."""

    def dwell_run(redirect: bool, waiting_novelty: float | None) -> list[tuple[int, float]]:
        agent = agent_for(turn_rate_dps=90.0, settle=1.0, dwell=1.0, redirect=redirect)
        turns = []
        for k in range(100):
            readings = [0.1, 0.9 if k >= 40 else 0.1, 0.9 if k >= 48 else 0.1, 0.1]
            step = agent.step(frame(readings, 0.05 * k))
            if k == 45:
                assert int(step.decision[0]) == 1 and int(step.mode[0]) == DWELL
                assert float(agent.pending_novelty[0]) == float(step.novelty[0, 1]) == 1.0
                if waiting_novelty is not None:  # as a stimulus whose habituation was half forgotten would be
                    agent.pending_novelty.fill_(waiting_novelty)
            if step.turn[0] != 0:
                turns.append((k, round(float(step.turn[0]), 3)))
        return turns

    # as novel as the waiting decision: the robot turns left 1 s after frame 45, as without the back light
    assert dwell_run(True, None) == dwell_run(False, None) == [(65, 1.571)]
    # more novel (1 against 0.5): the back light's decision at 53 waits its own second, then the half turn
    assert dwell_run(True, 0.5) == [(73, 3.142)]
    assert dwell_run(False, 0.5) == [(65, 1.571)]  # no redirect: what was decided first
    assert AgentConfig().redirect and "redirect" in AgentConfig().to_dict()


def test_against_a_simulated_robot_the_turn_ends_facing_the_light() -> None:
    lamp = LightSpec(bearing_deg=-90.0, distance=1.0, schedule=((2.5, math.inf),))
    world = LightWorld([[lamp]] * 2, seeds=[0, 1])
    robot = SimRobot(world)
    assert isinstance(robot, Robot)
    system = Neotaxis(2, 4, NeotaxisConfig(network="kmeans"), seeds=[0, 1])
    agent = Agent(system, robot.sensor_bearings, AgentConfig(turn_rate_dps=math.degrees(robot.turn_rate)))
    steps = run(agent, robot, 120)
    turned = torch.stack([s.turn for s in steps])
    assert ((turned != 0).sum(0) == 1).all()
    assert torch.allclose(turned[turned != 0], torch.tensor([-math.pi / 2] * 2, dtype=torch.float64))
    assert torch.allclose(world.true_heading, torch.full((2,), -math.pi / 2, dtype=torch.float64), atol=0.05)
    assert float(world.wheels.abs().sum()) == 0.0  # run() stops the robot


def test_scan_on_novelty_rotates_a_full_circle_in_quarters_after_the_turn() -> None:
    lamp = LightSpec(bearing_deg=90.0, distance=1.0, schedule=((2.5, math.inf),))
    world = LightWorld([[lamp]], seeds=[0])
    robot = SimRobot(world)
    system = Neotaxis(1, 4, NeotaxisConfig(network="kmeans"), seeds=[0])
    rate = math.degrees(robot.turn_rate)
    agent = Agent(
        system, robot.sensor_bearings, AgentConfig(turn_rate_dps=rate, scan_on_novelty=True, scan_pause=0.5)
    )
    headings: list[float] = []
    steps = []
    for _ in range(240):
        step = agent.step(robot.read())
        robot.drive(step.wheels)
        steps.append(step)
        headings.append(math.degrees(float(world.true_heading[0])))
    assert sum(int(s.turn[0] != 0) for s in steps) == 1  # scan quarters are not decisions
    assert sum(int(s.turn_done[0]) for s in steps) == 1
    # the heading passes through every quarter and comes back to the light
    visited = {round(h / 90) % 4 for h in headings}
    assert visited == {0, 1, 2, 3}
    assert abs(headings[-1] - 90.0) < 10.0


def test_agent_state_dict_resumes_mid_turn() -> None:
    first = agent_for(turn_rate_dps=60.0)
    frames = [frame([0.1, 0.1 if k < 50 else 0.8, 0.1, 0.1], 0.05 * k) for k in range(140)]
    for f in frames[:70]:
        first.step(f)
    assert int(first.mode[0]) == TURN
    second = agent_for(turn_rate_dps=60.0)
    second.load_state_dict(first.state_dict())
    for f in frames[70:]:
        a, b = first.step(f), second.step(f)
        assert all(torch.equal(u, v) for u, v in zip(a, b, strict=True))


def test_bad_frames_and_settings_raise() -> None:
    agent = agent_for()
    bad = SensorFrame(torch.zeros(1, 4), torch.zeros(2, dtype=torch.float64))
    with pytest.raises(ValueError, match="must"):
        agent.step(bad)
    with pytest.raises(ValueError, match="turn_rate_dps must be a positive number"):
        AgentConfig(turn_rate_dps=0.0)
    for name, value in (("settle", -1.0), ("settle", math.nan), ("scan_pause", math.inf), ("warmup", math.nan)):
        with pytest.raises(ValueError, match=rf"^{name}: expected a finite number >= 0"):
            AgentConfig(**{name: value})
    try:
        Agent(agent.system, torch.zeros(3))
    except ValueError as error:
        assert "sensor_bearings must have shape (4,)" in str(error)


def settle_run(**config: object) -> list[tuple[int, int, float]]:
    """A light on the left sensor from frame 40; once the robot has turned to it (it then lies ahead), a second
    one on the back sensor from frame 100, within the 3 s settle period that follows the turn. ``(frame,
    decision, turn)`` of every decision or turn."""
    agent = agent_for(turn_rate_dps=90.0, **{"settle": 3.0, **config})
    turned, log = False, []
    for k in range(160):
        readings = [0.9, 0.1, 0.8 if k >= 100 else 0.1, 0.1] if turned else [0.1, 0.9 if k >= 40 else 0.1, 0.1, 0.1]
        step = agent.step(frame(readings, 0.05 * k))
        turned = turned or bool(step.turn[0] != 0)
        if int(step.decision[0]) >= 0 or step.turn[0] != 0:
            log.append((k, int(step.decision[0]), round(float(step.turn[0]), 3)))
    return log


def test_with_calm_a_sensor_that_has_settled_decides_within_the_settle_period() -> None:
    """The turn to the first light ends at frame 65; every sensor has been calm for 16 cycles by frame 100. With
    calm the back sensor's light is acted on at once (frame 105, 40 frames before the period ends); without, the
    whole robot waits out the period, by when the light is boring (K-means habituates in a few cycles)."""
    first = (45, 1, 1.571)
    assert settle_run(calm=16) == [first, (105, 2, 3.142)]
    assert settle_run(calm=0) == [first]


def test_skip_ahead_keeps_the_sensor_facing_forwards_out_of_the_comparator() -> None:
    """Without a settle period the robot turns to the first light three times (it lands on one new sensor after
    another); then it lies ahead, new to the front sensor, which without skip_ahead is chosen (decisions that move
    nothing) before the back sensor's light is."""
    hopping = [(45, 1, 1.571), (66, 1, 1.571), (87, 1, 1.571)]
    assert settle_run(calm=0, settle=0.0) == [*hopping, (112, 2, 3.142)]
    assert settle_run(calm=0, settle=0.0, skip_ahead=False) == [*hopping, (108, 0, 0.0), (109, 0, 0.0), (112, 2, 3.142)]
    assert AgentConfig.paper().skip_ahead is False and AgentConfig.paper().calm == 0
    with pytest.raises(ValueError, match="^calm must be a whole number of cycles >= 0, got -1"):
        AgentConfig(calm=-1)
