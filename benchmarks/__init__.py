"""Benchmarks of neotaxis: ``python -m benchmarks [--json] [--quick] [--all] [NAME ...]``.

One module per benchmark. The benchmark suite (``benchmarks.__main__.SUITE``: robot_step, throughput,
sequence, large_filters, neotaxis_loop, bridge_frame) has ``run(quick: bool) -> benchmarks.report.Result`` (a
table, notes with thread counts and checks, and the targets as ratios) and ``main(argv)``; each first checks
that neotorch and a NumPy or plain-Python reference (:mod:`benchmarks.reference`) compute the same winners on
the same stream. The other benchmarks (``benchmarks.__main__.BENCHMARKS``) have ``main(argv: Sequence[str] =
()) -> None`` printing their own table. The shared timing helper :mod:`benchmarks.timing` times cases
round-robin after a warm-up and reports medians; the peer libraries (:mod:`benchmarks.peers`, the ``bench``
extra) are imported only here. Performance is measured here, never in unit tests.
"""
