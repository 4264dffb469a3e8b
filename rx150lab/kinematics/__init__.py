"""Numeric forward kinematics, link frames, the geometric Jacobian and pose helpers for the
RX150 and the arms of its family.

One module per job:

- ``closed_form``: the closed form of the Interbotix 5-DOF layout, with the lengths of the
  ``ArmModel`` given (``fk``, ``jacobian``, ``planar_points``, ``chain_lengths``; a model's
  lengths are read once, ``planar_chain``);
- ``urdf_chain``: ``link_frames``, the general URDF chain walk for any ``ArmModel``;
- ``dh_chain``: ``DHChain``, FK and Jacobian of any DH table, and ``dh_rows``, the one check of
  a DH table's shape (``rx150lab.dh`` uses it too);
- ``pose``: rotations, roll-pitch-yaw, poses from components and back, the poses a 5-DOF arm can
  take (``pose_5dof``), ``pose_error``.

Every length comes from the model's URDF joints (``rx150lab.model``); the default model is the
RX150, and ``model=`` gives another arm of the family its own poses. The tests hold the closed
form to the URDF chain walk, to the product of exponentials and to both DH tables, for the RX150
and the ReactorX 200. Every function checks its input (shape, numbers, finite) and says which
argument is wrong.

>>> import numpy as np
>>> from rx150lab.model import RX150
>>> np.round(fk(RX150.home)[:3, 3], 6)            # the "L" pose: M of the PoE model
array([0.358575, 0.      , 0.25457 ])
>>> np.round(fk(RX150.sleep)[:3, 3], 6)
array([0.123089, 0.      , 0.073408])
>>> bool(np.allclose(fk(RX150.sleep), link_frames(RX150.sleep)[-1]))
True
>>> np.round(jacobian(RX150.home)[:3, 1], 6) + 0.0  # shoulder: the gripper centre moves down
array([ 0.15    ,  0.      , -0.358575])
>>> np.round(pose_5dof(0.25, 0.0, 0.1, pitch=0.5)[:3, 3], 6)
array([0.25, 0.  , 0.1 ])
>>> fk([0.0, 0.0, float("nan"), 0.0, 0.0])
Traceback (most recent call last):
...
ValueError: q[2] = nan: q must be the 5 joint angles (waist, shoulder, elbow, wrist_angle, \
wrist_rotate) in rad, all finite (no NaN or infinity)
"""

from __future__ import annotations

from .closed_form import (
    MAX_JOINT_ANGLE,
    PlanarChain,
    chain_lengths,
    fk,
    jacobian,
    planar_chain,
    planar_points,
)
from .dh_chain import MAX_LINK_LENGTH, DHChain, dh_rows
from .pose import (
    components_from_pose,
    matrix_to_rpy,
    pose_5dof,
    pose_error,
    pose_from_components,
    reachable_yaw,
    rotation_x,
    rotation_y,
    rotation_z,
    rpy_to_matrix,
)
from .urdf_chain import LINK_NAMES, link_frames

__all__ = [
    "LINK_NAMES",
    "DHChain",
    "dh_rows",
    "PlanarChain",
    "planar_chain",
    "chain_lengths",
    "planar_points",
    "fk",
    "link_frames",
    "jacobian",
    "rotation_x", "rotation_y", "rotation_z",
    "rpy_to_matrix",
    "matrix_to_rpy",
    "pose_from_components",
    "components_from_pose",
    "pose_5dof",
    "reachable_yaw",
    "pose_error",
    "MAX_JOINT_ANGLE",
    "MAX_LINK_LENGTH",
]
