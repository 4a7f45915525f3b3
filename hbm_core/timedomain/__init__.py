"""Time integration of Eq. (31a): the compiled event-located DOP853 kernel (``kernel``), the integrator
with speed profiles (``integrator``: Integrator, Profile, integrate), steady-state sweeps with period
detection (``sweeps``) and bifurcation diagrams with Lyapunov exponents (``bifurcation``).

Imports: ``hbm_core.hbm`` (the Fourier basis, for HBM Poincare points), ``hbm_core.model`` and
``hbm_core.common``.
"""
