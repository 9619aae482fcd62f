"""Light sensors: a cosine lobe times a distance fall-off, summed over lights, quantised like the 68HC11 A/D.

Sensor ``s`` points ``b_s`` radians counter-clockwise from the robot's heading ``theta``. For a light at
distance ``d`` whose direction makes the angle ``phi`` with the sensor's axis, and brightness ``I(t)``
(see :mod:`sims.lights`), the sensor's value as a fraction of the A/D's full scale is::

    value_s = ambient + sum_lights I(t) * gain(phi) * falloff(d)
    gain(phi)  = max(0, cos phi) ** k              (zero behind the sensor)
    falloff(d) = 1 / (1 + (d / d0) ** 2)

``cos phi`` is the dot product of the sensor's axis with the unit vector to the light. The A/D count is
then::

    count_s = clamp(round(255 * value_s + sigma * z_s), 0, 255)        (round half to even)

with ``z_s`` a standard normal (seeded, see :mod:`sims.random`) and ``sigma`` the noise in 8-bit steps;
a reading is ``count_s / 255`` as in :mod:`neotorch.neotaxis.robot`.

Example: a light of intensity 0.8 one metre ahead of the forward sensor (``d0 = 1``: fall-off 1/2):
    >>> import torch
    >>> model = LightSensors(ambient=0.1)
    >>> pose = torch.zeros(1, 3, dtype=torch.float64)
    >>> value = model.value(pose, torch.tensor([[[1.0, 0.0]]], dtype=torch.float64),
    ...                     torch.tensor([[0.8]], dtype=torch.float64))
    >>> value.tolist()
    [[0.5, 0.1, 0.1, 0.1]]
    >>> quantise(value, torch.zeros(1, 4, dtype=torch.float64), 0.0).tolist()
    [[128.0, 26.0, 26.0, 26.0]]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor

__all__ = ["FULL_SCALE", "LightSensors", "lobe_exponent_for_half_width", "quantise"]

#: The 8-bit A/D's largest count.
FULL_SCALE = 255


def lobe_exponent_for_half_width(half_width_deg: float) -> float:
    """The exponent ``k`` whose lobe ``cos(phi) ** k`` falls to one half at ``half_width_deg``.

    >>> round(lobe_exponent_for_half_width(60.0), 6)
    1.0
    >>> round(lobe_exponent_for_half_width(32.7650), 3)
    4.0
    """
    if not 0 < half_width_deg < 90:
        raise ValueError(f"half width must be in (0, 90) degrees, got {half_width_deg}")
    return math.log(0.5) / math.log(math.cos(math.radians(half_width_deg)))


def quantise(value: Tensor, noise: Tensor, noise_lsb: float | Tensor) -> Tensor:
    """A/D counts (float64, integral, in ``[0, 255]``): ``clamp(round(255 value + noise_lsb noise))``.

    ``noise_lsb`` is one number for all, or a tensor that broadcasts against ``value`` (``(B, 1)``: one per
    world); a world whose noise is 0 gets exactly the rounded noise-free counts.
    """
    counts = value * float(FULL_SCALE)
    if isinstance(noise_lsb, Tensor) or noise_lsb > 0:
        counts = counts + noise * noise_lsb
    return torch.round(counts).clamp_(0.0, float(FULL_SCALE))


@dataclass(frozen=True)
class LightSensors:
    """The sensor model: directions, lobe, fall-off, ambient light and noise.

    Args:
        bearings_deg: each sensor's direction, degrees counter-clockwise from the heading; sensor 0
            should face forwards. Default: the paper's four cardinal sensors.
        lobe_exponent: ``k`` of the lobe ``max(0, cos phi) ** k``; larger is narrower. 4 gives a half
            width at half maximum of about 33 degrees, so a light between two sensors 90 degrees apart
            reaches both weakly; see :func:`lobe_exponent_for_half_width`.
        falloff_distance: ``d0`` in metres, where the fall-off halves; ``inf`` for none.
        ambient: background value as a fraction of full scale (0.1 is about 26 counts).
        noise_lsb: standard deviation of the Gaussian noise added before quantising, in 8-bit steps
            (1 step is 1/255 of full scale). Real photocells on an 8-bit A/D: about 0.5-2.
    """

    bearings_deg: tuple[float, ...] = (0.0, 90.0, 180.0, 270.0)
    lobe_exponent: float = 4.0
    falloff_distance: float = 1.0
    ambient: float = 0.1
    noise_lsb: float = 0.0

    def __post_init__(self) -> None:
        if len(self.bearings_deg) == 0:
            raise ValueError("need at least one sensor bearing")
        if not (self.lobe_exponent > 0 and math.isfinite(self.lobe_exponent)):
            raise ValueError(f"lobe_exponent must be finite and > 0, got {self.lobe_exponent}")
        if not self.falloff_distance > 0:
            raise ValueError(
                f"falloff_distance must be > 0 metres (inf for none), got {self.falloff_distance}"
            )
        if not (0 <= self.ambient <= 1):
            raise ValueError(f"ambient must be a fraction of full scale in [0, 1], got {self.ambient}")
        if not (0 <= self.noise_lsb and math.isfinite(self.noise_lsb)):
            raise ValueError(f"noise_lsb must be >= 0 8-bit steps, got {self.noise_lsb}")

    @property
    def sensors(self) -> int:
        """Number of sensors."""
        return len(self.bearings_deg)

    def bearings(self, device: torch.device | str | None = None) -> Tensor:
        """``(sensors,)`` float64 sensor bearings in radians."""
        return torch.tensor([math.radians(b) for b in self.bearings_deg], dtype=torch.float64, device=device)

    def value(
        self, pose: Tensor, light_xy: Tensor, brightness: Tensor, ambient: Tensor | None = None
    ) -> Tensor:
        """Noise-free sensor values as fractions of full scale (not clamped).

        Args:
            pose: ``(B, 3)`` float64 robot poses ``(x, y, heading)``.
            light_xy: ``(B, L, 2)`` float64 light positions.
            brightness: ``(B, L)`` float64 ``I(t)``.
            ambient: ``(B,)`` float64, each world's ambient light; ``None`` takes the model's
                :attr:`ambient` for every world.

        Returns:
            ``(B, sensors)`` float64.
        """
        offset = light_xy - pose[:, None, :2]
        distance = torch.sqrt(offset[..., 0] * offset[..., 0] + offset[..., 1] * offset[..., 1])
        toward = offset / distance.clamp_min(1e-12).unsqueeze(-1)
        axis = pose[:, 2:3] + self.bearings(pose.device)
        cos_phi = (
            torch.cos(axis).unsqueeze(-1) * toward[:, None, :, 0]
            + torch.sin(axis).unsqueeze(-1) * toward[:, None, :, 1]
        )
        # cos ** k as exp(k log cos): exact zero behind the sensor, and the same bits at any batch size
        gain = torch.exp(torch.log(cos_phi.clamp_min(0.0)) * self.lobe_exponent)
        relative = distance * (1.0 / self.falloff_distance)
        falloff = 1.0 / (1.0 + relative * relative)
        lit = (gain * (brightness * falloff).unsqueeze(1)).sum(-1)
        return lit + (self.ambient if ambient is None else ambient.unsqueeze(-1))
