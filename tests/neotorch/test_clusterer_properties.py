"""Property tests: each learning step moves units straight towards the input by their rate."""

from __future__ import annotations

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from neotorch import NeuralGas, OnlineKMeans, RingSOM
from neotorch.clusterer import squared_distances

F64 = torch.float64
seeds = st.integers(min_value=0, max_value=2**31 - 1)
rates = st.floats(min_value=0.01, max_value=1.0)


def inputs(seed: int, filters: int, dim: int) -> torch.Tensor:
    return torch.rand(filters, dim, generator=torch.Generator().manual_seed(seed + 1), dtype=F64)


@settings(max_examples=60, deadline=None)
@given(seeds, rates, st.integers(min_value=0, max_value=3))
def test_ring_som_shrinks_the_distance_of_learning_units_by_one_minus_lr(seed: int, lr: float, radius: int) -> None:
    som = RingSOM(units=7, dim=3, lr=lr, radius=radius, filters=3, generator=torch.Generator().manual_seed(seed),
                  dtype=F64)
    x = inputs(seed, 3, 3)
    before = squared_distances(x, som.weight)[1]
    step = som.step(x)
    after = squared_distances(x, som.weight)[1]
    learned = step.neighbours.clone().scatter_(1, step.winner.unsqueeze(1), True)
    assert torch.allclose(after[learned], (1 - lr) ** 2 * before[learned], rtol=1e-9, atol=1e-15)
    assert torch.equal(after[~learned], before[~learned])
    assert torch.equal(step.winner, before.argmin(1))


@settings(max_examples=60, deadline=None)
@given(seeds, rates)
def test_online_kmeans_moves_the_nearest_prototype_only(seed: int, lr: float) -> None:
    km = OnlineKMeans(units=5, dim=2, lr=lr, filters=2, generator=torch.Generator().manual_seed(seed), dtype=F64)
    x = inputs(seed, 2, 2)
    before = squared_distances(x, km.weight)[1]
    winner = km(x)
    after = squared_distances(x, km.weight)[1]
    moved = torch.nn.functional.one_hot(winner, 5).bool()
    assert torch.allclose(after[moved], (1 - lr) ** 2 * before[moved], rtol=1e-9, atol=1e-15)
    assert torch.equal(after[~moved], before[~moved])


@settings(max_examples=60, deadline=None)
@given(seeds, rates, st.floats(min_value=0.05, max_value=5.0))
def test_neural_gas_never_moves_a_unit_away_and_keeps_the_winner_nearest(seed: int, lr: float, decay: float) -> None:
    gas = NeuralGas(units=6, dim=2, lr=lr, decay=decay, filters=2, generator=torch.Generator().manual_seed(seed),
                    dtype=F64)
    x = inputs(seed, 2, 2)
    before = squared_distances(x, gas.weight)[1]
    winner = gas(x)
    after = squared_distances(x, gas.weight)[1]
    assert bool((after <= before + 1e-15).all())
    assert torch.equal(after.argmin(1), winner)  # the winner moves most, so it stays the nearest
