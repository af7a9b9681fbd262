"""numba kernel of the DWA rollouts (:meth:`DWAPlanner.plan <sb3_colregs.control.dwa.DWAPlanner.plan>`): every
candidate's clone integrated over the horizon, with the heading hold after the commit time and the closest approach
to the predicted targets, in one call.

The numpy path (``VesselBatch.repeat(0, M)`` stepped ``n_steps`` times, the
:class:`~sb3_colregs.navigation.steering.HeadingController` after ``commit_steps``, then
``DWAPlanner._vessel_clearance``) stays the oracle; ``tests/test_dwa_numba.py`` checks that this kernel gives the same
bits. It is a scalar transcription of that code, one clone at a time (the clones never interact):

- :func:`_actuator` and :func:`_yaw_step` are :meth:`VesselBatch.step <sb3_colregs.world.dynamics.VesselBatch.step>`
  for one vessel, with its ``_constrain`` (the turn-rate cap) and ``_refresh_yaw`` / ``_yaw_coefficients`` (the
  speed-scaled yaw coefficients), operation for operation and in numpy's order of evaluation: numba compiles without
  ``fastmath``, so there is no fused multiply-add and no reassociation, ``x ** 2`` is written ``x * x`` as numpy
  evaluates it, ``np.sign``, ``np.clip`` and ``np.mod`` (``npy_divmod``: ``fmod``, then the sign fix) are spelled
  out. Batch-wide shortcuts of the numpy code (``_constrain`` runs only when some vessel is on or over the cap, the
  yaw coefficients are refreshed only when some ratio changed) are per-vessel no-ops there, so testing per clone
  gives the same values. The ground velocity, speed and course over ground of ``step`` are not computed: nothing in
  a rollout reads them.
- :func:`_heading_rudder` is ``HeadingController.rudder`` (``wrap_to_pi`` included).
- the clearance is ``sqrt(dn² + de²) − contact distance`` against the caller's constant-velocity predictions, whose
  minimum does not depend on the order of the comparisons.
- work that the candidates share is done once (:func:`rollout`): the surge lag does not depend on the rudder, so
  each speed command's distance per step is integrated once; without speed scaling neither the yaw nor the heading
  hold depends on the speed, so each rudder command's heading track is integrated once. The transcendental functions
  of a step then run per rudder or per speed value (~50 of them) instead of per candidate (~400): measured, this
  makes a compiled decision ~10x cheaper than a numpy one instead of ~3x.

The model's constants and the clone's state come from
:meth:`VesselBatch.model_constants <sb3_colregs.world.dynamics.VesselBatch.model_constants>` and
:meth:`~sb3_colregs.world.dynamics.VesselBatch.integrator_state`, the very values ``step`` uses. The kernel has a
uniform current only (a vortex field would have to be evaluated at every clone and step); the DWA keeps its numpy
rollouts for the others.

The transcendental functions (``exp``, ``expm1``, ``log``, ``sin``, ``cos``) are the C library's here and numpy's in
the oracle. On x86-64 without AVX-512 numpy's float64 loops of these call the C library as well (measured: identical
on 600 000 arguments); with AVX-512 numpy may run its own SIMD versions (SVML), whose last bit can differ.
:func:`libm_matches_numpy` compares both on a probe set once per process, and the DWA uses this kernel only when
they agree (``sb3_colregs.control.dwa``). ``cache=True``: compiled once, then loaded from ``__pycache__``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Layout of the ``const`` vector (from VesselBatch.model_constants; CONSTANT_NAMES fills it in this order).
(_RLO, _ULO, _RHI, _UHI, _RAVG, _UAVG, _RDIF, _UDIF, _RTAU, _UTAU, _RINV, _UINV, _KREF, _P1REF, _P2REF, _BREF,
 _T3P2, _RMAX, _INVUREF, _SCALED) = range(20)
#: Keys of ``VesselBatch.model_constants`` in the order of the kernel's ``const`` vector.
CONSTANT_NAMES: tuple[str, ...] = (
    "rudder_lo", "speed_lo", "rudder_hi", "speed_hi", "rudder_lim_avg", "speed_lim_avg", "rudder_lim_dif",
    "speed_lim_dif", "rudder_tau", "speed_tau", "rudder_inv_tau", "speed_inv_tau", "K_ref", "p1_ref", "p2_ref",
    "b_ref", "t3p2", "r_max", "inv_u_ref", "scaled",
)
#: Keys of ``VesselBatch.integrator_state`` in the order of the kernel's ``state`` vector.
STATE_NAMES: tuple[str, ...] = ("north", "east", "heading", "yaw_rate", "y", "rudder", "speed", "ratio", "on_cap")
#: The heading controller's constants in the order of the kernel's ``ctrl`` vector: K, T = T1 + T2 − T3, r_max,
#: speed scaling (1.0 or 0.0), U_ref, τ_r, τ_ψ, δ_max.
CONTROLLER_NAMES: tuple[str, ...] = ("K", "T", "r_max", "scaled", "U_ref", "tau_r", "tau_psi", "delta_max")

_PI = math.pi
_TWO_PI = 2.0 * math.pi
_FLOOR = 0.1  # dynamics.SPEED_SCALING_FLOOR
_CTRL_FLOOR = 0.1  # steering._MIN_SPEED_FRACTION


@njit(cache=True)
def _sign(x: float) -> float:  # pragma: no cover (compiled)
    """``np.sign`` of a finite number (0.0 at ±0)."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@njit(cache=True)
