"""Habituation: Figure 1 of the paper against its analytic solution, Euler by hand, forgetting, recovery_tau."""

from __future__ import annotations

import math

import pytest
import torch

from neotorch import Habituation

F64 = torch.float64


def figure1_stimulus(t: int) -> float:
    """S(t) of Figure 1: 1 before 150, 0 from 150 to 200, 1 from 200."""
    return 0.0 if 150 <= t < 200 else 1.0


def run(h: Habituation, stimuli: list[float]) -> list[float]:
    """Efficacy of a one-synapse layer after each stimulus, starting from y0."""
    values = [float(h.efficacy[0, 0])]
    for s in stimuli:
        values.append(float(h(torch.tensor([[s]], dtype=F64))[0, 0]))
    return values


def analytic(alpha: float, tau: float, y0: float, t: float, forgetting: bool, recovery_tau: float) -> float:
    """Closed form of tau dy/dt = alpha (y0 - y) - S for Figure 1's piecewise-constant stimulus."""
    low = y0 - 1.0 / alpha

    def fall(y_start: float, elapsed: float) -> float:
        return low + (y_start - low) * math.exp(-alpha * elapsed / tau)

    def rise(y_start: float, elapsed: float) -> float:
        return y0 + (y_start - y0) * math.exp(-alpha * elapsed / recovery_tau) if forgetting else y_start

    if t <= 150:
        return fall(y0, t)
    y150 = fall(y0, 150)
    if t <= 200:
        return rise(y150, t - 150)
    return fall(rise(y150, 50), t - 200)


@pytest.mark.parametrize("alpha", [1.05, 1.2])
@pytest.mark.parametrize("forgetting", [True, False])
@pytest.mark.parametrize("recovery_tau", [None, 60.0])
def test_figure1_exact_matches_the_analytic_solution(
    alpha: float, forgetting: bool, recovery_tau: float | None
) -> None:
    h = Habituation(1, tau=20.0, alpha=alpha, forgetting=forgetting, recovery_tau=recovery_tau, dtype=F64)
    values = run(h, [figure1_stimulus(t) for t in range(300)])
    slow = 20.0 if recovery_tau is None else recovery_tau
    for t, value in enumerate(values):
        assert value == pytest.approx(analytic(alpha, 20.0, 1.0, t, forgetting, slow), abs=1e-9, rel=0)


def test_figure1_shape_drop_recovery_second_drop() -> None:
    values = run(Habituation(1, tau=20.0, alpha=1.05, dtype=F64), [figure1_stimulus(t) for t in range(300)])
    assert values[150] == pytest.approx(1 - 1 / 1.05, abs=1e-3)  # levelled off at y0 - 1/alpha
    assert values[200] > 0.9  # recovered
    assert values[299] < 0.06  # habituated again


@pytest.mark.parametrize("forgetting", [True, False])
def test_euler_matches_euler_by_hand(forgetting: bool) -> None:
    tau, alpha, recovery = 20.0, 1.2, 50.0
    h = Habituation(1, tau=tau, alpha=alpha, forgetting=forgetting, recovery_tau=recovery, integrator="euler",
                    dtype=F64)
    stimuli = [figure1_stimulus(t) for t in range(300)]
    y, expected = 1.0, [1.0]
    for s in stimuli:
        if s > 0:
            y = y + 1.0 / tau * (alpha * (1.0 - y) - s)
        elif forgetting:
            y = y + 1.0 / recovery * alpha * (1.0 - y)
        expected.append(y)
    assert run(h, stimuli) == pytest.approx(expected, abs=1e-12, rel=0)


def test_euler_first_steps_of_the_notes() -> None:
    """habituation.md: Euler with tau 3.33, alpha 1.05 gives 0.700, 0.494, 0.353, and falls below 0.1 in 8."""
    h = Habituation(1, tau=3.33, alpha=1.05, integrator="euler", dtype=F64)
    values = run(h, [1.0] * 8)
    assert values[1:4] == pytest.approx([0.700, 0.494, 0.353], abs=1e-3)
    assert values[7] >= 0.1 > values[8]


def test_exact_first_steps_of_the_notes() -> None:
    """habituation.md: the exact step with tau 3.33, alpha 1.05 gives 0.742, 0.555, 0.417; below 0.1 in 10."""
    values = run(Habituation(1, tau=3.33, alpha=1.05, dtype=F64), [1.0] * 10)
    assert values[1:4] == pytest.approx([0.742, 0.555, 0.417], abs=1e-3)
    assert values[9] >= 0.1 > values[10]


