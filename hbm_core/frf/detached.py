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
contact, Eq. 31a is linear along it); its runs stop once settled on a period-one orbit, once near a known
stable solution, or after a first pass of 30 periods if they are not approaching a period-one orbit; its
shape Newton solves stop once converging onto a known solution or when they make no progress, and the
second shape is tried only where the first did not reach a known solution (``BUDGETS``).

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
#: Issue 31 made the first pass cheaper again (``first_pass``, ``stop_near_known``, ``newton_stop_near_known``,
#: ``shapes_only_off_known``, ``newton_give_up``, ``lazy_known``: the known solutions solved by Newton only when a
#: seed needs them to 1e-6; see integration_seed, deflated_newton and search), measured on
#: every seed of the 108 census sets: the 17 runs that reached a detached branch moved by < 7e-4 a period over
#: periods 21-30 (the first pass stops a run that moved by > 1e-2 in each of them; a run contracting
#: geometrically from its start that does would need more than the 100 periods to settle); none came within
#: 4 % of a known solution (a run within 1 % of a known stable one, closing in, is stopped); no detached branch
#: was found by a second shape where the first converged onto a known solution (494 frequencies had both on
#: known ones); of the 26 shape solves that reached a detached branch the slowest had its residual at 0.052 of
#: the seed's after 10 iterations, while 330 of the 667 that failed stayed above 1/4 of it (they ran to
#: iteration 20).
BUDGETS = {
    "none": {"frequencies": 0, "integration_starts": 0, "integration_periods": 0, "shape_seeds": 0},
    "default": {"frequencies": 12, "integration_starts": 2, "integration_periods": 100, "integration_rtol": 1e-6,
                "shape_seeds": 2, "deflate_shapes": False, "newton_maxiter": 20, "settle": True,
                "seeds_where": "impacts", "first_pass": {"periods": 30, "moves_over": 1e-2},
                "stop_near_known": 1e-2, "newton_stop_near_known": 1e-2, "shapes_only_off_known": True,
                "lazy_known": True,
                "newton_give_up": {"iterations": 10, "residual_over": 0.25}},
    "thorough": {"frequencies": 20, "integration_starts": 6, "integration_periods": 200, "integration_rtol": 1e-8,
                 "shape_seeds": 8, "deflate_shapes": True, "newton_maxiter": 30},
}


def check_mode(search) -> str:
    if search not in SEARCH_MODES:
        raise ParameterError("search", search, "must be one of " + ", ".join(SEARCH_MODES))
    return search


# -- known solutions at one frequency ----------------------------------------------------------------
def crossings_pairs(infos, omega, closed=False) -> list:
    """The neighbour pairs of ``infos`` that straddle omega (one solution each)."""
    n = len(infos)
    pairs = [(i, i + 1) for i in range(n - 1)] + ([(n - 1, 0)] if closed and n > 2 else [])
    return [(i, j) for i, j in pairs if (infos[i].omega - omega) * (infos[j].omega - omega) <= 0.0
            and infos[i].omega != infos[j].omega]


def crossings(ctx, infos, omega, closed=False) -> list:
    """Solutions X of the traced points ``infos`` at ``omega``: Newton from the chord of every pair of
    neighbours that straddles omega (where Newton fails, the chord's coefficients as a _Chord: a
    solution within the chord's length of them counts as known, not new)."""
    out = []
    for i, j in crossings_pairs(infos, omega, closed):
        a, b = infos[i], infos[j]
        guess = _hermite(a, b, omega)
        u, _, ok, _ = solve_fixed(ctx.problem.residual_u, guess, ctx.settings.tol)
        exact = ok and np.max(np.abs(u - guess)) <= np.max(np.abs(b.u - a.u))
        X = u[:-1].copy() if exact else guess[:-1].view(_Chord).copy()
        if exact and np.isfinite(X).all() and not any(_same(X, q) for q in out):
            out.append(X)
        elif not exact:
            X.reach = float(np.max(np.abs(b.u - a.u)))
            out.append(X)
    return out


