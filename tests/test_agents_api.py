"""The agents' contract: configs, spaces, reproducibility, checkpoints, resume, NaN guard.

Every run here is a few hundred steps with tiny networks, so the file stays fast.
"""

import os

import gymnasium as gym
import numpy as np
import pytest
import torch

import course_lib
from course_lib.agents import (
    DQN,
    PPO,
    SAC,
    TD3,
    DQNConfig,
    PPOConfig,
    SACConfig,
    SILConfig,
    TD3Config,
    TrainingDiverged,
    load_policy,
)
from course_lib.agents import checkpoint as ckpt_module

TINY = {
    "PPO": lambda **kw: (
        PPO,
        "CartPole-v1",
        PPOConfig(n_steps=64, num_minibatches=2, num_epochs=2, actor_hidden=(16,), critic_hidden=(16,), **kw),
    ),
    "PPO+SIL": lambda **kw: (
        PPO,
        "Pendulum-v1",
        PPOConfig(
            n_steps=100,
            num_minibatches=2,
            num_epochs=1,
            actor_hidden=(16,),
            critic_hidden=(16,),
            sil=SILConfig(min_size=200, updates_per_rollout=2, batch_size=16),
            **kw,
        ),
    ),
    "DQN": lambda **kw: (
        DQN,
        "CartPole-v1",
        DQNConfig(hidden=(16,), learning_starts=50, train_freq=4, gradient_steps=1, batch_size=16, **kw),
    ),
    "SAC": lambda **kw: (SAC, "Pendulum-v1", SACConfig(hidden=(16,), learning_starts=50, batch_size=16, **kw)),
    "TD3": lambda **kw: (TD3, "Pendulum-v1", TD3Config(hidden=(16,), learning_starts=50, batch_size=16, **kw)),
}
STEPS = 400


def make(name, **kw):
    cls, env, config = TINY[name](**kw)
    return cls(env, config)


# ----------------------------------------------------------------------------- reproducibility
@pytest.mark.parametrize("name", list(TINY))
def test_same_seed_same_log(name):
    logs = [make(name, seed=3).learn(STEPS, progress=False).to_dict() for _ in range(2)]
    assert logs[0] == logs[1]
    assert len(logs[0]["episodes"]["return"]) >= 1 and logs[0]["losses"]
    other = make(name, seed=4).learn(STEPS, progress=False).to_dict()
    assert other != logs[0]


def test_sil_runs_and_logs_its_diagnostics():
    log = make("PPO+SIL").learn(STEPS, progress=False)
    assert {"sil/p", "sil/v", "sil/n"} <= set(log.losses)
    assert log.losses["sil/n"]["value"][-1] >= 200


def test_sil_memory_keeps_raw_observations_under_normalisation():
    # The normaliser's statistics move on; the memory must not freeze old normalised values.
    agent = make("PPO+SIL", normalize_obs=True)
    agent.learn(STEPS, progress=False)
    stored = agent.sil.buffer.obs[: agent.sil.buffer.size]
    assert np.abs(stored[:, :2]).max() <= 1.0 + 1e-6  # Pendulum's cos/sin: raw values, not z-scores
    assert np.abs(stored[:, 2]).max() <= 8.0 + 1e-6
    assert np.abs(stored).max() > 0.5


def test_sil_options_change_what_the_sil_step_moves():
    def sil_step(progress=1.0, **options):
        agent = PPO(
            "Pendulum-v1",
            PPOConfig(
                n_steps=100,
                num_minibatches=2,
                num_epochs=1,
                actor_hidden=(16,),
                critic_hidden=(16,),
                sil=SILConfig(min_size=200, updates_per_rollout=2, batch_size=16, **options),
            ),
        )
        agent.learn(STEPS, progress=False)  # the memory fills
        agent.total_steps = round(agent.step / progress)  # as if this far through a longer training
        before = {k: v.detach().clone() for k, v in agent.actor.named_parameters()}
        agent.sil.update()  # one SIL stage on its own
        return {k: not torch.equal(before[k], v) for k, v in agent.actor.named_parameters()}

    assert all(sil_step().values())  # the source's SIL moves the mean network and the std
    mean_only = sil_step(imitate_std=False)
    assert mean_only["log_std"] is False and all(v for k, v in mean_only.items() if k != "log_std")
    # With the weight decayed to 0 (training is over: step == total_steps), SIL leaves the policy alone.
    assert not any(sil_step(weight_schedule="linear").values())
    # Half-way through: the weight is 0.5 when it falls to 0 at the end, and 0 when it falls to 0 by 40%.
    assert all(sil_step(0.5, weight_schedule="linear").values())
    assert not any(sil_step(0.5, weight_schedule="linear", schedule_end=0.4).values())


