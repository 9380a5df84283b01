"""The ``!ClassicalHybridController`` kind: Craig-Raibert style hybrid control.

q'_r = K_P J^+ S_perp J q_e + J^+ S D^-1 (f_d - f) + (I - J^+ J) zeta; its free
motion is eq. (8)'s classical model; system
``control.systems.HybridForceMotionController``.
"""

from hybrid_systems.config import ClassicalHybridController
from hybrid_systems.parts.controllers._hybrid import HybridControllerKind
from hybrid_systems.part_registry import register

__all__ = ["ClassicalHybridControllerKind", "KIND"]


class ClassicalHybridControllerKind(HybridControllerKind):
    config = ClassicalHybridController
    variant = "classical"
    free_motion_variant = "classical"


KIND = register(ClassicalHybridControllerKind())
