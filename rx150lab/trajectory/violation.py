"""One limit a trajectory breaks, as the checks find it (``checks.first_violation``) and the
error reports it (``errors.TrajectoryLimitError``): which joint, when, how far, and the message
that says what to do. Its own module so that the checks and the error both depend on it and not
on each other.

>>> v = Violation("velocity", "elbow", 2, 1.0, 4.0, 1.2, math.pi)
>>> v.servo
'elbow (servo 3)'
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..arguments import show
from ..model import RX150

__all__ = ["Violation"]


@dataclass(frozen=True)
class Violation:
    """One limit a trajectory breaks: where it starts (``t``) and its worst point (``t_peak``).

    ``kind`` is "position", "velocity", "acceleration", or "non-finite" (the trajectory's
    function gave NaN or infinity between its samples; ``value`` is then that value).
    """

    kind: str
    joint: str
    joint_index: int
    t: float
    value: float  # worst value during the violation (rad, rad/s or rad/s²)
    t_peak: float
    limit: float

    @property
    def servo(self) -> str:
        """'elbow (servo 3)', or the joint's name when it is not an RX150 joint."""
        sid = RX150.servo_ids.get(self.joint)
        return f"{self.joint} (servo {sid})" if sid is not None else self.joint

    @property
    def message(self) -> str:
        """'elbow (servo 3) exceeds its +95.0° limit at t = 1.23 s, ...' and what to do."""
        if self.kind == "non-finite":
            return (f"{self.servo} is {show(self.value)} at t = {self.t:.6g} s: the trajectory's "
                    "function gives non-finite values there (an overflow, or a broken "
                    "evaluator). Rebuild it from finite waypoints and times in rad and s")
        if self.kind == "position":
            return (f"{self.servo} exceeds its {math.degrees(self.limit):+.1f}° limit at "
                    f"t = {self.t:.2f} s, reaching {math.degrees(self.value):+.1f}° at "
                    f"t = {self.t_peak:.2f} s. Keep its waypoints inside its range, with "
                    "velocities that do not overshoot it")
        unit = "rad/s" if self.kind == "velocity" else "rad/s²"
        name = "speed" if self.kind == "velocity" else "acceleration"
        limit = "π rad/s" if abs(self.limit - math.pi) < 1e-3 else f"{self.limit:.2f} {unit}"
        # Stretching time by k divides speeds by k and accelerations by k².
        ratio = self.value / self.limit if self.limit > 0 else math.inf
        stretch = ratio if self.kind == "velocity" else math.sqrt(ratio)
        return (f"{self.servo} {name} exceeds {limit} at t = {self.t:.2f} s, reaching "
                f"{self.value:.2f} {unit} at t = {self.t_peak:.2f} s. Give the move at least "
                f"{stretch:.2f} times as long")
