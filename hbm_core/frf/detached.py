"""Search for detached period-one branches: isolas and high-amplitude branches not connected to the
low-frequency end that response.trace_window starts from.

Continuation from the linear end finds every solution on that one curve of S(X, omega) = 0 (Eq. 46),
nothing else. A gear pair with backlash can have other curves: double-sided-impact ("rattle") orbits
of large amplitude that never join the primary branch. They are searched for at a few
frequencies, by two kinds of seeds:

* time integration (Eq. 31a, the event-located DOP853 of timedomain.py) from high-energy states, a
  short run, then the HBM coefficients of the last period fitted by least squares and corrected by
  Newton: finds the attracting orbits whose basins hold a start (the dangerous ones), ~0.04 ms a period;
* Newton from double-sided-impact shapes x = x_s + A cos(phi - theta): finds unstable orbits too; in
  the thorough mode deflated (Farrell, Beentjes & Birkisson 2016, SIAM J. Sci. Comput. 37(4) A2026):
  the residual is multiplied by prod_i (||X - X_i||^-2 + 1) over the solutions X_i known at that
  frequency, so Newton cannot converge to them again. The integration seeds are always deflated.

The default seeds only the frequencies where a known solution impacts (where every known solution keeps
contact, Eq. 31a is linear along it), and its runs stop once settled on a period-one orbit.

Every solution that is not on a known branch seeds a continuation (driver.trace) traced both ways from
it until it closes on itself (an isola) or leaves the traced range. The search proves nothing: it
records what it did (``Branch.search``: method, seeds, frequencies, budget, branches found).
"""

from __future__ import annotations

import time

import numpy as np
from scipy.linalg import lapack

from ..analysis.continuation import ContinuationResult, solve_fixed
from ..common.errors import ParameterError
from ..hbm.fourier import basis

SEARCH_MODES = ("none", "default", "thorough")

#: Budgets of the modes: search frequencies (spread over the traced range), time-integration starts
#: per frequency, their length in mesh periods and tolerance, Newton seeds of impact shape per frequency
#: (deflated or not), iterations per Newton solve. Chosen from measurements (a reported set with an isola and
#: two random sets with isolas, seeds 26 and 72 of its random distribution; at six frequencies inside
#: each isola): from one frequency inside, 2 integration starts reach the isola at 15 of 18 frequencies,
#: 2 impact shapes at 16, both together at 17 (none at 0.005 above a lower fold); 8 x 4 starts, 12 x (2 +
#: 2) and 10 x (2 + 2) all find the three isolas. The default takes 12 frequencies (an isola narrower
#: than ~20 % of its frequency can fall between them) with 2 + 2 seeds each: search 0.18 s CPU on Table
#: 1 (8 x 4 starts: 0.13 s; the primary continuation alone 0.16-0.18 s, with Floquet and landmarks about
#: twice that). Integration rtol 1e-6 (not 1e-8) and 20 Newton iterations (not 40) found the same at
#: 3/4 of the cost. Newton from the shapes is not deflated in the default: deflated, a seed without a
#: new solution nearby runs to maxiter (~5 ms), which doubled the search's cost.
#: The default seeds only the frequencies where a known solution impacts (``seeds_where``)
#: and stops a run once its Poincare map has settled (``settle``, SETTLE_CHUNK); a run that has not settled
#: on a period-one orbit seeds no Newton solve. Together they cut the default's cost by 2/3 on the
#: peers' problem and 1/3 on Table 1, and find the same detached branches on the 108 sets of the random
#: check and the reproducer (benchmarks/census_detached.py; docs/performance.md).
BUDGETS = {
    "none": {"frequencies": 0, "integration_starts": 0, "integration_periods": 0, "shape_seeds": 0},
    "default": {"frequencies": 12, "integration_starts": 2, "integration_periods": 100, "integration_rtol": 1e-6,
                "shape_seeds": 2, "deflate_shapes": False, "newton_maxiter": 20, "settle": True,
                "seeds_where": "impacts"},
    "thorough": {"frequencies": 20, "integration_starts": 6, "integration_periods": 200, "integration_rtol": 1e-8,
                 "shape_seeds": 8, "deflate_shapes": True, "newton_maxiter": 30},
}


def check_mode(search) -> str:
    if search not in SEARCH_MODES:
        raise ParameterError("search", search, "must be one of " + ", ".join(SEARCH_MODES))
    return search