def _np_mod(a: float, b: float) -> float:  # pragma: no cover (compiled)
    """``np.mod`` of floats (numpy's ``npy_divmod``; b > 0 here)."""
    mod = np.fmod(a, b)  # exact (no rounding), whatever the implementation
    if mod != 0.0:
        if (b < 0.0) != (mod < 0.0):
            mod += b
    else:
        mod = math.copysign(0.0, b)
    return mod


@njit(cache=True)
def _yaw_coefficients(p1: float, p2: float,
                      h: float) -> tuple[float, float, float, float, float, float]:  # pragma: no cover (compiled)
    """``dynamics._yaw_coefficients`` for one vessel: (C1[0], C1[1], C1[2], C2[0], C2[1], C2[2])."""
    a1 = math.exp(-h * p1)
    a2 = math.exp(-h * p2)
    z = (p2 - p1) * h
    if z < 1.0:
        zs = z + 1e-300
        dd = -h * a2 * (math.expm1(zs) / zs)
    else:
        dd = -h * (a1 - a2) / z
    alpha = a2 - p2 * dd
    beta = a1 + p2 * dd
    gamma = -p1 * p2 * dd
    t_sum = 1.0 / p1 + 1.0 / p2
    t_prod = 1.0 / (p1 * p2)
    return alpha, gamma, -dd + t_sum * (1.0 - alpha), dd, beta, t_prod * (beta - 1.0) - t_sum * dd


@njit(cache=True)
def _actuator(c: float, y: float, lim_dif: float, lim_avg: float, tau: float, inv_tau: float, tau2: float,
              h: float) -> tuple[float, float, float, float, float, float, float]:  # pragma: no cover (compiled)
    """One row of ``step``'s item 1: (end value, ∫y dt, e0, |e0|, sgn, lim, ts)."""
    e0 = c - y
    ae = abs(e0)
    sgn = _sign(e0)
    lim = lim_dif * sgn
    lim += lim_avg
    ts = ae / lim
    ts -= tau
    ts = max(ts, 0.0)
    ts = min(ts, h)
    emid = ae - lim * ts
    eend = math.exp((ts - h) * inv_tau) * emid
    integ = (ae + emid) * ts
    integ += (emid - eend) * tau2
    integ *= sgn
    integ *= 0.5
    area = c * h - integ
    return c - eend * sgn, area, e0, ae, sgn, lim, ts


