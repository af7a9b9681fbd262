"""Smoothing cubic splines for many penalties λ on the same data: ``make_smoothing_spline`` with its setup cached.

:func:`~sb3_colregs.planning.smoothing.smooth_path` fits the same points with the same weights for ~10 values of λ
(a log-bisection on the curvature bound). ``scipy.interpolate.make_smoothing_spline(x, y, w, lam)`` builds, on
every call, the natural-spline design matrix ``X`` and the weighted penalty ``W⁻¹E`` (banded, 5 × n), which do not
depend on λ, and then solves the banded system ``(X + λ W⁻¹E) c = y``: the setup is ~95 % of the ~1.6 ms of a
95-point fit (a Python loop over the points and sparse-matrix indexing). :class:`SmoothingSplineFitter` builds
``X`` and the divided-difference part of ``E`` once per abscissa, divides by the weights once per weight vector,
and solves per λ.

The arithmetic is scipy's (``scipy/interpolate/_bsplines.py``, ``make_smoothing_spline`` with a given ``lam``,
BSD-3-Clause, scipy 1.11–1.17): the same operations in the same order on the same doubles, and the same
``solve_banded`` call, so the spline is bit for bit the one scipy returns; ``tests/test_spline_fit.py`` checks that
against ``make_smoothing_spline`` itself, so a scipy release that changes its formulation fails there.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import BSpline
from scipy.linalg import solve_banded

__all__ = ["SmoothingSplineFitter"]


def _divided_difference_coefficients(x: list[float]) -> list[float]:
    """Coefficients of the divided difference on the nodes ``x`` (``1 / Π_{k≠i} (x_i − x_k)``), in scipy's
    product order."""
    out = []
    for i, xi in enumerate(x):
        pp = 1.0
        for k, xk in enumerate(x):
            if k != i:
                pp *= xi - xk
        out.append(1.0 / pp)
    return out


class SmoothingSplineFitter:
    """``make_smoothing_spline(x, y, w=w, lam=lam)`` for one ``(x, y)`` and any weights and penalties.

    :param x: (n,) strictly increasing abscissas, n >= 5.
    :param y: (n,) or (n, d) ordinates.
    :raises ValueError: as ``make_smoothing_spline`` (``x`` not increasing, n < 5, shapes that disagree).
    """

    def __init__(self, x: np.ndarray, y: np.ndarray) -> None:
        x = np.ascontiguousarray(x, dtype=float)
        y = np.ascontiguousarray(y, dtype=float)
        if x.ndim != 1 or x.shape[0] != y.shape[0]:
            raise ValueError(f"x should be 1D and x.shape[0] == y.shape[0], got {x.shape} and {y.shape}")
        if np.any(x[1:] - x[:-1] <= 0):
            raise ValueError("x should be an ascending array")
        n = x.shape[0]
        if n <= 4:
            raise ValueError("x and y length must be at least 5")
        self.n = n
        self._y_shape1 = y.shape[1:]
        self._y = y.reshape((n, -1)) if self._y_shape1 != () else y
        t = np.r_[[x[0]] * 3, x, [x[-1]] * 3]
        self._t = t
        # Natural-spline design matrix from the B-spline one (scipy's eqs. (2.1.7)).
        b = BSpline.design_matrix(x, t, 3).toarray()
        design = np.zeros((5, n))
        k = np.arange(n - 4)
        for i in range(1, 4):
            design[i, 2:-2] = b[i + k, 3 + k]
        design[1, 1] = b[0, 0]
        design[2, :2] = ((x[2] + x[1] - 2 * x[0]) * b[0, 0], b[1, 1] + b[1, 2])
        design[3, :2] = ((x[2] - x[0]) * b[1, 1], b[2, 2])
        design[1, -2:] = (b[-3, -3], (x[-1] - x[-3]) * b[-2, -2])
        design[2, -2:] = (b[-2, -3] + b[-2, -2], (2 * x[-1] - x[-2] - x[-3]) * b[-1, -1])
        design[3, -2] = b[-1, -1]
        self._design = design
        # The penalty before the division by the weights: entry (r, j) goes with weight w[j − 2 + r].
        xs = x.tolist()
        pen = np.zeros((5, n))
        pen[2:, 0] = _divided_difference_coefficients(xs[:3])
        pen[1:, 1] = _divided_difference_coefficients(xs[:4])
        for j in range(2, n - 2):
            pen[:, j] = (x[j + 2] - x[j - 2]) * np.array(_divided_difference_coefficients(xs[j - 2:j + 3]))
        pen[:-1, -2] = -np.array(_divided_difference_coefficients(xs[-4:]))
        pen[:-2, -1] = _divided_difference_coefficients(xs[-3:])
        self._pen = pen
        # Row r of the banded layout divides column j by w[j − 2 + r]: indices into w padded by two ones at each
        # end (the entries off the band are 0, and 0 / 1 keeps them 0 as scipy's zeros).
        self._w_index = np.arange(n)[None, :] + np.arange(5)[:, None]
        self._w_pen: np.ndarray | None = None

    def set_weights(self, w: np.ndarray | None) -> None:
        """Use the weights ``w`` (n,), all > 0 (None: ones) for the next fits."""
        if w is None:
            w = np.ones(self.n)
        w = np.ascontiguousarray(w)
        if w.shape != (self.n,) or np.any(w <= 0):
            raise ValueError("Invalid vector of weights")
        padded = np.ones(self.n + 4)
        padded[2:-2] = w
        w_pen = self._pen / padded[self._w_index]
        w_pen *= 6
        self._w_pen = w_pen

    def fit(self, lam: float) -> BSpline:
        """The smoothing spline for the penalty ``lam`` >= 0 and the weights of :meth:`set_weights`."""
        if self._w_pen is None:
            self.set_weights(None)
        if lam < 0.0:
            raise ValueError("Regularization parameter should be non-negative")
        c = solve_banded((2, 2), self._design + lam * self._w_pen, self._y)
        c = c.reshape((c.shape[0], *self._y_shape1))
        t = self._t
        c0, c1 = c[0:1, ...], c[1:2, ...]
        cm0, cm1 = c[-1:-2:-1, ...], c[-2:-3:-1, ...]
        # Back to the B-spline basis (scipy's eqs. (2.2.10)).
        c_ = np.r_[c0 * (t[5] + t[4] - 2 * t[3]) + c1,
                   c0 * (t[5] - t[3]) + c1,
                   c[1:-1, ...],
                   cm0 * (t[-4] - t[-6]) + cm1,
                   cm0 * (2 * t[-4] - t[-5] - t[-6]) + cm1]
        return BSpline.construct_fast(t, c_, 3, axis=0)
