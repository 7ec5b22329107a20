"""Properties of dualarm_sim.plant.LoadSpec: every rigid load accepted, anything else refused.

(dualarm_sim's load is checked here, beside the estimator's consistency test that it must
agree with: a load the plant accepts is one the estimator calls physically consistent.)
"""

from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
import numpy as np
from numpy.testing import assert_allclose
import pinocchio as pin
import pytest

from dualarm_control.estimation.consistency import is_physically_consistent
from dualarm_control.estimation.regressor import parameter_vector
from dualarm_sim.plant import LoadSpec

PROPERTY = settings(max_examples=60, deadline=None, derandomize=True, database=None)


def _exp3(rotation_vector):
    return pin.exp3(rotation_vector)      # a Python function: Hypothesis can describe it


ROTATIONS = arrays(np.float64, (3,), elements=st.floats(-np.pi, np.pi)).map(_exp3)


def _inertia(moments, rotation) -> tuple[tuple[float, ...], ...]:
    matrix = rotation @ np.diag(moments) @ rotation.T
    return tuple(map(tuple, 0.5 * (matrix + matrix.T)))


@PROPERTY
@given(mass=st.floats(1e-3, 1e3), second=arrays(np.float64, (3,),
                                                elements=st.floats(1e-3, 10.0)),
       rotation=ROTATIONS)
def test_a_rigid_load_is_accepted_and_is_what_the_estimator_calls_consistent(mass, second,
                                                                             rotation):
    # principal moments from second moments s_i > 0: J_i = s_j + s_k
    inertia = _inertia(second.sum() - second, rotation)
    load = LoadSpec(mass, inertia)
    body = load.pinocchio_inertia()
    assert body.mass == mass
    assert_allclose(body.inertia, np.asarray(inertia), rtol=1e-12, atol=1e-12)
    assert is_physically_consistent(parameter_vector(mass, np.zeros(3), np.asarray(inertia)))


@PROPERTY
@given(mass=st.floats(max_value=0.0) | st.sampled_from([np.nan, np.inf, -np.inf]))
def test_a_mass_that_is_not_positive_and_finite_is_refused(mass):
    with pytest.raises(ValueError, match='mass'):
        LoadSpec(mass)


@PROPERTY
@given(moments=arrays(np.float64, (3,), elements=st.floats(-10.0, 10.0)),
       rotation=ROTATIONS)
def test_principal_moments_that_no_rigid_body_has_are_refused(moments, rotation):
    # not positive definite, or one moment beyond the sum of the two others, by 1 % at least
    worst = max(-moments.min(), float(np.max(2 * moments - moments.sum())))
    assume(worst > 1e-2 * max(np.abs(moments).max(), 1e-3))
    with pytest.raises(ValueError, match='positive definite and obey the triangle'):
        LoadSpec(1.0, _inertia(moments, rotation))


@PROPERTY
@given(matrix=arrays(np.float64, (3, 3), elements=st.floats(-1.0, 1.0)))
def test_an_inertia_that_is_not_symmetric_is_refused(matrix):
    assume(not np.allclose(matrix, matrix.T))
    with pytest.raises(ValueError, match='symmetric 3x3'):
        LoadSpec(1.0, tuple(map(tuple, matrix)))


@PROPERTY
@given(shape=st.sampled_from([(2, 2), (3,), (4, 4), (3, 4), (9,)]))
def test_an_inertia_of_another_shape_is_refused(shape):
    with pytest.raises(ValueError, match='symmetric 3x3'):
        LoadSpec(1.0, np.ones(shape).tolist())
