"""An online scaler that maps a stream's raw readings into [0, 1], the range the novelty filters are built for."""

from __future__ import annotations

import math
import warnings
from typing import Any

import torch
from torch import Tensor, nn

from neotorch._fixed import Fixed
from neotorch._grad_mode import without_grad
from neotorch._validation import SMALL_INPUT, check_count, check_input, check_non_negative

#: the scaling methods :class:`StreamScaler` offers
METHODS = ("range", "quantile", "fixed")


class StreamScaler(nn.Module):
    r"""Maps each filter's readings into ``[0, 1]`` online, ``z = (x - low) / (high - low)``.

    The prototypes' initial draws, the thresholds of Grow When Required and the distances of a detector's score
    are all in units of a reading scaled to ``[0, 1]``; this module puts raw readings of any unit there.

    Methods (``method``):

    * ``"range"`` (default): during the first ``warmup`` readings, ``low`` and ``high`` are the smallest and
      largest reading so far (the current reading included, so warm-up readings always land in ``[0, 1]``);
      after the warm-up they stay fixed.
    * ``"quantile"``: the warm-up of ``"range"``, then ``low`` and ``high`` follow robust running estimates of the
      ``quantile`` and ``1 - quantile`` quantiles (a stochastic-approximation step per reading,
      :math:`Q \leftarrow Q + \eta\,(q - [x \le Q])` with :math:`\eta = (high - low) / horizon`), so that the
      scale follows a series whose level or spread changes, while single outliers move it by little.
    * ``"fixed"``: ``low`` and ``high`` are given (``value_range``) and never change.

    **Readings outside the range.** After the warm-up a reading can fall outside ``[low, high]``. It is not
    dropped, nor silently folded in: it is mapped by the same line (so a reading just above the range scores just
    above 1, and a novelty filter sees it as far from what it knows), clipped to ``[-margin, 1 + margin]`` (so one
    wild reading cannot throw a prototype far from every other input), and counted in ``out_of_range``; the first
    such reading also raises a :class:`RuntimeWarning` naming the count's buffer. Where the range has no width yet
    (every reading so far equal), a reading equal to it maps to 0.5 and any other to the nearer clip.

    Args:
        filters: independent streams (one scale each).
        method: ``"range"``, ``"quantile"`` or ``"fixed"``.
        warmup: readings (>= 1) over which the range is learned (``"range"``, ``"quantile"``). Rule of thumb: long
            enough to see the series' normal swing, a cycle or more of its slowest regular pattern.
        value_range: ``(low, high)`` with ``low < high``, for ``"fixed"`` (required there, refused elsewhere).
        quantile: the lower quantile tracked by ``"quantile"`` (in ``(0, 0.5)``; the upper one is ``1 - quantile``).
        horizon: readings over which ``"quantile"``'s estimates move by about one range width (> 0).
        margin: how far beyond ``[0, 1]`` a scaled reading may go before it is clipped (>= 0).
        device, dtype: where and in what precision the range is kept.

    Shape:
        - reading: ``(filters,)``; :meth:`series` takes ``(T, filters)``.
        - output: the scaled readings, of the same shape.

    Buffers:
        - ``low``, ``high`` ``(filters,)``: the current range (``+inf`` and ``-inf`` before the first reading).
        - ``count`` ``(filters,)`` long: readings learned so far.
        - ``out_of_range`` ``(filters,)`` long: readings that fell outside ``[0, 1]`` after scaling.

    In eval mode the range is frozen and nothing is counted.

    Example::

        >>> scaler = StreamScaler(1, warmup=3, dtype=torch.float64)
        >>> [round(float(scaler(torch.tensor([x], dtype=torch.float64))), 3) for x in (10.0, 20.0, 15.0, 25.0)]
        [0.5, 1.0, 0.5, 1.5]
        >>> scaler.low, scaler.high, scaler.out_of_range
        (tensor([10.], dtype=torch.float64), tensor([20.], dtype=torch.float64), tensor([1]))
    """

    low: Tensor
    high: Tensor
    count: Tensor
    out_of_range: Tensor
    #: settings, fixed at construction
    filters = Fixed[int]()
    method = Fixed[str]()
    warmup = Fixed[int]()
    value_range = Fixed[tuple[float, float] | None]()
    quantile = Fixed[float]()
    horizon = Fixed[float]()
    margin = Fixed[float]()

    def __init__(
        self,
        filters: int = 1,
        *,
        method: str = "range",
        warmup: int = 256,
        value_range: tuple[float, float] | None = None,
        quantile: float = 0.01,
        horizon: float = 1000.0,
        margin: float = 0.5,
        device: torch.device | str | None = None,
        dtype: torch.dtype | None = None,
    ) -> None:
        super().__init__()
        self.filters = check_count("filters", filters)
        if method not in METHODS:
            raise ValueError(f"method: expected one of {METHODS}, got {method!r}")
        self.method = method
        self.warmup = check_count("warmup", warmup)
        if (value_range is None) != (method != "fixed"):
            raise ValueError(
                f"value_range: expected (low, high) with method='fixed' and None otherwise, got {value_range!r} "
                f"with method={method!r}"
            )
        if value_range is not None:
            low, high = (float(v) for v in value_range)
            if not (math.isfinite(low) and math.isfinite(high) and low < high):
                raise ValueError(f"value_range: expected finite (low, high) with low < high, got {value_range!r}")
        else:
            low, high = math.inf, -math.inf
        self.value_range = value_range
        if not 0 < float(quantile) < 0.5:
            raise ValueError(f"quantile: expected a number in (0, 0.5), got {quantile!r}")
        self.quantile = float(quantile)
        if not (math.isfinite(float(horizon)) and float(horizon) > 0):
            raise ValueError(f"horizon: expected a finite number > 0, got {horizon!r}")
        self.horizon = float(horizon)
        self.margin = check_non_negative("margin", margin)
        self.register_buffer("low", torch.full((filters,), low, device=device, dtype=dtype))
        self.register_buffer("high", torch.full((filters,), high, device=device, dtype=dtype))
        self.register_buffer("count", torch.zeros(filters, dtype=torch.long, device=device))
        self.register_buffer("out_of_range", torch.zeros(filters, dtype=torch.long, device=device))
        self._warned = False
        # readings learned (the count, which every filter shares, kept in Python too so a step needs no read-back)
        self._seen = 0
        self._settled = method == "fixed"  # the range no longer changes and has a width everywhere

    @without_grad
    def reset_state(self) -> None:
        """Forget the learned range (a fixed one stays) and the counts."""
        if self.method != "fixed":
            self.low.fill_(math.inf)
            self.high.fill_(-math.inf)
        self.count.zero_()
        self.out_of_range.zero_()
        self._seen = 0
        self._settled = self.method == "fixed"

    def _load_from_state_dict(self, *args: Any, **kwargs: Any) -> None:
        super()._load_from_state_dict(*args, **kwargs)
        self._seen = int(self.count.min())
        self._settle()

    def _settle(self) -> None:
        """Note when the range can no longer change (the ``"range"`` method after its warm-up, with a width)."""
        if not self._settled and self.method == "range" and self._seen >= self.warmup:
            self._settled = bool((self.high > self.low).all())

    def check_input(self, x: Tensor) -> None:
        """Raise ValueError unless ``x`` is a finite ``(filters,)`` tensor of the module's dtype and device."""
        check_input("StreamScaler reading", x, (self.filters,), "(filters,)", self.low)

    @without_grad
    def forward(self, x: Tensor, *, validate: bool = True) -> Tensor:
        """Scale one reading per filter, ``(filters,)``, learning the range in training mode."""
        if validate:
            self.check_input(x)
        if self._settled or not self.training:
            z = self._map(x, self.low, self.high)
        else:
            low, high = self._next_range(x)
            z = self._map(x, low, high)
            self.low.copy_(low)
            self.high.copy_(high)
        if self.training:
            self.count.add_(1)
            self._seen += 1
            self._settle()
            self._count_outside(z)
        return self._clip(z)

    @without_grad
    def transform(self, x: Tensor, *, validate: bool = True) -> Tensor:
        """What :meth:`forward` would return for ``x`` now, with no side effects."""
        if validate:
            self.check_input(x)
        return self._clip(self._map(x, *self._next_range(x)))

    @without_grad
    def series(self, xs: Tensor, *, validate: bool = True) -> Tensor:
        """:meth:`forward` over ``xs`` ``(T, filters)``: the same results and final state as ``T`` calls.

        The ``"range"`` and ``"fixed"`` methods are vectorised over time (running minima and maxima); the
        ``"quantile"`` method steps through the readings after the warm-up.
        """
        if validate:
            if not isinstance(xs, Tensor) or xs.dim() != 2:
                got = tuple(xs.shape) if isinstance(xs, Tensor) else type(xs).__name__
                raise ValueError(f"StreamScaler series: expected a tensor of shape (T, {self.filters}), got {got}")
            check_input("StreamScaler series", xs, (len(xs), self.filters), "(T, filters)", self.low)
        if len(xs) == 0:
            return xs.clone()
        if self.method == "quantile" and self.training:
            warm = max(0, min(len(xs), self.warmup - self._seen))
            if warm < len(xs):  # the warm-up is the "range" method's, then one step per reading
                head = [self._warm_series(xs[:warm])] if warm else []
                return torch.cat([*head, torch.stack([self.forward(x, validate=False) for x in xs[warm:]])])
        return self._warm_series(xs)

    def _warm_series(self, xs: Tensor) -> Tensor:
        """:meth:`series` where every reading either warms the range up or leaves it as it is."""
        if self._settled or not self.training:
            z = self._map(xs, self.low.expand_as(xs), self.high.expand_as(xs))
        else:
            steps = torch.arange(1, len(xs) + 1, device=xs.device).unsqueeze(1)
            warming = (self.count.unsqueeze(0) + steps) <= self.warmup
            low = torch.cat((self.low.unsqueeze(0), torch.where(warming, xs, math.inf))).cummin(0).values[1:]
            high = torch.cat((self.high.unsqueeze(0), torch.where(warming, xs, -math.inf))).cummax(0).values[1:]
            z = self._map(xs, low, high)
            self.low.copy_(low[-1])
            self.high.copy_(high[-1])
        if self.training:
            self.count.add_(len(xs))
            self._seen += len(xs)
            self._settle()
            self._count_outside(z)
        return self._clip(z)

    # ------------------------------------------------------------------------------------------- the maths

    def _next_range(self, x: Tensor) -> tuple[Tensor, Tensor]:
        """``(low, high)`` after learning ``x`` (the current range where nothing is learned)."""
        if self.method == "fixed" or not self.training:
            return self.low, self.high
        warming = self.count < self.warmup
        low = torch.where(warming, torch.minimum(self.low, x), self.low)
        high = torch.where(warming, torch.maximum(self.high, x), self.high)
        if self.method == "quantile":
            step = (self.high - self.low) / self.horizon
            q = self.quantile
            tracked_low = self.low + step * (q - (x <= self.low).to(x.dtype))
            tracked_high = self.high + step * ((x > self.high).to(x.dtype) - q)
            low = torch.where(warming, low, tracked_low)
            high = torch.where(warming, high, tracked_high)
        return low, high

    def _map(self, x: Tensor, low: Tensor, high: Tensor) -> Tensor:
        width = high - low
        if self._settled:
            return (x - low) / width
        flat = width <= 0
        z = (x - low) / torch.where(flat, torch.ones_like(width), width)
        if bool(flat.any()):  # no width yet: the reading itself sits in the middle, any other at a clip
            side = torch.where(x > high, 1.0 + self.margin, torch.where(x < low, -self.margin, 0.5))
            z = torch.where(flat, side.to(z.dtype), z)
        return z

    def _clip(self, z: Tensor) -> Tensor:
        return z.clamp_(-self.margin, 1.0 + self.margin)

    def _count_outside(self, z: Tensor) -> None:
        if z.dim() == 1 and z.numel() <= SMALL_INPUT:  # one reading per filter: compared in Python, one op
            flags = [not 0.0 <= value <= 1.0 for value in z.tolist()]
            if not any(flags):
                return
            outside = torch.tensor(flags, device=z.device)
        else:
            outside = ((z < 0) | (z > 1)).sum(0) if z.dim() == 2 else (z < 0) | (z > 1)
        self.out_of_range.add_(outside)
        if not self._warned and bool(outside.any()):
            self._warned = True
            warnings.warn(
                f"StreamScaler: readings outside the learned range [low, high] (method {self.method!r}); they are "
                f"mapped beyond [0, 1], clipped at {self.margin} outside it and counted in out_of_range",
                RuntimeWarning,
                stacklevel=3,
            )

    def extra_repr(self) -> str:
        settings = f"filters={self.filters}, method={self.method!r}, warmup={self.warmup}, margin={self.margin}"
        if self.method == "fixed":
            settings += f", value_range={self.value_range}"
        if self.method == "quantile":
            settings += f", quantile={self.quantile}, horizon={self.horizon}"
        return settings
