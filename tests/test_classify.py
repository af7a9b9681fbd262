"""Encounter classification against the literal rule of docs/reference/colregs.md, Imazu geometry, the
OS/TS role-swap property and the paper's Table 2 regression."""

from __future__ import annotations

import dataclasses
import json
import math
from importlib import resources

import numpy as np
import pytest

from sb3_colregs.colregs import ColregsConfig, Encounter, classify, contact_angle, cpa, is_give_way, is_stand_on
from sb3_colregs.colregs import relative_bearing as rel_brg
from sb3_colregs.colregs import velocity as vel
from sb3_colregs.units import KNOT, NM

E = Encounter
SWAP = {E.NONE: E.NONE, E.HEAD_ON: E.HEAD_ON, E.CROSSING_GIVE_WAY: E.CROSSING_STAND_ON,
        E.CROSSING_STAND_ON: E.CROSSING_GIVE_WAY, E.OVERTAKING_GIVE_WAY: E.OVERTAKEN_STAND_ON,
        E.OVERTAKEN_STAND_ON: E.OVERTAKING_GIVE_WAY}
WIDE = ColregsConfig(r_colregs=1e7, d_risk=1.0)


def oracle(op, oc, ou, tp, tc, tu, cfg: ColregsConfig) -> int:
    """The rule of docs/reference/colregs.md transcribed literally, in degrees, one target at a time."""
    p = np.asarray(tp) - np.asarray(op)
    v = vel(tc, tu) - vel(oc, ou)
    dcpa, tcpa = cpa(p, v)
    if not (tcpa > 0 and dcpa < cfg.d_risk and np.hypot(*p) < cfg.r_colregs):
        return E.NONE
    b = math.degrees(rel_brg(op, oc, tp))
    a = math.degrees(contact_angle(op, tp, tc))
    bw = b - 360.0 if b > 180.0 else b
    aw = a - 360.0 if a > 180.0 else a
    lo, ho, doubt = math.degrees(cfg.abaft_beam), math.degrees(cfg.theta_ho), math.degrees(cfg.theta_ho_doubt)
    if lo < a < 360 - lo and ou > tu:
        return E.OVERTAKING_GIVE_WAY
    if lo < b < 360 - lo and tu > ou:
        return E.OVERTAKEN_STAND_ON
    if abs(bw) <= ho and abs(aw) <= ho:
        return E.HEAD_ON
    if 0 < b < lo and 360 - lo < a < 360:
        return E.CROSSING_GIVE_WAY
    if 360 - lo < b < 360 and 0 < a < lo:
        return E.CROSSING_STAND_ON
    if abs(bw) <= doubt and abs(aw) <= doubt:  # Rule 14(c): in doubt, assume head-on
        return E.HEAD_ON
    return E.NONE


def test_codes_are_fixed():
    assert [int(e) for e in E] == [0, 1, 2, 3, 4, 5]
    assert [e.name for e in E] == ["NONE", "HEAD_ON", "CROSSING_GIVE_WAY", "CROSSING_STAND_ON",
                                   "OVERTAKING_GIVE_WAY", "OVERTAKEN_STAND_ON"]
    assert [is_give_way(e) for e in E] == [False, True, True, False, True, False]
    assert [is_stand_on(e) for e in E] == [False, False, False, True, False, True]
    np.testing.assert_array_equal(is_give_way(np.array([1, 3])), [True, False])


def test_config_defaults_and_presets():
    c = ColregsConfig()
    assert c == ColregsConfig.small_craft()
    assert (c.r_min, c.r_nm, c.r_col) == (100.0, 50.0, 30.0)
    assert (c.stage2_range, c.stage3_range, c.stage4_range, c.r_colregs) == (2500.0, 1100.0, 200.0, 2500.0)
    assert math.degrees(c.theta_ho) == pytest.approx(12.0) and math.degrees(c.abaft_beam) == pytest.approx(112.5)
    assert math.degrees(c.theta_ho_doubt) == pytest.approx(30.0) and c.course_filter_window == 10.0
    assert math.degrees(c.stand_on_course_tol) == pytest.approx(2.0) and c.stand_on_speed_tol == 0.2
    s = ColregsConfig.ship_scale()
    assert (s.r_min, s.r_nm, s.r_col) == (1000.0, 800.0, 200.0)
    assert (s.stage2_range, s.stage3_range, s.stage4_range) == (7000.0, 3000.0, 400.0)


