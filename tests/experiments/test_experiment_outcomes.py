"""Experiment outcomes, small: a few seeds of the real scenario, measured from the robot's motion."""

from __future__ import annotations

import pytest
import torch

from sims.experiments.runner import for_batch, profile, simulate
from sims.experiments.table1 import run_table1
from sims.scenario import load_scenario


def test_experiment_1_with_forgetting_turns_towards_each_stimulus_kmeans() -> None:
    scenario = load_scenario()
    rows = run_table1(scenario, ["kmeans"], ["on"], 3)
    experiment_1 = [r for r in rows if r.experiment == 1]
    assert [r.stage_name for r in experiment_1] == [
        "Constant On",
        "Slow Flashing On",
        "Fast Flashing On",
        "Constant Off",
    ]
    constant_on = experiment_1[0]
    assert constant_on.observed == ["turn"] * 3
    assert all(abs(o - 90.0) < 5.0 for o in constant_on.offset_deg)
    assert len(rows) == 12 and all(r.noise_lsb == 1.0 for r in rows)


def test_runs_are_deterministic_and_a_seed_runs_as_it_does_alone() -> None:
    scenario = load_scenario(overrides=["timing.stage=5.0"])
    variant = scenario.variants()[0]
    config = for_batch(profile("default"), "som", True)
    batch = simulate(scenario, [variant.lights] * 3, [4, 5, 6], config, 12.0)
    again = simulate(scenario, [variant.lights] * 3, [4, 5, 6], config, 12.0)
    alone = simulate(scenario, [variant.lights], [5], config, 12.0)
    for name in ("heading", "novelty", "turn", "readings"):
        assert torch.equal(getattr(batch, name), getattr(again, name))
        assert torch.equal(getattr(batch, name)[:, 1:2], getattr(alone, name))


@pytest.mark.parametrize("network", ["som", "tkm", "kmeans", "gwr"])
def test_a_second_copy_on_the_same_sensor_is_answered_only_with_forgetting_and_one_on_another_always(
    network: str,
) -> None:
    """Every network's own configuration (dwell, fast habituation, recovery): the placed rows, both ways. A copy on
    the sensor that detected the first copy is familiar to it until it has forgotten (forgetting on: a turn)."""
    rows = run_table1(load_scenario(), [network], ["on", "off"], 3)
    placed = {(r.experiment, r.forgetting, r.placement): r.observed for r in rows if r.placement is not None}
    assert len(placed) == 8
    for (experiment, forgetting, placement), observed in placed.items():
        expected = "none" if (placement, forgetting) == ("same", "off") else "turn"
        assert observed == [expected] * 3, (experiment, forgetting, placement)
