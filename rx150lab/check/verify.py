"""Ready-made verdicts for checks: close to a value, a valid rotation, an IK answer that works.

Each function returns a ``verify(value) -> None | str`` for ``Check(verify=...)``: None when the
value is right, otherwise a sentence saying what was expected and what came back.

>>> close(1.0)(1.0 + 1e-9) is None
True
>>> close([0.0, 1.0])([0.0, 2.0])
'expected [0.0, 1.0], got [0.0, 2.0] (largest difference 1 at index (1,))'
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..model import RX150, ArmModel

__all__ = ["close", "pose_reached"]


def _fmt(a) -> str:
    a = np.asarray(a, dtype=float)
    if a.size > 12:
        return np.array2string(a, precision=4, separator=", ", threshold=12).replace("\n", "")
    return repr(np.round(a, 6).tolist())


def _numeric(value, shape: tuple[int, ...]) -> tuple[np.ndarray | None, str | None]:
    """The value as a float array of ``shape``, or (None, what is wrong with it)."""
    if value is None:   # np.asarray(None, dtype=float) is nan: "got nan" would mislead
        return None, "returned None: is its `return` missing?"
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return None, f"expected numbers of shape {shape}, got {type(value).__name__} {value!r}"
    if a.shape != shape:
        return None, f"expected shape {shape}, got shape {a.shape}"
    if not np.isfinite(a).all():
        return None, f"expected finite numbers, got {_fmt(a)}"
    return a, None


def close(expected, atol: float = 1e-6, rtol: float = 0.0,
          mistakes: Sequence[tuple[object, str]] = ()) -> Callable[[object], str | None]:
    """The value equals ``expected`` (same shape) within ``atol + rtol·|expected|``.

    ``mistakes`` are (value, explanation) pairs for typical wrong answers: a value that matches
    one gets its explanation added, so the student learns *which* mistake it was.

    >>> verify = close([1.0], mistakes=[([57.29578], "that is the answer in degrees")])
    >>> print(verify([57.29578]))
    expected [1.0], got [57.29578] (...); that is the answer in degrees
    """
    exp = np.asarray(expected, dtype=float)
    known = [(np.asarray(v, dtype=float), words) for v, words in mistakes]

    def verify(value) -> str | None:
        got, problem = _numeric(value, exp.shape)
        if problem:
            return problem
        diff = np.abs(got - exp)
        if np.all(diff <= atol + rtol * np.abs(exp)):
            return None
        worst = tuple(int(i) for i in np.unravel_index(int(np.argmax(diff)), diff.shape))
        text = (f"expected {_fmt(exp)}, got {_fmt(got)} (largest difference "
                f"{float(diff[worst]):.3g}" + (f" at index {worst})" if worst else ")"))
        for wrong, words in known:
            if wrong.shape == got.shape and np.all(np.abs(got - wrong)
                                                   <= atol + rtol * np.abs(wrong)):
                return f"{text}; {words}"
        return text

    return verify


def pose_reached(target, model: ArmModel = RX150, atol_position: float = 1e-4,
                 atol_orientation: float = 1e-3, position_only: bool = False
                 ) -> Callable[[object], str | None]:
    """The value is a joint vector inside the limits whose FK reaches ``target``.

    ``target`` is a 4x4 pose or a (3,) position (then only the position is compared). Any
    solution counts, not one particular joint vector: IK has several.
    """
    from ..kinematics import fk

    T = np.asarray(target, dtype=float)
    position_only = position_only or T.shape == (3,)
    p_target = T if T.shape == (3,) else T[:3, 3]

    def verify(value) -> str | None:
        q, problem = _numeric(value, (model.n_joints,))
        if problem:
            return problem
        if not model.within_limits(q, tol=1e-6):
            bad = [f"{n} {np.degrees(v):.1f}°" for n, v, lo, hi in
                   zip(model.joint_names, q, model.lower, model.upper) if not lo <= v <= hi]
            return f"the joints are outside their limits: {', '.join(bad)}"
        reached = fk(q)
        dp = float(np.linalg.norm(reached[:3, 3] - p_target))
        if dp > atol_position:
            far = f"{100 * dp:.2f} cm" if dp >= 0.01 else f"{1000 * dp:.2g} mm"
            return f"fk(q) puts the gripper at {_fmt(reached[:3, 3])}, {far} from the target " \
                   f"{_fmt(p_target)}"
        if not position_only:
            R_err = reached[:3, :3].T @ T[:3, :3]
            angle = float(np.arccos(np.clip((np.trace(R_err) - 1) / 2, -1.0, 1.0)))
            if angle > atol_orientation:
                return f"the position is right but the orientation is {np.degrees(angle):.2f}° off"
        return None

    return verify
