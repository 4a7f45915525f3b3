"""The tracing driver's window logic (hbm_core/frf/driver.py) on its own, on a synthetic branch whose points
are known in closed form: the ellipse ((omega - 0.5) / 0.4)^2 + X^2 = 1, traced from omega = 0.9 down
through its turning point at omega = 0.1 and back up. The window [0.2, 0.8] cuts it into two pieces, each
entering and leaving through the window's ends."""

from types import SimpleNamespace

import numpy as np
import pytest

from hbm_core.frf import driver

LO, HI = 0.2, 0.8


class Ellipse:
    """F(X, omega) = ((omega - 0.5) / 0.4)^2 + X^2 - 1, as a problem's residual_u (F, dF/du)."""

    def residual_u(self, u):
        X, w = u
        return (np.array([((w - 0.5) / 0.4) ** 2 + X * X - 1.0]),
                np.array([[2.0 * X, 2.0 * (w - 0.5) / 0.16]]))

    def extrema(self, X):
        return float(X[0]), float(X[0])


def _ctx():
    return SimpleNamespace(problem=Ellipse(), settings=SimpleNamespace(tol=1e-12))


def _traced(ctx, theta):
    """Points at the angles theta: omega = 0.5 + 0.4 cos(theta), X = sin(theta)."""
    out = []
    for th in theta:
        u = np.array([np.sin(th), 0.5 + 0.4 * np.cos(th)])
        _, J = ctx.problem.residual_u(u)
        out.append(driver.PointInfo(ctx, u, J, np.array([np.cos(th), -0.4 * np.sin(th)])))
    return out


def test_segments_cut_a_branch_at_its_breaks():
    assert driver.segments([], 5) == [[0, 4]]
    assert driver.segments([3, 1], 6) == [[0, 1], [2, 3], [4, 5]]
    assert driver.segments([], 0) == []


def test_clip_keeps_the_points_inside_and_places_the_crossings_on_the_window_ends():
    ctx = _ctx()
    theta = np.linspace(0.2, 2 * np.pi - 0.2, 41)     # omega 0.892 -> 0.1 -> 0.892: leaves and re-enters
    traced = _traced(ctx, theta)
    out, breaks = [], []
    n_seg, missed = driver.clip(ctx, traced, LO, HI, out, breaks)
    assert (n_seg, missed) == (2, [])
    w = np.array([q.omega for q in out])
    assert np.all((LO <= w) & (w <= HI))
    inside = [q for q in traced if LO <= q.omega <= HI]
    assert len(out) == len(inside) + 4                 # and the four crossings of the window's ends
    (a0, a1), (b0, b1) = driver.segments(breaks, len(out))
    assert breaks == [a1] and b0 == a1 + 1
    # each piece runs from end to end: 0.8 -> 0.2 on the upper half (X > 0), 0.2 -> 0.8 on the lower one
    assert [out[a0].omega, out[a1].omega, out[b0].omega, out[b1].omega] == [HI, LO, LO, HI]
    for q in out[a0:a1 + 1]:
        assert q.X[0] > 0
    for q in out[b0:b1 + 1]:
        assert q.X[0] < 0
    # the crossings are points of the branch, on the branch's side of the turn (not the other solution)
    for q, sign in ((out[a0], 1), (out[a1], 1), (out[b0], -1), (out[b1], -1)):
        assert q.X[0] == pytest.approx(sign * np.sqrt(1.0 - ((q.omega - 0.5) / 0.4) ** 2), abs=1e-12)


def test_clip_of_a_branch_that_never_enters_the_window_is_empty():
    ctx = _ctx()
    out, breaks = [], []
    traced = _traced(ctx, np.linspace(2.8, 3.4, 7))   # omega 0.1-0.14, below the window
    assert driver.clip(ctx, traced, LO, HI, out, breaks) == (0, [])
    assert out == [] and breaks == []


def test_a_crossing_is_the_branch_point_at_that_omega():
    ctx = _ctx()
    a, b = _traced(ctx, [0.70, 0.80])
    c = 0.5 + 0.4 * np.cos(0.75)
    q = driver.crossing(ctx, a, b, c)
    assert q.omega == c and q.X[0] == pytest.approx(np.sin(0.75), abs=1e-12)
    assert np.dot(q.tangent, b.u - a.u) > 0          # oriented along the branch
