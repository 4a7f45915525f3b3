"""hbm-core: nonlinear dynamics of right-angle (hypoid, spiral bevel) gear pairs.

Eq. (31a) of Yang & Lim (2011, Nonlinear Dynamics): backlash, time-varying
and asymmetric drive/coast mesh stiffness, damping and rotation radii; solved
by multi-term harmonic balance with AFT, pseudo-arclength continuation and
Floquet stability, checked against event-located time integration.
"""

__version__ = "0.1.0"

from .errors import ParameterError  # noqa: E402
from .params import Params, baseline, load_toml, save_toml, preset  # noqa: E402
from .model import Model  # noqa: E402
from .hbm import HBMProblem, newton  # noqa: E402
from .continuation import ContinuationSettings, continuation  # noqa: E402
from .frf import frequency_response  # noqa: E402
from .branch import Branch  # noqa: E402
from .timedomain import Integrator, Profile, integrate  # noqa: E402

__all__ = ["ParameterError", "Params", "baseline", "load_toml", "save_toml", "preset", "Model",
           "HBMProblem", "newton", "ContinuationSettings", "continuation", "frequency_response",
           "Branch", "Integrator", "Profile", "integrate", "__version__"]
