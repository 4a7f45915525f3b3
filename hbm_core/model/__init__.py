"""The model: the parameters of Eq. (31a), their physical scales, and the equation of motion itself.

* ``params``: the dimensionless parameter set (Table 1 baseline, presets, TOML);
* ``physical``: an SI gear pair <-> the dimensionless scales (Eqs. 18-31);
* ``meshdata``: mesh tables (TE, mesh stiffness against roll angle; LTCA, rig) -> the series of a gear pair
  (Eqs. 22, 23, 30), a loaded TE converted to the unloaded one;
* ``equation``: Eq. (31a) (``Model``: mesh coefficients, forces, derivatives, switching levels), defined
  once and vectorised; every solver calls it.

Imports: ``hbm_core.common`` only.
"""
