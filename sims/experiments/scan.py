"""The scan experiment: does ``scan_on_novelty`` (the paper's fix) stop turns towards known stimuli?

Every run of the Table 1 scenario is made with the scan off and on (otherwise the same settings;
stages are lengthened to ``timing.scan_stage`` seconds for both, so that a scan of four quarter turns and
pauses fits inside a stage). A comparator-driven turn is a *turn towards an already-seen stimulus*
when it ends facing (within the tolerance) a light that the robot has already faced at the end of an
earlier comparator-driven turn since that light's last switching event: attention that moves back to
something it has dealt with. Reported per network and forgetting setting: the mean number of such
turns per run, and the rows of Table 1's fragile families ("constant off" without forgetting, and
``placement = "same"``) with the scan on.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

from sims.experiments.runner import profile
from sims.experiments.scoring import Turn, turns_of
from sims.experiments.table1 import Batch, Row, run_table1
from sims.scenario import Scenario, Variant, apply_overrides
from sims.settings import Settings

__all__ = ["ScanRow", "already_seen", "format_scan", "fragile", "run_scan", "scan_scenario"]


@dataclass(frozen=True)
class ScanRow:
    """Turns towards already-seen stimuli per run, for one network, forgetting and scan setting."""

    network: str
    forgetting: str
    scan_on_novelty: bool
    already_seen_per_run: float
    turns_per_run: float
    runs: int

    def to_dict(self) -> dict[str, Any]:
        """The row as plain data."""
        return asdict(self)


def already_seen(turns: Sequence[Turn], variant: Variant, tolerance_deg: float) -> int:
    """How many of one robot's comparator-driven turns end facing a light it has already faced since
    that light's last switching event.

    >>> from sims.scenario import Stage
    >>> v = Variant(1, None, (), (Stage(1, "Constant On", 0, "on", 3.0, {}),), 13.0)
    >>> already_seen([Turn(3.5, 4.0, (0.0,)), Turn(6.0, 6.5, (1.5,)), Turn(8.0, 8.5, (0.1,))], v, 45.0)
    1
    """
    tolerance = math.radians(tolerance_deg)
    faced: dict[int, float] = {}
    count = 0
    for turn in sorted(turns, key=lambda t: t.start):
        for light, offset in enumerate(turn.offsets):
            if abs(offset) > tolerance:
                continue
            events = [s.time for s in variant.stages if s.light == light and s.time <= turn.start]
            last = max(events, default=-math.inf)
            if light in faced and faced[light] >= last:
                count += 1
            faced[light] = turn.end
    return count


def fragile(rows: Sequence[Row]) -> list[Row]:
    """Table 1's fragile rows: "constant off" without forgetting, and every ``placement = "same"``."""
    return [
        row
        for row in rows
        if row.placement == "same" or (row.forgetting == "off" and row.stage_name == "Constant Off")
    ]


def scan_scenario(scenario: Scenario) -> Scenario:
    """The scenario with stages of ``timing.scan_stage`` seconds, so that a scan fits in a stage."""
    stage = scenario.timing["scan_stage"]
    return Scenario(apply_overrides(scenario.data, [f"timing.stage={stage}"]), scenario.source)


def run_scan(
    scenario: Scenario,
    networks: Sequence[str],
    forgettings: Sequence[str],
    seeds: int,
    *,
    seed_start: int = 0,
    settings: Settings | None = None,
    on_frame: Callable[[int], None] | None = None,
) -> tuple[list[ScanRow], list[Row]]:
    """Scan off and on; returns the already-seen counts and the fragile rows with the scan on.

    Both run with stages of ``timing.scan_stage`` seconds, with ``settings`` (default: the default
    :func:`~sims.experiments.runner.profile`) and the agent's ``scan_on_novelty`` off and on.
    """
    base = settings if settings is not None else profile("default")
    scenario = scan_scenario(scenario)
    tolerance = float(scenario.timing["tolerance_deg"])
    counts: list[ScanRow] = []
    scanned_rows: list[Row] = []
    for scan in (False, True):

        def count(batch: Batch, scan: bool = scan) -> None:
            rec = batch.recording
            turns = turns_of(rec.time, rec.turn != 0, rec.turn_done, rec.offsets)
            seen = [already_seen(turns[b], variant, tolerance) for b, (variant, _) in enumerate(batch.runs)]
            counts.append(
                ScanRow(
                    batch.network,
                    batch.forgetting,
                    scan,
                    sum(seen) / len(seen),
                    sum(len(t) for t in turns) / len(turns),
                    len(seen),
                )
            )

        rows = run_table1(
            scenario,
            networks,
            forgettings,
            seeds,
            seed_start=seed_start,
            settings=replace(base, agent=replace(base.agent, scan_on_novelty=scan)),
            on_batch=count,
            on_frame=on_frame,
        )
        if scan:
            scanned_rows = fragile(rows)
    return counts, scanned_rows


def format_scan(counts: Sequence[ScanRow]) -> str:
    """The already-seen table as text."""
    header = f"{'network':<8} {'forget':>6} {'scan':>5} {'already-seen turns/run':>23} {'turns/run':>10}"
    lines = [header, "-" * len(header)]
    for r in counts:
        lines.append(
            f"{r.network:<8} {r.forgetting:>6} {'on' if r.scan_on_novelty else 'off':>5} "
            f"{r.already_seen_per_run:>23.2f} {r.turns_per_run:>10.2f}"
        )
    return "\n".join(lines)
