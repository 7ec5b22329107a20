"""Fixtures the core's tests share."""

import pytest

from dualarm_control.arm_description import load_arm
from dualarm_sim.plant import DualArmPlant


@pytest.fixture
def held_cell():
    """The default cell (8 kg bar, gravity) placed at rest in its start pose, and the arms'
    models as each controller loads its own: (plant, leader, follower), new for each test."""
    plant = DualArmPlant()
    plant.reset()
    config = plant.config
    leader, follower = (load_arm('puma560', f'{role}_', base_placement=base,
                                 gravity=config.gravity)
                        for role, base in (('leader', config.leader_base),
                                           ('follower', config.follower_base)))
    return plant, leader, follower