# -- known solutions at one frequency ----------------------------------------------------------------
def crossings(ctx, infos, omega, closed=False) -> list:
    """Solutions X of the traced points ``infos`` at ``omega``: Newton from the chord of every pair of
    neighbours that straddles omega (where Newton fails, the chord's coefficients as a _Chord: a
    solution within the chord's length of them counts as known, not new)."""
    out = []
    n = len(infos)
    pairs = [(i, i + 1) for i in range(n - 1)] + ([(n - 1, 0)] if closed and n > 2 else [])
    for i, j in pairs:
        a, b = infos[i], infos[j]
        if not ((a.omega - omega) * (b.omega - omega) <= 0.0 and a.omega != b.omega):
            continue
        s = (omega - a.omega) / (b.omega - a.omega)
        guess = a.u + s * (b.u - a.u)
        guess[-1] = omega
        u, _, ok, _ = solve_fixed(ctx.problem.residual_u, guess, ctx.settings.tol)
        exact = ok and np.max(np.abs(u - guess)) <= np.max(np.abs(b.u - a.u))
        X = u[:-1].copy() if exact else guess[:-1].view(_Chord).copy()
        if exact and np.isfinite(X).all() and not any(_same(X, q) for q in out):
            out.append(X)
        elif not exact:
            X.reach = float(np.max(np.abs(b.u - a.u)))
            out.append(X)
    return out


class _Chord(np.ndarray):
    """Coefficients interpolated on a chord of a branch where Newton failed: a solution within the
    chord's length of them is taken to be the branch's (not new)."""
    reach = 0.0


def _same(X, Y, tol=1e-6) -> bool:
    if isinstance(Y, _Chord):
        return float(np.max(np.abs(np.asarray(X) - np.asarray(Y)))) <= Y.reach
    return float(np.max(np.abs(X - Y))) < tol * (1.0 + float(np.abs(Y).max()))


# -- seeds ---------------------------------------------------------------------------------------------
def deflated_newton(problem, X0, omega, roots, tol=1e-10, maxiter=40, shift=1.0, power=2):
    """Newton on the deflated residual prod_i (||X - r_i||^-p + shift) S(X, omega) (Farrell et al. 2016,
    Eq. 3.1): its update is the Newton update of S scaled by 1 / (1 - g . dX), g the gradient of the
    log of the deflation factor. Returns (X, converged, iterations)."""
    X = np.array(X0, dtype=float)
    cap = 2.0 * (1.0 + float(np.abs(X).max()))   # a bounded step: far seeds must not fly off
    for it in range(1, maxiter + 1):
        S, JX, _ = problem.residual(X, omega)
        if not np.isfinite(S).all():
            return X, False, it
        dX, info = lapack.dgesv(JX, -S)[2:]   # LAPACK directly: numpy's solve adds ~8 us of checks per call
        if info != 0:
            return X, False, it
        g = np.zeros_like(X)
        for r in roots:
            d = X - r
            q = float(np.dot(d, d))
            if q == 0.0:
                return X, False, it
            qp = q ** (-0.5 * power)
            g += (-power * qp / q) * d / (qp + shift)
        den = 1.0 - float(np.dot(g, dX))
        if den > 1e-12:  # else the plain Newton step (deflation would reverse it)
            dX = dX / den
        m = float(np.abs(dX).max())
        if m > cap:
            dX *= cap / m
        X = X + dX
        if np.abs(S).max() < tol and m < 1e3 * tol * (1.0 + np.abs(X).max()):
            return X, True, it
    S = problem.residual(X, omega, jac=False)
    return X, bool(np.abs(S).max() < tol), maxiter


def integration_starts(model, n) -> list:
    """n high-energy states (x, x') at phase 0, beyond both flanks, with and without velocity; the most
    productive first (measured on three isolas at six frequencies each: the first two reach them at 15
    of 18 frequencies, the next two at 13 and 12)."""
    xs = model.static_deflection()
    base = [(-2.0, 2.0), (2.0, -2.0), (xs + 3.0, 0.0), (0.0, 5.0),
            (xs - 3.0, 0.0), (xs + 4.5, 0.0), (xs - 4.5, 0.0), (0.0, -5.0)]
    return base[:n]


#: integration_seed's answer for a run that did not settle on a period-one orbit
UNSETTLED = "unsettled"

#: The runs of the search are checked every SETTLE_CHUNK mesh periods: a run whose phase-0 state (its
#: Poincare map) converges geometrically, with the distance still to go estimated below SETTLE_TOL
#: (relative), has settled on a period-one orbit, and is fitted there instead of after all its periods.
#: A run that does not settle (a slow transient, a period-n or chaotic motion) runs its full length as before.
SETTLE_CHUNK, SETTLE_TOL = 10, 1e-7