def test_effective_distances_size_margin():
    c = ColregsConfig()
    # Two 8 m boats: (8+8)/2 = 8 m < R_col, no margin.
    assert [float(x) for x in c.effective_distances(8.0, 8.0)] == [30.0, 50.0, 100.0]
    # Two 160.93 m Mariners: hulls touch at 160.93 m between centres, margin 130.93 m.
    r_col, r_nm, r_min = c.effective_distances(160.93, np.array([160.93, 2.0]))
    np.testing.assert_allclose(r_col, [160.93, 81.465])  # (160.93 + 2)/2 = 81.465 > 30
    np.testing.assert_allclose(r_nm, [180.93, 101.465])
    np.testing.assert_allclose(r_min, [230.93, 151.465])


@pytest.mark.parametrize("field, bad", [
    ("theta_ho", 0.0), ("theta_ho", 1.0), ("theta_ho_doubt", 0.1), ("theta_ho_doubt", 1.0), ("abaft_beam", 1.0),
    ("d_risk", -1.0), ("r_colregs", 0.0),
    ("r_col", 60.0), ("r_nm", 120.0), ("r_min", 40.0), ("stage4_range", 2000.0), ("stage3_range", 3000.0),
    ("stage2_range", 1000.0), ("rule8_course_change", 4.0), ("rule8_speed_reduction", 1.5),
    ("detect_course", 1.0), ("detect_speed", 0.0), ("stand_on_course_tol", -0.1), ("stand_on_speed_tol", 0.0),
    ("head_on_starboard_min", 2.0), ("head_on_port_max", -0.1), ("crossing_fail_alpha_min", 3.0),
    ("crossing_fail_alpha_max", 4.0), ("overtaking_fail_alpha", 0.0), ("clear_factor", 0.5),
    ("latch_hysteresis", -0.1), ("course_filter_window", -1.0), ("d_risk", float("nan")), ("r_min", True),
    ("r_min", "100"),
])
def test_config_validation_names_field(field, bad):
    with pytest.raises(ValueError, match=field):
        ColregsConfig(**{field: bad})
    with pytest.raises(dataclasses.FrozenInstanceError):
        ColregsConfig().r_min = 5.0  # type: ignore[misc]


def test_hand_built_sectors_and_gate():
    o = np.zeros(2)
    # Reciprocal courses, TS 1 km ahead: head-on.
    assert classify(o, 0.0, 5.0, [[1000.0, 0.0]], [math.pi], [5.0])[0] == E.HEAD_ON
    # TS 1 km east heading 315° toward the point 1 km north of the OS, both arriving after 200 s:
    # β = 90°, α = 270° + 45° = 315° -> crossing from starboard, give-way.
    t = np.array([[0.0, 1000.0]])
    assert classify(o, 0.0, 5.0, t, [-math.pi / 4], [5.0 * math.sqrt(2)])[0] == E.CROSSING_GIVE_WAY
    # Mirror: TS from port heading 045° is crossing stand-on.
    assert classify(o, 0.0, 5.0, -t, [math.pi / 4], [5.0 * math.sqrt(2)])[0] == E.CROSSING_STAND_ON
    # Slower ship ahead on the same track: OS overtaking.
    assert classify(o, 0.0, 5.0, [[500.0, 0.0]], [0.0], [2.0])[0] == E.OVERTAKING_GIVE_WAY
    # Gate: opening (TS ahead, faster, same course) -> none.
    assert classify(o, 0.0, 5.0, [[500.0, 0.0]], [0.0], [8.0])[0] == E.NONE
    # Gate: DCPA 600 m > d_risk 500 m (reciprocal, offset 600 m) -> none.
    assert classify(o, 0.0, 5.0, [[1000.0, 600.0]], [math.pi], [5.0])[0] == E.NONE
    # Gate: range 3 km > r_colregs 2.5 km -> none; admitted with a larger r_colregs.
    assert classify(o, 0.0, 5.0, [[3000.0, 0.0]], [math.pi], [5.0])[0] == E.NONE
    assert classify(o, 0.0, 5.0, [[3000.0, 0.0]], [math.pi], [5.0], ColregsConfig(r_colregs=4000.0))[0] == E.HEAD_ON
    # Equal speeds, no relative motion: TCPA 0, not closing -> none.
    assert classify(o, 0.0, 5.0, [[300.0, 0.0]], [0.0], [5.0])[0] == E.NONE


