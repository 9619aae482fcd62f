"""The sparse update of large prototype clusterers moves exactly the weights the full update moves, bit for bit."""

from __future__ import annotations

import copy

import pytest
import torch

from neotorch import OnlineKMeans, PrototypeClusterer, RingSOM, TemporalKohonenMap
from neotorch.clusterer import SPARSE_FROM


def large(kind: str, dtype: torch.dtype) -> PrototypeClusterer:
    generator = torch.Generator().manual_seed(1)
    if kind == "som":
        return RingSOM(200, 96, lr=0.3, radius=2, filters=3, generator=generator, dtype=dtype)
    if kind == "kmeans":
        return OnlineKMeans(128, 128, lr=0.1, filters=3, generator=generator, dtype=dtype)
    return TemporalKohonenMap(128, 128, radius=1, width=2.0, filters=3, generator=generator, dtype=dtype)


@pytest.mark.parametrize("kind", ["som", "kmeans", "tkm"])
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_sparse_update_equals_the_full_update(kind: str, dtype: torch.dtype) -> None:
    sparse = large(kind, dtype)
    full = copy.deepcopy(sparse)
    full._sparse = False  # the full multiply-add over every row, the path small clusterers take
    assert sparse._sparse and sparse.units * sparse.dim >= SPARSE_FROM
    xs = torch.rand(40, 3, sparse.dim, generator=torch.Generator().manual_seed(2), dtype=dtype)
    for x in xs:
        assert torch.equal(sparse(x), full(x))
        assert torch.equal(sparse.weight, full.weight)
    assert not torch.equal(sparse.weight, large(kind, dtype).weight)  # it did learn


def test_sparse_update_survives_a_dtype_move() -> None:
    sparse = large("som", torch.float32).to(torch.float64)
    full = copy.deepcopy(sparse)
    full._sparse = False
    assert sparse._moving_rates.dtype == torch.float64
    for x in torch.rand(10, 3, 96, generator=torch.Generator().manual_seed(3), dtype=torch.float64):
        sparse(x), full(x)
    assert torch.equal(sparse.weight, full.weight)


def test_small_or_uneven_neighbourhoods_use_the_full_update() -> None:
    assert not RingSOM(12, 6)._sparse  # 12 x 6 is below SPARSE_FROM
    assert not RingSOM(200, 96, radius=40)._sparse  # most units move
    uneven = torch.eye(200, dtype=torch.bool)
    uneven[0, 1] = True
    assert not PrototypeClusterer(200, 96, neighbourhood=uneven, lr=0.5)._sparse
