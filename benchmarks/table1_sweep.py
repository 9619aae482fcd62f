"""Wall time of the whole Table 1 sweep: every network of ``--network all``, both forgetting settings, 20 seeds.

Each network and forgetting setting is one batch of B = 5 runs x 20 seeds = 100 simulated robots
(400 novelty filters in one tensor), stepped together for the scenario's 43 simulated seconds (860
frames). Run with ``python -m benchmarks table1_sweep``. The tensors are small (400 x 12 x 6), so
intra-op threads only add overhead: one thread is the default, as in ``neotaxis experiment``; on a busy
machine two threads were several times slower (``--threads 2``).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

import torch

from sims.experiments.cli import TABLE_NETWORKS
from sims.experiments.runner import profile
from sims.experiments.table1 import run_table1
from sims.scenario import load_scenario


def main(argv: Sequence[str]) -> None:
    parser = argparse.ArgumentParser(prog="python -m benchmarks table1_sweep", description=__doc__)
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--profile", default="default", choices=("default", "paper"))
    args = parser.parse_args(list(argv))
    torch.set_num_threads(args.threads)
    scenario = load_scenario()
    start = time.perf_counter()
    rows = run_table1(scenario, list(TABLE_NETWORKS), ["on", "off"], args.seeds, settings=profile(args.profile))
    wall = time.perf_counter() - start
    robots = len(scenario.variants()) * args.seeds
    batches = 2 * len(TABLE_NETWORKS)
    print(
        f"table1 sweep, profile {args.profile}: {len(TABLE_NETWORKS)} networks ({', '.join(TABLE_NETWORKS)}) x 2 "
        f"forgetting settings, {args.seeds} seeds, {robots} robots per batch, {torch.get_num_threads()} threads"
    )
    print(f"  wall time {wall:.1f} s for {len(rows)} rows ({wall / batches:.1f} s per batch)")


if __name__ == "__main__":
    main(__import__("sys").argv[1:])
