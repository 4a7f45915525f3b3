"""The paper's studies (Figs. 3-7) and user studies over any concurrent.futures.Executor (``runner``),
and the validation of HBM against time integration (``validation``).

Imports: ``hbm_core.plotting``, ``hbm_core.frf`` and everything below them.
"""
