"""Learning-curve plotting from a run folder."""

import json

import numpy as np
import pytest

from sb3_colregs.plot_training import plot_run
from sb3_colregs.stats import wilson_interval


def test_wilson_interval_against_closed_form_values():
    # Wilson score interval, z = 1.96: 0/10 -> (0, z²/(n + z²)); 5/10 symmetric about 0.5.
    lo, hi = wilson_interval(0, 10, z=1.96)
    assert lo == pytest.approx(0.0, abs=1e-12)
    assert hi == pytest.approx(1.96**2 / (10 + 1.96**2), rel=1e-12)
    lo, hi = wilson_interval(5, 10, z=1.96)
    assert lo + hi == pytest.approx(1.0, rel=1e-12)
    assert hi - lo == pytest.approx(2 * 1.96 * np.sqrt(0.025 + 1.96**2 / 400) / (1 + 1.96**2 / 10), rel=1e-12)


def test_plot_run_reads_monitor_evaluations_and_curriculum(tmp_path):
    (tmp_path / "monitor").mkdir()
    lines = ['#{"t_start": 0}', "r,l,t,is_success"] + [f"{i},{100 + i},{i},{i % 2 == 0}" for i in range(30)]
    (tmp_path / "monitor" / "0.monitor.csv").write_text("\n".join(lines) + "\n")
    np.savez(tmp_path / "evaluations.npz", timesteps=np.array([1000, 2000]),
             results=np.array([[1.0, 3.0], [5.0, 7.0]]), ep_lengths=np.ones((2, 2)),
             successes=np.array([[False, True], [True, True]]))
    (tmp_path / "curriculum.jsonl").write_text(json.dumps({"timesteps": 1500, "advanced_to": "phase2"}) + "\n")
    rows = plot_run(tmp_path, tmp_path / "curve.png", window=5)
    assert (tmp_path / "curve.png").stat().st_size > 1000
    assert rows == [
        {"timesteps": 1000, "mean_return": 2.0, "success_rate": 0.5, "episodes": 2},
        {"timesteps": 2000, "mean_return": 6.0, "success_rate": 1.0, "episodes": 2},
    ]
    with pytest.raises(ValueError, match="no finished"):
        (tmp_path / "empty" / "monitor").mkdir(parents=True)
        plot_run(tmp_path / "empty", tmp_path / "x.png")