def test_seeding_does_not_touch_the_global_torch_rng():
    torch.manual_seed(123)
    expected = torch.rand(3)
    torch.manual_seed(123)
    make("SAC").learn(100, progress=False)
    torch.testing.assert_close(torch.rand(3), expected)


def test_log_records_success_from_info(tmp_path):
    class Succeeds(gym.Env):
        observation_space = gym.spaces.Box(-1, 1, (2,))
        action_space = gym.spaces.Discrete(2)

        def reset(self, seed=None, options=None):
            super().reset(seed=seed)
            self.t = 0
            return np.zeros(2, np.float32), {}

        def step(self, action):
            self.t += 1
            done = self.t == 5
            return np.zeros(2, np.float32), 1.0, done, False, {"is_success": bool(action == 1)} if done else {}

    log = PPO(Succeeds(), PPOConfig(n_steps=20, num_minibatches=1, num_epochs=1)).learn(20, progress=False)
    assert len(log) == 4 and set(log.episodes["success"]) <= {True, False}
    assert log.episodes["length"] == [5, 5, 5, 5] and log.episodes["return"] == [5.0] * 4


def test_callback_sees_the_agent_and_can_stop_training():
    seen = []
    agent = make("DQN")
    agent.learn(5000, callback=lambda a: seen.append(a.step) or len(seen) < 2, progress=False)
    assert seen == [1000, 2000] and agent.step == 2000


# ----------------------------------------------------------------------------- spaces and configs
class BoxUnitEnv(gym.Env):
    """A 1-step task with actions in the non-symmetric box [0, 1]^3; it refuses anything outside."""

    observation_space = gym.spaces.Box(-1, 1, (2,))
    action_space = gym.spaces.Box(0.0, 1.0, (3,))

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(2, np.float32), {}

    def step(self, action):
        if not self.action_space.contains(np.asarray(action, np.float32)):
            raise ValueError(f"action {action} outside [0, 1]^3")
        return np.zeros(2, np.float32), -float(np.sum(action)), True, False, {}


@pytest.mark.parametrize("name", ["PPO", "SAC", "TD3"])
def test_continuous_agents_respect_a_non_symmetric_box(name):
    cls = {"PPO": PPO, "SAC": SAC, "TD3": TD3}[name]
    config = cls.Config() if name != "PPO" else PPOConfig(n_steps=64, num_minibatches=2)
    config.seed = 0
    if name != "PPO":
        config.learning_starts, config.hidden, config.batch_size = 20, (16,), 16
    agent = cls(BoxUnitEnv(), config)
    agent.learn(200, progress=False)
    a = agent.act(np.zeros(2), deterministic=False)
    assert a.shape == (3,) and np.all((a >= 0) & (a <= 1))


