"""Benchmark 5, the simulator: batched robot-steps per second of the whole neotaxis loop.

``B`` simulated robots (the Table 1 scenario's worlds, robot ``b`` in variant ``b mod 5`` with seed ``b``),
each with the neotaxis system (four lag vectors and ring-SOM filters, the comparator) and the agent, run the
loop the experiments run: ``robot.read()``, ``agent.step(frame)``, ``robot.drive(wheels)``. Reported: robot-steps
(one robot, one frame) per second of wall time, and the time per frame split between the simulator (read and
drive) and the agent. The simulator and the agent are the experiments' own code (``sims``, ``neotorch.neotaxis.agent``);
nothing here has a NumPy twin, so there is no reference check, only the loop's cost.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Sequence
from dataclasses import replace

import torch

from benchmarks.report import Result
from neotorch.neotaxis import Neotaxis
from neotorch.neotaxis.agent import Agent
from sims import SimRobot
from sims.experiments.runner import for_batch, profile
from sims.scenario import load_scenario


def loop_seconds(batch: int, frames: int, warmup: int = 20) -> tuple[float, float]:
    """Median wall seconds per frame of ``batch`` robots: ``(simulator, agent)``."""
    scenario = load_scenario()
    variants = scenario.variants()
    seeds = list(range(batch))
    world = scenario.make_world([variants[b % len(variants)].lights for b in seeds], seeds)
    robot = SimRobot(world)
    config = for_batch(profile("default"), "som", True)
    system = Neotaxis(robot.batch_size, robot.sensors, config.system, seeds=seeds)
    agent = Agent(system, robot.sensor_bearings,
                  replace(config.agent, turn_rate_dps=math.degrees(robot.turn_rate)))  # fmt: skip
    sim, think = [], []
    try:
        for k in range(warmup + frames):
            start = time.perf_counter()
            frame = robot.read()
            read = time.perf_counter()
            step = agent.step(frame)
            decided = time.perf_counter()
            robot.drive(step.wheels)
            end = time.perf_counter()
            if k >= warmup:
                sim.append(read - start + end - decided)
                think.append(decided - read)
    finally:
        robot.stop()
    sim.sort()
    think.sort()
    return sim[len(sim) // 2], think[len(think) // 2]


def run(quick: bool = False) -> Result:
    frames = 60 if quick else 200
    cases = [(1, 1), (100, 1), (1000, 1), (1000, 2)] if not quick else [(1, 1), (100, 1)]
    result = Result("neotaxis_loop", "the whole neotaxis loop (simulator + system + agent), B robots",
                    ["B", "threads", "robot-steps / s", "ms / frame", "simulator ms", "agent ms"])  # fmt: skip
    for batch, threads in cases:
        torch.set_num_threads(threads)
        sim, think = loop_seconds(batch, frames)
        per_frame = sim + think
        result.rows.append([batch, threads, batch / per_frame, per_frame * 1e3, sim * 1e3, think * 1e3])
    torch.set_num_threads(1)
    result.notes += [
        (f"medians over {frames} frames after 20 frames of warm-up, per frame of all B robots; the frame's two "
        "halves are timed separately (their medians need not add up to a median frame)"),
        "Table 1 scenario worlds (profile default, network som, forgetting on); float32 filters, float64 world",
    ]
    return result


def main(argv: Sequence[str] = ()) -> None:
    parser = argparse.ArgumentParser(prog="python -m benchmarks neotaxis_loop", description=__doc__)
    parser.add_argument("--quick", action="store_true")
    print(run(parser.parse_args(list(argv)).quick).text())


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])
