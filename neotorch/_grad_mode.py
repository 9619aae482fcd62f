"""Grad mode for the modules' public methods: off where it matters, entered only then (entering costs microseconds)."""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable
from typing import ParamSpec, TypeVar

import torch
from torch import Tensor

P = ParamSpec("P")
R = TypeVar("R")


def without_grad(method: Callable[P, R]) -> Callable[P, R]:
    """Run ``method`` so that it records no autograd graph, entering ``torch.no_grad()`` only where one could form.

    An op records a graph only when grad mode is on and one of its tensors requires grad. The modules' buffers
    never do, so ``no_grad`` is entered only when grad mode is on and a tensor argument requires grad; the common
    call (plain input tensors, or a loop under one ``torch.no_grad()`` or ``torch.inference_mode()``) pays
    nothing per call.

    >>> @without_grad
    ... def grad_mode(x: torch.Tensor) -> bool:
    ...     return torch.is_grad_enabled()
    >>> grad_mode(torch.ones(1, requires_grad=True)), grad_mode(torch.ones(1)), torch.is_grad_enabled()
    (False, True, True)
    """

    @functools.wraps(method)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        if torch.is_grad_enabled() and _any_requires_grad(args, kwargs.values()):
            with torch.no_grad():
                return method(*args, **kwargs)
        return method(*args, **kwargs)

    return wrapper


def _any_requires_grad(*groups: Iterable[object]) -> bool:
    return any(isinstance(value, Tensor) and value.requires_grad for group in groups for value in group)
