"""Hand-computed update rules of every clusterer, ties, fired/new flags, neighbours, eval and resets."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TypeVar

import pytest
import torch

from neotorch import NeuralGas, OnlineKMeans, RingSOM, TemporalKohonenMap
from neotorch.clusterer import Clusterer, ring_mask

F64 = torch.float64
C = TypeVar("C", bound=Clusterer)
CLUSTERERS: list[Callable[..., Clusterer]] = [RingSOM, TemporalKohonenMap, OnlineKMeans, NeuralGas]


def with_weights(module: C, prototypes: list[float]) -> C:
    """Set a one-filter, one-dimensional clusterer's prototypes."""
    with torch.no_grad():
        module.weight.copy_(torch.tensor(prototypes, dtype=F64).reshape(1, -1, 1))
    return module


def prototypes(module: Clusterer) -> list[float]:
    return [float(w) for w in module.weight[0, :, 0]]


def x1(value: float) -> torch.Tensor:
    return torch.tensor([[value]], dtype=F64)


def test_ring_som_three_units_wrap_around() -> None:
    """Winner 0 on a 3-ring: unit 2 is its neighbour through the wrap, so all three move by 0.25 * (x - w)."""
    som = with_weights(RingSOM(units=3, dim=1, dtype=F64), [0.0, 0.5, 1.0])
    step = som.step(x1(0.125))
    assert int(step.winner) == 0 and bool(step.new)
    assert prototypes(som) == [0.03125, 0.40625, 0.78125]
    assert step.neighbours.tolist() == [[False, True, True]]


def test_ring_som_five_units_moves_only_the_winner_and_its_ring_neighbours() -> None:
    som = with_weights(RingSOM(units=5, dim=1, dtype=F64), [0.0, 0.25, 0.5, 0.75, 1.0])
    assert int(som(x1(0.0))) == 0
    assert prototypes(som) == [0.0, 0.1875, 0.5, 0.75, 0.75]


