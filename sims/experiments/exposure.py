"""What the "same" sensor knew when Table 1's second copy arrived: the exposure behind the ``same`` rows.

In the ``placement = "same"`` runs of Experiments 2 and 3 the stage-3 light lands on the sensor that has
already seen a light of its kind (the *first copy*: the earlier stage's light of the same kind, slow
flashing in Experiment 2, constant in Experiment 3). Whether the robot turns to it depends on what that
sensor's filter learned of the first copy and kept. From the recording of every such run (one batch of
Table 1 per network and forgetting setting, :func:`~sims.experiments.table1.run_table1`):

* *frames seen*: frames from the first copy's event to the stage-3 event in which the first copy lay
  within the sensor's half width (where its lobe falls to one half: 33 degrees with the shipped
  ``lobe_exponent`` of 4) while the robot stood (not turning): how long that sensor's filter watched it;
* *novelty*: that sensor's novelty over the ``system.span`` frames (the evidence span) from the
  stage-3 event on: its mean over the runs, and the mean over the runs of each run's minimum;
* *novel frames*: how many of those frames were above the boredom threshold (the median over the runs).

Reported per network, forgetting setting and experiment, with the run count. ``neotaxis experiment
exposure`` prints the table (``--json``: one object per row, the fields of :class:`ExposureRow`).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass

from neotorch.angles import wrap_angle
from neotorch.neotaxis.agent import TURN
from sims.experiments.table1 import Batch, run_table1
from sims.lights import LightSpec
from sims.scenario import Scenario, Variant
from sims.sensors import LightSensors
from sims.settings import Settings

__all__ = ["ExposureRow", "format_exposure", "run_exposure"]


@dataclass(frozen=True)
class ExposureRow:
    """The exposure of the same sensor in one experiment's ``same`` runs, for one network and forgetting setting."""

    network: str
    forgetting: str
    experiment: int
    sensor: int
    runs: int
    frames_seen_median: float
    frames_seen_min: int
    frames_seen_max: int
    novelty_mean: float
    novelty_min_mean: float
    novel_frames_median: float
    span: int

    def to_dict(self) -> dict[str, object]:
        """The row as plain data."""
        return asdict(self)


def _look(light: LightSpec) -> tuple[object, ...]:
    """What a sensor sees of a light, wherever it stands: its kind, timing and brightness."""
    return (light.kind, light.period, light.duty, light.pattern, light.phase, light.intensity)


def _first_copy(variant: Variant) -> int:
    """The index of the stage whose light is the first copy of the last stage's (the placed copy's) stimulus."""
    copy = variant.lights[variant.stages[-1].light]
    for k, stage in enumerate(variant.stages[:-1]):
        if stage.switch == "on" and _look(variant.lights[stage.light]) == _look(copy):
            return k
    raise ValueError(f"experiment {variant.experiment}: no earlier stage shows a light like stage {len(variant.stages)}'s")


def _sensor(variant: Variant, bearings: Sequence[float]) -> int:
    """The sensor the placed copy lands on: the one whose bearing is nearest to its placement."""
    angle = float(variant.lights[variant.stages[-1].light].relative_deg or 0.0)
    return min(range(len(bearings)), key=lambda s: abs(wrap_angle(angle - bearings[s], 360.0)))


def exposure_rows(batch: Batch, scenario: Scenario, settings: Settings) -> list[ExposureRow]:
    """The rows of one batch of Table 1 (one network and forgetting setting)."""
    rec = batch.recording
    sensors = LightSensors(lobe_exponent=float(scenario.world["lobe_exponent"]))
    half_width = math.acos(0.5 ** (1.0 / sensors.lobe_exponent))
    threshold, span = settings.system.threshold, settings.system.span
    per_experiment: dict[int, list[tuple[int, int, float, float, int]]] = {}
    for b, (variant, _) in enumerate(batch.runs):
        if variant.placement != "same":
            continue
        event, first = variant.stages[-1], variant.stages[_first_copy(variant)]
        sensor = _sensor(variant, sensors.bearings_deg)
        t = rec.time[:, b]
        facing = wrap_angle(rec.offsets[:, b, first.light] - math.radians(sensors.bearings_deg[sensor]))
        seen = (t >= first.time) & (t < event.time) & (facing.abs() < half_width) & (rec.mode[:, b] != TURN)
        after = rec.novelty[:, b, sensor][t >= event.time][:span]
        per_experiment.setdefault(variant.experiment, []).append(
            (sensor, int(seen.sum()), float(after.mean()), float(after.min()), int((after > threshold).sum()))
        )
    rows = []
    for experiment, runs in sorted(per_experiment.items()):
        sensor_of, frames, mean, low, novel = zip(*runs, strict=True)
        rows.append(
            ExposureRow(
                network=batch.network,
                forgetting=batch.forgetting,
                experiment=experiment,
                sensor=sensor_of[0],
                runs=len(runs),
                frames_seen_median=float(statistics.median(frames)),
                frames_seen_min=min(frames),
                frames_seen_max=max(frames),
                novelty_mean=statistics.mean(mean),
                novelty_min_mean=statistics.mean(low),
                novel_frames_median=float(statistics.median(novel)),
                span=span,
            )
        )
    return rows


def run_exposure(
    scenario: Scenario,
    networks: Sequence[str],
    forgettings: Sequence[str],
    seeds: int,
    *,
    seed_start: int = 0,
    settings: Settings,
    on_frame: Callable[[int], None] | None = None,
) -> list[ExposureRow]:
    """The exposure rows for ``networks`` x ``forgettings``, ``seeds`` seeds each (Table 1's runs)."""
    rows: list[ExposureRow] = []

    def collect(batch: Batch) -> None:
        rows.extend(exposure_rows(batch, scenario, settings))

    run_table1(
        scenario,
        networks,
        forgettings,
        seeds,
        seed_start=seed_start,
        settings=settings,
        on_batch=collect,
        on_frame=on_frame,
    )
    return rows


def format_exposure(rows: Sequence[ExposureRow]) -> str:
    """The exposure table as text."""
    header = (
        f"{'network':<8} {'forget':>6} {'exp':>3} {'sensor':>6} {'runs':>4} {'frames seen (range)':>20} "
        f"{'novelty mean':>12} {'per-run min':>11} {'novel frames':>12}"
    )
    lines = [header, "-" * len(header)]
    for r in rows:
        seen = f"{r.frames_seen_median:g} ({r.frames_seen_min}-{r.frames_seen_max})"
        lines.append(
            f"{r.network:<8} {r.forgetting:>6} {r.experiment:>3} {r.sensor:>6} {r.runs:>4} {seen:>20} "
            f"{r.novelty_mean:>12.2f} {r.novelty_min_mean:>11.2f} {f'{r.novel_frames_median:g} of {r.span}':>12}"
        )
    return "\n".join(lines)
