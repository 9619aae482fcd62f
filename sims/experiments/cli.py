"""``neotaxis experiment``: the paper's experiments on the simulator.

::

    neotaxis experiment table1 [--network som|tkm|kmeans|gas|gwr|all] [--forgetting on|off|both] [--seeds N]
                               [--seed-start K] [--profile paper|default] [--scenario FILE]
                               [--config FILE.toml] [--set KEY=VALUE ...] [--json] [--plot DIR]
    neotaxis experiment patterns [--json]
    neotaxis experiment scan [--json]
    neotaxis experiment exposure [--json]
    neotaxis experiment robustness [--draws N] [--draw-start D] [--family-seed S] [--seeds M] [--seed-start K]
                                   [--network ...] [--json] [--markdown] [--plot DIR]

``table1``, ``patterns`` and ``scan`` are :mod:`~sims.experiments.table1`, :mod:`~sims.experiments.patterns`
and :mod:`~sims.experiments.scan`; ``exposure`` (:mod:`~sims.experiments.exposure`) measures what the
sensor that Table 1's ``same`` copies land on had seen of their kind, and what it made of them;
``robustness`` (:mod:`~sims.experiments.robustness`) runs Table 1 on ``--draws`` scenarios drawn from the
scenario's ``[family]`` (draws ``--draw-start`` on, of family seed ``--family-seed``), ``--seeds`` seeds
each, all in one batch per network and forgetting setting. All take the flags shown for ``table1``
(``patterns`` has no forgetting sweep: its scenario sets it). ``--markdown`` (``table1``,
``robustness``) prints the tables as Markdown on stdout, as the documentation shows them.

``--json`` prints only JSON on stdout (the human-readable table goes to stderr); a progress bar is
drawn on stderr when it is a terminal.

Settings (:mod:`sims.settings`) start from the ``--profile``'s; ``--config`` and ``--set`` change them:
``--set system.confirm=1`` or ``--set agent.settle=0`` one setting of the system or the agent,
``--set world.noise_lsb=2`` or ``--set timing.stage=12`` a value of the scenario (:mod:`sims.scenario`).
``system.network`` and ``system.forgetting``, when given, narrow the sweep as ``--network`` and
``--forgetting`` do (the flags win). Settings an experiment does not use (the daemon's and the link's,
``agent.turn_rate_dps``: the simulated robot turns at its own rate; for ``patterns``, the agent's and
``system.forgetting``: the robot stands still, and forgetting is the scenario's) are named on stderr.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import torch

from sims.experiments.runner import PROFILES, profile, progress
from sims.scenario import Scenario, load_scenario, tables
from sims.settings import (
    Settings,
    add_settings_flags,
    check_seed,
    network_choices,
    network_name,
    read_settings,
)

__all__ = ["configure", "run"]

#: The networks of ``--network all``: Table 1's three, and Grow When Required (the paper's proposed remedy).
TABLE_NETWORKS = ("som", "tkm", "kmeans", "gwr")
EXPERIMENTS = ("table1", "patterns", "scan", "exposure", "robustness")


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the flags of ``neotaxis experiment``."""
    parser.add_argument("which", choices=EXPERIMENTS, help="which experiment to run")
    parser.add_argument(
        "--network",
        choices=[*network_choices(), "all"],
        help="clustering network (all: som, tkm, kmeans and gwr; the default, unless system.network is set)",
    )
    parser.add_argument(
        "--forgetting", choices=("on", "off", "both"), help="(default both, unless system.forgetting is set)"
    )
    parser.add_argument("--seeds", type=int, default=20, help="seeds per row (default 20)")
    parser.add_argument(
        "--seed-start", type=int, default=0, metavar="K", help="the first seed (default 0): seeds K to K + N - 1"
    )
    parser.add_argument("--draws", type=int, default=20, help="robustness: scenarios drawn (default 20)")
    parser.add_argument("--draw-start", type=int, default=0, metavar="D", help="robustness: the first draw (default 0)")
    parser.add_argument("--family-seed", type=int, default=0, metavar="S", help="robustness: the family's seed (default 0)")
    parser.add_argument("--profile", default="default", choices=PROFILES)
    parser.add_argument("--scenario", type=Path, default=None, help="scenario TOML file")
    add_settings_flags(parser, scenario=True)
    parser.add_argument("--json", action="store_true", help="print JSON only on stdout")
    parser.add_argument(
        "--markdown", action="store_true", help="table1, robustness: print the tables as Markdown on stdout"
    )
    parser.add_argument("--plot", type=Path, default=None, metavar="DIR", help="write figures into DIR")


