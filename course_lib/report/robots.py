"""The per-robot tables of the results page: each robot's shipped policies and classical baseline
on its own benchmark's protocol, with the source document's figures beside ours where the result
file holds them (the sources are named as in ``docs/sources.md``)."""

from __future__ import annotations

from course_lib.report.tables import Results, Table, minutes, num, values

UNDERWATER_SOURCE_ROWS = {  # the source's Table 4 row -> our row of underwater_agents.json
    "DQN": "underwater_dqn_source",
    "PPO": "underwater_ppo",
}
MOBILE_SOURCE_ROWS = {"APF": "APF", "PPO": "mobilenav_ppo", "PPO+SIL": "mobilenav_ppo_sil"}


def underwater(results: Results) -> list[Table]:
    agents = results.get("underwater_agents")
    if not agents:
        return []
    ours = Table(["policy", "deterministic: success, 20 / 100 episodes", "mean return (100)", "sampled: success (100)"])
    for name in sorted(agents["table"]):
        row = agents["table"][name]
        det, sampled = row["deterministic"], row.get("sampled", {})
        ours.add(
            [
                name,
                f"{num(det['20']['success_rate'])} / {num(det['100']['success_rate'])}",
                num(det["100"]["mean_return"], 1),
                num(sampled.get("100", {}).get("success_rate")),
            ],
            "underwater_agents",
        )
    beside = Table(["[sources: underwater robot, Table 4]", "source: success", "source: average reward"])
    beside.columns += ["ours: success (20)", "ours: return above 300 (20)", "ours: mean return (20)"]
    for label, figures in sorted(agents["source_table_4"].items()):
        name = UNDERWATER_SOURCE_ROWS.get(label)
        det = agents["table"][name]["deterministic"]["20"] if name in agents["table"] else None
        scripted = (results.get("underwater_baselines") or {}).get("results", {}).get("discrete", {}).get("scripted")
        ev, where, files = (det, name, ["underwater_agents"]) if det else (scripted, "scripted controller", [])
        files = files or ["underwater_agents", "underwater_baselines"]
        if ev is None:
            continue
        beside.add(
            [
                f"{label} (ours: {where})",
                num(figures["success_rate"]),
                num(figures["average_reward"], 1),
                num(ev["success_rate"]),
                num(ev["return_above_300_rate"]),
                num(ev["mean_return"], 1),
            ],
            *files,
        )
    return [ours, beside]


def mobile(results: Results) -> list[Table]:
    agents = results.get("mobile_agents")
    if not agents:
        return []
    table = Table(["policy", "training maps: success", "held-out maps: success", "held-out: collisions"])
    table.columns += ["[sources: mobile robot, Table 2]: training / held-out"]
    source_of = {ours: label for label, ours in MOBILE_SOURCE_ROWS.items()}
    for name in sorted(agents["table"]):
        row, label = agents["table"][name], source_of.get(name)
        src = agents["source"].get(label) if label else None
        table.add(
            [
                name,
                num(row["train"]["success_rate"]),
                num(row["test"]["success_rate"]),
                num(row["test"]["collisions"]),
                f"{label}: {num(src['train_success'])} / {num(src['test_success'])}" if src else "–",
            ],
            "mobile_agents",
        )
    tables = [table]
    updates = results.get("mobile_sil_updates")
    if updates:
        sil = Table(["SIL updates per rollout", "ours: held-out success per seed", "[sources: mobile robot, Figure 3]"])
        for key in sorted(updates["runs"], key=int):
            runs = updates["runs"][key]
            sil.add(
                [key, values([r["test_success"] for r in runs]), num(updates["source"].get(key))], "mobile_sil_updates"
            )
        tables.append(sil)
    return tables


def stewart(results: Results) -> list[Table]:
    agents = results.get("stewart_agents")
    if not agents:
        return []
    table = Table(["policy", "steps", "training wall-clock", "circle: RMS", "figure-eight", "point-to-point"])
    table.columns += ["circle: full-length episodes"]
    for key in sorted(agents["rows"]):
        row = agents["rows"][key]
        ev = row["eval"]
        table.add(
            [
                row["label"],
                f"{row['total_steps']:,}",
                minutes(row["wall_clock_s"]),
                *(f"{num(ev[t]['rms_position_mm'])} mm" for t in ("circle", "figure_eight", "point_to_point")),
                f"{ev['circle']['full_episodes']} of {ev['circle']['episodes']}",
            ],
            "stewart_agents",
        )
    return [table]


def humanoid(results: Results) -> list[Table]:
    matrix = results.get("humanoid_matrix")
    if not matrix:
        return []
    stand = Table(["policy", "episodes", "survived", "mean time up", "steps", "training wall-clock"])
    for key in sorted(matrix["rows"]):
        row = matrix["rows"][key]
        steps = f"{row['train_steps']:,}" if "train_steps" in row else "–"
        stand.add(
            [
                key,
                str(row["episodes"]),
                num(row["survived"]),
                f"{num(row['mean_time_s'])} s",
                steps,
                minutes(row.get("train_wall_s")),
            ],
            "humanoid_matrix",
        )
    walk = Table(["policy", "mean speed", "mean time up", "share of episodes walked", "steps", "training wall-clock"])
    for key in sorted(matrix["walking"]):
        row = matrix["walking"][key]
        walk.add(
            [
                key,
                f"{num(row['mean_speed'])} m/s",
                f"{num(row['mean_seconds'])} s",
                num(row["walked"]),
                f"{row['train_steps']:,}" if "train_steps" in row else "–",
                minutes(row.get("train_wall_s")),
            ],
            "humanoid_matrix",
        )
    return [stand, walk]