@njit(cache=True)
def _yaw_step(s: np.ndarray, yc: np.ndarray, k: np.ndarray, rudder_cmd: float, dist: float,
              h: float) -> tuple[float, float]:  # pragma: no cover (compiled)
    """The rudder, yaw and heading part of ``VesselBatch.step`` for one vessel, in place on its state ``s``
    (STATE_NAMES; the speed ``s[6]`` is the caller's) and yaw coefficients ``yc`` (K, p1, p2, b, cap, y_cap_factor,
    C1[0..2], C2[0..2] at the speed ratio ``s[7]`` and step ``h``). ``dist`` (the distance run through the water in
    the step) only sets a speed-scaled vessel's ratio. Returns ψ0 + Δψ/2 and sin(Δψ/2)/(Δψ/2), which make the step's
    chord with ``dist``."""
    # 1. rudder servo: the command saturated, then the exact rate-limited lag
    c0 = min(max(rudder_cmd, k[_RLO]), k[_RHI])
    delta1, area0, e00, ae0, sgn0, lim0, ts0 = _actuator(c0, s[5], k[_RDIF], k[_RAVG], k[_RTAU], k[_RINV],
                                                         2.0 * k[_RTAU], h)
    s[5] = delta1
    u = area0 * (1.0 / h)

    # 2. yaw
    if k[_SCALED] != 0.0:
        ratio = dist * (k[_INVUREF] / h)
        ratio += 0.0
        if ratio != s[7] or math.copysign(1.0, ratio) != math.copysign(1.0, s[7]):
            _refresh(yc, k, ratio, h)
            s[7] = ratio
    kk, p1, p2, b, cap, ycf = yc[0], yc[1], yc[2], yc[3], yc[4], yc[5]
    r = s[3]
    ku = kk * u
    bu = b * u
    d0 = r - ku
    g0 = p1 * r
    g0 += s[4]
    g0 -= bu
    out0 = yc[6] * d0 + yc[9] * g0
    out1 = yc[7] * d0 + yc[10] * g0
    out2 = yc[8] * d0 + yc[11] * g0
    r1 = out0 + ku
    dpsi = ku * h
    dpsi += out2
    over = abs(r1) - cap
    y1 = out1 + bu
    y1 -= p1 * r1
    on = s[8]
    if on != 0.0 or over > 0.0:
        # dynamics.VesselBatch._constrain
        stay = False
        if on != 0.0:
            dstar = cap / kk
            if on * (c0 - e00) > dstar:
                estar = abs(c0 - on * dstar)
                crosses = on * c0 < dstar
                tau = k[_RTAU]
                emid = ae0 - lim0 * ts0
                in_ramp = estar >= emid
                if not crosses:
                    tl = math.inf
                elif in_ramp:
                    tl = (ae0 - estar) / lim0
                else:
                    q = emid / estar
                    if q > 0.0:
                        tl = ts0 + tau * math.log(q)
                    elif q == 0.0:
                        tl = -math.inf
                    else:
                        tl = math.nan
                stay = tl >= h
                r_cap = on * cap
                if not stay:
                    length = h - tl
                    if in_ramp:
                        int_e = ae0 * tl - 0.5 * lim0 * tl * tl
                    else:
                        int_e = 0.5 * ts0 * (ae0 + emid) + tau * (emid - estar)
                    u_rest = (area0 - (c0 * tl - sgn0 * int_e)) / length
                    a0, a1, a2, b0, b1, b2 = _yaw_coefficients(p1, p2, length)
                    ku2 = kk * u_rest
                    bu2 = b * u_rest
                    d02 = r_cap - ku2
                    g02 = r_cap * (ycf + p1) - bu2
                    res0 = a0 * d02 + b0 * g02
                    res1 = a1 * d02 + b1 * g02
                    res2 = a2 * d02 + b2 * g02
                    r1 = res0 + ku2
                    dpsi = r_cap * tl + ku2 * length + res2
                    y1 = res1 + bu2 - p1 * r1
                    over = abs(r1) - cap
                else:
                    r1 = r_cap
                    dpsi = r_cap * h
                    y1 = r_cap * ycf
                    over = 0.0
        if over > 0.0:
            # reaching the cap within the step: remove the part above it, r taken linear in time
            sg = _sign(r1)
            rb = sg * r1
            ra = min(sg * r, cap)
            excess = rb - cap
            excess = 0.5 * (excess * excess) / max(rb - ra, 1e-300) * h
            dpsi = sg * min(sg * dpsi - excess, cap * h)
            r1 = sg * cap
            y1 = r1 * ycf
            if not stay:
                s[8] = sg
        elif not stay:
            s[8] = 0.0
    s[4] = y1
    s[3] = r1

    # 3. heading (the position is the caller's: the chord along ψ0 + Δψ/2)
    psi = s[2]
    half = dpsi * 0.5
    psim = psi + half
    psi1 = dpsi + psi
    half += math.copysign(1e-300, half)
    sinc = math.sin(half)
    sinc /= half
    s[2] = _np_mod(psi1 + _PI, _TWO_PI) - _PI
    return psim, sinc


