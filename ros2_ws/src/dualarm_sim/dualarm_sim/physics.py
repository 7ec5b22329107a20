"""Which physics steps the simulated cell: pinocchio's closed chain or MuJoCo's.

Both plants take the same :class:`~dualarm_sim.plant.PlantConfig` and offer the same
interface to :class:`~dualarm_sim.plant_stepping.PlantStepping` (``arms``, ``config``,
``reset``, ``step``, ``advance``, ``state``, ``true_load_parameters``), so the node, its
topics and the twin do not know which one runs. docs/physics.md says where they differ.
"""

from __future__ import annotations

from dualarm_control.config import ConfigError
from dualarm_sim.plant import DualArmPlant, PlantConfig

PHYSICS = ('pinocchio', 'mujoco')
MUJOCO_FIX = ('install it with bash scripts/setup.sh (requirements/python.txt pins '
              'mujoco-core), or pip install mujoco-core')


def make_plant(config: PlantConfig):
    """Return the plant ``config.physics`` names, built from ``config``.

    ConfigError when that physics is unknown or cannot be imported (the fix named).
    """
    if config.physics == 'pinocchio':
        return DualArmPlant(config)
    if config.physics == 'mujoco':
        try:
            import mujoco  # noqa: F401 - only to say what is missing
        except ImportError as error:
            raise ConfigError(f"physics 'mujoco' needs the mujoco package ({error}): "
                              f'{MUJOCO_FIX}') from error
        from dualarm_sim.mujoco_plant import MujocoPlant
        return MujocoPlant(config)
    raise ConfigError(f'unknown physics {config.physics!r}: expected one of {PHYSICS}')
