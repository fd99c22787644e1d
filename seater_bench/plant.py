"""What the controller drives. The kinematic plant is the paper's Python simulation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .scenario import Plant
from .vehicle import INTEGRATORS, wrap_angle


@dataclass(frozen=True)
class KinematicPlant:
    """Unicycle kinematics integrated over one sampling period with the control held."""

    integrator: str = "euler"

    @classmethod
    def of(cls, config: Plant) -> KinematicPlant:
        return cls(config.integrator)

    def step(self, state: np.ndarray, control: np.ndarray, dt: float) -> np.ndarray:
        new = INTEGRATORS[self.integrator](state, control, dt)
        new[2] = wrap_angle(new[2])
        return new
