"""Properties of dualarm_control.distribution (Eqs. 33-34, 53-54) over random problems.

Random grasps, Jacobians, biases and limits: the split always sums to F0 through W, the
internal wrenches cancel on the load, the torques and margins reported are those of the
split, a feasible split meets every limit and no feasible split costs less; and every
invalid argument is refused with a ValueError that names it.
"""

import re

from hypothesis import assume, event, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
import numpy as np
from numpy.testing import assert_allclose
import pytest

from dualarm_control.distribution.load_sharing import KnownLoad
from dualarm_control.distribution.optimal_distribution import distribute
from dualarm_control.distribution.spatial import (
    grasp_matrix,
    internal_wrench_basis,
    object_wrench,
)

PROPERTY = settings(max_examples=60, deadline=None, derandomize=True, database=None)
SOLVERS = {'closed_form', 'quadprog', 'quadprog_slack'}


def floats(bound: float):
    return st.floats(-bound, bound, allow_nan=False, allow_subnormal=False)


def vectors(n: int, bound: float):
    return arrays(np.float64, (n,), elements=floats(bound))


# [m/rad, 1]: zero or at least 1e-3 (an arm whose Jacobian is 1e-87 moves nothing: its
# weighted least-squares problem is then scaled to meaningless internal wrenches)
JACOBIAN_ENTRIES = st.floats(-1.0, 1.0).map(lambda x: 0.0 if abs(x) < 1e-3 else x)


@st.composite
def problems(draw):
    """A distribution problem: F0, W from two grasps, and each arm's J, B and limits."""
    joints = [draw(st.integers(6, 7)), draw(st.integers(6, 7))]
    return {
        'f0': draw(vectors(6, 200.0)),
        'w': grasp_matrix(draw(vectors(3, 1.0)), draw(vectors(3, 1.0))),
        'jacobians': [draw(arrays(np.float64, (6, n), elements=JACOBIAN_ENTRIES))
                      for n in joints],
        'biases': [draw(vectors(n, 50.0)) for n in joints],
        'torque_limits': [draw(arrays(np.float64, (n,), elements=st.floats(1.0, 300.0)))
                          for n in joints],
    }


@st.composite
def binding_problems(draw):
    """A problem whose limits bind: each near the torque of the limit-free optimum."""
    problem = draw(problems())
    free = distribute(**{**problem, 'torque_limits': [np.full(j.shape[1], 1e6)
                                                      for j in problem['jacobians']]})
    problem['torque_limits'] = [
        np.abs(torque) * draw(arrays(np.float64, torque.shape, elements=st.floats(0.7, 1.5)))
        + 1.0 for torque in free.torques]
    return problem


def _well_posed(problem) -> bool:
    """Return whether every internal wrench changes some joint torque (no ridge needed).

    When some internal wrench changes no torque (both arms singular along it), the QP is
    solved with a ridge: see test_a_singular_pair_that_cannot_meet_its_limits_is_reported.
    """
    basis = internal_wrench_basis(problem['w'])
    moves = np.vstack([(problem['jacobians'][i].T @ basis[6 * i:6 * i + 6])
                       / problem['torque_limits'][i][:, None] for i in (0, 1)])
    return bool(np.linalg.cond(moves) < 1e6)


def _scale(problem) -> float:
    """The size of the torques [N m], for the tolerances."""
    return 1.0 + max(np.abs(problem['f0']).max() * 7, *(np.abs(b).max()
                                                         for b in problem['biases']))


@PROPERTY
@given(r1=vectors(3, 1.0), r2=vectors(3, 1.0), wrenches=vectors(12, 200.0))
def test_grasp_matrix_sums_the_forces_and_their_moments_about_the_centre_of_mass(r1, r2,
                                                                                wrenches):
    f1, n1, f2, n2 = wrenches.reshape(4, 3)
    total = np.concatenate([f1 + f2, n1 + n2 + np.cross(r1, f1) + np.cross(r2, f2)])
    assert_allclose(grasp_matrix(r1, r2) @ wrenches, total, rtol=0, atol=1e-10 * 200)