def test_faster_ship_from_astern_is_overtaken_stand_on():
    """Regression for the paper's Table 2 (stand-on at 112.5° < β < 247.5° is the stern sector)."""
    o = np.zeros(2)
    # Dead astern, same course, faster.
    assert classify(o, 0.0, 5.0, [[-500.0, 0.0]], [0.0], [8.0])[0] == E.OVERTAKEN_STAND_ON
    # Port quarter (β = 200°) and starboard quarter (β = 150°), converging on the OS track: still
    # being overtaken, never a crossing role.
    for brg in (200.0, 150.0):
        p = 600.0 * np.array([math.cos(math.radians(brg)), math.sin(math.radians(brg))])
        # Aim the TS at the point 300 m ahead of the OS, reached by both at the same time.
        meet = np.array([300.0, 0.0])
        t_meet = 300.0 / 5.0
        d = meet - p
        code = classify(o, 0.0, 5.0, p[None], [math.atan2(d[1], d[0])], [np.hypot(*d) / t_meet])[0]
        assert code == E.OVERTAKEN_STAND_ON


def _near_reciprocal(beta_deg: float, alpha_deg: float, rng_m: float, u: float = 5.0):
    """OS at the origin heading 000° at ``u``; TS at range ``rng_m`` on relative bearing β, heading so that
    it sees the OS at contact angle α (χ_TS = β + 180° − α), also at ``u``."""
    b = math.radians(beta_deg)
    tp = rng_m * np.array([[math.cos(b), math.sin(b)]])
    tc = math.radians(beta_deg + 180.0 - alpha_deg)
    return tp, tc


def test_rule_14c_near_reciprocal_is_head_on():
    # The audit's geometry: β 341–348°, α 351–356°, DCPA 416–563 m; both ships see each other on the port bow,
    # courses 9°–17° from reciprocal. Hand DCPA of the middle case: β = 345°, α = 354° (χ_TS = 171°), range
    # 1500 m, both 5 m/s: p = 1500 (cos −15°, sin −15°) = (1448.89, −388.23), v = 5 (cos 171° − 1, sin 171°) =
    # (−9.9384, 0.7822); DCPA = |p × v|/|v| = |1448.89·0.7822 − (−388.23)(−9.9384)|/9.9692 = 2725.1/9.9692
    # = 273.35 m.
    o = np.zeros(2)
    no_doubt = ColregsConfig(theta_ho_doubt=math.radians(12.0))
    # (β = 348° itself is β̃ = −12°, the inclusive edge of the clear head-on case.)
    for beta, alpha in [(341.0, 351.0), (345.0, 354.0), (347.5, 356.0)]:
        tp, tc = _near_reciprocal(beta, alpha, 1500.0)
        dcpa, tcpa = cpa(tp, vel(tc, 5.0) - vel(0.0, 5.0))
        assert tcpa[0] > 0 and dcpa[0] < 500.0
        assert classify(o, 0.0, 5.0, tp, [tc], [5.0])[0] == E.HEAD_ON, (beta, alpha)
        assert classify(o, 0.0, 5.0, tp, [tc], [5.0], no_doubt)[0] == E.NONE  # the clear cases leave it out
    tp, tc = _near_reciprocal(345.0, 354.0, 1500.0)
    assert cpa(tp, vel(tc, 5.0) - vel(0.0, 5.0))[0][0] == pytest.approx(273.35, abs=0.01)
    # A DCPA of ~440 m: the same angles at 2400 m range (hand: 273.35·2400/1500 = 437.4 m).
    tp, tc = _near_reciprocal(345.0, 354.0, 2400.0)
    assert cpa(tp, vel(tc, 5.0) - vel(0.0, 5.0))[0][0] == pytest.approx(437.37, abs=0.01)
    assert classify(o, 0.0, 5.0, tp, [tc], [5.0])[0] == E.HEAD_ON
    # Mirror: starboard-to-starboard near-reciprocal (β 15°, α 6°) is head-on in doubt too.
    tp, tc = _near_reciprocal(15.0, 6.0, 1500.0)
    assert classify(o, 0.0, 5.0, tp, [tc], [5.0])[0] == E.HEAD_ON
    # Band edges (inclusive, like θ_HO): β̃ = −30° in, −31° out.
    assert classify(o, 0.0, 5.0, *_pair(*_near_reciprocal(330.0, 355.0, 1000.0)))[0] == E.HEAD_ON
    assert classify(o, 0.0, 5.0, *_pair(*_near_reciprocal(329.0, 355.0, 1000.0)))[0] == E.NONE
    # The band never takes a target that a clear case claims: β 20°, α 340° is a crossing (give-way).
    assert classify(o, 0.0, 5.0, *_pair(*_near_reciprocal(20.0, 340.0, 1000.0)))[0] == E.CROSSING_GIVE_WAY


