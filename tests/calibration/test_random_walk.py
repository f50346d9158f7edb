"""GLS with a random-walk error model: its stated uncertainty covers what a walk does to a fit."""

from __future__ import annotations

import math

import numpy as np

from seamtrack.calibration.random_walk import fit_random_walk, planar_walk_shapes, walk_shape

# A 2-sigma interval covers 95.4 % of a normal error; over N trials the fraction scatters by
# sqrt(p (1 - p) / N): 0.015 for N = 200, so 0.90..0.99 is +-3.5 of that scatter (0.021 for
# the 100 trials of the slower planar fit: 0.88..1.0, +-3.5 as well).
TRIALS = 200
COVER_LO, COVER_HI = 0.90, 0.99
PLANAR_TRIALS = 100
PLANAR_LO = 0.88


def _there_and_back(step: float, n: int, passes: int) -> np.ndarray:
    moves = ([step] * n + [-step] * (2 * n) + [step] * n) * passes
    return np.concatenate([[0.0], np.cumsum(moves)])


def test_a_drive_line_fit_covers_its_slope_under_a_sideways_random_walk():
    """The sideways slip adds up along the drive: the stated 2-sigma interval of the slope covers
    the true slope ~95 % of the time."""
    rng = np.random.default_rng(7)
    x = _there_and_back(8.0, 3, 4)
    t = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(x)))])
    A = np.column_stack([np.ones_like(x), x])
    q, r = 2.5e-5, 0.002**2  # walk mm^2 per mm driven; the board pose's own noise, mm^2
    hits = 0
    for _ in range(TRIALS):
        walk = np.concatenate([[0.0], np.cumsum(rng.normal(0.0, np.sqrt(q * np.diff(t))))])
        y = 0.3 + 0.004 * x + walk + rng.normal(0.0, math.sqrt(r), len(x))
        fit = fit_random_walk(A, y, [walk_shape(t)])
        hits += abs(fit.x[1] - 0.004) <= 2 * math.sqrt(fit.cov[1, 1])
    assert COVER_LO <= hits / TRIALS <= COVER_HI


def test_the_walk_and_view_shares_add_up_to_the_covariance():
    rng = np.random.default_rng(3)
    x = _there_and_back(4.0, 6, 2)
    t = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(x)))])
    A = np.column_stack([np.ones_like(x), x])
    y = np.cumsum(rng.normal(0, 0.01, len(x))) + rng.normal(0, 0.002, len(x))
    fit = fit_random_walk(A, y, [walk_shape(t)])
    assert np.allclose(fit.cov_walk + fit.cov_views, fit.cov, rtol=1e-9, atol=1e-15)


def test_planar_walk_shapes_sum_to_an_isotropic_walk_seen_through_turned_views():
    """Invariant: steps equally likely along the body's x and y are isotropic, whatever the body's
    heading, so K_x + K_y = min(t_k, t_l) Rz(a_k - a_l)."""
    a = np.radians([0.0, 4.5, 9.0, 4.5, 0.0, -4.5, -9.0])
    t = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(a)))])
    Kx, Ky = planar_walk_shapes(t, a)
    m = np.minimum.outer(t, t)
    d = np.subtract.outer(a, a)
    iso = np.block([[m * np.cos(d), -m * np.sin(d)], [m * np.sin(d), m * np.cos(d)]])
    assert np.allclose(Kx + Ky, iso, atol=1e-12)


def test_a_turn_centre_walking_more_along_the_body_than_across_is_covered_in_both():
    """The rotation centre of a base turning in place, wandering 3x as far along its x as across:
    the fitted centre's interval covers it ~95 % of the time on both axes."""
    rng = np.random.default_rng(11)
    a = np.radians(np.concatenate([[0.0], np.cumsum(([4.5] * 8 + [-4.5] * 16 + [4.5] * 8) * 2)]))
    n = len(a)
    t = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(a)))])
    c, s = np.cos(a), np.sin(a)
    A = np.zeros((2 * n, 4))  # P_k = Rz(a_k) B0 - C: B0 (2), C (2)
    A[:n, 0], A[:n, 1], A[:n, 2] = c, -s, -1.0
    A[n:, 0], A[n:, 1], A[n:, 3] = s, c, -1.0
    shapes = planar_walk_shapes(t, a)
    sx, sy = 0.012, 0.004  # mm after 1 rad turned
    hits = np.zeros(2)
    for _ in range(PLANAR_TRIALS):
        W = np.zeros((n, 2))
        for j in range(1, n):  # a step in the body's frame at view j, kept from then on
            u = rng.normal(0.0, 1.0, 2) * np.array([sx, sy]) * math.sqrt(t[j] - t[j - 1])
            W[j:] += np.array(
                [math.cos(-a[j]) * u[0] - math.sin(-a[j]) * u[1], math.sin(-a[j]) * u[0] + math.cos(-a[j]) * u[1]]
            )
        # the plate point seen from the base: turned by the view's angle about the wandering centre
        B = np.array([12.0, -3.0]) - W
        P = np.column_stack([c * B[:, 0] - s * B[:, 1], s * B[:, 0] + c * B[:, 1]]) - np.array([70.0, 0.5])
        P += rng.normal(0.0, 0.002, P.shape)
        fit = fit_random_walk(A, np.concatenate([P[:, 0], P[:, 1]]), shapes)
        err = fit.x[2:4] - np.array([70.0, 0.5])
        hits += np.abs(err) <= 2 * np.sqrt(np.diag(fit.cov)[2:4])
    assert np.all(hits / PLANAR_TRIALS >= PLANAR_LO), hits / PLANAR_TRIALS
