"""The ReactorX 150's description: the single source of truth for every other layer.

Every number here comes from a primary source: Interbotix's URDF ``rx150.urdf.xacro`` (joint
origins, axes and limits), its motor config ``rx150.yaml``/``modes.yaml`` (servo IDs, Drive Mode,
position limits), ``mr_descriptions.py`` (the product-of-exponentials model), and the ROBOTIS
e-manual for the XM430-W350 and XL430-W250; ``docs/sources.md`` lists the files and revisions.
The geometry is written down once, as the URDF joints (``_URDF``); the limits, ``M``, ``Slist``,
both DH tables and the tool transform are derived from them (``derived_kinematics``), and the tests
hold the derived ``M``/``Slist`` to the published ``mr_descriptions.py`` numbers. The URDF's link
masses and inertias are ``inertials`` (``rx150lab/inertia.py``), for ``rx150lab.dynamics``.

Angles are in radians, lengths in metres, and the joint signs are Interbotix's (the URDF's):
q = 0 is the "L" pose with the upper arm leaning 5 cm forward and the forearm horizontal; a
positive shoulder angle tips the arm forward and down.

>>> RX150.joint_names
('waist', 'shoulder', 'elbow', 'wrist_angle', 'wrist_rotate')
>>> RX150.servo_ids["elbow"], RX150.servo_models["elbow"]
(3, 'XM430-W350')
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from . import arguments
from .inertia import RX150_INERTIALS, LinkInertial

__all__ = [
    "ArmModel",
    "check_model",
    "DHRow",
    "derived_kinematics",
    "planar_lengths",
    "GripperGeometry",
    "UrdfJoint",
    "RX150",
    "THESIS_DH_TABLE",
    "THESIS_LINK_LENGTHS",
    "PHI",
    "SERVO_MODEL_NUMBERS",
]


def _frozen(a) -> np.ndarray:
    """A read-only float array, so nobody edits the model by accident."""
    arr = np.array(a, dtype=float)
    arr.setflags(write=False)
    return arr


class DHRow(NamedTuple):
    """One row of a DH table: ``theta = q_i + theta_offset``; lengths in m, angles in rad.

    The same four fields serve both conventions. In the standard (distal) convention ``a`` and
    ``alpha`` belong to link i (applied after the joint); in the modified (Craig) convention they
    are a_{i-1} and alpha_{i-1} (applied before it). A row is a tuple of four numbers, so a table
    travels as plain data wherever a list of rows does (a lab check, ``np.array(table)``).

    >>> RX150.dh_table[0]
    DHRow(theta_offset=0.0, d=0.10457, a=0.0, alpha=-1.5707963267948966)
    >>> RX150.dh_table[0] == (0.0, 0.10457, 0.0, -math.pi / 2)
    True
    """

    theta_offset: float
    d: float
    a: float
    alpha: float


@dataclass(frozen=True)
class UrdfJoint:
    """A joint of the URDF chain: origin translation (rpy is zero for every RX150 joint)."""

    name: str
    type: str  # "revolute", "fixed", "prismatic", "continuous"
    parent: str
    child: str
    xyz: tuple[float, float, float]
    axis: tuple[float, float, float] = (0.0, 0.0, 0.0)
    lower: float | None = None
    upper: float | None = None
    velocity: float | None = None
    effort: float | None = None


@dataclass(frozen=True)
class GripperGeometry:
    """The RX150 gripper: each finger slides 15-37 mm from the centre (jaw opening 30-74 mm).

    The servo turns a horn (radius ``horn_radius``) that pushes the fingers through arms of length
    ``arm_length`` (Interbotix ``rx150.yaml`` and ``xs_driver.cpp``).
    """

    #: distance from fingers_link to ee_gripper_link along the gripper's x axis (the URDF's
    #: ee_gripper joint)
    finger_length: float
    finger_min: float = 0.015
    finger_max: float = 0.037
    horn_radius: float = 0.014
    arm_length: float = 0.024

    def finger_position(self, horn_angle: float) -> float:
        """Finger distance from the centre (m) for a gripper-servo horn angle (rad).

        Interbotix's ``convert_angular_position_to_linear``:

        >>> round(RX150.gripper.finger_position(0.0), 6)
        0.019494
        """
        horn_angle = arguments.real_scalar(horn_angle, "horn_angle",
                                           "the gripper servo's angle in rad")
        r, L = self.horn_radius, self.arm_length
        a1 = r * math.sin(horn_angle)
        c = math.sqrt(r * r - a1 * a1)
        return a1 + math.sqrt(L * L - c * c)


#: ROBOTIS model numbers (Model Number register, address 0).
SERVO_MODEL_NUMBERS = {"XM430-W350": 1020, "XL430-W250": 1060}

#: The Interbotix 5-DOF layout the derived kinematics assumes: joint name -> rotation axis.
_LAYOUT = {"waist": (0, 0, 1), "shoulder": (0, 1, 0), "elbow": (0, 1, 0),
           "wrist_angle": (0, 1, 0), "wrist_rotate": (1, 0, 0)}


def _ry(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1]], dtype=float)


def planar_lengths(urdf_joints: Sequence[UrdfJoint]) -> tuple[float, float, float, float, float]:
    """(shoulder height, elbow offset x and z, forearm, wrist axis to gripper centre) in m, from
    the URDF joint origins of an Interbotix 5-DOF arm; a ValueError names what does not fit the
    layout. ``kinematics.chain_lengths(model)`` gives them for a whole model.

    >>> planar_lengths(RX150.urdf_joints)
    (0.10457, 0.05, 0.15, 0.15, 0.158575)
    """
    j = {u.name: u for u in urdf_joints}
    missing = [n for n in (*_LAYOUT, "ee_gripper") if n not in j]
    if missing:
        raise ValueError(f"the URDF chain has no joint {', '.join(map(repr, missing))}; the "
                         f"planar chain needs an Interbotix 5-DOF arm's joints "
                         f"({', '.join(_LAYOUT)}, ..., ee_gripper). For another arm write its DH "
                         f"table and use kinematics.DHChain")
    for name, axis in _LAYOUT.items():
        if tuple(float(v) for v in j[name].axis) != axis:
            raise ValueError(f"joint {name!r} turns about {j[name].axis}, not {axis}: not the "
                             f"Interbotix 5-DOF layout; use kinematics.DHChain with its DH table")
    # the closed form reads only these offsets; any other would move a joint off the arm's plane
    # or its axis, which the planar chain does not model
    read = {"waist": (2,), "shoulder": (2,), "elbow": (0, 2), "wrist_angle": (0,)}
    after = urdf_joints[list(urdf_joints).index(j["wrist_rotate"]):]
    for u in (*(j[n] for n in read), *after):
        if u.name != "wrist_rotate" and u.type != "fixed" and u.name not in read:
            continue
        off = [k for k in range(3) if k not in read.get(u.name, (0,)) and u.xyz[k] != 0]
        if off:
            raise ValueError(f"joint {u.name!r} has origin {u.xyz}: its {'xyz'[off[0]]} offset "
                             f"is not that of the Interbotix 5-DOF layout (every offset along "
                             f"the arm's plane); use kinematics.DHChain with its DH table")
    h = j["waist"].xyz[2] + j["shoulder"].xyz[2]
    ex, ez = j["elbow"].xyz[0], j["elbow"].xyz[2]
    forearm = j["wrist_angle"].xyz[0]
    tool = sum(u.xyz[0] for u in after if u.name == "wrist_rotate" or u.type == "fixed")
    # sums of the URDF's decimal offsets, rounded to 1e-12 m so 0.06566 + 0.03891 is 0.10457
    return tuple(round(float(v), 12) for v in (h, ex, ez, forearm, tool))


def derived_kinematics(urdf_joints: Sequence[UrdfJoint]) -> dict:
    """The fields of an ``ArmModel`` that follow from its URDF joints: joint limits (lower,
    upper, velocity_limits, effort_limits), the product-of-exponentials ``M`` and ``Slist``, the
    standard and modified DH tables and the DH tool transform.

    ``M`` and ``Slist`` come from the chain itself (every joint origin is a pure translation,
    rpy = 0, as in all Interbotix URDFs): M is the sum of the origins, and screw i is
    (ω_i, −ω_i × p_i) for axis ω_i through the joint's home position p_i. The DH tables are those
    of the Interbotix 5-DOF layout with the chain's lengths: the upper arm of length
    L2 = hypot(ex, ez) leans by φ = atan2(ez, ex), so rows 2 and 3 carry ∓φ as offsets. Another
    arm of the family is one line: ``dataclasses.replace(RX150, name=..., urdf_joints=j,
    **derived_kinematics(j))`` (the tests build the ReactorX 200 so).

    >>> k = derived_kinematics(RX150.urdf_joints)
    >>> k["M"][:3, 3].tolist(), k["Slist"][:, 2].tolist()
    ([0.358575, 0.0, 0.25457], [0.0, 1.0, 0.0, -0.25457, 0.0, 0.05])
    """
    joints = tuple(urdf_joints)
    if not joints or not all(isinstance(u, UrdfJoint) for u in joints):
        raise TypeError("urdf_joints must be a sequence of model.UrdfJoint")
    arm = [u for u in joints if u.type == "revolute"]
    for u in arm:
        for f in ("lower", "upper", "velocity", "effort"):
            if getattr(u, f) is None:
                raise ValueError(f"revolute joint {u.name!r} has no {f} limit")
        if not u.lower < u.upper:
            raise ValueError(f"joint {u.name!r}: lower limit {u.lower} must be below upper "
                             f"{u.upper}")
    h, ex, ez, forearm, tool_len = planar_lengths(joints)
    phi, l2 = math.atan2(ez, ex), math.hypot(ex, ez)
    p = np.zeros(3)
    screws = []
    for u in joints:
        p = np.round(p + np.asarray(u.xyz, dtype=float), 12)   # as in planar_lengths
        if u.type == "revolute":
            w = np.asarray(u.axis, dtype=float)
            screws.append(np.concatenate([w, -np.cross(w, p)]) + 0.0)
    M = np.eye(4)
    M[:3, 3] = p
    return {
        "lower": _frozen([u.lower for u in arm]),
        "upper": _frozen([u.upper for u in arm]),
        "velocity_limits": _frozen([u.velocity for u in arm]),
        "effort_limits": _frozen([u.effort for u in arm]),
        "M": _frozen(M),
        "Slist": _frozen(np.array(screws).T),
        # Standard DH: A_i = Rz(q_i + offset) Tz(d) Tx(a) Rx(alpha)
        "dh_table": (
            DHRow(0.0, h, 0.0, -math.pi / 2),
            DHRow(-phi, 0.0, l2, 0.0),
            DHRow(phi, 0.0, forearm, 0.0),
            DHRow(math.pi / 2, 0.0, 0.0, math.pi / 2),
            DHRow(0.0, tool_len, 0.0, 0.0),
        ),
        # Modified DH: A_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(q_i + offset) Tz(d_i)
        "mdh_table": (
            DHRow(0.0, h, 0.0, 0.0),
            DHRow(-phi, 0.0, 0.0, -math.pi / 2),
            DHRow(phi, 0.0, l2, 0.0),
            DHRow(math.pi / 2, 0.0, forearm, 0.0),
            DHRow(0.0, tool_len, 0.0, math.pi / 2),
        ),
        # Frame 5 has z along the wrist-rotate axis; Interbotix's EE frame has x there and z up.
        "tool": _frozen(_ry(-math.pi / 2)),
    }


@dataclass(frozen=True)
class ArmModel:
    """Everything the course knows about one arm type. ``RX150`` is the instance to use.

    The constructor checks that the fields fit together (one limit, velocity and home angle per
    joint, a servo ID per joint and for the gripper, 4x4 ``M`` and ``tool``, 6xn ``Slist``, n DH
    rows), so a model for another arm fails at once with the field to fix.
    """

    name: str
    joint_names: tuple[str, ...]
    gripper_name: str
    servo_ids: dict[str, int]
    servo_models: dict[str, str]
    lower: np.ndarray
    upper: np.ndarray
    velocity_limits: np.ndarray
    effort_limits: np.ndarray
    position_limit_ticks: dict[str, tuple[int, int]]
    velocity_limit_register: dict[str, int]
    reverse: dict[str, bool]
    operating_modes: dict[str, str]
    home: np.ndarray
    sleep: np.ndarray
    M: np.ndarray
    Slist: np.ndarray
    urdf_joints: tuple[UrdfJoint, ...]
    dh_table: tuple[DHRow, ...]
    mdh_table: tuple[DHRow, ...]
    tool: np.ndarray
    gripper: GripperGeometry
    baud_rate: int = 1_000_000
    return_delay_time: int = 0
    #: Interbotix's default trajectory timing (``set_trajectory_time(2.0, 0.3)``), in s
    moving_time: float = 2.0
    accel_time: float = 0.3
    #: the URDF's ``<inertial>`` tags (``inertia.LinkInertial``), for ``rx150lab.dynamics``;
    #: empty for a model without mass properties
    inertials: tuple[LinkInertial, ...] = ()

    def __post_init__(self) -> None:
        n = len(self.joint_names)
        if not n or not all(isinstance(j, str) for j in self.joint_names):
            raise ValueError(f"{self.name}: joint_names must be a non-empty tuple of names")
        for f in ("lower", "upper", "velocity_limits", "effort_limits", "home", "sleep"):
            v = arguments.real_array(getattr(self, f), f"{self.name}.{f}", (n,))
            object.__setattr__(self, f, _frozen(v))
        if not np.all(self.lower < self.upper):
            raise ValueError(f"{self.name}: every lower limit must be below its upper limit; got "
                             f"lower={self.lower.tolist()}, upper={self.upper.tolist()}")
        for f, shape in (("M", (4, 4)), ("tool", (4, 4)), ("Slist", (6, n))):
            v = arguments.real_array(getattr(self, f), f"{self.name}.{f}", shape)
            object.__setattr__(self, f, _frozen(v))
        for f in ("dh_table", "mdh_table"):
            if len(getattr(self, f)) != n:
                raise ValueError(f"{self.name}.{f} has {len(getattr(self, f))} rows for {n} joints")
        servos = (*self.joint_names, self.gripper_name)
        for f in ("servo_ids", "servo_models"):
            missing = [s for s in servos if s not in getattr(self, f)]
            if missing:
                raise ValueError(f"{self.name}.{f} has no entry for {', '.join(missing)}")
        if not all(isinstance(i, LinkInertial) for i in self.inertials):
            raise TypeError(f"{self.name}.inertials must be a tuple of inertia.LinkInertial")
        object.__setattr__(self, "inertials", tuple(self.inertials))
        if not (self.moving_time > 0 and 0 <= self.accel_time <= self.moving_time / 2):
            raise ValueError(f"{self.name}: need moving_time > 0 and 0 <= accel_time <= "
                             f"moving_time / 2 (s); got {self.moving_time}, {self.accel_time}")

    def __repr__(self) -> str:
        # the dataclass repr spells out every limit, URDF joint and DH row: about 5 kB
        ids = sorted(self.servo_ids.values())
        return (f"<ArmModel {self.name}: {self.n_joints} joints ({self.joint_names[0]} ... "
                f"{self.joint_names[-1]}) + {self.gripper_name}, servo IDs {ids[0]}-{ids[-1]}, "
                f"{self.baud_rate} baud>")

    @property
    def n_joints(self) -> int:
        """Number of arm joints (the gripper is not one)."""
        return len(self.joint_names)

    @property
    def all_servo_names(self) -> tuple[str, ...]:
        """Arm joints then the gripper, in Interbotix's joint_order."""
        return (*self.joint_names, self.gripper_name)

    @property
    def link_names(self) -> tuple[str, ...]:
        """The URDF's links from base_link to the gripper centre (``kinematics.link_frames``)."""
        return ("base_link",) + tuple(u.child for u in self.urdf_joints)

    def joint_index(self, name: str) -> int:
        """Index of a joint by name, with an error that lists the valid names.

        >>> RX150.joint_index("elbow")
        2
        """
        if not isinstance(name, str):
            raise TypeError(f"a joint name is a string such as 'elbow'; got {arguments.show(name)}")
        try:
            return self.joint_names.index(name)
        except ValueError:
            names = ", ".join(self.joint_names)
            msg = f"{name!r} is not an {self.name} joint; the joints are {names}"
            raise KeyError(msg) from None

    def servo_name(self, servo_id: int) -> str:
        """The joint (or 'gripper') a servo ID drives; 'unknown' for an ID the arm does not use.

        >>> RX150.servo_name(4), RX150.servo_name(42)
        ('wrist_angle', 'unknown')
        """
        sid = arguments.integer(servo_id, "servo_id", lo=0, hi=253)
        for name, s in self.servo_ids.items():
            if s == sid:
                return name
        return "unknown"

    def within_limits(self, q: ArrayLike, tol: float = 1e-9) -> np.ndarray | bool:
        """True where every joint of ``q`` ((n,) or (N, n)) lies within the URDF limits.

        >>> RX150.within_limits(RX150.sleep), RX150.within_limits([0, 0, 1.7, 0, 0])
        (True, False)
        """
        n = self.n_joints
        qa = arguments.real_array(q, "q", [(n,), (-1, n)],
                                what=f"the {n} joint angles {self.joint_names} in rad")
        tol = arguments.real_scalar(tol, "tol", lo=0.0)
        ok = np.all((qa >= self.lower - tol) & (qa <= self.upper + tol), axis=-1)
        return bool(ok) if qa.ndim == 1 else ok


