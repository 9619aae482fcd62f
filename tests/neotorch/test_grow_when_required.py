"""GrowWhenRequired: hand-computed steps (first nodes, insertion, adaptation, ageing, deactivation, capacity),
batching over filters at different stages, and its place inside a NoveltyFilter."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from torch import Tensor

from neotorch import GrowWhenRequired, Habituation, NoveltyFilter

F64 = torch.float64
ALPHA = 1.05


def habituated(h: float, tau: float) -> float:
    """One exact step of a firing counter with S = 1 (Stanley's model, y0 = 1), done by hand."""
    rest = 1.0 - 1.0 / ALPHA
    return rest + (h - rest) * math.exp(-ALPHA / tau)


def network(
    positions: dict[int, float],
    edges: dict[tuple[int, int], int],
    firing: dict[int, float],
    *,
    units: int = 5,
    **settings: Any,
) -> GrowWhenRequired:
    """A one-filter, 1-D network: nodes at ``positions`` (slot -> w), ``edges`` ((i, j) -> age), counters."""
    gwr = GrowWhenRequired(units, 1, dtype=F64, **settings)
    with torch.no_grad():
        for slot, w in positions.items():
            gwr.weight[0, slot, 0] = w
            gwr.active[0, slot] = True
        for slot, h in firing.items():
            gwr.firing[0, slot] = h
        for (i, j), age in edges.items():
            gwr.edge_age[0, i, j] = gwr.edge_age[0, j, i] = age
    return gwr


def x1(value: float) -> Tensor:
    return torch.tensor([[value]], dtype=F64)


def edge_table(gwr: GrowWhenRequired, edges: dict[tuple[int, int], int]) -> Tensor:
    expected = torch.full((gwr.units, gwr.units), -1, dtype=torch.int16)
    for (i, j), age in edges.items():
        expected[i, j] = expected[j, i] = age
    return expected


def weights(gwr: GrowWhenRequired) -> list[float]:
    return gwr.weight[0, :, 0].tolist()


def test_the_first_two_inputs_become_the_first_two_nodes_untouched() -> None:
    gwr = GrowWhenRequired(3, 2, dtype=F64)
    a, b = torch.tensor([[0.2, 0.4]], dtype=F64), torch.tensor([[0.9, 0.1]], dtype=F64)
    assert not gwr.active.any() and int(gwr.winner(a)) == 0  # the slot the input would take
    first = gwr.step(a)
    assert (int(first.winner), bool(first.new)) == (0, True)
    assert first.reinitialised.tolist() == [[True, False, False]]
    assert torch.equal(gwr.weight[0, 0], a[0]) and gwr.active.tolist() == [[True, False, False]]
    assert not gwr.neighbours(first.winner).any() and bool((gwr.edge_age == -1).all())
    assert int(gwr.winner(b)) == 1
    second = gwr.step(b)
    assert (int(second.winner), bool(second.new)) == (1, True)
    assert second.reinitialised.tolist() == [[False, True, False]]
    assert second.neighbours.tolist() == [[True, False, False]]
    assert torch.equal(gwr.weight[0, :2], torch.cat((a, b)))  # the first node did not move
    assert torch.equal(gwr.edge_age[0], edge_table(gwr, {(0, 1): 0}))
    assert gwr.firing.tolist() == [[1.0, 1.0, 1.0]]  # nothing habituated
    assert gwr.fired.tolist() == [[True, True, False]]


def test_insertion_goes_halfway_into_the_lowest_free_slot_and_rewires_the_edges() -> None:
    # nodes in slots 0 and 2; slot 1 is the lowest free one
    gwr = network({0: 0.0, 2: 1.0}, {(0, 2): 3}, {0: 0.05, 2: 0.5}, units=4)
    x = x1(0.4)  # s = 0 (distance 0.4), t = 2; activity exp(-0.4) = 0.67 < 0.9 and h_s = 0.05 < 0.1
    assert int(gwr.winner(x)) == 1
    step = gwr.step(x)
    assert (int(step.winner), bool(step.new)) == (1, True)
    assert step.reinitialised.tolist() == [[False, True, False, False]]
    assert weights(gwr) == pytest.approx([0.0, 0.2, 1.0, 0.0], abs=1e-15)  # (w_s + x) / 2; s and t stay
    assert gwr.active.tolist() == [[True, True, True, False]]
    # r-s made at 0 and aged with the edges of s; r-t made at 0; s-t cut
    assert torch.equal(gwr.edge_age[0], edge_table(gwr, {(0, 1): 1, (1, 2): 0}))
    assert step.neighbours.tolist() == [[True, False, True, False]]  # the winner r's neighbours: s and t
    expected = [habituated(0.05, 3.33), habituated(1.0, 14.3), 0.5, 1.0]  # r is a neighbour of s now
    assert gwr.firing[0].tolist() == pytest.approx(expected, abs=1e-12)
    assert int(gwr.refused_insertions) == 0


def test_adaptation_moves_the_winner_and_neighbours_each_by_its_own_counter() -> None:
    gwr = network(
        {0: 0.0, 1: 0.5, 2: 1.0, 3: 3.0},
        {(0, 1): 2, (1, 2): 5, (2, 3): 1},
        {0: 0.9, 1: 0.6, 2: 0.8, 3: 0.7},
    )
    step = gwr.step(x1(0.6))  # s = 1, t = 2: activity exp(-0.1) > 0.9, so no insertion
    assert (int(step.winner), bool(step.new)) == (1, True)
    assert not step.reinitialised.any()
    expected = [
        0.0 + 0.01 * 0.9 * (0.6 - 0.0),  # neighbour, its own counter 0.9
        0.5 + 0.1 * 0.6 * (0.6 - 0.5),  # winner
        1.0 + 0.01 * 0.8 * (0.6 - 1.0),  # neighbour (t), its own counter 0.8
        3.0,  # not joined to s
        0.0,
    ]
    assert weights(gwr) == pytest.approx(expected, abs=1e-15)
    # the edges of s age by one (s-t was renewed to 0 first); 2-3 does not touch s
    assert torch.equal(gwr.edge_age[0], edge_table(gwr, {(0, 1): 3, (1, 2): 1, (2, 3): 1}))
    counters = [habituated(0.9, 14.3), habituated(0.6, 3.33), habituated(0.8, 14.3), 0.7, 1.0]
    assert gwr.firing[0].tolist() == pytest.approx(counters, abs=1e-12)
    assert step.neighbours.tolist() == [[True, False, True, False, False]]


def test_old_edges_of_the_winner_go_and_isolated_nodes_are_deactivated() -> None:
    gwr = network(
        {0: 0.0, 1: 0.3, 2: -0.5, 3: 0.8, 4: -0.9},
        {(0, 1): 0, (0, 2): 3, (0, 3): 3, (1, 3): 2, (0, 4): 2},
        {0: 0.9, 1: 0.9, 2: 0.5, 3: 0.4, 4: 0.3},
        max_age=3,
    )
    with torch.no_grad():
        gwr.fired.copy_(gwr.active)
    gwr.step(x1(0.05))  # s = 0, t = 1
    # 0-2 and 0-3 reach 4 > max_age and go; 0-4 reaches 3 and stays; 1-3 does not touch s
    assert torch.equal(gwr.edge_age[0], edge_table(gwr, {(0, 1): 1, (1, 3): 2, (0, 4): 3}))
    # node 2 had no other edge: its slot is free (and forgets it fired); node 3 keeps its edge to 1
    assert gwr.active.tolist() == [[True, True, False, True, True]]
    assert gwr.fired.tolist() == [[True, True, False, True, True]]
    # they adapted as neighbours before their edges went, but only the remaining neighbours habituate
    assert weights(gwr)[2] == pytest.approx(-0.5 + 0.01 * 0.5 * 0.55, abs=1e-15)
    assert weights(gwr)[3] == pytest.approx(0.8 + 0.01 * 0.4 * -0.75, abs=1e-15)
    counters = [habituated(0.9, 3.33), habituated(0.9, 14.3), 0.5, 0.4, habituated(0.3, 14.3)]
    assert gwr.firing[0].tolist() == pytest.approx(counters, abs=1e-12)
    # the freed slot is the next one filled
    with torch.no_grad():
        gwr.firing[0, 4] = 0.05
    assert int(gwr(x1(-0.6))) == 2 and bool(gwr.active[0, 2])  # s = 4: inserting


def test_a_full_network_refuses_the_insertion_counts_it_and_adapts_instead() -> None:
    gwr = network({0: 0.0, 1: 1.0, 2: 2.0}, {(0, 1): 0, (1, 2): 0}, {0: 0.05, 1: 0.05, 2: 0.05}, units=3)
    x = x1(-0.5)  # activity exp(-0.5) < 0.9 and h_s = 0.05 < 0.1: an insertion is due, but no slot is free
    assert int(gwr.winner(x)) == 0
    step = gwr.step(x)
    assert int(step.winner) == 0 and not step.reinitialised.any()
    assert gwr.refused_insertions.tolist() == [1]
    assert weights(gwr) == pytest.approx([0.1 * 0.05 * -0.5, 1.0 + 0.01 * 0.05 * -1.5, 2.0], abs=1e-15)
    gwr(x)
    assert gwr.refused_insertions.tolist() == [2] and bool(gwr.active.all())


def test_an_insertion_waits_until_the_best_node_has_fired_enough() -> None:
    gwr = GrowWhenRequired(4, 1, dtype=F64)
    for value in (0.0, 1.0):
        gwr(x1(value))
    x = x1(0.4)  # activity exp(-0.4) < 0.9 from the start; h_s < 0.1 only after node 0 has won ten times
    winners = [int(gwr(x)) for _ in range(11)]
    assert winners == [0] * 10 + [2]
    assert habituated(1.0, 3.33) == pytest.approx(0.742, abs=1e-3)


def test_filters_at_different_stages_step_together_as_they_would_alone() -> None:
    xs = torch.rand(60, 3, 2, generator=torch.Generator().manual_seed(1), dtype=F64)
    settings: dict[str, Any] = {"units": 6, "max_age": 3, "firing_threshold": 0.6, "dtype": F64}
    singles = [GrowWhenRequired(dim=2, **settings) for _ in range(3)]  # empty, grown, one node
    for x in xs[:25, 1:2]:
        singles[1](x)
    singles[2](xs[0, 2:3])
    assert [int(single.active.sum()) for single in singles] == [0, 6, 1]
    batch = GrowWhenRequired(dim=2, **settings, filters=3)
    batch.load_state_dict(
        {name: torch.cat([single.state_dict()[name] for single in singles]) for name in batch.state_dict()}
    )
    for x in xs[25:]:
        together = batch.step(x)
        for i, single in enumerate(singles):
            alone = single.step(x[i : i + 1])
            for u, v in zip(together, alone, strict=True):
                assert torch.equal(u[i : i + 1], v)
    for i, single in enumerate(singles):
        for name, value in batch.state_dict().items():
            assert torch.equal(value[i : i + 1], single.state_dict()[name]), name


def test_inside_a_novelty_filter_a_reused_slot_starts_afresh_and_habituates_as_it_wins() -> None:
    gwr = network({0: 0.0, 2: 1.0}, {(0, 2): 3}, {0: 0.05, 2: 0.5}, units=4)
    nf = NoveltyFilter(gwr, Habituation(4, tau=3.33, alpha=ALPHA, dtype=F64))
    with torch.no_grad():  # slot 1 held a node once, which had won and habituated
        nf.habituation.efficacy[0, 1] = 0.3
    x = x1(0.4)
    scored = nf.score(x)
    assert (float(scored.novelty), int(scored.winner), bool(scored.new)) == (1.0, 1, True)
    result = nf(x)
    assert (float(result.novelty), int(result.winner), bool(result.new)) == (1.0, 1, True)
    assert float(nf.habituation.efficacy[0, 1]) == pytest.approx(habituated(1.0, 3.33), abs=1e-12)
    assert float(nf(x).novelty) == pytest.approx(habituated(1.0, 3.33), abs=1e-12)  # r is now the nearest


def test_a_novelty_filter_over_a_growing_network_reports_each_new_node_as_new() -> None:
    gwr = GrowWhenRequired(8, 1, activity_threshold=0.95, firing_threshold=0.8, dtype=F64)
    nf = NoveltyFilter(gwr, Habituation(8, tau=3.33, alpha=ALPHA, dtype=F64))
    xs = torch.tensor([0.0, 1.0, 0.0, 0.0, 0.3, 0.3, 0.3], dtype=F64).view(-1, 1, 1)
    results = nf.forward_sequence(xs)
    # 0.3 is far from node 0, which has fired enough: node 2 goes in at 0.15; it wins the next 0.3, and after
    # that win its counter is below 0.8 while 0.3 still matches it badly, so node 3 goes in
    assert results.winner.flatten().tolist() == [0, 1, 0, 0, 2, 2, 3]
    assert results.new.flatten().tolist() == [True, True, False, False, True, False, True]
    novelty = results.novelty.flatten().tolist()
    assert novelty[:2] == [1.0, 1.0] and novelty[4] == 1.0 and novelty[6] == 1.0
    assert novelty[3] < novelty[2] < 1.0 and novelty[5] == pytest.approx(habituated(1.0, 3.33), abs=1e-12)
    assert weights(gwr)[2] == pytest.approx(0.15 + 0.1 * habituated(1.0, 14.3) * 0.15, abs=1e-9)


def test_eval_freezes_the_network_and_names_the_slot_a_novel_input_would_take() -> None:
    gwr = network({0: 0.0, 1: 1.0}, {(0, 1): 0}, {0: 0.05, 1: 0.5})
    nf = NoveltyFilter(gwr, Habituation(5, tau=3.33, alpha=ALPHA, dtype=F64)).eval()
    before = {name: value.clone() for name, value in nf.state_dict().items()}
    result = nf(x1(0.4))
    assert (float(result.novelty), int(result.winner), bool(result.new)) == (1.0, 2, True)
    assert int(nf(x1(0.95)).winner) == 1
    for name, value in nf.state_dict().items():
        assert torch.equal(value, before[name]), name


def test_buffers_have_fixed_shapes_and_the_edge_ages_are_int16() -> None:
    gwr = GrowWhenRequired(7, 3, filters=2)
    shapes = {name: tuple(value.shape) for name, value in gwr.state_dict().items()}
    for x in torch.rand(30, 2, 3, generator=torch.Generator().manual_seed(2)):
        gwr(x)
    assert {name: tuple(value.shape) for name, value in gwr.state_dict().items()} == shapes
    assert shapes["edge_age"] == (2, 7, 7) and shapes["refused_insertions"] == (2,)
    gwr.to(F64)
    assert gwr.edge_age.dtype == torch.int16 and gwr.firing.dtype == F64
    assert gwr.refused_insertions.dtype == torch.long


def test_reset_parameters_empties_the_network_and_reset_state_keeps_it() -> None:
    gwr = GrowWhenRequired(3, 1, dtype=F64)
    for value in (0.0, 1.0, 0.1):
        gwr(x1(value))
    grown = gwr.weight.clone()
    gwr.reset_state()
    assert not gwr.fired.any() and torch.equal(gwr.weight, grown) and int(gwr.active.sum()) == 2
    gwr.reset_parameters()
    assert not gwr.active.any() and bool((gwr.edge_age == -1).all()) and bool((gwr.firing == 1).all())
    assert int(gwr(x1(0.5))) == 0


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"units": 1}, "units: expected an int >= 2, got 1"),
        ({"dim": 0}, "dim: expected an int >= 1, got 0"),
        ({"activity_threshold": 0.0}, "activity_threshold: expected a number in (0, 1], got 0.0"),
        ({"firing_threshold": 1.5}, "firing_threshold: expected a number in (0, 1], got 1.5"),
        ({"lr_winner": 0.0}, "lr_winner: expected a number in (0, 1], got 0.0"),
        ({"lr_neighbour": 2.0}, "lr_neighbour: expected a number in (0, 1], got 2.0"),
        ({"tau_winner": -1.0}, "tau_winner: expected a finite number > 0, got -1.0"),
        ({"tau_neighbour": math.inf}, "tau_neighbour: expected a finite number > 0, got inf"),
        ({"alpha": 0.0}, "alpha: expected a finite number > 0, got 0.0"),
        ({"max_age": 0}, "max_age: expected an int >= 1, got 0"),
        ({"max_age": 40000}, "max_age: expected an int in [1, 32766] (ages are int16), got 40000"),
        ({"max_age": 2.5}, "max_age: expected an int >= 1, got 2.5"),
    ],
)
def test_bad_settings_raise_value_error_saying_expected_and_got(settings: dict[str, Any],
                                                                message: str) -> None:
    arguments: dict[str, Any] = {"dim": 2, **settings}
    with pytest.raises(ValueError, match=re.escape(message)):
        GrowWhenRequired(**arguments)


