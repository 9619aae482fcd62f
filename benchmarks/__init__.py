"""Benchmarks of the neotorch core: ``python -m benchmarks [NAME ...]``.

One module per benchmark, each with a ``main() -> None`` that prints its table; all of them share the timing
helper :mod:`benchmarks.timing` (round-robin after warm-up, medians). Performance is measured here, never in
unit tests.
"""
