"""The Temporal Kohonen Map of Chappell & Taylor (1993), as used by the paper (section 2.3.2)."""

from __future__ import annotations

import torch
from torch import Tensor

from neotorch._fixed import Fixed
from neotorch._grad_mode import without_grad
from neotorch._rows import update_rows
from neotorch._validation import check_positive
from neotorch.clusterer import RingClusterer, squared_distances


class TemporalKohonenMap(RingClusterer):
    r"""A ring of leaky-integrator units: recent inputs bias which unit wins now.

    Every unit keeps a leaky activity and the winner is the unit with the largest one (ties: lower index):

    .. math:: a_i(t) = \gamma\, a_i(t-1) + \exp\left(-\frac{\|x(t) - w_i(t)\|^2}{2\, \mathrm{width}^2}\right).

    The paper's update (its equation 5) sums the discounted differences over the whole history,
    ``w_i += lr * sum_k gamma^k (x(t-k) - w_i(t-k))``. A leaky trace kept for every unit computes the sum exactly,

    .. math:: e_i(t) = (x(t) - w_i(t)) + \gamma\, e_i(t-1), \qquad w_i \leftarrow w_i + \eta\, e_i(t),

    with ``x(t)`` and ``w_i(t)`` of the current step (before the update); the move is applied to the winner and
    its ring neighbours within ``radius`` (unit 0 and unit ``units - 1`` are neighbours). Activity and trace are
    updated only in training, like the weights: in eval mode the map is a frozen snapshot.

    ``trace_gamma`` sets the trace's leak apart from the activity's: 0 gives the plain Kohonen move
    ``w_i += lr * (x - w_i)`` of Chappell and Taylor's TKM, whose prototypes converge to the inputs they win; with
    the paper's sum (``trace_gamma = gamma``) a prototype converges to the leaky mean of the inputs at its wins,
    ``sum_k gamma^k x(t-k) / sum_k gamma^k``, which for a changing input (a flash in a lag vector) lies off every
    input it wins by up to ``gamma`` times the change.

    **Recruitment** (a :class:`~neotorch.NoveltyFilter` with ``recruit > 0``) puts an input into a unit's weights
    for that unit to win the step. The winner here is the unit of largest activity, not the nearest, so the
    recruited unit is given the activity that makes it the step's winner (just above the best other unit's after
    this input) and a zero trace; otherwise a unit whose activity carries the last few inputs keeps winning an
    input that lies far from its prototype, and every such input is novel and recruits again.

    The paper's TKM takes the newest reading only (``dim = 1`` on the robot): its activity is the memory of the
    past that the other networks get from a lag vector.

    Args:
        units: units on the ring (12 on the robot).
        dim: input dimension (1: the newest reading).
        lr: the learning rate ``eta`` (``0 < lr <= 1``). The trace sums up to ``1 / (1 - gamma)`` steps of
            difference, so the effective rate on a steady input is ``lr / (1 - gamma)``.
        gamma: the leak (``0 <= gamma < 1``); 0.4 lets only the last two or three inputs matter.
        radius: how many ring neighbours on each side learn with the winner (0: the winner only).
        width: the kernel width (> 0). With ``width = 1`` (the paper's kernel) inputs in ``[0, 1]`` only span
            ``exp(-0.5)`` to 1; a smaller width (0.1 to 0.3) separates light levels more sharply.
        trace_gamma: the leak of the update's trace (``0 <= trace_gamma < 1``); ``None``, the default: ``gamma``
            (the paper's equation 5). 0: the plain Kohonen update.
        filters, generator, device, dtype: as for :class:`~neotorch.Clusterer`.

    Shape:
        - input: ``(filters, dim)``.
        - output: ``(filters,)`` long, the winners.

    Buffers:
        ``weight`` ``(filters, units, dim)`` (uniform on ``[0, 1)`` from ``generator``), ``activity``
        ``(filters, units)`` and ``trace`` ``(filters, units, dim)`` (start at 0; :meth:`reset_state` zeroes
        them), ``fired`` and ``active`` ``(filters, units)`` bool.

    Example::

        >>> tkm = TemporalKohonenMap(units=4, width=0.2, generator=torch.Generator().manual_seed(0))
        >>> tkm.weight.flatten()
        tensor([0.4963, 0.7682, 0.0885, 0.1320])
        >>> [int(tkm(torch.tensor([[r]]))) for r in (0.9, 0.9, 0.1, 0.1, 0.1)]
        [1, 1, 3, 3, 3]
        >>> tkm.activity
        tensor([[0.2831, 0.0789, 0.3811, 1.2671]])
    """

    activity: Tensor
    trace: Tensor
    #: settings, fixed at construction (derived state depends on them)
    gamma = Fixed[float]()
    width = Fixed[float]()
    trace_gamma = Fixed[float]()

    def __init__(
        self,
        units: int = 12,
        dim: int = 1,
        lr: float = 0.25,
        gamma: float = 0.4,
        radius: int = 1,
        width: float = 1.0,
        trace_gamma: float | None = None,
        *,
        filters: int = 1,
        generator: torch.Generator | None = None,
        device: torch.device | str | None = None,
        dtype: torch.dtype | None = None,
    ) -> None:
        super().__init__(
            units, dim, lr=lr, radius=radius, filters=filters, generator=generator, device=device, dtype=dtype
        )
        self.gamma = float(gamma)
        if not 0 <= self.gamma < 1:
            raise ValueError(f"gamma: expected a leak in [0, 1), got {gamma!r}")
        self.width = check_positive("width", width)
        self.trace_gamma = self.gamma if trace_gamma is None else float(trace_gamma)
        if not 0 <= self.trace_gamma < 1:
            raise ValueError(f"trace_gamma: expected a leak in [0, 1), got {trace_gamma!r}")
        self._kernel_scale = -0.5 / self.width**2
        self.register_buffer("activity", torch.zeros_like(self.weight[..., 0]))
        self.register_buffer("trace", torch.zeros_like(self.weight))

    @without_grad
    def reset_state(self) -> None:
        """Forget which units have fired and zero the activity and the trace; the weights stay."""
        super().reset_state()
        self.activity.zero_()
        self.trace.zero_()

    def _recruited(self, rows: Tensor, unit: Tensor, x: Tensor) -> None:
        """The recruited units win this step (see the class docstring): a zero trace, and the activity that puts
        theirs after ``x`` just above the best unit's."""
        self.trace[rows, unit] = 0.0
        if self.gamma == 0:  # the activity is the kernel: the recruited unit's is 1, the largest there is
            return
        kernel = self._kernel(x.index_select(0, rows), self.weight.index_select(0, rows))[1]
        best = self.activity.index_select(0, rows).mul(self.gamma).add_(kernel).amax(1)
        own = kernel.gather(1, unit.unsqueeze(1)).squeeze(1)
        self.activity[rows, unit] = best.sub_(own).div_(self.gamma).add_(1e-6)

    def _kernel(self, x: Tensor, weight: Tensor | None = None) -> tuple[Tensor, Tensor]:
        """``(diff, k)``: ``x - w`` and the Gaussian kernel ``exp(-||x - w||^2 / (2 width^2))``, against ``weight``
        (``None``: all of the map's, for every filter)."""
        diff, d2 = squared_distances(x, self.weight if weight is None else weight)
        return diff, d2.mul_(self._kernel_scale).exp_()

    def _learn(self, x: Tensor, active: Tensor | None) -> tuple[Tensor, Tensor]:
        if not self.training:
            return self._winner(x), self._no_units
        diff, kernel = self._kernel(x)
        winner = self._best(self._leak(self.activity, kernel, active), largest=True)
        self._move(winner, self._leak(self.trace, diff, active, self.trace_gamma), active)
        return winner, self._no_units

    def _leak(self, state: Tensor, drive: Tensor, active: Tensor | None, leak: float | None = None) -> Tensor:
        """``leak * state + drive`` (``leak`` default ``gamma``), kept in ``state`` in the ``active`` filters (all for
        ``None``); every row."""
        leak = self.gamma if leak is None else leak
        if active is None:
            return state.mul_(leak).add_(drive)
        leaked = state.mul(leak).add_(drive)
        update_rows(state, leaked, active)
        return leaked

    def _winner(self, x: Tensor) -> Tensor:
        return self._best(self.activity.mul(self.gamma).add_(self._kernel(x)[1]), largest=True)

    def extra_repr(self) -> str:
        trace = "" if self.trace_gamma == self.gamma else f", trace_gamma={self.trace_gamma}"
        return f"{super().extra_repr()}, gamma={self.gamma}, width={self.width}{trace}"
