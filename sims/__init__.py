"""A small kinematic simulator of the paper's robot and its light world, and the paper's experiments."""

from neotorch.angles import wrap_angle
from sims.drive import DifferentialDrive, arc_step
from sims.lights import LIGHT_KINDS, LightBank, LightSpec, pattern_durations
from sims.sensors import FULL_SCALE, LightSensors, lobe_exponent_for_half_width, quantise
from sims.sim_robot import SimRobot
from sims.world import LightWorld

__all__ = [
    "FULL_SCALE",
    "LIGHT_KINDS",
    "DifferentialDrive",
    "LightBank",
    "LightSensors",
    "LightSpec",
    "LightWorld",
    "SimRobot",
    "arc_step",
    "lobe_exponent_for_half_width",
    "pattern_durations",
    "quantise",
    "wrap_angle",
]
