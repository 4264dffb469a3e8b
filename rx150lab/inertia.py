"""The RX150's mass properties: the URDF's ``<inertial>`` tags, number for number.

Each ``LinkInertial`` holds one tag of Interbotix's ``rx150.urdf.xacro`` as written: the mass,
the origin (xyz = the centre of mass in the link frame, rpy = how the frame the inertia tensor is
written in is turned from the link frame) and the six tensor entries. ``docs/sources.md`` names
the file and its revision. Nearly every RX150 tag has rpy = (0, 0, π/2), so the tensor must be
turned into the link frame before use (``inertia``); the raw ``ixx ... iyz`` are not the link
frame's.

Three frame-only links (``ee_arm_link``, ``fingers_link``, ``ee_gripper_link``) carry a
placeholder inertial of 1 g and 0.001 kg m² on the diagonal, which ROS tools want on every link.
That 0.001 kg m² is about 30 times the real wrist link's largest moment (3.2e-5 kg m²), and a
model that keeps it triples the inertia the wrist-rotate servo sees. They are recorded with
``placeholder=True`` so the numbers stay checkable against the file, and the dynamics treats them
as massless.

Links off the model's joint chain say where they hang: the gripper's horn (``gripper_prop_link``,
on the gripper servo's continuous joint, lumped at horn angle 0) and the two fingers, which slide
along ``slide`` by the finger position (m) from their parent's origin.

>>> wrist = RX150_INERTIALS[4]
>>> wrist.link, wrist.mass, wrist.com.tolist()
('wrist_link', 0.084957, [0.04236, -1.0411e-05, 0.010577])
>>> round(float(wrist.inertia[0, 0]), 10)      # ixx in the link frame is the URDF's iyy
2.822e-05
>>> round(sum(i.mass for i in RX150_INERTIALS[1:] if not i.placeholder), 6)   # moving parts
1.006086
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import arguments

__all__ = ["LinkInertial", "RX150_INERTIALS"]


def _rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll), the convention of
    ``kinematics.rpy_to_matrix`` (which cannot be imported here: kinematics imports the model,
    and the model imports this module)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


@dataclass(frozen=True)
class LinkInertial:
    """One URDF ``<inertial>``: mass (kg), origin ``xyz`` (m) and ``rpy`` (rad) in the link
    frame, and the tensor about the centre of mass in the origin's frame (kg m²).

    ``attach``/``origin``/``slide`` place a link that is not on the model's joint chain: its
    frame sits at ``origin + d * slide`` in the ``attach`` link's frame (d: the finger position
    for a finger, 0 otherwise), unrotated (every such RX150 joint has rpy = 0).
    """

    link: str
    mass: float
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    ixx: float
    iyy: float
    izz: float
    ixy: float = 0.0
    ixz: float = 0.0
    iyz: float = 0.0
    #: a ROS placeholder (1 g, 0.001 kg m²) on a frame-only link: massless in the dynamics
    placeholder: bool = False
    attach: str | None = None
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    slide: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        what = f"the URDF inertial of {self.link!r}"
        arguments.real_scalar(self.mass, f"{self.link}.mass", f"{what}: a mass in kg", lo=0.0)
        for f in ("xyz", "rpy", "origin", "slide"):
            arguments.real_array(getattr(self, f), f"{self.link}.{f}", (3,), what)
        tensor = self.tensor
        if self.mass > 0 and np.linalg.eigvalsh(tensor).min() < -1e-12:
            raise ValueError(f"{self.link}: the inertia tensor {tensor.tolist()} is not positive "
                             f"semi-definite; check ixx ... iyz against the URDF")

    @property
    def com(self) -> np.ndarray:
        """The centre of mass in the link frame (m)."""
        return np.array(self.xyz, dtype=float)

    @property
    def tensor(self) -> np.ndarray:
        """The tensor as the URDF writes it, in the inertial origin's turned frame (kg m²)."""
        return np.array([[self.ixx, self.ixy, self.ixz],
                         [self.ixy, self.iyy, self.iyz],
                         [self.ixz, self.iyz, self.izz]], dtype=float)

    @property
    def inertia(self) -> np.ndarray:
        """The inertia tensor about the centre of mass, in the link frame (kg m²): R I Rᵀ."""
        R = _rpy_matrix(*self.rpy)
        return R @ self.tensor @ R.T


