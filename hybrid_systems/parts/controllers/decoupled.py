"""The ``!DecoupledHybridController`` kind: the force correction confined to the
null space of the position rows (docs/decoupled_controller.md).

Law and system: ``control/decoupled.py``; its free motion is the modified
scheme's (eq. 13), its contact loop and gain design its own force map.
"""

from hybrid_systems.config import DecoupledHybridController
from hybrid_systems.control.decoupled import DecoupledForceMotionController
from hybrid_systems.parts.controllers._hybrid import HybridControllerKind, validate_velocity_feedback
from hybrid_systems.part_registry import register

__all__ = ["DecoupledHybridControllerKind", "KIND"]


class DecoupledHybridControllerKind(HybridControllerKind):
    config = DecoupledHybridController
    variant = "decoupled"
    force_map = "decoupled"

    def validate(self, ctl, scenario, c, scenario_dir):
        super().validate(ctl, scenario, c, scenario_dir)
        validate_velocity_feedback(ctl, c)
        c.number("force_pseudo_inverse.damping", ctl.force_pseudo_inverse.damping, low=0.0)
        c.number("force_pseudo_inverse.manipulability_threshold",
                 ctl.force_pseudo_inverse.manipulability_threshold, low=0.0)
        c.choice("position_inverse", ctl.position_inverse, ["joint", "gain_weighted"])
        c.number("cartesian_position_gain_per_s", ctl.cartesian_position_gain_per_s,
                 low=0.0, low_open=True, allow_none=True)

    def velocity_feedback(self, ctl):
        return ctl.velocity_feedback_angular, ctl.velocity_feedback_linear

    def python_factory(self):
        return DecoupledForceMotionController

    def python_task_factory(self):
        return self.python_factory()


KIND = register(DecoupledHybridControllerKind())
