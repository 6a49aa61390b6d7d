"""The course's environments, registered with gymnasium on ``import course_lib``.

Entry points are strings, so a robot's module (and its physics engine) is only
imported when that robot is made with ``gym.make``.

:data:`ROBOTS` is the one list of the course's robots: robot name -> its env ids. A robot's
name is also the name of its module of experiment rows, ``course_lib/experiments/<robot>.py``;
a new robot is its env module, that experiments module and one line in ``_ENVS`` below.
"""
from __future__ import annotations

from gymnasium.envs.registration import register, registry

_ENVS = {
    # id: (entry point, max_episode_steps or None when the env truncates itself, robot or None)
    "course_lib/GridWorld-v0": ("course_lib.envs.gridworld:GridWorldEnv", 100, None),
    "course_lib/Underwater-v0": ("course_lib.envs.underwater:UnderwaterEnv", None, "underwater"),
    "course_lib/UnderwaterContinuous-v0": ("course_lib.envs.underwater:UnderwaterContinuousEnv", None, "underwater"),
    "course_lib/MobileNav-v0": ("course_lib.envs.mobile_nav:MobileNavEnv", None, "mobilenav"),
    "course_lib/Stewart-v0": ("course_lib.envs.stewart:StewartEnv", None, "stewart"),
    "course_lib/Humanoid-v0": ("course_lib.envs.humanoid:HumanoidEnv", None, "humanoid"),
    "course_lib/HumanoidStand-v0": ("course_lib.envs.humanoid:HumanoidStandEnv", None, "humanoid"),
    "course_lib/HumanoidWalk-v0": ("course_lib.envs.humanoid:HumanoidWalkEnv", None, "humanoid"),
}

for _id, (_entry, _max_steps, _robot) in _ENVS.items():
    if _id not in registry:
        register(id=_id, entry_point=_entry, max_episode_steps=_max_steps)

ENV_IDS = tuple(_ENVS)
# robot -> its env ids, in the order above (the GridWorld is an MDP of chapter 1, not a robot)
ROBOTS: dict[str, tuple[str, ...]] = {}
for _id, (_entry, _max_steps, _robot) in _ENVS.items():
    if _robot is not None:
        ROBOTS[_robot] = (*ROBOTS.get(_robot, ()), _id)
