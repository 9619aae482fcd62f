"""NoveltyFilter: novelty and new flags, habituation of winner and neighbours, score, eval, sequences, growth."""

from __future__ import annotations

import math
from typing import Any

import pytest
import torch
from torch import Tensor

from neotorch import (
    Clusterer,
    GrowWhenRequired,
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

    def _learn(self, x: Tensor, active: Tensor | None) -> tuple[Tensor, Tensor]:
        winner = self._winner(x)
        if self.revive and self.training and (active is None or bool(active[0])):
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


def kmeans_filter(weights: list[float], fired: list[bool], efficacy: list[float], **rules: float) -> NoveltyFilter:
    """A one-filter, 1-D K-means of ``len(weights)`` units in a given state (float64)."""
    units = len(weights)
    nf = NoveltyFilter(OnlineKMeans(units=units, dim=1, dtype=F64), Habituation(units, tau=4.0, alpha=1.05, dtype=F64),
                       **rules)
    with torch.no_grad():
        nf.clusterer.weight.copy_(torch.tensor(weights, dtype=F64).reshape(1, units, 1))
        nf.clusterer.fired.copy_(torch.tensor([fired]))
        nf.habituation.efficacy.copy_(torch.tensor([efficacy], dtype=F64))
    return nf


def scored_then_stepped(nf: NoveltyFilter, value: float) -> tuple[int, float, bool]:
    """``(winner, novelty, new)`` from score and from forward, which must agree."""
    scored, stepped = nf.score(x1(value)), nf(x1(value))
    for a, b in zip(scored, stepped, strict=True):
        assert torch.equal(a, b)
    return int(stepped.winner), float(stepped.novelty), bool(stepped.new)


@pytest.mark.parametrize(("resolution", "expected"), [(3 / 255, (0, 0.3, False)), (0.0, (0, 1.0, True))])
def test_twins_merge_novelty_and_new(resolution: float, expected: tuple[int, float, bool]) -> None:
    """A never-fired unit on a habituated unit's prototype does not make the input new: it is that unit's twin."""
    nf = kmeans_filter([0.5, 0.5 + 1 / 255, 0.9], [False, True, False], [1.0, 0.3, 1.0], resolution=resolution)
    assert scored_then_stepped(nf, 0.5) == expected


def test_a_twin_lies_within_the_resolution_in_every_component() -> None:
    # 0.625 - 0.5 = 0.125 exactly: a twin at resolution 0.125 (the bound is inclusive), not at 0.124
    for resolution, expected in ((0.125, (0, 0.25, False)), (0.124, (0, 0.75, False))):
        nf = kmeans_filter([0.5, 0.625, 0.25], [True, True, True], [0.75, 0.25, 0.5], resolution=resolution)
        assert scored_then_stepped(nf, 0.5) == expected
    # in two dimensions the largest component counts (max norm): (0.1, 0.1) is within 0.1, (0.1, 0.2) is not
    km = OnlineKMeans(units=3, dim=2, dtype=F64)
    nf = NoveltyFilter(km, Habituation(3, tau=4.0, alpha=1.05, dtype=F64), resolution=0.1)
    with torch.no_grad():
        km.weight.copy_(torch.tensor([[[0.5, 0.5], [0.6, 0.6], [0.6, 0.7]]], dtype=F64))
        km.fired.fill_(True)
        nf.habituation.efficacy.copy_(torch.tensor([[0.9, 0.8, 0.1]], dtype=F64))
    assert float(nf.score(torch.tensor([[0.5, 0.5]], dtype=F64)).novelty) == 0.8


@pytest.mark.parametrize(("vigilance", "expected"), [(0.25, (0, 1.0, True)), (0.45, (0, 0.3, False)),
                                                     (0.0, (0, 0.3, False))])
def test_vigilance_makes_an_input_far_from_its_winner_novel(vigilance: float, expected: tuple[int, float, bool]) -> None:
    nf = kmeans_filter([0.1, 0.95, 0.99], [True, True, True], [0.3, 1.0, 1.0], vigilance=vigilance)
    assert scored_then_stepped(nf, 0.5) == expected  # 0.4 from unit 0, its nearest


def test_vigilance_overrides_the_twins() -> None:
    nf = kmeans_filter([0.1, 0.1, 0.9], [True, True, True], [0.3, 0.2, 1.0], resolution=0.05, vigilance=0.25)
    assert scored_then_stepped(nf, 0.12) == (0, 0.2, False)  # close: twins merge (unit 1's 0.2)
    assert scored_then_stepped(nf, 0.5) == (0, 1.0, True)  # far from both twins: novel


def gwr_filter(**rules: float) -> NoveltyFilter:
    gwr = GrowWhenRequired(3, 1, dtype=F64)
    return NoveltyFilter(gwr, Habituation(3, tau=3.33, alpha=1.05, dtype=F64), **rules)


def test_a_node_put_into_a_reused_slot_is_compared_as_the_new_node() -> None:
    """A free slot that the step fills is a fresh, never-fired unit at the new node's position: neither the
    node deleted from it earlier (here at the input itself, fired, habituated) nor that node's synapse counts."""
    nf = gwr_filter(resolution=3 / 255, vigilance=0.1)
    gwr = nf.clusterer
    assert isinstance(gwr, GrowWhenRequired)
    with torch.no_grad():  # nodes 0 and 2, habituated; slot 1 last held a node at 0.5 that had fired
        gwr.weight.copy_(torch.tensor([[[0.1], [0.5], [0.9]]], dtype=F64))
        gwr.active.copy_(torch.tensor([[True, False, True]]))
        gwr.firing.fill_(0.05)
        gwr.edge_age[0, 0, 2] = gwr.edge_age[0, 2, 0] = 0
        gwr.fired.copy_(torch.tensor([[True, True, True]]))
        nf.habituation.efficacy.copy_(torch.tensor([[0.2, 0.2, 0.2]], dtype=F64))
    # 0.5 is far from 0.1 and 0.9: a node goes into slot 1 halfway between node 0 and the input, at 0.3, and the
    # input lies 0.2 from it: vigilance too says novel
    assert scored_then_stepped(nf, 0.5) == (1, 1.0, True)
    assert bool(gwr.active[0, 1]) and float(gwr.weight[0, 1, 0]) == pytest.approx(0.3)


def test_a_new_node_on_a_known_one_is_its_twin() -> None:
    """The first two inputs become nodes; a second node at the first one's position is its twin."""
    low = 1 - 1 / 1.05
    habituated_once = low + (1 - low) * math.exp(-1.05 / 3.33)
    for resolution, expected in ((3 / 255, (1, habituated_once, False)), (0.0, (1, 1.0, True))):
        nf = gwr_filter(resolution=resolution)
        assert scored_then_stepped(nf, 0.2) == (0, 1.0, True)
        winner, novelty, new = scored_then_stepped(nf, 0.2)
        assert (winner, new) == expected[::2] and novelty == pytest.approx(expected[1], abs=1e-15)


@pytest.mark.parametrize("kind", ["som", "tkm", "kmeans", "gas"])
def test_forward_sequence_with_the_rules_equals_forward_step_by_step(kind: str) -> None:
    def build() -> NoveltyFilter:
        plain = make_filter(kind, 0)
        return NoveltyFilter(plain.clusterer, plain.habituation, neighbour_stimulus=plain.neighbour_stimulus,
                             resolution=0.1, vigilance=0.3, recruit=0.2)

    stepped, batched = build(), build()
    xs = torch.rand(40, 3, 3, generator=torch.Generator().manual_seed(9), dtype=F64)
    one_by_one = [stepped(x) for x in xs]
    sequence = batched.forward_sequence(xs)
    for field in range(3):
        assert torch.equal(sequence[field], torch.stack([r[field] for r in one_by_one]))
    assert bool(sequence.new.any()) and bool((~sequence.new).any())
    for (name, a), (_, b) in zip(stepped.named_buffers(), batched.named_buffers(), strict=True):
        assert torch.equal(a, b), name


def test_rules_refuse_bad_distances() -> None:
    for name, value in (("resolution", -0.1), ("vigilance", math.nan), ("recruit", -1.0)):
        with pytest.raises(ValueError, match=f"^{name}: expected a finite number >= 0"):
            kmeans_filter([0.5], [False], [1.0], **{name: value})


def recruited(nf: NoveltyFilter, value: float) -> tuple[int, float, bool]:
    """``(winner, novelty, new)`` of a step that recruits: score says novel and new of the winner before it."""
    scored, stepped = nf.score(x1(value)), nf(x1(value))
    assert (float(scored.novelty), bool(scored.new)) == (float(stepped.novelty), bool(stepped.new)) == (1.0, True)
    return int(stepped.winner), float(stepped.novelty), bool(stepped.new)


def test_recruitment_gives_a_far_input_the_least_recently_won_unit() -> None:
    """Unit 0 stands for 0.1 and has just won; unit 1 (0.9) won before it; unit 2 (0.95) never won. 0.5 lies
    0.4 from unit 0, its winner: with recruitment at 0.15 unit 2 becomes 0.5, new, and habituates to it."""
    nf = kmeans_filter([0.1, 0.9, 0.95], [False, False, False], [1.0, 1.0, 1.0], recruit=0.15)
    assert scored_then_stepped(nf, 0.9)[0] == 1
    assert scored_then_stepped(nf, 0.1)[:2] == (0, 1.0)
    assert nf.last_won.tolist() == [[1, 0, -1]] and nf.clock.tolist() == [2]
    assert recruited(nf, 0.5) == (2, 1.0, True)
    assert nf.clusterer.weight[0, :, 0].tolist() == [0.1, 0.9, 0.5]
    once = scored_then_stepped(nf, 0.5)
    assert once[:1] == (2,) and once[1] < 1.0 and not once[2]  # the recruited unit habituates to what it stands for
    # the next far input (0.3, 0.2 from units 0 and 2) takes the least recently won: unit 1, not unit 0
    assert scored_then_stepped(nf, 0.1)[0] == 0 and nf.last_won.tolist() == [[4, 0, 3]]
    assert recruited(nf, 0.3) == (1, 1.0, True)
    assert nf.clusterer.weight[0, :, 0].tolist() == [0.1, 0.3, 0.5]
    # close inputs recruit nothing; without recruitment (or with a filter not active) the weights stay
    plain = kmeans_filter([0.1, 0.9, 0.95], [True, True, True], [0.2, 1.0, 1.0])
    assert scored_then_stepped(plain, 0.5)[:2] == (0, 0.2)
    idle = kmeans_filter([0.1, 0.9, 0.95], [True, True, True], [0.2, 1.0, 1.0], recruit=0.15)
    before = {name: value.clone() for name, value in idle.state_dict().items()}
    idle(x1(0.5), active=torch.tensor([False]))
    assert all(torch.equal(before[name], value) for name, value in idle.state_dict().items())


def test_a_recruited_tkm_unit_wins_its_step_against_the_leaky_activity() -> None:
    """Units at 0.1, 0.5 and 0.9 (narrow kernel, leak 0.8); 0.1 has won for a while, so unit 0's activity is high
    (about 4.7). 0.3 lies 0.2 from every unit: recruitment puts it into the least recently won unit (1: never won, the lower index),
    which must win the step, although unit 0's leaky activity (about 0.8 * 4.7) beats a fresh unit's kernel of 1."""
    tkm = TemporalKohonenMap(units=3, dim=1, lr=0.05, gamma=0.8, radius=0, width=0.05, trace_gamma=0.0, dtype=F64)
    with torch.no_grad():
        tkm.weight.copy_(torch.tensor([[[0.1], [0.5], [0.9]]], dtype=F64))
    nf = NoveltyFilter(tkm, Habituation(3, tau=2.0, alpha=1.05, dtype=F64), recruit=0.1)
    for _ in range(6):
        nf(x1(0.1))
    assert int(tkm.winner(x1(0.3))) == 0  # the activity, not the kernel, decides
    out = nf(x1(0.3))
    assert (int(out.winner), float(out.novelty), bool(out.new)) == (1, 1.0, True)
    assert tkm.weight[0, :, 0].tolist() == [0.1, 0.3, 0.9] and tkm.trace[0, 1, 0].item() == 0.0
    again = nf(x1(0.3))  # and it stands for 0.3 from then on: it wins again and habituates
    assert int(again.winner) == 1 and float(again.novelty) < 1.0 and not bool(again.new)
    # without the activity it is given, unit 0 would have won 0.3 and 0.3 would have been novel again (recruited anew)


def test_the_tkm_trace_gamma_0_moves_the_winner_by_the_plain_kohonen_rule() -> None:
    """With ``trace_gamma = 0`` the winner moves by ``lr * (x - w)``; with the paper's sum (``trace_gamma = gamma``)
    its move also carries the discounted differences of the earlier inputs."""
    def after(trace_gamma: float | None) -> float:
        tkm = TemporalKohonenMap(units=1, dim=1, lr=0.1, radius=0, width=0.2, trace_gamma=trace_gamma, dtype=F64)
        with torch.no_grad():
            tkm.weight.fill_(0.5)
        for reading in (0.1, 0.9):
            tkm(x1(reading))
        return tkm.weight.item()
    plain = 0.5 + 0.1 * (0.1 - 0.5)
    assert after(0.0) == pytest.approx(plain + 0.1 * (0.9 - plain))
    summed = after(None)  # the second move adds 0.4 * (0.1 - 0.5), the first step's difference, discounted
    assert summed == pytest.approx(plain + 0.1 * ((0.9 - plain) + 0.4 * (0.1 - 0.5)))
    with pytest.raises(ValueError, match="^trace_gamma: expected a leak in"):
        TemporalKohonenMap(units=1, trace_gamma=1.0)


def test_recruitment_is_refused_for_a_growing_clusterer() -> None:
    with pytest.raises(ValueError, match="^recruit: GrowWhenRequired grows units of its own"):
        gwr_filter(recruit=0.1)


def two_prototype_filters(filters: int, **rules: float) -> NoveltyFilter:
    """K-means filters with prototypes at 0.2 and 0.9 and synapses of tau 2, recovery_tau 10 (float64)."""
    km = OnlineKMeans(units=2, dim=1, filters=filters, lr=1e-9, dtype=F64)
    with torch.no_grad():
        km.weight.copy_(torch.tensor([[0.2], [0.9]], dtype=F64).expand(filters, 2, 1))
    return NoveltyFilter(km, Habituation(2, tau=2.0, alpha=1.05, recovery_tau=10.0, filters=filters, dtype=F64), **rules)


@pytest.mark.parametrize("rules", [{}, {"vigilance": 0.5}])
def test_idle_time_recovers_every_synapse_by_exactly_that_time(rules: dict[str, float]) -> None:
    """After three wins of unit 0, idle time g before the next input: y0 - y shrinks by exp(-alpha g / recovery_tau)
    on every synapse (per filter: g = 0 and 7.5), and the input is read against the recovered synapse."""
    nf = two_prototype_filters(2, **rules)
    x = torch.full((2, 1), 0.2, dtype=F64)
    for _ in range(3):
        nf(x)
    y = nf.habituation.efficacy.clone()
    idle = torch.tensor([0.0, 7.5], dtype=F64)
    recovered = 1 - (1 - y) * torch.exp(-1.05 * idle / 10.0).unsqueeze(1)
    peeked = nf.score(x, idle=idle)
    assert torch.equal(nf.habituation.efficacy, y)  # score: no side effects
    result = nf(x, idle=idle)
    assert torch.allclose(result.novelty, recovered[:, 0], rtol=0, atol=1e-15)
    assert torch.equal(peeked.novelty, result.novelty)
    assert float(result.novelty[1]) == pytest.approx(1 - (1 - float(y[1, 0])) * math.exp(-1.05 * 7.5 / 10.0), abs=1e-15)
    # then the step: unit 0 stimulated from the recovered value, unit 1 recovering for one more step
    low = 1 - 1 / 1.05
    decay, recovery = math.exp(-1.05 / 2.0), math.exp(-1.05 / 10.0)
    for f in range(2):
        winner_before, other_before = float(recovered[f, 0]), float(recovered[f, 1])
        assert float(nf.habituation.efficacy[f, 0]) == pytest.approx(low + (winner_before - low) * decay, abs=1e-15)
        assert float(nf.habituation.efficacy[f, 1]) == pytest.approx(1 - (1 - other_before) * recovery, abs=1e-15)


def test_idle_time_of_zero_is_a_plain_step_and_bad_idle_times_are_refused() -> None:
    plain, idled = two_prototype_filters(1), two_prototype_filters(1)
    for value in (0.2, 0.2, 0.9, 0.2):
        x = torch.tensor([[value]], dtype=F64)
        assert torch.equal(plain(x).novelty, idled(x, idle=0.0).novelty)
    assert torch.equal(plain.habituation.efficacy, idled.habituation.efficacy)
    for bad, message in ((-1.0, "dt: expected a finite number >= 0"),
                         (torch.ones(2, dtype=F64), r"Habituation dt: expected shape \(1,\)")):
        with pytest.raises(ValueError, match=message):
            idled(torch.tensor([[0.2]], dtype=F64), idle=bad)