def _hermite(a, b, omega):
    """The point at omega between the traced neighbours a and b: on the cubic Hermite curve through them
    with their unit tangents (error ~ step^4 instead of the chord's step^2: Newton from it needs one
    iteration less), or on the chord where a tangent is missing or does not point from a to b."""
    chord = b.u - a.u
    s = (omega - a.omega) / (b.omega - a.omega)
    ta, tb = a.tangent, b.tangent
    h = float(np.sqrt(np.dot(chord, chord)))
    if ta is not None and tb is not None and h > 0.0 and np.dot(ta, chord) > 0.0 and np.dot(tb, chord) > 0.0:
        # omega(sigma) = a.omega + h ta_w H10 + (b.omega - a.omega) H01 + h tb_w H11 (Hermite basis)
        c0, c1 = a.omega, h * float(ta[-1])
        d_om, e1 = b.omega - a.omega, h * float(tb[-1])
        # omega(sigma) = c0 + c1 sigma + (3 d - 2 c1 - e1) sigma^2 + (c1 + e1 - 2 d) sigma^3
        q2, q3 = 3.0 * d_om - 2.0 * c1 - e1, c1 + e1 - 2.0 * d_om
        sg = s
        for _ in range(8):
            f = c0 + sg * (c1 + sg * (q2 + sg * q3)) - omega
            df = c1 + sg * (2.0 * q2 + 3.0 * sg * q3)
            if df == 0.0:
                break
            step = f / df
            sg -= step
            if abs(step) < 1e-14:
                break
        if 0.0 <= sg <= 1.0:
            s2, s3 = sg * sg, sg * sg * sg
            guess = ((2 * s3 - 3 * s2 + 1) * a.u + (s3 - 2 * s2 + sg) * h * ta + (-2 * s3 + 3 * s2) * b.u
                     + (s3 - s2) * h * tb)
            guess[-1] = omega
            return guess
    guess = a.u + s * chord
    guess[-1] = omega
    return guess


class _Chord(np.ndarray):
    """Coefficients interpolated on a chord of a branch where Newton failed: a solution within the
    chord's length of them is taken to be the branch's (not new)."""
    reach = 0.0


def _same(X, Y, tol=1e-6) -> bool:
    if isinstance(Y, _Chord):
        return float(np.max(np.abs(np.asarray(X) - np.asarray(Y)))) <= Y.reach
    return float(np.max(np.abs(X - Y))) < tol * (1.0 + float(np.abs(Y).max()))


# -- seeds ---------------------------------------------------------------------------------------------
def deflated_newton(problem, X0, omega, roots, tol=1e-10, maxiter=40, shift=1.0, power=2, stop_near=(),
                    near_tol=1e-3, give_up=None):
    """Newton on the deflated residual prod_i (||X - r_i||^-p + shift) S(X, omega) (Farrell et al. 2016,
    Eq. 3.1): its update is the Newton update of S scaled by 1 / (1 - g . dX), g the gradient of the
    log of the deflation factor. Returns (X, converged, iterations, why), why one of "converged", "known",
    "no progress", "failed".

    ``stop_near``: solutions known at omega; the iteration stops ("known", not converged) once it is
    within ``near_tol`` (relative) of one of them and its update lands 10 x closer to it (Newton's
    quadratic convergence onto that solution: its last iterations would only polish a known solution).
    ``give_up`` = (k, f): stop ("no progress") after k iterations if no residual so far was below f times
    the seed's (measured: docs/performance.md)."""
    X = np.array(X0, dtype=float)
    cap = 2.0 * (1.0 + float(np.abs(X).max()))   # a bounded step: far seeds must not fly off
    near = [(q, near_tol * (1.0 + float(np.abs(q).max()))) for q in stop_near if not isinstance(q, _Chord)]
    r0 = r_min = None
    for it in range(1, maxiter + 1):
        S, JX, _ = problem.residual(X, omega)
        if not np.isfinite(S).all():
            return X, False, it, "failed"
        r = float(np.abs(S).max())
        if r0 is None:
            r0 = r_min = r
        r_min = min(r_min, r)
        if give_up is not None and it > give_up[0] and r_min > give_up[1] * r0:
            return X, False, it, "no progress"
        dX, info = lapack.dgesv(JX, -S)[2:]   # LAPACK directly: numpy's solve adds ~8 us of checks per call
        if info != 0:
            return X, False, it, "failed"
        if roots:
            g = np.zeros_like(X)
            for q in roots:
                d = X - q
                qq = float(np.dot(d, d))
                if qq == 0.0:
                    return X, False, it, "failed"
                qp = qq ** (-0.5 * power)
                g += (-power * qp / qq) * d / (qp + shift)
            den = 1.0 - float(np.dot(g, dX))
            if den > 1e-12:  # else the plain Newton step (deflation would reverse it)
                dX = dX / den
        m = float(np.abs(dX).max())
        if m > cap:
            dX *= cap / m
        X_new = X + dX
        for q, tq in near:
            e = float(np.abs(X - q).max())
            if e < tq and float(np.abs(X_new - q).max()) < 0.1 * e:
                return X_new, False, it, "known"
        X = X_new
        if r < tol and m < 1e3 * tol * (1.0 + np.abs(X).max()):
            return X, True, it, "converged"
    S = problem.residual(X, omega, jac=False)
    ok = bool(np.abs(S).max() < tol)
    return X, ok, maxiter, "converged" if ok else "failed"


