"""NoveltyFilter: novelty and new flags, habituation of winner and neighbours, score, eval, sequences, growth."""

from __future__ import annotations

import math
from typing import Any

import pytest
import torch
from torch import Tensor

from neotorch import (
    Clusterer,
    Habituation,
    NeuralGas,
    NoveltyFilter,
    OnlineKMeans,
    RingSOM,
    TemporalKohonenMap,
)

F64 = torch.float64


def ring_filter(units: int = 5, *, neighbour_stimulus: float = 0.0, **habituation: Any) -> NoveltyFilter:
    """A one-dimensional ring SOM with prototypes 0, 1/(units-1), ..., 1 (float64), and its synapses."""
    som = RingSOM(units=units, dim=1, dtype=F64)
    with torch.no_grad():
        som.weight.copy_(torch.linspace(0, 1, units, dtype=F64).reshape(1, units, 1))
    settings: dict[str, Any] = {"tau": 4.0, "alpha": 1.05, **habituation}
    return NoveltyFilter(som, Habituation(units, dtype=F64, **settings), neighbour_stimulus=neighbour_stimulus)


def x1(value: float) -> Tensor:
    return torch.tensor([[value]], dtype=F64)


def test_repeated_input_habituates_its_winner() -> None:
    nf = ring_filter()
    results = [nf(x1(0.0)) for _ in range(4)]
    assert [int(r.winner) for r in results] == [0, 0, 0, 0]
    assert [bool(r.new) for r in results] == [True, False, False, False]
    low, decay = 1 - 1 / 1.05, math.exp(-1.05 / 4.0)
    expected = [low + (1 - low) * decay**k for k in range(4)]
    assert [float(r.novelty) for r in results] == pytest.approx(expected, abs=1e-15)
    assert nf.habituation.efficacy[0, 1:].tolist() == [1.0] * 4  # forgetting: the others stay at rest


def test_a_different_input_is_novel_and_the_old_winner_recovers() -> None:
    nf = ring_filter(recovery_tau=50.0)
    for _ in range(5):
        nf(x1(0.0))
    y = float(nf.habituation.efficacy[0, 0])
    result = nf(x1(1.0))  # unit 4, the wrap-around neighbour of 0, has moved towards 0; unit 3 wins
    assert int(result.winner) == 3 and float(result.novelty) == 1.0 and bool(result.new)
    assert float(nf.habituation.efficacy[0, 0]) == pytest.approx(1 + (y - 1) * math.exp(-1.05 / 50.0), abs=1e-15)


def test_without_forgetting_the_old_winner_stays_habituated() -> None:
    nf = NoveltyFilter(ring_filter().clusterer, Habituation(5, tau=4.0, alpha=1.05, forgetting=False, dtype=F64))
    for _ in range(5):
        nf(x1(0.0))
    y = nf.habituation.efficacy.clone()
    nf(x1(1.0))
    assert float(nf.habituation.efficacy[0, 0]) == float(y[0, 0])


def test_neighbour_stimulus_habituates_the_ring_neighbours() -> None:
    nf = ring_filter(neighbour_stimulus=0.5)
    nf(x1(0.0))  # winner 0, neighbours 1 and 4 (through the wrap)
    decay = math.exp(-1.05 / 4.0)

    def after(s: float) -> float:
        low = 1 - s / 1.05
        return low + (1 - low) * decay

    assert nf.habituation.efficacy[0].tolist() == pytest.approx(
        [after(1.0), after(0.5), 1.0, 1.0, after(0.5)], abs=1e-15
    )


def test_neighbour_stimulus_needs_neighbours() -> None:
    with pytest.raises(ValueError, match="OnlineKMeans has no neighbours"):
        NoveltyFilter(OnlineKMeans(units=3), Habituation(3, tau=4.0, alpha=1.05), neighbour_stimulus=0.1)


def test_clamp_with_the_papers_constants() -> None:
    nf = ring_filter(tau=2.0, alpha=0.5)
    novelty = [float(nf(x1(0.0)).novelty) for _ in range(30)]
    assert novelty[-1] == 0.0 and min(novelty) == 0.0


