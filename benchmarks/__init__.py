"""Benchmarks of the neotorch core: ``python -m benchmarks [NAME ...]``.

One module per benchmark, listed in ``benchmarks.__main__.BENCHMARKS``, each with a
``main(argv: Sequence[str] = ()) -> None`` that prints its table (``argv``: its own flags; none gives the
defaults). The shared timing helper :mod:`benchmarks.timing` times cases round-robin after a warm-up and
reports medians. Performance is measured here, never in unit tests.
"""
