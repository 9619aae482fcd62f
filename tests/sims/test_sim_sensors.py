"""The sensor model: hand-computed readings, lobe, fall-off, quantisation and clamping."""

from __future__ import annotations

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from sims.lights import LightSpec
from sims.sensors import LightSensors, lobe_exponent_for_half_width, quantise
from sims.world import LightWorld

F64 = torch.float64


def values(
    model: LightSensors, pose: tuple[float, float, float], lights: list[tuple[float, float, float]]
) -> list[float]:
    """Noise-free values for one robot; lights as (x, y, brightness)."""
    xy = torch.tensor([[[x, y] for x, y, _ in lights]], dtype=F64)
    brightness = torch.tensor([[b for _, _, b in lights]], dtype=F64)
    return model.value(torch.tensor([pose], dtype=F64), xy, brightness)[0].tolist()


def test_light_at_45_degrees_by_hand() -> None:
    # light at 45 degrees between sensors 0 and 1, sqrt(2) m away:
    # gain cos(45)^4 = 1/4, fall-off 1/(1+2) = 1/3
    model = LightSensors(ambient=0.1, lobe_exponent=4.0, falloff_distance=1.0)
    got = values(model, (0.0, 0.0, 0.0), [(1.0, 1.0, 0.6)])
    assert got == pytest.approx([0.1 + 0.6 / 12, 0.1 + 0.6 / 12, 0.1, 0.1], abs=1e-12)


def test_lobe_is_zero_behind_and_follows_heading() -> None:
    model = LightSensors(ambient=0.0, lobe_exponent=1.0, falloff_distance=math.inf)
    # heading 90 degrees: sensor 0 faces +y, sensor 3 (270 from heading) faces +x
    got = values(model, (0.0, 0.0, math.pi / 2), [(2.0, 0.0, 1.0)])
    assert got == pytest.approx([0.0, 0.0, 0.0, 1.0], abs=1e-12)
    # 60 degrees off sensor 0's axis with k = 1: cos 60 = 1/2; the sensors behind see nothing
    got = values(model, (0.0, 0.0, 0.0), [(math.cos(math.radians(60)), math.sin(math.radians(60)), 1.0)])
    assert got == pytest.approx([0.5, math.cos(math.radians(30)), 0.0, 0.0], abs=1e-12)


def test_lights_add_and_distance_falls_off() -> None:
    model = LightSensors(ambient=0.05, falloff_distance=2.0, bearings_deg=(0.0,))
    # light 1: 2 m ahead, fall-off 1/2; light 2: 4 m ahead, fall-off 1/5
    got = values(model, (1.0, 1.0, 0.0), [(3.0, 1.0, 0.4), (5.0, 1.0, 0.5)])
    assert got == pytest.approx([0.05 + 0.2 + 0.1], abs=1e-12)


def test_quantise_rounds_and_clamps() -> None:
    value = torch.tensor([[0.0, 0.5, 1.0, 1.7, 100.4 / 255, 100.6 / 255]], dtype=F64)
    assert quantise(value, torch.zeros_like(value), 0.0).tolist() == [
        [0.0, 128.0, 255.0, 255.0, 100.0, 101.0]
    ]
    noise = torch.tensor([[-3.0, 1.0, 1.0, 0.0, 0.5, -0.5]], dtype=F64)
    assert quantise(value, noise, 2.0).tolist() == [[0.0, 130.0, 255.0, 255.0, 101.0, 100.0]]


def test_lobe_exponent_for_half_width() -> None:
    k = lobe_exponent_for_half_width(45.0)
    assert math.cos(math.radians(45.0)) ** k == pytest.approx(0.5)
    with pytest.raises(ValueError, match=r"\(0, 90\)"):
        lobe_exponent_for_half_width(90.0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"bearings_deg": ()}, "at least one"),
        ({"lobe_exponent": 0.0}, "lobe_exponent"),
        ({"falloff_distance": 0.0}, "falloff_distance"),
        ({"ambient": 1.5}, "ambient"),
        ({"noise_lsb": -1.0}, "noise_lsb"),
    ],
)
def test_invalid_models_are_refused(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        LightSensors(**kwargs)  # type: ignore[arg-type]


@settings(max_examples=60, deadline=None)
@given(
    pose=st.tuples(st.floats(-2, 2), st.floats(-2, 2), st.floats(-4, 4)),
    lights=st.lists(st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(0, 2)), min_size=1, max_size=4),
    noise=st.floats(0, 5),
    seed=st.integers(0, 2**40),
)
def test_readings_are_8_bit_counts_in_range(
    pose: tuple[float, float, float], lights: list[tuple[float, float, float]], noise: float, seed: int
) -> None:
    specs = [LightSpec(position=(x, y), intensity=b) for x, y, b in lights]
    world = LightWorld([specs], seeds=[seed], sensors=LightSensors(noise_lsb=noise), initial_pose=pose)
    world.step(0.05)
    counts = world.counts()
    readings = world.sense().double()
    assert float(counts.min()) >= 0 and float(counts.max()) <= 255
    assert torch.equal(counts, counts.round())
    assert torch.allclose(readings * 255, counts, atol=1e-4)
    clean = LightSensors().value(world.pose, world.lights.position, world.lights.brightness(world.time)) * 255
    assert float((counts - clean.clamp(0, 255)).abs().max()) <= 0.5 + 6.7 * noise + 1e-9  # |z| <= 6.7
