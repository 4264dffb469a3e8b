"""rx150lab.dh: sympy link matrices, symbolic FK of any table, lambdify, against fk and by hand."""

import math
import time

import numpy as np
import pytest
import sympy
from numpy.testing import assert_allclose

from rx150lab import dh
from rx150lab.kinematics import fk
from rx150lab.model import RX150

Q = np.random.default_rng(7).uniform(RX150.lower, RX150.upper, size=(200, 5))


def test_dh_matrix_is_rz_tz_tx_rx():
    th, d, a, al = sympy.symbols("theta d a alpha")
    Rz = sympy.Matrix([[sympy.cos(th), -sympy.sin(th), 0, 0], [sympy.sin(th), sympy.cos(th), 0, 0],
                       [0, 0, 1, 0], [0, 0, 0, 1]])
    Rx = sympy.Matrix([[1, 0, 0, 0], [0, sympy.cos(al), -sympy.sin(al), 0],
                       [0, sympy.sin(al), sympy.cos(al), 0], [0, 0, 0, 1]])
    Tz, Tx = sympy.eye(4), sympy.eye(4)
    Tz[2, 3], Tx[0, 3] = d, a
    assert sympy.simplify(dh.dh_matrix(th, d, a, al) - Rz * Tz * Tx * Rx) == sympy.zeros(4)
    assert sympy.simplify(dh.mdh_matrix(th, d, a, al) - Rx * Tx * Rz * Tz) == sympy.zeros(4)


def test_multiples_of_pi_become_exact():
    A = dh.dh_matrix(0, 0.1, 0, -math.pi / 2)
    assert A[1, 1] == 0 and A[2, 1] == -1 and A[1, 2] == 1


def test_planar_two_link_arm_with_symbols():
    l1, l2 = sympy.symbols("l1 l2", positive=True)
    q1, q2 = dh.joint_symbols(2)
    T = dh.fk_symbolic([(0, 0, l1, 0), (0, 0, l2, 0)])
    assert sympy.simplify(T[0, 3] - (l1 * sympy.cos(q1) + l2 * sympy.cos(q1 + q2))) == 0
    assert sympy.simplify(T[1, 3] - (l1 * sympy.sin(q1) + l2 * sympy.sin(q1 + q2))) == 0
    assert T[0, 0] == sympy.cos(q1 + q2)


def test_theta_written_with_the_joint_symbol_is_used_as_written():
    q1, q2 = dh.joint_symbols(2)
    a = dh.fk_symbolic([(q1, 0, 1, 0), (q2 - sympy.pi / 2, 0, 1, 0)])
    b = dh.fk_symbolic([(0, 0, 1, 0), (-sympy.pi / 2, 0, 1, 0)])
    assert sympy.simplify(a - b) == sympy.zeros(4)


@pytest.mark.parametrize("modified", [False, True])
def test_symbolic_rx150_fk_is_readable_and_equals_fk(modified):
    table = RX150.mdh_table if modified else RX150.dh_table
    t0 = time.process_time()
    T = dh.fk_symbolic(table, RX150.tool, modified=modified)
    # CPU time, not wall time: the lab cell must stay interactive (it took 8 s with a global
    # trigsimp; the targeted folding takes about 0.2 s)
    assert time.process_time() - t0 < 2.0
    q1, q2, q3, q4, q5 = dh.joint_symbols(5)
    # the simplified result shows the pitch sum, as a student would write it
    assert T[2, 0] == -sympy.sin(q2 + q3 + q4)
    assert T[0, 0] == sympy.cos(q1) * sympy.cos(q2 + q3 + q4)
    assert T[2, 1] == sympy.sin(q5) * sympy.cos(q2 + q3 + q4)
    assert T[3, :] == sympy.Matrix([[0, 0, 0, 1]])
    # no product of a single joint's sine and cosine is left for the student to fold by hand
    assert all(not e.has(sympy.cos(q2) * sympy.cos(q3)) for e in T)
    f = sympy.lambdify(dh.joint_symbols(5), T, "numpy")
    for q in Q:
        assert_allclose(np.array(f(*q), dtype=float), fk(q), atol=1e-12)
    # and its LaTeX renders
    assert r"\cos{\left(q_{2} + q_{3} + q_{4} \right)}" in dh.to_latex(T, "T")


@pytest.mark.parametrize("table", [
    [(0, 0, 0, sympy.pi / 2), (0, 0, 0, -sympy.pi / 2)],            # twists that cancel
    [(0, 0.1, 0, sympy.pi / 2), (0, 0, 0.2, 0), (0.3, 0, 0.1, -sympy.pi / 2)],
    [(0.3, 0, 1, 0), (-0.3, 0, 1, 0.2)],                            # offsets that cancel
])
def test_folded_fk_matches_the_general_trigsimp(table):
    # the targeted folding must give what a global trigsimp of the raw product gives
    q = dh.joint_symbols(len(table))
    raw = dh.fk_symbolic(table, simplify=False)
    ref = raw.applyfunc(lambda e: sympy.trigsimp(sympy.expand_trig(e)))
    T = dh.fk_symbolic(table)
    f, g = sympy.lambdify(q, T, "numpy"), sympy.lambdify(q, ref, "numpy")
    for v in np.random.default_rng(3).uniform(-3, 3, size=(50, len(q))):
        assert_allclose(np.array(f(*v), dtype=float), np.array(g(*v), dtype=float), atol=1e-12)
    assert sum(sympy.count_ops(e) for e in T) <= sum(sympy.count_ops(e) for e in ref)


@pytest.mark.parametrize("modified", [False, True])
def test_lambdified_fk_equals_fk_single_and_batched(modified):
    table = RX150.mdh_table if modified else RX150.dh_table
    f = dh.lambdify_fk(table, RX150.tool, modified=modified)
    assert_allclose(f(Q), fk(Q), atol=1e-12)
    assert_allclose(f(Q[3]), fk(Q[3]), atol=1e-12)
    assert f(Q).shape == (200, 4, 4)


def test_lambdify_needs_numbers_for_link_symbols():
    l1, l2 = sympy.symbols("l1 l2")
    table = [(0, 0, l1, 0), (0, 0, l2, 0)]
    with pytest.raises(ValueError, match="l1, l2"):
        dh.lambdify_fk(table)
    f = dh.lambdify_fk(table, params={"l1": 0.3, l2: 0.2})
    T = f(np.array([[0.0, 0.0], [math.pi / 2, -math.pi / 2]]))
    assert_allclose(T[:, :3, 3], [[0.5, 0, 0], [0.2, 0.3, 0]], atol=1e-15)


def test_lambdify_rejects_wrong_joint_count():
    f = dh.lambdify_fk(RX150.dh_table, RX150.tool)
    with pytest.raises(ValueError, match=r"shape \(5,\)"):
        f(np.zeros(4))


def test_bad_rows_and_tools_are_explained():
    with pytest.raises(ValueError, match="row 1 has 3 entries"):
        dh.fk_symbolic([(0, 0, 1)])
    with pytest.raises(ValueError, match="4x4"):
        dh.fk_symbolic([(0, 0, 1, 0)], tool=np.eye(3))


def test_show_returns_latex_outside_a_notebook_or_math_inside():
    out = dh.show(sympy.Symbol("q1"), "x")
    assert "q_{1}" in (out if isinstance(out, str) else out.data)
