"""The onboard firmware on the emulated board, held bit for bit against its reference, cycle by cycle.

:func:`compare` feeds a stream of A/D counts to the onboard image (``neotaxis-onboard.s19``) running on the
emulated 68HC711E9 (each sample's counts are the converter's inputs at its sampling instant) and, after every
sample cycle, reads the chip's RAM (every weight and efficacy, the lag vectors, the novelty and winner of
each sensor, the evidence bits, the decision, the mode, the turn's deadline, the generator) and compares it
with :class:`neotorch.neotaxis.onboard.Onboard` fed the same counts at the same times. It also measures each cycle's
cost in E-clock cycles: from the sample instant's tick to the frame handed to the transmitter.

Streams: :func:`random_stream` (readings that wander and jump, so that lights come and go, units win and
recover, and the robot turns) and :func:`table1_streams` (what the simulated robot's sensors read in the
Table 1 experiments of the ``onboard-*`` networks, while the reference drives it).

``python -m bridge.firmware.bitexact --cycles 10000`` runs the long check and prints the agreement counts
and the cycle costs (``--table1`` adds the Table 1 streams).

>>> from neotorch.neotaxis.onboard import OnboardParams
>>> result = compare(OnboardParams.for_network("kmeans"), random_stream(0, 30))
>>> result.cycles, result.mismatches
(30, 0)
"""

from __future__ import annotations

import argparse
import math
import random
import sys
import time
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import torch

from bridge.firmware import ONBOARD_IMAGE, ONBOARD_RAM_SYMBOLS
from bridge.hc11.board import Board
from bridge.hc11.registers import E_CLOCK_HZ
from bridge.hc11.robot import Hc11Robot
from bridge.hc11.srecord import load_srecords
from neotorch.neotaxis.onboard import START, UNITS, Onboard, OnboardParams, turn_times
from sims.experiments.runner import for_batch, profile, simulate
from sims.scenario import load_scenario
from sims.sim_robot import SimRobot

__all__ = ["Comparison", "compare", "main", "random_stream", "read_chip", "table1_streams"]

#: bytes of one unit's record in the chip's RAM, and the offsets of its fields
RECORD, R_E, R_W, R_A, R_T = 7, 0, 1, 2, 4
SENSORS = 4
#: the chip's sampling period (its default, protocol v1), ms: it samples at 50, 100, ... ms after reset
PERIOD_MS = 50
#: the firmware's ``pending`` byte (``ram.s``)
PENDING = ONBOARD_RAM_SYMBOLS["pending"]


@dataclass
class Comparison:
    """The result of :func:`compare`.

    Attributes:
        cycles: sample cycles compared.
        mismatches: cycles at which some part of the chip's state differed from the reference's.
        first: a description of the first mismatch (``None``: none).
        decisions, turns: decisions and turns the chip made (so a stream that never decides is seen).
        costs: E-clock cycles of each cycle the filters ran, from the sample's tick to its frame.
    """

    cycles: int = 0
    mismatches: int = 0
    first: str | None = None
    decisions: int = 0
    turns: int = 0
    costs: list[int] = field(default_factory=list)

    def merge(self, other: Comparison) -> None:
        """Add ``other``'s counts to these."""
        self.first = self.first or other.first
        self.cycles += other.cycles
        self.mismatches += other.mismatches
        self.decisions += other.decisions
        self.turns += other.turns
        self.costs.extend(other.costs)


def read_chip(memory: bytearray, params: OnboardParams) -> dict[str, object]:
    """The onboard system's state in the chip's RAM, as plain lists in the reference's layout."""
    at = ONBOARD_RAM_SYMBOLS

    def byte(name: str, offset: int = 0) -> int:
        return int(memory[at[name] + offset])

    def word(name: str, offset: int = 0, signed: bool = False) -> int:
        return int.from_bytes(memory[at[name] + offset : at[name] + offset + 2], "big", signed=signed)

    records = [[at["recs"] + RECORD * (UNITS * s + u) for u in range(UNITS)] for s in range(SENSORS)]
    dim = params.dim
    state: dict[str, object] = {
        "mode": byte("omode"),
        "until": word("until"),
        "rng": word("rng"),
        "phase": byte("phase"),
        "novelty": [byte("nov", s) for s in range(SENSORS)],
        "winner": [byte("win", s) for s in range(SENSORS)],
        "recent": [word("recent", 2 * s) for s in range(SENSORS)],
        "age": [byte("age", s) for s in range(SENSORS)],
        "efficacy": [[int(memory[r + R_E]) for r in row] for row in records],
        "weight": [[[int(memory[r + R_W + c]) for c in range(dim)] for r in row] for row in records],
    }
    if params.network == "tkm":
        state["activity"] = [[int.from_bytes(memory[r + R_A : r + R_A + 2], "big") for r in row] for row in records]
        state["trace"] = [
            [int.from_bytes(memory[r + R_T : r + R_T + 2], "big", signed=True) for r in row] for row in records
        ]
    else:
        state["lag"] = [[byte("lag", 6 * s + c) for c in range(6)] for s in range(SENSORS)]
    decision = byte("decision")
    state["decision"] = -1 if decision == 0xFF else decision
    return state


