"""Scenario files (TOML) of the paper's experiments; see :mod:`sims.scenario`."""