def test_without_forgetting_an_unstimulated_synapse_is_left_exactly() -> None:
    h = Habituation(3, tau=5.0, alpha=1.05, forgetting=False, dtype=F64)
    h(torch.tensor([[1.0, 1.0, 0.0]], dtype=F64))
    before = h.efficacy.clone()
    out = h(torch.tensor([[0.0, 1.0, 0.0]], dtype=F64))
    assert out[0, 0] == before[0, 0] and out[0, 2] == 1.0
    assert out[0, 1] < before[0, 1]


def test_recovery_tau_sets_the_recovery_rate_only() -> None:
    h = Habituation(1, tau=4.0, alpha=1.05, recovery_tau=100.0, dtype=F64)
    y1 = float(h(torch.ones(1, 1, dtype=F64))[0, 0])
    low = 1 - 1 / 1.05
    assert y1 == pytest.approx(low + (1 - low) * math.exp(-1.05 / 4.0), abs=1e-15)
    y2 = float(h(torch.zeros(1, 1, dtype=F64))[0, 0])
    assert y2 == pytest.approx(1 + (y1 - 1) * math.exp(-1.05 / 100.0), abs=1e-15)


def test_clamp_at_zero_with_the_papers_robot_constants() -> None:
    """alpha = 0.5 puts the resting level at 1 - 1/0.5 = -1: the efficacy stops at 0."""
    h = Habituation(1, tau=2.0, alpha=0.5, dtype=F64)
    values = run(h, [1.0] * 40)
    assert min(values) == 0.0 and values[-1] == 0.0
    assert h.resting_level(1.0) == 0.0 and not h.stays_in_range(1.0)


def test_eval_freezes_the_efficacy() -> None:
    h = Habituation(2, tau=5.0, alpha=1.05, dtype=F64).eval()
    out = h(torch.ones(1, 2, dtype=F64))
    assert torch.equal(out, torch.ones(1, 2, dtype=F64)) and torch.equal(h.efficacy, out)


def test_reset_state() -> None:
    h = Habituation(2, tau=5.0, alpha=1.05, y0=0.8, filters=2)
    h(torch.ones(2, 2))
    h.reset_state()
    assert torch.equal(h.efficacy, torch.full((2, 2), 0.8))


def test_euler_overshoot_is_refused_naming_the_exact_integrator() -> None:
    with pytest.raises(ValueError, match="integrator='exact'"):
        Habituation(1, tau=0.1, alpha=0.5, integrator="euler")
    with pytest.raises(ValueError, match="recovery_tau"):
        Habituation(1, tau=20.0, alpha=1.0, recovery_tau=0.5, integrator="euler")
    Habituation(1, tau=0.1, alpha=0.5)  # the exact step takes any step length


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"tau": 0.0}, "tau: expected a finite number > 0"),
        ({"alpha": -1.0}, "alpha: expected a finite number > 0"),
        ({"y0": float("nan")}, "y0: expected a finite number > 0"),
        ({"integrator": "rk4"}, r"integrator: expected one of \('exact', 'euler'\), got 'rk4'"),
        ({"recovery_tau": 0.0}, "recovery_tau"),
        ({"dt": float("inf")}, "dt"),
    ],
)
def test_bad_settings(kwargs: dict[str, object], message: str) -> None:
    settings: dict[str, object] = {"tau": 20.0, "alpha": 1.05, **kwargs}
    with pytest.raises(ValueError, match=message):
        Habituation(1, **settings)  # type: ignore[arg-type]


def test_negative_stimulus_is_refused() -> None:
    with pytest.raises(ValueError, match="expected values >= 0.0, got -0.5"):
        Habituation(2, tau=5.0, alpha=1.05)(torch.tensor([[1.0, -0.5]]))


def test_a_step_of_the_modules_own_length_is_the_default_step() -> None:
    stimulus = torch.tensor([[1.0, 0.0, 0.5]], dtype=F64)
    default = Habituation(3, tau=4.0, alpha=1.05, recovery_tau=30.0, dtype=F64)
    timed = Habituation(3, tau=4.0, alpha=1.05, recovery_tau=30.0, dtype=F64)
    for _ in range(5):
        assert torch.allclose(default(stimulus), timed(stimulus, dt=1.0), rtol=0, atol=1e-15)


