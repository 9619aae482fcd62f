"""The light world: sampling, time-driven lights, determinism, batch independence, state, errors."""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest
import torch

from sims import random
from sims.drive import DifferentialDrive
from sims.lights import LightBank, LightSpec
from sims.sensors import LightSensors
from sims.world import LightWorld

F64 = torch.float64
INF = math.inf


def noisy(
    lights: list[list[LightSpec]], seeds: list[int] | None = None, initial_pose: torch.Tensor | None = None
) -> LightWorld:
    """A world with every kind of noise on: wheels, sensors and sampling jitter."""
    return LightWorld(
        lights,
        seeds=seeds,
        drive=DifferentialDrive(wheel_noise=0.05),
        sensors=LightSensors(noise_lsb=1.5),
        sample_jitter=0.004,
        initial_pose=initial_pose,
    )


def scene(variant: int) -> list[LightSpec]:
    """A different mixture of lights for each variant number."""
    lights = [
        LightSpec(bearing_deg=90.0 * variant, distance=1.0 + 0.1 * variant, schedule=((0.525, 7.525),)),
        LightSpec(
            kind="flashing",
            bearing_deg=45.0 + 30 * variant,
            distance=1.5,
            period=0.4,
            duty=0.5,
            schedule=((2.025 + variant * 0.1, INF),),
        ),
        LightSpec(kind="pattern", position=(-1.0, 0.5 * variant), pattern=(0.1, 0.1, 0.3, 0.2)),
    ]
    return lights[: 1 + variant % 3]


