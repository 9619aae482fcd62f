"""Settings fixed at construction: a module's hyperparameters, which its derived state was computed from."""

from __future__ import annotations

from typing import Any, Generic, TypeVar, overload

T = TypeVar("T")


class Fixed(Generic[T]):
    """A module setting that is set once, in ``__init__``, and read-only afterwards.

    A module derives state from its settings when it is built (:class:`~neotorch.Habituation` its step
    coefficients from ``tau``, a clusterer its table of learning rates from ``lr``, every module the shapes of its
    buffers from ``units`` and ``filters``). Assigning a new value afterwards would leave that state as it was and
    silently change nothing, so it raises instead: build a new module with the new setting (and
    ``load_state_dict`` the old one's state into it, where the shapes allow).

    >>> class Synapse:
    ...     tau = Fixed[float]()
    ...     def __init__(self, tau: float) -> None:
    ...         self.tau = tau
    >>> synapse = Synapse(3.0)
    >>> synapse.tau
    3.0
    >>> synapse.tau = 5.0
    Traceback (most recent call last):
    ...
    AttributeError: Synapse.tau is fixed at construction (the module derived its state from it); build a new Synapse to change it
    """

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name
        self.slot = f"_fixed_{name}"

    @overload
    def __get__(self, instance: None, owner: type) -> Fixed[T]: ...

    @overload
    def __get__(self, instance: object, owner: type) -> T: ...

    def __get__(self, instance: object, owner: type) -> Fixed[T] | T:
        if instance is None:
            return self
        try:
            value: T = instance.__dict__[self.slot]
        except KeyError:
            raise AttributeError(f"{owner.__name__}.{self.name} is not set yet") from None
        return value

    def __set__(self, instance: object, value: T) -> None:
        state: dict[str, Any] = instance.__dict__
        if self.slot in state:
            kind = type(instance).__name__
            raise AttributeError(
                f"{kind}.{self.name} is fixed at construction (the module derived its state from it); "
                f"build a new {kind} to change it"
            )
        state[self.slot] = value
