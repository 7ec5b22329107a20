"""The Section 4 computation as written (paper_section4.py)."""

import numpy as np
from numpy.testing import assert_allclose
import pytest

from dualarm_control.paper_section4 import S1, S2, compute, distribution_matrix, summary


def test_eq_54_55_distribution_matrix():
    w = distribution_matrix()
    assert w.shape == (6, 12)
    assert_allclose(w[:3, :3], np.eye(3))
    assert_allclose(w[3:, :3], S1)
    assert_allclose(w[3:, 6:9], S2)
    # S_i = [r_i x]: Eq. 55 is r1 = (0, -1, 0), r2 = (0, 4, 0)
    assert_allclose(S1 @ np.array([1.0, 2.0, 3.0]), np.cross([0, -1, 0], [1.0, 2.0, 3.0]))
    assert_allclose(S2 @ np.array([1.0, 2.0, 3.0]), np.cross([0, 4, 0], [1.0, 2.0, 3.0]))


@pytest.fixture(scope='module')
def printed():
    return compute(duration=3.9)


def test_the_split_reproduces_f0(printed):
    w = distribution_matrix()
    f0 = w @ np.hstack([printed.f1, printed.f2]).T
    assert_allclose(f0.T, 8.0 * printed.xdd, atol=1e-9)                    # Eqs. 52-53


def test_as_printed_joint_6_stays_far_below_3_nm(printed):
    """The paper's Fig. 10 d shows joint 6 above 3 N m; its stated inputs do not give it."""
    figures = summary(printed)
    assert figures['joint6_torque_max_before_Nm'] == pytest.approx(0.2565, abs=1e-3)
    assert figures['compensation_active_s'] == 0.0
    assert figures['torque_over_limit_max_before'] < 1.0


def test_with_a_scaled_limit_eq_46_does_not_relieve_joint_6():
    scaled = summary(compute(joint6_limit=0.154, duration=3.9))
    assert scaled['compensation_active_s'] > 1.0
    assert scaled['joint6_torque_max_after_Nm'] >= scaled['joint6_torque_max_before_Nm']
