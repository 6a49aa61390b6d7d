"""Command line: ``python -m course_lib <command>``.

- ``demo``: a short, visible piece of the course for a machine without a browser.
- ``release``: regenerate the student release ``exercises/`` from ``solutions/`` (nbgrader).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def demo(args) -> int:
    """Value iteration on the GridWorld: printed, and plotted to a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import gymnasium as gym
    import matplotlib.pyplot as plt

    import course_lib  # noqa: F401  (registers the environments)
    from course_lib.tabular import value_iteration
    from course_lib.viz.value_maps import plot_convergence, plot_value_map

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    env = gym.make("course_lib/GridWorld-v0").unwrapped
    print(f"GridWorld: {env.n_states} states, {env.n_actions} actions, slip {env.config.slip}, gamma {args.gamma}")
    print(env.render_text(), "\n")
    result = value_iteration(env.P, env.R, gamma=args.gamma, progress=True)
    print(f"\nValue iteration converged in {result.iterations} sweeps.\nValues:")
    print(_format_grid(env.to_grid(result.V)))
    print("\nGreedy policy:")
    print(env.render_text(result.policy))

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    plot_value_map(env, result.V, result.policy, ax=axes[0], title=f"V* and greedy policy (gamma={args.gamma})")
    plot_convergence(result.deltas, ax=axes[1])
    fig.tight_layout()
    path = out / "gridworld_value_iteration.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"\nWrote {path.resolve()}")
    return 0


def _format_grid(grid) -> str:
    return "\n".join(" ".join("  ####" if v != v else f"{v:6.2f}" for v in row) for row in grid)


def release(args) -> int:
    from course_lib.grading import generate_release

    for name in generate_release(Path(args.root), args.assignment or None):
        print(f"released {name} -> {Path(args.root) / 'exercises' / name}")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m course_lib", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("demo", help="a short headless run of the course, written to PNG files")
    p.add_argument("--out", default="outputs/demo", help="folder for the pictures (default: outputs/demo)")
    p.add_argument("--gamma", type=float, default=0.95, help="discount factor (default 0.95)")
    p.set_defaults(func=demo)
    p = sub.add_parser("release", help="regenerate exercises/ from solutions/ with nbgrader")
    p.add_argument("assignment", nargs="*", help="assignment ids (default: all under solutions/)")
    p.add_argument("--root", default=".", help="course root holding nbgrader_config.py (default: .)")
    p.set_defaults(func=release)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
