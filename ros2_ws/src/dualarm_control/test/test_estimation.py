"""The parameter layout of Eq. 19 and the parallel-axis theorem of Eq. 16."""

import numpy as np
from numpy.testing import assert_allclose
import pinocchio as pin
import pytest

from dualarm_control.estimation import (
    inertia_about_origin,
    parameter_vector,
    split_parameter_vector,
)


def test_parallel_axis_matches_a_point_mass_by_hand():
    # a point mass of 2 kg at (0, 0, 3): about the origin Ixx = Iyy = 2 * 9, Izz = 0
    inertia = inertia_about_origin(2.0, np.array([0.0, 0.0, 3.0]), np.zeros((3, 3)))
    assert_allclose(inertia, np.diag([18.0, 18.0, 0.0]))


def test_parameter_vector_matches_pinocchio_and_splits_back():
    for _ in range(10):
        body = pin.Inertia.Random()
        mass, com, inertia_com = body.mass, body.lever.copy(), body.inertia.copy()
        parameters = parameter_vector(mass, com, inertia_com)
        # pinocchio's order: m, m c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz about the origin
        pinocchio = body.toDynamicParameters()
        assert_allclose(parameters[:4], pinocchio[:4], atol=1e-12)
        assert_allclose(parameters[4:], pinocchio[[4, 5, 7, 6, 8, 9]], atol=1e-12)
        back = split_parameter_vector(parameters)
        assert back[0] == pytest.approx(mass)
        assert_allclose(back[1], com, atol=1e-12)
        assert_allclose(back[2], inertia_com, atol=1e-12)


def test_split_refuses_a_massless_vector():
    with pytest.raises(ValueError, match='mass'):
        split_parameter_vector(np.zeros(10))
