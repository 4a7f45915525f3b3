"""Starting a simulation on an HBM steady state (used by the FMU's init = "hbm").

All period-one solutions at the starting frequency come from the frequency
response over a window that contains it: every solution of the branch traced
from the low-frequency end, and of the detached branches its search found,
each corrected onto the frequency with its Floquet stability; one is
picked by a rule; its orbit is polished by shooting (so the start is on the
exact periodic orbit, not on the truncated series) and the state is read at the
requested mesh phase.

Where no stable period-one orbit exists at the frequency (a band between period
doublings, say) a stable rule raises :class:`NoStableSolution`;
:func:`nearest_stable_start` then gives the stable orbit of the branch at the
frequency nearest to it (a fallback for run-ups that start in such a band).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..common import checks
from ..common.errors import ParameterError
from .response import frequency_response, problem_for, solutions_at
from ..hbm.problem import DEFAULT_R
from ..analysis.stability import StabilityAnalyzer
from ..timedomain.integrator import Integrator

RULES = ("stable-max", "stable-min", "max", "min")


class NoSolution(Exception):
    """No HBM solution satisfies the selection rule (the message says why)."""


class NoStableSolution(NoSolution):
    """A stable rule found no stable period-one solution at the frequency (``solutions``: those there, all
    unstable, possibly none) on a branch traced completely: no stable period-one orbit exists there."""

    def __init__(self, message, solutions=()):
        super().__init__(message)
        self.solutions = list(solutions)


@dataclass(slots=True)
class StartState:
    x: float
    v: float
    phase: float
    omega: float
    point: object               # the BranchPoint picked
    index: int                  # its index among the solutions at omega (branch order); -1: nearest_stable_start
    solutions: list = field(default_factory=list)   # the solutions at the frequency asked for
    polished: bool = True       # the start is the shooting-polished orbit
    start_residual: float = float("nan")   # its one-period residual |phi_T(y) - y| (dimensionless)

    def describe(self) -> str:
        p = self.point
        if self.polished:
            where = (f"the start is on the orbit polished by shooting (one-period residual "
                     f"{self.start_residual:.1g})")
        else:
            where = "the shooting polish did not converge (near a fold): the start is off the orbit by about that"
        err = (f"HBM state error {p.state_error:.2g} (distance of its HBM state to the periodic orbit, a "
               f"posteriori); {where}")
        if self.index < 0:
            return (f"HBM start on the stable orbit at omega = {self.omega:.6g}, the nearest stable period-one "
                    f"orbit of the branch (rms = {p.rms:.6g}, mean = {p.mean:.6g}, max |mu| = "
                    f"{np.max(np.abs(p.multipliers)):.4g}), phase {self.phase:.6g}; {err}")
        return (f"HBM start at omega = {self.omega:.6g}: solution {self.index} of {len(self.solutions)} "
                f"(rms = {p.rms:.6g}, mean = {p.mean:.6g}, {'stable' if p.stable else 'UNSTABLE'}, "
                f"max |mu| = {np.max(np.abs(p.multipliers)):.4g}), phase {self.phase:.6g}; {err}")


def periodic_solutions(params, omega, harmonics=DEFAULT_R, omega_range=(0.2, 2.5)):
    """Period-one HBM solutions at omega, in branch order, with stability, and the branch they come from.

    The branch is the frequency-response window omega_range (widened to contain omega with a margin),
    which has every solution of the branch inside it whatever the window (frf.trace_window); if the
    branch's ``success`` is False the list may be incomplete (its message says what was not covered)."""
    omega = checks.frequency("omega", omega)
    lo = max(checks.OMEGA_MIN, min(omega_range[0], 0.5 * omega))  # widened, never below the valid range
    hi = max(omega_range[1], 1.5 * omega)
    br = frequency_response(params, lo, hi, harmonics=harmonics, events=False, stability=False)
    return solutions_at(br, omega), br


def pick(solutions, rule):
    """(index, solution) chosen by rule: 'stable-max', 'stable-min', 'max', 'min' or an index."""
    if isinstance(rule, str) and rule.strip().lstrip("-").isdigit():
        rule = int(rule)
    if isinstance(rule, (int, np.integer)) and not isinstance(rule, bool):
        if not 0 <= rule < len(solutions):
            raise NoSolution(f"solution index {rule} (hbm_index): there are {len(solutions)} solutions at this frequency "
                             f"(valid indices 0..{len(solutions) - 1})")
        return int(rule), solutions[rule]
    if rule not in RULES:
        raise ParameterError("hbm_branch", rule, f"must be one of {', '.join(RULES)} or an index")
    cand = [(i, s) for i, s in enumerate(solutions) if s.stable or not rule.startswith("stable")]
    if not cand:
        desc = ", ".join(f"rms {s.rms:.4g} (max |mu| = {np.max(np.abs(s.multipliers)):.3g})" for s in solutions)
        raise NoStableSolution(f"hbm_branch = {rule}: none of the {len(solutions)} period-one solutions at this "
                               f"frequency is stable [{desc}]", solutions)
    key = (lambda c: c[1].rms)
    return max(cand, key=key) if rule.endswith("max") else min(cand, key=key)


