"""What the "same" sensor knew when Table 1's second copy arrived (the README's exposure table).

For every ``placement = "same"`` run of ``sims/scenarios/table1.toml`` (experiments 2 and 3, stage 3),
from the recording of the simulated robot:

* *frames seen*: frames before the stage 3 event in which the first copy of the stimulus (experiment 2:
  light B, slow flash; experiment 3: light A, constant) lay within the left sensor's half width (33
  degrees) while the robot stood (not turning): how long that sensor's filter watched it;
* *novelty*: the left sensor's novelty (the twin-merged efficacy of the winning units) over the 16
  frames after the second copy switches on: its mean, and the mean over seeds of the per-seed minimum;
* *novel frames*: how many of those 16 frames were above the boredom threshold.

Usage (from the repository root)::

    .venv/bin/python docs/results/same_sensor_exposure.py som tkm kmeans gwr [--set KEY=VALUE ...]
"""

from __future__ import annotations

import argparse
import math
import statistics

import torch

from neotorch.neotaxis import NeotaxisConfig
from neotorch.neotaxis.agent import TURN
from sims.experiments.runner import split_overrides
from sims.experiments.scenario import load_scenario
from sims.experiments.table1 import Batch, run_table1

#: experiment -> index of the stage whose light is the first copy of stage 3's stimulus
FIRST_COPY = {2: 1, 3: 0}
#: the sensor the "same" copy lands on (left, +90 degrees) and its half width
SENSOR, BEARING, HALF_WIDTH = 1, math.pi / 2, math.radians(33.0)
#: frames after the copy switches on over which its novelty is summarised (the evidence span)
SPAN = 16


def summarise(batch: Batch, threshold: float) -> list[str]:
    """One line per experiment: the exposure of the same sensor over the seeds of ``batch``."""
    rec = batch.recording
    per_experiment: dict[int, list[tuple[int, float, float, int]]] = {}
    for b, (variant, _) in enumerate(batch.runs):
        if variant.placement != "same":
            continue
        event, first = variant.stages[2], variant.stages[FIRST_COPY[variant.experiment]]
        t = rec.time[:, b]
        off = torch.remainder(rec.offsets[:, b, first.light] - BEARING + math.pi, 2 * math.pi) - math.pi
        seen = (t >= first.time) & (t < event.time) & (off.abs() < HALF_WIDTH) & (rec.mode[:, b] != TURN)
        after = rec.novelty[:, b, SENSOR][t >= event.time][:SPAN]
        per_experiment.setdefault(variant.experiment, []).append(
            (int(seen.sum()), float(after.mean()), float(after.min()), int((after > threshold).sum()))
        )
    lines = []
    for experiment, runs in sorted(per_experiment.items()):
        frames, mean, low, novel = zip(*runs, strict=True)
        lines.append(
            f"{batch.network:<7} forgetting {batch.forgetting:<3} exp {experiment}: frames seen median "
            f"{statistics.median(frames):g} (range {min(frames)}-{max(frames)}); novelty mean "
            f"{statistics.mean(mean):.2f} (per-seed minimum {statistics.mean(low):.2f}); novel frames of "
            f"{SPAN}: median {statistics.median(novel):g}"
        )
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("networks", nargs="*", default=["som", "tkm", "kmeans", "gwr"])
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--seeds", type=int, default=20)
    args = parser.parse_args()
    scenario_overrides, system, agent = split_overrides(args.set)
    scenario = load_scenario(overrides=scenario_overrides)
    torch.set_num_threads(1)
    lines: list[str] = []
    threshold = float(system.get("threshold", NeotaxisConfig().threshold))
    run_table1(
        scenario,
        args.networks,
        ["on", "off"],
        args.seeds,
        system=system,
        agent=agent,
        on_batch=lambda batch: lines.extend(summarise(batch, threshold)),
    )
    print("\n".join(lines))


if __name__ == "__main__":
    main()
