"""rx150lab.dynamics against independent implementations and against physics.

- pinocchio (RNEA, CRBA, generalized gravity, ABA, Coriolis matrix) on a model built from the
  URDF's own text (tests/_rx150_urdf.py, typed from rx150.urdf.xacro, not from rx150lab), with
  the gripper servo and the prismatic fingers locked: pinocchio does its own lumping;
- Modern Robotics' InverseDynamics / MassMatrix / GravityForces / ForwardDynamics with Mlist and
  Glist at the bodies' centres of mass (from ``rigid_bodies``: this checks the Newton-Euler
  algorithm, pinocchio checks the lumping too), the payload as its Ftip;
- a sympy Lagrangian of the pitch chain (shoulder, elbow, wrist_angle; waist and wrist_rotate
  held at 0);
- physics: M symmetric positive definite, energy conserved in free motion, Ṁ − 2C skew, the
  payload's torque exactly −m Jᵀ g with the kinematics' own Jacobian.
"""

from __future__ import annotations

import dataclasses
import math

import modern_robotics as mr
import numpy as np
import pytest
import sympy as sp
from _rx150_urdf import rx150_urdf
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from rx150lab import dynamics as dyn
from rx150lab.inertia import RX150_INERTIALS, LinkInertial
from rx150lab.kinematics import fk, jacobian, link_frames
from rx150lab.model import RX150

pin = pytest.importorskip("pinocchio")

N = RX150.n_joints
FINGER = 0.026          # the default: mid-range of 0.015..0.037 m
G = np.array([0.0, 0.0, -9.81])

angles = arrays(float, N, elements=st.floats(-1.0, 1.0)).map(
    lambda u: RX150.lower + (u + 1) / 2 * (RX150.upper - RX150.lower))
speeds = arrays(float, N, elements=st.floats(-3.0, 3.0))
accels = arrays(float, N, elements=st.floats(-20.0, 20.0))
payloads = st.sampled_from([0.0, 0.02, 0.05, 0.2])
# Modern Robotics' MatrixExp6 takes a joint angle under 1e-6 rad as exactly 0 (NearZero): at
# 4e-7 rad that moves the links' centres by ~1e-7 m, ~1e-6 N m of gravity torque. Angles that
# close to 0 are put at 0 for the comparisons with it (0 itself is still drawn).
mr_angles = angles.map(lambda q: np.where(np.abs(q) < 1e-5, 0.0, q))


def _pin_model(payload: float = 0.0, finger: float = FINGER, placeholders: bool = False):
    full = pin.buildModelFromXML(rx150_urdf(placeholders))
    q_ref = pin.neutral(full)
    for name, value in (("left_finger", finger), ("right_finger", -finger)):
        q_ref[full.joints[full.getJointId(name)].idx_q] = value
    lock = [full.getJointId(n) for n in ("gripper", "left_finger", "right_finger")]
    model = pin.buildReducedModel(full, lock, q_ref)
    assert tuple(model.names)[1:] == RX150.joint_names
    assert np.allclose(model.gravity.linear, G)     # pinocchio's default: what dyn uses
    if payload:
        fid = model.getFrameId("ee_gripper_link")
        frame = model.frames[fid]
        model.appendBodyToJoint(frame.parentJoint, pin.Inertia(payload, np.zeros(3),
                                                               np.zeros((3, 3))),
                                frame.placement)
    return model, model.createData()


@pytest.fixture(scope="module")
def pinm():
    return {m: _pin_model(m) for m in (0.0, 0.02, 0.05, 0.2)}


# ---------------------------------------------------------------- the recorded inertials

def test_the_inertials_are_the_urdfs_and_the_placeholders_are_marked():
    by = {i.link: i for i in RX150.inertials}
    assert RX150.inertials is RX150_INERTIALS or RX150.inertials == RX150_INERTIALS
    assert {k for k, v in by.items() if v.placeholder} == {"ee_arm_link", "fingers_link",
                                                          "ee_gripper_link"}
    for name in ("ee_arm_link", "fingers_link", "ee_gripper_link"):
        assert by[name].mass == 0.001 and np.allclose(by[name].inertia, 0.001 * np.eye(3))
    # the placeholder is ~30x the real wrist's largest moment: why it must not count
    assert 25 < 0.001 / np.linalg.eigvalsh(by["wrist_link"].inertia).max() < 40
    moving = sum(i.mass for i in RX150.inertials if not i.placeholder and i.link != "base_link")
    assert moving == pytest.approx(1.006086, abs=1e-9)