@pytest.mark.parametrize(
    "config, field",
    [
        (lambda: PPOConfig(learning_rate=-1e-3), "learning_rate"),
        (lambda: PPOConfig(num_minibatches=0), "num_minibatches"),
        (lambda: PPOConfig(n_steps=8, num_minibatches=16), "num_minibatches"),
        (lambda: PPOConfig(gamma=1.5), "gamma"),
        (lambda: PPOConfig(lr_schedule="cosine"), "lr_schedule"),
        (lambda: PPOConfig(learning_rate=float("nan")), "learning_rate"),
        (lambda: PPOConfig(sil=SILConfig(batch_size=0)), "batch_size"),
        (lambda: DQNConfig(epsilon_end=2.0), "epsilon_end"),
        (lambda: DQNConfig(batch_size=0), "batch_size"),
        (lambda: SACConfig(tau=0.0), "tau"),
        (lambda: TD3Config(policy_delay=0), "policy_delay"),
        (lambda: TD3Config(hidden=(0, 64)), "hidden"),
        (lambda: TD3Config(action_penalty=-1.0), "action_penalty"),
        (lambda: TD3Config(preactivation_penalty=-0.1), "preactivation_penalty"),
        (lambda: PPOConfig(num_minibatches=2.5), r"PPOConfig.num_minibatches = 2.5 is invalid: it must be an integer"),
        (lambda: PPOConfig(n_steps="64"), r"PPOConfig.n_steps = '64' is invalid: it must be an integer"),
        (
            lambda: PPOConfig(actor_hidden=(64.5,)),
            r"actor_hidden = \(64.5,\) is invalid: it must be a tuple of integers",
        ),
        (lambda: PPOConfig(normalize_obs=1), r"normalize_obs = 1 is invalid: it must be True or False"),
        (lambda: PPOConfig(learning_rate="fast"), r"learning_rate = 'fast' is invalid: it must be a number"),
        (lambda: PPOConfig(adaptive_lr_bounds=(1e-5,)), r"adaptive_lr_bounds .* a tuple of 2"),
        (
            lambda: PPOConfig(sil=SILConfig(capacity=1e5)),
            r"SILConfig.capacity = 100000.0 is invalid: it must be an int",
        ),
        (
            lambda: PPOConfig(sil=SILConfig(batch_size=256, capacity=100, min_size=10)),
            r"batch_size = 256 .* capacity = 100",
        ),
        (lambda: DQNConfig(batch_size=512, buffer_size=100), r"DQNConfig.batch_size = 512 .* buffer_size = 100"),
        (lambda: SACConfig(batch_size=512, buffer_size=100), r"SACConfig.batch_size = 512 .* buffer_size = 100"),
        (lambda: TD3Config(batch_size=512, buffer_size=100), r"TD3Config.batch_size = 512 .* buffer_size = 100"),
        (lambda: TD3Config(train_freq=True), r"train_freq = True is invalid: it must be an integer"),
    ],
)
def test_invalid_configs_are_refused_by_name_at_construction(config, field):
    with pytest.raises(ValueError, match=field):
        config()


@pytest.mark.parametrize(
    "config", [lambda: PPOConfig(n_steps=64, num_minibatches=2), lambda: DQNConfig(batch_size=16, buffer_size=100)]
)
def test_a_field_changed_after_construction_is_still_checked_by_the_agent(config):
    cfg = config()
    cfg.gamma = 2.0
    cls = PPO if isinstance(cfg, PPOConfig) else DQN
    with pytest.raises(ValueError, match="gamma"):
        cls("CartPole-v1", cfg)


@pytest.mark.parametrize(
    "seed, message",
    [
        (-1, r"seed -1 is out of range: it must satisfy 0 <= seed < 2\*\*32"),
        (2**70, "out of range"),
        (2**32, "out of range"),
        ("a", "PPOConfig.seed = 'a' is invalid: it must be an integer"),
        (True, "seed = True is invalid"),
        (1.5, "seed = 1.5 is invalid"),
        (None, "seed = None is invalid"),
    ],
)
def test_bad_seeds_are_refused_by_name(seed, message):
    with pytest.raises(ValueError, match=message):
        PPOConfig(seed=seed)


def test_numpy_integers_are_accepted_and_stored_as_python_ints():
    cfg = PPOConfig(
        seed=np.int64(3),
        n_steps=np.int32(64),
        num_minibatches=np.uint8(2),
        actor_hidden=[np.int64(8)],
        learning_rate=np.float32(0.5),
        normalize_obs=np.bool_(True),
    )
    assert (cfg.seed, cfg.n_steps, cfg.num_minibatches, cfg.actor_hidden) == (3, 64, 2, (8,))
    assert all(type(v) in (int, float, bool) for v in (cfg.seed, cfg.n_steps, cfg.learning_rate, cfg.normalize_obs))
    with_numpy = PPO("CartPole-v1", cfg).learn(64, progress=False)
    with_ints = PPO(
        "CartPole-v1",
        PPOConfig(
            seed=3,
            n_steps=64,
            num_minibatches=2,
            actor_hidden=(8,),
            learning_rate=float(np.float32(0.5)),
            normalize_obs=True,
        ),
    )
    with_ints = with_ints.learn(64, progress=False)
    assert with_numpy.to_dict() == with_ints.to_dict()  # same seed, same result, whatever the integer type
    assert DQNConfig(seed=np.int64(2**32 - 1)).seed == 2**32 - 1