def test_bad_input_raises_value_error_and_changes_nothing() -> None:
    gwr = GrowWhenRequired(4, 2, filters=2)
    before = {name: value.clone() for name, value in gwr.state_dict().items()}
    cases: list[tuple[Any, str]] = [
        (torch.zeros(2, 3), "expected shape (2, 2) (filters, dim), got (2, 3)"),
        (torch.zeros(2, 2, dtype=F64), "expected dtype torch.float32"),
        (torch.tensor([[0.0, math.nan], [0.0, 0.0]]), "expected finite values"),
        ([[0.0, 0.0], [0.0, 0.0]], "expected a torch.Tensor"),
    ]
    for bad, message in cases:
        with pytest.raises(ValueError, match=re.escape(message)):
            gwr(bad)
        with pytest.raises(ValueError, match=re.escape(message)):
            gwr.winner(bad)
    for name, value in gwr.state_dict().items():
        assert torch.equal(value, before[name]), name


def test_with_alpha_below_one_the_counters_stop_at_zero() -> None:
    gwr = GrowWhenRequired(3, 1, alpha=0.5, firing_threshold=0.01, dtype=F64)
    for value in (0.0, 1.0) + (0.1,) * 20:
        gwr(x1(value))
    assert float(gwr.firing[0, 0]) == 0.0 and bool((gwr.firing >= 0).all())