@njit(cache=True)
def _refresh(yc: np.ndarray, k: np.ndarray, ratio: float, h: float) -> None:  # pragma: no cover (compiled)
    """``VesselBatch._refresh_yaw`` of one vessel: its yaw coefficients at speed ratio ``ratio``, step ``h``."""
    q = max(ratio, _FLOOR) if k[_SCALED] != 0.0 else ratio
    p1 = k[_P1REF] * q
    p2 = k[_P2REF] * q
    yc[0] = k[_KREF] * q
    yc[1] = p1
    yc[2] = p2
    yc[3] = k[_BREF] * q * q
    yc[4] = k[_RMAX] * ratio
    yc[5] = p1 * (k[_T3P2] - 1.0)
    yc[6], yc[7], yc[8], yc[9], yc[10], yc[11] = _yaw_coefficients(p1, p2, h)


@njit(cache=True)
def _heading_rudder(hold: float, heading: float, yaw_rate: float, speed: float,
                    ctrl: np.ndarray) -> float:  # pragma: no cover (compiled)
    """``HeadingController.rudder`` for one vessel (CONTROLLER_NAMES)."""
    if ctrl[3] != 0.0:
        q = max(speed, _CTRL_FLOOR * ctrl[4]) / ctrl[4]
        kk, t, cap = ctrl[0] * q, ctrl[1] / q, ctrl[2] * q
    else:
        kk, t, cap = ctrl[0], ctrl[1], ctrl[2]
    err = _np_mod((hold - heading) + _PI, _TWO_PI) - _PI
    r_d = min(max(err / ctrl[6], -cap), cap)
    delta = (r_d + (t / ctrl[5]) * (r_d - yaw_rate)) / kk
    return min(max(delta, -ctrl[7]), ctrl[7])


