"""Neural Gas (Martinetz, Berkovich & Schulten, 1993) with constant parameters, for online novelty filtering."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Self

import torch
from torch import Tensor

from neotorch._fixed import Fixed
from neotorch._rows import rows
from neotorch._validation import check_fraction, check_positive
from neotorch.clusterer import Clusterer, squared_distances


def rank_rates(units: int, lr: float, decay: float) -> list[float]:
    """The learning rate of each distance rank: ``lr * exp(-rank / decay)`` for rank 0 .. units - 1.

    >>> [round(r, 4) for r in rank_rates(3, 0.25, 0.5)]
    [0.25, 0.0338, 0.0046]
    """
    return [lr * math.exp(-rank / decay) for rank in range(units)]


class NeuralGas(Clusterer):
    r"""Neural Gas: every unit learns, by a rate that falls with its distance rank.

    Rank the units by squared distance to the input, rank 0 for the nearest (the winner; ties to the lower
    index, by a stable sort). In training every unit moves by

    .. math:: w_i \leftarrow w_i + \epsilon\, e^{-\mathrm{rank}_i / \lambda} (x - w_i).

    Martinetz anneals ``epsilon`` and ``lambda``; here both stay constant so that the network keeps learning
    online, like the paper's other networks. There is no fixed topology (:meth:`neighbours` is all False).

    Args:
        units: number of units (12 on the robot).
        dim: input dimension (6 for the robot's lag vector).
        lr: ``epsilon``, the winner's learning rate (``0 < lr <= 1``); default 0.25, the paper's ``eta``.
        decay: ``lambda`` (> 0), how far down the ranking learning reaches. The default 0.5 moves the
            second-nearest unit by 0.135 of the winner's step and the third by 0.018: close to online K-means
            (``decay -> 0``), but no unit is left stranded. Large values drag every unit to the mean of the data.
        filters, generator, device, dtype: as for :class:`~neotorch.Clusterer`.

    Shape:
        - input: ``(filters, dim)``.
        - output: ``(filters,)`` long, the winners.

    Buffers:
        ``weight`` ``(filters, units, dim)`` (uniform on ``[0, 1)`` from ``generator``), ``fired`` and ``active``
        ``(filters, units)`` bool.

    Example::

        >>> gas = NeuralGas(units=3, dim=1, generator=torch.Generator().manual_seed(0))
        >>> gas.weight.flatten()
        tensor([0.4963, 0.7682, 0.0885])
        >>> gas(torch.tensor([[1.0]]))
        tensor([1])
        >>> gas.weight.flatten()
        tensor([0.5133, 0.8262, 0.0927])
    """

    _rank_rates: Tensor
    #: settings, fixed at construction (derived state depends on them)
    lr = Fixed[float]()
    decay = Fixed[float]()

    def __init__(
        self,
        units: int = 12,
        dim: int = 6,
        lr: float = 0.25,
        decay: float = 0.5,
        *,
        filters: int = 1,
        generator: torch.Generator | None = None,
        device: torch.device | str | None = None,
        dtype: torch.dtype | None = None,
    ) -> None:
        super().__init__(units, dim, filters=filters, generator=generator, device=device, dtype=dtype)
        self.lr = check_fraction("lr", lr)
        self.decay = check_positive("decay", decay)
        self.register_buffer("_rank_rates", self._rate_table(), persistent=False)

    def _rate_table(self) -> Tensor:
        """``(filters, units)``: the rate of each rank (:func:`rank_rates`), in ``weight``'s dtype and device."""
        rates = torch.tensor(rank_rates(self.units, self.lr, self.decay), dtype=self.weight.dtype)
        return rates.to(self.weight.device).expand(self.filters, self.units).contiguous()

    def _apply(self, fn: Callable[[Tensor], Tensor], recurse: bool = True) -> Self:
        # the rates are derived: recompute them in the new dtype rather than round the old ones
        super()._apply(fn, recurse)  # type: ignore[no-untyped-call]  # torch leaves _apply unannotated
        self._rank_rates = self._rate_table()
        return self

    def _learn(self, x: Tensor, active: Tensor | None) -> tuple[Tensor, Tensor]:
        diff, d2 = squared_distances(x, self.weight)
        if not self.training:
            return self._best(d2, largest=False), self._no_units
        order = torch.argsort(d2, dim=1, stable=True)
        rates = torch.empty_like(d2).scatter_(1, order, self._rank_rates)
        if active is not None:  # a rate of 0 changes no finite weight
            rates.mul_(rows(active, rates))
        self.weight.addcmul_(rates.unsqueeze(2), diff)
        return order[:, 0], self._no_units

    def _winner(self, x: Tensor) -> Tensor:
        return self._best(squared_distances(x, self.weight)[1], largest=False)

    def extra_repr(self) -> str:
        return f"{super().extra_repr()}, lr={self.lr}, decay={self.decay}"
