"""Online K-means, the winner-only clusterer of the paper (section 2.3.3)."""

from __future__ import annotations

import torch

from neotorch._validation import check_count
from neotorch.clusterer import PrototypeClusterer


class OnlineKMeans(PrototypeClusterer):
    r"""Online (sequential) K-means: ``units`` prototypes ``mu``, only the nearest one learns.

    The winner ``k`` is the prototype with the smallest squared distance ``||x - mu_k||^2`` (ties: lower index);
    in training it alone moves towards the input,

    .. math:: \Delta \mu_k = \eta (x - \mu_k),

    a stochastic step on the sum-of-squares clustering cost ``J = sum_j sum_{n in S_j} ||x^n - mu_j||^2``. There
    is no topology: :meth:`neighbours` is all False.

    Args:
        units: the number of prototypes ``K`` (12 on the robot).
        dim: input dimension (6 for the robot's lag vector).
        lr: the learning rate ``eta`` (``0 < lr <= 1``); a constant rate keeps tracking a changing world.
        filters, generator, device, dtype: as for :class:`~neotorch.Clusterer`.

    Shape:
        - input: ``(filters, dim)``.
        - output: ``(filters,)`` long, the winners.

    Buffers:
        ``weight`` ``(filters, units, dim)`` (the prototypes, uniform on ``[0, 1)`` from ``generator``),
        ``fired`` and ``active`` ``(filters, units)`` bool.

    Example::

        >>> km = OnlineKMeans(units=2, dim=1, lr=0.5, generator=torch.Generator().manual_seed(0))
        >>> km.weight
        tensor([[[0.4963],
                 [0.7682]]])
        >>> km(torch.tensor([[1.0]]))
        tensor([1])
        >>> km.weight
        tensor([[[0.4963],
                 [0.8841]]])
    """

    def __init__(
        self,
        units: int = 12,
        dim: int = 6,
        lr: float = 0.25,
        *,
        filters: int = 1,
        generator: torch.Generator | None = None,
        device: torch.device | str | None = None,
        dtype: torch.dtype | None = None,
    ) -> None:
        super().__init__(
            units,
            dim,
            neighbourhood=torch.eye(check_count("units", units), dtype=torch.bool),
            lr=lr,
            filters=filters,
            generator=generator,
            device=device,
            dtype=dtype,
        )
