"""Grow When Required inside a novelty filter: the cost of one step at capacity 12, 100 and 1000.

Each case is ``NoveltyFilter(GrowWhenRequired(C, dim), Habituation(C, tau 3.33, alpha 1.05,
recovery_tau 150))`` with ``filters=B``, stepped through the public API (input checks on) in float32, beside a
``NoveltyFilter(OnlineKMeans(C, dim))`` of the same size as the fixed-size reference point. The inputs are
uniform on ``[0, 1)^dim``, seeded; every network first learns ``--grow`` inputs so that it is timed
part-grown, and the table reports how many nodes it holds afterwards (mean over filters) and how many
insertions it was refused for lack of a free slot. Cases of one capacity are timed round-robin in one process
(medians); compare only within a capacity. Before timing, the batched network is checked, in float64, to
choose the same winners and reach the same state as ``B`` separate networks.

Run: ``python -m benchmarks grow_when_required`` (the defaults), or with flags
``python -m benchmarks.grow_when_required [--capacity 12 100 1000] [--dim 6 64] [--batch 1 64] [--threads 1]
[--grow 300]``.
"""

from __future__ import annotations

import argparse
import itertools
import sys
from collections.abc import Callable, Iterator, Sequence

import torch

from benchmarks.timing import median_seconds
from neotorch import Clusterer, GrowWhenRequired, Habituation, NoveltyFilter, OnlineKMeans

TAU, ALPHA, RECOVERY_TAU = 3.33, 1.05, 150.0


def novelty_filter(clusterer: Clusterer) -> NoveltyFilter:
    synapses = Habituation(
        clusterer.units,
        tau=TAU,
        alpha=ALPHA,
        recovery_tau=RECOVERY_TAU,
        filters=clusterer.filters,
        dtype=clusterer.weight.dtype,
    )
    return NoveltyFilter(clusterer, synapses)


def inputs(batch: int, dim: int, steps: int, seed: int, dtype: torch.dtype = torch.float32) -> torch.Tensor:
    """``(steps, batch, dim)`` uniform on ``[0, 1)``."""
    return torch.rand(steps, batch, dim, generator=torch.Generator().manual_seed(seed), dtype=dtype)


def check_batch_equals_separate(capacity: int = 12, dim: int = 6, batch: int = 4, steps: int = 400) -> None:
    """Raise SystemExit unless ``batch`` filters in one network step exactly as ``batch`` separate ones."""
    def network(filters: int) -> GrowWhenRequired:
        return GrowWhenRequired(capacity, dim, max_age=10, filters=filters, dtype=torch.float64)

    together = network(batch)
    alone = [network(1) for _ in range(batch)]
    for t, x in enumerate(inputs(batch, dim, steps, seed=1, dtype=torch.float64)):
        winners = together(x)
        for i, single in enumerate(alone):
            if not torch.equal(single(x[i : i + 1]), winners[i : i + 1]):
                raise SystemExit(f"grow_when_required: batch filter {i} chose another winner at step {t}")
    for name, value in together.state_dict().items():
        if not torch.equal(value, torch.cat([single.state_dict()[name] for single in alone])):
            raise SystemExit(f"grow_when_required: the batch and the separate networks differ in {name}")


def stepper(model: NoveltyFilter, stream: torch.Tensor) -> Callable[[], object]:
    cycle: Iterator[torch.Tensor] = itertools.cycle(stream)
    return lambda: model(next(cycle))


def main(argv: Sequence[str] = ()) -> None:
    """Check, then print the table; ``argv`` are the flags (none: the defaults)."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks grow_when_required",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--capacity", type=int, nargs="+", default=[12, 100, 1000])
    parser.add_argument("--dim", type=int, nargs="+", default=[6, 64])
    parser.add_argument("--batch", type=int, nargs="+", default=[1, 64])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--grow", type=int, default=300, help="inputs learnt before timing (default 300)")
    args = parser.parse_args(list(argv))
    torch.set_num_threads(args.threads)
    check_batch_equals_separate()
    print(f"grow_when_required: NoveltyFilter(GrowWhenRequired) beside NoveltyFilter(OnlineKMeans), float32, "
          f"torch {torch.__version__}, {args.threads} thread{'s' if args.threads > 1 else ''}; "
          f"batch checked against separate networks (float64, 400 steps): same winners and state")
    print("| capacity | dim | B | GWR us/step | K-means us/step | GWR us/filter-step | nodes | refused |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for capacity in args.capacity:
        cases: dict[str, Callable[[], object]] = {}
        grown: dict[tuple[int, int], GrowWhenRequired] = {}
        for dim, batch in itertools.product(args.dim, args.batch):
            stream = inputs(batch, dim, args.grow + 256, seed=dim * 1000 + batch)
            gwr = GrowWhenRequired(capacity, dim, filters=batch)
            kmeans = OnlineKMeans(capacity, dim, filters=batch, generator=torch.Generator().manual_seed(0))
            models = {"gwr": novelty_filter(gwr), "kmeans": novelty_filter(kmeans)}
            for name, model in models.items():
                model.forward_sequence(stream[: args.grow])
                cases[f"{name} {dim} {batch}"] = stepper(model, stream[args.grow :])
            grown[dim, batch] = gwr
        per_step = max(capacity * max(args.batch) * max(args.dim) // 6000, 1)  # rough cost scale of a step
        calls, rounds = max(400 // per_step, 3), 11 if per_step < 50 else 5
        timings = median_seconds(cases, calls=calls, rounds=rounds, warmup=max(calls // 4, 2))
        for (dim, batch), gwr in grown.items():
            ours, reference = timings[f"gwr {dim} {batch}"], timings[f"kmeans {dim} {batch}"]
            nodes = float(gwr.active.sum(1).double().mean())
            refused = int(gwr.refused_insertions.sum())
            print(f"| {capacity} | {dim} | {batch} | {ours * 1e6:.0f} | {reference * 1e6:.0f} | "
                  f"{ours * 1e6 / batch:.1f} | {nodes:.0f} | {refused} |")


if __name__ == "__main__":
    main(sys.argv[1:])
