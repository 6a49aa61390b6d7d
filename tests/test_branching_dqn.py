"""DQN's branching head (one Q-head per action dimension) and n-step returns in the replay memory."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

import course_lib
from course_lib.agents import DQN, SAC, DQNConfig, SACConfig
from course_lib.agents.networks import BranchingQNetwork
from course_lib.envs.wrappers import DiscretizeAction, IncrementalAction


class Levels(gym.Env):
    """One step per episode: observe x in [-1, 1]^3 and pick, per dimension, which third of
    [-1, 1] x_d lies in (reward 1 per dimension right). Random choices score 1 of 3."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
    action_space = gym.spaces.MultiDiscrete([3, 3, 3])

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = self.np_random.uniform(-1, 1, 3).astype(np.float32)
        return self.x, {}

    def step(self, action):
        right = np.digitize(self.x, [-1 / 3, 1 / 3]) == np.asarray(action)
        return self.x, float(right.sum()), True, False, {}


class Box6(gym.Env):
    observation_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    action_space = gym.spaces.Box(-2.0, 2.0, (6,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(2, np.float32), {}

    def step(self, action):
        self.last = np.array(action)
        return np.zeros(2, np.float32), 0.0, False, False, {}


def test_branches_mode_picks_one_level_per_dimension():
    env = DiscretizeAction(Box6(), bins=5, mode="branches")
    assert env.action_space == gym.spaces.MultiDiscrete([5] * 6)
    env.reset(seed=0)
    env.step(np.array([0, 1, 2, 3, 4, 2]))
    np.testing.assert_allclose(env.unwrapped.last, [-2, -1, 0, 1, 2, 0])
    for bad in (np.array([5, 0, 0, 0, 0, 0]), np.array([0.5] * 6), np.array([0, 1]), np.array([np.nan] * 6), "x"):
        with pytest.raises(ValueError, match="6 integers in 0..4"):
            env.step(bad)
    with warnings.catch_warnings():  # check_env warns that a wrapped env is not its unwrapped self
        warnings.simplefilter("ignore", UserWarning)
        check_env(DiscretizeAction(Box6(), bins=3, mode="branches"), skip_render_check=True)


def test_incremental_branches_move_every_leg_by_its_own_increment():
    env = IncrementalAction(Box6(), steps=(0.5, 0.1), mode="branches", initial=0.0)
    assert env.action_space == gym.spaces.MultiDiscrete([5] * 6)  # hold, -0.5, +0.5, -0.1, +0.1
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(obs[2:], 0.0)  # the held command is observed
    obs, *_ = env.step(np.array([0, 1, 2, 3, 4, 2]))
    np.testing.assert_allclose(env.unwrapped.last, [0, -0.5, 0.5, -0.1, 0.1, 0.5])
    np.testing.assert_allclose(obs[2:], env.unwrapped.last)
    for _ in range(5):  # clipped to the box, [-2, 2]
        env.step(np.full(6, 2))
    np.testing.assert_allclose(env.unwrapped.last, [2.0] * 6)
    with pytest.raises(ValueError, match="6 integers in 0..4"):
        env.step(np.array([0, 0, 0, 0, 0, 5]))
    with pytest.raises(ValueError, match="'grid', 'axes' or 'branches'"):
        IncrementalAction(Box6(), mode="legs")


def test_branching_q_network_is_dueling_per_branch():
    net = BranchingQNetwork(4, [5] * 3, hidden=(16, 16))
    obs = torch.randn(7, 4)
    q = net(obs)
    assert q.shape == (7, 3, 5)
    value = net.value(net.trunk(obs))  # the mean over each branch's choices is the shared V(s)
    torch.testing.assert_close(q.mean(-1), value.expand(7, 3))
    assert net.act(obs, deterministic=True).shape == (7, 3)
    with pytest.raises(ValueError, match="same number of choices"):
        BranchingQNetwork(4, [5, 3])


def test_branching_dqn_learns_each_dimension_on_its_own():
    agent = DQN(
        Levels(),
        DQNConfig(
            seed=0,
            learning_starts=500,
            train_freq=1,
            gradient_steps=1,
            target_update_interval=100,
            exploration_fraction=0.3,
            learning_rate=1e-3,
            batch_size=64,
            hidden=(64, 64),
        ),
    )
    agent.learn(6000, progress=False)
    env, policy, score = Levels(), agent.policy(), []
    for i in range(300):
        obs, _ = env.reset(seed=1000 + i)
        score.append(env.step(policy.act(obs))[1])
    assert np.mean(score) >= 2.7, np.mean(score)  # random: 1.0; each branch must learn its third


def test_branching_dqn_checkpoint_round_trip(tmp_path):
    env = DiscretizeAction(Box6(), bins=3, mode="branches")
    agent = DQN(env, DQNConfig(seed=0, learning_starts=50, hidden=(16,), buffer_size=500, batch_size=16))
    agent.learn(200, progress=False)
    agent.save(tmp_path / "run.pt", include_buffer=True)
    policy = course_lib.load_policy(tmp_path / "run.pt")
    assert policy.action_space == gym.spaces.MultiDiscrete([3] * 6)
    obs = np.random.default_rng(0).uniform(-1, 1, (5, 2)).astype(np.float32)
    np.testing.assert_array_equal(policy.act(obs), agent.act(obs, deterministic=True))
    assert policy.act(obs[0]).shape == (6,)
    again = DQN.load(tmp_path / "run.pt", env=DiscretizeAction(Box6(), bins=3, mode="branches"))
    assert again.step == agent.step and again.replay.size == agent.replay.size


def test_n_step_replay_holds_discounts_up_to_gamma_to_the_n():
    agent = DQN("CartPole-v1", DQNConfig(seed=0, n_step=3, gamma=0.9, learning_starts=10_000))
    agent.learn(600, progress=False)
    size = agent.replay.size
    discounts = set(np.round(agent.replay.discounts[:size].astype(float), 6).tolist())
    assert discounts <= {0.9, 0.81, 0.729} and 0.729 in discounts and 0.9 in discounts  # 0.9: an episode's last step
    # CartPole pays 1 per step: a full 3-step return is 1 + 0.9 + 0.81
    assert np.isclose(agent.replay.rewards[:size].max(), 2.71)


@pytest.mark.parametrize("n_step, message", [(0, "n_step = 0 is invalid"), (2.0, "n_step = 2.0 is invalid")])
def test_bad_n_step_is_refused_by_name(n_step, message):
    with pytest.raises(ValueError, match=message):
        SACConfig(n_step=n_step).validate()


def test_sac_trains_with_n_step_returns():
    agent = SAC("Pendulum-v1", SACConfig(seed=0, n_step=4, learning_starts=100, hidden=(16, 16)))
    agent.learn(400, progress=False)
    assert agent.replay.size == 400 and np.isfinite(agent.log.losses["critic_loss"]["value"]).all()