def _pair(tp, tc):
    return tp, [tc], [5.0]


def test_rule_14c_band_keeps_role_swap_symmetry():
    # Near-reciprocal passings on random geometry: the doubt band is symmetric in β and α, so swapping the
    # ships keeps HEAD_ON (and every other role swaps as before).
    rng = np.random.default_rng(7)
    n = 4000
    op = rng.uniform(-50, 50, size=(n, 2))
    oc = rng.uniform(-math.pi, math.pi, n)
    ou = rng.uniform(1.0, 8.0, n)
    brg = oc + np.radians(rng.uniform(-35, 35, n))
    tp = op + rng.uniform(300, 2400, n)[:, None] * np.stack([np.cos(brg), np.sin(brg)], -1)
    tc = brg + math.pi - np.radians(rng.uniform(-35, 35, n))
    tu = rng.uniform(1.0, 8.0, n)
    fwd = classify(op, oc, ou, tp[:, None], tc[:, None], tu[:, None])[:, 0]
    back = classify(tp, tc, tu, op[:, None], oc[:, None], ou[:, None])[:, 0]
    np.testing.assert_array_equal(back, [SWAP[E(int(c))] for c in fwd])
    b = np.degrees(np.asarray(rel_brg(op, oc, tp)))
    a = np.degrees(np.asarray(contact_angle(op, tp, tc)))
    bw, aw = (b + 180) % 360 - 180, (a + 180) % 360 - 180
    in_band = (np.maximum(np.abs(bw), np.abs(aw)) > 12.0) & (np.maximum(np.abs(bw), np.abs(aw)) <= 30.0)
    same_side = np.sign(bw) == np.sign(aw)
    assert np.count_nonzero((fwd == E.HEAD_ON) & in_band & same_side) > 50  # the band is exercised


def _random_collision_pairs(n: int, rng: np.random.Generator):
    """Pick a CPA point and time, back-propagate both ships from it: DCPA = 0, TCPA = t*."""
    c = rng.uniform(-5000, 5000, size=(n, 2))
    t_star = rng.uniform(30.0, 900.0, size=n)
    oc, tc = rng.uniform(-math.pi, math.pi, n), rng.uniform(-math.pi, math.pi, n)
    ou, tu = rng.uniform(0.5, 12.0, n), rng.uniform(0.5, 12.0, n)
    op = c - vel(oc, ou) * t_star[:, None]
    tp = c - vel(tc, tu) * t_star[:, None]
    return op, oc, ou, tp, tc, tu


def test_role_swap_property_on_random_collision_courses():
    rng = np.random.default_rng(2024)
    op, oc, ou, tp, tc, tu = _random_collision_pairs(5000, rng)
    # Vectorised over the leading axis with one target per own ship.
    fwd = classify(op, oc, ou, tp[:, None], tc[:, None], tu[:, None], WIDE)[:, 0]
    back = classify(tp, tc, tu, op[:, None], oc[:, None], ou[:, None], WIDE)[:, 0]
    assert np.all(fwd != E.NONE), "every collision-course pair must get a role"
    np.testing.assert_array_equal(back, [SWAP[E(int(c))] for c in fwd])
    counts = np.bincount(fwd, minlength=6)
    assert np.all(counts[1:] > 0), counts  # every role occurs in the sample