def test_total_steps_must_not_be_a_bool():
    with pytest.raises(ValueError, match="total_steps"):
        make("DQN").learn(True)


def test_wrong_action_space_is_refused_with_what_to_use():
    with pytest.raises(ValueError, match="DiscretizeAction"):
        DQN("Pendulum-v1")
    with pytest.raises(ValueError, match="UnderwaterContinuous"):
        SAC("CartPole-v1")
    with pytest.raises(ValueError, match="continuous"):
        TD3("CartPole-v1")
    with pytest.raises(ValueError, match="PPOConfig"):
        PPO("CartPole-v1", DQNConfig())


def test_total_steps_must_be_a_non_negative_integer():
    with pytest.raises(ValueError, match="total_steps"):
        make("DQN").learn(-5)


# ----------------------------------------------------------------------------- checkpoints
@pytest.mark.parametrize("name", list(TINY))
def test_checkpoint_round_trip(name, tmp_path):
    agent = make(name, normalize_obs=True)
    agent.learn(300, progress=False)
    path = tmp_path / "run.pt"
    agent.save(path)
    policy = course_lib.load_policy(path)
    obs = np.stack([agent.envs.envs[0].observation_space.sample() for _ in range(8)])
    np.testing.assert_allclose(policy.act(obs), agent.act(obs, deterministic=True), atol=1e-6)
    assert policy.act(obs[0]) == pytest.approx(agent.act(obs[0], deterministic=True), abs=1e-6)
    assert policy.metadata["env_id"] == agent.env_id and policy.metadata["step"] == agent.step
    assert set(policy.metadata["versions"]) >= {"course_lib", "torch", "gymnasium", "numpy"}
    np.testing.assert_allclose(policy.obs_rms.mean, agent.obs_rms.mean)

    again = type(agent).load(path)
    assert again.step == agent.step and again.config == agent.config
    for k, net in agent.networks.items():
        for p, q in zip(net.parameters(), again.networks[k].parameters(), strict=True):
            torch.testing.assert_close(p, q)