def integration_seed(integ, problem, omega, x0, v0, periods, n_fit=None, settle=False, unsettled=None):
    """HBM coefficients fitted (least squares) to the last mesh period of a run of ``periods`` periods
    from (x0, x') at phase 0 (``settle``: or of the run up to where it settled on a period-one orbit, see
    SETTLE_CHUNK), or None if the integration failed; ``unsettled`` (with ``settle``): returned instead for
    a run whose phase-0 state did not settle in ``periods``."""
    T = 2.0 * np.pi / omega
    integ.reset(0.0, float(x0), float(v0), 0.0, omega)
    chunk = SETTLE_CHUNK if settle else periods
    done, y_prev, step_prev = 0, None, np.inf
    settled = False
    while done < periods:
        done = min(periods, done + chunk)
        r = integ.advance(done * T, omega, wrap_phase=False)
        if not r.success:
            return None
        if settle and done < periods:
            y = integ.y[:2].copy()
            if y_prev is not None:
                step = float(np.max(np.abs(y - y_prev))) / (1.0 + float(np.abs(y).max()))
                rho = step / step_prev if 0.0 < step_prev < np.inf else 1.0
                if step == 0.0 or (rho < 0.5 and step * rho / (1.0 - rho) < SETTLE_TOL):
                    settled = True
                    break   # the map contracts: what remains of the transient is below SETTLE_TOL
                step_prev = step
            y_prev = y
    if settle and not settled and unsettled is not None:
        return unsettled
    n_fit = n_fit or 4 * problem.n
    ph = np.arange(n_fit) * (2.0 * np.pi / n_fit)
    t0 = integ.t
    r = integ.advance(t0 + T, omega, t_eval=t0 + ph / omega, wrap_phase=False)
    if not r.success:
        return None
    # uniform samples of one period: the DFT is the least-squares fit (lstsq would cost ~5 ms here)
    E = basis(ph, problem.R)
    X = (2.0 / n_fit) * (E.T @ r.y_eval[:, 0])
    X[0] *= 0.5
    return X


def impact_shapes(problem, omega, n) -> list:
    """n double-sided-impact shapes x = x_s + A cos(phi - theta) (the orbit reaches both flanks), the
    most productive first (Newton from them reached three isolas at 16 and 15 of 18 frequencies, the
    first two together at 16): A = 3.2 and 2.4 at theta = 0, then A = 3.2, 2.4, 1.6 at four phases."""
    X0 = np.zeros(problem.n)
    X0[0] = problem.model.static_deflection()
    out = []
    order = [(3.2, 0), (2.4, 0)] + [(A, q) for A in (3.2, 2.4, 1.6) for q in range(4) if (A, q) not in
                                    ((3.2, 0), (2.4, 0))]
    for k in range(n):
        A, q = order[k % len(order)]
        th = 0.5 * np.pi * q
        X = X0.copy()
        X[1], X[2] = A * np.cos(th), A * np.sin(th)
        out.append(X)
    return out


# -- tracing a detached branch -------------------------------------------------------------------------
def trace_detached(ctx, u0, lo, hi):
    """The branch through u0 traced both ways over [lo, hi] until it closes on itself (an isola: one
    trace, its last point its first) or leaves the range at both ends. Returns
    (infos in branch order, result, grazing passages, closed)."""
    from .driver import trace
    state = {"far": 0.0, "prev": u0}

    def closes(u):
        """The step from the previous point to u passed the start u0 (u0 lies on the chord, between its
        ends), after the branch had gone away from u0: the branch is a closed curve."""
        prev, state["prev"] = state["prev"], u
        seg = u - prev
        L2 = float(np.dot(seg, seg))
        state["far"] = max(state["far"], float(np.linalg.norm(u - u0)))
        if L2 == 0.0 or state["far"] <= 5.0 * np.sqrt(L2):
            return None
        s = float(np.dot(u0 - prev, seg)) / L2
        if 0.0 <= s <= 1.0 and np.linalg.norm(prev + s * seg - u0) < 0.5 * np.sqrt(L2):
            return "closed on itself (an isola)"
        return None

    up, res_up, np_up = trace(ctx, u0, lo, hi, "up", stop=closes)
    if res_up.success and res_up.message.startswith("closed"):
        up[-1] = up[0]   # the last step passed the start: end the loop on it
        return up, res_up, np_up, True
    state.update(far=0.0, prev=u0)
    down, res_dn, np_dn = trace(ctx, u0, lo, hi, "down", stop=closes)
    for info in down:
        if info.tangent is not None:
            info.tangent = -info.tangent
    infos = down[::-1] + up[1:]
    ok = res_up.success and res_dn.success
    msg = (f"traced both ways from omega = {float(u0[-1]):.6g}: down {res_dn.message}; up {res_up.message}")
    res = ContinuationResult(success=ok, message=msg, nsteps=res_up.nsteps + res_dn.nsteps,
                             nrejected=res_up.nrejected + res_dn.nrejected, nfev=res_up.nfev + res_dn.nfev)
    return infos, res, np_up + np_dn, False