def test_ring_som_radius_two() -> None:
    som = with_weights(RingSOM(units=6, dim=1, lr=0.5, radius=2, dtype=F64), [0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    assert int(som(x1(1.0))) == 3
    assert prototypes(som) == [0.0, 0.5, 0.5, 1.0, 0.5, 0.5]


def test_ring_som_tie_goes_to_the_lower_index() -> None:
    som = with_weights(RingSOM(units=4, dim=1, dtype=F64), [0.0, 0.25, 0.5, 1.0])
    assert int(som.winner(x1(0.375))) == 1


def test_ring_mask_wraps() -> None:
    assert ring_mask(5, 1)[0].tolist() == [True, True, False, False, True]
    assert ring_mask(5, 0).equal(torch.eye(5, dtype=torch.bool))


def test_two_tkm_steps_by_hand() -> None:
    tkm = with_weights(
        TemporalKohonenMap(units=4, dim=1, lr=0.5, gamma=0.5, radius=1, dtype=F64), [0.0, 0.5, 1.0, 1.5]
    )
    # step 1, x = 1: distances^2 (1, .25, 0, .25), the activity is the kernel, winner 2; the trace is x - w
    assert int(tkm(x1(1.0))) == 2
    kernel1 = [math.exp(-d / 2) for d in (1.0, 0.25, 0.0, 0.25)]
    assert tkm.activity[0].tolist() == pytest.approx(kernel1, abs=1e-15)
    assert tkm.trace[0, :, 0].tolist() == [1.0, 0.5, 0.0, -0.5]
    assert prototypes(tkm) == [0.0, 0.75, 1.0, 1.25]  # units 1, 2, 3 move by 0.5 * trace
    # step 2, x = 0: trace = (x - w) + 0.5 * trace = (.5, -.5, -1, -1.5); winner 0 moves with units 3 and 1
    kernel2 = [math.exp(-d / 2) for d in (0.0, 0.5625, 1.0, 1.5625)]
    expected_activity = [0.5 * a + k for a, k in zip(kernel1, kernel2, strict=True)]
    assert int(tkm(x1(0.0))) == 0
    assert tkm.activity[0].tolist() == pytest.approx(expected_activity, abs=1e-15)
    assert tkm.trace[0, :, 0].tolist() == [0.5, -0.5, -1.0, -1.5]
    assert prototypes(tkm) == [0.25, 0.5, 1.0, 0.5]


def test_tkm_activity_memory_decides_the_winner() -> None:
    """A unit that won strongly just now keeps winning an input slightly nearer another unit."""
    tkm = with_weights(TemporalKohonenMap(units=2, dim=1, gamma=0.9, width=0.1, dtype=F64).eval(), [0.0, 1.0])
    with torch.no_grad():
        tkm.activity.copy_(torch.tensor([[0.0, 1.0]], dtype=F64))
    assert int(tkm(x1(0.45))) == 1  # nearer unit 0, but unit 1's activity carries it


def test_tkm_width_scales_the_kernel() -> None:
    tkm = with_weights(TemporalKohonenMap(units=2, dim=1, width=0.5, dtype=F64), [0.0, 1.0])
    tkm(x1(0.5))
    assert tkm.activity[0].tolist() == pytest.approx([math.exp(-0.25 / 0.5)] * 2, abs=1e-15)


def test_tkm_tie_goes_to_the_lower_index() -> None:
    tkm = with_weights(TemporalKohonenMap(units=3, dim=1, dtype=F64), [0.0, 1.0, 0.0])
    assert int(tkm(x1(0.5))) == 0


def test_tkm_reset_state_clears_activity_trace_and_fired() -> None:
    tkm = TemporalKohonenMap(units=3, generator=torch.Generator().manual_seed(0))
    weight = tkm.weight.clone()
    tkm(torch.tensor([[0.3]]))
    tkm.reset_state()
    assert not tkm.activity.any() and not tkm.trace.any() and not tkm.fired.any()
    assert not torch.equal(tkm.weight, weight)  # learning is kept


def test_one_neural_gas_step_with_ranks() -> None:
    gas = with_weights(NeuralGas(units=4, dim=1, lr=0.5, decay=1.0, dtype=F64), [0.0, 0.25, 0.5, 1.0])
    x = 0.4  # distances 0.4, 0.15, 0.1, 0.6: ranks 2, 1, 0, 3
    before = prototypes(gas)
    assert int(gas(x1(x))) == 2
    ranks = [2, 1, 0, 3]
    expected = [w + 0.5 * math.exp(-r / 1.0) * (x - w) for w, r in zip(before, ranks, strict=True)]
    assert prototypes(gas) == pytest.approx(expected, abs=1e-15)


def test_neural_gas_ties_rank_the_lower_index_first() -> None:
    gas = with_weights(NeuralGas(units=3, dim=1, lr=0.5, decay=1.0, dtype=F64), [1.0, 0.0, 1.0])
    assert int(gas(x1(0.5))) == 0  # units 0, 1, 2 at equal distance: ranks 0, 1, 2
    assert prototypes(gas) == pytest.approx(
        [1.0 - 0.25, 0.0 + 0.25 * math.exp(-1.0), 1.0 - 0.25 * math.exp(-2.0)], abs=1e-15
    )


def test_online_kmeans_moves_only_the_winner_and_ties_go_low() -> None:
    km = with_weights(OnlineKMeans(units=3, dim=1, dtype=F64), [0.0, 0.5, 1.0])
    step = km.step(x1(0.75))  # equidistant from units 1 and 2
    assert int(step.winner) == 1
    assert prototypes(km) == [0.0, 0.5625, 1.0]
    assert not step.neighbours.any() and not step.reinitialised.any()


def test_multidimensional_distance() -> None:
    km = OnlineKMeans(units=2, dim=2, lr=0.5, dtype=F64)
    with torch.no_grad():
        km.weight.copy_(torch.tensor([[[0.0, 1.0], [1.0, 0.0]]], dtype=F64))
    assert int(km(torch.tensor([[0.9, 0.2]], dtype=F64))) == 1
    assert km.weight[0, 1].tolist() == pytest.approx([0.95, 0.1], abs=1e-15)


@pytest.mark.parametrize("cls", CLUSTERERS)
def test_fired_and_new(cls: Callable[..., Clusterer]) -> None:
    module = cls(units=4, filters=2, generator=torch.Generator().manual_seed(1))
    x = torch.rand(2, module.dim, generator=torch.Generator().manual_seed(2))
    first = module.step(x)
    assert first.new.tolist() == [True, True]
    assert module.fired.sum(1).tolist() == [1, 1]
    assert module.fired.gather(1, first.winner.unsqueeze(1)).all()
    again = module.step(x)
    assert again.new.tolist() == (again.winner != first.winner).tolist()


@pytest.mark.parametrize("cls", CLUSTERERS)
def test_eval_freezes_every_buffer(cls: Callable[..., Clusterer]) -> None:
    module = cls(units=5, filters=3, generator=torch.Generator().manual_seed(0)).eval()
    before = {name: b.clone() for name, b in module.named_buffers()}
    xs = torch.rand(10, 3, module.dim, generator=torch.Generator().manual_seed(1))
    for x in xs:
        step = module.step(x)
        assert torch.equal(step.winner, module.winner(x))
    for name, b in module.named_buffers():
        assert torch.equal(b, before[name]), name


@pytest.mark.parametrize("cls", CLUSTERERS)
def test_reset_parameters_redraws_weights_from_the_generator(cls: Callable[..., Clusterer]) -> None:
    a = cls(units=5, generator=torch.Generator().manual_seed(4))
    b = cls(units=5, generator=torch.Generator().manual_seed(5))
    b.reset_parameters(torch.Generator().manual_seed(4))
    assert torch.equal(a.weight, b.weight)
    assert 0 <= float(a.weight.min()) and float(a.weight.max()) < 1


def test_initial_weights_spread_readings_over_units() -> None:
    """Constant light levels across [0, 1] (lag vectors on the diagonal) win many different units."""
    som = RingSOM(generator=torch.Generator().manual_seed(0)).eval()
    levels = torch.linspace(0, 1, 50).unsqueeze(1).expand(50, 6)
    winners = {int(som(level.unsqueeze(0))) for level in levels}
    assert len(winners) >= 4


def test_ring_neighbour_table_excludes_the_unit_itself() -> None:
    table = RingSOM(units=4).neighbour_table()
    assert table.tolist() == [
        [False, True, False, True],
        [True, False, True, False],
        [False, True, False, True],
        [True, False, True, False],
    ]
    assert not OnlineKMeans(units=4).neighbour_table().any() and not NeuralGas(units=4).neighbour_table().any()


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: RingSOM(units=0), "units: expected an int >= 1, got 0"),
        (lambda: RingSOM(dim=2.5), "dim: expected an int >= 1"),  # type: ignore[arg-type]
        (lambda: RingSOM(lr=0.0), r"lr: expected a number in \(0, 1\]"),
        (lambda: RingSOM(radius=-1), "radius: expected an int >= 0"),
        (lambda: OnlineKMeans(filters=0), "filters"),
        (lambda: TemporalKohonenMap(gamma=1.0), r"gamma: expected a leak in \[0, 1\)"),
        (lambda: TemporalKohonenMap(width=0.0), "width"),
        (lambda: NeuralGas(decay=-1.0), "decay"),
        (lambda: NeuralGas(lr=1.5), "lr"),
    ],
)
def test_bad_settings(make: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        make()  # type: ignore[operator]


@pytest.mark.parametrize("cls", CLUSTERERS)
def test_rate_tables_are_recomputed_when_the_dtype_changes(cls: Callable[..., Clusterer]) -> None:
    """Built in float32 and moved to float64, a clusterer learns with lr itself, not lr rounded to float32."""
    moved = cls(units=4, dim=1, lr=0.1, generator=torch.Generator().manual_seed(0)).to(F64)
    native = cls(units=4, dim=1, lr=0.1, dtype=F64)
    with torch.no_grad():
        native.weight.copy_(moved.weight)
    x = torch.tensor([[0.3]], dtype=F64)
    moved(x)
    native(x)
    assert torch.equal(moved.weight, native.weight)
