"""The results page's tables of baselines, speed and time: the classical controllers and the envs'
step rates, the agents against stable-baselines3, the sweep on Ray, chapter 05's CartPole
comparison and how long each chapter runs."""

from __future__ import annotations

from course_lib.report.tables import Results, Table, minutes, num, values


def baselines(results: Results) -> list[Table]:
    """Each robot's classical controller and its env's cost, from the robots' ``*_baselines.json``."""
    table = Table(["robot", "classical controller", "figure", "env speed"])
    under = results.get("underwater_baselines")
    if under:
        scripted, rate = under["results"]["discrete"]["scripted"], under["steps_per_second"]
        table.add(
            [
                "underwater",
                "scripted pilot",
                f"success {num(scripted['success_rate'])}, mean return {num(scripted['mean_return'], 1)}",
                f"{num(rate['discrete_gym_make']['median'], 0)} / {num(rate['continuous_gym_make']['median'], 0)} "
                "steps/s (discrete / continuous, one core)",
            ],
            "underwater_baselines",
        )
    mobile = results.get("mobile_baselines")
    if mobile:
        res = mobile["results"]
        table.add(
            [
                "mobile robot",
                "potential field (APF)",
                f"success {num(res['APF train']['success_rate'])} / {num(res['APF test']['success_rate'])} "
                "(training / held-out maps)",
                f"{num(mobile['step_rate']['steps_per_second'], 0)} steps/s (one core)",
            ],
            "mobile_baselines",
        )
    stewart = results.get("stewart_baselines")
    if stewart:
        table.add(
            [
                "Stewart platform",
                "inverse kinematics + PD",
                f"circle {num(stewart['ik_pd']['circle']['rms_position_mm_mean'])} mm RMS",
                f"{num(stewart['step_rate']['ratio_env_over_physics_median'])}x raw mj_step",
            ],
            "stewart_baselines",
        )
    humanoid = results.get("humanoid_baselines")
    if humanoid:
        table.add(
            [
                "humanoid",
                "PD hold of the standing pose",
                f"unperturbed: {num(humanoid['unperturbed']['full_episodes'])} of episodes full length",
                f"{num(humanoid['step_rate']['ratio_env_over_physics'])}x raw mj_step",
            ],
            "humanoid_baselines",
        )
    tables = [table]
    if humanoid:
        pushes = Table(["push force (N)", "share of episodes standing to the end", "mean time up"])
        for force in sorted(humanoid["pushes"], key=float):
            row = humanoid["pushes"][force]
            pushes.add(
                [num(float(force), 0), num(row["full_episodes"]), f"{num(row['mean_s'])} s"], "humanoid_baselines"
            )
        tables.append(pushes)
    return tables


def agents_vs_sb3(results: Results) -> list[Table]:
    data = results.get("agents_vs_sb3")
    if not data:
        return []
    table = Table(["algorithm", "env", "steps", "course_lib steps/s", "sb3 steps/s", "speed ratio (per seed)"])
    table.columns += ["mean ratio", "aim", "updates: share of compute limit, ours / sb3"]
    for name in sorted(data["results"]):
        row = data["results"][name]
        ups = row.get("updates")
        table.add(
            [
                name,
                row["env"],
                f"{row['steps']:,}",
                num(row["summary"]["course_lib"]["steps_per_s_mean"], 0),
                num(row["summary"]["sb3"]["steps_per_s_mean"], 0),
                values(row["speed_ratio_per_seed"]),
                f"{num(row['speed_ratio_mean'])}x",
                f"{num(row['speed_ratio_aim'], 1)}x",
                f"{num(ups['course_lib']['compute_fraction'])} / {num(ups['sb3']['compute_fraction'])}" if ups else "–",
            ],
            "agents_vs_sb3",
        )
    return [table]


def sweep_speedup(results: Results) -> list[Table]:
    data = results.get("sweep_speedup")
    if not data:
        return []
    table = Table(["trials", "steps each", "in sequence", "on local Ray", "Ray's first trial started after"])
    table.columns += ["speed-up"]
    table.add(
        [
            str(data["budget"]["trials"]),
            f"{data['steps']:,}",
            minutes(data["sequential"]["wall_clock_s"]),
            minutes(data["ray"]["wall_clock_s"]),
            minutes(data["ray"]["first_trial_started_s"]),
            f"{num(data['speedup'])}x",
        ],
        "sweep_speedup",
    )
    return [table]


def reinforce_vs_ppo(results: Results) -> list[Table]:
    data = results.get("reinforce_vs_ppo")
    if not data:
        return []
    table = Table(["algorithm", "steps", "seeds", "evaluation return per seed", "training wall-clock per seed"])
    for name in sorted(data["runs"]):
        runs = data["runs"][name]
        table.add(
            [
                name,
                f"{data['total_steps']:,}",
                ", ".join(str(r["seed"]) for r in runs),
                values([r["eval_mean_return"] for r in runs], 1),
                " / ".join(minutes(r["wall_clock_s"]) for r in runs),
            ],
            "reinforce_vs_ppo",
        )
    return [table]


def chapter_times(results: Results) -> list[Table]:
    data = results.get("chapter_times")
    if not data:
        return []
    table = Table(["chapter", "time at full budget", "longest cell"])
    for name in sorted(data["chapters"]):
        row = data["chapters"][name]
        longest = row.get("longest_cells") or []
        table.add(
            [name, minutes(row["total_s"]), minutes(longest[0][1]) if longest else "–"],
            "chapter_times",
        )
    return [table]