@pytest.mark.parametrize("forgetting", [True, False])
def test_exact_steps_of_any_length_compose(forgetting: bool) -> None:
    """One step of 2.5 equals steps of 1 and 1.5 under the same stimulus; a step of 0 changes nothing."""
    stimulus = torch.tensor([[1.0, 0.0]], dtype=F64)
    whole = Habituation(2, tau=3.0, alpha=1.2, recovery_tau=20.0, forgetting=forgetting, dtype=F64)
    parts = Habituation(2, tau=3.0, alpha=1.2, recovery_tau=20.0, forgetting=forgetting, dtype=F64)
    for h in (whole, parts):
        h(torch.tensor([[0.0, 1.0]], dtype=F64), dt=4.0)  # somewhere below y0 on both synapses
    expected = whole(stimulus, dt=2.5)
    parts(stimulus, dt=1.0)
    assert torch.allclose(parts(stimulus, dt=1.5), expected, rtol=0, atol=1e-15)
    assert torch.equal(parts(stimulus, dt=0.0), parts.efficacy)


def test_a_gap_recovers_by_the_analytic_amount_per_filter() -> None:
    """S = 0 for dt: y0 - y shrinks by exp(-alpha dt / recovery_tau), each filter by its own dt."""
    h = Habituation(1, tau=2.0, alpha=1.05, recovery_tau=50.0, filters=2, dtype=F64)
    h(torch.ones(2, 1, dtype=F64), dt=torch.tensor([3.0, 3.0], dtype=F64))
    before = h.efficacy.clone()
    after = h(torch.zeros(2, 1, dtype=F64), dt=torch.tensor([10.0, 200.0], dtype=F64))
    for f, gap in enumerate((10.0, 200.0)):
        expected = 1 - (1 - float(before[f, 0])) * math.exp(-1.05 * gap / 50.0)
        assert float(after[f, 0]) == pytest.approx(expected, abs=1e-15)


def test_euler_steps_of_other_lengths_by_hand() -> None:
    h = Habituation(1, tau=10.0, alpha=1.05, recovery_tau=40.0, integrator="euler", dtype=F64)
    y1 = float(h(torch.ones(1, 1, dtype=F64), dt=2.0)[0, 0])
    assert y1 == pytest.approx(1 + 2.0 / 10.0 * (1.05 * 0.0 - 1.0), abs=1e-15)
    y2 = float(h(torch.zeros(1, 1, dtype=F64), dt=3.0)[0, 0])
    assert y2 == pytest.approx(y1 + 3.0 / 40.0 * 1.05 * (1 - y1), abs=1e-15)


@pytest.mark.parametrize(
    "dt, message",
    [
        (-1.0, "dt: expected a finite number >= 0"),
        (float("nan"), "dt: expected a finite number >= 0"),
        (torch.ones(3, dtype=F64), r"Habituation dt: expected shape \(2,\) \(filters,\)"),
        (torch.tensor([1.0, -1.0], dtype=F64), "expected values >= 0.0"),
        (20.0, r"dt: the Euler step overshoots .* alpha \* dt / tau >= 1"),
    ],
)
def test_bad_step_lengths(dt: float | torch.Tensor, message: str) -> None:
    h = Habituation(1, tau=10.0, alpha=1.05, integrator="euler", filters=2, dtype=F64)
    with pytest.raises(ValueError, match=message):
        h(torch.ones(2, 1, dtype=F64), dt=dt)


def test_settings_are_read_only_so_that_a_change_cannot_silently_do_nothing() -> None:
    """tau and alpha set the step coefficients, computed when the synapses are built: assigning them raises."""
    h = Habituation(1, tau=4.0, alpha=1.05, dtype=F64)
    for name, value in (("tau", 8.0), ("alpha", 1.2), ("recovery_tau", 50.0), ("integrator", "euler")):
        with pytest.raises(AttributeError, match=f"Habituation.{name} is fixed at construction"):
            setattr(h, name, value)
    assert (h.tau, h.alpha, h.recovery_tau, h.integrator) == (4.0, 1.05, None, "exact")
    low = 1 - 1 / 1.05
    assert float(h(torch.ones(1, 1, dtype=F64))) == pytest.approx(low + (1 - low) * math.exp(-1.05 / 4.0), abs=1e-15)
