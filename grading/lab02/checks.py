"""Lab 02 (inverse kinematics): the hidden checks.

An IK answer is judged by what it does, never against one joint vector: forward kinematics of
the returned angles (``rx150lab.kinematics.fk``, the URDF's chain) must reach the target inside
the joint limits, on the requested elbow branch where the exercise asks for one. The inputs are
ones a student has not seen: the two-link arm in every quadrant, at the rim and the hole of its
reach, with the link lengths the other way round, and targets it cannot reach, which must raise
``ValueError`` (an expected-exception check, ``raises=ValueError``); RX150 targets made from
seeded random in-limit poses on both elbows and off to the side; the numeric solvers from
seeded random warm starts, each call under a time limit; a damped step where the arm is
stretched out (singular: only the damping keeps it finite); and damped least squares where the
unclipped iteration would leave the joint limits.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from rx150lab.check import Check, close
from rx150lab.check import lab02 as public
from rx150lab.ik import analytic_batch
from rx150lab.kinematics import fk, jacobian
from rx150lab.model import PHI, RX150

_rng = np.random.default_rng(2002)   # seeded: every student gets the same inputs
LO, HI = RX150.lower, RX150.upper


def hidden(check, visibility: str = "hidden", **changes):
    """A public check's verdict on new inputs, as a hidden (or after_due_date) check."""
    return dataclasses.replace(check, visibility=visibility, **changes)


# --- ik_2link ---------------------------------------------------------------------------------

L1, L2 = 0.2, 0.15
_QUADRANTS = {"first": (0.22, 0.12), "second": (-0.2, 0.1), "third": (-0.15, -0.2),
              "fourth": (0.1, -0.25)}

_OUT_OF_REACH = ("a target beyond the two links' combined length (or inside the hole they leave "
                 "at the base) cannot be reached: the cosine of eq. 2-7 is then outside [−1, 1] "
                 "and np.arccos would return NaN; check it and raise ValueError saying so, as "
                 "the docstring asks")


def _unreachable(x: float, y: float, why: str) -> Check:
    return Check(f"ik_2link refuses a target {why} (raises ValueError)", "ik_2link",
                 args=(x, y, L1, L2), raises=ValueError, hint=_OUT_OF_REACH,
                 visibility="hidden")


TWO_LINK = [
    *[hidden(public._2link_check(x, y, elbow), name=f"ik_2link in the {q} quadrant, "
                                                     f"elbow={elbow}")
      for q, (x, y) in _QUADRANTS.items() for elbow in (1, -1)],
    hidden(public._2link_check(0.0, 0.3, 1), name="ik_2link straight up (x = 0), elbow=1"),
    hidden(public._2link_check(round((L1 + L2) * (1 - 1e-6), 9), 0.0, 1),
           name="ik_2link a micrometre inside full stretch, elbow=1"),
    hidden(public._2link_check(round(abs(L1 - L2) * (1 + 1e-6), 9), 0.0, -1), "after_due_date",
           name="ik_2link just outside the hole at the base, elbow=-1"),
    hidden(public._2link_check(0.1, 0.2, 1, l1=0.15, l2=0.2),
           name="ik_2link with the longer link second (l1 < l2), elbow=1"),
    _unreachable(0.5, 0.0, "too far"),
    _unreachable(-0.3, 0.3, "too far, behind the base"),
    _unreachable(0.01, 0.02, "inside the hole at the base"),
]


# --- ik_rx150: targets made from seeded random in-limit poses --------------------------------

def _rx150_targets(elbow: str, n: int, off_axis: bool) -> list[tuple[list[float], float]]:
    """``n`` reachable (position, pitch) targets on ``elbow``'s branch: positions in front of
    the arm (off to the side if ``off_axis``), pitches between −0.8 and 1.4 rad, kept when the
    closed form (``rx150lab.ik.analytic_batch``) reaches them inside the joint limits."""
    found = []
    while len(found) < n:
        yaw = _rng.uniform(0.6, 1.3) * _rng.choice([-1, 1]) if off_axis else _rng.uniform(-0.2,
                                                                                         0.2)
        r, z = _rng.uniform(0.12, 0.38), _rng.uniform(0.02, 0.35)
        position = np.round([r * math.cos(yaw), r * math.sin(yaw), z], 4)
        pitch = float(np.round(_rng.uniform(-0.8, 1.4), 4))
        q, ok = analytic_batch([position], pitch, elbow=elbow)
        if ok[0] and abs(public._elbow_side(q[0])) > 1e-3:
            found.append((position.tolist(), pitch))
    return found