@njit(cache=True)
def rollout(state: np.ndarray, const: np.ndarray, rudders: np.ndarray, speeds: np.ndarray, cur_n: float, cur_e: float,
            has_current: bool, h: float, commit_steps: int, ctrl: np.ndarray, pred: np.ndarray, contact: np.ndarray,
            positions: np.ndarray, heading: np.ndarray, clearance: np.ndarray) -> None:  # pragma: no cover (compiled)
    """Integrate one clone per candidate of the grid ``rudders × speeds`` (candidate ``i · len(speeds) + j`` holds
    ``rudders[i]`` for ``commit_steps`` steps, then the heading it has reached, and ``speeds[j]`` throughout) and
    write its rollout.

    Each step is ``VesselBatch.step``'s, split where its parts do not depend on each other: the surge lag does not
    depend on the rudder, so the distance run in each step is integrated once per speed; without speed scaling the
    rudder, yaw and heading depend neither on the speed nor (``HeadingController``: K, T and the cap are constants)
    on the speed in the heading hold, so they are integrated once per rudder command. The arithmetic of every value
    is the one of the per-clone step, so the result is the same.

    :param state: (9,) the own ship's integrator state (STATE_NAMES).
    :param const: (20,) its model constants (CONSTANT_NAMES).
    :param rudders: (R,) candidate rudder commands.
    :param speeds: (U,) candidate speed commands.
    :param cur_n: uniform current north (m/s), used with ``has_current``.
    :param cur_e: uniform current east (m/s).
    :param has_current: add the current (False: no current, as ``step(current=None)``).
    :param h: rollout step (s).
    :param commit_steps: steps before the heading hold.
    :param ctrl: (8,) the heading controller's constants (CONTROLLER_NAMES).
    :param pred: (S, n, 2) the targets' predicted positions after each step.
    :param contact: (n,) the contact distance of each target.
    :param positions: out, (S, R·U, 2) positions after each step.
    :param heading: out, (R·U,) headings at the end.
    :param clearance: out, (R·U,) smallest distance to a predicted target minus its contact distance (inf: none).
    """
    n_steps = positions.shape[0]
    n_rud, n_spd = rudders.shape[0], speeds.shape[0]
    n_targets = pred.shape[1]
    scaled = const[_SCALED] != 0.0
    # the surge lag of each speed command: speed after, and distance run in, each step
    speed_after = np.empty((n_spd, n_steps))
    dist = np.empty((n_spd, n_steps))
    for j in range(n_spd):
        c1 = min(max(speeds[j], const[_ULO]), const[_UHI])
        y = state[6]
        for k in range(n_steps):
            y, dist[j, k], _, _, _, _, _ = _actuator(c1, y, const[_UDIF], const[_UAVG], const[_UTAU], const[_UINV],
                                                     2.0 * const[_UTAU], h)
            speed_after[j, k] = y
    yc0 = np.empty(12)
    _refresh(yc0, const, state[7], h)
    s = np.empty(9)
    yc = np.empty(12)
    cos_m = np.empty(n_steps)
    sin_m = np.empty(n_steps)
    sinc = np.empty(n_steps)
    for i in range(n_rud):
        for j in range(n_spd):
            if j == 0 or scaled:
                # the heading track of rudders[i] (with speeds[j] when the yaw depends on the speed)
                s[:] = state
                yc[:] = yc0
                hold = 0.0
                for k in range(n_steps):
                    if k == commit_steps:
                        hold = s[2]
                    cmd = rudders[i] if k < commit_steps else _heading_rudder(hold, s[2], s[3], s[6], ctrl)
                    psim, sinc[k] = _yaw_step(s, yc, const, cmd, dist[j, k], h)
                    s[6] = speed_after[j, k]
                    cos_m[k] = math.cos(psim)
                    sin_m[k] = math.sin(psim)
            m = i * n_spd + j
            pn, pe = state[0], state[1]
            best = math.inf
            for k in range(n_steps):
                chord = sinc[k] * dist[j, k]
                pn += cos_m[k] * chord
                pe += sin_m[k] * chord
                if has_current:
                    pn += cur_n * h
                    pe += cur_e * h
                positions[k, m, 0] = pn
                positions[k, m, 1] = pe
                for t in range(n_targets):
                    dn = pn - pred[k, t, 0]
                    de = pe - pred[k, t, 1]
                    d = math.sqrt(dn * dn + de * de) - contact[t]
                    if d < best:
                        best = d
            heading[m] = s[2]
            clearance[m] = best


@njit(cache=True)
def _probe(x: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover (compiled)
    for i in range(x.shape[0]):
        v = x[i]
        out[0, i] = math.exp(v)
        out[1, i] = math.expm1(v)
        out[2, i] = math.log(abs(v) + 1e-300)
        out[3, i] = math.sin(v)
        out[4, i] = math.cos(v)


def libm_matches_numpy() -> bool:
    """Whether the kernel's ``exp``, ``expm1``, ``log``, ``sin`` and ``cos`` give numpy's bits on a probe set of
    100 000 arguments spanning the rollouts' ranges (module docstring)."""
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.uniform(-4.0 * _PI, 4.0 * _PI, 40_000), rng.uniform(-1e-3, 1e-3, 20_000),
                        rng.uniform(-745.0, 1.0, 20_000), -np.exp(rng.uniform(0.0, 35.0, 10_000)),
                        rng.uniform(-1.0, 1.0, 10_000)])
    out = np.empty((5, x.size))
    _probe(x, out)
    ref = (np.exp(x), np.expm1(x), np.log(np.abs(x) + 1e-300), np.sin(x), np.cos(x))
    return all(np.array_equal(a, b) for a, b in zip(out, ref))