_Q = (0.0, 0.0, math.pi / 2)     # the rpy of nearly every RX150 inertial origin
_PLACEHOLDER = {"mass": 0.001, "xyz": (0.0, 0.0, 0.0), "rpy": (0.0, 0.0, 0.0), "ixx": 0.001,
                "iyy": 0.001, "izz": 0.001, "placeholder": True}

#: Every ``<inertial>`` of ``rx150.urdf.xacro`` with the gripper bar and fingers shown (the
#: defaults), in the file's order; the optional AR-tag mount is left out. base_link is fixed to
#: the table and does not enter the joint torques.
RX150_INERTIALS: tuple[LinkInertial, ...] = (
    LinkInertial("base_link", 0.766135, (-0.0354501, -0.00335813, 0.0253418), _Q,
                 0.003354, 0.001357, 0.004111, -0.0001247, 0.00001105, 0.0002102),
    LinkInertial("shoulder_link", 0.257774, (-0.000127549, -0.000184747, 0.0079473), _Q,
                 0.0002195, 0.0002226, 0.0002898, -0.0000000045, 0.0000010964, 0.0000001746),
    LinkInertial("upper_arm_link", 0.283759, (0.0125618, -0.000124017, 0.106762), _Q,
                 0.0008609, 0.0007957, 0.0001568, -0.0000009758, 0.0000015061, 0.0001518),
    LinkInertial("forearm_link", 0.23568, (0.08509, 0.000404824, 0.0), _Q,
                 0.0004693, 0.00006242, 0.0004895, -0.000001355, 0.0, 0.0),
    LinkInertial("wrist_link", 0.084957, (0.04236, -0.000010411, 0.010577), _Q,
                 0.00003082, 0.00002822, 0.00003152, 0.0000000191, 0.0000000023, 0.0000025481),
    LinkInertial("gripper_link", 0.072885, (0.02163, 0.0, 0.01141), _Q,
                 0.00002537, 0.00001836, 0.00001674, 0.0, 0.0, 0.000000434),
    LinkInertial("ee_arm_link", **_PLACEHOLDER),
    # on the gripper servo's continuous joint 5.5 mm past ee_arm_link; lumped at horn angle 0
    LinkInertial("gripper_prop_link", 0.00434, (0.000846, -0.000001933, 0.000042), _Q,
                 0.0000005923, 0.0000011156, 0.0000005743, 0.0, 0.0000003195, -0.0000000004,
                 attach="ee_arm_link", origin=(0.0055, 0.0, 0.0)),
    LinkInertial("gripper_bar_link", 0.034199, (0.009687, 0.000000566, 0.004962), _Q,
                 0.0000074125, 0.00002843, 0.0000286, -0.0000000008, -0.0000000006,
                 -0.0000013889),
    LinkInertial("fingers_link", **_PLACEHOLDER),
    # prismatic along fingers_link's y; the right finger mimics the left with -1
    LinkInertial("left_finger_link", 0.016246, (0.013816, 0.0, 0.0), (math.pi, math.pi, _Q[2]),
                 0.000004731, 0.0000015506, 0.0000037467, -0.000000456, 0.0, 0.0,
                 attach="fingers_link", slide=(0.0, 1.0, 0.0)),
    LinkInertial("right_finger_link", 0.016246, (0.013816, 0.0, 0.0), (0.0, math.pi, _Q[2]),
                 0.000004731, 0.0000015506, 0.0000037467, 0.000000456, 0.0, 0.0,
                 attach="fingers_link", slide=(0.0, -1.0, 0.0)),
    LinkInertial("ee_gripper_link", **_PLACEHOLDER),
)
