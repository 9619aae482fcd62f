"""Grad mode for the modules' public methods: off, entered only when it is on (entering costs microseconds)."""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import ParamSpec, TypeVar

import torch

P = ParamSpec("P")
R = TypeVar("R")


def without_grad(method: Callable[P, R]) -> Callable[P, R]:
    """Run ``method`` with grad mode off, entering ``torch.no_grad()`` only if it is on.

    A caller that already runs under ``torch.no_grad()`` or ``torch.inference_mode()`` (one entry for a whole
    loop) then pays nothing per call.

    >>> @without_grad
    ... def grad_mode() -> bool:
    ...     return torch.is_grad_enabled()
    >>> grad_mode(), torch.is_grad_enabled()
    (False, True)
    """

    @functools.wraps(method)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        if torch.is_grad_enabled():
            with torch.no_grad():
                return method(*args, **kwargs)
        return method(*args, **kwargs)

    return wrapper
