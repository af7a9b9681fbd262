"""``benchmarks/robustness.py``: the grid, its resumability and the pooled table against hand computations."""

from __future__ import annotations

import importlib.util
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("robustness_bench", ROOT / "benchmarks" / "robustness.py")
rb = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = rb  # dataclasses look their module up
_spec.loader.exec_module(rb)

Z95 = 1.959963984540054


def _wilson_by_roots(k: int, n: int) -> tuple[float, float]:
    """The Wilson bounds as the roots of (p̂ − p)² = z² p (1 − p) / n, a quadratic in p."""
    ph = k / n
    a = 1 + Z95**2 / n
    b = -(2 * ph + Z95**2 / n)
    c = ph**2
    lo, hi = sorted(np.roots([a, b, c]).real)
    return float(lo), float(hi)


def _episode(success: bool, collision: bool, n_enc: int, n_ok: int, score: float | None, status: str = "ok") -> dict:
    return {"status": status, "success": success, "collision": collision, "n_encounters": n_enc,
            "n_compliant": n_ok, "compliance_score": score, "min_range_m": 100.0}


def test_summarise_pools_by_encounter_and_gives_wilson_intervals():
    cell = rb.Cell("x", "comm", "tesac", "tesac", "m.zip", "ColregsCrossing-v0", {"sea_state": 3})
    eps = [
        _episode(True, False, 3, 2, 0.8),
        _episode(True, False, 1, 1, 1.0),
        _episode(False, True, 0, 0, None),
        _episode(False, True, 5, 0, 0.0, status="error"),  # not an ok episode: left out
    ]
    row = rb.summarise(cell, eps)
    assert row["episodes"] == 3 and row["success"] == 2 and row["collisions"] == 1
    # Pooled over encounters: (2 + 1) / (3 + 1), score (0.8·3 + 1.0·1) / 4; the encounter-free episode adds nothing.
    assert row["compliance_rate"] == pytest.approx(3 / 4)
    assert row["compliance_score"] == pytest.approx((0.8 * 3 + 1.0) / 4)
    assert row["success_ci95"] == pytest.approx(_wilson_by_roots(2, 3), abs=1e-9)
    assert row["collision_ci95"] == pytest.approx(_wilson_by_roots(1, 3), abs=1e-9)


def test_comm_subset_holds_the_table7_cells_and_full_grid_is_18():
    assert {cell for _, cell in rb.TABLE7_ROWS} <= set(rb.COMM_CELLS)
    assert len(set(rb.COMM_CELLS_FULL)) == 2 * 3 * 3
    assert set(rb.COMM_CELLS) <= set(rb.COMM_CELLS_FULL)
    grid = rb.build_grid(["sea", "comm"], (300, 301), 1, (1,), None)
    names = [c.name for c in grid]
    assert len(names) == len(set(names)) == 4 * 3 + len(rb.COMM_CELLS)
    fused = [c for c in grid if c.group == "comm"]
    assert all(c.opts["observation"] == "fused" and c.controller == "tesac" for c in fused)


def test_bad_groups_raise():
    with pytest.raises(ValueError, match="groups"):
        rb.build_grid(["weather"], (300,), 1, (1,), None)
    with pytest.raises(ValueError, match="perturbed_model"):
        rb.build_grid(["perturbed"], (300,), 1, (1,), None)


def test_command_carries_the_condition():
    cell = rb.Cell("c", "comm", "tesac", "t", "m.zip", "ColregsCrossing-v0",
                   {"observation": "fused", "packet_loss": 0.05, "latency_s": 0.1}, (300, 301), 2)
    cmd = cell.command(Path("out"))
    joined = " ".join(cmd)
    assert "--opt observation=fused" in joined and "--opt packet_loss=0.05" in joined
    assert "--opt latency_s=0.1" in joined and "--seeds 300 301" in joined and "--episodes 2" in joined
    assert cmd[cmd.index("--model") + 1] == "m.zip" and cmd[cmd.index("--out") + 1] == "out"


def test_existing_results_are_skipped_and_tables_written(tmp_path, monkeypatch):
    cell = rb.Cell("sea_orca_s3", "sea", "orca", "orca", None, "ColregsCrossing-v0", {"sea_state": 3})
    folder = tmp_path / cell.name
    folder.mkdir()
    (folder / "results.json").write_text("{}")
    eps = [_episode(True, False, 2, 1, 0.5), _episode(False, True, 2, 2, 1.0)]
    (folder / "episodes.jsonl").write_text("\n".join(json.dumps(e) for e in eps) + "\n")

    def no_run(*args, **kwargs):
        raise AssertionError("a cell with results must not be rerun")

    monkeypatch.setattr(rb.subprocess, "run", no_run)
    assert rb.run_cell(cell, tmp_path).startswith("skip")
    rows = rb.write_tables([cell], tmp_path)
    assert rows[0]["compliance_rate"] == pytest.approx(3 / 4)
    md = (tmp_path / "robustness.md").read_text()
    lo, hi = _wilson_by_roots(1, 2)
    assert f"1/2 [{100 * lo:.0f}, {100 * hi:.0f}]" in md and "sea 3" in md
    assert json.loads((tmp_path / "robustness.json").read_text())[0]["episodes"] == 2
    assert math.isclose(rows[0]["compliance_score"], 0.75)
