"""``neotaxis experiment``: the paper's experiments on the simulator.

::

    neotaxis experiment table1 [--network som|tkm|kmeans|gas|gwr|all] [--forgetting on|off|both] [--seeds N]
                               [--profile paper|default] [--scenario FILE] [--set key=value] [--json] [--plot DIR]
    neotaxis experiment patterns [--json]
    neotaxis experiment scan [--json]

``--json`` prints only JSON on stdout (the human-readable table goes to stderr); a progress bar is
drawn on stderr when it is a terminal. ``--set`` is repeatable: ``world.noise_lsb=2`` changes the
scenario, ``system.confirm=1`` or ``agent.settle=0`` one setting of the system or the agent.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch

from neotorch.neotaxis import NETWORKS
from sims.experiments.runner import PROFILES, progress, split_overrides
from sims.experiments.scenario import Scenario, load_scenario

__all__ = ["configure", "run"]

#: The networks of ``--network all``: Table 1's three, and Grow When Required (the paper's proposed remedy).
TABLE_NETWORKS = ("som", "tkm", "kmeans", "gwr")
EXPERIMENTS = ("table1", "patterns", "scan")


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the flags of ``neotaxis experiment``."""
    parser.add_argument("which", choices=EXPERIMENTS, help="which experiment to run")
    parser.add_argument(
        "--network",
        default="all",
        choices=[*NETWORKS, "all"],
        help="clustering network (all: som, tkm, kmeans and gwr)",
    )
    parser.add_argument("--forgetting", default="both", choices=("on", "off", "both"))
    parser.add_argument("--seeds", type=int, default=20, help="seeds per row (default 20)")
    parser.add_argument("--profile", default="default", choices=PROFILES)
    parser.add_argument("--scenario", type=Path, default=None, help="scenario TOML file")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario value, or system.KEY / agent.KEY; repeatable",
    )
    parser.add_argument("--json", action="store_true", help="print JSON only on stdout")
    parser.add_argument("--plot", type=Path, default=None, metavar="DIR", help="write figures into DIR")


def run(args: argparse.Namespace) -> int:
    """Run the chosen experiment; returns the exit code (2 for bad settings).

    Runs with one torch thread: the batches are small tensors, for which intra-op threads only add
    overhead (on a busy 2-core machine two threads made the Table 1 sweep several times slower).
    """
    torch.set_num_threads(1)
    text = sys.stderr if args.json else sys.stdout
    try:
        if args.seeds < 1:
            raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
        networks = list(TABLE_NETWORKS) if args.network == "all" else [args.network]
        forgettings = ["on", "off"] if args.forgetting == "both" else [args.forgetting]
        scenario_overrides, system, agent = split_overrides(args.overrides)
        name = "patterns" if args.which == "patterns" else "table1"
        scenario = load_scenario(args.scenario, scenario_overrides, name=name)
        output: Any = _run(args, scenario, networks, forgettings, system, agent, text)
    except (ValueError, TypeError) as error:
        print(f"neotaxis experiment: {error}", file=sys.stderr)
        return 2
    if args.json:
        json.dump(output, sys.stdout, indent=1)
        sys.stdout.write("\n")
    return 0


def _run(
    args: argparse.Namespace,
    scenario: Scenario,
    networks: list[str],
    forgettings: list[str],
    system: dict[str, Any],
    agent: dict[str, Any],
    text: Any,
) -> Any:
    if args.which == "table1":
        from sims.experiments.table1 import Batch, format_rows, run_table1

        frame = _sweep_bar(scenario, len(networks) * len(forgettings), "table1")

        def batch(b: Batch) -> None:
            if args.plot is not None:
                from sims.experiments.plots import plot_batch

                for path in plot_batch(b, args.plot, threshold=settings_threshold(args.profile, system)):
                    print(f"wrote {path}", file=sys.stderr)

        rows = run_table1(
            scenario,
            networks,
            forgettings,
            args.seeds,
            profile=args.profile,
            system=system,
            agent=agent,
            on_batch=batch,
            on_frame=frame,
        )
        print(
            f"Table 1, profile {args.profile}, noise {scenario.noise_lsb} LSB, {args.seeds} seeds", file=text
        )
        print(format_rows(rows), file=text)
        return [row.to_dict() for row in rows]
    if args.which == "patterns":
        from sims.experiments.patterns import format_patterns, run_patterns

        total = len(networks) * len(scenario.timing["jitter"])
        bar = progress(total, "patterns")
        count = [0]

        def step() -> None:
            count[0] += 1
            bar(count[0])

        pattern_rows = run_patterns(
            scenario, networks, args.seeds, profile=args.profile, system=system, on_batch=step
        )
        print(format_patterns(pattern_rows), file=text)
        return [row.to_dict() for row in pattern_rows]
    from sims.experiments.scan import format_scan, run_scan, scan_scenario
    from sims.experiments.table1 import format_rows

    counts, fragile_rows = run_scan(
        scenario,
        networks,
        forgettings,
        args.seeds,
        profile=args.profile,
        system=system,
        agent=agent,
        on_frame=_sweep_bar(scan_scenario(scenario), 2 * len(networks) * len(forgettings), "scan"),
    )
    print(format_scan(counts), file=text)
    print("Table 1's fragile rows with scan_on_novelty:", file=text)
    print(format_rows(fragile_rows), file=text)
    return {
        "already_seen": [c.to_dict() for c in counts],
        "fragile_rows": [r.to_dict() for r in fragile_rows],
    }


def _sweep_bar(scenario: Scenario, batches: int, label: str) -> Callable[[int], None]:
    """A progress callback over ``batches`` batches, fed with each batch's frame count (which restarts)."""
    frames = round(max(v.end for v in scenario.variants()) / float(scenario.world["sample_period"]))
    bar = progress(frames * batches, label)
    state = {"batch": 0, "last": 0}

    def on_frame(k: int) -> None:
        if k < state["last"]:
            state["batch"] += 1
        state["last"] = k
        bar(min(state["batch"] * frames + k, frames * batches))

    return on_frame


def settings_threshold(profile: str, system: dict[str, Any]) -> float:
    """The boredom threshold the run uses (for the plots)."""
    from sims.experiments.runner import settings

    return settings(profile, "som", True, system=system).system.threshold
