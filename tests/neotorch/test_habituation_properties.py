"""Property tests: the efficacy stays in [0, y0] and approaches its clamped resting level monotonically."""

from __future__ import annotations

import math
from typing import Any

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from neotorch import Habituation

F64 = torch.float64
positive = st.floats(min_value=0.05, max_value=50.0, allow_nan=False, allow_infinity=False)


@st.composite
def habituations(draw: st.DrawFn) -> Habituation:
    """Any valid Habituation of 3 synapses (Euler only where it does not overshoot)."""
    tau, alpha, y0 = draw(positive), draw(positive), draw(st.floats(min_value=0.1, max_value=5.0))
    recovery: float | None = draw(st.none() | positive)
    dt = draw(st.floats(min_value=0.01, max_value=5.0))
    slowest = min(tau, tau if recovery is None else recovery)
    euler_ok = alpha * dt / slowest < 1
    integrator = draw(st.sampled_from(["exact", "euler"] if euler_ok else ["exact"]))
    settings_: dict[str, Any] = {
        "tau": tau, "alpha": alpha, "y0": y0, "recovery_tau": recovery, "dt": dt, "integrator": integrator,
        "forgetting": draw(st.booleans()),
    }
    return Habituation(3, **settings_, dtype=F64)


stimuli = st.lists(
    st.lists(st.floats(min_value=0.0, max_value=10.0, allow_nan=False), min_size=3, max_size=3),
    min_size=1,
    max_size=40,
)


@settings(max_examples=150, deadline=None)
@given(habituations(), stimuli)
def test_efficacy_stays_within_zero_and_y0(h: Habituation, sequence: list[list[float]]) -> None:
    for row in sequence:
        y = h(torch.tensor([row], dtype=F64))
        assert float(y.min()) >= 0.0 and float(y.max()) <= h.y0


@settings(max_examples=150, deadline=None)
@given(habituations(), st.floats(min_value=0.0, max_value=10.0, allow_nan=False),
       st.floats(min_value=0.0, max_value=1.0), st.integers(min_value=1, max_value=60))
def test_constant_stimulus_moves_monotonically_towards_the_clamped_resting_level(
    h: Habituation, stimulus: float, start: float, steps: int
) -> None:
    with torch.no_grad():
        h.efficacy.fill_(start * h.y0)
    level = h.resting_level(stimulus)
    if stimulus == 0 and not h.forgetting:
        level = start * h.y0  # no input: the synapse stays as it is
    previous = float(h.efficacy[0, 0])
    for _ in range(steps):
        y = float(h(torch.full((1, 3), stimulus, dtype=F64))[0, 0])
        assert abs(y - level) <= abs(previous - level) + 1e-12  # never further away
        # never past it, but for rounding: the last bit of y may land one ulp beyond the level
        assert (y - level) * (previous - level) >= -1e-12 * h.y0 * abs(previous - level)
        previous = y
    assert math.isfinite(previous)


@settings(max_examples=100, deadline=None)
@given(habituations(), stimuli, st.lists(st.floats(min_value=0.0, max_value=1e4), min_size=40, max_size=40))
def test_steps_of_any_length_keep_the_efficacy_within_zero_and_y0(
    h: Habituation, sequence: list[list[float]], lengths: list[float]
) -> None:
    for row, dt in zip(sequence, lengths, strict=False):
        if h.integrator == "euler":
            dt = min(dt, h.dt)  # longer Euler steps are refused
        y = h(torch.tensor([row], dtype=F64), dt=dt)
        assert float(y.min()) >= 0.0 and float(y.max()) <= h.y0
