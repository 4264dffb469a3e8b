"""The trajectory layer's errors. Each message says what was wrong, with which argument or joint,
and what to do.

>>> issubclass(TrajectoryLimitError, TrajectoryError) and issubclass(TrajectoryError, ValueError)
True
"""

from __future__ import annotations

import numpy as np

from .violation import Violation

__all__ = ["TrajectoryError", "TrajectoryLimitError", "CartesianPathError"]


class TrajectoryError(ValueError):
    """A trajectory could not be built as asked: the message names the argument, its value and
    the fix."""


class TrajectoryLimitError(TrajectoryError):
    """A trajectory leaves the joint limits or exceeds a speed or acceleration limit.

    ``violation`` is the first one found (a ``Violation``).
    """

    def __init__(self, violation: Violation):
        super().__init__(violation.message)
        self.violation = violation


class CartesianPathError(TrajectoryError):
    """A waypoint of a Cartesian line has no IK solution: ``index`` (0 is the start pose), its
    time ``t`` (s), its ``target`` pose (4x4) and the solver's ``result``."""

    def __init__(self, message: str, index: int, t: float, target: np.ndarray, result: object):
        super().__init__(message)
        self.index = index
        self.t = t
        self.target = target
        self.result = result
