"""Input checks shared by the neotorch modules: cheap, and with messages that say what was expected and what came."""

from __future__ import annotations

import math

import torch
from torch import Tensor

#: inputs of at most this many elements are checked for finiteness in Python (cheaper than a torch reduction)
SMALL_INPUT = 64


def check_input(
    name: str, value: object, shape: tuple[int, ...], axes: str, like: Tensor, *, minimum: float | None = None
) -> Tensor:
    """Check that ``value`` is a finite tensor of ``shape`` with the dtype and device of ``like``.

    Args:
        name: what is being checked, for the message (``"RingSOM input"``).
        value: the object received.
        shape: the expected shape.
        axes: the names of the expected axes, for the message (``"(filters, dim)"``).
        like: a tensor of the module whose dtype and device the input must have.
        minimum: if given, the smallest value allowed.

    Returns:
        ``value``, now known to be a tensor.

    Raises:
        ValueError: saying what was expected and what came.

    >>> check_input("x", torch.zeros(2, 3), (2, 3), "(filters, dim)", torch.zeros(1)).shape
    torch.Size([2, 3])
    >>> check_input("x", torch.zeros(3), (2, 3), "(filters, dim)", torch.zeros(1))
    Traceback (most recent call last):
    ...
    ValueError: x: expected shape (2, 3) (filters, dim), got (3,)
    """
    if not isinstance(value, Tensor):
        # ValueError, not TypeError: the modules promise one exception type for every bad input
        raise ValueError(  # noqa: TRY004
            f"{name}: expected a torch.Tensor of shape {shape} {axes}, got {type(value).__name__}"
        )
    if tuple(value.shape) != shape:
        raise ValueError(f"{name}: expected shape {shape} {axes}, got {tuple(value.shape)}")
    if value.dtype != like.dtype:
        raise ValueError(
            f"{name}: expected dtype {like.dtype} (the module's dtype; move the module with .to(dtype) "
            f"or convert the input), got {value.dtype}"
        )
    if value.device != like.device:
        raise ValueError(f"{name}: expected a tensor on {like.device}, got one on {value.device}")
    # one reduction: a NaN or an infinity makes the sum non-finite (so do values whose sum overflows, which
    # would overflow the squared distances too); a small input (a robot's readings) is summed in Python, one
    # op instead of a reduction and a read-back
    plain = value.detach() if value.requires_grad else value
    total = sum(plain.reshape(-1).tolist()) if plain.numel() <= SMALL_INPUT else float(torch.sum(plain))
    if not math.isfinite(total):
        raise ValueError(f"{name}: expected finite values, got NaN or infinite values (or a sum that overflows)")
    if minimum is not None and float(torch.min(plain)) < minimum:
        raise ValueError(f"{name}: expected values >= {minimum}, got {float(torch.min(plain))}")
    return value


def check_positive(name: str, value: float) -> float:
    """``value`` as a float, if it is finite and > 0; otherwise ValueError.

    >>> check_positive("tau", 20)
    20.0
    """
    number = float(value)
    if not (math.isfinite(number) and number > 0):
        raise ValueError(f"{name}: expected a finite number > 0, got {value!r}")
    return number


def check_non_negative(name: str, value: float) -> float:
    """``value`` as a float, if it is finite and >= 0; otherwise ValueError.

    >>> check_non_negative("neighbour_stimulus", 0)
    0.0
    """
    number = float(value)
    if not (math.isfinite(number) and number >= 0):
        raise ValueError(f"{name}: expected a finite number >= 0, got {value!r}")
    return number


def check_fraction(name: str, value: float) -> float:
    """``value`` as a float, if ``0 < value <= 1`` (a learning rate, a threshold); otherwise ValueError.

    >>> check_fraction("lr", 0.25)
    0.25
    """
    number = float(value)
    if not 0 < number <= 1:
        raise ValueError(f"{name}: expected a number in (0, 1], got {value!r}")
    return number


def check_count(name: str, value: int, minimum: int = 1) -> int:
    """``value``, if it is an int >= ``minimum``; otherwise ValueError.

    >>> check_count("units", 12)
    12
    """
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ValueError(f"{name}: expected an int >= {minimum}, got {value!r}")
    return value