def check_model(model: object, name: str = "model") -> ArmModel:
    """``model`` if it is an ``ArmModel``, else a TypeError that says what to pass.

    >>> check_model("rx150")
    Traceback (most recent call last):
    ...
    TypeError: model must be an rx150lab.model.ArmModel such as RX150; got 'rx150'
    """
    if not isinstance(model, ArmModel):
        raise TypeError(f"{name} must be an rx150lab.model.ArmModel such as RX150; got "
                        f"{arguments.show(model)}")
    return model


_URDF = (
    UrdfJoint("waist", "revolute", "base_link", "shoulder_link", (0, 0, 0.06566), (0, 0, 1),
              -math.pi + 1e-5, math.pi - 1e-5, math.pi, 8),
    UrdfJoint("shoulder", "revolute", "shoulder_link", "upper_arm_link", (0, 0, 0.03891),
              (0, 1, 0), math.radians(-106), math.radians(100), math.pi, 18),
    UrdfJoint("elbow", "revolute", "upper_arm_link", "forearm_link", (0.05, 0, 0.15), (0, 1, 0),
              math.radians(-102), math.radians(95), math.pi, 13),
    UrdfJoint("wrist_angle", "revolute", "forearm_link", "wrist_link", (0.15, 0, 0), (0, 1, 0),
              math.radians(-100), math.radians(123), math.pi, 5),
    UrdfJoint("wrist_rotate", "revolute", "wrist_link", "gripper_link", (0.065, 0, 0), (1, 0, 0),
              -math.pi + 1e-5, math.pi - 1e-5, math.pi, 1),
    UrdfJoint("ee_arm", "fixed", "gripper_link", "ee_arm_link", (0.043, 0, 0)),
    UrdfJoint("gripper_bar", "fixed", "ee_arm_link", "gripper_bar_link", (0, 0, 0)),
    UrdfJoint("ee_bar", "fixed", "gripper_bar_link", "fingers_link", (0.023, 0, 0)),
    UrdfJoint("ee_gripper", "fixed", "fingers_link", "ee_gripper_link", (0.027575, 0, 0)),
)