def test_policy_act_rejects_bad_observations(tmp_path):
    agent = make("PPO")
    agent.save(tmp_path / "run.pt")
    policy = load_policy(tmp_path / "run.pt")
    with pytest.raises(ValueError, match="shape"):
        policy.act(np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        policy.act(np.array([0.0, np.nan, 0.0, 0.0]))


def test_corrupt_checkpoints_get_a_clear_error(tmp_path):
    agent = make("PPO")
    good = tmp_path / "good.pt"
    agent.save(good)
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(os.urandom(2000))
    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": torch.zeros(3)}, foreign)
    for path in (truncated, garbage, foreign):
        with pytest.raises(ValueError, match="checkpoint"):
            load_policy(path)
    with pytest.raises(FileNotFoundError):
        load_policy(tmp_path / "missing.pt")


def test_checkpoint_for_another_env_is_refused(tmp_path):
    path = tmp_path / "cartpole.pt"
    make("PPO").save(path)
    with pytest.raises(ValueError, match="CartPole-v1.*observation space"):
        load_policy(path, env="Acrobot-v1")
    with pytest.raises(ValueError, match="observation space"):
        PPO.load(path, env="Acrobot-v1")
    with pytest.raises(ValueError, match="holds a PPO agent"):
        DQN.load(path)
    other = PPO("CartPole-v1", PPOConfig(actor_hidden=(8,)))
    with pytest.raises(ValueError, match="actor_hidden"):
        other.load_state(path)


def test_a_checkpoint_older_than_a_config_field_resumes_at_its_default(tmp_path):
    from course_lib.agents import SILConfig
    from course_lib.agents.checkpoint import read_checkpoint, write_checkpoint

    path = tmp_path / "old.pt"
    PPO("CartPole-v1", PPOConfig(n_steps=64, sil=SILConfig())).save(path)
    data = read_checkpoint(path)
    del data["config"]["action_dist"], data["config"]["sil"]["loss_weight"]  # as written before those fields existed
    write_checkpoint(data, path)
    PPO("CartPole-v1", PPOConfig(n_steps=64, sil=SILConfig())).load_state(path)  # the defaults: it resumes
    with pytest.raises(ValueError, match=r"fields \['sil'\]"):
        PPO("CartPole-v1", PPOConfig(n_steps=64, sil=SILConfig(loss_weight=0.1))).load_state(path)


def test_a_kill_during_save_leaves_the_previous_checkpoint_whole(tmp_path, monkeypatch):
    agent = make("DQN")
    path = tmp_path / "run.pt"
    agent.save(path)
    before = path.read_bytes()

    def dying_save(data, f):
        f.write(b"half a checkpoint")
        raise KeyboardInterrupt("killed during save")

    monkeypatch.setattr(ckpt_module.torch, "save", dying_save)
    agent.learn(200, progress=False)
    with pytest.raises(KeyboardInterrupt):
        agent.save(path)
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert load_policy(path).metadata["step"] == 0
    assert os.listdir(tmp_path) == ["run.pt"]  # no temporary file left behind


def test_a_saved_policy_rebuilds_its_wrapped_env(tmp_path):
    from course_lib.envs.wrappers import DiscretizeAction, ScaleReward
    from course_lib.envs.wrappers.stack import wrapper_stack

    def make_env():
        return DiscretizeAction(ScaleReward(gym.make("Pendulum-v1", g=9.0), scale=0.5), bins=5)

    agent = DQN(make_env, DQNConfig(hidden=(16,), learning_starts=10, batch_size=8))
    agent.learn(50, progress=False)
    agent.save(tmp_path / "run.pt")
    policy = load_policy(tmp_path / "run.pt")
    assert [w["name"] for w in policy.wrappers] == ["ScaleReward", "DiscretizeAction"]
    assert [w["interface"] for w in policy.wrappers] == [False, True]  # only the menu changes a space
    env = policy.make_env()
    assert wrapper_stack(env) == wrapper_stack(make_env()) and env.unwrapped.g == 9.0
    assert env.get_wrapper_attr("scale") == 0.5 and env.action_space == agent.action_space
    assert policy.make_env(g=3.0).unwrapped.g == 3.0  # env settings can be overridden
    assert [w["name"] for w in wrapper_stack(policy.make_env(interface_only=True))] == ["DiscretizeAction"]
    # evaluate on the bare env id: the menu is applied, the training-only reward scale is not
    on_id = course_lib.evaluate(policy, "Pendulum-v1", episodes=2, progress=False)
    by_hand = course_lib.evaluate(
        policy, DiscretizeAction(gym.make("Pendulum-v1", g=9.0), bins=5), episodes=2, progress=False
    )
    assert on_id.returns == by_hand.returns
    with pytest.raises(ValueError, match="missing: DiscretizeAction"):
        course_lib.evaluate(policy, gym.make("Pendulum-v1"), episodes=1, progress=False)
    assert agent.policy().wrappers == policy.wrappers  # the live policy knows its env too


def test_an_unrecordable_wrapper_is_named_when_its_env_cannot_be_rebuilt(tmp_path):
    class Mine(gym.Wrapper):  # no RecordConstructorArgs, not in course_lib.envs.wrappers
        pass

    PPO(lambda: Mine(gym.make("CartPole-v1")), PPOConfig(n_steps=64, num_minibatches=2)).save(tmp_path / "run.pt")
    policy = load_policy(tmp_path / "run.pt")
    assert policy.wrappers == [{"name": "Mine", "kwargs": None, "interface": False}]
    with pytest.raises(ValueError, match=r"cannot rebuild the wrappers \['Mine'\] of 'CartPole-v1'"):
        policy.make_env()
    assert course_lib.evaluate(policy, "CartPole-v1", episodes=1, progress=False).episodes == 1  # spaces unchanged


def test_a_file_saved_before_wrappers_were_recorded_still_loads_and_says_what_it_lacks(tmp_path):
    path = tmp_path / "old.pt"
    make("PPO").save(path)
    data = torch.load(path, weights_only=True)
    del data["wrappers"], data["env_kwargs"]
    torch.save(data, path)
    policy = load_policy(path)
    with pytest.raises(ValueError, match="does not know its wrappers"):
        policy.make_env()
    assert course_lib.evaluate(policy, "CartPole-v1", episodes=1, progress=False).episodes == 1


KILLED_SAVE = """
import os, sys, time
import torch
from course_lib.agents import checkpoint as ckpt

def stuck_save(data, f):  # write half a file, say so, then hang until killed
    f.write(b"half a checkpoint")
    f.flush()
    print("writing", flush=True)
    time.sleep(600)

ckpt.torch.save = stuck_save
ckpt.write_checkpoint({"format": ckpt.FORMAT}, sys.argv[1])
"""


def test_a_save_killed_midway_leaves_a_temp_that_the_next_save_removes(tmp_path):
    import signal
    import subprocess
    import sys

    path = tmp_path / "run.pt"
    proc = subprocess.Popen(
        [sys.executable, "-c", KILLED_SAVE, str(path)],
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    try:
        assert proc.stdout.readline().strip() == "writing"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    left = ckpt_module.temp_files(path)
    assert len(left) == 1 and not path.exists()  # what a kill leaves: one temp, no checkpoint
    young = tmp_path / ".tmp-run.pt-inprogress.pt"  # another process's save, still being written
    young.write_bytes(b"in progress")
    other = tmp_path / ".tmp-other.pt-old.pt"  # a stale temp of another target: not this save's business
    other.write_bytes(b"old")
    an_hour_ago = os.path.getmtime(left[0]) - 3600
    os.utime(left[0], (an_hour_ago, an_hour_ago))
    os.utime(other, (an_hour_ago, an_hour_ago))
    agent = make("PPO")
    agent.save(path)
    assert not os.path.exists(left[0]) and young.exists() and other.exists()
    assert load_policy(path).metadata["step"] == 0


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600)])
def test_checkpoints_get_the_usual_file_mode(tmp_path, umask, mode):
    old = os.umask(umask)
    try:
        make("DQN").save(tmp_path / "run.pt")
    finally:
        os.umask(old)
    assert (tmp_path / "run.pt").stat().st_mode & 0o777 == mode  # 0644 by default: readable by others


