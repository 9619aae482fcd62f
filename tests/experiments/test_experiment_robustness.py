"""The robustness experiment: draws batched as per-world values, each run as it runs alone; the report."""

from __future__ import annotations

import json

import pytest
import torch

from bridge.cli import main
from sims.experiments.robustness import draw_scenario, family_of, run_robustness
from sims.experiments.runner import for_batch, profile, simulate
from sims.scenario import Scenario, load_scenario

#: a short family: stages of 4 s after a lead-in of 2 s (the other ranges as shipped)
SHORT = ["family.timing.stage=[4.0, 4.0]", "family.timing.lead_in=[2.0, 2.0]", "timing.window=3.0"]


def test_a_draw_is_the_scenario_with_its_values_written_in() -> None:
    scenario = load_scenario(overrides=["family.mirror=1.0"])
    draw = family_of(scenario).draw(3)
    drawn = draw_scenario(scenario, draw)
    assert drawn.timing["stage"] == draw.values["timing.stage"] and 8.0 <= drawn.timing["stage"] <= 15.0
    assert drawn.world["noise_lsb"] == draw.values["world.noise_lsb"]
    assert drawn.data["kinds"]["fast"]["period"] <= 0.6 * drawn.data["kinds"]["slow"]["period"]
    first = drawn.variants()[0].lights[0]
    assert first.relative_deg == pytest.approx(270.0 + draw.values["bearing_offset_deg.1.1"])  # mirrored 90
    assert (
        first.intensity == draw.values["world.intensity"] and first.distance == draw.values["world.distance"]
    )


def test_a_run_of_a_draw_in_a_batch_of_draws_runs_as_it_does_alone() -> None:
    scenario = load_scenario(overrides=SHORT)
    family = family_of(scenario)
    first, second = (draw_scenario(scenario, family.draw(k)) for k in (0, 1))
    a, b = first.variants()[0], second.variants()[0]
    config = for_batch(profile("default"), "kmeans", True)
    together = simulate([first, second, first], [a.lights, b.lights, a.lights], [7, 8, 9], config, 9.0)
    alone = simulate(second, [b.lights], [8], config, 9.0)
    for name in ("time", "heading", "readings", "novelty", "turn"):
        assert torch.equal(getattr(together, name)[:, 1:2], getattr(alone, name)), name
    assert not torch.equal(together.readings[:, 0], together.readings[:, 1])


def test_robustness_json_is_one_object_per_draw_with_24_rows_a_network(
    capsys: pytest.CaptureFixture[str],
) -> None:
    flags = [
        "experiment",
        "robustness",
        "--draws",
        "2",
        "--draw-start",
        "5",
        "--seeds",
        "1",
        "--network",
        "kmeans",
    ]
    sets = [item for text in SHORT for item in ("--set", text)]
    assert main([*flags, *sets, "--json"]) == 0
    captured = capsys.readouterr()
    draws = json.loads(captured.out)
    assert [d["draw"] for d in draws] == [5, 6] and all(d["family_seed"] == 0 for d in draws)
    for d in draws:
        assert d["values"]["timing.stage"] == 4.0 and "world.noise_lsb" in d["values"]
        rows = d["rows"]["kmeans"]
        assert len(rows) == 24 and all(len(r["observed"]) == 1 for r in rows)
        same = [r for r in rows if r["placement"] == "same"]
        assert {(r["forgetting"], r["expected"]) for r in same} == {("on", "turn"), ("off", "none")}
    assert "whole table on" in captured.err
    assert main([*flags, *sets, "--markdown"]) == 0
    assert "| exp | forgetting | stage | placement | paper | kmeans |" in capsys.readouterr().out


def test_robustness_needs_a_family(capsys: pytest.CaptureFixture[str]) -> None:
    scenario = load_scenario()
    with pytest.raises(ValueError, match="family: missing table"):
        run_robustness(
            Scenario({k: v for k, v in scenario.data.items() if k != "family"}, "x"),
            ["som"],
            ["on"],
            1,
            1,
        )
    assert main(["experiment", "robustness", "--draws", "0"]) == 2
    assert "--draws >= 1" in capsys.readouterr().err