@PROPERTY
@given(r1=vectors(3, 1.0), r2=vectors(3, 1.0), z=vectors(6, 200.0))
def test_internal_wrenches_cancel_on_the_load(r1, r2, z):
    w = grasp_matrix(r1, r2)
    basis = internal_wrench_basis(w)
    assert basis.shape == (12, 6)
    assert_allclose(w @ basis, np.zeros((6, 6)), rtol=0, atol=1e-12)
    f1, n1, f2, n2 = (basis @ z).reshape(4, 3)
    assert_allclose(f1 + f2, np.zeros(3), rtol=0, atol=1e-10)
    assert_allclose(n1 + n2 + np.cross(r1, f1) + np.cross(r2, f2), np.zeros(3), rtol=0,
                    atol=1e-10 * 200 * 4)
    assert_allclose(f1, z[:3])                    # arm 1 exerts z at its grasp point


@PROPERTY
@given(problem=problems(), solver=st.sampled_from(['auto', 'quadprog']))
def test_the_split_sums_to_f0_and_reports_its_own_torques_and_margins(problem, solver):
    assume(_well_posed(problem))
    result = distribute(**problem, solver=solver)
    event(result.solver)
    scale = _scale(problem)
    wrenches = result.wrenches.reshape(12)
    assert_allclose(problem['w'] @ wrenches, problem['f0'], rtol=0, atol=1e-9 * scale)
    assert result.solver in SOLVERS
    assert result.solver != 'closed_form' or solver == 'auto'
    for i in (0, 1):
        torque = problem['biases'][i] + problem['jacobians'][i].T @ result.wrenches[i]
        assert_allclose(result.torques[i], torque, rtol=0, atol=1e-12 * scale)
        assert_allclose(result.margins[i], problem['torque_limits'][i] - np.abs(torque),
                        rtol=0, atol=1e-12 * scale)
        assert result.violations[i] == max(0.0, -float(result.margins[i].min()))
    assert result.min_margin == min(float(m.min()) for m in result.margins)
    if result.solver == 'closed_form':
        assert result.min_margin > 0 and result.feasible and not result.active_bounds
    if result.feasible:             # every limit met, up to the QP's rounding
        assert result.min_margin >= -1e-9 * scale
    else:
        assert result.solver == 'quadprog_slack' and result.min_margin < 0
    expected_cost = sum(np.sum((result.torques[i] / problem['torque_limits'][i]) ** 2)
                        for i in (0, 1))
    assert result.cost == pytest.approx(expected_cost, rel=1e-12)


@settings(PROPERTY, max_examples=50)
@given(problem=problems() | binding_problems(), push=vectors(6, 1.0),
       size=st.floats(1e-3, 100.0))
def test_no_split_that_meets_every_limit_costs_less(problem, push, size):
    assume(_well_posed(problem))
    result = distribute(**problem)
    event(result.solver)
    scale = _scale(problem)
    z = result.internal_wrench
    step = 1e-3 * (1 + np.abs(z).max())
    # the minimum-norm split, a random other, and the optimum moved along each axis of z
    candidates = [np.zeros(6), z + size * push, *(z + step * e for e in np.eye(6)),
                  *(z - step * e for e in np.eye(6))]
    for z in candidates:
        other = distribute(**problem, internal_wrench=z)
        assert other.solver == 'fixed'
        assert_allclose(problem['w'] @ other.wrenches.reshape(12), problem['f0'], rtol=0,
                        atol=1e-9 * scale)
        if other.feasible:
            # quadprog did not wrongly give up, and found the cheapest of the feasible
            assert result.feasible
            assert result.cost <= other.cost * (1 + 1e-9) + 1e-12


@st.composite
def singular_problems(draw):
    """A problem whose arms are singular together: rank-1 Jacobians, torques of 1 N m."""
    problem = draw(problems())
    for i in (0, 1):
        n = problem['jacobians'][i].shape[1]
        problem['jacobians'][i] = np.outer(draw(vectors(6, 1.0)), draw(vectors(n, 1.0)))
        problem['torque_limits'][i] = np.ones(n)
    return problem


# What the property found, shrunk: arm 1's Jacobian zero, arm 2's of rank one
SINGULAR_INFEASIBLE = {
    'f0': np.zeros(6), 'w': grasp_matrix(np.zeros(3), np.ones(3)),
    'jacobians': [np.zeros((6, 6)), np.full((6, 6), 0.5)],
    'biases': [np.zeros(6), np.array([3.0, 0.0, 0.0, 0.0, 0.0, 0.0])],
    'torque_limits': [np.ones(6), np.ones(6)]}

