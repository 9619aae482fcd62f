"""The scoring rule on hand-made trajectories, and the scenario files."""

from __future__ import annotations

import math
from pathlib import Path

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
    fixed_lights,
    load_scenario,
)
from sims.settings import SettingsError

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
        relative = [light.relative_deg for light in variant.lights]
        assert relative[:2] == [90, 90]
        if placement is not None:
            assert relative[2] == (180 if placement == "different" else 90)
            # a copy on a sensor that has seen its kind is answered only once that has been forgotten
            off = "turn" if placement == "different" else "none"
            assert variant.stages[2].expected == {"on": "turn", "off": off}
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
    with pytest.raises(ValueError, match=r"^--set: experiment\.0\.stages\.1\.stages: unknown key; valid keys: name,"):
        apply_overrides(scenario.data, ["experiment.0.stages.1.stages=1"])
    with pytest.raises(ValueError, match="expected KEY=VALUE"):
        apply_overrides(scenario.data, ["world.noise_lsb"])
    with pytest.raises(ValueError, match=r"experiment\.7: experiment is a list of 3; use an index from 0 to 2"):
        apply_overrides(scenario.data, ["experiment.7.number=1"])
    with pytest.raises(ValueError, match="not found"):
        load_scenario("/nonexistent/scenario.toml")


TABLE1 = (SCENARIOS / "table1.toml").read_text()


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("[kinds]", "[kind]"), "kinds: missing table; the file needs world, timing, kinds, experiment"),
        (("stage = 10.0", "stage = 10.0\nstages = 3"), "timing.stages: unknown key; valid keys: lead_in, stage, window,"),
        (("lead_in = 3.025", "lead_in = -1"), "timing.lead_in: expected a number (float) from 0 to 3600, got -1"),
        (("distance = 1.0            #", "distance = 1e400          #"), "world.distance: expected a number (float) in (0, 1000], got inf"),
        (("number = 1\nstages = [", "number = 1\nstages = []\nx = ["), "experiment.0.stages: expected a list of at least one item, got []"),
        (("number = 2\n", "numbr = 2\n"), "experiment.1.numbr: unknown key; valid keys: number, stages"),
        (('kind = "fast", relative_deg', 'kind = "rapid", relative_deg'), "experiment.0.stages.2.kind: no light kind 'rapid'; kinds: constant, slow, fast"),
        (('kind = "fast", relative_deg = 90.0, ', 'kind = "fast", '), "experiment.0.stages.2.relative_deg: missing;"),
        (('switch = "off"', 'switch = "of"'), "experiment.0.stages.3.switch: expected one of 'on', 'off', got 'of' (str)"),
        (('light = "A", switch = "off"', 'light = "D", switch = "off"'), "experiment.0.stages.3: light 'D' is switched off before"),
        (('expected = { on = "turn", off = "none" }', 'expected = { on = "turn", of = "none" }'),
         "experiment.0.stages.3.expected: expected one of 'turn', 'none' or a table of on, off or a table of different"),
        (('fast = { kind = "flashing", period = 0.2', 'fast = { kind = "flashing", period = -0.2'),
         "kinds.fast.period: expected a number (float) in (0, 3600], got -0.2"),
    ],
)
def test_a_scenario_file_is_checked_naming_the_file_and_the_key(
    tmp_path: Path, edit: tuple[str, str], message: str
) -> None:
    assert edit[0] in TABLE1
    path = tmp_path / "scenario.toml"
    path.write_text(TABLE1.replace(edit[0], edit[1], 1))
    with pytest.raises(SettingsError) as caught:
        load_scenario(path)
    assert str(caught.value).startswith(f"scenario file {str(path)!r}: {message}"), str(caught.value)


def test_a_bad_value_from_set_is_blamed_on_set_and_an_empty_stage_list_refused() -> None:
    with pytest.raises(SettingsError, match=r"^--set: world.noise_lsb: expected a number \(float\) from 0 to 255, got 'abc' \(str\)$"):
        load_scenario(overrides=["world.noise_lsb=abc"])
    with pytest.raises(SettingsError, match=r"^--set: experiment.1.stages: expected a list of at least one item, got \[\]$"):
        load_scenario(overrides=["experiment.1.stages=[]"])
    with pytest.raises(SettingsError, match=r"^--set: timing.jitter: unknown key"):
        load_scenario(overrides=["timing.jitter=[0.0]"])  # a key of the pattern format, not of Table 1's
    assert load_scenario(overrides=["timing.jitter=[0.0]"], name="patterns").timing["jitter"] == [0.0]


def test_the_emulators_layouts_place_the_lights_still() -> None:
    variant = load_scenario(overrides=["experiment.0.stages.1.relative_deg=135"]).variants()[0]
    assert [light.bearing_deg for light in fixed_lights(variant)] == [90.0, 135.0, 90.0]
    assert [light.bearing_deg for light in fixed_lights(variant, "chain")] == [90.0, -135.0, -45.0]
    assert fixed_lights(variant, "chain")[1].schedule == variant.lights[1].schedule
    with pytest.raises(ValueError, match="valid layouts: start, chain"):
        fixed_lights(variant, "ring")
