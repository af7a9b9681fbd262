"""Property-based tests (Hypothesis) of ``sb3_colregs.colregs.cpa`` and ``classify`` (issue "Nothing lost").

CPA against independent values: the closed form in exact rational arithmetic (``fractions.Fraction``) and the
minimum of the relative distance sampled densely over t >= 0 (tolerance from the sampling step); invariance under
translation and rotation; exact symmetries (swapping the ships, power-of-two scalings); TCPA = 0 and DCPA = range
without relative motion. Classification on random encounters built backwards from a chosen CPA: the rule of
``docs/reference/colregs.md`` transcribed here in degrees, role-swap symmetry (give-way <-> stand-on, head-on kept),
invariance under rotating the whole picture, and NONE when opening, without relative motion, outside r_colregs or
with DCPA >= d_risk. Geometries within 1e-6° of a sector edge are left out: there the angles' last bits decide and
no symmetry can be exact. Deterministic: ``derandomize=True``, no example database.
"""

from __future__ import annotations

import math
from decimal import Decimal, localcontext
from fractions import Fraction

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from sb3_colregs.colregs import ColregsConfig, Encounter, classify, cpa
from sb3_colregs.colregs.encounters import SWAPPED

PROPS = settings(derandomize=True, database=None, deadline=None, print_blob=False, max_examples=150,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
CFG = ColregsConfig()
E = Encounter

position = st.floats(-1e5, 1e5)
# m/s; exact zeros, and nothing below 1e-9 m/s: under 1.5e-154 m/s |v|² underflows to 0 and cpa reports "no relative
# motion" (a closed form of a motion of a metre in 10¹⁴⁵ years; the rounding residue of equal velocities is ~1e-16)
component = st.one_of(st.just(0.0), st.floats(-50.0, -1e-9), st.floats(1e-9, 50.0))
vector = st.tuples(position, position)
velocity = st.tuples(component, component)


def _sqrt(x: Fraction) -> float:
    """√x of an exact rational, to 60 digits before the one rounding to float (no underflow: 1e-204² is fine)."""
    with localcontext() as ctx:
        ctx.prec = 60
        return float((Decimal(x.numerator) / Decimal(x.denominator)).sqrt())


def _exact_cpa(p: tuple[float, float], v: tuple[float, float]) -> tuple[float, float]:
    """(DCPA, TCPA) of the closed form, in exact rational arithmetic, rounded once at the end."""
    pn, pe, vn, ve = (Fraction(x) for x in (*p, *v))
    vv = vn * vn + ve * ve
    pp = pn * pn + pe * pe
    if vv == 0:
        return _sqrt(pp), 0.0
    pv = pn * vn + pe * ve
    return _sqrt(pp - pv * pv / vv), float(-pv / vv)


def _tolerances(p, v) -> tuple[float, float]:
    """Rounding bounds of the float formulas: DCPA to ~|p|·ε, TCPA to ~|p|/|v|·ε."""
    r, s = math.hypot(*p), math.hypot(*v)
    return 1e-14 * r + 1e-300, (1e-14 * r / s + 1e-300) if s > 0 else 0.0


def _cpa(p, v) -> tuple[float, float]:
    d, t = cpa(np.array(p), np.array(v))
    return float(d), float(t)


@PROPS
@given(p=vector, v=velocity)
def test_cpa_is_the_exact_closed_form(p, v):
    dcpa, tcpa = _cpa(p, v)
    exact_d, exact_t = _exact_cpa(p, v)
    tol_d, tol_t = _tolerances(p, v)
    assert dcpa >= 0.0
    assert abs(dcpa - exact_d) <= tol_d + 1e-15 * exact_d
    assert abs(tcpa - exact_t) <= tol_t + 1e-15 * abs(exact_t)
    if tcpa >= 0.0:
        assert dcpa <= math.hypot(*p) * (1.0 + 1e-15) + tol_d  # the closest point is no farther than now


@PROPS
@given(p=vector, v=velocity)
def test_dcpa_is_the_minimum_of_the_sampled_distance_over_future_times(p, v):
    dcpa, tcpa = _cpa(p, v)
    r, s = math.hypot(*p), math.hypot(*v)
    horizon = 2.0 * r / s + 1.0 if s > 0 else 1.0  # |t*| <= |p|/|v|: the minimum lies inside
    n = 4001
    t = np.linspace(0.0, horizon, n)
    sampled = np.hypot(p[0] + v[0] * t, p[1] + v[1] * t)
    expected = dcpa if tcpa >= 0.0 else r  # opening: the closest future point is now
    half_step = 0.5 * s * horizon / (n - 1)  # the nearest sample is at most half a step from t*
    tol = 1e-13 * (r + s * horizon) + 1e-300
    assert expected - tol <= sampled.min() <= math.hypot(expected, half_step) + tol
    if tcpa >= 0.0:  # and the distance at TCPA is DCPA
        assert abs(math.hypot(p[0] + v[0] * tcpa, p[1] + v[1] * tcpa) - dcpa) <= 1e-13 * (r + s * tcpa) + 1e-300


@PROPS
@given(own=vector, target=vector, shift=vector, v=velocity, phi=st.floats(-4 * math.pi, 4 * math.pi))
def test_cpa_is_invariant_under_translation_and_rotation(own, target, shift, v, phi):
    p = (target[0] - own[0], target[1] - own[1])
    d0, t0 = _cpa(p, v)
    r, s = math.hypot(*p), math.hypot(*v)
    # Translation: the relative position from shifted absolute positions (rounded differently).
    moved = ((target[0] + shift[0]) - (own[0] + shift[0]), (target[1] + shift[1]) - (own[1] + shift[1]))
    dp = math.hypot(moved[0] - p[0], moved[1] - p[1])
    d1, t1 = _cpa(moved, v)
    tol_d, tol_t = _tolerances(p, v)
    assert abs(d1 - d0) <= dp + 2 * tol_d
    if s > 0:
        assert abs(t1 - t0) <= dp / s + 2 * tol_t
    else:
        assert t1 == t0 == 0.0
    # Rotation of both vectors by phi.
    c, sn = math.cos(phi), math.sin(phi)
    d2, t2 = _cpa((c * p[0] - sn * p[1], sn * p[0] + c * p[1]), (c * v[0] - sn * v[1], sn * v[0] + c * v[1]))
    assert abs(d2 - d0) <= 1e-14 * (r + s * abs(t0)) + 2 * tol_d
    if s > 0:
        assert abs(t2 - t0) <= 1e-14 * (r / s + abs(t0)) + 2 * tol_t
    else:
        assert t2 == 0.0


tame = st.one_of(st.just(0.0), st.floats(1e-6, 1e5), st.floats(-1e5, -1e-6))  # no underflow when scaled


@PROPS
@given(p=vector, v=velocity, q=st.tuples(tame, tame), w=st.tuples(tame, tame), k=st.integers(-20, 20),
       j=st.integers(-20, 20))
def test_cpa_exact_symmetries(p, v, q, w, k, j):
    # Swapping own and target ship negates both vectors: the same CPA, bit for bit.
    assert _cpa((-p[0], -p[1]), (-v[0], -v[1])) == _cpa(p, v)
    # Powers of two scale exactly: DCPA with the positions, TCPA with positions over velocities.
    d, t = _cpa(q, w)
    a, b = 2.0**k, 2.0**j
    scaled = _cpa((a * q[0], a * q[1]), (b * w[0], b * w[1]))
    assert scaled == ((a * d, a / b * t) if w != (0.0, 0.0) else (a * d, 0.0))


@PROPS
@given(p=vector, course=st.floats(-10.0, 10.0), speed=st.floats(0.0, 20.0), signs=st.sampled_from([1.0, -1.0]))
def test_no_relative_motion_gives_tcpa_zero_and_dcpa_range(p, course, speed, signs):
    v_own = np.array([speed * math.cos(course), speed * math.sin(course)])
    exact = _exact_cpa(p, (0.0, 0.0))[0]
    for v in (v_own - v_own, np.array([0.0, -0.0]) * signs):
        d, t = _cpa(p, v)
        # TCPA = 0 and DCPA = the range as the world computes it (np.hypot), within an ulp of the exact range.
        assert t == 0.0 and d == float(np.hypot(*p)) and abs(d - exact) <= math.ulp(exact)


@PROPS
@given(pairs=st.lists(st.tuples(vector, velocity), min_size=1, max_size=6))
def test_cpa_broadcasts_like_one_call_per_pair(pairs):
    p = np.array([q for q, _ in pairs])
    v = np.array([w for _, w in pairs])
    d, t = cpa(p, v)
    assert d.shape == t.shape == (len(pairs),)
    assert [(float(a), float(b)) for a, b in zip(d, t)] == [_cpa(q, w) for q, w in pairs]
    d1, t1 = cpa(p[:, None, :], v[None, :, :])  # (n, 1, 2) with (1, n, 2) -> (n, n)
    assert d1.shape == (len(pairs), len(pairs)) and d1[0, 0] == d[0] and t1[0, 0] == t[0]


# ----------------------------------------------------------------------------- classification
EDGES_DEG = (0.0, 12.0, 30.0, 112.5, 247.5, 330.0, 348.0, 360.0)
speeds = st.one_of(st.floats(0.0, 15.0), st.sampled_from([0.0, 3.0, 5.0, 8.0]))  # ties exercise U_OS = U_TS
courses = st.floats(-4 * math.pi, 4 * math.pi)  # unwrapped courses are legal


def _angles(op, oc, tp, tc) -> tuple[float, float]:
    """(β, α) in degrees [0, 360): target bearing from the own bow, own bearing from the target bow."""
    theta = math.atan2(tp[1] - op[1], tp[0] - op[0])
    beta = math.degrees((theta - oc) % (2 * math.pi)) % 360.0
    alpha = math.degrees((theta + math.pi - tc) % (2 * math.pi)) % 360.0
    return beta, alpha


def _clear_of_edges(*angles: float) -> bool:
    return all(min(abs(a - e) for e in EDGES_DEG) > 1e-6 for a in angles)


def _literal_rule(beta: float, alpha: float, ou: float, tu: float) -> int:
    """docs/reference/colregs.md, "Encounter classification", first match wins (gate open), in degrees."""
    bw = beta - 360.0 if beta > 180.0 else beta
    aw = alpha - 360.0 if alpha > 180.0 else alpha
    if 112.5 < alpha < 247.5 and ou > tu:
        return E.OVERTAKING_GIVE_WAY
    if 112.5 < beta < 247.5 and tu > ou:
        return E.OVERTAKEN_STAND_ON
    if abs(bw) <= 12.0 and abs(aw) <= 12.0:
        return E.HEAD_ON
    if 0.0 < beta < 112.5 and 247.5 < alpha < 360.0:
        return E.CROSSING_GIVE_WAY
    if 247.5 < beta < 360.0 and 0.0 < alpha < 112.5:
        return E.CROSSING_STAND_ON
    if abs(bw) <= 30.0 and abs(aw) <= 30.0:
        return E.HEAD_ON  # Rule 14(c)
    return E.NONE


@st.composite
def encounters(draw, along: st.SearchStrategy, miss_frac: st.SearchStrategy):
    """(op, oc, ou, tp, tc, tu) built backwards from the CPA: the target passes miss_frac·d_risk across the relative
    track after ``along`` metres of relative motion (along < 0: the CPA is past). The range now is
    hypot(miss, along)."""
    op = draw(st.tuples(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4)))
    oc, tc, ou, tu = draw(courses), draw(courses), draw(speeds), draw(speeds)
    wn, we = tu * math.cos(tc) - ou * math.cos(oc), tu * math.sin(tc) - ou * math.sin(oc)
    w = math.hypot(wn, we)
    assume(w > 0.05)
    m, t = draw(miss_frac) * CFG.d_risk, draw(along) / w
    pn, pe = -m * we / w - wn * t, m * wn / w - we * t  # miss vector ⊥ relative velocity, minus t·w
    return op, oc, ou, (op[0] + pn, op[1] + pe), tc, tu


