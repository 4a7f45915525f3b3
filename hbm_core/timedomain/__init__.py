"""Time integration of Eq. (31a): the compiled event-located DOP853 kernel (``kernel``), the integrator
with speed profiles (``integrator``: Integrator, Profile, integrate), steady-state sweeps with period
detection (``sweeps``), bifurcation diagrams with Lyapunov exponents (``bifurcation``), the gear pair between
two flanges (``flanges``) and a driveline around it integrated in one piece (``driveline``: the monolithic
reference of the driveline SSP).

Imports: ``hbm_core.hbm`` (the Fourier basis, for HBM Poincare points), ``hbm_core.model`` and
``hbm_core.common``.
"""
