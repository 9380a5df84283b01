"""The ``!AdmittanceController`` kind: admittance at the velocity interface.

Per row a virtual M e'' + B e' + K e = f_d - f_ext integrated at Ts (the
paper's Remark 3); law ``control.compliance_laws``, system
``control.compliance_systems``. Its virtual damping may be 0.
"""

from hybrid_systems.config import AdmittanceController
from hybrid_systems.parts.controllers._compliant import CompliantControllerKind, compliance
from hybrid_systems.part_registry import register

__all__ = ["AdmittanceControllerKind", "KIND"]


class AdmittanceControllerKind(CompliantControllerKind):
    config = AdmittanceController
    variant = "admittance"
    zero_damping_allowed = True

    def validate(self, ctl, scenario, c, scenario_dir):
        super().validate(ctl, scenario, c, scenario_dir)
        for i, d in enumerate(ctl.selected_axes):
            c.choice(f"selected_axes[{i}]", d, list(ctl.task_directions))

    def direction_lists(self, ctl):
        return [("selected_axes", ctl.selected_axes)]

    def velocity_controller_class(self):
        return compliance().systems.AdmittanceVelocityController

    def damping_rule(self):
        return compliance().laws.design_admittance_damping


KIND = register(AdmittanceControllerKind())