# Found after new constants in the package changed what the property drew: Jacobians of
# 1e-160 (a Hessian of 1e-320, subnormal): internal wrenches of 1e126 N, or quadprog's
# "G is not positive definite"
TINY_JACOBIAN = {
    'f0': np.zeros(6), 'w': grasp_matrix(np.zeros(3), np.ones(3)),
    'jacobians': [np.full((6, 6), 5.9681368e-160), np.zeros((6, 6))],
    'biases': [np.ones(6), np.zeros(6)], 'torque_limits': [np.ones(6), np.ones(6)]}


@settings(PROPERTY, max_examples=30)
@example(problem=SINGULAR_INFEASIBLE)
@example(problem=TINY_JACOBIAN)
@example(problem={**TINY_JACOBIAN, 'biases': [np.zeros(6), np.ones(6)]})
@given(problem=singular_problems())
def test_a_singular_pair_that_cannot_meet_its_limits_is_reported_infeasible(problem):
    result = distribute(**problem)
    scale = _scale(problem)
    assert_allclose(problem['w'] @ result.wrenches.reshape(12), problem['f0'], rtol=0,
                    atol=1e-9 * scale)
    if result.feasible:
        assert result.min_margin >= -1e-9 * scale, (result.solver, result.min_margin)


@PROPERTY
@given(mass=st.floats(0.01, 100.0), inertia=arrays(np.float64, (3, 3), elements=floats(1.0)),
       a=vectors(3, 20.0), w=vectors(3, 10.0), dw=vectors(3, 50.0), g=vectors(3, 10.0))
def test_object_wrench_is_newton_euler_about_the_centre_of_mass(mass, inertia, a, w, dw, g):
    inertia = inertia @ inertia.T
    expected = np.concatenate([mass * (a - g), inertia @ dw + np.cross(w, inertia @ w)])
    assert_allclose(object_wrench(mass, inertia, a, w, dw, g), expected, rtol=0,
                    atol=1e-12 * (mass * 30 + 9 * (50 + 100)))


BAD_NUMBERS = st.sampled_from([float('nan'), float('inf'), -float('inf')])


@st.composite
def spoilt_problems(draw):
    """A valid problem with one argument spoilt; return it and the argument's name."""
    problem = draw(problems())
    problem['weights'] = [1.0 / v for v in problem['torque_limits']]
    problem['internal_wrench'] = draw(vectors(6, 10.0))
    name = draw(st.sampled_from(['f0', 'w', 'jacobians', 'biases', 'torque_limits',
                                 'weights', 'internal_wrench']))
    how = draw(st.sampled_from(['not finite', 'shape'] + (
        ['not positive'] if name in ('torque_limits', 'weights') else [])))
    if name in ('f0', 'w', 'internal_wrench'):
        arm, value = None, np.array(problem[name], dtype=float)
    else:
        arm = draw(st.integers(0, 1))
        value = np.array(problem[name][arm], dtype=float)
    if how == 'not finite':
        value.flat[draw(st.integers(0, value.size - 1))] = draw(BAD_NUMBERS)
    elif how == 'not positive':
        value[draw(st.integers(0, value.size - 1))] = draw(st.floats(max_value=0.0))
    elif name == 'jacobians':
        value = value[:draw(st.integers(0, 5))]            # fewer than six rows
    else:
        value = np.append(value, 1.0) if draw(st.booleans()) else value[:-1]
    if arm is None:
        problem[name] = value
        return problem, name
    problem[name][arm] = value
    return problem, f'{name}[{arm}]'


@PROPERTY
@given(spoilt=spoilt_problems())
def test_an_invalid_argument_is_refused_with_value_error_naming_it(spoilt):
    problem, name = spoilt
    with pytest.raises(ValueError, match=re.escape(name)):
        distribute(**problem)


@PROPERTY
@given(mass=st.floats(max_value=0.0) | BAD_NUMBERS, com=vectors(3, 1.0))
def test_object_wrench_and_known_load_refuse_a_mass_that_is_not_positive(mass, com):
    with pytest.raises(ValueError, match='mass'):
        object_wrench(mass, np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match='mass'):
        KnownLoad(mass, com, np.eye(3))


@PROPERTY
@given(inertia=arrays(np.float64, (3, 3), elements=floats(1.0)))
def test_known_load_takes_a_symmetric_inertia_only(inertia):
    symmetric = np.allclose(inertia, inertia.T, atol=1e-9)
    if symmetric:
        KnownLoad(1.0, np.zeros(3), inertia)
    else:
        with pytest.raises(ValueError, match='symmetric'):
            KnownLoad(1.0, np.zeros(3), inertia)
