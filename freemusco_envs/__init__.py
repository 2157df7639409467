"""FreeMusco environments: muscle-actuated characters built from morphology specs.

Importing the package registers ``FreeMusco/<Character>-v0`` (locomotion), the torque-actuated
twin ``FreeMusco/HumanoidTorque-v0`` (:mod:`freemusco_envs.torque`) and the task ids
``FreeMusco/<Character>Navigate-v0`` / ``FreeMusco/<Character>Ribbon-v0`` with Gymnasium.
"""

from freemusco_envs.registration import env_id, register_envs

register_envs()

__all__ = ["env_id", "register_envs"]
__version__ = "0.1.0"