def test_the_tensor_is_turned_into_the_link_frame_by_the_origins_rpy():
    from rx150lab.kinematics import rpy_to_matrix
    for li in RX150.inertials:
        R = rpy_to_matrix(*li.rpy)
        assert np.allclose(li.inertia, R @ li.tensor @ R.T, atol=1e-15)
    upper = {i.link: i for i in RX150.inertials}["upper_arm_link"]
    # rpy (0, 0, π/2): the URDF's ixx is the link frame's iyy
    assert upper.inertia[1, 1] == pytest.approx(upper.ixx) and upper.inertia[0, 0] == \
        pytest.approx(upper.iyy)


def test_a_bad_inertial_says_what_is_wrong():
    with pytest.raises(ValueError, match="mass"):
        LinkInertial("x", -1.0, (0, 0, 0), (0, 0, 0), 1e-6, 1e-6, 1e-6)
    with pytest.raises(ValueError, match="not positive semi-definite"):
        LinkInertial("x", 0.1, (0, 0, 0), (0, 0, 0), 1e-6, 1e-6, 1e-6, ixy=1e-3)
    with pytest.raises(TypeError, match="inertials"):
        dataclasses.replace(RX150, inertials=("upper_arm_link",))


# ---------------------------------------------------------------- pinocchio

def test_the_documented_l_pose_numbers_match_pinocchio(pinm):
    model, data = pinm[0.0]
    q = np.zeros(N)
    assert np.allclose(pin.computeGeneralizedGravity(model, data, q), dyn.gravity_torques(q),
                       atol=1e-12)
    assert np.allclose(dyn.gravity_torques(q)[1:4], [-0.984, -0.721, -0.188], atol=5e-4)


@settings(max_examples=60, deadline=None)
@given(q=angles, qd=speeds, qdd=accels, m=payloads)
def test_inverse_dynamics_matches_pinocchio_rnea(pinm, q, qd, qdd, m):
    model, data = pinm[m]
    ref = pin.rnea(model, data, q, qd, qdd)
    assert np.allclose(dyn.inverse_dynamics(q, qd, qdd, m), ref, rtol=1e-9, atol=1e-11)


