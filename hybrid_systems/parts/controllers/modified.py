"""The ``!ModifiedHybridController`` kind: the paper's scheme (Fig. 1, bold blocks).

q'_r = K_P (S_perp J)^+ x_e + (S J)^+ (D^-1 (f_d - f) - P J q') + (I - J^+ J) zeta;
law ``control.laws.modified_velocity_command``, system
``control.systems.HybridForceMotionController``.
"""

from hybrid_systems.config import ModifiedHybridController
from hybrid_systems.parts.controllers._hybrid import HybridControllerKind, validate_velocity_feedback
from hybrid_systems.part_registry import register

__all__ = ["ModifiedHybridControllerKind", "KIND"]


class ModifiedHybridControllerKind(HybridControllerKind):
    config = ModifiedHybridController
    variant = "modified"

    def validate(self, ctl, scenario, c, scenario_dir):
        super().validate(ctl, scenario, c, scenario_dir)
        validate_velocity_feedback(ctl, c)

    def velocity_feedback(self, ctl):
        return ctl.velocity_feedback_angular, ctl.velocity_feedback_linear


KIND = register(ModifiedHybridControllerKind())