def run(args: argparse.Namespace) -> int:
    """Run the chosen experiment; returns the exit code (2 for bad settings).

    Runs with one torch thread: the batches are small tensors, for which intra-op threads only add
    overhead (on a busy 2-core machine two threads made the Table 1 sweep several times slower).
    """
    torch.set_num_threads(1)
    text = sys.stderr if args.json or args.markdown else sys.stdout
    try:
        if args.seeds < 1:
            raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
        check_seed(args.seed_start, "--seed-start")
        check_seed(args.seed_start + args.seeds - 1, "--seed-start + --seeds - 1")
        if args.draws < 1 or args.draw_start < 0:
            raise ValueError(f"need --draws >= 1 and --draw-start >= 0, got {args.draws} and {args.draw_start}")
        check_seed(args.family_seed, "--family-seed")
        if args.json and args.markdown:
            raise ValueError("--json and --markdown both print on stdout; choose one")
        name = "patterns" if args.which == "patterns" else "table1"
        resolved = read_settings(args, profile(args.profile), scenario_tables=list(tables(name)))
        settings = resolved.settings
        networks = _sweep(args.network, "system.network", resolved.given, settings.system.network)
        if networks == ["all"]:
            networks = list(TABLE_NETWORKS)
        forgettings = _sweep(args.forgetting, "system.forgetting", resolved.given, settings.system.forgetting)
        if forgettings == ["both"]:
            forgettings = ["on", "off"]
        scenario = load_scenario(args.scenario, resolved.scenario, name=name)
        _note_unused(args.which, resolved.given)
        output: Any = _run(args, scenario, [network_name(n) for n in networks], forgettings, settings, text)
    except (ValueError, TypeError) as error:
        print(f"neotaxis experiment: {error}", file=sys.stderr)
        return 2
    if args.json:
        json.dump(output, sys.stdout, indent=1)
        sys.stdout.write("\n")
    return 0


def _sweep(flag: str | None, key: str, given: Mapping[str, str], value: str | bool) -> list[str]:
    """What a sweep flag chose: the flag, else the setting ``key`` if it was given, else the flag's default."""
    if flag is not None:
        return [flag]
    if key in given:
        return [value if isinstance(value, str) else "on" if value else "off"]
    return ["all" if key == "system.network" else "both"]


def _note_unused(which: str, given: Mapping[str, str]) -> None:
    """Name on stderr the settings given that this experiment does not use."""
    unused = [k for k in given if k.partition(".")[0] in ("daemon", "link") or k == "agent.turn_rate_dps"]
    if which == "patterns":
        unused += [k for k in given if k.startswith("agent.") and k not in unused or k == "system.forgetting"]
    if unused:
        print(f"neotaxis experiment: not used by {which}: {', '.join(unused)}", file=sys.stderr)


def _run(
    args: argparse.Namespace,
    scenario: Scenario,
    networks: list[str],
    forgettings: list[str],
    settings: Settings,
    text: Any,
) -> Any:
    if args.which == "table1":
        from sims.experiments.table1 import Batch, format_rows, run_table1

        frame = _sweep_bar(_frames(scenario), len(networks) * len(forgettings), "table1")

        def batch(b: Batch) -> None:
            if args.plot is not None:
                from sims.experiments.plots import plot_batch

                for path in plot_batch(b, args.plot, threshold=settings.system.threshold):
                    print(f"wrote {path}", file=sys.stderr)

        rows = run_table1(
            scenario,
            networks,
            forgettings,
            args.seeds,
            seed_start=args.seed_start,
            settings=settings,
            on_batch=batch,
            on_frame=frame,
        )
        print(f"Table 1, profile {args.profile}, noise {scenario.noise_lsb} LSB, {_seeds(args)}", file=text)
        print(format_rows(rows), file=text)
        if args.markdown:
            from sims.experiments.table1 import SAME_SENSOR, markdown_rows

            print(markdown_rows(rows) + f"\n\n{SAME_SENSOR}")
        return [row.to_dict() for row in rows]
    if args.which == "robustness":
        return _robustness(args, scenario, networks, forgettings, settings, text)
    if args.which == "patterns":
        from sims.experiments.patterns import format_patterns, run_patterns

        total = len(networks) * len(scenario.timing["jitter"])
        bar = progress(total, "patterns")
        count = [0]

        def step() -> None:
            count[0] += 1
            bar(count[0])

        pattern_rows = run_patterns(
            scenario, networks, args.seeds, seed_start=args.seed_start, settings=settings, on_batch=step
        )
        print(format_patterns(pattern_rows), file=text)
        return [row.to_dict() for row in pattern_rows]
    if args.which == "exposure":
        from sims.experiments.exposure import format_exposure, run_exposure

        frame = _sweep_bar(_frames(scenario), len(networks) * len(forgettings), "exposure")
        exposure = run_exposure(
            scenario, networks, forgettings, args.seeds, seed_start=args.seed_start, settings=settings, on_frame=frame
        )
        print(format_exposure(exposure), file=text)
        return [row.to_dict() for row in exposure]
    from sims.experiments.scan import format_scan, run_scan, scan_scenario
    from sims.experiments.table1 import format_rows

    counts, fragile_rows = run_scan(
        scenario,
        networks,
        forgettings,
        args.seeds,
        seed_start=args.seed_start,
        settings=settings,
        on_frame=_sweep_bar(_frames(scan_scenario(scenario)), 2 * len(networks) * len(forgettings), "scan"),
    )
    print(format_scan(counts), file=text)
    print("Table 1's fragile rows with scan_on_novelty:", file=text)
    print(format_rows(fragile_rows), file=text)
    return {
        "already_seen": [c.to_dict() for c in counts],
        "fragile_rows": [r.to_dict() for r in fragile_rows],
    }


