"""Table 1 of the paper, reproduced: every stage of the three experiments, both forgetting settings.

For each network and forgetting setting one batch runs every variant of the scenario (experiment 1,
and experiments 2 and 3 once per placement) for every seed, and each stage is scored from the robot's
motion (:mod:`sims.experiments.scoring`). Stages 1 and 2 of experiments 2 and 3 are taken from the
``"different"`` run (the two runs are identical up to the stage 3 event); stage 3 gives one row per
placement. That is 24 rows per network: experiment 1 (4 stages) and experiments 2 and 3 (2 stages +
2 placements), each with forgetting on and off.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

from sims.experiments.runner import Recording, for_batch, profile, simulate
from sims.experiments.scoring import observe, turns_of
from sims.scenario import Scenario, Variant
from sims.settings import Settings

__all__ = ["Batch", "Row", "format_rows", "markdown_rows", "rows_of", "run_table1"]


@dataclass(frozen=True)
class Row:
    """One row of the reproduced Table 1 (the fields of the JSON output)."""

    experiment: int
    forgetting: str
    stage: int
    stage_name: str
    placement: str | None
    network: str
    expected: str
    observed: list[str]
    offset_deg: list[float]
    noise_lsb: float
    matched: float

    def to_dict(self) -> dict[str, Any]:
        """The row as plain data."""
        return asdict(self)


@dataclass(frozen=True)
class Batch:
    """The recording of one network and forgetting setting, and which run each robot was."""

    network: str
    forgetting: str
    runs: list[tuple[Variant, int]]
    recording: Recording


def rows_of(batch: Batch, scenario: Scenario) -> list[Row]:
    """The rows of one batch (its network and forgetting setting, every variant it ran), scored with the
    window and tolerance of ``scenario``."""
    rec = batch.recording
    turns = turns_of(rec.time, rec.turn != 0, rec.turn_done, rec.offsets)
    window = float(scenario.timing["window"])
    tolerance = float(scenario.timing["tolerance_deg"])
    rows = []
    variants: list[Variant] = []
    for variant, _ in batch.runs:
        if variant not in variants:
            variants.append(variant)
    for variant in variants:
        robots = [b for b, (v, _) in enumerate(batch.runs) if v == variant]
        for stage in variant.stages:
            placed = variant.placement is not None and stage.number == len(variant.stages)
            if variant.placement == "same" and not placed:
                continue
            expected = stage.expected[batch.forgetting]
            observed, offsets = [], []
            for b in robots:
                observed.append(
                    observe(
                        turns[b], event=stage.time, window=window, light=stage.light, tolerance_deg=tolerance
                    )
                )
                at = int((rec.time[:, b] >= stage.time).nonzero()[0, 0])
                offsets.append(round(math.degrees(float(rec.offsets[at, b, stage.light])), 1))
            rows.append(
                Row(
                    experiment=variant.experiment,
                    forgetting=batch.forgetting,
                    stage=stage.number,
                    stage_name=stage.name,
                    placement=variant.placement if placed else None,
                    network=batch.network,
                    expected=expected,
                    observed=observed,
                    offset_deg=offsets,
                    noise_lsb=scenario.noise_lsb,
                    matched=sum(o == expected for o in observed) / max(len(observed), 1),
                )
            )
    return rows


def run_table1(
    scenario: Scenario,
    networks: Sequence[str],
    forgettings: Sequence[str],
    seeds: int,
    *,
    seed_start: int = 0,
    settings: Settings | None = None,
    on_batch: Callable[[Batch], None] | None = None,
    on_frame: Callable[[int], None] | None = None,
) -> list[Row]:
    """All rows for ``networks`` x ``forgettings`` (``"on"``/``"off"``), ``seeds`` seeds each, from
    ``seed_start`` on (a robot's run depends only on its seed, not on the others run with it).

    One batch per network and forgetting setting, each with ``settings`` (default: the default
    :func:`~sims.experiments.runner.profile`) for that network and forgetting setting; ``on_batch`` sees
    each batch's recording (plots).
    """
    base = settings if settings is not None else profile("default")
    variants = scenario.variants()
    runs = [(variant, seed) for variant in variants for seed in range(seed_start, seed_start + seeds)]
    duration = max(variant.end for variant in variants)
    rows: list[Row] = []
    for network in networks:
        for forgetting in forgettings:
            config = for_batch(base, network, forgetting == "on")
            recording = simulate(
                scenario,
                [variant.lights for variant, _ in runs],
                [seed for _, seed in runs],
                config,
                duration,
                on_frame=on_frame,
            )
            batch = Batch(network, forgetting, runs, recording)
            if on_batch is not None:
                on_batch(batch)
            rows.extend(rows_of(batch, scenario))
    order = {"on": 0, "off": 1}
    rows.sort(
        key=lambda r: (
            r.network != networks[0],
            networks.index(r.network),
            r.experiment,
            order[r.forgetting],
            r.stage,
            r.placement != "different",
        )
    )
    return rows


_ACTIONS = {"turn": "turns towards it", "none": "does not respond"}
#: Why a copy on the sensor that has seen its kind is expected to turn the robot with forgetting only: the
#: table rows of the paper speak of a different sensor; its text of both.
SAME_SENSOR = (
    "same sensor: a turn with forgetting only (the paper: \"Whether or not the robot responded to this "
    "depended on whether or not the forgetting mechanism was switched on and which sensor it was on -- if "
    "it was a sensor which had not previously seen it, the robot responded.\")"
)


def format_rows(rows: Sequence[Row]) -> str:
    """The reproduced table as text, beside the paper's expected action, one line per row (and, under
    rows of a copy on the same sensor, the reason for their expectation)."""
    net = max([7, *(len(r.network) for r in rows)])
    header = (
        f"{'exp':>3} {'forget':>6} {'stage':<22} {'placement':<9} {'network':<{net}} {'paper':<17} {'matched':>7}  observed"
    )
    lines = [header, "-" * len(header)]
    for r in rows:
        counts = ", ".join(
            f"{o} {r.observed.count(o)}" for o in ("turn", "none", "other") if r.observed.count(o)
        )
        lines.append(
            f"{r.experiment:>3} {r.forgetting:>6} {f'{r.stage} {r.stage_name}':<22} {r.placement or '':<9} "
            f"{r.network:<{net}} {_ACTIONS[r.expected]:<17} {r.matched:>7.2f}  {counts}"
        )
    if any(r.placement == "same" for r in rows):
        lines.append(SAME_SENSOR)
    return "\n".join(lines)


def markdown_rows(rows: Sequence[Row]) -> str:
    """The reproduced table as Markdown: one line per row of the table, one column per network (the
    fraction of seeds matched, bold below 0.90), beside the paper's expected action."""
    networks = list(dict.fromkeys(r.network for r in rows))
    cells: dict[tuple[int, str, int, str | None], dict[str, Row]] = {}
    for r in rows:
        cells.setdefault((r.experiment, r.forgetting, r.stage, r.placement), {})[r.network] = r
    lines = [
        "| exp | forgetting | stage | placement | paper | " + " | ".join(networks) + " |",
        "|" + " --- |" * (5 + len(networks)),
    ]
    for (experiment, forgetting, stage, placement), by_network in cells.items():
        first = next(iter(by_network.values()))
        rates = [by_network[n].matched if n in by_network else math.nan for n in networks]
        shown = [f"{m:.2f}" if m >= 0.9 else f"**{m:.2f}**" for m in rates]
        lines.append(
            f"| {experiment} | {forgetting} | {stage} {first.stage_name} | {placement or ''} | "
            f"{_ACTIONS[first.expected]} | " + " | ".join(shown) + " |"
        )
    return "\n".join(lines)
