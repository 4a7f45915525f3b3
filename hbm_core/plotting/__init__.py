"""matplotlib figures in the paper's style (``figures``): stable solid, unstable dashed.

Imports: ``hbm_core.timedomain`` (HBM Poincare points), ``hbm_core.common``; matplotlib on first use.
"""