# Closing inside the gate with margins: DCPA <= 0.95 d_risk, range <= hypot(475, 2400) < 0.98 r_colregs.
CLOSING = encounters(st.floats(1.0, 2400.0), st.floats(-0.95, 0.95))


def _code(op, oc, ou, tp, tc, tu, config: ColregsConfig = CFG) -> int:
    return int(classify(np.array(op), oc, ou, np.array([tp]), np.array([tc]), np.array([tu]), config)[0])


@PROPS
@given(enc=CLOSING)
def test_classify_is_the_literal_rule_and_swapping_the_ships_swaps_the_roles(enc):
    op, oc, ou, tp, tc, tu = enc
    beta, alpha = _angles(op, oc, tp, tc)
    assume(_clear_of_edges(beta, alpha))
    d, t = _exact_cpa((tp[0] - op[0], tp[1] - op[1]), (tu * math.cos(tc) - ou * math.cos(oc),
                                                         tu * math.sin(tc) - ou * math.sin(oc)))
    assert t > 0 and d < CFG.d_risk  # the gate is open by construction
    code = _code(*enc)
    assert code == _literal_rule(beta, alpha, ou, tu)
    swapped = _code(tp, tc, tu, op, oc, ou)
    assert swapped == SWAPPED[code]  # give-way <-> stand-on, head-on kept, none kept
    # The vectorised path (own-ship arrays) agrees with the scalar fast path.
    batch = classify(np.array([op]), np.array([oc]), np.array([ou]), np.array([[tp]]), np.array([[tc]]),
                     np.array([[tu]]))
    assert batch.shape == (1, 1) and int(batch[0, 0]) == code


