"""Row masks: the ``active`` option of the modules' ``forward``, which lets only some filters of a bank learn.

``active`` is a ``(filters,)`` bool tensor (``None``: every filter). A filter whose row is False sees the input and
reports what it would have made of it, and its state is left exactly as it was (every buffer, bit for bit), as if
the call had not happened; the rows that are True learn exactly as those filters would alone.
"""

from __future__ import annotations

import torch
from torch import Tensor


def check_active(name: str, active: object, filters: int, like: Tensor) -> Tensor:
    """Check that ``active`` is a ``(filters,)`` bool tensor on the device of ``like``; return it.

    >>> check_active("RingSOM active", torch.ones(3), 3, torch.zeros(1))
    Traceback (most recent call last):
    ...
    ValueError: RingSOM active: expected a bool tensor of shape (3,) (filters,) on cpu, got dtype torch.float32
    """
    expected = f"{name}: expected a bool tensor of shape ({filters},) (filters,) on {like.device}, got"
    if not isinstance(active, Tensor):
        # ValueError, not TypeError: the modules promise one exception type for every bad input
        raise ValueError(f"{expected} {type(active).__name__}")  # noqa: TRY004
    if tuple(active.shape) != (filters,):
        raise ValueError(f"{expected} shape {tuple(active.shape)}")
    if active.dtype != torch.bool:
        raise ValueError(f"{expected} dtype {active.dtype}")
    if active.device != like.device:
        raise ValueError(f"{expected} one on {active.device}")
    return active


def rows(active: Tensor, like: Tensor) -> Tensor:
    """``active`` shaped to broadcast over the rows of ``like`` (``(filters, 1, ...)``)."""
    return active.view((-1,) + (1,) * (like.dim() - 1))


def update_rows(buffer: Tensor, value: Tensor, active: Tensor | None) -> Tensor:
    """Write ``value`` into ``buffer`` in place, in the rows that are ``active`` only (all of them for ``None``)."""
    if active is None:
        return buffer.copy_(value)
    return buffer.copy_(value.where(rows(active, buffer), buffer))