@pytest.mark.parametrize("poison", [float("nan"), float("inf")])
@pytest.mark.parametrize("where", ["actor", "obs_rms"])
def test_non_finite_weights_are_refused_at_load_naming_tensor_and_file(tmp_path, where, poison):
    agent = make("PPO", normalize_obs=True)
    path = tmp_path / "poisoned.pt"
    agent.save(path)
    data = torch.load(path, weights_only=True)
    if where == "actor":
        name = next(iter(data["actor"]))
        data["actor"][name][0] = poison
        data["state"]["networks"]["actor"][name][0] = poison
        expected = (f"actor.{name}", f"networks.actor.{name}")
    else:
        data["obs_rms"]["mean"][1] = poison
        expected = ("obs_rms.mean", "obs_rms.mean")
    torch.save(data, path)
    with pytest.raises(ValueError, match=rf"'{path}' holds NaN or infinite values in {expected[0]}"):
        load_policy(path)
    with pytest.raises(ValueError, match=rf"'{path}' holds NaN or infinite values in {expected[1]}"):
        make("PPO", normalize_obs=True).load_state(path)


def test_a_policy_export_cannot_be_resumed_and_says_why(tmp_path):
    from course_lib.experiments import export_policy

    agent = make("PPO")
    agent.save(tmp_path / "run.pt")
    export_policy(tmp_path / "run.pt", tmp_path / "policy.pt")
    with pytest.raises(ValueError, match="policy-only export .* resume from the run's full checkpoint"):
        make("PPO").load_state(tmp_path / "policy.pt")


# ----------------------------------------------------------------------------- resume
class Killed(Exception):
    pass