def test_repr_names_the_settings() -> None:
    text = repr(GrowWhenRequired(dim=6))
    assert text.startswith("GrowWhenRequired(units=100, dim=6, filters=1, activity_threshold=0.9")
    assert text.endswith("max_age=50)")


def test_the_readme_example_runs_and_says_what_it_claims() -> None:
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    section = readme.split("\n### Grow When Required\n", 1)[1]
    example = section.split("```python\n", 1)[1].split("```", 1)[0]
    namespace: dict[str, Any] = {}
    exec(compile(example, "README.md", "exec"), namespace)  # noqa: S102  (our own README, on purpose)
    assert namespace["gwr"].active.sum(1).tolist() == [2, 2, 10, 2]


@settings(max_examples=30, deadline=None)
@given(
    st.integers(min_value=0, max_value=2**31 - 1),
    st.integers(min_value=1, max_value=3),
    st.integers(min_value=2, max_value=7),
    st.integers(min_value=1, max_value=6),
    st.floats(min_value=0.3, max_value=1.0),
    st.floats(min_value=0.05, max_value=1.0),
)
def test_the_graph_stays_consistent(
    seed: int, dim: int, units: int, max_age: int, activity_threshold: float, firing_threshold: float
) -> None:
    gwr = GrowWhenRequired(units, dim, max_age=max_age, activity_threshold=activity_threshold,
                           firing_threshold=firing_threshold, filters=3, dtype=F64)
    xs = torch.rand(40, 3, dim, generator=torch.Generator().manual_seed(seed), dtype=F64)
    for t, x in enumerate(xs):
        predicted = gwr.winner(x)
        was_active = gwr.active.clone()
        step = gwr.step(x)
        assert torch.equal(step.winner, predicted)
        # a new slot was free before the step, holds a node after it, and is the winner
        assert not (step.reinitialised & was_active).any() and bool(gwr.active[step.reinitialised].all())
        took_free_slot = ~was_active.gather(1, step.winner[:, None])[:, 0]
        assert torch.equal(step.reinitialised.any(1), took_free_slot) and bool(step.new[took_free_slot].all())
        edges = gwr.edge_age >= 0
        assert torch.equal(gwr.edge_age, gwr.edge_age.transpose(1, 2))
        assert bool((gwr.edge_age.diagonal(dim1=1, dim2=2) == -1).all())
        assert bool((gwr.edge_age <= max_age).all())
        assert not (edges & ~(gwr.active[:, :, None] & gwr.active[:, None, :])).any()  # edges join nodes
        if t >= 1:  # from the second input on, every node has an edge
            assert torch.equal(edges.any(2), gwr.active)
        assert not (gwr.fired & ~gwr.active).any()
        assert bool(((gwr.firing >= 0) & (gwr.firing <= 1)).all())
        assert torch.equal(step.neighbours, edges[torch.arange(3), step.winner])
    assert bool((gwr.active.sum(1) >= 2).all())  # an edge always joins the best two: never fewer nodes


def test_moved_to_float64_it_steps_as_one_built_in_float64() -> None:
    # the step's constants (thresholds, the per-age tables) are rebuilt in the new dtype, not rounded from float32
    settings: dict[str, Any] = {"units": 5, "dim": 2, "max_age": 2, "firing_threshold": 0.6, "activity_threshold": 0.75}
    moved, built = GrowWhenRequired(**settings).to(F64), GrowWhenRequired(**settings, dtype=F64)
    xs = torch.rand(200, 1, 2, generator=torch.Generator().manual_seed(3), dtype=F64)
    assert [int(moved(x)) for x in xs] == [int(built(x)) for x in xs]
    for (name, a), (_, b) in zip(moved.named_buffers(), built.named_buffers(), strict=True):
        assert torch.equal(a, b), name
    assert int(built.refused_insertions) > 0
