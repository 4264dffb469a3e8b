"""Forward kinematics and the geometric Jacobian of any DH table, in numpy, and the one check of
a DH table's shape that both this module and the symbolic ``rx150lab.dh`` use.

``DHChain`` is for arms without a closed form (a student's own table, another robot): the
numeric twin of ``dh.lambdify_fk``; ``ik.numeric`` solves IK with it.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike

from .. import arguments

__all__ = ["DHChain", "MAX_LINK_LENGTH", "dh_rows"]

#: the longest link a DH table may have (m): anything longer is a unit mistake
MAX_LINK_LENGTH = 1000.0

_ROW = "(theta_offset, d, a, alpha)"


def dh_rows(table: object) -> list[tuple]:
    """The rows of a DH table as tuples, checked for shape: a sequence (not a string or a dict)
    of at least one row of four entries. The entries are the caller's to check (numbers here,
    numbers or sympy expressions in ``rx150lab.dh``).

    >>> dh_rows([(0, 0.1, 0, 0), (0, 0, 0.2)])
    Traceback (most recent call last):
    ...
    ValueError: DH row 2 has 3 entries; a row is (theta_offset, d, a, alpha)
    """
    bad_kind = TypeError(f"a DH table is a list of rows {_ROW}, one per joint; got "
                         f"{arguments.show(table)}")
    if table is None or isinstance(table, (str, bytes, Mapping)):
        raise bad_kind
    try:
        rows = [tuple(r) for r in table]
    except TypeError:
        raise bad_kind from None
    if not rows:
        raise ValueError(f"the DH table has no rows; give one row {_ROW} per joint")
    for i, r in enumerate(rows, 1):
        if len(r) != 4:
            raise ValueError(f"DH row {i} has {len(r)} entries; a row is {_ROW}")
    return rows


class DHChain:
    """FK and geometric Jacobian of a DH table, evaluated together (one pass over the links).

    ``table`` rows are (theta_offset, d, a, alpha) with theta = q_i + theta_offset, standard DH
    (A = Rz(θ) Tz(d) Tx(a) Rx(α)) or ``modified=True`` (A = Rx(α) Tx(a) Rz(θ) Tz(d)); ``tool``
    is a 4x4 rigid transform applied after the last link. All joints revolute. This is the
    numeric twin of ``dh.lambdify_fk`` (which needs sympy); ``ik.numeric`` solves IK with it for
    any arm, a student's own table included.

    >>> from rx150lab.model import RX150
    >>> chain = DHChain(RX150.dh_table, RX150.tool)
    >>> T, J = chain.evaluate(np.zeros(5))
    >>> np.round(T[:3, 3], 6)
    array([0.358575, 0.      , 0.25457 ])
    """

    def __init__(self, table: ArrayLike, tool: ArrayLike | None = None,
                 modified: bool = False) -> None:
        rows = dh_rows(table)
        arr = arguments.real_array(rows, "table", (-1, 4),
                                   hint="entries are numbers in m and rad (use dh.lambdify_fk "
                                        "for symbols)")
        if not isinstance(modified, (bool, np.bool_)):
            raise TypeError(f"modified must be True or False; got {arguments.show(modified)}")
        # a link longer than a kilometre is a unit mistake, and 1e308 would overflow the FK
        big = np.argwhere(np.abs(arr[:, 1:3]) > MAX_LINK_LENGTH)
        if big.size:
            i, j = big[0]
            raise ValueError(f"DH row {i + 1} {'da'[j]} = {arr[i, j + 1]:g} m: links are at most "
                             f"{MAX_LINK_LENGTH:g} m long (give lengths in metres)")
        self.n = arr.shape[0]
        self.offset, self.d, self.a, alpha = arr.T
        self.ca, self.sa = np.cos(alpha), np.sin(alpha)
        self.tool = np.eye(4) if tool is None else arguments.pose_matrix(tool, "tool")
        self.modified = bool(modified)

    def _q(self, q) -> np.ndarray:
        return arguments.real_array(q, "q", (self.n,),
                                    what=f"the chain's {self.n} joint angles in rad")

    def links(self, q: ArrayLike) -> np.ndarray:
        """(n, 4, 4) link matrices A_i(q_i)."""
        return self._links(self._q(q))

    def _links(self, q: np.ndarray) -> np.ndarray:
        th = q + self.offset
        ct, st = np.cos(th), np.sin(th)
        ca, sa, a, d = self.ca, self.sa, self.a, self.d
        A = np.zeros((self.n, 4, 4))
        if self.modified:
            A[:, 0, 0], A[:, 0, 1], A[:, 0, 3] = ct, -st, a
            A[:, 1, 0], A[:, 1, 1], A[:, 1, 2], A[:, 1, 3] = st * ca, ct * ca, -sa, -sa * d
            A[:, 2, 0], A[:, 2, 1], A[:, 2, 2], A[:, 2, 3] = st * sa, ct * sa, ca, ca * d
        else:
            A[:, 0, 0], A[:, 0, 1], A[:, 0, 2], A[:, 0, 3] = ct, -st * ca, st * sa, a * ct
            A[:, 1, 0], A[:, 1, 1], A[:, 1, 2], A[:, 1, 3] = st, ct * ca, -ct * sa, a * st
            A[:, 2, 1], A[:, 2, 2], A[:, 2, 3] = sa, ca, d
        A[:, 3, 3] = 1.0
        return A

    def fk(self, q: ArrayLike) -> np.ndarray:
        """4x4 pose of the tool frame."""
        return self.evaluate_checked(self._q(q))[0]

    def evaluate(self, q: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(4x4 pose, 6xn geometric Jacobian at the tool frame in the base frame)."""
        return self.evaluate_checked(self._q(q))

    def evaluate_checked(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``evaluate`` for a q already checked ((n,) floats, finite): the solvers' inner loop."""
        A = self._links(q)
        frames = [np.eye(4)]
        for Ai in A:
            frames.append(frames[-1] @ Ai)
        # standard DH: joint i turns about z of frame i-1; modified: about z of frame i
        F = np.array(frames[1:] if self.modified else frames[:-1])
        axes, points = F[:, :3, 2], F[:, :3, 3]
        T = frames[-1] @ self.tool
        J = np.empty((6, self.n))
        v = T[:3, 3] - points
        J[0] = axes[:, 1] * v[:, 2] - axes[:, 2] * v[:, 1]
        J[1] = axes[:, 2] * v[:, 0] - axes[:, 0] * v[:, 2]
        J[2] = axes[:, 0] * v[:, 1] - axes[:, 1] * v[:, 0]
        J[3:] = axes.T
        return T, J
