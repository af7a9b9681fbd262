"""The episode picture: CPA marks, labels and colours against a constructed two-target encounter; the evaluation
hook's selection and error handling; the pictures written by ``python -m sb3_colregs.evaluate`` and by
``python -m sb3_colregs.rollout``.

Constructed episode: the own ship (Viknes 830) holds north at 5 m/s from (1000, 5000) with the rudder amidships.
Target 1 comes head-on and passes 60 m to starboard at t = 300 s: no manoeuvre (Rule 8), no starboard alteration
and a starboard-to-starboard passing (Rule 14), inside R_min = 100 m (safety). Target 2 crosses from port and
passes ahead more than R_min away while the own ship stands on (Rule 17 kept): compliant.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from matplotlib.colors import to_rgba

from sb3_colregs import evaluate
from sb3_colregs.colregs import Encounter, score_episode
from sb3_colregs.evaluation.episode_plot import (
    VERDICT_COLOURS,
    EpisodePlotter,
    encounter_label,
    episode_plot_name,
    plot_episode,
    rule_label,
    save_episode_plot,
)
from sb3_colregs.world.spec import OwnShipSpec, ScenarioSpec, TargetSpec
from sb3_colregs.world.world import World

START = np.array([1000.0, 5000.0])
GOAL = (8000.0, 5000.0)
U = 5.0
SHORT = "scenario_kwargs={route_length: 1500}"  # as in test_evaluate: a 1.5 km crossing, ~300 steps per episode
PNG = b"\x89PNG\r\n\x1a\n"


def _target(course_deg: float, t_meet: float, offset: tuple[float, float], name: str) -> TargetSpec:
    """A target at 5 m/s that would meet the own ship at t_meet, shifted by ``offset`` (north, east) m."""
    c = math.radians(course_deg)
    p = START + np.array([U * t_meet, 0.0]) - U * t_meet * np.array([math.cos(c), math.sin(c)]) + np.asarray(offset)
    return TargetSpec(name=name, vessel_class="viknes830", north=float(p[0]), east=float(p[1]), course=c, speed=U)


@pytest.fixture(scope="module")
def episode():
    spec = ScenarioSpec(name="two", own_ship=OwnShipSpec(start=tuple(START), heading=0.0, speed=U, goal=GOAL),
                        targets=[_target(180.0, 300.0, (0.0, 60.0), "head_on"),
                                 _target(90.0, 700.0, (300.0, 0.0), "crosser")], time_limit=2500.0)
    world = World(spec, np.random.default_rng(0))
    for _ in range(900):
        world.step(0.0, U, 1.0)
    traj = world.trajectory()
    score = score_episode(traj, world.config.colregs)
    fig = plot_episode(traj, score, route=[START, GOAL], goal=GOAL, outcome="timeout", title="two targets")
    return traj, score, fig, world


def _by_gid(fig, gid):
    ax = fig.axes[0]
    found = [a for a in [*ax.lines, *ax.texts] if a.get_gid() == gid]
    assert len(found) == 1, gid
    return found[0]


def test_the_constructed_encounters_are_scored_as_designed(episode):
    _, score, _, _ = episode
    by = {e.target: e for e in score.encounters}
    assert sorted(by) == [1, 2]
    assert by[1].role == Encounter.HEAD_ON and not by[1].compliant
    assert set(by[1].failed_rules) == {"8", "14", "safety"}
    assert by[2].role == Encounter.CROSSING_STAND_ON and by[2].compliant and by[2].failed_rules == ()


def test_cpa_marks_sit_at_the_minimum_range_of_the_trajectory(episode):
    traj, score, fig, _ = episode
    for i, enc in enumerate(score.encounters):
        k = enc.target
        rng = np.hypot(*(traj.position[:, k] - traj.position[:, 0]).T)
        # The latch runs from t_start up to its release at t_end (the release sample itself is past and clear
        # and not searched; an encounter still open at the end runs to the last sample).
        before_end = traj.time < enc.t_end if enc.complete else traj.time <= enc.t_end
        inside = np.flatnonzero((traj.time >= enc.t_start) & before_end)
        j = inside[np.argmin(rng[inside])]
        own_km, tgt_km = traj.position[j, 0] / 1000.0, traj.position[j, k] / 1000.0
        own, tgt, line = _by_gid(fig, f"cpa_own_{i}"), _by_gid(fig, f"cpa_target_{i}"), _by_gid(fig, f"cpa_line_{i}")
        # Axes are (east, north).
        assert (own.get_xdata()[0], own.get_ydata()[0]) == pytest.approx((own_km[1], own_km[0]))
        assert (tgt.get_xdata()[0], tgt.get_ydata()[0]) == pytest.approx((tgt_km[1], tgt_km[0]))
        assert list(line.get_xdata()) == pytest.approx([own_km[1], tgt_km[1]])
        assert list(line.get_ydata()) == pytest.approx([own_km[0], tgt_km[0]])
        assert enc.cpa_range == pytest.approx(rng[j])
        assert f"CPA {rng[j]:.0f} m at t = {traj.time[j]:.0f} s" in _by_gid(fig, f"label_{i}").get_text()
    # By construction the head-on target passes 60 m abeam at t = 300 s.
    head_on = score.encounters[0]
    assert head_on.target == 1
    assert head_on.cpa_range == pytest.approx(60.0, abs=1.0) and head_on.t_cpa == pytest.approx(300.0, abs=1.0)


def test_labels_name_target_role_verdict_and_exactly_the_failed_rules(episode):
    _, score, fig, _ = episode
    failed, compliant = score.encounters
    text = _by_gid(fig, "label_0").get_text()
    lines = text.splitlines()
    assert lines[0] == "T1 head_on: head-on"
    assert lines[1].startswith("FAILED: ")
    assert set(lines[1].removeprefix("FAILED: ").split(", ")) == {rule_label(r) for r in failed.failed_rules}
    assert set(lines[1].removeprefix("FAILED: ").split(", ")) == {"Rule 8", "Rule 14", "safety"}
    assert text == encounter_label(failed, ["own_ship", "head_on", "crosser"])
    text = _by_gid(fig, "label_1").get_text()
    assert text.splitlines()[:2] == ["T2 crosser: crossing stand-on", "compliant"]
    assert "Rule" not in text and "FAILED" not in text
    assert text == encounter_label(compliant, ["own_ship", "head_on", "crosser"])


def test_compliant_and_failed_encounters_have_different_colours(episode):
    _, score, fig, _ = episode
    assert to_rgba(VERDICT_COLOURS[True]) != to_rgba(VERDICT_COLOURS[False])
    for i, enc in enumerate(score.encounters):
        want = to_rgba(VERDICT_COLOURS[enc.compliant])
        for gid in (f"cpa_own_{i}", f"cpa_target_{i}", f"cpa_line_{i}"):
            assert to_rgba(_by_gid(fig, gid).get_color()) == want, gid
        assert to_rgba(_by_gid(fig, f"label_{i}").get_color()) == want
        # The highlighted part of the target's track is the encounter's time window.
        track = _by_gid(fig, f"encounter_track_{i}")
        assert to_rgba(track.get_color())[:3] == want[:3]
        assert len(track.get_xdata()) == int(np.sum((episode[0].time >= enc.t_start) & (episode[0].time <= enc.t_end)))


def test_every_track_is_drawn_own_ship_distinct(episode):
    traj, _, fig, _ = episode
    for v in range(traj.n_vessels):
        line = _by_gid(fig, f"track_{v}")
        assert np.allclose(line.get_xdata(), traj.position[:, v, 1] / 1000.0)
        assert np.allclose(line.get_ydata(), traj.position[:, v, 0] / 1000.0)
    own, target = _by_gid(fig, "track_0"), _by_gid(fig, "track_1")
    assert to_rgba(own.get_color()) == to_rgba("black") != to_rgba(target.get_color())
    assert own.get_linewidth() > target.get_linewidth()
    assert fig.axes[0].get_title().splitlines() == ["two targets", "1/2 encounters compliant"]


def test_save_writes_a_png_without_pyplot_figures(episode, tmp_path):
    import matplotlib.pyplot as plt

    traj, score, _, _ = episode
    before = plt.get_fignums()
    path = save_episode_plot(tmp_path / "sub" / "ep.png", traj, score, goal=GOAL)
    assert path.read_bytes()[:8] == PNG
    assert plt.get_fignums() == before  # nothing registered in pyplot's global state
    with pytest.raises(ValueError, match="ax"):
        save_episode_plot(tmp_path / "x.png", traj, score, ax=None)


def test_an_episode_without_encounters_is_drawn(episode):
    traj, _, _, _ = episode
    empty = score_episode(traj.__class__(time=traj.time, position=traj.position[:, :1], heading=traj.heading[:, :1],
                                         course=traj.course[:, :1], speed=traj.speed[:, :1], length=traj.length[:1]))
    fig = plot_episode(traj, empty)
    assert fig.axes[0].get_title().splitlines()[1] == "no scored encounter"
    assert not fig.axes[0].texts


def test_file_names():
    assert episode_plot_name("orca", 3, 7) == "orca_seed3_ep7.png"
    assert episode_plot_name("tesac:run/a b", 0, 1, case=12) == "tesac_run_a_b_seed0_case12_ep1.png"


def _record(controller="orca", seed=0, episode=0, n_encounters=2, n_compliant=1, status="ok"):
    return {"controller": controller, "seed": seed, "episode": episode, "case": None, "status": status,
            "n_encounters": n_encounters, "n_compliant": n_compliant}


def _sample(episode):
    traj, _, _, world = episode
    return {"trajectory": traj, "islands": [], "route": np.array([START, GOAL]), "goal": np.array(GOAL),
            "outcome": "timeout", "colregs_config": world.config.colregs}


def test_plotter_quota_per_controller_and_seed_and_failed_only(episode, tmp_path, monkeypatch):
    drawn = []
    monkeypatch.setattr("sb3_colregs.evaluation.episode_plot.save_episode_plot",
                        lambda path, traj, score, **kw: drawn.append((path.name, score, kw["title"])) or path)
    plotter = EpisodePlotter(tmp_path, per_seed=1, failed_only=True)
    sample = _sample(episode)
    assert plotter(_record(episode=0, n_compliant=2), sample) is None  # all compliant: not wanted
    assert plotter(_record(episode=1, status="error"), sample) is None
    assert plotter(_record(episode=2), sample) == tmp_path / "orca_seed0_ep2.png"
    assert plotter(_record(episode=3), sample) is None  # quota of orca, seed 0 used
    assert plotter(_record(seed=1, episode=0), sample) == tmp_path / "orca_seed1_ep0.png"
    assert plotter(_record(controller="dwa", episode=4), sample) == tmp_path / "dwa_seed0_ep4.png"
    assert [d[0] for d in drawn] == ["orca_seed0_ep2.png", "orca_seed1_ep0.png", "dwa_seed0_ep4.png"]
    # The picture's score is the scorer's result on the sample's trajectory with the env's thresholds.
    assert drawn[0][1].to_dict() == episode[1].to_dict()
    assert drawn[0][2] == "orca, seed 0, episode 2: timeout"
    assert plotter.written == [tmp_path / d[0] for d in drawn] and plotter.errors == []
    with pytest.raises(ValueError, match="per_seed"):
        EpisodePlotter(tmp_path, per_seed=-1)


def test_plotter_reports_errors_and_never_raises(episode, tmp_path):
    blocker = tmp_path / "episodes"
    blocker.write_text("a file where the folder should be")
    messages = []
    plotter = EpisodePlotter(blocker, per_seed=2, on_error=messages.append)
    assert plotter(_record(), _sample(episode)) is None
    assert plotter(_record(episode=1), _sample(episode)) is None
    assert plotter(_record(episode=2), _sample(episode)) is None  # the quota counts failed attempts
    assert len(plotter.errors) == 2 and messages == plotter.errors and plotter.written == []
    assert "orca_seed0_ep0.png" in messages[0] and "not written" in messages[0]


@pytest.mark.parametrize(("argv", "message"), [
    (["--episode-plots", "-1"], "--episode-plots must be >= 0, got -1"),
    (["--episode-plots", "0", "--episode-plots-failed"], "--episode-plots-failed needs --episode-plots"),
])
def test_bad_episode_plot_options_fail_before_any_work(argv, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        evaluate.main(["--controller", "orca", *argv, "--out", str(tmp_path / "out")])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_evaluate_writes_one_picture_per_controller_and_seed(tmp_path):
    out = tmp_path / "out"
    stale = out / "episodes" / "orca_seed9_ep0.png"
    stale.parent.mkdir(parents=True)
    stale.write_bytes(PNG)
    (out / "episodes.jsonl").write_text("")
    code = evaluate.main(["--controller", "orca", "--opt", SHORT, "--episodes", "2", "--seeds", "0", "--out", str(out),
                          "--no-progress", "--episode-plots", "1", "--overwrite"])
    assert code == 0
    assert sorted(p.name for p in (out / "episodes").iterdir()) == ["orca_seed0_ep0.png"]  # the old run's is gone
    assert (out / "episodes" / "orca_seed0_ep0.png").read_bytes()[:8] == PNG
    settings = json.loads((out / "results.json").read_text())["settings"]
    assert settings["episode_plots"] == 1 and settings["episode_plots_failed"] is False


def test_evaluate_keeps_its_results_when_a_picture_fails(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "episodes").write_text("a file where the folder should be")
    code = evaluate.main(["--controller", "orca", "--opt", SHORT, "--episodes", "1", "--seeds", "0", "--out", str(out),
                          "--no-progress", "--episode-plots", "1"])
    assert code == 0
    printed = "".join(capsys.readouterr().out.split())  # rich wraps long lines
    assert "orca_seed0_ep0.pngnotwritten" in printed and "0written,1notwritten" in printed
    doc = json.loads((out / "results.json").read_text())
    assert len(doc["episodes"]) == 1 and doc["episodes"][0]["status"] == "ok"
    assert (out / "metrics.png").read_bytes()[:8] == PNG


def test_no_plots_writes_no_pictures(tmp_path):
    out = tmp_path / "out"
    code = evaluate.main(["--controller", "orca", "--opt", SHORT, "--episodes", "1", "--seeds", "0", "--out", str(out),
                          "--no-progress", "--no-plots", "--episode-plots", "3"])
    assert code == 0 and not (out / "episodes").exists()


def test_rollout_cli_writes_the_episode_picture(tmp_path, monkeypatch):
    from sb3_colregs import rollout

    seen = {}
    real = rollout.save_episode_plot

    def spy(path, trajectory, score, **kwargs):
        seen.update(trajectory=trajectory, score=score, **kwargs)
        return real(path, trajectory, score, **kwargs)

    monkeypatch.setattr(rollout, "save_episode_plot", spy)
    out = tmp_path / "demo"
    result = rollout.run(rollout.build_parser().parse_args(
        ["--scenario", "crossing", "--opt", "route_length=2000", "--seed", "0", "--out", str(out)]))
    png = out / f"{result.spec.name}_seed0.png"
    assert png.read_bytes()[:8] == PNG
    assert seen["score"] is result.compliance and seen["trajectory"] is result.trajectory
    assert result.compliance.n_encounters > 0
    assert seen["outcome"] == result.outcome and tuple(seen["goal"]) == tuple(result.spec.own_ship.goal)
    assert (out / "summary.json").exists() and (out / "scenario.yaml").exists()