def _robustness(
    args: argparse.Namespace,
    scenario: Scenario,
    networks: list[str],
    forgettings: list[str],
    settings: Settings,
    text: Any,
) -> Any:
    from sims.experiments.robustness import (
        GOAL,
        family_of,
        format_robustness,
        frames_of,
        markdown_robustness,
        run_robustness,
    )
    from sims.experiments.table1 import Batch, rows_of
    from sims.family import Draw

    family = family_of(scenario)
    draws = [family.draw(k, args.family_seed) for k in range(args.draw_start, args.draw_start + args.draws)]
    worst: dict[tuple[str, str], tuple[int, Batch, int]] = {}

    def keep_worst(part: Batch, drawn: Scenario, draw: Draw) -> None:
        # the draw on which this network and forgetting setting kept the fewest rows, for its novelty traces
        rows = rows_of(part, drawn)
        short = sum(row.matched < GOAL for row in rows)
        key = (part.network, part.forgetting)
        if short and short > worst.get(key, (0, part, 0))[0]:
            worst[key] = (short, part, draw.index)

    results = run_robustness(
        scenario,
        networks,
        forgettings,
        args.draws,
        args.seeds,
        seed_start=args.seed_start,
        draw_start=args.draw_start,
        family_seed=args.family_seed,
        settings=settings,
        on_batch=keep_worst if args.plot is not None else None,
        on_frame=_sweep_bar(frames_of(scenario, draws), len(networks) * len(forgettings), "robustness"),
    )
    print(
        f"Table 1 over {args.draws} draws of the family (family seed {args.family_seed}, from draw "
        f"{args.draw_start}), profile {args.profile}, {_seeds(args)} a draw",
        file=text,
    )
    print(format_robustness(results, networks), file=text)
    if args.plot is not None:
        from sims.experiments.plots import plot_batch, plot_robustness

        paths = plot_robustness(results, networks, args.plot)
        for (network, forgetting), (_, part, index) in sorted(worst.items()):
            name = f"{network}_{forgetting}_draw{index}"
            paths += plot_batch(part, args.plot, threshold=settings.system.threshold, name=name)
        for path in paths:
            print(f"wrote {path}", file=sys.stderr)
    if args.markdown:
        print(markdown_robustness(results, networks))
    return [result.to_dict() for result in results]


def _seeds(args: argparse.Namespace) -> str:
    """The seeds run, as the table's title says them."""
    if args.seed_start == 0:
        return f"{args.seeds} seeds"
    return f"{args.seeds} seeds from {args.seed_start}"


def _frames(scenario: Scenario) -> int:
    """Frames one batch of the scenario's runs takes (for a progress bar)."""
    return round(max(v.end for v in scenario.variants()) / float(scenario.world["sample_period"]))


def _sweep_bar(frames: int, batches: int, label: str) -> Callable[[int], None]:
    """A progress callback over ``batches`` batches of ``frames`` frames, fed with each batch's frame count
    (which restarts with each batch)."""
    bar = progress(frames * batches, label)
    state = {"batch": 0, "last": 0}

    def on_frame(k: int) -> None:
        if k < state["last"]:
            state["batch"] += 1
        state["last"] = k
        bar(min(state["batch"] * frames + k, frames * batches))

    return on_frame