RX150_IK = [
    *[hidden(public._rx150_check(p, pitch, 1), name=f"ik_rx150, elbow up, a seeded random "
                                                    f"target ({k} of 3)")
      for k, (p, pitch) in enumerate(_rx150_targets("up", 3, off_axis=False), 1)],
    *[hidden(public._rx150_check(p, pitch, -1), name=f"ik_rx150, elbow down, a seeded random "
                                                     f"target ({k} of 2)")
      for k, (p, pitch) in enumerate(_rx150_targets("down", 2, off_axis=False), 1)],
    *[hidden(public._rx150_check(p, pitch, e), name=f"ik_rx150, elbow {w}, a seeded random "
                                                    f"target off to the side")
      for (e, w), (p, pitch) in zip(((1, "up"), (-1, "down")),
                                    _rx150_targets("up", 1, True) +
                                    _rx150_targets("down", 1, True))],
]


# --- ik_slsqp and ik_dls from seeded random warm starts --------------------------------------

def _warm_starts(n: int, spread: float) -> list[tuple[list[float], list[float]]]:
    """(target position, q0): the target is fk of a seeded random pose inside the limits
    (away from them by 0.1 rad), q0 that pose moved by up to ``spread`` rad per joint."""
    out = []
    for _ in range(n):
        q = _rng.uniform(LO + 0.1, HI - 0.1)
        q0 = np.clip(q + _rng.uniform(-spread, spread, 5), LO, HI)
        out.append((np.round(fk(q)[:3, 3], 5).tolist(), np.round(q0, 4).tolist()))
    return out


NUMERIC = [
    *[hidden(public._slsqp_check(p, q0, "a seeded random warm start"),
             name=f"ik_slsqp from a seeded random warm start ({k} of 3), within 0.1 mm",
             timeout_s=10)
      for k, (p, q0) in enumerate(_warm_starts(3, 0.5), 1)],
    *[hidden(public._dls_check(p, q0, "a seeded random warm start"),
             name=f"ik_dls from a seeded random warm start ({k} of 3), within 0.1 mm",
             timeout_s=10)
      for k, (p, q0) in enumerate(_warm_starts(3, 0.3), 1)],
]


# --- dls_step where the arm is stretched out ---------------------------------------------------

#: the forearm in line with the upper arm (q3 = −φ) and the gripper too: the position
#: Jacobian loses a rank, J Jᵀ is singular, and only λ² I makes the step finite
STRETCHED = [0.0, 0.0, -PHI, 0.0, 0.0]
_beyond = (fk(np.array(STRETCHED))[:3, 3] * 1.2).round(5).tolist()


def _finite_step(q, position, damping):
    reference = close(public._dls(np.asarray(q), position, damping), atol=1e-9, mistakes=[
        (public._dls(np.asarray(q), position, damping, square=False),
         "that damps with λ instead of λ²"),
    ])

    def verify(value):
        try:
            step = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            return reference(value)
        if step.shape == (5,) and not np.isfinite(step).all():
            return ("the step is not finite: at a singular pose J Jᵀ cannot be inverted, and "
                    "the damping λ² I is what keeps (J Jᵀ + λ² I) invertible")
        if step.shape == (5,) and np.abs(step).max() > 100:
            return (f"the step is {np.abs(step).max():.3g} rad: the damping did not act (is λ² "
                    f"added to J Jᵀ?)")
        return reference(value)

    return verify


SINGULAR = [
    Check(f"dls_step at the stretched-out arm (singular), damping {lam}", "dls_step",
          args=(STRETCHED, _beyond, lam), verify=_finite_step(STRETCHED, _beyond, lam),
          visibility="hidden", hint=public._STEP_HINT)
    for lam in (0.05, 0.01)
]
# the pose is singular (a suite that claimed it and was wrong would test nothing)
assert np.linalg.svd(jacobian(np.array(STRETCHED))[:3], compute_uv=False)[-1] < 1e-12


# --- ik_dls where the unclipped iteration leaves the limits ---------------------------------

#: (target, q0): found by a seeded search (tests/test_grading_suites.py checks the property):
#: 100 unclipped steps end outside a joint limit, 100 clipped ones reach the target
LEAVING = [([-0.06955, -0.31121, 0.27534], [-1.5237, 0.8076, -1.7284, 1.4439, 0.8347]),
           ([0.18912, -0.03888, 0.16788], [-0.429, 0.3992, -0.5779, 2.0937, -2.969]),
           ([0.09605, -0.09874, 0.51699], [2.5016, -0.367, -1.7802, 1.1757, -1.2054])]

LIMITS = [
    hidden(public._dls_check(p, q0, ""), name=f"ik_dls stays inside the joint limits where "
                                              f"the unclipped steps leave them ({k} of 3)",
           timeout_s=10)
    for k, (p, q0) in enumerate(LEAVING, 1)
]

CHECKS = [*TWO_LINK, *RX150_IK, *NUMERIC, *SINGULAR, *LIMITS]

#: the cell that times every IK method on 100 targets (about 2.4 s) only prints the table: the
#: grader leaves it out (its hidden checks call the same functions; a cell that defines or feeds
#: a function always runs)
DEMO_CELLS = [r"\(\"your ik_dls, warm start\", ik_dls"]