def test_matches_literal_rule_on_random_geometries():
    rng = np.random.default_rng(99)
    cfg = ColregsConfig(d_risk=800.0, r_colregs=3000.0)
    n = 1500
    op = rng.uniform(-100, 100, size=(n, 2))
    oc = rng.uniform(-math.pi, math.pi, n)
    ou = rng.choice([0.0, 3.0, 6.0], n)
    tp = op + rng.uniform(-3500, 3500, size=(n, 2))
    tc = rng.uniform(-4 * math.pi, 4 * math.pi, n)  # unwrapped courses must work too
    tu = rng.choice([0.0, 3.0, 6.0, 9.0], n)  # ties exercise the strict speed comparisons
    got = classify(op, oc, ou, tp[:, None], tc[:, None], tu[:, None], cfg)[:, 0]
    exp = [oracle(op[i], oc[i], ou[i], tp[i], tc[i], tu[i], cfg) for i in range(n)]
    np.testing.assert_array_equal(got, exp)
    assert len(set(exp)) == 6
    # The scalar fast path agrees with the vectorised path.
    for i in range(0, n, 50):
        assert classify(op[i], float(oc[i]), float(ou[i]), tp[i][None], tc[i:i + 1], tu[i:i + 1], cfg)[0] == got[i]


def test_returns_plain_int8_array():
    out = classify(np.zeros(2), 0.0, 5.0, np.array([[1000.0, 0.0]] * 4), np.full(4, math.pi), np.full(4, 5.0))
    assert out.dtype == np.int8 and out.shape == (4,)


IMAZU_NAME = {"NONE": E.NONE, "HEAD_ON": E.HEAD_ON, "CR_GIVEWAY": E.CROSSING_GIVE_WAY,
              "CR_STANDON": E.CROSSING_STAND_ON, "OT_GIVEWAY": E.OVERTAKING_GIVE_WAY,
              "OT_STANDON": E.OVERTAKEN_STAND_ON}


def _imazu():
    data = json.loads(resources.files("sb3_colregs").joinpath("data/imazu.json").read_text())
    own = data["conventions"]["own_ship"]
    op = np.array([own["north_nm"], own["east_nm"]]) * NM
    return data, op, math.radians(own["course_deg"]), own["speed_kn"] * KNOT


def test_imazu_roles_match_file_and_geometry():
    data, op, oc, ou = _imazu()
    cfg = ColregsConfig(r_colregs=25 * NM)  # the 12 nm head-on start lies outside the small-craft range
    assert len(data["cases"]) == 22
    for case in data["cases"]:
        tps = np.array([[t["north_nm"], t["east_nm"]] for t in case["targets"]]) * NM
        tcs = np.radians([t["course_deg"] for t in case["targets"]])
        tus = np.array([t["speed_kn"] for t in case["targets"]]) * KNOT
        got = classify(op, oc, ou, tps, tcs, tus, cfg)
        exp = [IMAZU_NAME[t["derived_encounter_proposed_rules"]] for t in case["targets"]]
        assert list(got) == exp, f"case {case['case']}"
        dcpa, tcpa = cpa(tps - op, vel(tcs, tus) - vel(oc, ou))
        # Positions are tabulated to 1e-3 nm, so DCPA is 0 to within a few metres, TCPA 30 min.
        assert np.all(dcpa < 10.0), case["case"]
        np.testing.assert_allclose(tcpa, 1800.0, atol=2.0)
        np.testing.assert_allclose(np.degrees(rel_brg(op, oc, tps)),
                                   [t["derived_rel_bearing_deg"] for t in case["targets"]], atol=0.06)
        alpha = np.degrees(contact_angle(op, tps, tcs))
        np.testing.assert_allclose(alpha, [t["derived_contact_angle_deg"] for t in case["targets"]], atol=0.06)


def _imazu_case(n: int):
    data, op, oc, ou = _imazu()
    case = data["cases"][n - 1]
    assert case["case"] == n
    tps = np.array([[t["north_nm"], t["east_nm"]] for t in case["targets"]]) * NM
    tcs = np.radians([t["course_deg"] for t in case["targets"]])
    tus = np.array([t["speed_kn"] for t in case["targets"]]) * KNOT
    return classify(op, oc, ou, tps, tcs, tus, ColregsConfig(r_colregs=25 * NM))


