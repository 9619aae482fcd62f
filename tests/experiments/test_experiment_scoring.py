"""The scoring rule on hand-made trajectories, and the scenario files."""

from __future__ import annotations

import math

import pytest
import torch

from sims.experiments.patterns import pattern_lights
from sims.experiments.scan import already_seen, scan_scenario
from sims.experiments.scoring import Turn, observe, turns_of
from sims.lights import LightBank, LightSpec
from sims.scenario import (
    SCENARIOS,
    Scenario,
    Stage,
    Variant,
    apply_overrides,
    load_scenario,
)

DEG = math.pi / 180


def test_first_turn_in_the_window_facing_the_light_is_a_turn() -> None:
    turns = [Turn(3.3, 3.8, (10 * DEG, 120 * DEG))]
    assert observe(turns, event=3.0, window=4.0, light=0) == "turn"
    assert observe(turns, event=3.0, window=4.0, light=1) == "other"


def test_tolerance_is_45_degrees_either_way() -> None:
    for offset, expected in ((44.9, "turn"), (-44.9, "turn"), (45.1, "other"), (-170.0, "other")):
        turns = [Turn(3.3, 3.8, (offset * DEG,))]
        assert observe(turns, event=3.0, window=4.0, light=0) == expected


def test_only_the_first_turn_after_the_event_counts() -> None:
    turns = [Turn(3.5, 4.0, (90 * DEG,)), Turn(4.5, 5.0, (0.0,))]
    assert observe(turns, event=3.0, window=4.0, light=0) == "other"


def test_turns_before_the_event_or_after_the_window_are_none() -> None:
    turns = [Turn(2.9, 3.4, (0.0,)), Turn(7.0, 7.5, (0.0,))]
    assert observe(turns, event=3.0, window=4.0, light=0) == "none"
    assert observe([], event=3.0, window=4.0, light=0) == "none"
    assert observe(turns, event=3.0, window=4.01, light=0) == "turn"


def test_turns_of_pairs_starts_with_the_next_end() -> None:
    time = torch.arange(8, dtype=torch.float64).reshape(8, 1) * 0.5
    started = torch.zeros(8, 1, dtype=torch.bool)
    done = torch.zeros(8, 1, dtype=torch.bool)
    started[1, 0], done[3, 0], started[5, 0] = True, True, True  # the second turn never ends
    offsets = torch.arange(8, dtype=torch.float64).reshape(8, 1, 1)
    (turns,) = turns_of(time, started, done, offsets)
    assert turns == [Turn(0.5, 1.5, (3.0,)), Turn(2.5, 3.5, (7.0,))]


def test_already_seen_counts_turns_back_to_a_light_already_faced_since_its_event() -> None:
    stages = (Stage(1, "Constant On", 0, "on", 3.0, {}), Stage(2, "Constant Off", 0, "off", 9.0, {}))
    variant = Variant(1, None, (), stages, 15.0)
    turns = [
        Turn(3.5, 4.0, (0.0,)),
        Turn(5.0, 5.5, (0.2,)),
        Turn(9.5, 10.0, (0.1,)),
        Turn(11.0, 11.5, (2.0,)),
    ]
    # the second faces light 0 again after facing it at 4.0: counted; the third follows its off event
    assert already_seen(turns, variant, 45.0) == 1


def test_table1_scenario_has_five_runs_and_the_stated_placements() -> None:
    scenario = load_scenario()
    runs = {(v.experiment, v.placement): v for v in scenario.variants()}
    assert list(runs) == [(1, None), (2, "different"), (2, "same"), (3, "different"), (3, "same")]
    assert scenario.noise_lsb >= 1.0
    for (_, placement), variant in runs.items():
        relative = [round(math.degrees(bearing)) for _, _, bearing in variant.placements]
        assert relative[:2] == [90, 90]
        if placement is not None:
            assert relative[2] == (180 if placement == "different" else 90)
            outcome = "turn" if placement == "different" else "none"
            assert variant.stages[2].expected == {"on": outcome, "off": outcome}
    off = runs[(1, None)].stages[3]
    assert (off.switch, off.expected) == ("off", {"on": "turn", "off": "none"})
    lead_in, stage = float(scenario.timing["lead_in"]), float(scenario.timing["stage"])
    assert runs[(1, None)].lights[0].schedule == ((lead_in, lead_in + 3 * stage),)


def _light_runs(name: str) -> tuple[Scenario, list[tuple[list[LightSpec], float]]]:
    """The shipped scenario ``name`` and, per run made from it, its lights and when the run ends."""
    scenario = load_scenario(name=name)
    if name == "table1":
        variants = scenario.variants() + scan_scenario(scenario).variants()
        return scenario, [(list(variant.lights), variant.end) for variant in variants]
    if name == "patterns":
        timing, sequence = scenario.timing, scenario.data["patterns"]["sequence"]
        end = float(timing["lead_in"]) + len(sequence) * float(timing["segment"])
        return scenario, [(pattern_lights(scenario), end)]
    pytest.fail(f"no runs known for the shipped scenario {name!r}: add it to _light_runs")


@pytest.mark.parametrize("name", sorted(path.stem for path in SCENARIOS.glob("*.toml")))
def test_no_light_changes_within_a_quarter_sample_period_of_a_sample_instant(name: str) -> None:
    # on the sampling grid, float rounding would decide which side of a switch-on or flash edge a
    # sample is; the shipped lead-ins put every edge half a sample period off the grid
    scenario, runs = _light_runs(name)
    period = float(scenario.world["sample_period"])
    for lights, end in runs:
        instants = torch.arange(round(end / period) + 1, dtype=torch.float64) * period
        bank = LightBank([lights] * len(instants))
        lit = [bank.lit(instants + shift) for shift in (-period / 4, 0.0, period / 4)]
        assert torch.equal(lit[0], lit[1]) and torch.equal(lit[1], lit[2])
        assert lit[1].any() and not lit[1].all()  # the lights do switch within the run


def test_overrides_change_values_and_reject_unknown_keys() -> None:
    scenario = load_scenario(overrides=["timing.stage=12", "experiment.0.stages.1.kind=fast"])
    assert scenario.timing["stage"] == 12
    assert scenario.variants()[0].lights[1].period == 0.2
    with pytest.raises(ValueError, match="no key 'stages' in experiment.0.stages.1"):
        apply_overrides(scenario.data, ["experiment.0.stages.1.stages=1"])
    with pytest.raises(ValueError, match="expected key=value"):
        apply_overrides(scenario.data, ["world.noise_lsb"])
    with pytest.raises(ValueError, match="is a list of 3"):
        apply_overrides(scenario.data, ["experiment.7.number=1"])
    with pytest.raises(ValueError, match="not found"):
        load_scenario("/nonexistent/scenario.toml")
