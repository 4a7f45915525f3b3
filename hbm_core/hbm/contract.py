"""The contract of a periodic problem: what the frequency-response driver asks of the problem it traces.

Written down as scipy's ``OdeSolver`` docstring writes down a solver's: each member, what it returns
(shapes, units) and what it costs. Two levels, so that each user needs no more than it uses:

* the continuation (:func:`hbm_core.analysis.continuation.continuation`) needs only a residual function
  ``fun(u, jac=True) -> (F, J)`` (:class:`hbm_core.analysis.continuation.ResidualFunction`, the NLvib
  convention); it knows nothing of orbits, gears or harmonics;
* the frequency-response driver (``frf.driver``, ``frf.response``, ``frf.detached``,
  ``frf.perioddoubling``) and the analyses of an orbit (``analysis.grazing``, ``analysis.floquet``) use a
  :class:`PeriodicProblem`: that residual in u = (X, omega), plus the orbit's extrema, phases, state and
  samples, the start guess and the problem's model.

:class:`hbm_core.HBMProblem` implements :class:`PeriodicProblem` (it inherits from it, and
tests/test_contracts.py checks its members and their signatures against this one).

Costs are those of HBMProblem, measured on the baseline with aft = "exact" (q = 8 Gauss nodes, the
default samples) on a shared 2-core machine under load (an idle core is ~3x faster); "one AFT evaluation"
is one call of the compiled kernel ``hbm.aft.evaluate`` (locate the crossings, sample the forces of
Eq. (31a), project them).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

if TYPE_CHECKING:  # pragma: no cover - annotations only
    import numpy as np

    from ..model.equation import Model
    from ..model.params import Params
    from . import fourier


@runtime_checkable
class PeriodicProblem(Protocol):
    """A periodic-orbit problem S(X, omega) = 0 in Fourier coefficients X, as the frequency-response driver
    uses it.

    x(phi) = X[0] + sum_r X[2r-1] cos(r phi / period) + X[2r] sin(r phi / period), phi = omega t the mesh
    phase (rad); x in half backlashes b (Eq. 31), omega in units of the drive-side natural frequency.
    All arrays are float64 numpy arrays.

    Attributes
    ----------
    model : Model
        Eq. (31a) of the parameter set: series, switching levels (``model.levels``), contact regions
        (``model.region``, ``model.region_flags``), forces.
    params : Params
        The dimensionless parameter set (``model.params``).
    R : int
        Harmonics of the solution (of omega / period).
    n : int
        Unknowns per solution, 2 R + 1 (the length of X).
    period : int
        Mesh periods per solution period (1; 2, 4, ... on period-n branches).
    aft : str
        The sampling rule of the residual: ``"exact"`` or ``"uniform"``.
    n_samples : int
        Force samples per period of the residual.
    rule : fourier.SamplingRule
        The sampling rule itself (its ``q``, Gauss nodes per piece, is recorded in a branch's solver
        settings).
    has_jumps : bool
        The forces jump at a switching level (then the residual's Jacobian has Leibniz terms and the
        monodromy matrix saltation matrices); False for a continuous model.
    nfev, njev : int
        Work counters: residual evaluations and Jacobian evaluations so far.

    Methods
    -------
    residual_u(u, jac=True)
        The residual in continuation form, the :class:`~hbm_core.analysis.continuation.ResidualFunction`
        that the continuation traces.
    residual(X, omega, jac=True)
        The same at fixed omega, split into dS/dX and dS/domega.
    orbit(X, phi, deriv=0)
        x or its phase derivatives at given phases.
    state(X, omega, phi=0.0)
        (x, dx/dt) at a mesh phase: the start of a time integration on the orbit.
    extrema(X), extremum_phases(X)
        min and max of x over the period; the phases of the stationary points.
    exact_samples(X), crossing_jumps(X, omega, smp)
        The samples with the crossings of the switching levels located, and the force jumps there
        (Floquet's saltation matrices).
    initial_guess(omega)
        A start for Newton on the linear low-frequency end of the branch.
    """

    model: Model
    params: Params
    R: int
    n: int
    period: int
    aft: str
    n_samples: int
    rule: fourier.SamplingRule
    has_jumps: bool
    nfev: int
    njev: int

    def residual_u(self, u: np.ndarray, jac: bool = True):
        """S and its Jacobian at u = (X, omega), shape (n + 1,).

        Returns ``(S, J)``: S of shape (n,) (the harmonic balance, Eq. 46), J = [dS/dX | dS/domega] of
        shape (n, n + 1) (Eq. 47); with ``jac=False`` S only. Counts one ``nfev`` (and one ``njev`` with
        the Jacobian). Cost: one AFT evaluation, ~0.2 ms at R = 10 and ~0.5 ms at R = 24 with the Jacobian
        (~20 % less without); it dominates the continuation (a corrector step is one evaluation and one
        (n + 1)-square LAPACK solve).
        """
        ...

    def residual(self, X: np.ndarray, omega: float, jac: bool = True):
        """``(S, dS/dX, dS/domega)`` at fixed omega, shapes (n,), (n, n), (n,); with ``jac=False`` S only.
        Cost: one :meth:`residual_u`."""
        ...

    def orbit(self, X: np.ndarray, phi, deriv: int = 0) -> np.ndarray:
        """x (``deriv`` = 0) or its ``deriv``-th derivative with respect to the basis phase, at the phases
        ``phi`` (array, rad of the basis: for a period-one problem the mesh phase omega t), shape of
        ``phi``. Cost: a (len(phi), n) trig basis and a product, ~50 us for 64 phases."""
        ...

    def state(self, X: np.ndarray, omega: float, phi: float = 0.0) -> np.ndarray:
        """(x, dx/dt) of the orbit at mesh phase ``phi``, shape (2,) (t in 1/omega_n: dx/dt = omega/period
        dx/dpsi). Cost: two one-phase :meth:`orbit` calls, ~70 us."""
        ...

    def extrema(self, X: np.ndarray) -> tuple:
        """(min x, max x) over the solution period, floats (x at the located roots of x' and at the cell
        edges). Cost: ~0.2 ms (root location of x'), ~0.1 ms when the phases of X are cached (the last X
        is: a branch point asks for its extrema and for its distance to grazing)."""
        ...

    def extremum_phases(self, X: np.ndarray) -> np.ndarray:
        """The phases (rad of the basis, in [0, 2 pi)) of the stationary points of x, the roots of x' located
        to round-off, shape (k,). Cached for the last X (do not modify the result)."""
        ...

    def exact_samples(self, X: np.ndarray) -> fourier.Samples:
        """The samples of the crossing-located rule for X (whatever ``aft``): phases, weights and the
        located crossings of the switching levels (``cross_phi``, ``cross_level``, ``cross_dir``). Cached
        for the last X (do not modify). Cost: ~0.7-0.9 ms (the crossings located by Newton on x)."""
        ...

    def crossing_jumps(self, X: np.ndarray, omega: float, smp) -> tuple:
        """``(jump, xp)``: the jump N(before) - N(after) of the forces of Eq. (31a) at each located
        crossing of ``smp`` (phase order), shape (k,), and x' = dx/dphi there, shape (k,). Cost: one
        compiled pass over the k crossings (microseconds)."""
        ...

    def initial_guess(self, omega: float) -> np.ndarray:
        """Coefficients X, shape (n,), of the static deflection plus the linear single-sided response to
        e'' at ``omega``: the start of the branch on its linear low-frequency end, where the mesh keeps
        contact. Cost: ~1 ms (the static deflection solves the contact equation)."""
        ...