def test_imazu_hand_reasoning():
    # Case 1: TS 12 nm dead ahead on the reciprocal course: β = 0°, α = 0°, both within θ_HO -> head-on.
    assert list(_imazu_case(1)) == [E.HEAD_ON]
    # Case 2: TS at (0, +6) nm heading 270°, OS at (−6, 0) heading 000°. OS->TS = (6, 6) nm: bearing 45°,
    # so β = 45° (starboard bow). TS->OS = (−6, −6): bearing 225°, α = 225° − 270° = −45° = 315°
    # (OS on the TS port bow) -> crossing, TS on our starboard side: give-way (Rule 15).
    assert list(_imazu_case(2)) == [E.CROSSING_GIVE_WAY]
    # Case 3: TS 1.8 nm dead ahead on the same course at 8.4 kn < 12 kn: α = 180° (we are dead astern
    # of it) and we are faster -> overtaking give-way (Rule 13).
    assert list(_imazu_case(3)) == [E.OVERTAKING_GIVE_WAY]
    # Case 4: TS at (−4.243, −4.243) nm heading 045°. OS->TS = (1.757, −4.243): bearing −67.5°, β = 292.5°
    # (port bow). TS->OS = (−1.757, 4.243): bearing 112.5°, α = 112.5° − 45° = 67.5° -> stand-on (Rule 17).
    assert list(_imazu_case(4)) == [E.CROSSING_STAND_ON]
    # Case 11: ts1 from due west heading 090° (β = 315°, α = 45°) -> stand-on; ts2 at (−5.196, 3.0)
    # heading 330°: OS->TS = (0.804, 3.0), bearing 75°; TS->OS bearing 255°, α = 255° − 330° = −75° -> give-way.
    assert list(_imazu_case(11)) == [E.CROSSING_STAND_ON, E.CROSSING_GIVE_WAY]


# ---------------------------------------------------------------- role tracker (Rule 13(d) latch)
from sb3_colregs.colregs import RoleTracker, latch_intervals  # noqa: E402


def _step_tracker(tracker: RoleTracker, op, oc, ou, tp, tc, tu) -> np.ndarray:
    return np.stack([tracker.update(op[t], oc[t], ou[t], tp[t], tc[t], tu[t]) for t in range(op.shape[0])])


def _headon_with_turn(turn_deg: float):
    """OS north 5 m/s from the origin, TS 2 km ahead southbound 5 m/s; at t = 100 s the OS jumps to
    course `turn_deg` (piecewise straight, 1 s samples)."""
    t = np.arange(0.0, 400.0)
    oc = np.where(t < 100, 0.0, math.radians(turn_deg))
    ou = np.full_like(t, 5.0)
    leg = np.clip(t - 100.0, 0.0, None)
    op = np.stack([5.0 * np.minimum(t, 100.0) + 5.0 * leg * math.cos(oc[-1]), 5.0 * leg * math.sin(oc[-1])], -1)
    tp = np.stack([2000.0 - 5.0 * t, np.zeros_like(t)], -1)[:, None]
    tc = np.full((t.size, 1), math.pi)
    tu = np.full((t.size, 1), 5.0)
    return t, op, oc, ou, tp, tc, tu


def test_tracker_keeps_role_until_past_and_clear():
    _, op, oc, ou, tp, tc, tu = _headon_with_turn(60.0)
    tracker = RoleTracker(1)
    roles = _step_tracker(tracker, op, oc, ou, tp, tc, tu)[:, 0]
    raw = classify(op, oc, ou, tp, tc, tu)[:, 0]
    assert roles[0] == E.HEAD_ON
    # After the 60° starboard turn the stateless rule no longer says head-on, the latch does.
    assert np.any((raw != E.HEAD_ON) & (roles == E.HEAD_ON))
    released = np.flatnonzero(roles == E.NONE)
    assert released.size > 0
    t_rel = released[0]
    assert np.all(roles[:t_rel] == E.HEAD_ON) and np.all(roles[t_rel:] == E.NONE)
    # Release happens at the first sample that is past (p·v ≥ 0) and beyond 2·R_min = 200 m (hand check).
    p = tp[:, 0] - op
    v = 5.0 * np.stack([np.cos(tc[:, 0]) - np.cos(oc), np.sin(tc[:, 0]) - np.sin(oc)], -1)
    past_clear = (np.sum(p * v, -1) >= 0) & (np.hypot(p[:, 0], p[:, 1]) > 200.0)
    assert t_rel == np.flatnonzero(past_clear)[0]
    assert tracker.exit_range[0] == pytest.approx(200.0)


