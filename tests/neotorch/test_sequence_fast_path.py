"""forward_sequence's chunked path (clusterer over a chunk, then the synapses) equals forward step by step, bit for bit."""

from __future__ import annotations

import pytest
import torch

from neotorch import (
    Clusterer,
    GrowWhenRequired,
    Habituation,
    NoveltyFilter,
    OnlineKMeans,
    RingSOM,
    TemporalKohonenMap,
)
from neotorch import novelty_filter as module


def build(kind: str, dtype: torch.dtype, *, alpha: float) -> NoveltyFilter:
    generator = torch.Generator().manual_seed(4)
    clusterer: Clusterer
    if kind == "som":
        clusterer = RingSOM(8, 3, filters=5, generator=generator, dtype=dtype)
    elif kind == "kmeans":
        clusterer = OnlineKMeans(8, 3, filters=5, generator=generator, dtype=dtype)
    elif kind == "gwr":  # grows, fills up, refuses, prunes old edges and reuses the freed slots
        clusterer = GrowWhenRequired(8, 3, filters=5, activity_threshold=0.7, firing_threshold=0.6, max_age=4,
                                     dtype=dtype)
    else:
        clusterer = TemporalKohonenMap(8, 3, filters=5, generator=generator, dtype=dtype)
    habituation = Habituation(8, tau=2.0, alpha=alpha, recovery_tau=30.0, filters=5, dtype=dtype)
    return NoveltyFilter(clusterer, habituation, neighbour_stimulus=0.0 if kind in ("kmeans", "gwr") else 0.4)


@pytest.mark.parametrize("kind", ["som", "kmeans", "tkm", "gwr"])
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("alpha", [1.05, 0.5])  # 0.5: the resting level is negative, the clamp acts
def test_chunked_sequence_equals_steps(
    kind: str, dtype: torch.dtype, alpha: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(module, "SEQUENCE_CHUNK", 5 * 8 * 7)  # chunks of 7 steps: 61 steps in 9 chunks
    stepped, chunked = build(kind, dtype, alpha=alpha), build(kind, dtype, alpha=alpha)
    warm = torch.rand(6, 5, 3, generator=torch.Generator().manual_seed(1), dtype=dtype)
    for x in warm:  # some units have fired before the stream
        stepped(x), chunked(x)
    xs = torch.rand(61, 5, 3, generator=torch.Generator().manual_seed(2), dtype=dtype)
    nodes_before = int(stepped.clusterer.active.sum())
    one_by_one = [stepped(x) for x in xs]
    sequence = chunked.forward_sequence(xs)
    for field in range(3):
        expected = torch.stack([r[field] for r in one_by_one])
        assert sequence[field].dtype == expected.dtype and torch.equal(sequence[field], expected)
    assert bool(sequence.new.any()) and not bool(sequence.new.all())
    if kind == "gwr":  # nodes went in during the stream: their synapses started afresh in the chunked path too
        assert int(stepped.clusterer.active.sum()) > nodes_before
    for (name, a), (_, b) in zip(stepped.named_buffers(), chunked.named_buffers(), strict=True):
        assert torch.equal(a, b), name


def test_eval_sequence_changes_nothing() -> None:
    nf = build("som", torch.float64, alpha=1.05).eval()
    before = {name: b.clone() for name, b in nf.named_buffers()}
    nf.forward_sequence(torch.rand(20, 5, 3, dtype=torch.float64))
    assert all(torch.equal(before[name], b) for name, b in nf.named_buffers())


@pytest.mark.parametrize("filters", [1, 3])
def test_gwr_sequence_equals_steps_over_a_long_stream_that_grows_fills_refuses_and_prunes(
    filters: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    # networks that start empty, grow, fill up (the sequence path then skips the test for a free slot), refuse
    # insertions, lose nodes to old edges and reuse the freed slots, over chunks of 250 steps; repeated inputs
    # (ties) in the middle
    monkeypatch.setattr(module, "SEQUENCE_CHUNK", filters * 6 * 250)

    def gwr_filter() -> NoveltyFilter:
        clusterer = GrowWhenRequired(6, 2, filters=filters, activity_threshold=0.8, firing_threshold=0.7, max_age=3)
        return NoveltyFilter(clusterer, Habituation(6, tau=2.0, alpha=1.05, recovery_tau=30.0, filters=filters))

    xs = torch.rand(1200, filters, 2, generator=torch.Generator().manual_seed(5))
    xs[300:500] = (xs[300:500] * 3).floor() / 3
    stepped, chunked = gwr_filter(), gwr_filter()
    network = stepped.clusterer
    full = freed = reused = 0
    used = torch.zeros_like(network.active)
    one_by_one = []
    for x in xs:
        before = network.active.clone()
        one_by_one.append(stepped(x))
        full += bool(network.active.all())
        freed += int((before & ~network.active).sum())
        reused += int((~before & network.active & used).sum())
        used |= network.active
    sequence = chunked.forward_sequence(xs)
    for field in range(3):
        expected = torch.stack([r[field] for r in one_by_one])
        assert sequence[field].dtype == expected.dtype and torch.equal(sequence[field], expected)
    for (name, a), (_, b) in zip(stepped.named_buffers(), chunked.named_buffers(), strict=True):
        assert torch.equal(a, b), name
    assert full > 500 and freed > 5 and reused > 5 and bool((network.refused_insertions > 100).all())
