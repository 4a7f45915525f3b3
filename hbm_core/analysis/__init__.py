"""Analysis of solution branches, independent of how the points were found: pseudo-arclength
continuation of any (R, dR) (``continuation``), Floquet multipliers (``floquet``) and the stability of
an orbit (``stability``), grazing corners (``grazing``) and the located landmarks (``landmarks``).

Imports: ``hbm_core.timedomain`` (the variational integration for Floquet), ``hbm_core.hbm``,
``hbm_core.results``, ``hbm_core.model`` and ``hbm_core.common``.
"""
