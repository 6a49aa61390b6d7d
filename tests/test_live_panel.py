"""The live training panel, driven from the kernel as a student's clicks would drive it."""

import gymnasium as gym
import numpy as np
import pytest

import course_lib  # noqa: F401  (registers the environments)
from course_lib.agents import SAC, SACConfig
from course_lib.controllers.ik_pd import IKPDController
from course_lib.viz.live_panel import LivePanel, play_episode

EPISODE = 30  # control steps per panel episode: enough to see the view and curve change


def make_env():
    return gym.make("course_lib/Stewart-v0")


def tiny_sac(make):
    return SAC(
        make, SACConfig(seed=0, hidden=(16, 16), batch_size=16, learning_starts=10, buffer_size=1000, torch_threads=1)
    )


@pytest.fixture
def panel():
    return LivePanel(make_env, tiny_sac, episode_steps=EPISODE, train_episodes=2, background=False)


def test_starts_empty_with_a_still_view(panel):
    assert panel.values == {"episode": 0, "error": "--", "reward": "--", "steps": 0, "best": "--"}
    assert "<iframe" in panel.view.value  # the platform at home, before any episode
    assert panel.agent is None


def test_step_button_advances_one_episode(panel):
    panel.step_button.click()
    assert panel.agent.step == EPISODE
    assert panel.values["steps"] == EPISODE
    assert panel.history["step"] == [EPISODE]
    assert panel.values["error"].endswith("mm") or "fell" in panel.values["error"]
    assert panel.values["reward"] != "--" and panel.values["best"] != "--"
    first_curve = panel.curve.value
    assert first_curve[:4] == b"\x89PNG"
    panel.step_button.click()
    assert panel.agent.step == 2 * EPISODE and len(panel.history["step"]) == 2
    assert panel.curve.value != first_curve  # the curve grew a point


def test_train_button_starts_from_scratch(panel):
    panel.step_button.click()
    old_agent = panel.agent
    panel.train_button.click()  # background=False: runs the 2 episodes here
    assert panel.agent is not old_agent
    assert panel.agent.step == 2 * EPISODE and panel.history["step"] == [EPISODE, 2 * EPISODE]
    assert panel.train_button.description == "Train" and "trained 2 episodes" in panel.status.value


def test_training_from_scratch_is_repeatable(panel):
    panel.train(episodes=1)
    first = list(panel.history["return"])
    panel.train(episodes=1)
    assert panel.history["return"] == first  # same seed, same fresh agent, same shown episode


def test_speed_slider_sets_the_replay_rate(panel):
    panel.step_button.click()
    assert panel.fps == pytest.approx(25.0)  # every 4th step of a 100 Hz env, in real time
    page = panel.view.value
    panel.speed.value = 2.0
    assert panel.fps == pytest.approx(50.0)
    assert panel.view.value != page  # the view was rebuilt at the new rate


def test_show_policy_shows_a_controller_and_its_error():
    env = make_env()
    panel = LivePanel(make_env, tiny_sac, episode_steps=200, background=False)
    out = panel.show_policy(IKPDController(panel.env))
    assert out["steps"] == 200 and out["rms_mm"] < 5.0  # the IK+PD baseline tracks within millimetres
    assert panel.values["error"] == f"{out['rms_mm']:.1f} mm"
    ep = play_episode(env, lambda obs: np.zeros(6, np.float32), seed=0, max_steps=200)
    assert ep["rms_mm"] > out["rms_mm"]  # zero force: the platform sags under its payload


def test_bad_settings_are_rejected():
    with pytest.raises(ValueError, match="episode_steps"):
        LivePanel(make_env, tiny_sac, episode_steps=0)
    panel = LivePanel(make_env, tiny_sac, episode_steps=5, background=False)
    with pytest.raises(ValueError, match="episodes"):
        panel.train(episodes=0)


def test_stop_ends_training_at_the_end_of_the_current_episode():
    """Stop clicked while the second episode learns: training ends when that episode is shown,
    and the status and the readout count the same episodes."""
    panel = None

    def agent_that_gets_stopped(make):
        agent = tiny_sac(make)
        learn = agent.learn

        def learn_and_click_stop(total_steps, **kwargs):
            if total_steps == 2 * EPISODE:  # the second episode is under way
                panel.train_button.click()  # the button reads Stop while training runs
            return learn(total_steps, **kwargs)

        agent.learn = learn_and_click_stop
        return agent

    panel = LivePanel(make_env, agent_that_gets_stopped, episode_steps=EPISODE, train_episodes=10, background=True)
    panel.train_button.click()
    panel._thread.join(timeout=120)
    assert not panel.running
    assert panel.agent.step == 2 * EPISODE, "the episode under way when Stop was clicked is the last one"
    assert panel.history["step"] == [EPISODE, 2 * EPISODE]
    assert panel.values["episode"] == 2 and "stopped after 2 episodes" in panel.status.value
    assert panel.train_button.description == "Train" and not panel.train_button.disabled


def test_a_loaded_policy_is_a_reference_not_this_run_s_best(panel):
    panel.step_button.click()
    best = panel.values["best"]
    out = panel.show_policy(IKPDController(panel.env))  # e.g. the pretrained checkpoint beside a fresh run
    assert panel.values["best"] == best  # the readout's best stays this run's, as the curve shows it
    assert panel.values["loaded"] == f"{out['return']:.1f} ({out['rms_mm']:.1f} mm)"
    assert "Loaded policy" in panel.readout.value and "Best (this run)" in panel.readout.value