@pytest.mark.parametrize("name", ["PPO", "SAC"])
def test_resume_after_interruption(name, tmp_path):
    path = tmp_path / "run.pt"
    agent = make(name, normalize_obs=True)
    every = 128
    agent.chunk_steps = every  # off-policy: shorter iterations, so that checkpoints come sooner
    stop_at = 3 * every

    def kill(a):
        if a.step >= stop_at:
            raise Killed

    with pytest.raises(Killed):
        agent.learn(10 * every, callback=kill, checkpoint=path, checkpoint_every=every, progress=False)
    assert agent.step == stop_at

    resumed = type(agent).load(path)
    assert resumed.step == stop_at
    assert resumed.log.to_dict() == agent.log.to_dict()
    np.testing.assert_allclose(resumed.obs_rms.mean, agent.obs_rms.mean)
    for k, opt in agent.optimizers.items():
        for s1, s2 in zip(
            opt.state_dict()["state"].values(), resumed.optimizers[k].state_dict()["state"].values(), strict=True
        ):
            torch.testing.assert_close(s1["exp_avg"], s2["exp_avg"])
    if name == "SAC":
        assert resumed.replay.size == agent.replay.size
        np.testing.assert_array_equal(resumed.replay.obs[: agent.replay.size], agent.replay.obs[: agent.replay.size])

    log = resumed.learn(4 * every, progress=False)
    assert resumed.step == 4 * every
    assert log.episodes["return"][: len(agent.log)] == agent.log.episodes["return"]
    assert max(log.losses[next(iter(log.losses))]["step"]) == 4 * every


def test_learn_resume_flag_continues_from_checkpoint(tmp_path):
    path = tmp_path / "run.pt"
    make("DQN").learn(1000, checkpoint=path, progress=False)
    agent = make("DQN")
    agent.learn(2000, checkpoint=path, resume=True, progress=False)
    assert agent.step == 2000 and load_policy(path).metadata["step"] == 2000


# ----------------------------------------------------------------------------- NaN guard
def test_nan_stops_training_naming_step_and_quantity_and_keeps_last_checkpoint(tmp_path):
    path = tmp_path / "run.pt"
    agent = make("DQN")

    def poison(a):
        if a.step == 2000:
            with torch.no_grad():
                a.q.net[0].weight[0, 0] = float("nan")

    with pytest.raises(TrainingDiverged, match=r"(q_loss|parameter).*step 3000.*run\.pt.*step 2000"):
        agent.learn(5000, callback=poison, checkpoint=path, checkpoint_every=1000, progress=False)
    good = load_policy(path)
    assert good.metadata["step"] == 2000
    assert all(torch.isfinite(p).all() for p in good.actor.parameters())


def test_nan_reward_from_env_is_a_clear_error():
    class NanReward(gym.Wrapper):
        def step(self, action):
            obs, r, te, tr, info = self.env.step(action)
            return obs, float("nan"), te, tr, info

    agent = PPO(NanReward(gym.make("CartPole-v1")), PPOConfig(n_steps=16, num_minibatches=1))
    with pytest.raises(ValueError, match="NaN.*reward"):
        agent.learn(16, progress=False)


def test_defaults_carry_the_sources_values():
    # the robots' sources' settings live with their rows: tests/test_experiments.py checks those
    s = SACConfig()
    assert (s.hidden, s.learning_rate, s.gamma, s.batch_size, s.buffer_size) == ((256, 256), 3e-4, 0.99, 256, 10**6)
    sil = SILConfig()
    assert (
        sil.capacity,
        sil.min_size,
        sil.updates_per_rollout,
        sil.batch_size,
        sil.advantage_clip,
        sil.return_clip,
        sil.value_coef,
        sil.max_grad_norm,
    ) == (100_000, 5000, 10, 128, 10.0, 200.0, 0.5, 0.5)