@settings(max_examples=60, deadline=None)
@given(q=angles, m=payloads)
def test_mass_matrix_and_gravity_match_pinocchio(pinm, q, m):
    model, data = pinm[m]
    Mp = pin.crba(model, data, q)
    Mp = np.triu(Mp) + np.triu(Mp, 1).T          # pinocchio fills the upper triangle
    assert np.allclose(dyn.mass_matrix(q, m), Mp, rtol=1e-9, atol=1e-13)
    assert np.allclose(dyn.gravity_torques(q, m), pin.computeGeneralizedGravity(model, data, q),
                       rtol=1e-9, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(q=angles, qd=speeds, tau=arrays(float, N, elements=st.floats(-2.0, 2.0)), m=payloads)
def test_forward_dynamics_matches_pinocchio_aba(pinm, q, qd, tau, m):
    model, data = pinm[m]
    ref = pin.aba(model, data, q, qd, tau)
    assert np.allclose(dyn.forward_dynamics(q, qd, tau, m), ref, rtol=1e-7, atol=1e-7)


@settings(max_examples=40, deadline=None)
@given(q=angles, qd=speeds, m=payloads)
def test_coriolis_matches_pinocchio(pinm, q, qd, m):
    model, data = pinm[m]
    h = pin.nonLinearEffects(model, data, q, qd) - pin.computeGeneralizedGravity(model, data, q)
    assert np.allclose(dyn.coriolis_torques(q, qd, m), h, rtol=1e-9, atol=1e-12)
    Cp = pin.computeCoriolisMatrix(model, data, q, qd)
    C = dyn.coriolis_matrix(q, qd, m)
    assert np.allclose(C @ qd, Cp @ qd, rtol=1e-9, atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(q=angles, qd=speeds, qdd=accels)
def test_the_standard_regressor_is_pinocchios(pinm, q, qd, qdd):
    model, data = pinm[0.0]
    Y = dyn.regressor(q, qd, qdd)
    assert np.allclose(Y, pin.computeJointTorqueRegressor(model, data, q, qd, qdd), atol=1e-10)
    pi = dyn.standard_parameters()
    ref = np.concatenate([model.inertias[j].toDynamicParameters() for j in range(1, N + 1)])
    assert np.allclose(pi, ref, rtol=1e-12, atol=1e-15)
    assert np.allclose(Y @ pi, dyn.inverse_dynamics(q, qd, qdd), atol=1e-11)


def test_the_finger_position_is_honoured():
    q = np.array([0.3, 0.2, -0.4, 0.6, 1.1])
    for finger in (0.015, 0.037):
        model, data = _pin_model(finger=finger)
        Mp = pin.crba(model, data, q)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        assert np.allclose(dyn.mass_matrix(q, finger=finger), Mp, rtol=1e-9, atol=1e-13)
    assert dyn.mass_matrix(q, finger=0.037)[4, 4] > dyn.mass_matrix(q, finger=0.015)[4, 4]


def test_keeping_the_placeholders_is_what_the_urdf_with_them_gives():
    q = np.array([0.0, 0.4, 0.2, -0.3, 0.7])
    model, data = _pin_model(placeholders=True)
    Mp = pin.crba(model, data, q)
    Mp = np.triu(Mp) + np.triu(Mp, 1).T
    b = dyn.rigid_bodies(placeholders=True)
    assert b.mass.sum() == pytest.approx(dyn.rigid_bodies().mass.sum() + 0.003)
    # the three 0.001 kg m² placeholders sit on the wrist-rotate axis: +0.003 kg m² exactly,
    # about 37 times the real value there
    ph_model = dataclasses.replace(RX150, inertials=tuple(
        dataclasses.replace(i, placeholder=False) for i in RX150.inertials))
    M_ph = dyn.mass_matrix(q, model=ph_model)
    assert np.allclose(M_ph, Mp, rtol=1e-9, atol=1e-13)
    assert M_ph[4, 4] - dyn.mass_matrix(q)[4, 4] == pytest.approx(0.003, rel=1e-9)


# ---------------------------------------------------------------- Modern Robotics

@pytest.fixture(scope="module")
def mr_model():
    """Mlist, Glist at the bodies' centres of mass (frames parallel to base_link at q = 0),
    Slist as the space-frame screws."""
    b = dyn.rigid_bodies()
    F = link_frames(np.zeros(N))
    names = RX150.link_names
    body_frames = [F[names.index(u.child)] for u in RX150.urdf_joints if u.type == "revolute"]
    com_frames = []
    for k, T in enumerate(body_frames):
        C = np.eye(4)
        C[:3, 3] = T[:3, 3] + T[:3, :3] @ b.com[k]
        com_frames.append(C)
    ee = F[-1]
    chain = [np.eye(4), *com_frames, ee]
    Mlist = [mr.TransInv(chain[i]) @ chain[i + 1] for i in range(len(chain) - 1)]
    Glist = []
    for k in range(N):
        Gk = np.zeros((6, 6))
        Gk[:3, :3] = b.inertia[k]
        Gk[3:, 3:] = b.mass[k] * np.eye(3)
        Glist.append(Gk)
    return Mlist, Glist, np.array(RX150.Slist)


def _ftip(q, m):
    """The wrench the gripper exerts on a hanging point mass m, in ee_gripper_link: it holds
    the mass up (m g upward), with no moment about the mass."""
    R = fk(q)[:3, :3]
    return np.concatenate([np.zeros(3), R.T @ (-m * G)])


@settings(max_examples=30, deadline=None)
@given(q=mr_angles, qd=speeds, qdd=accels)
def test_matches_modern_robotics(mr_model, q, qd, qdd):
    Mlist, Glist, S = mr_model
    tol = {"rtol": 1e-9, "atol": 1e-9}
    ref = mr.InverseDynamics(q, qd, qdd, G, np.zeros(6), Mlist, Glist, S)
    assert np.allclose(dyn.inverse_dynamics(q, qd, qdd), ref, **tol)
    assert np.allclose(dyn.mass_matrix(q), mr.MassMatrix(q, Mlist, Glist, S), **tol)
    assert np.allclose(dyn.gravity_torques(q), mr.GravityForces(q, G, Mlist, Glist, S), **tol)
    tau = ref - 0.3 * qd
    assert np.allclose(mr.ForwardDynamics(q, qd, tau, G, np.zeros(6), Mlist, Glist, S),
                       dyn.forward_dynamics(q, qd, tau), rtol=1e-7, atol=1e-7)


@settings(max_examples=30, deadline=None)
@given(q=mr_angles, m=st.floats(0.0, 0.5))
def test_a_static_payload_is_modern_robotics_ftip(mr_model, q, m):
    Mlist, Glist, S = mr_model
    ref = mr.InverseDynamics(q, np.zeros(N), np.zeros(N), G, _ftip(q, m), Mlist, Glist, S)
    assert np.allclose(dyn.gravity_torques(q, m), ref, atol=1e-9)


# ---------------------------------------------------------------- sympy Lagrangian

@pytest.fixture(scope="module")
def pitch_chain():
    """Lagrange's equations of the shoulder-elbow-wrist_angle chain (waist = wrist_rotate = 0),
    in the x-z plane of base_link; link geometry from the URDF's joint origins, each body's
    mass, centre of mass and inertia from ``rigid_bodies`` (turning about y, only Iyy counts)."""
    b = dyn.rigid_bodies()
    q2, q3, q4 = sp.symbols("q2 q3 q4")
    d2, d3, d4 = sp.symbols("qd2 qd3 qd4")
    qs, ds = (q2, q3, q4), (d2, d3, d4)

    def Ry(a):
        return sp.Matrix([[sp.cos(a), 0, sp.sin(a)], [0, 1, 0], [-sp.sin(a), 0, sp.cos(a)]])

    # the joint points: shoulder at 0.06566 + 0.03891 up; elbow 0.05, 0, 0.15 on from it; ...
    R2 = Ry(q2)
    R3 = R2 * Ry(q3)
    R4 = R3 * Ry(q4)
    o2 = sp.Matrix([0, 0, sp.Rational(6566, 100000) + sp.Rational(3891, 100000)])
    o3 = o2 + R2 * sp.Matrix([sp.Rational(5, 100), 0, sp.Rational(15, 100)])
    o4 = o3 + R3 * sp.Matrix([sp.Rational(15, 100), 0, 0])
    o5 = o4 + R4 * sp.Matrix([sp.Rational(65, 1000), 0, 0])
    bodies = [(1, o2, R2, d2), (2, o3, R3, d2 + d3), (3, o4, R4, d2 + d3 + d4),
              (4, o5, R4, d2 + d3 + d4)]
    T, V = 0, 0
    for k, o, R, w in bodies:
        c = o + R * sp.Matrix([sp.nsimplify(float(x)) for x in b.com[k]])
        v = c.jacobian(qs) * sp.Matrix(ds)
        Iyy = sp.nsimplify(float(b.inertia[k][1, 1]))   # the world Iyy is fixed under Ry
        T += sp.Rational(1, 2) * sp.nsimplify(float(b.mass[k])) * (v.T * v)[0] \
            + sp.Rational(1, 2) * Iyy * w ** 2
        V += sp.nsimplify(float(b.mass[k])) * sp.Rational(981, 100) * c[2]
    Msym = sp.hessian(T, ds)
    gsym = sp.Matrix([sp.diff(V, x) for x in qs])
    # Coriolis: d/dt ∂T/∂q̇ − ∂T/∂q at q̈ = 0
    dTdqd = sp.Matrix([sp.diff(T, x) for x in ds])
    csym = dTdqd.jacobian(qs) * sp.Matrix(ds) - sp.Matrix([sp.diff(T, x) for x in qs])
    args = (*qs, *ds)
    return (sp.lambdify(args, Msym, "numpy"), sp.lambdify(args, gsym, "numpy"),
            sp.lambdify(args, csym, "numpy"))


@settings(max_examples=30, deadline=None)
@given(q=angles, qd=speeds)
def test_the_pitch_chain_matches_a_sympy_lagrangian(pitch_chain, q, qd):
    f_M, f_g, f_c = pitch_chain
    q = q.copy()
    qd = qd.copy()
    q[[0, 4]] = 0.0
    qd[[0, 4]] = 0.0
    args = (*q[1:4], *qd[1:4])
    assert np.allclose(dyn.mass_matrix(q)[1:4, 1:4], np.array(f_M(*args), dtype=float),
                       atol=1e-12)
    assert np.allclose(dyn.gravity_torques(q)[1:4], np.array(f_g(*args), dtype=float).ravel(),
                       atol=1e-12)
    assert np.allclose(dyn.coriolis_torques(q, qd)[1:4],
                       np.array(f_c(*args), dtype=float).ravel(), atol=1e-11)


# ---------------------------------------------------------------- physics and consistency

@settings(max_examples=50, deadline=None)
@given(q=angles, m=payloads)
def test_the_mass_matrix_is_symmetric_positive_definite(q, m):
    M = dyn.mass_matrix(q, m)
    assert np.array_equal(M, M.T)
    assert np.linalg.eigvalsh(M).min() > 1e-6


@settings(max_examples=40, deadline=None)
@given(q=angles, qd=speeds, qdd=accels, m=payloads)
def test_the_pieces_add_up_to_newton_euler(q, qd, qdd, m):
    tau = dyn.inverse_dynamics(q, qd, qdd, m)
    M = dyn.mass_matrix(q, m)
    C = dyn.coriolis_matrix(q, qd, m)
    assert np.allclose(M @ qdd + C @ qd + dyn.gravity_torques(q, m), tau, atol=1e-11)
    assert np.allclose(C @ qd, dyn.coriolis_torques(q, qd, m), atol=1e-12)
    assert np.allclose(dyn.forward_dynamics(q, qd, tau, m), qdd, rtol=1e-7, atol=1e-6)


@settings(max_examples=20, deadline=None)
@given(q=angles, qd=speeds, m=payloads)
def test_mdot_minus_2c_is_skew_symmetric(q, qd, m):
    h = 1e-6
    Mdot = (dyn.mass_matrix(q + h * qd, m) - dyn.mass_matrix(q - h * qd, m)) / (2 * h)
    S = Mdot - 2 * dyn.coriolis_matrix(q, qd, m)
    assert np.abs(S + S.T).max() < 1e-8


@settings(max_examples=40, deadline=None)
@given(q=angles, m=st.floats(0.0, 1.0))
def test_a_payload_adds_exactly_minus_m_jt_g(q, m):
    Jv = jacobian(q)[:3]                   # the kinematics' own Jacobian at ee_gripper_link
    added = dyn.gravity_torques(q, m) - dyn.gravity_torques(q)
    assert np.allclose(added, -m * Jv.T @ G, atol=1e-12)
    assert np.allclose(dyn.payload_regressor(q), -Jv.T @ G, atol=1e-12)


@settings(max_examples=20, deadline=None)
@given(q=angles, qd=speeds, qdd=accels)
def test_the_payload_regressor_is_linear_in_the_mass(q, qd, qdd):
    Y = dyn.payload_regressor(q, qd, qdd)
    for m in (0.03, 0.4):
        assert np.allclose(dyn.inverse_dynamics(q, qd, qdd, m),
                           dyn.inverse_dynamics(q, qd, qdd) + m * Y, atol=1e-11)


def test_the_payload_mass_is_identified_from_torques():
    rng = np.random.default_rng(3)
    Q = rng.uniform(RX150.lower * 0.6, RX150.upper * 0.6, size=(20, N))
    m_true = 0.083
    tau = np.array([dyn.gravity_torques(q, m_true) for q in Q])
    tau += rng.normal(0, 1e-3, tau.shape)                    # 1 mN m of sensor noise
    y = (tau - [dyn.gravity_torques(q) for q in Q]).ravel()
    Y = np.array([dyn.payload_regressor(q) for q in Q]).ravel()
    m_hat = float(Y @ y / (Y @ Y))
    assert m_hat == pytest.approx(m_true, abs=2e-3)


def test_the_tip_is_the_kinematics_ee_gripper_link():
    rng = np.random.default_rng(5)
    for q in rng.uniform(RX150.lower, RX150.upper, size=(20, N)):
        F = link_frames(q)
        assert np.allclose(F[-1], fk(q), atol=1e-12)
        # a payload's regressor at rest depends only on where the tip is: −Jᵀ g
        assert np.allclose(dyn.payload_regressor(q), -jacobian(q)[:3].T @ G, atol=1e-12)


def _energy(q, qd, bodies):
    F = link_frames(q)
    names = RX150.link_names
    frames = [F[names.index(u.child)] for u in RX150.urdf_joints if u.type == "revolute"]
    V = sum(m * 9.81 * (T[:3, :3] @ c + T[:3, 3])[2]
            for m, c, T in zip(bodies.mass, bodies.com, frames))
    return 0.5 * qd @ dyn.mass_matrix(q) @ qd + V


@pytest.mark.parametrize("q0", [np.zeros(N), np.array([0.4, -0.5, 0.9, -0.3, 1.0]),
                                np.array([-1.0, 0.8, -0.6, 1.2, -0.5])])
def test_free_motion_conserves_energy(q0):
    b = dyn.rigid_bodies()
    q, qd = q0.copy(), np.array([1.0, -0.5, 0.8, 2.0, -3.0])
    zero = np.zeros(N)
    E0 = _energy(q, qd, b)

    def f(x):
        return np.concatenate([x[N:], dyn.forward_dynamics(x[:N], x[N:], zero)])

    x, h = np.concatenate([q, qd]), 2e-4
    for _ in range(1000):                  # 0.2 s of RK4, no torque: the arm swings freely
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert not np.allclose(x[:N], q0, atol=0.05)        # it did move
    E1 = _energy(x[:N], x[N:], b)
    assert abs(E1 - E0) < 1e-8 * max(1.0, abs(E0))


# ---------------------------------------------------------------- arguments

@pytest.mark.parametrize("call, exc, words", [
    (lambda: dyn.gravity_torques([0, 0, 0]), ValueError, "q has shape (3,)"),
    (lambda: dyn.gravity_torques([0, 0, math.nan, 0, 0]), ValueError, "q[2] = nan"),
    (lambda: dyn.gravity_torques(np.zeros(5), -0.1), ValueError, "payload_kg = -0.1"),
    (lambda: dyn.gravity_torques(np.zeros(5), "50g"), TypeError, "payload_kg = '50g'"),
    (lambda: dyn.gravity_torques(np.zeros(5), 500), ValueError, "between 0 and 100"),
    (lambda: dyn.gravity_torques(np.zeros(5), np.zeros(2)), TypeError, "payload_kg"),
    (lambda: dyn.mass_matrix(np.zeros(5), finger=0.1), ValueError, "finger = 0.1"),
    (lambda: dyn.inverse_dynamics(np.zeros(5), np.zeros(5), "fast"), TypeError, "qdd"),
    (lambda: dyn.forward_dynamics(np.zeros(5), np.zeros(5), np.zeros(4)), ValueError,
     "tau has shape (4,)"),
    (lambda: dyn.coriolis_matrix(np.zeros(5), [0, 0, 0, 0, math.inf]), ValueError, "qd[4]"),
    (lambda: dyn.payload_regressor(np.zeros(5), qd=[1, 2]), ValueError, "qd has shape"),
    (lambda: dyn.inverse_dynamics(np.zeros(5), [0, 0, 1e200, 0, 0], np.zeros(5)), ValueError,
     "qd[2] = 1e+200 rad/s: qd must be"),
    (lambda: dyn.gravity_torques(np.array([0, 0, 0, 1e307, 0])), ValueError, "within ±1e+06 rad"),
    (lambda: dyn.regressor(np.zeros(5), np.zeros(5), ["fast"] * 5), TypeError, "qdd = ["),
    (lambda: dyn.mass_matrix(np.zeros(5), model="rx150"), TypeError, "ArmModel"),
    (lambda: dyn.mass_matrix(np.zeros(5), model=dataclasses.replace(RX150, inertials=())),
     ValueError, "no inertials"),
])
def test_bad_arguments_say_what_is_wrong(call, exc, words):
    with pytest.raises(exc) as info:
        call()
    assert words in str(info.value)


def test_lists_and_integer_arrays_are_accepted():
    a = dyn.inverse_dynamics([0, 1, 0, 0, 0], (0, 0, 0, 0, 0), np.zeros(5, dtype=int), 0)
    assert np.allclose(a, dyn.gravity_torques(np.array([0.0, 1, 0, 0, 0])))
