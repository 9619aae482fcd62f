"""Table 1 as a property: the whole table, for every network, over a family of fair scenarios.

The scenario's ``[family]`` table (:mod:`sims.family`) gives the ranges of the values the paper leaves
open (stage length, flash periods, brightness, distance, bearings, mirror image, noise, jitter, wheel
noise, lead-in, ambient light, flash phase). :func:`run_robustness` draws ``draws`` scenarios from it
(draw ``k`` of family seed ``s`` is the same on every run) and runs Table 1 on each, ``seeds`` seeds a
draw: the draws differ only in per-world values of the simulator (:func:`sims.scenario.make_world`), so
every draw, variant and seed of one network and forgetting setting is one batch, and a robot's run
depends only on its draw and its seed, not on what else is in the batch.

Reported per network: the rows (of 24) matched in at least ``goal`` (0.90) of the seeds on each draw,
the worst rows with the drawn values that broke them, and the fraction of draws on which the whole table
holds. The JSON is one object per draw: the draw's number, family seed and values, and per network its
24 rows as ``neotaxis experiment table1 --json`` gives them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

from sims.experiments.runner import Recording, for_batch, profile, simulate
from sims.experiments.table1 import Batch, Row, rows_of
from sims.family import Draw, Family
from sims.scenario import Scenario, apply_overrides, validate
from sims.settings import SettingsError, assignment

__all__ = ["DrawResult", "draw_scenario", "format_robustness", "markdown_robustness", "run_robustness"]

#: The fraction of seeds a row must match to count as kept.
GOAL = 0.9


@dataclass(frozen=True)
class DrawResult:
    """Table 1 on one draw of the family: the draw, and the rows of every network run on it."""

    draw: Draw
    rows: dict[str, list[Row]]

    def kept(self, network: str, goal: float = GOAL) -> int:
        """How many of ``network``'s rows match in at least ``goal`` of the seeds."""
        return sum(row.matched >= goal for row in self.rows[network])

    def to_dict(self) -> dict[str, Any]:
        """The draw as plain data (the JSON output)."""
        return {
            "draw": self.draw.index,
            "family_seed": self.draw.seed,
            "values": dict(self.draw.values),
            "rows": {network: [row.to_dict() for row in rows] for network, rows in self.rows.items()},
        }


def family_of(scenario: Scenario) -> Family:
    """The scenario's family (its ``[family]`` table); an error naming the file if it has none."""
    if "family" not in scenario.data:
        raise SettingsError("family", "missing table; the robustness experiment needs one", scenario.source)
    return Family.from_table(scenario.data["family"], scenario.data)


def draw_scenario(scenario: Scenario, draw: Draw) -> Scenario:
    """``scenario`` with the values of ``draw`` written in (through the keys ``--set`` takes), checked."""
    given = [assignment(text, f"family draw {draw.index}") for text in draw.overrides(scenario.data)]
    data = validate(apply_overrides(scenario.data, given), "table1", scenario.source, given)
    return Scenario(data, f"{scenario.source}, family draw {draw.index}")


def run_robustness(
    scenario: Scenario,
    networks: Sequence[str],
    forgettings: Sequence[str],
    draws: int,
    seeds: int,
    *,
    seed_start: int = 0,
    draw_start: int = 0,
    family_seed: int = 0,
    settings: Any = None,
    on_batch: Callable[[Batch, Scenario, Draw], None] | None = None,
    on_frame: Callable[[int], None] | None = None,
) -> list[DrawResult]:
    """Table 1 on draws ``draw_start`` .. ``draw_start + draws - 1`` of the scenario's family (family seed
    ``family_seed``), seeds ``seed_start`` .. ``seed_start + seeds - 1`` on each.

    One batch per network and forgetting setting holds every draw, variant and seed. ``on_batch`` sees,
    for every draw, the part of each batch that ran on it (with the draw's scenario), e.g. for plots.
    """
    family = family_of(scenario)
    drawn = [family.draw(k, family_seed) for k in range(draw_start, draw_start + draws)]
    scenarios = [draw_scenario(scenario, draw) for draw in drawn]
    runs = [
        (index, variant, seed)
        for index, drawn_scenario in enumerate(scenarios)
        for variant in drawn_scenario.variants()
        for seed in range(seed_start, seed_start + seeds)
    ]
    duration = max(variant.end for _, variant, _ in runs)
    base = settings if settings is not None else profile("default")
    results = [DrawResult(draw, {}) for draw in drawn]
    for network in networks:
        for forgetting in forgettings:
            recording = simulate(
                [scenarios[index] for index, _, _ in runs],
                [variant.lights for _, variant, _ in runs],
                [seed for _, _, seed in runs],
                for_batch(base, network, forgetting == "on"),
                duration,
                on_frame=on_frame,
            )
            for index, (draw, drawn_scenario) in enumerate(zip(drawn, scenarios, strict=True)):
                robots = [b for b, (i, _, _) in enumerate(runs) if i == index]
                part = Batch(
                    network,
                    forgetting,
                    [(runs[b][1], runs[b][2]) for b in robots],
                    _robots(recording, robots),
                )
                results[index].rows.setdefault(network, []).extend(rows_of(part, drawn_scenario))
                if on_batch is not None:
                    on_batch(part, drawn_scenario, draw)
    for result in results:
        for network in networks:
            result.rows[network].sort(key=_row_order)
    return results


