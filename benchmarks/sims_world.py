"""Benchmark: wall time of one sensor sample of ``B`` light worlds (``SimRobot.read``).

Three lights per world (a constant light and two flashing ones, switched on in turn), the paper's four
sensors, a wheel command held between samples and changed every tenth sample. Each case is timed
round-robin, several repeats, and the best repeat is reported, in microseconds per sample of all ``B``
worlds and nanoseconds per world-sample.

Run: ``.venv/bin/python benchmarks/sims_world.py [--threads 1 2] [--batch 1 120 600 2400]``
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence

import torch

from sims import DifferentialDrive, LightSensors, LightSpec, LightWorld, SimRobot


def scene(variant: int) -> list[LightSpec]:
    turn = 90.0 * (variant % 4)
    return [
        LightSpec(bearing_deg=turn, distance=1.0, schedule=((3.025, 20.025),)),
        LightSpec(
            kind="flashing", bearing_deg=turn + 180, distance=1.0, period=0.4, schedule=((10.025, math.inf),)
        ),
        LightSpec(
            kind="flashing", bearing_deg=turn + 270, distance=1.0, period=0.2, schedule=((15.025, math.inf),)
        ),
    ]


def robot(batch: int, noisy: bool) -> SimRobot:
    if noisy:
        world = LightWorld(
            [scene(v) for v in range(batch)],
            drive=DifferentialDrive(wheel_noise=0.05),
            sensors=LightSensors(noise_lsb=1.0),
            sample_jitter=0.003,
        )
    else:
        world = LightWorld([scene(v) for v in range(batch)])
    return SimRobot(world)


def time_samples(sim: SimRobot, samples: int) -> float:
    """Seconds per sample over ``samples`` samples."""
    spin = torch.tensor([[-1.0, 1.0]]).expand(sim.batch_size, 2)
    start = time.perf_counter()
    for i in range(samples):
        if i % 10 == 0:
            sim.drive(spin if i % 20 == 0 else torch.zeros(sim.batch_size, 2))
        sim.read()
    return (time.perf_counter() - start) / samples


def main(argv: Sequence[str] = ()) -> None:
    """Print the table; ``argv`` are the flags (none: the defaults)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--batch", type=int, nargs="+", default=[1, 120, 600, 2400])
    parser.add_argument("--samples", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(list(argv))
    cases = [(t, b, n) for t in args.threads for b in args.batch for n in (False, True)]
    sims = {(b, n): robot(b, n) for _, b, n in cases}
    best = {case: math.inf for case in cases}
    for _ in range(args.repeats):
        for case in cases:
            threads, batch, noisy = case
            torch.set_num_threads(threads)
            best[case] = min(best[case], time_samples(sims[(batch, noisy)], args.samples))
    print(f"torch {torch.__version__}; best of {args.repeats} x {args.samples} samples")
    print("| threads | B | noise | us / sample | ns / world-sample |")
    print("| --- | --- | --- | --- | --- |")
    for case in cases:
        threads, batch, noisy = case
        seconds = best[case]
        print(
            f"| {threads} | {batch} | {'on' if noisy else 'off'} | {seconds * 1e6:.0f} | {seconds / batch * 1e9:.0f} |"
        )


if __name__ == "__main__":
    main(sys.argv[1:])