def integration_starts(model, n) -> list:
    """n high-energy states (x, x') at phase 0, beyond both flanks, with and without velocity; the most
    productive first (measured on three isolas at six frequencies each: the first two reach them at 15
    of 18 frequencies, the next two at 13 and 12)."""
    xs = model.static_deflection()
    base = [(-2.0, 2.0), (2.0, -2.0), (xs + 3.0, 0.0), (0.0, 5.0),
            (xs - 3.0, 0.0), (xs + 4.5, 0.0), (xs - 4.5, 0.0), (0.0, -5.0)]
    return base[:n]


#: integration_seed's answers for a run that gives no period-one seed: it did not settle on a period-one orbit
#: in its periods, it was stopped after the first pass (not approaching a period-one orbit), or it was stopped
#: near a known stable solution
UNSETTLED, NOT_APPROACHING, NEAR_KNOWN = "unsettled", "not approaching", "near known"

#: The runs of the default search are checked every SETTLE_CHUNK mesh periods on their phase-0 states y_k (the
#: Poincare map, logged every period). A run has settled on a period-one orbit when its 10-period step
#: |y_k - y_(k-10)| contracts (ratio rho < 1/2 to the 10 periods before) with the distance still to go,
#: estimated by step rho / (1 - rho), below SETTLE_TOL (relative), and its one-period step is at most twice
#: that (else it settled on a period-2 or period-5 orbit: their 10-period step vanishes too; the fit of such a
#: run sent a Newton solve to maxiter); it is fitted there instead of after all its periods. A run that does
#: not settle (a slow transient, a period-n or chaotic motion) runs its full length unless stopped by the
#: first pass or near a known solution (``integration_seed``).
SETTLE_CHUNK, SETTLE_TOL = 5, 1e-7


def _rel(a, b) -> float:
    """max |a - b| / (1 + max |a|) of two states (x, x') (plain floats: numpy's reductions cost ~5 us each)."""
    a0, a1 = float(a[0]), float(a[1])
    return max(abs(a0 - float(b[0])), abs(a1 - float(b[1]))) / (1.0 + max(abs(a0), abs(a1)))


