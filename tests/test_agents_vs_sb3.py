"""benchmarks/agents_vs_sb3.py: the FLOP count behind its "fraction of the compute limit" column,
checked against a count by hand."""

import importlib.util
import sys
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")
ROOT = Path(__file__).resolve().parents[1]


def _benchmark():
    spec = importlib.util.spec_from_file_location("agents_vs_sb3", ROOT / "benchmarks" / "agents_vs_sb3.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def test_update_flops_by_hand():
    bench = _benchmark()
    # SAC on Pendulum (3 obs, 1 action), [256, 256], batch 256: actor 3-256-256-2, critic 4-256-256-1
    actor, critic = 3 * 256 + 256 * 256 + 256 * 2, 4 * 256 + 256 * 256 + 256
    sac = 2 * 256 * (1 * actor + 2 * critic + 6 * critic + 3 * actor + 4 * critic)
    assert bench.update_flops("SAC", {"hidden": (256, 256), "batch_size": 256}, 3, 1) == sac == 547_356_672
    # TD3, [400, 300], policy delay 2: the actor's step counts half
    actor, critic = 3 * 400 + 400 * 300 + 300, 4 * 400 + 400 * 300 + 300
    td3 = 2 * 256 * (actor + 8 * critic + (3 * actor + 2 * critic) / 2)
    assert bench.update_flops("TD3", {"hidden": (400, 300), "batch_size": 256, "policy_delay": 2}, 3, 1) == td3
    # DQN on CartPole (4 obs, 2 actions), [64, 64], batch 32: target net 1 pass, online net 3
    q = 4 * 64 + 64 * 64 + 64 * 2
    assert bench.update_flops("DQN-sb3-defaults", {"hidden": (64, 64), "batch_size": 32}, 4, 2) == 2 * 32 * 4 * q


def test_matmul_probe_measures_a_positive_rate():
    assert _benchmark().matmul_gflops(8, width=16, repeats=5) > 0


def test_a_seeds_rate_is_the_median_of_its_repeats():
    bench = _benchmark()
    runs = [{"seed": 0, "steps_per_s": v} for v in (100.0, 40.0, 110.0)] + [{"seed": 1, "steps_per_s": 7.0}]
    assert bench.seed_rate(runs, 0) == 100.0  # one slow run does not pull the seed's rate down
    assert bench.seed_rate(runs, 1) == 7.0