# -- the search ----------------------------------------------------------------------------------------
def search_frequencies(lo, hi, n) -> np.ndarray:
    """n frequencies spread geometrically over [lo, hi] (the resonances of Eq. 31a at 1/k and 2 are
    spread so), off the ends (a trace starting on a bound leaves at once)."""
    if n <= 0:
        return np.zeros(0)
    return np.geomspace(lo, hi, n + 2)[1:-1]


def search(ctx, traced, lo, hi, mode="default"):
    """Detached branches of S(X, omega) = 0 over [lo, hi], apart from the traced primary points
    ``traced`` (driver.PointInfo list). Returns (list of (infos, res, npass, closed, seed record),
    search record: the budget, the seeds, and per frequency the solutions known, seeds converged, new)."""
    from ..timedomain.integrator import Integrator
    from .driver import contact_kept
    b = BUDGETS[check_mode(mode)]
    t0 = time.perf_counter()
    prob = ctx.problem
    freqs = search_frequencies(lo, hi, b["frequencies"])
    rtol = b.get("integration_rtol", 1e-8)
    integ = Integrator(prob.model, rtol=rtol, atol=1e-2 * rtol) if b["integration_starts"] else None
    found, per_freq = [], []
    n_seeds = n_conv = n_new = 0
    for w in freqs:
        w = float(w)
        known = crossings(ctx, traced, w)
        for f in found:
            known += crossings(ctx, f[0], w, f[3])
        row = {"omega": w, "known": len(known), "seeds": 0, "converged": 0, "new": 0}
        per_freq.append(row)
        seeds = []
        starts = integration_starts(prob.model, b["integration_starts"])
        shapes = impact_shapes(prob, w, b["shape_seeds"])
        if b.get("seeds_where") == "impacts" and known and not any(
                isinstance(q, _Chord) or not contact_kept(prob, *prob.extrema(q)) for q in known):
            # Every known solution at w keeps contact: Eq. (31a) is linear along it and the forcing drives
            # no impact there. The seeds (half the cost of a default call on Table 1 and the peers' problem,
            # none of it finding anything) are spent where a known solution impacts: the nonlinear range,
            # where every detached branch of the random check was found (benchmarks/census_detached.py).
            starts, shapes = [], []
            row["skipped"] = "every known solution keeps contact"
        for x0, v0 in starts:
            X = integration_seed(integ, prob, w, x0, v0, b["integration_periods"], settle=b.get("settle", False),
                                 unsettled=UNSETTLED if b.get("settle") else None)
            if X is UNSETTLED:
                # not (yet) a period-one motion: its last period is no period-one seed (the deflated Newton
                # from the fit of a period-2 or chaotic motion ran to maxiter)
                n_seeds += 1
                row["seeds"] += 1
            elif X is not None:
                seeds.append(("time integration", (x0, v0), X))
        seeds += [("Newton" + (", deflated" if b.get("deflate_shapes", True) else ""), "impact shape", X)
                  for X in shapes]
        for kind, start, X0 in seeds:
            n_seeds += 1
            row["seeds"] += 1
            if kind == "time integration" and any(_same(X0, q, 1e-4) for q in known):
                continue   # the run settled on a known orbit
            # deflation keeps Newton off the known solutions, but from a seed with no new solution nearby it
            # then runs to maxiter (~5 ms): the default deflates only the integration seeds
            deflate = kind == "time integration" or kind.endswith("deflated")
            X, ok, _ = deflated_newton(prob, X0, w, known if deflate else [], ctx.settings.tol,
                                       b.get("newton_maxiter", 40))
            if not ok:
                continue
            n_conv += 1
            row["converged"] += 1
            if any(_same(X, q) for q in known):
                continue
            n_new += 1
            row["new"] += 1
            u0 = np.append(X, w)
            infos, res, npass, closed = trace_detached(ctx, u0, lo, hi)
            seed = {"method": kind, "start": list(start) if isinstance(start, tuple) else start,
                    "omega": w, "rms": float(np.sqrt(0.5 * np.sum(X[1:] ** 2)))}
            found.append((infos, res, npass, closed, seed))
            known += crossings(ctx, infos, w, closed)
            if not any(_same(X, q) for q in known):
                known.append(X)
    record = {"mode": mode, "method": _METHOD, "budget": dict(b), "range": [float(lo), float(hi)],
              "frequencies": [float(w) for w in freqs],
              "integration_starts": [list(q) for q in integration_starts(prob.model, b["integration_starts"])],
              "shapes": [[float(np.hypot(X[1], X[2])), float(np.arctan2(X[2], X[1]))]
                         for X in impact_shapes(prob, 1.0, b["shape_seeds"])],
              "seeds": n_seeds, "seeds_converged": n_conv, "new_solutions": n_new, "branches_found": len(found),
              "per_frequency": per_freq, "time_s": time.perf_counter() - t0}
    return found, record