@pytest.mark.parametrize(
    "clusterer, habituation, message",
    [
        (RingSOM(units=4), Habituation(5, tau=1.0, alpha=1.0), r"\(filters, units\) = \(1, 4\), got \(1, 5\)"),
        (RingSOM(units=4, filters=2), Habituation(4, tau=1.0, alpha=1.0), "got \\(1, 4\\)"),
        (RingSOM(units=4), Habituation(4, tau=1.0, alpha=1.0, dtype=F64), "one dtype and device"),
    ],
)
def test_mismatched_parts(clusterer: Clusterer, habituation: Habituation, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        NoveltyFilter(clusterer, habituation)


def test_score_has_no_side_effects_and_predicts_forward() -> None:
    nf = ring_filter()
    nf(x1(0.0))
    before = {name: b.clone() for name, b in nf.named_buffers()}
    scored = nf.score(x1(0.1))
    for name, b in nf.named_buffers():
        assert torch.equal(b, before[name]), name
    stepped = nf(x1(0.1))
    for a, b in zip(scored, stepped, strict=True):
        assert torch.equal(a, b)


def test_eval_forward_is_score() -> None:
    nf = ring_filter()
    nf(x1(0.0))
    nf.eval()
    before = {name: b.clone() for name, b in nf.named_buffers()}
    results = [nf(x1(0.0)) for _ in range(3)]
    assert len({float(r.novelty) for r in results}) == 1 and not bool(results[0].new)
    for name, b in nf.named_buffers():
        assert torch.equal(b, before[name]), name


def make_filter(kind: str, seed: int, filters: int = 3) -> NoveltyFilter:
    generator = torch.Generator().manual_seed(seed)
    clusterers: dict[str, Clusterer] = {
        "som": RingSOM(units=6, dim=3, filters=filters, generator=generator, dtype=F64),
        "tkm": TemporalKohonenMap(units=6, dim=3, width=0.3, filters=filters, generator=generator, dtype=F64),
        "kmeans": OnlineKMeans(units=6, dim=3, filters=filters, generator=generator, dtype=F64),
        "gas": NeuralGas(units=6, dim=3, filters=filters, generator=generator, dtype=F64),
    }
    habituation = Habituation(6, tau=3.33, alpha=1.05, recovery_tau=30.0, filters=filters, dtype=F64)
    return NoveltyFilter(clusterers[kind], habituation, neighbour_stimulus=0.3 if kind in ("som", "tkm") else 0.0)


@pytest.mark.parametrize("kind", ["som", "tkm", "kmeans", "gas"])
def test_forward_sequence_equals_forward_step_by_step(kind: str) -> None:
    stepped, batched = make_filter(kind, 0), make_filter(kind, 0)
    xs = torch.rand(40, 3, 3, generator=torch.Generator().manual_seed(9), dtype=F64)
    one_by_one = [stepped(x) for x in xs]
    sequence = batched.forward_sequence(xs)
    assert sequence.novelty.shape == (40, 3) and sequence.winner.dtype == torch.long
    for field in range(3):
        assert torch.equal(sequence[field], torch.stack([r[field] for r in one_by_one]))
    for (name, a), (_, b) in zip(stepped.named_buffers(), batched.named_buffers(), strict=True):
        assert torch.equal(a, b), name


def test_forward_sequence_of_nothing() -> None:
    result = make_filter("som", 0).forward_sequence(torch.empty(0, 3, 3, dtype=F64))
    assert result.novelty.shape == (0, 3) and result.winner.dtype == torch.long and result.new.dtype == torch.bool


def test_forward_sequence_checks_its_input() -> None:
    nf = make_filter("som", 0)
    with pytest.raises(ValueError, match=r"expected shape \(5, 3, 3\) \(T, filters, dim\), got \(5, 3, 2\)"):
        nf.forward_sequence(torch.zeros(5, 3, 2, dtype=F64))
    with pytest.raises(ValueError, match="finite"):
        nf.forward_sequence(torch.full((2, 3, 3), math.nan, dtype=F64))
    with pytest.raises(ValueError, match=r"expected a tensor of shape \(T, 3, 3\) \(T, filters, dim\), got \(3, 3\)"):
        nf.forward_sequence(torch.zeros(3, 3, dtype=F64))
    with pytest.raises(ValueError, match="got list"):
        nf.forward_sequence([[0.0] * 3] * 3)  # type: ignore[arg-type]


def test_tables_are_recomputed_when_the_dtype_changes() -> None:
    """A filter built in float32 and moved to float64 habituates as precisely as one built in float64."""
    def build(dtype: torch.dtype) -> NoveltyFilter:
        return NoveltyFilter(RingSOM(units=4, dim=1, dtype=dtype),
                             Habituation(4, tau=3.33, alpha=1.05, dtype=dtype), neighbour_stimulus=0.1)

    moved, native = build(torch.float32).to(F64), build(F64)
    assert moved._decay_table.dtype == F64
    assert torch.equal(moved._decay_table, native._decay_table)
    assert torch.equal(moved._offset_table, native._offset_table)


class GrowingRing(RingSOM):
    """A ring SOM that declares itself growing: the filter must then take everything from each step."""

    grows = True


class Slots(Clusterer):
    """A test network of 4 slots, 1-D, of which the last two start inactive; ``revive`` re-initialises slot 2."""

    grows = True

    def __init__(self) -> None:
        super().__init__(4, 1, dtype=F64)
        with torch.no_grad():
            self.weight.copy_(torch.tensor([[[0.0], [1.0], [0.5], [0.5]]], dtype=F64))
            self.active[0, 2:] = False
        self.revive = False
        self._revived = torch.tensor([[False, False, True, False]])

    def neighbours(self, winner: Tensor) -> Tensor:
        return torch.nn.functional.one_hot((winner + 1) % self.units, self.units).bool()

    def _learn(self, x: Tensor) -> tuple[Tensor, Tensor]:
        winner = self._winner(x)
        if self.revive and self.training:
            self.active[0, 2] = True
            return winner, self._revived
        return winner, self._no_units

    def _winner(self, x: Tensor) -> Tensor:
        return self._best((x.unsqueeze(1) - self.weight).square().sum(2), largest=False)


def test_a_growing_clusterer_gives_the_same_results_as_the_tabulated_path() -> None:
    def build(cls: type[RingSOM]) -> NoveltyFilter:
        som = cls(units=6, dim=2, filters=2, generator=torch.Generator().manual_seed(3), dtype=F64)
        return NoveltyFilter(som, Habituation(6, tau=3.33, alpha=0.9, filters=2, dtype=F64),
                             neighbour_stimulus=0.4)

    tabulated, per_step = build(RingSOM), build(GrowingRing)
    xs = torch.rand(60, 2, 2, generator=torch.Generator().manual_seed(4), dtype=F64)
    for x in xs:
        for a, b in zip(tabulated(x), per_step(x), strict=True):
            assert torch.equal(a, b)
    assert torch.equal(tabulated.habituation.efficacy, per_step.habituation.efficacy)


def test_growing_clusterer_inactive_slots_never_win_and_reinitialised_slots_are_reset() -> None:
    slots = Slots()
    nf = NoveltyFilter(slots, Habituation(4, tau=2.0, alpha=1.05, forgetting=False, dtype=F64),
                       neighbour_stimulus=0.5)
    for _ in range(3):
        result = nf(x1(0.5))  # nearest are the inactive slots 2 and 3; slot 0 (tie with 1, lower index) wins
        assert int(result.winner) == 0
    assert nf.habituation.efficacy[0, 1] < 1.0  # the neighbour (winner + 1) was stimulated
    with torch.no_grad():
        slots.fired[0, 2] = True
        nf.habituation.efficacy[0, 2] = 0.2
    slots.revive = True
    nf(x1(0.5))
    assert float(nf.habituation.efficacy[0, 2]) == 1.0 and not bool(slots.fired[0, 2])
    slots.revive = False
    result = nf(x1(0.5))
    assert int(result.winner) == 2 and bool(result.new) and float(result.novelty) == 1.0


def test_repr_shows_the_parts() -> None:
    text = repr(ring_filter(neighbour_stimulus=0.2))
    assert "neighbour_stimulus=0.2" in text and "RingSOM(units=5" in text and "Habituation(5, tau=4.0" in text