def start_state(params, omega, phase=0.0, rule="stable-max", harmonics=DEFAULT_R, omega_range=(0.2, 2.5),
                rtol=1e-10, atol=1e-12) -> StartState:
    sols, br = periodic_solutions(params, omega, harmonics, omega_range)
    if not br.success:
        # a rule such as stable-max picked from a list that may lack solutions could start on the wrong orbit
        raise NoSolution(f"the HBM branch through omega = {omega:g} was not traced completely, so the "
                         f"period-one solutions there may be incomplete ({br.message})")
    if not sols:
        cls = NoStableSolution if isinstance(rule, str) and rule in RULES else NoSolution
        raise cls(f"no period-one HBM solution found at omega = {omega:g} (continuation: {br.message})")
    i, s = pick(sols, rule)
    y, ph, st = _polished(problem_for(br), s, omega, phase, rtol, atol)
    return StartState(float(y[0]), float(y[1]), ph, float(omega), s, i, sols, bool(st.polished),
                      float(st.shooting_residual))


def _polished(prob, s, omega, phase, rtol, atol):
    """(x, x') on the orbit of solution ``s`` at ``omega``, polished by shooting, at mesh phase ``phase``; the
    phase; the stability analysis (its polish and one-period residual)."""
    st = StabilityAnalyzer(prob.model, rtol=rtol, atol=atol).analyze(prob.state(s.X, omega), omega)
    y = st.y0
    ph = float(np.mod(phase, 2 * np.pi))
    if ph > 0:
        it = Integrator(prob.model, rtol=rtol, atol=atol)
        it.reset(0.0, float(y[0]), float(y[1]), 0.0, omega)
        it.advance(ph / omega, omega, wrap_phase=False)
        y = np.array([it.x, it.v])
    return y, ph, st


def nearest_stable_start(params, omega, phase=0.0, rule="stable-max", harmonics=DEFAULT_R,
                         omega_range=(0.2, 2.5), rtol=1e-10, atol=1e-12) -> StartState:
    """The start on the stable period-one orbit of the branch whose frequency is nearest to ``omega``, for
    where none is stable at ``omega`` itself (a run-up that starts in an unstable band).

    The branch (and its detached branches) over the window of :func:`start_state` is traced with stability;
    of its stable points the one nearest in frequency is taken (``rule``'s max/min RMS among equally near
    ones), corrected onto its own frequency omega' with its shooting stability (a point the shooting finds
    unstable is passed over), and the state is read at ``phase`` on that orbit. It is a periodic orbit at
    omega', not at ``omega``: at ``omega`` the motion leaves it (a transient). ``StartState.omega`` is
    omega', ``index`` -1, ``solutions`` those at ``omega``. NoSolution if the branch holds no stable point
    (or was not traced completely)."""
    omega = checks.frequency("omega", omega)
    lo = max(checks.OMEGA_MIN, min(omega_range[0], 0.5 * omega))
    hi = max(omega_range[1], 1.5 * omega)
    # at the asked R (state_tol off): the start is the polished orbit of the point picked, whatever the HBM's
    # error, so raising R would cost time without moving it; success is coverage either way
    br = frequency_response(params, lo, hi, harmonics=harmonics, events=False, stability=True, state_tol=None)
    if not br.success:
        raise NoSolution(f"the HBM branch through omega = {omega:g} was not traced completely, so the nearest "
                         f"stable orbit is not known ({br.message})")
    here = solutions_at(br, omega)
    prob = problem_for(br)
    an = StabilityAnalyzer(prob.model, rtol=rtol, atol=atol)
    sign = -1.0 if isinstance(rule, str) and rule.endswith("min") else 1.0
    cand = sorted((q for b in br.period_one_branches() for q in b.points if q.stable),
                  key=lambda q: (abs(q.omega - omega), -sign * q.rms))
    for q in cand:
        if not an.analyze(prob.state(q.X, q.omega), q.omega).stable:
            continue
        w = float(q.omega)
        y, ph, st = _polished(prob, q, w, phase, rtol, atol)
        return StartState(float(y[0]), float(y[1]), ph, w, q, -1, here, bool(st.polished),
                          float(st.shooting_residual))
    raise NoSolution(f"no stable period-one HBM orbit on the branch over omega = {lo:g} ... {hi:g}")