def _robots(recording: Recording, robots: Sequence[int]) -> Recording:
    """The part of ``recording`` of the robots ``robots`` (in that order)."""
    start, stop = robots[0], robots[-1] + 1
    if list(robots) != list(range(start, stop)):
        raise ValueError("a draw's robots are contiguous in its batch")
    fields = {name: value[:, start:stop] for name, value in vars(recording).items()}
    return replace(recording, **fields)


def _row_order(row: Row) -> tuple[int, int, int, bool]:
    return (row.experiment, row.forgetting != "on", row.stage, row.placement != "different")


def _label(row: Row) -> str:
    placed = f" {row.placement}" if row.placement else ""
    return f"{row.experiment}/{row.forgetting}/{row.stage} {row.stage_name}{placed}"


def _short(values: dict[str, float]) -> str:
    """A draw's values in a line: the scenario keys by their last part, the per-light offsets in full."""
    parts = []
    for key, value in sorted(values.items()):
        if key == "mirror":
            parts.append("mirrored" if value else "not mirrored")
        elif key.startswith("bearing_offset_deg."):
            continue
        else:
            name = key.split(".", 1)[1] if key.startswith(("world.", "timing.")) else key
            parts.append(f"{name} {value:.3g}")
    offsets = [f"{v:+.0f}" for k, v in sorted(values.items()) if k.startswith("bearing_offset_deg.")]
    if offsets:
        parts.append(f"offsets {' '.join(offsets)} deg")
    return ", ".join(parts)


def format_robustness(results: Sequence[DrawResult], networks: Sequence[str], worst: int = 5) -> str:
    """The report as text: per network the rows kept per draw, the whole-table fraction, the worst rows."""
    if not results:
        return "no draws"
    total = len(results[0].rows[networks[0]])
    lines = [f"rows (of {total}) matched in >= {GOAL:.0%} of the seeds, per draw {results[0].draw.index}..:"]
    for network in networks:
        kept = [result.kept(network) for result in results]
        whole = sum(k == total for k in kept)
        lines.append(
            f"{network:<7} {' '.join(f'{k:>2}' for k in kept)}   min {min(kept)}, whole table on "
            f"{whole} of {len(results)} draws ({whole / len(results):.2f})"
        )
    for network in networks:
        short = sorted(
            ((row.matched, result, row) for result in results for row in result.rows[network] if row.matched < GOAL),
            key=lambda item: (item[0], item[1].draw.index),
        )
        if not short:
            continue
        lines.append(f"{network}: worst rows")
        for matched, result, row in short[:worst]:
            lines.append(f"  {matched:.2f} {_label(row)}, draw {result.draw.index}: {_short(dict(result.draw.values))}")
    return "\n".join(lines)


def markdown_robustness(results: Sequence[DrawResult], networks: Sequence[str]) -> str:
    """The report as Markdown: per network and row the mean and the lowest rate over the draws and the
    draws on which it is kept; then the rows kept per draw and the whole-table fraction."""
    if not results:
        return ""
    first = results[0].rows[networks[0]]
    header = "| exp | forgetting | stage | placement | paper | " + " | ".join(networks) + " |"
    lines = [
        f"Per row: mean rate over the {len(results)} draws / lowest / draws kept (rate >= {GOAL:.2f}).",
        "",
        header,
        "|" + " --- |" * (5 + len(networks)),
    ]
    for k, row in enumerate(first):
        cells = []
        for network in networks:
            rates = [result.rows[network][k].matched for result in results]
            kept = sum(rate >= GOAL for rate in rates)
            cell = f"{sum(rates) / len(rates):.2f} / {min(rates):.2f} / {kept}"
            cells.append(cell if kept == len(rates) else f"**{cell}**")
        action = "turns towards it" if row.expected == "turn" else "does not respond"
        lines.append(
            f"| {row.experiment} | {row.forgetting} | {row.stage} {row.stage_name} | {row.placement or ''} | "
            f"{action} | " + " | ".join(cells) + " |"
        )
    lines += ["", "| network | rows kept per draw | fewest | whole table |", "| --- | --- | --- | --- |"]
    for network in networks:
        per_draw = [result.kept(network) for result in results]
        whole = sum(k == len(first) for k in per_draw)
        lines.append(
            f"| {network} | {' '.join(str(k) for k in per_draw)} | {min(per_draw)} | {whole} of {len(results)} |"
        )
    return "\n".join(lines)


def frames_of(scenario: Scenario, draws: Sequence[Draw]) -> int:
    """Frames one batch of ``draws`` runs for (the longest draw's duration), for a progress bar."""
    ends = [max(v.end for v in draw_scenario(scenario, draw).variants()) for draw in draws]
    return math.ceil(max(ends) / float(scenario.world["sample_period"]))
