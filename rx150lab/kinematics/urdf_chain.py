"""The general URDF chain walk: every link frame of any ``ArmModel``, joint by joint.

It knows nothing of the RX150 family's shape, so it is the reference the closed form
(``closed_form``) is tested against, and what the viewer draws.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .. import arguments
from ..model import RX150, ArmModel, check_model

__all__ = ["LINK_NAMES", "link_frames"]

#: The frames ``link_frames`` returns for the RX150, in order (the URDF's links from base to
#: gripper centre); another model's are ``model.link_names``.
LINK_NAMES = RX150.link_names


def _axis_rotation(axis, angle: np.ndarray) -> np.ndarray:
    """(N,) angles about a unit coordinate axis -> (N, 3, 3) rotations (Rodrigues)."""
    k = np.asarray(axis, dtype=float)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def link_frames(q: ArrayLike, model: ArmModel = RX150) -> np.ndarray:
    """All link frames of the URDF chain (for the viewer): (n,) -> (K,4,4), (N,n) -> (N,K,4,4).

    The K frames are ``model.link_names`` (``LINK_NAMES`` for the RX150: base_link ...
    ee_gripper_link), each in base_link. This walks the URDF joint by joint, so it works for any
    ``ArmModel``; the tests hold ``fk`` to its last frame.

    >>> F = link_frames(np.zeros(5))
    >>> LINK_NAMES[3], np.round(F[3][:3, 3], 5)    # the elbow axis at the home pose
    ('forearm_link', array([0.05   , 0.     , 0.25457]))
    """
    model = check_model(model)
    n = model.n_joints
    q = arguments.real_array(q, "q", [(n,), (-1, n)],
                             what=f"the {n} joint angles {model.joint_names} in rad")
    single = q.ndim == 1
    qb = np.atleast_2d(q)
    m = qb.shape[0]
    T = np.broadcast_to(np.eye(4), (m, 4, 4)).copy()
    frames = [T.copy()]
    k = 0
    for joint in model.urdf_joints:
        step = np.broadcast_to(np.eye(4), (m, 4, 4)).copy()
        step[:, :3, 3] = joint.xyz
        if joint.type == "revolute":
            step[:, :3, :3] = _axis_rotation(joint.axis, qb[:, k])
            k += 1
        T = T @ step
        frames.append(T)
    out = np.stack(frames, axis=1)
    return out[0] if single else out
