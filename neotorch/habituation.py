"""Habituable synapses: Stanley's model of habituation (the paper, section 2.1, equation 1)."""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

from neotorch._fixed import Fixed
from neotorch._grad_mode import without_grad
from neotorch._rows import check_active, update_rows
from neotorch._validation import check_count, check_input, check_non_negative, check_positive

#: the integrators :class:`Habituation` accepts
INTEGRATORS = ("exact", "euler")


def step_decay(alpha: float, dt: float, time_constant: float, integrator: str) -> float:
    """The factor ``M`` by which ``y - y_inf`` shrinks in one step of length ``dt``.

    ``exp(-alpha * dt / time_constant)`` for the exact step, ``1 - alpha * dt / time_constant`` for Euler.

    >>> round(step_decay(1.05, 1.0, 20.0, "exact"), 6)
    0.948854
    >>> step_decay(1.0, 1.0, 4.0, "euler")
    0.75
    """
    rate = alpha * dt / time_constant
    return math.exp(-rate) if integrator == "exact" else 1.0 - rate


class Habituation(nn.Module):
    r"""A layer of habituable synapses (Stanley, 1976), for ``filters`` independent networks.

    Each synapse's efficacy ``y`` follows

    .. math:: \tau \frac{dy}{dt} = \alpha (y_0 - y) - S,

    where ``S >= 0`` is the stimulus it receives. Under a constant ``S`` it levels off at the resting level
    ``y_inf = y0 - S / alpha``. One call of :meth:`forward` advances one step of length ``dt``, with ``S`` held
    constant over the step:

    * ``integrator="exact"`` (default): the closed-form step ``y <- y_inf + (y - y_inf) * exp(-alpha*dt/tau)``,
      exact for any ``dt``;
    * ``integrator="euler"``: ``y <- y + dt/tau * (alpha*(y0 - y) - S)``. Settings with ``alpha*dt/tau >= 1``
      overshoot the resting level and are refused (use the exact integrator).

    Both steps are affine in ``y``: the module precomputes per-step coefficients so that a step is
    ``y <- y * M + Q`` (see :meth:`coefficients`), which makes forgetting cost nothing extra.

    **Steps of other lengths.** ``forward(stimulus, dt=...)`` advances one step of another length, a number or
    one per filter (``(filters,)``): irregularly timed readings take a step of the time since the one before, and
    a gap in the readings is a step with ``S = 0`` of the gap's length, over which every synapse recovers by
    exactly as much as that time allows. With the exact integrator a step of ``a + b`` equals a step of ``a`` then
    one of ``b`` under the same stimulus (to rounding); a step of length 0 changes nothing.

    Synapses with ``S = 0``:

    * ``forgetting=True``: they integrate the same equation with ``S = 0`` and recover towards ``y0``, with the
      time constant ``recovery_tau`` (``None``: ``tau``, Stanley's single equation). A slower recovery
      (``recovery_tau > tau``) lets frequently repeated stimuli stay habituated between presentations.
    * ``forgetting=False``: they receive no input and keep their efficacy exactly.

    **Clamp.** The efficacy is kept in ``[0, y0]``: after each step it is clamped there. With ``S <= alpha * y0``
    (for example ``S = 1`` and ``alpha >= 1`` with ``y0 = 1``) the step never leaves the interval, so the clamp
    changes nothing; with the paper's robot constants (``alpha = 0.5``) the resting level ``y0 - S/alpha`` is
    negative, and the efficacy then stops at 0 instead.

    Args:
        units: synapses per filter.
        tau: the habituation time constant, in the same unit as ``dt`` (> 0). The number of steps of ``S = 1``
            to fall most of the way to the resting level is a few times ``tau / alpha``; the paper's Figure 1 uses
            20, later work by the same group 3.33 for a winner.
        alpha: the recovery constant (> 0); it sets the resting level ``y0 - S/alpha`` (1.05 and 1.2 in Figure 1).
        y0: the resting (initial) efficacy (> 0).
        forgetting: whether synapses with ``S = 0`` recover towards ``y0``.
        recovery_tau: the time constant while ``S = 0`` (> 0), or ``None`` for ``tau``.
        integrator: ``"exact"`` or ``"euler"``.
        dt: the length of one step (> 0).
        filters: the number of independent filters (leading dimension).
        device, dtype: where and in what precision the efficacy is kept.

    Shape:
        - stimulus: ``(filters, units)``, finite, ``>= 0``, in the module's dtype.
        - output: ``(filters, units)``, the efficacy after the step.

    Buffers:
        - ``efficacy`` ``(filters, units)``: the synaptic efficacies, starting at ``y0``; :meth:`reset_state`
          puts them back.

    In eval mode :meth:`forward` changes nothing and returns (a copy of) the current efficacy.

    Example (Figure 1's first step, and a recovering synapse)::

        >>> h = Habituation(2, tau=20.0, alpha=1.05, dtype=torch.float64)
        >>> h(torch.tensor([[1.0, 0.0]], dtype=torch.float64))
        tensor([[0.9512, 1.0000]], dtype=torch.float64)
        >>> h(torch.tensor([[0.0, 0.0]], dtype=torch.float64))
        tensor([[0.9537, 1.0000]], dtype=torch.float64)
    """

    efficacy: Tensor
    #: settings, fixed at construction (derived state depends on them)
    units = Fixed[int]()
    filters = Fixed[int]()
    tau = Fixed[float]()
    alpha = Fixed[float]()
    y0 = Fixed[float]()
    dt = Fixed[float]()
    forgetting = Fixed[bool]()
    recovery_tau = Fixed[float | None]()
    integrator = Fixed[str]()

    def __init__(
        self,
        units: int,
        *,
        tau: float,
        alpha: float,
        y0: float = 1.0,
        forgetting: bool = True,
        recovery_tau: float | None = None,
        integrator: str = "exact",
        dt: float = 1.0,
        filters: int = 1,
        device: torch.device | str | None = None,
        dtype: torch.dtype | None = None,
    ) -> None:
        super().__init__()
        self.units = check_count("units", units)
        self.filters = check_count("filters", filters)
        self.tau = check_positive("tau", tau)
        self.alpha = check_positive("alpha", alpha)
        self.y0 = check_positive("y0", y0)
        self.dt = check_positive("dt", dt)
        self.forgetting = bool(forgetting)
        self.recovery_tau = None if recovery_tau is None else check_positive("recovery_tau", recovery_tau)
        if integrator not in INTEGRATORS:
            raise ValueError(f"integrator: expected one of {INTEGRATORS}, got {integrator!r}")
        self.integrator = integrator
        recovery = self.tau if self.recovery_tau is None else self.recovery_tau
        self._refuse_overshoot(self.dt)
        self._decay = step_decay(self.alpha, self.dt, self.tau, integrator)
        self._recovery_decay = step_decay(self.alpha, self.dt, recovery, integrator)
        self.register_buffer("efficacy", torch.full((self.filters, units), self.y0, device=device, dtype=dtype))

    @without_grad
    def reset_state(self) -> None:
        """Put every efficacy back to ``y0``."""
        self.efficacy.fill_(self.y0)

    def resting_level(self, stimulus: float) -> float:
        """Where the efficacy levels off under a constant stimulus: ``y0 - S/alpha`` clamped to ``[0, y0]``.

        >>> round(Habituation(1, tau=20.0, alpha=1.2).resting_level(1.0), 4)
        0.1667
        """
        return min(self.y0, max(0.0, self.y0 - stimulus / self.alpha))

    def stays_in_range(self, max_stimulus: float) -> bool:
        """Whether steps with stimuli in ``[0, max_stimulus]`` keep an efficacy in ``[0, y0]`` without the clamp.

        Both integrators move ``y`` part of the way towards ``y0 - S/alpha`` and never past it, so this holds
        exactly when that resting level is not negative.

        >>> Habituation(1, tau=0.1, alpha=0.5).stays_in_range(1.0)
        False
        """
        return max_stimulus <= self.alpha * self.y0

    def coefficients(self, stimulus: Tensor, dt: float | Tensor | None = None) -> tuple[Tensor, Tensor]:
        """The affine step for ``stimulus``: ``(M, Q)`` such that one step is ``y <- y * M + Q`` (before the clamp).

        A pure function of the stimulus, of any shape; :class:`~neotorch.NoveltyFilter` tabulates it once per
        winner. ``M`` is :func:`step_decay` (of ``tau`` where ``S > 0``, of ``recovery_tau`` where ``S = 0``) and
        ``Q = (y0 - S/alpha) * (1 - M)``; without forgetting, ``M = 1`` and ``Q = 0`` where ``S = 0``.

        ``dt``: the step's length, ``None`` for the module's ``dt`` (its precomputed decays), or a number ``>= 0``
        or a tensor that broadcasts against ``stimulus`` (:meth:`check_step` checks one).

        >>> h = Habituation(2, tau=20.0, alpha=1.05, dtype=torch.float64)
        >>> m, q = h.coefficients(torch.tensor([1.0, 0.0], dtype=torch.float64))
        >>> m
        tensor([0.9489, 0.9489], dtype=torch.float64)
        >>> q
        tensor([0.0024, 0.0511], dtype=torch.float64)
        >>> h.coefficients(torch.tensor([1.0, 0.0], dtype=torch.float64), dt=2.0)[0]  # M for two steps: M**2
        tensor([0.9003, 0.9003], dtype=torch.float64)
        """
        stimulated = stimulus > 0
        if dt is None:
            decay = torch.full_like(stimulus, self._recovery_decay).masked_fill_(stimulated, self._decay)
        else:
            recovery = self.tau if self.recovery_tau is None else self.recovery_tau
            rate = torch.full_like(stimulus, self.alpha / recovery).masked_fill_(stimulated, self.alpha / self.tau)
            elapsed = (rate * dt).neg_()
            decay = elapsed.exp_() if self.integrator == "exact" else elapsed.add_(1.0)
        offset = (self.y0 - stimulus / self.alpha) * (1.0 - decay)
        if not self.forgetting:
            resting = stimulated.logical_not_()
            decay.masked_fill_(resting, 1.0)
            offset.masked_fill_(resting, 0.0)
        return decay, offset

    @without_grad
    def forward(
        self,
        stimulus: Tensor,
        *,
        dt: float | Tensor | None = None,
        active: Tensor | None = None,
        validate: bool = True,
    ) -> Tensor:
        """Advance one step with ``stimulus`` ``(filters, units)`` and return the new efficacy.

        ``dt``: the step's length, ``None`` for the module's ``dt``, a number or one per filter ``(filters,)``
        (see :meth:`check_step`). ``active`` ``(filters,)`` bool: the filters that take the step (``None``: all);
        the others keep their efficacy exactly. ``validate=False`` skips the input checks (shape, dtype, device,
        finite, ``>= 0``).
        """
        if validate:
            check_input(
                "Habituation stimulus",
                stimulus,
                (self.filters, self.units),
                "(filters, units)",
                self.efficacy,
                minimum=0.0,
            )
            if dt is not None:
                dt = self.check_step(dt)
            if active is not None:
                check_active("Habituation active", active, self.filters, self.efficacy)
        if not self.training:
            return self.efficacy.clone()
        if isinstance(dt, Tensor):
            dt = dt.unsqueeze(1)
        decay, offset = self.coefficients(stimulus, dt)
        return self.advance(decay, offset, clamp=True, active=active).clone()

    def check_step(self, dt: float | Tensor) -> float | Tensor:
        """``dt`` if it is a valid step length: a number, or a ``(filters,)`` tensor of the module's dtype and
        device, finite and ``>= 0``, and short enough for the Euler integrator (``alpha * dt / tau < 1`` for
        both time constants). Raises ValueError otherwise.

        >>> Habituation(1, tau=2.0, alpha=1.0, integrator="euler").check_step(3.0)
        Traceback (most recent call last):
        ...
        ValueError: dt: the Euler step overshoots the resting level when alpha * dt / tau >= 1 (got 1.0 * 3.0 / 2.0 = 1.5); use integrator='exact', which is exact for any step length
        """
        if isinstance(dt, Tensor):
            check_input("Habituation dt", dt, (self.filters,), "(filters,)", self.efficacy, minimum=0.0)
            longest = float(dt.max())
        else:
            longest = check_non_negative("dt", dt)
        self._refuse_overshoot(longest, "dt: ")
        return dt

    def _refuse_overshoot(self, dt: float, prefix: str = "") -> None:
        """Raise ValueError if an Euler step of length ``dt`` overshoots the resting level for a time constant."""
        if self.integrator != "euler":
            return
        recovery = self.tau if self.recovery_tau is None else self.recovery_tau
        for label, constant in (("tau", self.tau), ("recovery_tau", recovery)):
            if self.alpha * dt / constant >= 1:
                raise ValueError(
                    f"{prefix}the Euler step overshoots the resting level when alpha * dt / {label} >= 1 "
                    f"(got {self.alpha} * {dt} / {constant} = {self.alpha * dt / constant:.4g}); "
                    "use integrator='exact', which is exact for any step length"
                )

    def advance(self, decay: Tensor, offset: Tensor, *, clamp: bool, active: Tensor | None = None) -> Tensor:
        """Apply an affine step in place, ``y <- y * decay + offset`` (clamped to ``[0, y0]`` if ``clamp``), in the
        filters that are ``active`` (all for ``None``; the others keep their efficacy exactly).

        The bare step, without checks, no-grad context or the eval-mode freeze: for callers that have tabulated
        :meth:`coefficients` (``clamp=False`` is safe when :meth:`stays_in_range` holds). Returns ``efficacy``
        itself.
        """
        efficacy = self.efficacy
        stepped = efficacy if active is None else torch.empty_like(efficacy)
        torch.addcmul(offset, efficacy, decay, out=stepped)
        if clamp:
            stepped.clamp_(0.0, self.y0)
        if active is not None:
            update_rows(efficacy, stepped, active)
        return efficacy

    def advance_sequence(self, decay: Tensor, offset: Tensor, *, clamp: bool) -> Tensor:
        """:meth:`advance` for ``T`` steps in a row, from ``(T, filters, units)`` coefficients; returns the efficacy
        *before* each step, ``(T, filters, units)``, and leaves ``efficacy`` after the last.

        The same arithmetic as ``T`` calls of :meth:`advance`, one multiply-add (and the clamp) per step, written
        into one history tensor.
        """
        history = self.efficacy.new_empty((len(decay) + 1, *self.efficacy.shape))
        history[0].copy_(self.efficacy)
        states = history.unbind(0)
        for before, after, m, q in zip(states, states[1:], decay.unbind(0), offset.unbind(0), strict=False):
            torch.addcmul(q, before, m, out=after)
            if clamp:
                after.clamp_(0.0, self.y0)
        self.efficacy.copy_(states[-1])
        return history[:-1]

    def extra_repr(self) -> str:
        recovery = "" if self.recovery_tau is None else f", recovery_tau={self.recovery_tau}"
        return (
            f"{self.units}, tau={self.tau}, alpha={self.alpha}, y0={self.y0}, forgetting={self.forgetting}"
            f"{recovery}, integrator={self.integrator!r}, dt={self.dt}, filters={self.filters}"
        )
