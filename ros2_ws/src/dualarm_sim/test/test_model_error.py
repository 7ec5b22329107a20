"""Model error of the plant's links: bounds, reproducibility, rigid bodies, a chain that closes."""

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pinocchio as pin
import pytest

from dualarm_control.arm_description import load_arm
from dualarm_sim.model_error import (
    COMPLETION_MASS,
    DRAWS_PER_LINK,
    apply_model_error,
    physical_body,
    rigid_body_violation,
)
from dualarm_sim.plant import DualArmPlant, PlantConfig

ARMS = ('puma560', 'ur5', 'panda')


def bodies(model):
    """Return (mass, lever, inertia about the CoM) of every moving link, copies."""
    return [(float(model.inertias[j].mass), np.array(model.inertias[j].lever),
             np.array(model.inertias[j].inertia)) for j in range(1, model.njoints)]


@pytest.mark.parametrize('name', ARMS)
def test_zero_spread_leaves_every_inertia_as_it_is(name):
    arm = load_arm(name, 'leader_')
    before = bodies(arm.model)
    rng = np.random.default_rng(0)
    record = apply_model_error(arm, 0.0, rng)
    for (m0, c0, i0), (m1, c1, i1) in zip(before, bodies(arm.model), strict=True):
        assert m1 == m0
        assert_array_equal(c1, c0)
        assert_array_equal(i1, i0)
    assert all(link.mass == link.inertia == 1.0 and link.com == (1.0, 1.0, 1.0)
               for link in record.links)
    assert rng.uniform() == np.random.default_rng(0).uniform()     # nothing drawn


def test_zero_spread_plant_is_the_plant_without_the_knob():
    """model_error 0 takes no other path: the same inertias and the same steps, bit for bit."""
    plants = [DualArmPlant(PlantConfig()), DualArmPlant(PlantConfig(model_error_seed=9))]
    for plant in plants:
        plant.reset()
    assert plants[1].model_error == {}
    for j in range(plants[0].model.njoints):
        assert plants[0].model.inertias[j] == plants[1].model.inertias[j]
    torques = plants[0].holding_torques()
    for _ in range(20):
        states = [p.step(torques['leader'], torques['follower']) for p in plants]
    assert_array_equal(plants[0].q, plants[1].q)
    assert_array_equal(states[0].arms['follower'].wrench, states[1].arms['follower'].wrench)


@pytest.mark.parametrize('name', ARMS)
def test_a_spread_changes_each_link_within_its_bounds(name):
    spread = 0.3
    arm = load_arm(name, 'leader_')
    urdf = [physical_body(arm.model, j)[0] for j in range(1, arm.model.njoints)]
    record = apply_model_error(arm, spread, np.random.default_rng(4))
    assert len(record.links) == arm.model.njoints - 1
    for j, (link, body) in enumerate(zip(record.links, urdf, strict=True), start=1):
        scaled = arm.model.inertias[j]
        assert link.joint == arm.model.names[j]
        factors = np.array([link.mass, *link.com, link.inertia])
        assert np.all(np.abs(factors - 1.0) <= spread)
        assert np.all(factors != 1.0)
        assert_allclose(scaled.mass, body.mass * link.mass, rtol=1e-15)
        assert_allclose(scaled.lever, np.asarray(body.lever) * link.com, rtol=1e-15)
        assert_allclose(scaled.inertia, np.asarray(body.inertia) * link.inertia, rtol=1e-15)
        assert scaled.mass != body.mass
        assert not np.array_equal(scaled.inertia, body.inertia)


def test_the_puma_link_1_is_made_a_rigid_body_the_dynamics_cannot_tell_apart():
    """Mass 0, inertia diag(0, 0, 0.35): a flat disk of 1 kg, the same arm to rounding."""
    arm = load_arm('puma560', 'leader_')
    model = arm.model
    assert rigid_body_violation(model.inertias[1]) is not None        # the check can fail
    body, completed = physical_body(model, 1)
    assert completed
    assert rigid_body_violation(body) is None
    assert body.mass == COMPLETION_MASS
    assert_allclose(body.inertia, np.diag([0.175, 0.175, 0.35]), rtol=1e-15)
    assert not any(physical_body(model, j)[1] for j in range(2, model.njoints))

    completed_model = model.copy()
    completed_model.inertias[1] = body
    data, completed_data = model.createData(), completed_model.createData()
    rng = np.random.default_rng(2)
    for _ in range(5):
        q, v, a = (rng.uniform(-2.0, 2.0, model.nv) for _ in range(3))
        assert_allclose(pin.crba(completed_model, completed_data, q),
                        pin.crba(model, data, q), rtol=0, atol=1e-12)
        assert_allclose(pin.rnea(completed_model, completed_data, q, v, a),
                        pin.rnea(model, data, q, v, a), rtol=0, atol=1e-12)

    record = apply_model_error(arm, 0.2, np.random.default_rng(1))
    assert record.links[0].completed
    assert_allclose(model.inertias[1].inertia[2, 2], 0.35 * record.links[0].inertia,
                    rtol=1e-15)


