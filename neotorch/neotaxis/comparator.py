"""The comparator and its bypass (the paper's Figure 4): which sensor a robot turns to."""

from __future__ import annotations

import torch
from torch import Tensor

__all__ = ["comparator"]


def comparator(
    novelty: Tensor,
    candidate: Tensor,
    new: Tensor,
    reading: Tensor,
    *,
    bypass: bool = True,
) -> Tensor:
    """The comparator with its bypass, on ``(B, S)`` tensors; returns the chosen sensor ``(B,)`` or -1.

    New candidates (``candidate & new``) come first and among them the strongest ``reading`` wins;
    without one, the candidate with the largest ``novelty``; ties go to the lower sensor index.

    >>> novelty = torch.tensor([[0.9, 1.0, 0.5, 0.2], [0.3, 0.2, 0.1, 0.0]])
    >>> candidate = novelty > 0.4
    >>> new = torch.tensor([[True, True, False, False], [False] * 4])
    >>> reading = torch.tensor([[0.8, 0.6, 0.9, 0.1], [0.5] * 4])
    >>> comparator(novelty, candidate, new, reading).tolist()
    [0, -1]
    >>> comparator(novelty, candidate, new, reading, bypass=False).tolist()
    [1, -1]
    """
    sensors = novelty.shape[-1]
    favoured = candidate & new if bypass else torch.zeros_like(candidate)
    use_new = favoured.any(-1, keepdim=True)
    pool = torch.where(use_new, favoured, candidate)
    key = torch.where(use_new, reading, novelty)
    # key in [0, 1] (novelty and readings); rank by key, then by lower index, among the pool only
    order = torch.arange(sensors, 0, -1, device=novelty.device, dtype=key.dtype) / (sensors + 1)
    score = torch.where(pool, key * (sensors + 1) + order, torch.full_like(key, -1.0))
    choice = score.argmax(-1)
    return torch.where(pool.any(-1), choice, torch.full_like(choice, -1))
