"""The plotting helpers that read the agents' training logs."""

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from course_lib.agents.logs import TrainingLog  # noqa: E402
from course_lib.viz.curves import plot_losses, plot_returns, plot_seeds, seed_band, smooth  # noqa: E402


def fake_log(offset=0.0, n=50):
    log = TrainingLog()
    for i in range(n):
        log.add_episode(step=(i + 1) * 100, ret=i + offset, length=100)
        log.add_losses((i + 1) * 100, {"q_loss": 1.0 / (i + 1), "alpha": 0.5})
    return log


def test_smooth_is_a_trailing_mean():
    np.testing.assert_allclose(smooth([1, 2, 3, 4], 2), [1, 1.5, 2.5, 3.5])
    np.testing.assert_allclose(smooth([1, 2, 3], 1), [1, 2, 3])


def test_seed_band_mean_and_95_percent_interval():
    logs = [fake_log(0.0), fake_log(2.0)]  # two seeds differing by 2 everywhere
    steps, mean, lo, hi = seed_band(logs, window=1, points=50)
    np.testing.assert_allclose(mean, np.linspace(0, 49, 50) + 1.0)
    # two runs: std (ddof 1) = sqrt(2), t(1 dof) = 12.706, half width = 12.706 * sqrt(2) / sqrt(2)
    np.testing.assert_allclose(hi - mean, 12.706, rtol=1e-6)
    np.testing.assert_allclose(mean - lo, 12.706, rtol=1e-6)
    with pytest.raises(ValueError, match="no finished episodes"):
        seed_band([TrainingLog()])


def test_plots_draw_from_logs_dicts_and_json(tmp_path):
    log = fake_log()
    log.save_json(tmp_path / "log.json")
    ax = plot_returns(tmp_path / "log.json", window=5)
    assert len(ax.lines) == 1 and len(ax.lines[0].get_xdata()) == 50
    ax = plot_seeds({"A": [log, fake_log(1.0).to_dict()], "B": [fake_log(5.0)]})
    assert len(ax.lines) == 2
    axes = list(plot_losses(log))
    assert [a.get_title() for a in axes[:2]] == ["q_loss", "alpha"]
    with pytest.raises(ValueError, match="sil/p"):
        plot_losses(log, names=["sil/p"])