_METHOD = ("at each search frequency (default: each where a known solution impacts): time integration (DOP853, "
           "event-located) from high-energy starts, the last period's Fourier coefficients (of a run settled on "
           "a period-one orbit) corrected by deflated Newton (Farrell et al. 2016; the solutions "
           "known there deflated); Newton from double-sided-impact shapes (deflated in the thorough mode); each "
           "new solution traced both ways by continuation until it closes (isola) or leaves the range")


def attach(ctx, br, tr, mode, omega_min, omega_max, events=True, stability=True):
    """Run the search (``mode``) over the range the primary branch ``br`` was traced over (``tr``, a
    response.WindowTrace), keep each detached branch's part inside [omega_min, omega_max] as a Branch of
    its own in ``br.detached`` (Floquet and landmarks as for the primary branch), record the search in
    ``br.search`` and say what was searched in ``br.message``. ``br.success`` stays True only if the
    primary branch covered the window and every detached branch was traced to its end."""
    from .driver import clip, make_branch, segments
    mode = check_mode(mode)
    lo, hi = tr.traced_range
    t0 = time.perf_counter()
    if mode == "none" or not (np.isfinite(lo) and np.isfinite(hi)):
        found, rec = [], {"mode": mode, "method": "none: only the branch connected to the low-frequency end",
                          "budget": dict(BUDGETS["none"]), "range": [float(lo), float(hi)], "frequencies": [],
                          "seeds": 0, "seeds_converged": 0, "new_solutions": 0, "branches_found": 0, "time_s": 0.0}
    else:
        found, rec = search(ctx, tr.traced, lo, hi, mode)
    problems, kept = [], []
    for k, (infos, res, npass, closed, seed) in enumerate(found):
        clipped, breaks = [], []
        clip(ctx, infos, omega_min, omega_max, clipped, breaks)
        om = [q.omega for q in infos]
        shape = "an isola" if closed else "a branch leaving the traced range"
        what = f"{shape} over omega {min(om):.4g}-{max(om):.4g}"
        if not res.success:
            problems.append(f"detached branch {k + 1} ({what}) not traced to its end: {res.message}")
        if not clipped:
            continue   # it does not enter the window
        sub = make_branch(ctx, clipped, res, npass, br.params, events, stability, time.perf_counter(),
                           {"omega_min": omega_min, "omega_max": omega_max}, breaks=breaks,
                           stats_extra={"segments": segments(breaks, len(clipped)), "points_traced": len(infos)})
        sub.origin = {"type": "detached", "closed": bool(closed), "omega_range": [min(om), max(om)],
                      "seed": seed}
        sub.message = f"{what} ({res.message})"
        kept.append(sub)
    rec["branches_in_window"] = len(kept)
    rec["time_total_s"] = time.perf_counter() - t0
    br.detached, br.search = kept, rec
    br.stats["time_detached_s"] = rec["time_total_s"]
    n_f = len(rec["frequencies"])
    if mode == "none":
        said = "detached-branch search: none (branches not connected to the low-frequency end were not looked for)"
    else:
        said = (f"detached-branch search ({mode}): {rec['seeds']} seeds at {n_f} frequencies, "
                f"{len(found)} branch{'' if len(found) == 1 else 'es'} found")
        if len(kept) != len(found):
            said += f" ({len(kept)} inside the window)"
        if kept:
            said += ": " + "; ".join(s.message.split(" (")[0] for s in kept)
    head = (f"primary branch complete over [{omega_min:g}, {omega_max:g}] ({br.message})" if br.success
            else br.message)
    br.message = "; ".join([head, said] + problems)
    br.success = bool(br.success and not problems)
    return br
