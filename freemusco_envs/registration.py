"""Gymnasium ids for every character spec in ``configs/characters`` and for the tasks.

Gymnasium 1.x has no plugin entry points, so ``import freemusco_envs`` registers them. Entry points
are strings, so registering loads neither MuJoCo models nor torch.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from freemusco_envs.config import config_dir, load_yaml

TASKS = ("Navigate", "Ribbon")
# characters with a torque-actuated twin, FreeMusco/<Character>Torque-v0 (freemusco_envs.torque);
# kwarg torque_scale (default 1: the muscle-derived limits)
TORQUE_CHARACTERS = ("humanoid",)

# Gymnasium's PassiveEnvChecker marks its first-reset check done *before* calling reset; when that
# reset raises (our envs reject an out-of-range goal or target there) its bookkeeping stays empty
# and the first step after the next, valid reset fails with "TypeError: cannot unpack non-iterable
# NoneType object" (Gymnasium 1.4). So the ids go without it; the tests run Gymnasium's full
# check_env on the envs instead. ``gymnasium.make(id, disable_env_checker=False)`` adds it back.
_DISABLE_ENV_CHECKER = True


def env_id(character: str, task: str = "") -> str:
    """``FreeMusco/<Character><Task>-v0`` for a character name such as ``chimanoid``."""
    return f"FreeMusco/{character.capitalize()}{task}-v0"


def make_character_env(character: str, task: str = "", **kwargs: Any):
    """``gymnasium.make`` of the character's env id; a morphology variant (``humanoid@leg=0.9``) is the
    id of its character with ``character=`` the variant."""
    from freemusco_envs.characters.morphology import base_character

    base = base_character(character)
    if base != character:
        kwargs.setdefault("character", character)
    return gym.make(env_id(base, task), **kwargs)


def character_names() -> list[str]:
    return sorted(p.stem for p in (config_dir() / "characters").glob("*.yaml"))


def register_envs() -> None:
    """Register the locomotion env of every character spec found (a new YAML gets an id too), the
    torque twins of ``TORQUE_CHARACTERS`` and the tasks."""
    defaults = load_yaml(config_dir() / "env" / "locomotion.yaml")["default"]
    registered = set(gym.registry)
    if "FreeMusco/Locomotion-v0" not in registered:
        gym.register("FreeMusco/Locomotion-v0", entry_point="freemusco_envs.locomotion:LocomotionEnv",
                     max_episode_steps=defaults["max_episode_steps"], disable_env_checker=_DISABLE_ENV_CHECKER)
    for name in character_names():
        eid = env_id(name)
        if eid not in registered:
            gym.register(eid, entry_point="freemusco_envs.locomotion:LocomotionEnv",
                         kwargs={"character": name}, max_episode_steps=defaults["max_episode_steps"],
                         disable_env_checker=_DISABLE_ENV_CHECKER)
        tid = env_id(name, "Torque")
        if name in TORQUE_CHARACTERS and tid not in registered:
            gym.register(tid, entry_point="freemusco_envs.torque:TorqueLocomotionEnv",
                         kwargs={"character": name, "torque_scale": 1.0},
                         max_episode_steps=defaults["max_episode_steps"], disable_env_checker=_DISABLE_ENV_CHECKER)
        for task in TASKS:
            tid = env_id(name, task)
            if tid not in registered:
                gym.register(tid, entry_point=f"tasks.{task.lower()}:{task}Env", kwargs={"character": name},
                             disable_env_checker=_DISABLE_ENV_CHECKER)
