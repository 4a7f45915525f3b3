"""Branch switching at period doublings: period-1 -> period-2 -> period-4 ... branches.

At a period doubling of a period-n solution X (a Floquet multiplier through -1) a period-2n branch
bifurcates. In the harmonics of omega / 2n the period-n solution has only even harmonics (its
harmonic k becomes 2k); the period-2n problem's Jacobian there splits into an even and an odd block
(the solution is invariant under the shift by n mesh periods, which flips the sign of the odd
harmonics), and the odd block is singular exactly at the period doubling. Its null vector v is the
bifurcating direction: the first point of the new branch is found on the hyperplane normal to (v, 0)
at a small distance eps along v, and the branch is continued from there away from the doubling. It
ends where its odd harmonics vanish again (it has rejoined the period-n branch at another period
doubling) or at the frequency bounds.
"""

from __future__ import annotations

import time

import numpy as np

from ..analysis.continuation import correct
from ..hbm.problem import HBMProblem
from . import driver


def embed(X, R_from: int) -> np.ndarray:
    """Coefficients of a period-n solution (R_from harmonics of omega/n) in the harmonics of omega/2n."""
    X2 = np.zeros(2 * (2 * R_from) + 1)
    X2[0] = X[0]
    for k in range(1, R_from + 1):
        X2[2 * (2 * k) - 1], X2[2 * (2 * k)] = X[2 * k - 1], X[2 * k]
    return X2


def odd_indices(R: int) -> np.ndarray:
    return np.array([i for k in range(1, R + 1, 2) for i in (2 * k - 1, 2 * k)], dtype=int)


def odd_norm(X, R) -> float:
    return float(np.linalg.norm(np.asarray(X)[odd_indices(R)]))


def switch(ctx, info, eps: float = 3e-3):
    """(context of the period-2n problem, first point u on its branch, orientation) at the period
    doubling ``info`` (a located PointInfo of the period-n branch), or None."""
    pn = ctx.problem
    p2 = HBMProblem(pn.params, R=2 * pn.R, aft=pn.aft, period=2 * pn.period)
    X2 = embed(info.X, pn.R)
    w = info.omega
    _, JX, _ = p2.residual(X2, w)
    odd = odd_indices(p2.R)
    _, sv, Vt = np.linalg.svd(JX[np.ix_(odd, odd)])
    v = np.zeros(p2.n)
    v[odd] = Vt[-1]
    t = np.append(v, 0.0)
    ones = np.ones(p2.n + 1)
    scale = 1.0 + float(np.max(np.abs(info.X)))
    for e in (eps, 3 * eps, 10 * eps):
        u, J, _, ok, _, _ = correct(p2.residual_u, np.append(X2 + e * scale * v, w), t, ones, ctx.settings.tol, 30)
        if ok and odd_norm(u[:-1], p2.R) > 0.1 * e * scale:
            ctx2 = driver.Context(p2, ctx.analyzer, ctx.settings)
            return ctx2, u, t, float(sv[-1] / sv[0])
    return None


def period_doubling_branches(ctx, branch, depth, omega_min, omega_max, progress=None, window=None) -> list:
    """The period-2n branches born at the period doublings of ``branch`` (and recursively to ``depth``),
    traced over [omega_min, omega_max]; with ``window`` = (lo, hi) each is clipped to it (in segments where
    it leaves and comes back; one that never enters it is left out), its stability and landmarks computed
    there only."""
    out = []
    pds = [e for e in branch.events if e.type == "period_doubling" and e.located and e.info is not None]
    done = set()  # doublings a branch already ended at (rejoined there): not started again
    for i, e in enumerate(pds):
        if i in done:
            continue
        t0 = time.perf_counter()
        sw = switch(ctx, e.info)
        if sw is None:
            continue
        ctx2, u0, orient, sing = sw
        R2 = ctx2.problem.R

        pd_w = np.array([q.omega for q in pds])
        state = {"max": odd_norm(u0[:-1], R2), "n": 0, "w0": float(u0[-1])}

        def stop(u, R2=R2, pd_w=pd_w, state=state):
            """At a period doubling the branch passes to its mirror image (shifted by n mesh periods):
            stop when it is back at one of the parent's doublings with small odd harmonics."""
            o = odd_norm(u[:-1], R2)
            state["max"] = max(state["max"], o)
            state["n"] += 1
            w = float(u[-1])
            left = state["n"] > 5 and abs(w - state["w0"]) > 1e-3 or state["n"] > 50
            if left and o < 0.3 * state["max"] and np.min(np.abs(pd_w - w)) < 5e-3:
                return ("rejoined the period-%d branch at its period doubling near omega = %.4f"
                        % (ctx.problem.period, pd_w[np.argmin(np.abs(pd_w - w))]))
            return None

        infos, res, npass = driver.trace(ctx2, u0, omega_min, omega_max, "up", orient=orient, progress=progress,
                                   stop=stop)
        if not infos:
            continue
        clip = window is not None and window != (omega_min, omega_max)
        whole = not clip or depth > 1     # Floquet and landmarks on the whole sub-branch: it is output or a parent
        sub = driver.make_branch(ctx2, infos, res, npass, branch.params, whole, whole, t0,
                           {"omega_min": omega_min, "omega_max": omega_max})
        sub.origin = {"type": "period_doubling", "omega": e.omega, "parent_period": ctx.problem.period,
                      "odd_block_singularity": sing}
        if res.message.startswith("rejoined"):
            end = infos[-1].omega
            infos.pop()  # the last point is on the way to the mirror image
            j = min(range(len(pds)), key=lambda k: abs(pds[k].omega - end))
            if j != i and abs(pds[j].omega - end) < 0.05:
                done.add(j)
        if not clip:
            out.append(sub)
        else:
            clipped, breaks = [], []
            driver.clip(ctx2, infos, window[0], window[1], clipped, breaks)
            if clipped:
                part = driver.make_branch(ctx2, clipped, res, npass, branch.params, True, True, t0,
                                    {"omega_min": window[0], "omega_max": window[1]}, breaks=breaks,
                                    stats_extra={"segments": driver.segments(breaks, len(clipped))})
                part.origin = sub.origin
                out.append(part)
        if depth > 1:   # born on the whole sub-branch, clipped as this one
            out.extend(period_doubling_branches(ctx2, sub, depth - 1, omega_min, omega_max, progress, window))
    return out
