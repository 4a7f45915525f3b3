"""The frequency response: the tracing driver shared by every branch (``driver``: context, trace,
segments, clipping, branch assembly), the period-one response over any window (``response``:
frequency_response, solutions_at, problem_for), period-n branches switched at period doublings
(``perioddoubling``), the search for detached branches (``detached``: isolas not connected to the
low-frequency end), harmonic convergence (``convergence``) and the HBM start of a time integration
(``initial``).

Imports: ``hbm_core.analysis`` and everything below it.
"""
