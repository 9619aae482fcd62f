"""Figures of a Table 1 batch: trajectories like the paper's Figure 4 and novelty traces per sensor.

Needs matplotlib (the ``plot`` extra); drawn headless (Agg).

* ``trajectory_<network>_<forgetting>.png``: experiment 1 of one seed, one polar panel per stage, as
  Figure 4 (a)-(d): the robot turns in place, so its path is drawn as the true heading (angle) against
  the time since the stage's event (radius); the lights are stars at their bearings (filled while
  switched on), the stage's light in red.
* ``novelty_<network>_<forgetting>.png``: every run (variant) of one seed, novelty per sensor over
  time, with the stages as bands, the boredom threshold, and a tick where each comparator-driven turn
  started.
* ``robustness_<network>.png`` (:func:`plot_robustness`): Table 1 over the draws of a family, the
  fraction of seeds each row matched on each draw.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from sims.experiments.table1 import Batch

if TYPE_CHECKING:
    from sims.experiments.robustness import DrawResult

__all__ = ["plot_batch", "plot_robustness"]

_SENSORS = ("front", "left", "back", "right")


def plot_batch(
    batch: Batch, directory: Path, *, seed: int | None = None, threshold: float = 0.4, name: str = ""
) -> list[Path]:
    """Write the two figures of ``batch`` for ``seed`` (default: its lowest) into ``directory``, their file
    names ending in ``name`` (default: the network and forgetting setting); returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    directory.mkdir(parents=True, exist_ok=True)
    rec = batch.recording
    seeds = sorted({s for _, s in batch.runs})
    seed = seeds[0] if seed is None else seed
    robots = [(b, v) for b, (v, s) in enumerate(batch.runs) if s == seed]
    if not robots:
        raise ValueError(f"seed {seed} is not in this batch (seeds {seeds[0]}..{seeds[-1]})")
    tag = name or f"{batch.network}_{batch.forgetting}"
    written = []

    # Figure 4: experiment 1's stages as polar heading traces
    first = next(((b, v) for b, v in robots if v.experiment == 1), robots[0])
    b, variant = first
    stages = variant.stages
    fig = plt.figure(figsize=(3.2 * len(stages), 3.6))
    time = rec.time[:, b]
    for k, stage in enumerate(stages):
        ax = fig.add_subplot(1, len(stages), k + 1, projection="polar")
        end = stages[k + 1].time if k + 1 < len(stages) else float(time[-1])
        inside = (time >= stage.time) & (time < end)
        t = (time[inside] - stage.time).numpy()
        heading = rec.heading[inside, b].numpy()
        ax.plot(heading, t, ":", color="black", linewidth=1.5)
        if len(t):
            ax.plot([heading[0]], [t[0]], "o", color="grey")
            ax.plot([heading[-1]], [t[-1]], "o", color="black")
        at = int(inside.nonzero()[0, 0]) if bool(inside.any()) else 0
        for light in range(rec.offsets.shape[-1]):
            bearing = float(rec.offsets[at, b, light] + rec.heading[at, b])
            on = bool(rec.lit[at : at + 20, b, light].any())
            colour = "red" if light == stage.light else "goldenrod"
            ax.plot(
                [bearing],
                [max(float(t[-1]) if len(t) else 1.0, 1.0)],
                "*",
                markersize=14,
                color=colour,
                fillstyle="full" if on else "none",
            )
        ax.set_title(f"({chr(97 + k)}) {stage.name}", fontsize=9)
        ax.set_yticklabels([])
    fig.suptitle(
        f"{batch.network}, forgetting {batch.forgetting}, seed {seed}: heading (angle) "
        "against seconds since the event (radius)",
        fontsize=9,
    )
    fig.tight_layout()
    path = directory / f"trajectory_{tag}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)

    # novelty per sensor for every variant of this seed
    fig, axes = plt.subplots(len(robots), 1, figsize=(11, 2.2 * len(robots)), sharex=True, squeeze=False)
    for ax, (b, variant) in zip(axes[:, 0], robots, strict=True):
        t = rec.time[:, b].numpy()
        for s in range(rec.novelty.shape[-1]):
            name = _SENSORS[s] if s < len(_SENSORS) else f"sensor {s}"
            ax.plot(t, rec.novelty[:, b, s].numpy(), linewidth=0.8, label=name)
        ax.axhline(threshold, color="black", linestyle="--", linewidth=0.6)
        for k, stage in enumerate(variant.stages):
            end = variant.stages[k + 1].time if k + 1 < len(variant.stages) else variant.end
            ax.axvspan(stage.time, end, color="grey" if k % 2 else "white", alpha=0.12)
            ax.text(stage.time, 1.02, f"{stage.number} {stage.name}", fontsize=7)
        for when in t[(rec.turn[:, b] != 0).numpy()]:
            ax.axvline(when, color="red", linewidth=0.8)
        placement = f", {variant.placement}" if variant.placement else ""
        ax.set_ylabel(f"exp {variant.experiment}{placement}", fontsize=8)
        ax.set_ylim(-0.02, 1.12)
    axes[0, 0].legend(loc="center right", fontsize=7, ncol=4)
    axes[-1, 0].set_xlabel("robot time (s); red: comparator-driven turns; dashed: boredom threshold")
    fig.suptitle(
        f"novelty per sensor, {batch.network}, forgetting {batch.forgetting}, seed {seed}", fontsize=9
    )
    fig.tight_layout()
    path = directory / f"novelty_{tag}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)
    return written


def plot_robustness(results: Sequence[DrawResult], networks: Sequence[str], directory: Path) -> list[Path]:
    """Write, per network, the fraction of seeds each row of Table 1 matched on each draw (a map of rows
    against draws, the rows below 0.90 marked) into ``directory``; returns the paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for network in networks:
        rows = results[0].rows[network]
        rates = [[result.rows[network][k].matched for result in results] for k in range(len(rows))]
        fig, ax = plt.subplots(figsize=(4.5 + 0.32 * len(results), 0.9 + 0.26 * len(rows)))
        ax.imshow(rates, vmin=0.0, vmax=1.0, cmap="RdYlGn", aspect="auto")
        for k, per_draw in enumerate(rates):
            for d, rate in enumerate(per_draw):
                if rate < 0.9:
                    ax.text(d, k, f"{rate:.1f}", ha="center", va="center", fontsize=6)
        labels = [
            f"{r.experiment}/{r.forgetting} {r.stage} {r.stage_name}{' ' + r.placement if r.placement else ''}"
            for r in rows
        ]
        ax.set_yticks(range(len(rows)), labels, fontsize=7)
        ax.set_xticks(range(len(results)), [str(r.draw.index) for r in results], fontsize=7)
        ax.set_xlabel("draw of the family")
        kept = sum(all(row.matched >= 0.9 for row in result.rows[network]) for result in results)
        ax.set_title(f"{network}: fraction of seeds matched; whole table on {kept} of {len(results)} draws", fontsize=9)
        fig.tight_layout()
        path = directory / f"robustness_{network}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written
