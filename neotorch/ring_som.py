"""The ring-shaped self-organising map of the paper's robot (section 2.3.1)."""

from __future__ import annotations

import torch

from neotorch.clusterer import RingClusterer


class RingSOM(RingClusterer):
    r"""A Kohonen self-organising map whose units form a ring, learning with constant rate and neighbourhood.

    The winner ``k`` is the unit with the smallest squared distance ``d_i = ||x - w_i||^2`` (ties: lower index).
    In training the winner and every unit within ``radius`` of it on the ring (unit 0 and unit ``units - 1`` are
    neighbours) move towards the input:

    .. math:: w_i \leftarrow w_i + \eta_i (x - w_i), \quad \mathrm{ring}(i, k) \le \mathrm{radius},

    with :math:`\eta_k =` ``lr`` for the winner and :math:`\eta_i =` ``neighbour_lr`` for its neighbours.

    The learning rate and the neighbourhood stay constant, so the map never stops learning (the paper: 12 units,
    nearest neighbours, ``eta = 0.25``).

    Args:
        units: units on the ring (12 on the robot).
        dim: input dimension (6: a lag vector of the current and five previous readings).
        lr: the learning rate ``eta`` (``0 < lr <= 1``). Larger follows new inputs faster and forgets old ones
            faster; 0.25 moves a unit three quarters of the way to a repeated input in five presentations.
        radius: how many units on each side of the winner learn with it (0: the winner only). Neighbours pulled
            along at the full rate end up close to the winner's prototype.
        neighbour_lr: the neighbours' learning rate (``None``, the default: ``lr``, the paper's map). Lower keeps
            a unit that the winner's neighbourhood passes over standing for what it stood for.
        filters, generator, device, dtype: as for :class:`~neotorch.Clusterer`.

    Shape:
        - input: ``(filters, dim)``.
        - output: ``(filters,)`` long, the winners.

    Buffers:
        ``weight`` ``(filters, units, dim)`` (uniform on ``[0, 1)`` from ``generator``), ``fired`` and ``active``
        ``(filters, units)`` bool.

    Example::

        >>> som = RingSOM(units=3, dim=2, generator=torch.Generator().manual_seed(0))
        >>> x = torch.tensor([[0.5, 0.5]])
        >>> som(x)
        tensor([2])
        >>> som.fired
        tensor([[False, False,  True]])
        >>> som.neighbours(som.winner(x))
        tensor([[ True,  True, False]])
    """

    def __init__(
        self,
        units: int = 12,
        dim: int = 6,
        lr: float = 0.25,
        radius: int = 1,
        *,
        neighbour_lr: float | None = None,
        filters: int = 1,
        generator: torch.Generator | None = None,
        device: torch.device | str | None = None,
        dtype: torch.dtype | None = None,
    ) -> None:
        super().__init__(
            units,
            dim,
            lr=lr,
            radius=radius,
            neighbour_lr=neighbour_lr,
            filters=filters,
            generator=generator,
            device=device,
            dtype=dtype,
        )
