"""Results and their files: ``branch`` (Branch, BranchPoint, Event; JSON and CSV round trip).

Imports: ``hbm_core.model`` and ``hbm_core.common``.
"""