@pytest.mark.parametrize('name', ARMS)
@pytest.mark.parametrize('spread', [0.1, 0.5, 0.9])
def test_every_scaled_link_is_a_rigid_body(name, spread):
    for seed in range(10):
        arm = load_arm(name, 'follower_')
        apply_model_error(arm, spread, np.random.default_rng(seed))
        for j in range(1, arm.model.njoints):
            body = arm.model.inertias[j]
            assert rigid_body_violation(body) is None, (name, seed, j)
            moments = np.linalg.eigvalsh(body.inertia)
            assert body.mass > 0
            assert moments[0] >= -1e-12 * moments.sum()
            assert moments[2] <= moments[0] + moments[1] + 1e-12 * moments.sum()


def test_rigid_body_violation_names_what_breaks():
    assert 'mass' in rigid_body_violation(pin.Inertia(0.0, np.zeros(3), np.eye(3)))
    assert 'triangle' in rigid_body_violation(
        pin.Inertia(1.0, np.zeros(3), np.diag([1.0, 1.0, 2.5])))
    indefinite = np.array([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]])   # -1, 1, 3
    assert '< 0' in rigid_body_violation(pin.Inertia(1.0, np.zeros(3), indefinite))
    assert rigid_body_violation(pin.Inertia(1.0, np.ones(3), np.diag([1.0, 1.0, 2.0]))) is None


def test_what_cannot_be_made_a_rigid_body_unseen_is_refused():
    arm = load_arm('puma560')
    with pytest.raises(ValueError, match=r'in \[0, 1\)'):
        apply_model_error(arm, 1.0, np.random.default_rng(0))
    with pytest.raises(ValueError, match=r'in \[0, 1\)'):
        apply_model_error(arm, -0.1, np.random.default_rng(0))
    # a massless link further out moves its joint's axis: any mass there would be seen
    arm.model.inertias[3] = pin.Inertia(0.0, np.zeros(3), np.diag([0.0, 0.0, 0.1]))
    with pytest.raises(ValueError, match='not turning about a fixed axis'):
        apply_model_error(arm, 0.1, np.random.default_rng(0))


def test_the_same_seed_gives_the_same_plant_and_another_seed_another():
    def inertias(plant):
        return [(m.mass, *m.lever, *np.ravel(m.inertia)) for m in plant.model.inertias]

    first = DualArmPlant(PlantConfig(model_error=0.2, model_error_seed=3))
    again = DualArmPlant(PlantConfig(model_error=0.2, model_error_seed=3))
    other = DualArmPlant(PlantConfig(model_error=0.2, model_error_seed=4))
    assert inertias(first) == inertias(again)
    assert first.model_error == again.model_error
    assert inertias(first) != inertias(other)
    # the draw order: leader then follower, joint by joint, from one generator
    rng = np.random.default_rng(3)
    for role in ('leader', 'follower'):
        expected = apply_model_error(load_arm('puma560', role + '_'), 0.2, rng)
        assert first.model_error[role] == expected
    leader_links = len(first.model_error['leader'].links)
    assert rng.uniform() == np.random.default_rng(3).uniform(
        size=DRAWS_PER_LINK * (leader_links + len(first.model_error['follower'].links)) + 1)[-1]
    # the leader's links are the plant's first joints (appendModel re-expresses them)
    leader = first.arms['leader'].model
    for j in range(1, leader.njoints):
        assert first.model.inertias[j].isApprox(leader.inertias[j], 1e-14)


def test_the_chain_still_closes_and_steps_with_a_large_error():
    nominal = DualArmPlant(PlantConfig())
    plant = DualArmPlant(PlantConfig(model_error=0.5, model_error_seed=1))
    assert plant.reset() < 1e-6
    nominal.reset()
    for actual, expected in zip(plant.true_load_parameters(), nominal.true_load_parameters(),
                                strict=True):
        assert_array_equal(actual, expected)              # the load is not a link
    torques = plant.holding_torques()
    assert not np.allclose(torques['leader'], nominal.holding_torques()['leader'], rtol=1e-3)
    for _ in range(500):
        state = plant.step(torques['leader'], torques['follower'])
    assert np.isfinite(plant.q).all() and np.isfinite(plant.v).all()
    assert np.isfinite(state.arms['follower'].wrench).all()
    assert plant.closure_errors().max() < 1e-6
    # held by its own holding torques, the perturbed chain stays at rest
    assert np.abs(plant.v).max() < 1e-3
