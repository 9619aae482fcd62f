"""A small kinematic simulator of the paper's robot and its light world, and the paper's experiments."""
