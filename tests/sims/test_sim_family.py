"""The family of scenarios: draws inside their ranges, reproducible, independent; overrides by hand."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

import sims
from sims.family import Family

with open(Path(sims.__file__).parent / "scenarios" / "table1.toml", "rb") as handle:
    SHIPPED = tomllib.load(handle)
PAIRED = ("kinds.fast.period", "kinds.slow.period")  # the faster rule: uniform as a pair, not each alone


def shipped() -> Family:
    return Family.from_table(SHIPPED["family"], SHIPPED)


def test_draws_lie_in_their_ranges_and_cover_them() -> None:
    family = shipped()
    draws = [family.draw(k) for k in range(300)]
    for name, (low, high) in family.parameters():
        values = [d.values[name] for d in draws]
        assert low <= min(values) and max(values) <= high, name
        if name == "mirror":
            continue
        # uniform: 300 draws reach within 3 % of both ends, mean near the middle
        assert min(values) < low + 0.03 * (high - low) and max(values) > high - 0.03 * (high - low), name
        if name not in PAIRED:
            assert abs(sum(values) / len(values) - (low + high) / 2) < 0.06 * (high - low), name
    assert 0.4 < sum(d.values["mirror"] for d in draws) / len(draws) < 0.6
    # the fast flash is at most 0.6 x the slow one in every draw; both still reach their ranges' ends
    assert all(d.values["kinds.fast.period"] <= 0.6 * d.values["kinds.slow.period"] for d in draws)
    # one offset per light switched on: 3 per experiment
    assert sum(name.startswith("bearing_offset_deg.") for name, _ in family.parameters()) == 9


def test_a_draw_depends_only_on_its_seed_and_number() -> None:
    family = shipped()
    assert family.draw(7) == family.draw(7) == Family.from_table(SHIPPED["family"], SHIPPED).draw(7)
    assert family.draw(7) != family.draw(8)
    assert family.draw(7, seed=1) != family.draw(7, seed=0)
    assert family.draw(7, seed=1).values != family.draw(7, seed=0).values


def test_overrides_by_hand() -> None:
    scenario = {
        "kinds": {"slow": {"kind": "flashing", "period": 0.4}, "constant": {"kind": "constant"}},
        "experiment": [
            {
                "number": 2,
                "stages": [
                    {"relative_deg": 90.0},
                    {"relative_deg": {"different": 180.0, "same": 90.0}},
                    {"switch": "off"},
                ],
            }
        ],
    }
    table = {
        "world": {"noise_lsb": [1.0, 1.0]},
        "kinds": {"slow": {"period": [0.5, 0.5]}},
        "bearing_offset_deg": [10.0, 10.0],
        "flash_phase": [0.25, 0.25],
        "mirror": 1.0,
    }
    draw = Family.from_table(table, scenario).draw(0)
    assert draw.overrides(scenario) == [
        "kinds.slow.period=0.5",
        "world.noise_lsb=1.0",
        "experiment.0.stages.0.relative_deg=280.0",  # mirrored 90 -> 270, then 10 more
        "experiment.0.stages.1.relative_deg.different=190.0",
        "experiment.0.stages.1.relative_deg.same=280.0",
        "kinds.slow.phase=0.125",  # a quarter of the drawn 0.5 s period
    ]


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"world": {"noise_lsb": [2.0, 1.0]}}, r"family world.noise_lsb: expected a range \[low, high\]"),
        ({"world": {"noise_lsb": "x"}}, "family world.noise_lsb: expected a range"),
        ({"colour": [0, 1]}, r"unknown keys \['colour'\]"),
        ({"mirror": 2.0}, r"mirror: expected a probability in \[0, 1\]"),
        ({"mirror": True}, "mirror: expected a probability"),
        ({"faster": [["kinds.a", "kinds.b", 0.5]]}, "'kinds.a' is not a varied value"),
        (
            {
                "kinds": {"a": {"period": [1.0, 2.0]}, "b": {"period": [0.1, 0.2]}},
                "faster": [["kinds.a.period", "kinds.b.period", 0.5]],
            },
            "no draw can have",
        ),
    ],
)
def test_bad_families_are_refused(table: dict[str, object], message: str) -> None:
    with pytest.raises((ValueError, TypeError), match=message):
        Family.from_table(table)