@PROPS
@given(enc=CLOSING, phi=st.floats(-4 * math.pi, 4 * math.pi))
def test_classify_is_invariant_under_rotating_the_whole_picture(enc, phi):
    op, oc, ou, tp, tc, tu = enc
    assume(_clear_of_edges(*_angles(op, oc, tp, tc)))
    c, s = math.cos(phi), math.sin(phi)

    def rot(q):
        return c * q[0] - s * q[1], s * q[0] + c * q[1]

    assert _code(rot(op), oc + phi, ou, rot(tp), tc + phi, tu) == _code(*enc)


@PROPS
@given(enc=encounters(st.floats(-2400.0, -1.0), st.floats(-0.95, 0.95)))
def test_opening_ships_have_no_role(enc):
    op, oc, ou, tp, tc, tu = enc
    _, t = _exact_cpa((tp[0] - op[0], tp[1] - op[1]), (tu * math.cos(tc) - ou * math.cos(oc),
                                                         tu * math.sin(tc) - ou * math.sin(oc)))
    assert t < 0  # TCPA <= 0 by construction
    assert _code(*enc) == E.NONE
    assert _code(tp, tc, tu, op, oc, ou) == E.NONE


@PROPS
@given(enc=encounters(st.floats(1.02 * 2500.0, 2e4), st.floats(-0.95, 0.95)))
def test_ships_outside_r_colregs_have_no_role(enc):
    assert _code(*enc) == E.NONE
    # ... and get one in a config whose detection range reaches them, when the literal rule gives one.
    op, oc, ou, tp, tc, tu = enc
    beta, alpha = _angles(op, oc, tp, tc)
    assume(_clear_of_edges(beta, alpha))
    wide = ColregsConfig(r_colregs=1e9, stage2_range=1e9)
    assert _code(*enc, config=wide) == _literal_rule(beta, alpha, ou, tu)


@PROPS
@given(enc=encounters(st.floats(1.0, 2e4), st.one_of(st.floats(1.05, 5.0), st.floats(-5.0, -1.05))))
def test_a_clear_miss_has_no_role(enc):
    assert _code(*enc) == E.NONE  # DCPA >= d_risk


@PROPS
@given(op=st.tuples(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4)), course=courses, speed=speeds,
       bearing=st.floats(-math.pi, math.pi), rng=st.floats(1.0, 2400.0))
def test_ships_in_formation_have_no_role(op, course, speed, bearing, rng):
    # Same course and speed: no relative motion, TCPA = 0, so no risk of collision at any range.
    tp = (op[0] + rng * math.cos(bearing), op[1] + rng * math.sin(bearing))
    assert _code(op, course, speed, tp, course, speed) == E.NONE
    batch = classify(np.array([op]), np.array([course]), np.array([speed]), np.array([[tp]]), np.array([[course]]),
                     np.array([[speed]]))
    assert int(batch[0, 0]) == E.NONE
