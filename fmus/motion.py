"""The motion of a point in the bearing plane at the start of a communication step,
and its quadratic prediction inside the step (shared by the bearing and AMB FMUs)."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class PlanarMotion:
    x: float = 0.0    # m
    y: float = 0.0
    vx: float = 0.0   # m/s
    vy: float = 0.0
    ax: float = 0.0   # m/s^2
    ay: float = 0.0

    def position_at(self, s: float) -> tuple[float, float]:
        """Predicted position s seconds into the step."""
        return (self.x + self.vx * s + 0.5 * self.ax * s * s, self.y + self.vy * s + 0.5 * self.ay * s * s)

    def velocity_at(self, s: float) -> tuple[float, float]:
        return self.vx + self.ax * s, self.vy + self.ay * s