def _reference_state(chip: Onboard, decision: int, seen: bool, last: dict[str, object]) -> dict[str, object]:
    """The reference's state in :func:`read_chip`'s layout (novelty and winner: the chip keeps its last)."""
    state: dict[str, object] = {
        "mode": int(chip.mode[0]),
        "until": int(chip.until[0]),
        "rng": int(chip.rng[0]),
        "phase": int(chip.phase[0]),
        "recent": chip.recent[0].tolist(),
        "age": chip.age[0].tolist(),
        "efficacy": chip.efficacy[0].tolist(),
        "weight": chip.weight[0].tolist(),
        "decision": decision,
    }
    if chip.params.network == "tkm":
        state["activity"] = chip.activity[0].tolist()
        state["trace"] = chip.trace[0].tolist()
    else:
        state["lag"] = chip.lag[0].tolist()
    state["novelty"] = last["novelty"] if not seen else None
    state["winner"] = last["winner"] if not seen else None
    return state


def compare(params: OnboardParams, stream: Iterable[Sequence[int]], image: Path = ONBOARD_IMAGE) -> Comparison:
    """Run ``stream`` (one sequence of four A/D counts per sample) through the chip and the reference.

    A fresh board runs ``image`` (default the committed onboard image; its RAM layout must be
    :data:`~bridge.firmware.ONBOARD_RAM_SYMBOLS`) with ``params`` in its EEPROM (``params.start_mode`` must
    be 1: the chip decides); it samples every 50 ms from 50 ms after reset, and the reference gets each
    sample's counts at the same times.
    """
    if params.start_mode != 1:
        raise ValueError("compare: expected parameters that start the chip in onboard mode (start_mode=1)")
    board = Hc11Robot(load_srecords(image), eeprom=params.to_eeprom()).board
    memory: bytearray = board.cpu.mem
    reference = Onboard(1, params)
    result = Comparison()
    marks = _CycleMarks(board)
    last: dict[str, object] = {"novelty": [0] * SENSORS, "winner": [0] * SENSORS}
    for k, counts in enumerate(stream):
        instant = PERIOD_MS * (k + 1)
        board.adc.set_inputs([c / 255 for c in counts])
        board.run_until((instant + PERIOD_MS - 5) * E_CLOCK_HZ // 1000)
        first = bool(reference.mode[0] == START)
        out = reference.cycle(torch.tensor([list(counts)]), torch.tensor([instant]))
        seen = bool(out.seen[0])
        decision = int(out.decision[0])
        expected = _reference_state(reference, decision, seen, last)
        if seen:
            expected["novelty"], expected["winner"] = out.novelty[0].tolist(), out.winner[0].tolist()
        got = read_chip(memory, params)
        last = {"novelty": got["novelty"], "winner": got["winner"]}
        wrong = [name for name in expected if got[name] != expected[name]]
        result.cycles += 1
        result.decisions += decision >= 0
        result.turns += bool(out.turned[0])
        cost = marks.take()
        if seen and not first and cost is not None:
            result.costs.append(cost)
        if wrong:
            result.mismatches += 1
            if result.first is None:
                detail = "; ".join(f"{name}: chip {got[name]} reference {expected[name]}" for name in wrong)
                result.first = f"cycle {k} (counts {list(counts)}): {detail}"
    if board.resets.total() != 1 or board.unmapped_writes or board.illegal_opcodes:
        result.mismatches += 1
        result.first = result.first or (
            f"the chip reset {board.resets.total() - 1} times, wrote {board.unmapped_writes} bytes where it has "
            f"no memory, hit {board.illegal_opcodes} illegal opcodes"
        )
    return result


class _CycleMarks:
    """Watches the firmware's ``pending`` byte: the tick sets P_CYCLE at the sample, the main loop sets
    P_SENSORS when the cycle is done; the cycles between the two are the sample's cost."""

    P_CYCLE, P_SENSORS = 0x20, 0x10

    def __init__(self, board: Board) -> None:
        self._start: int | None = None
        self._done: list[int] = []
        self._previous = 0
        board.watch(PENDING, self._write)

    def _write(self, cycle: int, value: int) -> None:
        before, self._previous = self._previous, value
        if value & self.P_CYCLE and not before & self.P_CYCLE:
            self._start = cycle
        if value & self.P_SENSORS and not before & self.P_SENSORS and self._start is not None:
            self._done.append(cycle - self._start)
            self._start = None

    def take(self) -> int | None:
        done, self._done = self._done, []
        return done[-1] if done else None


def random_stream(seed: int, cycles: int) -> Iterator[list[int]]:
    """Readings that stay within two steps of a level per sensor and jump to new levels now and
    then (each sensor, one cycle in 40), so that inputs become familiar, new ones appear and the robot turns.

    >>> list(random_stream(0, 2))
    [[198, 215, 22, 131], [197, 217, 22, 131]]
    """
    rnd = random.Random(seed)
    levels = [rnd.randrange(256) for _ in range(SENSORS)]
    for _ in range(cycles):
        for s in range(SENSORS):
            if rnd.random() < 1 / 40:
                levels[s] = rnd.randrange(256)
        yield [max(0, min(255, level + rnd.randint(-2, 2))) for level in levels]


def table1_streams(
    network: str, forgetting: bool, seeds: Sequence[int], variants: Sequence[int] | None = None
) -> list[list[list[int]]]:
    """What the simulated robot's four sensors read in the Table 1 runs of ``experiment table1 --network
    onboard-<network>`` (the runner's batch, driven by the chip's reference): one stream of counts per run
    (the ``table1`` scenario's variants, or those of index ``variants``, x ``seeds``)."""
    scenario = load_scenario(None, [], name="table1")
    every = scenario.variants()
    picked = [every[i] for i in (range(len(every)) if variants is None else variants)]
    runs = [(variant, seed) for variant in picked for seed in seeds]
    recording = simulate(
        scenario,
        [variant.lights for variant, _ in runs],
        [seed for _, seed in runs],
        for_batch(profile("default"), f"onboard-{network}", forgetting),
        max(variant.end for variant in picked),
    )
    counts = (recording.readings.to(torch.float64) * 255).round().long()  # (T, B, S)
    return [counts[:, b].tolist() for b in range(len(runs))]


def table1_params(network: str, forgetting: bool, robot: SimRobot, seed: int = 0) -> OnboardParams:
    """The chip's settings for ``network`` on the simulated robot (its turning rate gives the turn times)."""
    turns = turn_times(robot.sensor_bearings.tolist(), math.degrees(robot.turn_rate))
    return OnboardParams.for_network(network, forgetting=forgetting, seed=seed, turn_ms=turns)


def main(argv: Sequence[str] | None = None) -> int:
    """The long check: ``--cycles`` random cycles per network (and ``--table1``: every Table 1 stream)."""
    parser = argparse.ArgumentParser(prog="python -m bridge.firmware.bitexact", description=__doc__)
    parser.add_argument("--cycles", type=int, default=10_000, help="random cycles per network (default 10000)")
    parser.add_argument("--network", default="all", choices=["som", "kmeans", "tkm", "all"])
    parser.add_argument("--table1", action="store_true", help="also every Table 1 stream (both forgetting settings)")
    parser.add_argument("--seeds", type=int, default=2, help="Table 1 seeds per run (default 2)")
    parser.add_argument("--image", type=Path, default=ONBOARD_IMAGE, help="the image (default the committed one)")
    args = parser.parse_args(argv)
    networks = ["som", "kmeans", "tkm"] if args.network == "all" else [args.network]
    total = Comparison()
    began = time.perf_counter()
    for network in networks:
        jobs: list[tuple[str, OnboardParams, Iterable[Sequence[int]]]] = []
        for forgetting in (True, False):
            params = OnboardParams.for_network(network, forgetting=forgetting, seed=7)
            stream: Iterable[Sequence[int]] = random_stream(len(jobs) + 10 * len(network), args.cycles // 2)
            jobs.append((f"random, forgetting {'on' if forgetting else 'off'}", params, stream))
        if args.table1:
            robot = SimRobot(load_scenario(None, [], name="table1").make_world([[]], [0]))
            for forgetting in (True, False):
                streams = table1_streams(network, forgetting, range(args.seeds))
                for b, counts in enumerate(streams):
                    params = table1_params(network, forgetting, robot, seed=b % args.seeds)
                    jobs.append((f"table1 run {b}, forgetting {'on' if forgetting else 'off'}", params, counts))
        for label, params, stream in jobs:
            result = compare(params, stream, args.image)
            total.merge(result)
            costs = sorted(result.costs) or [0]
            print(
                f"{network:6s} {label:32s} cycles {result.cycles:6d} mismatches {result.mismatches:3d} "
                f"decisions {result.decisions:4d} turns {result.turns:4d} cost median {costs[len(costs) // 2]:6d} "
                f"max {costs[-1]:6d} E cycles",
                flush=True,
            )
            if result.first:
                print(f"    first mismatch: {result.first}", flush=True)
    costs = sorted(total.costs) or [0]
    print(
        f"all: {total.cycles} cycles, {total.mismatches} mismatching, {total.decisions} decisions, {total.turns} "
        f"turns; cost median {costs[len(costs) // 2]} max {costs[-1]} E cycles ({100 * costs[-1] / 100_000:.1f} % "
        f"of the 50 ms period at 2 MHz); {time.perf_counter() - began:.0f} s",
    )
    return 0 if total.mismatches == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
