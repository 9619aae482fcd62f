"""The paper's experiments run on the simulator (scenarios from :mod:`sims.scenario`): scoring, Table 1, patterns, the scan."""
