"""The delay line (lag vector) that turns a stream of readings into the novelty filter's input (section 3)."""

from __future__ import annotations

import torch
from torch import Tensor, nn

from neotorch._fixed import Fixed
from neotorch._grad_mode import without_grad
from neotorch._rows import check_active, update_rows
from neotorch._validation import check_count, check_input


class LagVector(nn.Module):
    """A delay line per filter: the current reading followed by the ``length - 1`` before it.

    Each call of :meth:`forward` with one reading per filter returns

        ``[r(t), r(t-1), ..., r(t-length+1)]``

    newest first (on the robot: the current light reading and the previous five). Before ``length`` readings
    have arrived, the slots not yet filled hold the first reading, as if the input had been steady before: a
    window padded with zeros would look like a light switching on, a false novel transient.

    A delay line holds no learned state, so it shifts in eval mode too.

    Args:
        length: readings per window (6 on the robot).
        filters: independent delay lines (one per sensor).
        device, dtype: where and in what precision the window is kept.

    Shape:
        - reading: ``(filters,)``.
        - output: ``(filters, length)``, a new tensor (not a view of the buffer).

    Buffers:
        - ``window`` ``(filters, length)``: the latest output.

    State besides the buffer: ``primed`` (bool), whether a reading has arrived since construction or
    :meth:`reset_state`; it travels in the ``state_dict`` as the module's extra state. (All filters take their
    readings together, so one flag serves them all, and the step needs no tensor op to consult it.)

    Example::

        >>> lag = LagVector(length=3)
        >>> lag(torch.tensor([0.5]))
        tensor([[0.5000, 0.5000, 0.5000]])
        >>> lag(torch.tensor([0.9]))
        tensor([[0.9000, 0.5000, 0.5000]])
        >>> lag(torch.tensor([0.1]))
        tensor([[0.1000, 0.9000, 0.5000]])
    """

    window: Tensor
    #: settings, fixed at construction (derived state depends on them)
    length = Fixed[int]()
    filters = Fixed[int]()

    def __init__(
        self,
        length: int = 6,
        filters: int = 1,
        device: torch.device | str | None = None,
        dtype: torch.dtype | None = None,
    ) -> None:
        super().__init__()
        self.length = check_count("length", length)
        self.filters = check_count("filters", filters)
        self.register_buffer("window", torch.zeros(filters, length, device=device, dtype=dtype))
        self.primed = False

    @without_grad
    def forward(self, reading: Tensor, *, active: Tensor | None = None, validate: bool = True) -> Tensor:
        """Push ``reading`` ``(filters,)`` in and return the window ``(filters, length)``, newest first.

        ``active`` ``(filters,)`` bool: the delay lines that take the reading (``None``: all); the others return
        the window they would hold and keep theirs as it was. The first reading after construction or
        :meth:`reset_state` fills every delay line, active or not (there is no history yet to keep).
        """
        latest = self.window
        if validate:
            check_input("LagVector reading", reading, (self.filters,), "(filters,)", latest)
            if active is not None:
                check_active("LagVector active", active, self.filters, latest)
        if self.primed:
            window = torch.cat((reading.unsqueeze(1), latest[:, :-1]), dim=1)
        else:
            window = reading.unsqueeze(1).repeat(1, self.length)
            self.primed = True
            active = None
        update_rows(latest, window, active)
        return window

    @without_grad
    def reset_state(self) -> None:
        """Empty the delay line: the next reading fills every slot."""
        self.window.zero_()
        self.primed = False

    def get_extra_state(self) -> dict[str, bool]:
        """The non-tensor state saved in the ``state_dict``: ``{"primed": ...}``."""
        return {"primed": self.primed}

    def set_extra_state(self, state: dict[str, bool]) -> None:
        """Restore what :meth:`get_extra_state` saved."""
        self.primed = bool(state["primed"])

    def extra_repr(self) -> str:
        return f"length={self.length}, filters={self.filters}"