_JOINTS = ("waist", "shoulder", "elbow", "wrist_angle", "wrist_rotate")
_H, _EX, _EZ, _LF, _LT = planar_lengths(_URDF)
#: φ = atan2(ez, ex) = atan2(0.15, 0.05): the angle of the upper arm's elbow offset (5 cm forward
#: over 15 cm up), from the URDF's elbow origin.
PHI = math.atan2(_EZ, _EX)

RX150 = ArmModel(
    name="rx150",
    joint_names=_JOINTS,
    gripper_name="gripper",
    servo_ids={"waist": 1, "shoulder": 2, "elbow": 3, "wrist_angle": 4, "wrist_rotate": 5,
               "gripper": 6},
    servo_models={"waist": "XM430-W350", "shoulder": "XM430-W350", "elbow": "XM430-W350",
                  "wrist_angle": "XL430-W250", "wrist_rotate": "XL430-W250",
                  "gripper": "XL430-W250"},
    # Min/Max_Position_Limit written by the Interbotix driver (rx150.yaml)
    position_limit_ticks={"waist": (0, 4095), "shoulder": (841, 3185), "elbow": (887, 3129),
                          "wrist_angle": (910, 3447), "wrist_rotate": (0, 4095),
                          "gripper": (0, 4095)},
    # Velocity_Limit 131 x 0.229 rev/min = pi rad/s, on every servo
    velocity_limit_register=dict.fromkeys(
        ("waist", "shoulder", "elbow", "wrist_angle", "wrist_rotate", "gripper"), 131),
    # Drive_Mode bit 0 in rx150.yaml: the servo itself mirrors these joints
    reverse={"waist": False, "shoulder": True, "elbow": True, "wrist_angle": True,
             "wrist_rotate": False, "gripper": False},
    operating_modes={"waist": "position", "shoulder": "position", "elbow": "position",
                     "wrist_angle": "position", "wrist_rotate": "position", "gripper": "pwm"},
    home=_frozen(np.zeros(5)),
    sleep=_frozen([0.0, -1.80, 1.55, 0.8, 0.0]),
    urdf_joints=_URDF,
    gripper=GripperGeometry(finger_length=_URDF[-1].xyz[0]),
    inertials=RX150_INERTIALS,
    **derived_kinematics(_URDF),
)

