"""Linear fits whose errors are a random walk plus independent noise: the robot's slip.

A Mecanum base that turns in place or drives straight slips a little on every
move, at random, and nothing brings it back: the slips add up, so the error
they leave in a sequence of views is a **random walk** along the sequence
(the turn centre wanders, the drive's path strays sideways), with variance
growing with the motion done. On top of it each view has its own independent
error (the board pose's noise). Views that share the walk are not independent:
a fit that takes them to be (least squares, a jackknife over views) under-states
how far the walk can have pulled it, since leaving a view out leaves the walk in
every other one.

:func:`fit_random_walk` fits ``b = A x + e`` with

    Cov(e) = sum_i q_i K_i + r I

where the ``K_i`` are the walk's shapes (``min(t_i, t_j)`` for a scalar walk over
the motion done ``t``, :func:`walk_shape`; a planar walk stepped in a turning
body's frame and seen through turned views, one shape per body axis,
:func:`planar_walk_shapes`), ``q_i`` the walk's variances per unit of motion
and ``r`` the views' own variance. They are estimated by restricted maximum
likelihood (REML: the variance-component estimator that does not shrink with the
number of parameters fitted), ``x`` by generalised least squares with that
covariance. The parameters' covariance is given whole and split into the part
the walk makes (``G q K G^T``, ``G`` the estimator's matrix) and the part of the
views' own noise (``G r G^T``), so that a caller whose jackknife already sees the
independent part adds only the walk's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import linalg, optimize
from threadpoolctl import threadpool_limits

__all__ = ["RandomWalkFit", "fit_random_walk", "walk_shape", "planar_walk_shapes"]

#: Search range of the walk-to-noise variance ratio q / r (per unit of motion): from a walk far
#: below the views' noise to one far above it.
_LOG_RATIO_RANGE = (math.log(1e-8), math.log(1e8))


@dataclass(frozen=True)
class RandomWalkFit:
    """The GLS fit and its variance components.

    ``cov`` = ``cov_walk`` + ``cov_views``, each (p, p); ``q`` each walk component's variance
    per unit of motion, ``r`` the views' own variance; ``resid`` = ``A x - b``.
    """

    x: np.ndarray
    cov: np.ndarray
    cov_walk: np.ndarray
    cov_views: np.ndarray
    q: tuple[float, ...]
    r: float
    resid: np.ndarray


def walk_shape(t: np.ndarray) -> np.ndarray:
    """The covariance shape of a scalar random walk over motion ``t`` (n,), non-decreasing:
    ``K[i, j] = min(t_i, t_j) - t_0`` (the walk starts at the first view), (n, n)."""
    t = np.asarray(t, dtype=float)
    return np.minimum.outer(t, t) - t[0]


def planar_walk_shapes(t: np.ndarray, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Covariance shapes of a planar walk whose steps are taken in a turning body's frame and
    seen in the views' frames: the turn centre of a base that turns in place.

    ``t`` (n,) the motion done by each view (non-decreasing), ``angles`` (n,) each view's
    rotation against the first. The step between views j-1 and j (size ``t_j - t_(j-1)``) is
    independent, along the body's x with variance ``q_x`` per unit of motion and along its y
    with ``q_y`` (a Mecanum base's rollers scrub differently along and across); view k sees
    the step turned by ``angles_k - angles_j``. Returns ``(K_x, K_y)``, each (2n, 2n) with
    the n x-components first, so that the error's covariance is ``q_x K_x + q_y K_y``.
    """
    t = np.asarray(t, dtype=float)
    a = np.asarray(angles, dtype=float)
    n = len(t)
    K = [np.zeros((2 * n, 2 * n)), np.zeros((2 * n, 2 * n))]
    for j in range(1, n):
        w = t[j] - t[j - 1]
        if w <= 0:
            continue
        d = a - a[j]
        seen = np.arange(n) >= j
        c, s = np.where(seen, np.cos(d), 0.0), np.where(seen, np.sin(d), 0.0)
        for i, v in enumerate((np.concatenate([c, s]), np.concatenate([-s, c]))):
            K[i] += w * np.outer(v, v)
    return K[0], K[1]


def _gls(A: np.ndarray, b: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float, np.ndarray]:
    """GLS with covariance shape V: x, (A' V^-1 A)^-1, the weighted RSS, log|V| + log|A' V^-1 A|,
    and G (the estimator's matrix, x = G b)."""
    cf = linalg.cho_factor(V, lower=True)
    Vi_A = linalg.cho_solve(cf, A)
    M = A.T @ Vi_A
    Mi = np.linalg.inv(M)
    G = Mi @ Vi_A.T
    x = G @ b
    r = b - A @ x
    rss = float(r @ linalg.cho_solve(cf, r))
    logdet = 2.0 * float(np.sum(np.log(np.diag(cf[0])))) + float(np.linalg.slogdet(M)[1])
    return x, Mi, rss, logdet, G


def fit_random_walk(A: np.ndarray, b: np.ndarray, shapes: Sequence[np.ndarray]) -> RandomWalkFit:
    """Fit ``b = A x + e``, ``Cov(e) = sum_i q_i K_i + r I``, by REML for (q, r) and GLS for x.

    ``A`` (n, p) of full column rank with n > p; ``shapes`` the walk's components ``K_i``
    (n, n), positive semi-definite. Each ``q_i`` may come out (near) zero: no such walk.
    Runs on one BLAS thread: at these sizes threads only cost.
    """
    with threadpool_limits(limits=1):
        return _fit_random_walk(A, b, shapes)


def _fit_random_walk(A: np.ndarray, b: np.ndarray, shapes: Sequence[np.ndarray]) -> RandomWalkFit:
    A = np.asarray(A, dtype=float)
    b = np.asarray(b, dtype=float)
    n, p = A.shape
    if n <= p:
        raise ValueError(f"a random-walk fit needs more rows than parameters ({n} <= {p})")
    eye = np.eye(n)
    # a shape's scale is arbitrary (units of motion): work with ratios against mean diagonals
    scales = [max(float(np.mean(np.diag(K))), 1e-300) for K in shapes]
    Ks = [K / sc for K, sc in zip(shapes, scales, strict=True)]
    lo, hi = _LOG_RATIO_RANGE

    def V(log_ratios) -> np.ndarray:
        return eye + sum(math.exp(float(lr)) * K for lr, K in zip(log_ratios, Ks, strict=True))

    def reml(log_ratios) -> float:
        _, _, rss, logdet, _ = _gls(A, b, V(log_ratios))
        return (n - p) * math.log(max(rss, 1e-300) / (n - p)) + logdet

    m = len(Ks)
    # start from the best of a coarse grid (REML surfaces have flat edges), then polish
    grid = np.linspace(lo, hi, 9 if m == 1 else 5)
    starts = np.array(np.meshgrid(*[grid] * m)).reshape(m, -1).T
    x0 = min(starts, key=reml)
    best = optimize.minimize(reml, x0, method="L-BFGS-B", bounds=[(lo, hi)] * m)
    log_ratios = best.x if best.fun <= reml(x0) else x0
    x, Mi, rss, _, G = _gls(A, b, V(log_ratios))
    r = rss / (n - p)
    qs = [math.exp(float(lr)) * r for lr in log_ratios]
    walk = sum(q * K for q, K in zip(qs, Ks, strict=True))
    cov_walk = G @ walk @ G.T
    cov_views = r * (G @ G.T)
    q_units = tuple(q / sc for q, sc in zip(qs, scales, strict=True))
    return RandomWalkFit(x, r * Mi, cov_walk, cov_views, q_units, r, A @ x - b)