def integration_seed(integ, problem, omega, x0, v0, periods, n_fit=None, settle=False, unsettled=None,
                     first_pass=None, near=None):
    """HBM coefficients fitted (least squares) to the last mesh period of a run of ``periods`` periods
    from (x0, x') at phase 0 (``settle``: or of the run up to where it settled on a period-one orbit, see
    SETTLE_CHUNK), or None if the integration failed; ``unsettled`` (with ``settle``): returned instead for
    a run whose phase-0 state did not settle in ``periods``. With ``settle`` also:

    * ``first_pass`` = (k, s): a run whose phase-0 state moved by more than s (relative) in every one of
      its last 10 periods at k periods (the first check at or after k) is stopped there (NOT_APPROACHING):
      it is not near a period-one orbit, and to settle within ``periods`` it would have to be caught by one
      and contract fast;
    * ``near`` = (states, tol, stable): a run whose phase-0 state is within tol (relative to the known
      state) of one of the phase-0 states of the known solutions, closer in each of its last two periods,
      is stopped (NEAR_KNOWN) if ``stable(i)`` says that known solution i is stable (the run converges to it).

    Returns (answer, periods run)."""
    T = 2.0 * np.pi / omega
    integ.reset(0.0, float(x0), float(v0), 0.0, omega)
    if not settle:
        r = integ.advance(periods * T, omega, wrap_phase=False)
        if not r.success:
            return None, periods
        return _fit_period(integ, problem, omega, n_fit), periods
    Y = np.empty((periods + 1, 2))   # the phase-0 states y_k, k periods from the start
    Y[0] = x0, v0
    if near is not None:
        states, tol, stable = near
        Q = np.array(states, dtype=float).reshape(-1, 2)
        q_scale = 1.0 + np.abs(Q).max(axis=1) if len(Q) else np.zeros(0)
        dist, which = np.full(periods + 1, np.inf), np.full(periods + 1, -1)
    done = 0
    while done < periods:
        n = min(SETTLE_CHUNK, periods - done)
        # the states at the ends of the chunk's periods: the phase-0 log inside the chunk (~25 us a call less
        # than t_eval's dense output), the chunk's end; a log that misses one leaves them unknown (NaN: no test
        # below passes on them)
        t_start = integ.t
        r = integ.advance((done + n) * T, omega, wrap_phase=False, poincare=True)
        if not r.success:
            return None, done + n
        pc = r.poincare
        pc = pc[(pc[:, 0] > t_start + 0.5 * T) & (pc[:, 0] < integ.t - 0.5 * T)]
        Y[done + 1:done + n] = pc[:, 1:3] if len(pc) == n - 1 else np.nan
        Y[done + n] = integ.y[:2]
        a, done = done + 1, done + n
        if near is not None and len(Q):
            D = np.abs(Y[a:done + 1, None, :] - Q[None, :, :]).max(axis=2) / q_scale
            which[a:done + 1] = D.argmin(axis=1)
            dist[a:done + 1] = D.min(axis=1)
            i = which[done]
            if dist[done] < tol and which[done - 1] == which[done - 2] == i \
                    and dist[done] < dist[done - 1] < dist[done - 2] and stable(int(i)):
                return NEAR_KNOWN, done
        if done >= 20 and done < periods:
            step, prev = _rel(Y[done], Y[done - 10]), _rel(Y[done - 10], Y[done - 20])
            rho = step / prev if prev > 0.0 else 1.0
            if (step == 0.0 or (rho < 0.5 and step * rho / (1.0 - rho) < SETTLE_TOL)) \
                    and _rel(Y[done], Y[done - 1]) <= 2.0 * step + SETTLE_TOL:
                # the map contracts: what remains of the transient is below SETTLE_TOL
                return _fit_period(integ, problem, omega, n_fit), done
        if first_pass is not None and done - n < first_pass[0] <= done < periods:   # once, at its end
            Z = Y[done - 10:done + 1]
            moved = np.abs(np.diff(Z, axis=0)).max(axis=1) / (1.0 + np.abs(Z[1:]).max(axis=1))
            if moved.min() > first_pass[1]:
                return NOT_APPROACHING, done
    if unsettled is not None:
        return unsettled, done
    return _fit_period(integ, problem, omega, n_fit), done


def _fit_period(integ, problem, omega, n_fit=None):
    """The HBM coefficients of the next mesh period of the run (from phase 0), or None."""
    T = 2.0 * np.pi / omega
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


def _contact_kept_between(ctx, infos, omega, closed=False):
    """True if at omega the branch ``infos`` has a crossing and every neighbour pair that straddles omega keeps
    contact at both ends (driver.contact_kept): the solutions between them keep it too (a trace steps
    through grazing: a graze between two points in contact would be a located grazing point between them),
    so they need no Newton solve to tell."""
    from .driver import contact_kept
    pairs = crossings_pairs(infos, omega, closed)
    for i, j in pairs:
        a, b = infos[i], infos[j]
        if not (contact_kept(ctx.problem, a.min_x, a.max_x) and contact_kept(ctx.problem, b.min_x, b.max_x)):
            return False
    return bool(pairs)


def _impacts_between(ctx, infos, omega, closed=False):
    """True if a neighbour pair of ``infos`` that straddles omega impacts at both ends (neither keeps contact,
    driver.contact_kept): the solution between them impacts."""
    from .driver import contact_kept
    p = ctx.problem
    return any(not contact_kept(p, infos[i].min_x, infos[i].max_x)
               and not contact_kept(p, infos[j].min_x, infos[j].max_x)
               for i, j in crossings_pairs(infos, omega, closed))


