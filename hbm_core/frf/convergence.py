"""Harmonic convergence: landmarks of a branch at R against the same branch at 2R."""

from __future__ import annotations

from dataclasses import dataclass, field

from .response import frequency_response


@dataclass(slots=True)
class ConvergenceReport:
    rows: list = field(default_factory=list)   # (type, omega_R, omega_2R, |difference|)
    matched: int = 0
    unmatched: int = 0
    max_domega: float = 0.0


def compare_landmarks(coarse, fine) -> ConvergenceReport:
    """Pair the events of two branches by type and order of occurrence."""
    rep = ConvergenceReport()
    by_type = {}
    for e in fine.events:
        by_type.setdefault(e.type, []).append(e)
    used = {k: 0 for k in by_type}
    for e in coarse.events:
        lst = by_type.get(e.type, [])
        k = used.get(e.type, 0)
        if k < len(lst):
            f = lst[k]
            used[e.type] = k + 1
            d = abs(e.omega - f.omega)
            rep.rows.append((e.type, e.omega, f.omega, d))
            rep.matched += 1
            rep.max_domega = max(rep.max_domega, d)
        else:
            rep.unmatched += 1
    rep.unmatched += sum(len(v) - used[k] for k, v in by_type.items())
    return rep


def check(params, omega_min=0.2, omega_max=2.5, R=None, **kw) -> ConvergenceReport:
    """Run the branch at R and 2R and compare the landmarks."""
    from ..hbm.problem import DEFAULT_R
    R = R or DEFAULT_R
    kw.setdefault("state_tol", None)   # R against 2R everywhere: no adaptive harmonics in between
    a = frequency_response(params, omega_min, omega_max, harmonics=R, **kw)
    b = frequency_response(params, omega_min, omega_max, harmonics=2 * R, **kw)
    return compare_landmarks(a, b)
