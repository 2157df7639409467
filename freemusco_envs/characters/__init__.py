"""Muscle-actuated characters: YAML spec → validated spec → MuJoCo model.

    from freemusco_envs.characters import load_character, build_model
    spec = load_character("humanoid")   # or a path to a YAML file
    model = build_model(spec)           # length ranges from the on-disk cache
    qpos = spec.rest_qpos(model)

The YAML format is documented in :mod:`freemusco_envs.characters.spec`.
"""

from .builder import BUILDER_VERSION, build_mjcf, build_model, build_motor_model, lowest_point
from .lengthrange import get_lengthranges
from .spec import (
    BoneSpec,
    CharacterSpec,
    EndEffectorSpec,
    GeomSpec,
    JointSpec,
    MorphologyError,
    MuscleSpec,
    PathPoint,
    WrapSpec,
    config_dir,
    list_characters,
    load_character,
    mirror_name,
    parse_character,
)
from .torque_limits import TorqueLimits, derive_torque_limits

__all__ = [
    "BUILDER_VERSION",
    "BoneSpec",
    "CharacterSpec",
    "EndEffectorSpec",
    "GeomSpec",
    "JointSpec",
    "MorphologyError",
    "MuscleSpec",
    "PathPoint",
    "TorqueLimits",
    "WrapSpec",
    "build_mjcf",
    "build_model",
    "build_motor_model",
    "config_dir",
    "derive_torque_limits",
    "get_lengthranges",
    "list_characters",
    "load_character",
    "lowest_point",
    "mirror_name",
    "parse_character",
]
