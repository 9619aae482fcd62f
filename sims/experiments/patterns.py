"""The pattern experiment (the paper's section 4.1): do the networks tell flash patterns apart?

The robot stands still facing one light that shows the patterns of ``[patterns].sequence`` in turn
(short-short-long-long, short-long-short-long...), each for ``segment`` seconds after a dark lead-in.
A segment's pattern is *new* at its first showing after another pattern has been learned (the first
segment, which follows darkness, is not counted) and *familiar* at any later showing. It is *called
novel* when the comparator picks the sensor facing the light within ``window`` seconds of the
segment's start; the latency is the number of frames from the segment's start to that decision.

Reported per network and sampling jitter: the fraction of familiar showings called novel (false
alarms), the fraction of new showings called novel (detections), and the mean latency of detections.
Whether the TKM and K-means beat the SOM is whatever comes out.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import torch

from neotorch.neotaxis import Neotaxis
from sims.experiments.runner import for_batch, profile
from sims.lights import LightSpec, pattern_durations
from sims.scenario import Scenario
from sims.settings import Settings

__all__ = ["PatternRow", "format_patterns", "pattern_lights", "run_patterns"]


@dataclass(frozen=True)
class PatternRow:
    """One network at one jitter setting."""

    network: str
    jitter_s: float
    familiar_called_novel: float
    new_called_novel: float
    latency_cycles: float | None
    seeds: int

    def to_dict(self) -> dict[str, Any]:
        """The row as plain data."""
        return asdict(self)


def _segments(scenario: Scenario) -> list[tuple[str, float, bool | None]]:
    """``(code name, start time, new?)`` per segment; ``new`` is None for the first (after darkness)."""
    timing, spec = scenario.timing, scenario.data["patterns"]
    lead_in, segment = float(timing["lead_in"]), float(timing["segment"])
    seen: set[str] = set()
    result: list[tuple[str, float, bool | None]] = []
    for k, name in enumerate(spec["sequence"]):
        if name not in spec["codes"]:
            raise ValueError(f"pattern {name!r} in sequence has no code; codes: {', '.join(spec['codes'])}")
        result.append((name, lead_in + k * segment, None if k == 0 else name not in seen))
        seen.add(name)
    return result


def pattern_lights(scenario: Scenario) -> list[LightSpec]:
    """The pattern scenario's lights: one patterned light per code, on during that code's segments.

    Every light is at bearing 0, facing the front sensor of a robot that stands still (the experiment drives
    the system only: the front sensor's decisions are its calls of "novel").
    """
    spec, world = scenario.data["patterns"], scenario.world
    segment = float(scenario.timing["segment"])
    lights = []
    for name, code in spec["codes"].items():
        schedule = tuple((start, start + segment) for n, start, _ in _segments(scenario) if n == name)
        if not schedule:
            continue
        durations = pattern_durations(
            code, short=float(spec["short"]), long=float(spec["long"]), gap=float(spec["gap"])
        )
        lights.append(
            LightSpec(
                kind="pattern",
                pattern=durations,
                bearing_deg=0.0,
                distance=float(world["distance"]),
                intensity=float(world["intensity"]),
                schedule=schedule,
                name=name,
            )
        )
    return lights


def run_patterns(
    scenario: Scenario,
    networks: Sequence[str],
    seeds: int,
    *,
    seed_start: int = 0,
    settings: Settings | None = None,
    on_batch: Callable[[], None] | None = None,
) -> list[PatternRow]:
    """The pattern table for ``networks``, ``seeds`` seeds per network and jitter setting, from
    ``seed_start`` on.

    The system's settings are those of ``settings`` (default: the default
    :func:`~sims.experiments.runner.profile`) with the network and the scenario's ``timing.forgetting``;
    the robot stands still, so the agent's settings play no part.
    """
    base = settings if settings is not None else profile("default")
    segments = _segments(scenario)
    lights = pattern_lights(scenario)
    window = float(scenario.timing["window"])
    duration = segments[-1][1] + float(scenario.timing["segment"])
    forgetting = bool(scenario.timing["forgetting"])
    robots = list(range(seed_start, seed_start + seeds))
    rows = []
    for network in networks:
        for jitter in scenario.timing["jitter"]:
            world_data = dict(scenario.data, world={**scenario.world, "sample_jitter": float(jitter)})
            world = Scenario(world_data, scenario.source).make_world([lights] * seeds, robots)
            config = for_batch(base, network, forgetting).system
            neotaxis = Neotaxis(seeds, world.sensors, config, seeds=robots)
            times, called = [], []
            while True:
                frame = world.sample()
                step = neotaxis(frame.readings)
                times.append(frame.timestamp)
                called.append(step.decision == 0)
                if float(frame.timestamp.min()) >= duration:
                    break
            time, novel = torch.stack(times), torch.stack(called)
            familiar_hits, new_hits, familiar_n, new_n, latencies = 0, 0, 0, 0, []
            for _, start, is_new in segments:
                if is_new is None:
                    continue
                for b in range(seeds):
                    inside = (time[:, b] >= start) & (time[:, b] < start + window)
                    hits = (inside & novel[:, b]).nonzero().flatten()
                    first = (time[:, b] >= start).nonzero()[0, 0]
                    if is_new:
                        new_n += 1
                        new_hits += int(hits.numel() > 0)
                        if hits.numel():
                            latencies.append(int(hits[0] - first))
                    else:
                        familiar_n += 1
                        familiar_hits += int(hits.numel() > 0)
            rows.append(
                PatternRow(
                    network=network,
                    jitter_s=float(jitter),
                    familiar_called_novel=familiar_hits / max(familiar_n, 1),
                    new_called_novel=new_hits / max(new_n, 1),
                    latency_cycles=sum(latencies) / len(latencies) if latencies else None,
                    seeds=seeds,
                )
            )
            if on_batch is not None:
                on_batch()
    return rows


def format_patterns(rows: Sequence[PatternRow]) -> str:
    """The pattern table as text."""
    header = (
        f"{'network':<8} {'jitter':>7} {'familiar called novel':>22} {'new called novel':>17} {'latency':>8}"
    )
    lines = [header, "-" * len(header)]
    for r in rows:
        latency = "-" if r.latency_cycles is None else f"{r.latency_cycles:.1f}"
        lines.append(
            f"{r.network:<8} {r.jitter_s * 1000:>5.0f}ms {r.familiar_called_novel:>22.2f} "
            f"{r.new_called_novel:>17.2f} {latency:>8}"
        )
    return "\n".join(lines)
