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


def test_every_cell_runs_on_the_role_aware_stack_and_tesac_on_its_cards_options():
    card = json.loads((ROOT / "sb3_colregs" / "pretrained" / f"{rb.SHIPPED_NAME}.json").read_text())
    grid = rb.build_grid(["sea", "comm", "imazu", "perturbed"], (300,), 1, (1,), "noise.zip",
                         comm_cells=rb.full_comm_grid((0, 1, 2, 3)))
    assert all(c.opts["coordination"] == "role_aware" for c in grid)
    learned = [c for c in grid if c.controller == "tesac"]
    assert learned and all(c.opts.items() >= card["env_kwargs"].items() for c in learned)
    assert all("action" not in c.opts for c in grid if c.controller != "tesac")
    # The noise-trained model is in every group, next to the shipped one; the full grid is 4 × 3 × 3 per model.
    assert {c.group for c in grid if c.model == "noise.zip"} == {"sea", "perturbed", "imazu"}
    assert sum(c.group == "perturbed" for c in grid) == sum(c.group == "comm" for c in grid) == 36
    assert all(c.model == rb.SHIPPED_TESAC for c in grid if c.group == "comm")


def test_a_tesac_option_that_contradicts_the_stack_is_refused():
    with pytest.raises(ValueError, match="coordination"):
        rb.build_grid(["sea"], (300,), 1, (1,), None, tesac_opts={"coordination": "none"})
    cells = rb.build_grid(["sea"], (300,), 1, (1,), None, tesac_opts={"action": "course"}, coordination=None)
    assert all("coordination" not in c.opts for c in cells)


def test_factor_levels_pool_the_episodes_of_every_cell_at_that_level():
    cells = rb.build_grid(["comm"], (300,), 1, (1,), None, comm_cells=((0, 0.0, 0.0), (0, 0.05, 0.0), (3, 0.05, 0.1)))
    by_name = {c.name: c for c in cells}
    episodes = {
        cells[0].name: [_episode(True, False, 2, 2, 1.0)],
        cells[1].name: [_episode(True, False, 4, 1, 0.5), _episode(False, True, 1, 0, 0.0)],
        cells[2].name: [_episode(False, False, 3, 3, 1.0)],
    }
    rows = {(r["factor"], r["level"]): r for r in rb.marginal_rows(list(by_name.values()), episodes)}
    loss5 = rows[("packet loss", 0.05)]  # cells 1 and 2: 3 episodes, 8 encounters, 4 of them compliant
    assert loss5["cells"] == 2 and loss5["episodes"] == 3 and loss5["success"] == 1 and loss5["collisions"] == 1
    assert loss5["compliance_rate"] == pytest.approx(4 / 8)
    assert loss5["compliance_score"] == pytest.approx((0.5 * 4 + 0.0 * 1 + 1.0 * 3) / 8)
    sea0 = rows[("sea state", 0)]  # cells 0 and 1
    assert sea0["episodes"] == 3 and sea0["compliance_rate"] == pytest.approx(3 / 7)
    assert rows[("latency", 0.1)]["episodes"] == 1 and rows[("latency", 0.0)]["cells"] == 2
    assert set(rows) == {("sea state", 0), ("sea state", 3), ("packet loss", 0.0), ("packet loss", 0.05),
                         ("latency", 0.0), ("latency", 0.1)}
    md = rb.marginal_markdown(list(rows.values()))
    assert "| packet loss | 5% | 2 | 3 |" in md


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
    assert json.loads((tmp_path / "robustness.json").read_text())["cells"][0]["episodes"] == 2
    assert math.isclose(rows[0]["compliance_score"], 0.75)


@pytest.mark.parametrize("argv, message", [
    (["--only", "sea_nothing_s9"], "no cell named"),
    (["--tesac-opts", "[1, 2]"], "JSON object"),
    (["--tesac-opts", '{"coordination": "none"}'], "contradicts"),
])
def test_bad_arguments_are_refused_before_any_cell_runs(tmp_path, monkeypatch, capsys, argv, message):
    monkeypatch.setattr(rb.subprocess, "run", lambda *a, **k: pytest.fail("no cell may run"))
    with pytest.raises(SystemExit):
        rb.main(["--out", str(tmp_path), *argv])
    assert message in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_the_table_labels_a_cell_by_what_it_ran_not_by_the_current_arguments(tmp_path):
    ran = rb.Cell("imazu_orca_s3", "imazu", "orca", "orca", None, "ColregsImazu-v0", {"sea_state": 3}, (300,), 1,
                  (5, 6, 7))
    folder = tmp_path / ran.name
    folder.mkdir()
    (folder / "results.json").write_text("{}")
    (folder / "cell.json").write_text(json.dumps({**ran.__dict__, "wall_s": 1.0}, default=list))
    (folder / "episodes.jsonl").write_text(json.dumps(_episode(True, False, 1, 1, 1.0)) + "\n")
    asked = rb.Cell(ran.name, "imazu", "orca", "orca", None, "ColregsImazu-v0", {"sea_state": 3}, (300,), 1, (1, 2))
    rows = rb.write_tables([asked], tmp_path)
    assert rows[0]["cases"] == [5, 6, 7]
    assert "cases 5–7" in (tmp_path / "robustness.md").read_text()  # a contiguous run is written as a range
