"""The figure and table helpers that chapters 06 and 09 call (course_lib.viz.mobile_figures, plot_curriculum)."""

import matplotlib

matplotlib.use("Agg")

import gymnasium as gym  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import course_lib.envs  # noqa: E402, F401  (registers the course's envs)
from course_lib.controllers.apf import APFController  # noqa: E402
from course_lib.viz import mobile_figures as mf  # noqa: E402
from course_lib.viz.curves import plot_curriculum  # noqa: E402

AGENTS = {
    "source": {"APF": {"success": 0.7, "train_success": 0.7, "test_success": 0.5, "drop": 28.6}},
    "table": {
        "APF": {"train": {"success_rate": 0.8, "mean_steps": 300, "mean_steps_success": 250, "collisions": 0.1,
                          "mean_return": 50.0}, "test": {"success_rate": 0.6}},
        "mobilenav_ppo": {"train": {"success_rate": 0.9, "mean_steps": 200, "mean_steps_success": 180,
                                    "collisions": 0.0, "mean_return": 80.0}, "test": {"success_rate": 0.9},
                          "drop_percent": 0.0},
    },
}  # fmt: skip


def test_source_tables_put_each_measured_row_beside_the_source():
    table_1, table_2 = mf.source_tables(AGENTS)
    assert [r["method"] for r in table_1] == ["source: APF", "course: APF", "source: PPO", "course: PPO",
                                             "source: PPO+SIL"]  # fmt: skip
    assert table_1[1]["to goal"] == 250 and table_1[3]["return"] == 80.0
    apf = next(r for r in table_2 if r["method"] == "course: APF")
    assert apf["drop (%)"] == 25.0  # computed where the file has no drop_percent: 1 - 0.6 / 0.8
    assert next(r for r in table_2 if r["method"] == "course: PPO")["drop (%)"] == 0.0  # the file's own
    assert "PPO 0.90, APF 0.60" in mf.held_out_order(AGENTS) and "(not matched)" in mf.held_out_order(AGENTS)


def test_table_3_takes_medians_over_the_runs_that_reached_80_percent():
    seeds = {"table_3": {"ppo": {"reached": 2, "runs": 3, "steps_to_80": [100, None, 300], "wall_s_to_80": [60, None, 180]},
                         "ppo_sil": {"reached": 0, "runs": 2, "steps_to_80": [None, None], "wall_s_to_80": [None, None]}},
             "source_table_3": {"PPO": {"steps": 5, "minutes": 1}}}  # fmt: skip
    ppo, sil = mf.table_3_rows(seeds)
    assert ppo["runs reaching 80 %"] == "2 / 3" and ppo["median steps to 80 %"] == 200
    assert ppo["median minutes to 80 %"] == 2.0 and ppo["source: steps"] == 5
    assert sil["method"] == "PPO+SIL" and sil["median steps to 80 %"] == "not reached"


def test_seed_success_and_sil_updates_draw_one_mean_per_row():
    seeds = {
        "curves": {
            "ppo": [{"steps": [1, 2], "test_success": [0.2, 0.4]}, {"steps": [1, 2], "test_success": [0.4, 0.6]}]
        }
    }
    ax = mf.plot_seed_success(seeds)
    np.testing.assert_allclose(ax.lines[0].get_ydata(), [0.3, 0.5])
    updates = {"updates": [0, 10], "runs": {"0": [{"test_success": 0.5}, {"test_success": 0.7}], "10": []},
               "source": {"0": 0.6}}  # fmt: skip
    rows = mf.plot_sil_updates(updates)
    assert rows == [{"SIL updates per rollout": 0, "seeds": 2, "mean held-out success": 0.6, "source": 0.6}]
    plt.close("all")


def test_drive_path_records_the_episode_it_drives():
    env = gym.make("course_lib/MobileNav-v0")
    path, contacts, info = mf.drive_path(APFController(), env, seed=0, options=None)
    env.close()
    assert path.shape[1] == 2 and len(path) >= 2 and contacts.shape[1] == 2
    assert np.isclose(np.linalg.norm(np.diff(path, axis=0), axis=1).sum(), info["path_length"], atol=0.05)


