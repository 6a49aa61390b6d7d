"""The course's environments, registered with gymnasium on ``import course_lib``.

Entry points are strings, so a robot's module (and its physics engine) is only
imported when that robot is made with ``gym.make``.

Every env keeps one contract (:mod:`course_lib.envs.base`). ``gym.make`` puts
``EpisodeGuard`` outermost, in place of gymnasium's ``OrderEnforcing``: it also refuses a step
after a truncation by gymnasium's ``TimeLimit`` (``gym.make(id, max_episode_steps=...)``),
which the env itself cannot see.

The modules:

- ``base``: the contract (``CourseEnv``, ``EpisodeGuard``, ``action_check``), ``make_config``
  (config or keyword overrides) and ``wrap_angle``, shared by every env;
- one module per robot: ``gridworld``, ``underwater`` (drawn by ``_underwater_draw``),
  ``mobile_nav`` (its maps in ``nav_maps``), ``stewart`` (its targets in ``trajectories``),
  ``humanoid`` (its reward terms in ``humanoid_rewards``); the reward shaping that the
  experiment rows add in training beside its robot: ``stewart_rewards``, ``underwater_rewards``;
- the robot-only wrappers beside their robot: ``stewart_training`` (trajectory curriculum,
  safety guard), ``humanoid_gait`` (gait clock, helping hand);
- ``wrappers/``: the wrappers for any robot, one module per theme (all names re-exported there).

Nothing here imports the agents, the controllers or the experiments.

:data:`ROBOTS` is the one list of the course's robots: robot name -> its env ids. A robot's
name is also the name of its module of experiment rows, ``course_lib/experiments/<robot>.py``;
a new robot is its env module, that experiments module and one line in ``_ENVS`` below.
"""

from __future__ import annotations

from gymnasium.envs.registration import WrapperSpec, register, registry

_GUARD = WrapperSpec(name="EpisodeGuard", entry_point="course_lib.envs.base:EpisodeGuard", kwargs={})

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
        register(
            id=_id, entry_point=_entry, max_episode_steps=_max_steps, order_enforce=False, additional_wrappers=(_GUARD,)
        )

ENV_IDS = tuple(_ENVS)
# robot -> its env ids, in the order above (the GridWorld is an MDP of chapter 1, not a robot)
ROBOTS: dict[str, tuple[str, ...]] = {}
for _id, (_entry, _max_steps, _robot) in _ENVS.items():
    if _robot is not None:
        ROBOTS[_robot] = (*ROBOTS.get(_robot, ()), _id)