def test_tracker_no_thrash_near_exit_boundary():
    # A target abeam at ~300 m with a jittering course: TCPA changes sign every few steps and the
    # stateless rule flips between a role and none. The latch must not re-enter after release.
    rng = np.random.default_rng(5)
    n = 300
    t = np.arange(n, dtype=float)
    op = np.stack([5.0 * t, np.zeros(n)], -1)
    oc = np.zeros(n)
    ou = np.full(n, 5.0)
    tp = np.stack([5.0 * t + rng.normal(0, 2.0, n), 300.0 + rng.normal(0, 2.0, n)], -1)[:, None]
    tc = rng.normal(0.0, 0.3, (n, 1))
    tu = 5.0 + rng.normal(0.0, 0.3, (n, 1))
    raw = classify(op, oc, ou, tp, tc, tu)[:, 0]
    roles = _step_tracker(RoleTracker(1), op, oc, ou, tp, tc, tu)[:, 0]
    assert np.count_nonzero(np.diff(raw != 0)) > 10  # the stateless rule thrashes
    starts = np.flatnonzero(np.diff(np.r_[0, (roles != 0).astype(int)]) == 1)
    assert starts.size == 1  # one latch, one release, never re-latched inside the re-arm range
    assert len(set(roles[roles != 0])) == 1


def test_tracker_rearms_after_leaving_and_matches_offline_twin():
    cfg = ColregsConfig()
    r_rearm = cfg.r_colregs * (1 + cfg.latch_hysteresis)
    # Synthetic stateless stream for one target: a role while approaching, past and clear,
    # role flicker while still close (ignored), out beyond r_rearm, back in with a new role.
    codes = np.array([0, 2, 2, 3, 0, 2, 2, 0, 0, 0, 5, 5, 0], dtype=np.int8)
    past = np.array([0, 0, 0, 0, 1, 1, 0, 1, 1, 1, 0, 0, 1], dtype=bool)
    rng = np.array([2600, 2400, 900, 300, 250, 260, 240, 2700, 2800, 2600, 2400, 800, 900.0])
    got = latch_intervals(codes, past, rng, 200.0, r_rearm)
    # Latched at 1 (give-way), released at 4 (past, 250 m > 200 m; the flicker to stand-on at 3 is
    # ignored), cleared until 8 (2800 m > 2750 m, while 2700 m at 7 is not enough), re-latched at 10
    # (being overtaken), released at 12 (past, 900 m).
    assert got == [(1, 4, 2), (10, 12, 5)]
    # The stepping tracker gives the same latched stream as the offline twin on random kinematics.
    from sb3_colregs.colregs.encounters import _classify_core
    rs = np.random.default_rng(11)
    n_latched = 0
    for _ in range(5):
        n, m = 400, 3
        oc = np.cumsum(rs.normal(0, 0.05, n))
        ou = np.full(n, 5.0)
        op = np.cumsum(np.stack([ou * np.cos(oc), ou * np.sin(oc)], -1), 0)
        p0 = rs.uniform(-2500, 2500, (m, 2))
        aim = np.arctan2(-p0[:, 1], -p0[:, 0]) + rs.normal(0, 0.3, m)  # roughly towards the OS
        tc = np.cumsum(rs.normal(0, 0.05, (n, m)), 0) + aim
        tu = np.full((n, m), 1.0) * rs.uniform(2, 8, m)
        tp = np.cumsum(np.stack([tu * np.cos(tc), tu * np.sin(tc)], -1), 0) + p0
        roles = _step_tracker(RoleTracker(m, cfg), op, oc, ou, tp, tc, tu)
        c, pv, r = _classify_core(op, oc, ou, tp, tc, tu, cfg)
        for k in range(m):
            expect = np.zeros(n, dtype=np.int8)
            for a, b, role in latch_intervals(c[:, k], pv[:, k] >= 0, r[:, k], 200.0, r_rearm):
                expect[a:b] = role
            np.testing.assert_array_equal(roles[:, k], expect)
        n_latched += int(np.count_nonzero(roles))
    assert n_latched > 100


def test_tracker_reset_and_shape_check():
    tr = RoleTracker(2, own_length=160.93, ts_length=[160.93, 2.0])
    np.testing.assert_allclose(tr.exit_range, [2 * 230.93, 2 * 151.465])
    with pytest.raises(ValueError, match="targets"):
        tr.update(np.zeros(2), 0.0, 1.0, np.zeros((3, 2)), np.zeros(3), np.zeros(3))
    tr.reset(3)
    assert tr.roles.shape == (3,) and not tr.latched.any()