def test_adaptive_learning_rate_reacts_to_kl():
    # the humanoid source's settings (experiments/humanoid.py, SOURCE_PPO) on small networks
    source = dict(learning_rate=1e-5, lr_schedule="adaptive", entropy_coef=0.001, gamma=0.994, gae_lambda=0.9)
    config = PPOConfig(
        **source, num_epochs=2, num_minibatches=4, activation="elu", n_steps=64, actor_hidden=(16,), critic_hidden=(16,)
    )
    agent = PPO("CartPole-v1", config)
    agent.adapt_learning_rate(1.0)  # far above 2 * desired_kl: shrink (but not below the lower bound)
    assert agent.optimizers["main"].param_groups[0]["lr"] == pytest.approx(1e-5)
    agent.adapt_learning_rate(0.0)  # far below: grow by the factor
    assert agent.optimizers["main"].param_groups[0]["lr"] == pytest.approx(1.5e-5)
    agent.learn(128, progress=False)
    assert agent.optimizers["main"].param_groups[0]["lr"] != pytest.approx(1.5e-5)


def test_double_dqn_switch_changes_the_target():
    # A stale target network, so that the online and target networks disagree on argmax a'.
    plain, double = (
        make("DQN", target_update_interval=500, double_dqn=d).learn(1000, progress=False).losses["q_loss"]["value"]
        for d in (False, True)
    )
    assert len(plain) == len(double) and plain != double


# ----------------------------------------------------------------------------- device
NO_GPU = not torch.cuda.is_available()


def test_device_must_be_one_of_three_names():
    with pytest.raises(
        ValueError, match=r"SACConfig.device = 'gpu' is invalid: it must be one of \('cpu', 'cuda', 'auto'\)"
    ):
        SACConfig(device="gpu")


@pytest.mark.skipif(not NO_GPU, reason="this machine has a GPU")
@pytest.mark.parametrize("name", ["DQN", "SAC", "TD3"])
def test_cuda_without_a_gpu_is_refused_naming_the_field(name):
    with pytest.raises(ValueError, match=r"Config.device = 'cuda' is invalid: torch sees no CUDA GPU"):
        make(name, device="cuda")


@pytest.mark.skipif(not NO_GPU, reason="this machine has a GPU")
def test_auto_is_the_cpu_without_a_gpu_and_gives_the_cpu_run():
    logs = [make("SAC", seed=3, device=d).learn(200, progress=False).to_dict() for d in ("cpu", "auto")]
    assert logs[0] == logs[1]


def test_on_policy_agents_refuse_cuda_and_take_auto_as_cpu():
    with pytest.raises(ValueError, match=r"PPOConfig.device = 'cuda' is invalid: this agent runs on the CPU only"):
        make("PPO", device="cuda")
    assert make("PPO", device="auto").device == torch.device("cpu")


@pytest.mark.parametrize("name", ["DQN", "SAC", "TD3"])
def test_off_policy_tensors_live_on_the_agents_device(name):
    agent = make(name)
    agent.learn(100, progress=False)
    assert agent.device == torch.device("cpu") and agent.generator.device == agent.device
    assert all(p.device == agent.device for net in agent.networks.values() for p in net.parameters())
    assert all(t.device == agent.device for t in agent.sample())


def test_a_run_saved_with_device_cuda_loads_on_the_cpu(tmp_path):
    # A checkpoint is written with CPU tensors; one whose config says cuda (trained on a GPU)
    # acts through load_policy anywhere, and resumes as an agent with device="cpu".
    agent = make("SAC")
    agent.learn(100, progress=False)
    path = tmp_path / "gpu_run.pt"
    agent.save(path, include_buffer=True)
    data = torch.load(path, weights_only=True)
    tensors = [t for t in data["actor"].values()] + [
        t for net in data["state"]["networks"].values() for t in net.values()
    ]
    assert tensors and all(t.device.type == "cpu" for t in tensors)
    data["config"]["device"] = "cuda"
    torch.save(data, path)
    obs = np.zeros((2, 3), np.float32)
    np.testing.assert_allclose(load_policy(path).act(obs), agent.act(obs, deterministic=True), atol=1e-6)
    if NO_GPU:
        with pytest.raises(ValueError, match="device = 'cuda' is invalid"):
            SAC.load(path)
    again = SAC.load(path, device="cpu")
    assert again.device == torch.device("cpu") and again.step == agent.step
    for k, net in agent.networks.items():
        for p, q in zip(net.parameters(), again.networks[k].parameters(), strict=True):
            torch.testing.assert_close(p, q)
