"""The paper's experiments run on the simulator: scenarios, scoring, Table 1, patterns and the scan; Figure 1."""