def test_plot_curriculum_draws_the_hand_fading_out_at_fade():
    run = {"curve": [{"step": s, "mean_speed": 0.1, "stand_weight": 0.8} for s in (0, 50, 100)], "steps": 100,
           "assist": {"fade": 0.5}, "best": {"step": 50}, "wall_clock_s": 60}  # fmt: skip
    ax = plot_curriculum(run)
    hand = next(line for line in ax.lines if line.get_label().startswith("helping hand"))
    np.testing.assert_allclose(hand.get_ydata(), [1.0, 0.0, 0.0])
    plt.close("all")


def test_sil_variant_rows_list_finished_and_stopped_runs_with_their_last_figures():
    def run(variant, seed, success, sampled, stds, kept):
        return {"variant": variant, "seed": seed, "total_steps": 300, "steps": [100, 200, 300][: len(success)],
                "test_success": success, "test_success_sampled": sampled, "policy_std": stds,
                "kept": {"test_success": kept}}  # fmt: skip

    results = {
        "a.json": {"runs": {"x s1": run("x", 1, [0.2, 0.9, 0.4], [0.1, 0.5, 0.7], [1.0, 0.8, 0.6], 0.9)}},
        "b.json": {"runs": {}, "partial": {"y s0": run("y", 0, [0.3, 0.1], [0.2, 0.6], [], 0.3)}},
    }
    rows = mf.sil_variant_rows(results)
    assert [(r["variant"], r["status"], r["steps"]) for r in rows] == [("x", "finished", 300), ("y", "stopped", 200)]
    x, y = rows
    assert (x["peak"], x["final"], x["final, sampled"], x["kept (validation)"], x["std at the end"]) == (
        0.9, 0.4, 0.7, 0.9, 0.6)  # fmt: skip
    assert y["std at the end"] is None and y["file"] == "b.json"


def test_plot_driving_direction_stacks_each_policys_shares_and_lists_them():
    def shares(back, spot, success):
        return {"backward_share": back, "on_the_spot_share": spot, "forward_share": round(1 - back - spot, 3),
                "success_rate": success, "contact_rate": 0.1, "time_out_rate": 0.0}  # fmt: skip

    data = {"checkpoints": {"a.pt": {"deterministic": shares(0.8, 0.1, 0.7), "sampled": shares(0.9, 0.0, 0.6)},
                            "b.pt": {"deterministic": shares(0.0, 0.2, 0.9), "sampled": shares(0.1, 0.1, 0.8)}}}  # fmt: skip
    fig, ax = plt.subplots()
    rows = mf.plot_driving_direction(data, {"a.pt": "first PPO", "b.pt": "PPO, reverse cost"}, ax=ax)
    assert [r["policy"] for r in rows] == ["first PPO", "PPO, reverse cost"]
    assert rows[0]["backwards"] == 0.8 and rows[1]["sampled: success"] == 0.8
    heights = sorted(round(p.get_height(), 3) for p in ax.patches)  # 2 policies x 3 parts
    assert heights == sorted([0.8, 0.1, 0.1, 0.0, 0.2, 0.8])
    plt.close(fig)


def test_bounded_as_seeds_gives_figure_1_and_table_3_from_mobile_bounded_runs():
    def run(variant, seed, success):
        return {"variant": variant, "seed": seed, "steps": [100, 200, 300], "train_s": [10.0, 20.0, 30.0],
                "test_success": success}  # fmt: skip

    data = {"runs": {"a s1": run("a", 1, [0.1, 0.5, 0.9]), "a s0": run("a", 0, [0.85, 0.2, 0.4]),
                     "b s0": run("b", 0, [0.1, 0.2, 0.3])}}  # fmt: skip
    seeds = mf.bounded_as_seeds(data, {"a": "A", "b": "B", "c": "C"}, {"A": {"steps": 1000}})
    assert list(seeds["curves"]) == ["A", "B"] and [r["seed"] for r in seeds["curves"]["A"]] == [0, 1]
    a, b = seeds["table_3"]["A"], seeds["table_3"]["B"]
    assert a["steps_to_80"] == [100, 300] and a["wall_s_to_80"] == [10.0, 30.0] and a["reached"] == 2
    assert b["steps_to_80"] == [None] and b["reached"] == 0 and b["final_test_success"] == [0.3]
    rows = mf.table_3_rows(seeds)
    assert rows[0]["median steps to 80 %"] == 200 and rows[0]["source: steps"] == 1000
    assert rows[1]["median steps to 80 %"] == "not reached"
    mf.plot_seed_success(seeds)
    plt.close("all")
