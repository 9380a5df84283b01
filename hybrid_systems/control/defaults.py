"""Default gains of the controller, NumPy only.

Apart from :mod:`hybrid_systems.control.laws` so that the resolver and the
validator (``hybrid-sim validate``) get them without importing the control
laws' linear algebra (scipy.linalg, ~0.3-1 s of import).
"""

import numpy as np

__all__ = ["default_position_gain_per_s"]


def default_position_gain_per_s(time_constants_s):
    """K_P = T_VR^-1 / 4 per joint, 1/s: critically damped joint loops (the paper's 4.2).

    The project's one definition of the default position gain.
    """
    return 0.25 / np.asarray(time_constants_s, dtype=float)
