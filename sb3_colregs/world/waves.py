"""Wave-induced motion for the Douglas sea states 0–3: a linear wave-response filter fitted to JONSWAP.

The total motion of a vessel is the superposition of its low-frequency manoeuvring motion (the Nomoto model of
:mod:`sb3_colregs.world.dynamics`) and a zero-mean wave-frequency (WF) motion (Fossen 2011, ch. 8). The WF part is
modelled, as Fossen 2011 Sec. 8.2 does, by the linear wave-response approximation: a second-order filter driven
by white noise,

    h(s) = K_w s / (s² + 2 λ ω0 s + ω0²),   K_w = 2 λ ω0 σ,

whose one-sided PSD |h(jω)|² peaks at the spectrum's peak frequency ω0 with the value σ² = S(ω0). The filter is
fitted to the JONSWAP spectrum S (γ = 3.3) of the sea state: ω0 = ω_p, σ² = S(ω_p), and the damping λ so that the
filter's variance π λ ω0 σ² equals the spectrum's m0 = ∫ S dω (which gives λ ≈ 0.10, the value Fossen quotes for
JONSWAP). ``docs/reference/sensing.md`` "Sea states" gives the derivation and the sea-state table.

The filter output η is a wave elevation (m). Each vessel has two independent realisations, one for yaw and one
for surge:

- yaw ψ_WF = c_ψ · k_p · η_ψ (rad): the wave slope at the peak wave number k_p = ω_p² / g, times
  ``yaw_gain`` c_ψ and the length factor min(1, λ_p / L) (a hull much longer than the wave length λ_p = 2π / k_p
  averages the slope out);
- surge x_WF = c_x · η_x (m) along the heading, ``surge_gain`` c_x.

:class:`WaveMotion` steps the filters exactly (Van Loan discretisation of the linear SDE, so the sampled process
has exactly the stationary covariance whatever the step) and returns the increments of ψ_WF and x_WF over a step,
which :meth:`~sb3_colregs.world.dynamics.VesselBatch.displace` adds to the vessels' states. Sea state 0 (calm,
glassy) has no waves: the world then builds no :class:`WaveMotion` and draws nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import integrate, linalg

__all__ = [
    "SEA_STATES", "SeaState", "WaveMotion", "discretise", "filter_matrices", "jonswap", "sea_state", "wave_filter",
]

G = 9.81  # m/s²
GAMMA = 3.3  # JONSWAP peak enhancement


@dataclass(frozen=True)
class SeaState:
    """One Douglas sea-state level.

    :param code: Douglas (WMO) code, 0–3.
    :param name: its WMO description.
    :param hs: significant wave height used, m (the upper limit of the code's band).
    :param tp: peak period, s (T_p = 5.0 √H_s, the modal period of a fully developed sea, Fossen 2011 ch. 8).
    """

    code: int
    name: str
    hs: float
    tp: float

    @property
    def omega_p(self) -> float:
        """Peak frequency ω_p = 2π / T_p, rad/s (inf at sea state 0)."""
        return 2.0 * math.pi / self.tp if self.tp > 0 else math.inf


def _level(code: int, name: str, hs: float) -> SeaState:
    return SeaState(code, name, hs, 5.0 * math.sqrt(hs))


#: The four levels (WMO Douglas sea scale: 0 calm-glassy, 1 calm-rippled 0–0.1 m, 2 smooth 0.1–0.5 m,
#: 3 slight 0.5–1.25 m).
SEA_STATES: tuple[SeaState, ...] = (
    _level(0, "calm (glassy)", 0.0),
    _level(1, "calm (rippled)", 0.1),
    _level(2, "smooth (wavelets)", 0.5),
    _level(3, "slight", 1.25),
)


def sea_state(code: int) -> SeaState:
    """The :class:`SeaState` of Douglas code ``code`` (0–3); anything else raises ``ValueError``."""
    if isinstance(code, bool) or not isinstance(code, (int, np.integer)) or not 0 <= int(code) < len(SEA_STATES):
        raise ValueError(f"sea_state must be an int in 0..{len(SEA_STATES) - 1} (Douglas code), got {code!r}")
    return SEA_STATES[int(code)]


def jonswap(omega: np.ndarray | float, hs: float, tp: float, gamma: float = GAMMA) -> np.ndarray:
    """One-sided JONSWAP spectrum S(ω), m²·s/rad (DNV-RP-C205 form, Fossen 2011 ch. 8).

    S(ω) = A_γ (5/16) H_s² ω_p⁴ ω⁻⁵ exp(−5/4 (ω_p/ω)⁴) γ^exp(−(ω − ω_p)² / (2 s² ω_p²)), s = 0.07 below ω_p and
    0.09 above, A_γ = 1 − 0.287 ln γ.

    :param omega: frequencies, rad/s (> 0).
    :param hs: significant wave height, m.
    :param tp: peak period, s.
    :param gamma: peak enhancement factor.
    """
    w = np.asarray(omega, dtype=np.float64)
    wp = 2.0 * math.pi / tp
    s = np.where(w <= wp, 0.07, 0.09)
    peak = gamma ** np.exp(-((w - wp) ** 2) / (2.0 * s**2 * wp**2))
    a = 1.0 - 0.287 * math.log(gamma)
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        out = a * 5.0 / 16.0 * hs**2 * wp**4 * w**-5.0 * np.exp(-1.25 * (wp / w) ** 4) * peak
    return np.where(w > 0, out, 0.0)


@lru_cache(maxsize=16)
def wave_filter(code: int) -> tuple[float, float, float]:
    """(ω0, λ, σ) of the linear wave-response filter fitted to the JONSWAP spectrum of sea state ``code``
    (module docstring); ``code`` 0 raises ``ValueError`` (no waves)."""
    ss = sea_state(code)
    if ss.hs == 0.0:
        raise ValueError("sea_state 0 has no waves")
    w0 = ss.omega_p
    sigma2 = float(jonswap(w0, ss.hs, ss.tp))
    m0 = integrate.quad(lambda w: float(jonswap(w, ss.hs, ss.tp)), 0.0, 20.0 * w0, points=[w0], limit=200)[0]
    lam = m0 / (math.pi * w0 * sigma2)
    return w0, lam, math.sqrt(sigma2)


def filter_matrices(w0: float, lam: float, sigma: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """State space (A, B, C, q) of h(s): ẋ = A x + B w, η = C x, w white with intensity q = π, so that the
    one-sided PSD of η is |h(jω)|²."""
    a = np.array([[0.0, 1.0], [-w0 * w0, -2.0 * lam * w0]])
    b = np.array([[0.0], [1.0]])
    c = np.array([[0.0, 2.0 * lam * w0 * sigma]])
    return a, b, c, math.pi


def discretise(a: np.ndarray, b: np.ndarray, q: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order discretisation of ẋ = A x + B w (Van Loan 1978): x_{k+1} = Φ x_k + v_k, v_k ~ N(0, Q_d)."""
    n = a.shape[0]
    m = np.zeros((2 * n, 2 * n))
    m[:n, :n] = -a
    m[:n, n:] = q * (b @ b.T)
    m[n:, n:] = a.T
    f = linalg.expm(m * h)
    phi = f[n:, n:].T
    qd = phi @ f[:n, n:]
    return phi, 0.5 * (qd + qd.T)


class WaveMotion:
    """Wave-frequency yaw and surge of n vessels; see the module docstring.

    :param code: Douglas sea state 1–3.
    :param lengths: (n,) hull lengths, m.
    :param rng: generator of the noise (a child of the world's generator).
    :param yaw_gain: c_ψ, fraction of the peak wave slope the heading follows.
    :param surge_gain: c_x, fraction of the elevation the surge position follows.
    """

    def __init__(self, code: int, lengths: np.ndarray, rng: np.random.Generator, yaw_gain: float = 1.0,
                 surge_gain: float = 1.0) -> None:
        self.state = sea_state(code)
        w0, lam, sigma = wave_filter(self.state.code)
        self.omega0, self.damping, self.sigma = w0, lam, sigma
        self._a, self._b, c, self._q = filter_matrices(w0, lam, sigma)
        self._c = c[0]
        lengths = np.asarray(lengths, dtype=np.float64)
        self.n = lengths.size
        k_p = w0 * w0 / G
        factor = np.minimum(1.0, (2.0 * math.pi / k_p) / np.maximum(lengths, 1e-9))
        #: (2n,) gains from η to the WF motion: yaw (rad per m) for the first n columns, surge (m per m) after.
        self.gain = np.concatenate((yaw_gain * k_p * factor, np.full(self.n, float(surge_gain))))
        self._rng = rng
        p_inf = linalg.solve_continuous_lyapunov(self._a, -self._q * (self._b @ self._b.T))
        #: (2, 2n) filter states; start stationary.
        self.x = np.linalg.cholesky(p_inf) @ rng.standard_normal((2, 2 * self.n))
        self._h = -1.0
        self._out = self._c @ self.x * self.gain

    def _prepare(self, h: float) -> None:
        self._phi, qd = discretise(self._a, self._b, self._q, h)
        self._chol = np.linalg.cholesky(qd)
        self._h = h

    @property
    def yaw(self) -> np.ndarray:
        """(n,) ψ_WF now, rad."""
        return self._out[: self.n].copy()

    @property
    def surge(self) -> np.ndarray:
        """(n,) x_WF now, m."""
        return self._out[self.n:].copy()

    def step(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        """Advance the filters by ``h`` s; returns the increments (Δψ_WF (n,), Δx_WF (n,)) over the step."""
        if h != self._h:
            self._prepare(h)
        self.x = self._phi @ self.x + self._chol @ self._rng.standard_normal((2, 2 * self.n))
        out = self._c @ self.x * self.gain
        d = out - self._out
        self._out = out
        return d[: self.n], d[self.n:]
