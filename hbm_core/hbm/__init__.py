"""Harmonic balance of Eq. (31a): the Fourier basis and sampling rules (``fourier``), the AFT residual and
its Jacobian (``aft``), and the HBM problem with its Newton solver (``problem``: HBMProblem, newton,
residuals returning (R, dR) as in NLvib).

Imports: ``hbm_core.model`` and ``hbm_core.common``.
"""