#: Link lengths of the thesis's own code snippet (§5.3.4): l1 + l2 is the shoulder height it uses.
THESIS_LINK_LENGTHS = {"l1": 0.140, "l2": 0.110, "b1": 0.05, "l3": 0.150, "l4": 0.150}

#: The thesis's Table 5.2 ("4-dof revolute manipulator with offset") with its snippet's lengths.
#: Standard DH, theta = q_i (no offsets), no wrist rotate and no tool transform; its own joint
#: signs (alpha1 = +90°, so a positive q2 lifts the arm). It puts the shoulder pivot at
#: l1 + l2 = 0.25 m above the base, where the real one is at 0.10457 m, and it ends at the wrist
#: axis plus 15 cm rather than at the gripper's centre (0.158575 m past the wrist). Lab 01 uses
#: it to show how a plausible-looking table is checked against the real geometry.
THESIS_DH_TABLE = (
    DHRow(0.0, THESIS_LINK_LENGTHS["l1"] + THESIS_LINK_LENGTHS["l2"], 0.0, math.pi / 2),
    DHRow(0.0, 0.0, THESIS_LINK_LENGTHS["b1"], 0.0),
    DHRow(0.0, 0.0, THESIS_LINK_LENGTHS["l3"], 0.0),
    DHRow(0.0, 0.0, THESIS_LINK_LENGTHS["l4"], 0.0),
)
