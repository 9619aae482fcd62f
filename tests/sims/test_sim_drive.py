"""Differential-drive kinematics against the closed form."""

from __future__ import annotations

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from neotorch.angles import wrap_angle
from sims.drive import DifferentialDrive, arc_step

F64 = torch.float64


def one(pose: tuple[float, float, float], left: float, right: float, base: float, dt: float) -> list[float]:
    out = arc_step(
        torch.tensor([pose], dtype=F64),
        torch.tensor([[left, right]], dtype=F64),
        base,
        torch.tensor([dt], dtype=F64),
    )
    return [float(v) for v in out[0]]


def closed_form_arc(
    pose: tuple[float, float, float], left: float, right: float, base: float, dt: float
) -> tuple[float, float, float]:
    """Rotation about the instantaneous centre of curvature at radius R = v / omega."""
    x, y, theta = pose
    v, omega = (left + right) / 2, (right - left) / base
    radius = v / omega
    end = theta + omega * dt
    return (
        x + radius * (math.sin(end) - math.sin(theta)),
        y - radius * (math.cos(end) - math.cos(theta)),
        end,
    )


def angle_diff(a: float, b: float) -> float:
    return (a - b + math.pi) % (2 * math.pi) - math.pi


@pytest.mark.parametrize(
    ("pose", "left", "right", "dt"),
    [
        ((0.0, 0.0, 0.0), 0.1, 0.2, 1.0),
        ((1.0, -2.0, 0.7), 0.2, -0.05, 0.3),
        ((0.5, 0.5, -3.0), -0.1, -0.15, 2.5),
        ((0.0, 0.0, 3.1), 0.2, 0.19, 10.0),
    ],
)
def test_arc_matches_closed_form(
    pose: tuple[float, float, float], left: float, right: float, dt: float
) -> None:
    x, y, theta = one(pose, left, right, 0.12, dt)
    ex, ey, etheta = closed_form_arc(pose, left, right, 0.12, dt)
    assert x == pytest.approx(ex, abs=1e-12)
    assert y == pytest.approx(ey, abs=1e-12)
    assert angle_diff(theta, etheta) == pytest.approx(0.0, abs=1e-12)


def test_quarter_circle_by_hand() -> None:
    # wheels 0.1 and 0.3 m/s, base 0.2 m: v = 0.2, omega = 1 rad/s, radius 0.2 m;
    # after pi/2 s a quarter circle
    x, y, theta = one((0.0, 0.0, 0.0), 0.1, 0.3, 0.2, math.pi / 2)
    assert (x, y, theta) == pytest.approx((0.2, 0.2, math.pi / 2), abs=1e-12)


def test_straight_line_when_wheels_equal() -> None:
    x, y, theta = one((1.0, 2.0, math.radians(30)), 0.2, 0.2, 0.12, 3.0)
    assert (x, y) == pytest.approx(
        (1.0 + 0.6 * math.cos(math.radians(30)), 2.0 + 0.6 * math.sin(math.radians(30)))
    )
    assert theta == pytest.approx(math.radians(30), abs=1e-15)


def test_rotation_in_place_when_wheels_opposite() -> None:
    x, y, theta = one((1.0, 2.0, 0.0), -0.2, 0.2, 0.12, 0.5)
    assert (x, y) == (1.0, 2.0)
    assert theta == pytest.approx(0.4 / 0.12 * 0.5, abs=1e-12)  # 5/3 rad


def test_heading_wraps_into_half_open_interval() -> None:
    _, _, theta = one((0.0, 0.0, 3.0), -0.2, 0.2, 0.12, 1.0)  # 3 + 3.333 rad
    assert -math.pi <= theta < math.pi
    assert theta == pytest.approx(3.0 + 0.4 / 0.12 - 2 * math.pi, abs=1e-12)
    wrapped = wrap_angle(torch.tensor([math.pi, -math.pi, 7.0], dtype=F64), half_turn="negative")
    assert wrapped.tolist() == pytest.approx([-math.pi, -math.pi, 7.0 - 2 * math.pi])


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-1, 1), st.floats(-1, 1), st.floats(-math.pi, math.pi), st.floats(0.01, 3.0), st.integers(2, 9)
)
def test_steps_compose_exactly(left: float, right: float, theta: float, dt: float, parts: int) -> None:
    """Exact integration: n steps of dt / n land where one step of dt does (no integration error)."""
    pose = torch.tensor([[0.3, -0.2, theta]], dtype=F64)
    speeds = torch.tensor([[left, right]], dtype=F64) * 0.2
    whole = arc_step(pose, speeds, 0.12, torch.tensor([dt], dtype=F64))
    for _ in range(parts):
        pose = arc_step(pose, speeds, 0.12, torch.tensor([dt / parts], dtype=F64))
    assert whole[0, :2].tolist() == pytest.approx(pose[0, :2].tolist(), abs=1e-9)
    assert angle_diff(float(whole[0, 2]), float(pose[0, 2])) == pytest.approx(0.0, abs=1e-9)


def test_nominal_turn_rate_and_validation() -> None:
    assert DifferentialDrive(wheel_base=0.1, max_speed=0.25).nominal_turn_rate == pytest.approx(5.0)
    with pytest.raises(ValueError, match="wheel_base"):
        DifferentialDrive(wheel_base=0.0)
    with pytest.raises(ValueError, match="max_speed"):
        DifferentialDrive(max_speed=-1.0)
    with pytest.raises(ValueError, match="wheel_noise"):
        DifferentialDrive(wheel_noise=1.5)
