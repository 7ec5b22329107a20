"""The distribution's lean linear algebra and its report computed on demand."""

import numpy as np
from numpy.testing import assert_allclose
import pytest

from dualarm_control import lean_linalg as linalg
from dualarm_control.distribution.optimal_distribution import distribute
from dualarm_control.distribution.spatial import grasp_matrix


def test_lean_solve_and_lstsq_are_numpys_to_the_bit():
    rng = np.random.default_rng(5)
    for _ in range(200):
        a = rng.normal(size=(6, 6))
        b, c = rng.normal(size=6), rng.normal(size=(6, 4))
        assert linalg.solve(a, b).tobytes() == np.linalg.solve(a, b).tobytes()
        assert linalg.solve(a, c).tobytes() == np.linalg.solve(a, c).tobytes()
        a[:, 5] = a[:, 4]                                   # rank deficient: least squares
        assert (linalg.lstsq(a, b).tobytes()
                == np.linalg.lstsq(a, b, rcond=None)[0].tobytes())
    with pytest.raises(np.linalg.LinAlgError):
        linalg.solve(np.zeros((6, 6)), np.ones(6))


@pytest.mark.parametrize('limit', [1e3, 45.0, 30.0])       # closed form, QP, slack
def test_the_report_is_what_the_wrenches_cost(limit):
    solver = {1e3: 'closed_form', 45.0: 'quadprog', 30.0: 'quadprog_slack'}[limit]
    rng = np.random.default_rng(11)
    jacobians = [rng.normal(scale=0.5, size=(6, 6)) for _ in range(2)]
    biases = [rng.normal(scale=5.0, size=6) for _ in range(2)]
    limits = [np.full(6, limit), np.full(6, limit)]
    w = grasp_matrix(rng.normal(scale=0.3, size=3), rng.normal(scale=0.3, size=3))
    result = distribute(rng.normal(scale=40.0, size=6), w, jacobians, biases, limits)
    assert result.solver == solver
    torques = [biases[i] + jacobians[i].T @ result.wrenches[i] for i in (0, 1)]
    margins = [limits[i] - np.abs(torques[i]) for i in (0, 1)]
    assert_allclose(np.concatenate(result.torques), np.concatenate(torques), atol=1e-12)
    assert_allclose(np.concatenate(result.margins), np.concatenate(margins), atol=1e-12)
    assert result.min_margin == min(m.min() for m in result.margins)
    assert_allclose(result.violations, [max(0.0, -m.min()) for m in result.margins])
    assert_allclose(result.cost, sum(np.sum((torques[i] / limit) ** 2) for i in (0, 1)))
    assert result.torques is result.torques                   # computed once, kept
    assert result.feasible == (result.solver != 'quadprog_slack' or result.min_margin >= 0)
    assert {b.arm for b in result.active_bounds} <= {0, 1}