def search(ctx, traced, lo, hi, mode="default"):
    """Detached branches of S(X, omega) = 0 over [lo, hi], apart from the traced primary points
    ``traced`` (driver.PointInfo list). Returns (list of (infos, res, npass, closed, seed record),
    search record: the budget, the seeds, what became of them, and per frequency the solutions known,
    seeds converged, new)."""
    from ..timedomain.integrator import Integrator
    from .driver import contact_kept
    b = BUDGETS[check_mode(mode)]
    t0 = time.perf_counter()
    prob = ctx.problem
    freqs = search_frequencies(lo, hi, b["frequencies"])
    rtol = b.get("integration_rtol", 1e-8)
    integ = Integrator(prob.model, rtol=rtol, atol=1e-2 * rtol) if b["integration_starts"] else None
    # the known solutions' monodromy (a run near one stops if it is stable), at the runs' tolerance: the
    # multipliers are compared with STABLE_MARGIN, not reported
    var = Integrator(prob.model, rtol=rtol, atol=1e-2 * rtol, variational=True) if b.get("stop_near_known") else None
    settle = b.get("settle", False)
    fp = b.get("first_pass")
    first_pass = (fp["periods"], fp["moves_over"]) if fp else None
    gu = b.get("newton_give_up")
    give_up = (gu["iterations"], gu["residual_over"]) if gu else None
    near_tol = b.get("stop_near_known")
    newton_near = b.get("newton_stop_near_known")
    all_starts = integration_starts(prob.model, b["integration_starts"])
    all_shapes = impact_shapes(prob, 1.0, b["shape_seeds"])   # the shapes do not depend on omega
    found, per_freq = [], []
    n_seeds = n_conv = n_new = 0
    runs = {"settled": 0, "near a known stable solution": 0, "not approaching a period-one orbit": 0,
            "unsettled": 0, "failed": 0}
    newton = {"converged": 0, "onto a known solution": 0, "no progress": 0, "failed": 0}
    periods_run = shapes_skipped = 0
    for w in freqs:
        w = float(w)
        row = {"omega": w, "known": 0, "seeds": 0, "converged": 0, "new": 0}
        per_freq.append(row)
        if b.get("seeds_where") == "impacts" and _contact_kept_between(ctx, traced, w) and all(
                _contact_kept_between(ctx, f[0], w, f[3]) for f in found):
            # (the cheap form of the test below: from the traced points, no Newton solve)
            row["known"] = len(crossings_pairs(traced, w)) + sum(len(crossings_pairs(f[0], w, f[3])) for f in found)
            row["skipped"] = "every known solution keeps contact"
            continue
        branches = [(traced, False)] + [(f[0], f[3]) for f in found]
        holder = [None]   # the known solutions at w (Newton from the traced neighbours), solved when needed

        def exact_known(holder=holder, branches=branches, w=w):
            if holder[0] is None:
                holder[0] = [q for infos, closed in branches for q in crossings(ctx, infos, w, closed)]
            return holder[0]
        approx = None
        if b.get("lazy_known") and any(_impacts_between(ctx, infos, w, closed) for infos, closed in branches):
            # a known solution impacts (both traced neighbours of one do): w is seeded. Its known solutions
            # are solved only when a seed needs them to 1e-6 (a run settled, a Newton converged); until then
            # the runs and the shapes' Newton compare with the cubic Hermite points between the neighbours
            # (within ~1e-4 of them: the comparisons there are to 1e-2)
            approx = [_hermite(infos[i], infos[j], w)[:-1] for infos, closed in branches
                      for i, j in crossings_pairs(infos, w, closed)]
            row["known"] = len(approx)
        else:
            row["known"] = len(exact_known())
        seeds = []
        starts, shapes = all_starts, all_shapes
        if approx is None and b.get("seeds_where") == "impacts" and exact_known() and not any(
                isinstance(q, _Chord) or not contact_kept(prob, *prob.extrema(q)) for q in exact_known()):
            # Every known solution at w keeps contact: Eq. (31a) is linear along it and the forcing drives
            # no impact there. The seeds (half the cost of a default call on Table 1 and the peers' problem,
            # none of it finding anything) are spent where a known solution impacts: the nonlinear range,
            # where every detached branch of the random check was found (benchmarks/census_detached.py).
            starts, shapes = [], []
            row["skipped"] = "every known solution keeps contact"
        near = None
        if approx is None:
            approx = exact_known()
        if near_tol and starts:
            sols = [q for q in approx if not isinstance(q, _Chord)]
            states = [prob.state(q, w) for q in sols]
            verdict = {}

            def stable(i, states=states, verdict=verdict, w=w):
                """The known solution i is stable: the multipliers of its period map (the variational
                equations from its HBM state) inside the unit circle, with a margin (computed once)."""
                if i not in verdict:
                    var.reset(0.0, float(states[i][0]), float(states[i][1]), 0.0, w)
                    ok = var.advance(2.0 * np.pi / w, w, wrap_phase=False).success
                    verdict[i] = ok and float(np.abs(np.linalg.eigvals(var.monodromy)).max()) < STABLE_MARGIN
                return verdict[i]
            near = (states, near_tol, stable)
        for x0, v0 in starts:
            X, k = integration_seed(integ, prob, w, x0, v0, b["integration_periods"], settle=settle,
                                    unsettled=UNSETTLED if settle else None, first_pass=first_pass, near=near)
            periods_run += k
            if X is None:
                runs["failed"] += 1
            elif isinstance(X, str):
                # not a period-one seed: not (yet) settled (the deflated Newton from the fit of a period-2 or
                # chaotic motion ran to maxiter), not approaching a period-one orbit, or onto a known one
                runs[{UNSETTLED: "unsettled", NOT_APPROACHING: "not approaching a period-one orbit",
                      NEAR_KNOWN: "near a known stable solution"}[X]] += 1
                n_seeds += 1
                row["seeds"] += 1
            else:
                runs["settled"] += 1
                seeds.append(("time integration", (x0, v0), X))
        seeds += [("Newton" + (", deflated" if b.get("deflate_shapes", True) else ""), "impact shape", X)
                  for X in shapes]
        shape_on_known = False
        for kind, start, X0 in seeds:
            if shape_on_known and start == "impact shape":
                # the first shape converged onto a known solution: the next ones (smaller, or of other phases)
                # are spent only where it did not (on the census, no detached branch was found by a later shape
                # at a frequency where an earlier one converged onto a known solution)
                row["shapes_skipped"] = row.get("shapes_skipped", 0) + 1
                shapes_skipped += 1
                continue
            n_seeds += 1
            row["seeds"] += 1
            if kind == "time integration" and any(_same(X0, q, 1e-4) for q in exact_known()):
                continue   # the run settled on a known orbit
            # deflation keeps Newton off the known solutions, but from a seed with no new solution nearby it
            # then runs to maxiter (~5 ms): the default deflates only the integration seeds
            deflate = kind == "time integration" or kind.endswith("deflated")
            # the default stops a shape's (undeflated) Newton once it is seen to converge onto a known solution,
            # or gives it up when it makes no progress (``newton_stop_near_known``, ``newton_give_up``)
            X, ok, _, why = deflated_newton(prob, X0, w, exact_known() if deflate else [], ctx.settings.tol,
                                            b.get("newton_maxiter", 40),
                                            stop_near=approx if newton_near and not deflate else (),
                                            near_tol=newton_near or 0.0, give_up=None if deflate else give_up)
            newton[_NEWTON_WORDS[why]] += 1
            if why == "known" and start == "impact shape" and b.get("shapes_only_off_known"):
                shape_on_known = True
            if not ok:
                continue
            n_conv += 1
            row["converged"] += 1
            known = exact_known()
            if any(_same(X, q) for q in known):
                if start == "impact shape" and b.get("shapes_only_off_known"):
                    shape_on_known = True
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
            approx = known   # the later shapes stop near the new branch's solutions too
    record = {"mode": mode, "method": _METHOD, "budget": dict(b), "range": [float(lo), float(hi)],
              "frequencies": [float(w) for w in freqs],
              "integration_starts": [list(q) for q in all_starts],
              "shapes": [[float(np.hypot(X[1], X[2])), float(np.arctan2(X[2], X[1]))] for X in all_shapes],
              "seeds": n_seeds, "seeds_converged": n_conv, "new_solutions": n_new, "branches_found": len(found),
              "runs": runs, "periods_integrated": periods_run, "newton": newton, "shapes_skipped": shapes_skipped,
              "per_frequency": per_freq, "time_s": time.perf_counter() - t0}
    return found, record


_NEWTON_WORDS = {"converged": "converged", "known": "onto a known solution", "no progress": "no progress",
                 "failed": "failed"}

#: a known solution counts as stable (a run near it stops there) if its multipliers are below this in modulus
STABLE_MARGIN = 0.95


_METHOD = ("at each search frequency (default: each where a known solution impacts): time integration (DOP853, "
           "event-located) from high-energy starts, the last period's Fourier coefficients (of a run settled on "
           "a period-one orbit) corrected by deflated Newton (Farrell et al. 2016; the solutions "
           "known there deflated); Newton from double-sided-impact shapes (deflated in the thorough mode); each "
           "new solution traced both ways by continuation until it closes (isola) or leaves the range. The default "
           "stops a run after 30 periods if its phase-0 state still moved by more than 1 % in each of the last 10, "
           "and a run "
           "within 1 % of a known stable solution and closing in on it; it stops a shape's Newton once it converges "
           "onto a known solution, gives it up if after 10 iterations its residual never fell below 1/4 of the "
           "seed's, and tries the second shape only where the first did not converge onto a known solution (the "
           "record's runs, newton and shapes_skipped count each outcome)")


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