def commands(step: int, batch: int) -> torch.Tensor:
    """A deterministic drive schedule: straight, spins both ways, arcs, stops; differing per world."""
    rows = []
    for b in range(batch):
        phase = (step // 15 + b) % 5
        rows.append([(0.5, 0.5), (-1.0, 1.0), (1.0, -1.0), (0.3, 0.8), (0.0, 0.0)][phase])
    return torch.tensor(rows, dtype=F64)


def run(world: LightWorld, samples: int = 200) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    readings, stamps, poses = [], [], []
    for step in range(samples):
        world.set_wheels(commands(step, world.batch_size)[: world.batch_size])
        frame = world.sample()
        readings.append(frame.readings)
        stamps.append(frame.timestamp)
        poses.append(world.pose.clone())
    return torch.stack(readings), torch.stack(stamps), torch.stack(poses)


def test_sampling_clock_and_readings_without_noise() -> None:
    lamp = LightSpec(bearing_deg=180.0, distance=1.0, intensity=0.6, schedule=((0.125, INF),))
    world = LightWorld([[lamp]], sensors=LightSensors(ambient=0.2))
    first, second, third = (world.sample() for _ in range(3))
    assert [float(f.timestamp[0]) for f in (first, second, third)] == pytest.approx([0.05, 0.10, 0.15])
    assert first.timestamp.dtype == F64 and first.readings.dtype == torch.get_default_dtype()
    assert (first.readings * 255).round().tolist() == [[51.0] * 4]  # 0.2 * 255
    # light behind: ambient 0.2 + 0.6 / 2 on sensor 2 (fall-off 1/2 at 1 m)
    assert (third.readings * 255).round().tolist() == [[51.0, 51.0, 128.0, 51.0]]
    assert world.samples.tolist() == [3] and world.steps.tolist() == [3]


def test_sense_has_no_side_effects() -> None:
    world = noisy([scene(1)])
    world.sample()
    assert torch.equal(world.sense(), world.sense())
    assert world.samples.tolist() == [1]


@pytest.mark.parametrize("jitter", [0.0, 0.01])
def test_lights_follow_simulated_time_not_steps(jitter: float) -> None:
    """At every sample, lit() equals the light evaluated at the world's own clock, whatever the steps were."""
    lights = scene(2)
    world = LightWorld([lights], sample_jitter=jitter, sample_period=0.03)
    alone = LightBank([lights])
    intervals = []
    for step in range(300):
        if step % 7 == 0:
            world.step(0.013)  # extra steps between samples change nothing about the lights
        world.sample()
        intervals.append(float(world.time[0]))
        assert torch.equal(world.lit(), alone.lit(world.time.clone()))
    gaps = torch.diff(torch.tensor(intervals, dtype=F64))
    if jitter:
        assert float(gaps.std()) > 0.005 and float(gaps.min()) > 0
    # and the light's state is the same at the same time reached by other steps
    other = LightWorld([lights])
    other.step(float(world.time[0]))
    assert torch.equal(other.lit(), world.lit())


def test_flash_samples_exactly_four_on_four_off() -> None:
    slow = LightSpec(kind="flashing", bearing_deg=0.0, distance=1.0, period=0.4, schedule=((3.025, INF),))
    world = LightWorld([[slow]])
    lit = []
    for _ in range(60 * 20):
        world.sample()
        lit.append(bool(world.lit()[0, 0]))
    pattern = "".join("1" if on else "0" for on in lit[60:])  # from t = 3.05 on
    assert pattern == "11110000" * (len(pattern) // 8) + pattern[: len(pattern) % 8]
    assert not any(lit[:60])


def test_same_seed_same_run_bit_for_bit() -> None:
    worlds = [[scene(v) for v in range(4)], [scene(v) for v in range(4)]]
    a = run(noisy(worlds[0], [5, 6, 7, 8]))
    b = run(noisy(worlds[1], [5, 6, 7, 8]))
    for x, y in zip(a, b, strict=True):
        assert torch.equal(x, y)
    c = run(noisy(worlds[0], [5, 6, 7, 9]))
    assert torch.equal(a[0][:, :3], c[0][:, :3]) and not torch.equal(a[0][:, 3], c[0][:, 3])


def test_a_dtype_change_sets_the_readings_dtype_and_keeps_the_state_in_float64() -> None:
    worlds = [scene(v) for v in range(3)]
    expected = run(noisy(worlds, [1, 2, 3]).double())  # readings in float64, as built below
    casts: list[Callable[[LightWorld], LightWorld]] = [
        lambda w: w.to(torch.float32),
        lambda w: w.half(),
        lambda w: w.float().double(),
    ]
    for cast in casts:
        world = cast(noisy(worlds, [1, 2, 3]))
        assert world.pose.dtype == world.time.dtype == F64
        assert all(t.dtype == F64 for t in world.lights.state_dict().values() if t.is_floating_point())
        readings, stamps, poses = run(world)
        assert readings.dtype == world.dtype
        assert torch.equal(readings.double(), expected[0].to(world.dtype).double())
        assert torch.equal(stamps, expected[1]) and torch.equal(poses, expected[2])


def test_a_world_in_a_batch_runs_exactly_as_alone() -> None:
    batch = 9
    lights = [scene(v) for v in range(batch)]
    seeds = [11 * v + 3 for v in range(batch)]
    poses = torch.tensor([[0.1 * v, -0.05 * v, 0.3 * v] for v in range(batch)], dtype=F64)
    together = run(noisy(lights, seeds, poses))
    for b in range(batch):
        alone_world = noisy([lights[b]], [seeds[b]], poses[b])
        readings, stamps, path = [], [], []
        for step in range(together[0].shape[0]):
            alone_world.set_wheels(commands(step, batch)[b : b + 1])
            frame = alone_world.sample()
            readings.append(frame.readings)
            stamps.append(frame.timestamp)
            path.append(alone_world.pose.clone())
        assert torch.equal(together[0][:, b], torch.cat(readings)), f"world {b}: readings differ"
        assert torch.equal(together[1][:, b], torch.cat(stamps)), f"world {b}: timestamps differ"
        assert torch.equal(together[2][:, b], torch.cat(path)), f"world {b}: poses differ"


def varied(lights: list[list[LightSpec]], seeds: list[int], poses: torch.Tensor) -> LightWorld:
    """Worlds that differ in every per-world value, each world's values a function of its seed."""
    return LightWorld(
        lights,
        seeds=seeds,
        drive=[DifferentialDrive(wheel_noise=0.01 * (s % 4)) for s in seeds],
        sensors=[LightSensors(ambient=0.05 + 0.01 * (s % 5), noise_lsb=0.5 * (s % 3)) for s in seeds],
        sample_jitter=[0.002 * (s % 3) for s in seeds],
        initial_pose=poses,
    )


def test_a_world_with_values_of_its_own_runs_exactly_as_alone() -> None:
    batch = 6
    lights = [
        scene(v) + [LightSpec(relative_deg=30.0 * v, distance=1.2, schedule=((1.0 + v, INF),))]
        for v in range(batch)
    ]
    seeds = [7 * v + 1 for v in range(batch)]
    poses = torch.tensor([[0.0, 0.1 * v, 0.4 * v] for v in range(batch)], dtype=F64)
    together = run(varied(lights, seeds, poses), samples=150)
    assert not torch.equal(together[1][:, 0], together[1][:, 1])  # the jitter differs between worlds
    for b in range(batch):
        world = varied([lights[b]], [seeds[b]], poses[b : b + 1])
        readings, stamps = [], []
        for step in range(150):
            world.set_wheels(commands(step, batch)[b : b + 1])
            frame = world.sample()
            readings.append(frame.readings)
            stamps.append(frame.timestamp)
        assert torch.equal(together[0][:, b], torch.cat(readings)), f"world {b}: readings differ"
        assert torch.equal(together[1][:, b], torch.cat(stamps)), f"world {b}: timestamps differ"


def test_per_world_values_by_hand() -> None:
    lamp = LightSpec(bearing_deg=0.0, distance=1.0, intensity=0.6)  # 0.3 on the front sensor at 1 m
    world = LightWorld(
        [[lamp]] * 3,
        sensors=[LightSensors(ambient=a, noise_lsb=n) for a, n in ((0.1, 0.0), (0.2, 0.0), (0.1, 2.0))],
        drive=[DifferentialDrive(wheel_noise=w) for w in (0.0, 0.0, 0.05)],
        sample_jitter=[0.0, 0.01, 0.0],
    )
    counts = world.counts()
    assert counts[:2].tolist() == [
        [102.0, 26.0, 26.0, 26.0],
        [128.0, 51.0, 51.0, 51.0],
    ]  # 255 (a + 0.3), 255 a
    z = random.normal(world.keys[2:, 0], world.samples[2:], torch.arange(4))
    assert (
        counts[2].tolist()
        == torch.round(torch.tensor([102.0, 25.5, 25.5, 25.5], dtype=F64) + 2.0 * z[0]).tolist()
    )
    intervals = world.next_interval()
    jitter = random.normal(world.keys[1:2, 2], world.samples[1:2], torch.zeros(1, dtype=torch.int64))
    assert intervals.tolist() == [0.05, float(0.05 + 0.01 * jitter[0, 0]), 0.05]
    world.set_wheels(torch.tensor([[-1.0, 1.0]] * 3, dtype=F64))
    world.step(0.3)  # 1 rad at the nominal rate; only the third world's wheels are noisy
    assert world.true_heading[:2].tolist() == pytest.approx([1.0, 1.0], abs=1e-12)
    assert abs(float(world.true_heading[2]) - 1.0) > 1e-6
    assert "ambient=0.1..0.2, noise_lsb=0..2, wheel_noise=0..0.05, sample_jitter=0..0.01" in repr(world)


def test_models_that_differ_in_geometry_are_refused() -> None:
    with pytest.raises(ValueError, match="may differ in ambient, noise_lsb only; world 1"):
        LightWorld([scene(0)] * 2, sensors=[LightSensors(), LightSensors(lobe_exponent=2.0)])
    with pytest.raises(ValueError, match="may differ in wheel_noise only"):
        LightWorld([scene(0)] * 2, drive=[DifferentialDrive(), DifferentialDrive(wheel_base=0.2)])
    with pytest.raises(ValueError, match=r"one LightSensors or 2 \(one per world\), got 3"):
        LightWorld([scene(0)] * 2, sensors=[LightSensors()] * 3)
    with pytest.raises(ValueError, match="sample_jitter must be one number or 2"):
        LightWorld([scene(0)] * 2, sample_jitter=[0.0, 0.1, 0.2])


def test_a_light_placed_relative_to_the_robot_at_each_switch_on() -> None:
    # on the left sensor (90 degrees), 2 m away, switched on at 0.125 s and again at 1.025 s
    lamp = LightSpec(relative_deg=90.0, distance=2.0, schedule=((0.125, 0.5), (1.025, INF)))
    world = LightWorld([[lamp]], initial_pose=[1.0, 0.0, 0.5])
    world.sample()
    world.sample()  # t = 0.10: the switch-on is more than a sample period ahead of 0.05, nothing moved
    assert world.lights.position[0, 0].tolist() == pytest.approx([0.0, 2.0])
    assert world.placed.tolist() == [[0]]
    world.sample()  # t = 0.15: placed at the start of this sample's advance (0.125 <= 0.10 + 0.05)
    assert world.placed.tolist() == [[1]]
    assert world.lights.position[0, 0].tolist() == pytest.approx(
        [1.0 + 2.0 * math.cos(0.5 + math.pi / 2), 2.0 * math.sin(0.5 + math.pi / 2)]
    )
    world.set_wheels(torch.tensor([[-1.0, 1.0]], dtype=F64))  # turn counter-clockwise until 1.0 s
    while float(world.time[0]) < 0.999:
        world.sample()
    world.set_wheels(torch.zeros(1, 2, dtype=F64))
    assert float(world.light_angles()[0, 0]) != pytest.approx(math.pi / 2)  # it turned away from it
    world.sample()  # t = 1.05: placed again for the second switch-on, on the left sensor once more
    assert world.placed.tolist() == [[2]]
    assert float(world.light_angles()[0, 0]) == pytest.approx(math.pi / 2)
    assert int(world.counts()[0].argmax()) == 1
    world.reset()  # a reset replays the placements
    assert world.placed.tolist() == [[0]]


def test_noise_is_present_and_streams_are_independent() -> None:
    lamp = [LightSpec(bearing_deg=0.0, distance=1.0)]
    quiet = run(LightWorld([lamp], seeds=[1]), samples=50)
    noisy = run(LightWorld([lamp], seeds=[1], sensors=LightSensors(noise_lsb=2.0)), samples=50)
    assert not torch.equal(quiet[0], noisy[0])
    assert torch.equal(quiet[2], noisy[2])  # sensor noise leaves the motion alone
    assert float((quiet[0] - noisy[0]).abs().max()) * 255 <= 10
    # wheel noise changes the motion but not the sensor noise draws
    both = LightWorld(
        [lamp], seeds=[1], sensors=LightSensors(noise_lsb=2.0), drive=DifferentialDrive(wheel_noise=0.1)
    )
    wobbly = run(both, samples=50)
    assert not torch.equal(wobbly[2], noisy[2])
    assert torch.equal(wobbly[1], noisy[1])


def test_turning_by_the_nominal_rate_faces_the_light() -> None:
    lamp = LightSpec(bearing_deg=-90.0, distance=1.0)
    world = LightWorld([[lamp]])
    assert world.light_angles()[0].tolist() == pytest.approx([-math.pi / 2])
    world.set_wheels(torch.tensor([[1.0, -1.0]]))
    world.step(math.pi / 2 / world.drive.nominal_turn_rate)
    assert world.true_heading.tolist() == pytest.approx([-math.pi / 2])
    assert world.light_angles()[0].tolist() == pytest.approx([0.0], abs=1e-12)
    assert int(world.counts().argmax()) == 0


def test_place_light_relative_to_the_heading() -> None:
    lights = [LightSpec(position=(5.0, 5.0)), LightSpec(position=(-5.0, 0.0))]
    world = LightWorld(
        [lights, lights], initial_pose=torch.tensor([[1.0, 0.0, 0.5], [0.0, 2.0, -3.0]], dtype=F64)
    )
    world.place_light(0, torch.tensor([math.pi / 2, math.pi], dtype=F64), 2.0)
    assert world.light_angles()[:, 0].tolist() == pytest.approx([math.pi / 2, -math.pi])
    assert world.lights.position[0, 0].tolist() == pytest.approx(
        [1.0 + 2 * math.cos(0.5 + math.pi / 2), 2 * math.sin(0.5 + math.pi / 2)]
    )
    world.place_light(1, 0.0, 1.0, where=torch.tensor([False, True]))
    assert world.lights.position[0, 1].tolist() == [-5.0, 0.0]
    assert int(world.counts()[1].argmax()) == 0
    with pytest.raises(ValueError, match=r"\[0, 2\)"):
        world.place_light(2, 0.0, 1.0)


def test_reset_replays_and_state_dict_round_trips() -> None:
    world = noisy([scene(0), scene(1)], [4, 2])
    first = run(world, samples=40)
    saved = {k: v.clone() for k, v in world.state_dict().items()}
    later = run(world, samples=30)
    world.reset()
    assert torch.equal(run(world, samples=40)[0], first[0])
    twin = noisy([scene(0), scene(1)], [0, 0])
    twin.load_state_dict(saved)
    assert torch.equal(run(twin, samples=30)[0], later[0])
    assert "worlds=2, lights=2" in repr(world)


def test_ragged_worlds_and_seed_defaults() -> None:
    world = LightWorld([[], scene(2)])
    assert world.seeds.tolist() == [0, 1] and world.lights.lights == 3
    assert world.lit().shape == (2, 3) and not bool(world.switched_on()[0].any())


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda w: w.set_wheels(torch.ones(2, 2)), r"shape \(1, 2\)"),
        (lambda w: w.set_wheels(torch.tensor([[1.5, 0.0]])), r"in \[-1, 1\]"),
        (lambda w: w.set_wheels(torch.tensor([[math.nan, 0.0]])), "finite"),
        (lambda w: w.step(-0.1), ">= 0"),
    ],
)
def test_bad_commands_are_refused(call: object, message: str) -> None:
    world = LightWorld([scene(0)])
    with pytest.raises(ValueError, match=message):
        call(world)  # type: ignore[operator]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"seeds": [1, 2]}, "1 integers"),
        ({"seeds": [1.5]}, "1 integers"),
        ({"initial_pose": [0.0, 1.0]}, r"shape \(3,\)"),
        ({"sample_period": 0.0}, "sample_period"),
        ({"sample_jitter": -1.0}, "sample_jitter"),
    ],
)
def test_bad_worlds_are_refused(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        LightWorld([scene(0)], **kwargs)  # type: ignore[arg-type]
