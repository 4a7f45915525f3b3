"""Starting a simulation on an HBM steady state (used by the FMU's init = "hbm").

All period-one solutions at the starting frequency come from the frequency
response over a window that contains it: every solution of the branch traced
from the low-frequency end, and of the detached branches its search found,
each corrected onto the frequency with its Floquet stability; one is
picked by a rule; its orbit is polished by shooting (so the start is on the
exact periodic orbit, not on the truncated series) and the state is read at the
requested mesh phase.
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


@dataclass(slots=True)
class StartState:
    x: float
    v: float
    phase: float
    omega: float
    point: object               # the BranchPoint picked
    index: int                  # its index among the solutions at omega (branch order)
    solutions: list = field(default_factory=list)
    polished: bool = True       # the start is the shooting-polished orbit
    start_residual: float = float("nan")   # its one-period residual |phi_T(y) - y| (dimensionless)

    def describe(self) -> str:
        p = self.point
        if self.polished:
            where = (f"the start is on the orbit polished by shooting (one-period residual "
                     f"{self.start_residual:.1g})")
        else:
            where = "the shooting polish did not converge (near a fold): the start is off the orbit by about that"
        return (f"HBM start at omega = {self.omega:.6g}: solution {self.index} of {len(self.solutions)} "
                f"(rms = {p.rms:.6g}, mean = {p.mean:.6g}, {'stable' if p.stable else 'UNSTABLE'}, "
                f"max |mu| = {np.max(np.abs(p.multipliers)):.4g}), phase {self.phase:.6g}; HBM state error "
                f"{p.state_error:.2g} (distance of its HBM state to the periodic orbit, a posteriori); {where}")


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
        raise NoSolution(f"hbm_branch = {rule}: none of the {len(solutions)} period-one solutions at this "
                         f"frequency is stable [{desc}]")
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
        raise NoSolution(f"no period-one HBM solution found at omega = {omega:g} "
                         f"(continuation: {br.message})")
    i, s = pick(sols, rule)
    prob = problem_for(br)
    st = StabilityAnalyzer(prob.model, rtol=rtol, atol=atol).analyze(prob.state(s.X, omega), omega)
    y = st.y0
    ph = float(np.mod(phase, 2 * np.pi))
    if ph > 0:
        it = Integrator(prob.model, rtol=rtol, atol=atol)
        it.reset(0.0, float(y[0]), float(y[1]), 0.0, omega)
        it.advance(ph / omega, omega, wrap_phase=False)
        y = np.array([it.x, it.v])
    return StartState(float(y[0]), float(y[1]), ph, float(omega), s, i, sols, bool(st.polished),
                      float(st.shooting_residual))
