"""The ``!ImpedanceController`` kind: impedance at the velocity interface.

u = x' + Lambda^-1 M^-1 (f_d - f_ext + B (x'_d - x') + K x_e), q'_r = J^+ u;
law ``control.compliance_laws``, system ``control.compliance_systems``.
"""

from hybrid_systems.config import ImpedanceController
from hybrid_systems.parts.controllers._compliant import CompliantControllerKind, compliance
from hybrid_systems.part_registry import register

__all__ = ["ImpedanceControllerKind", "KIND"]


class ImpedanceControllerKind(CompliantControllerKind):
    config = ImpedanceController
    variant = "impedance"

    def stability_hint(self, time_constant_s, damping, decay):
        T = time_constant_s
        return (f"; a force row in free space needs M > T_VR B (1 - exp(-Ts / T_VR)) / 2 = "
                f"{T * damping * (1.0 - decay) / 2.0:.4g} (section 2.3), and the natural mass "
                f"T_VR B = {T * damping:.4g} makes it the paper's force law")

    def velocity_controller_class(self):
        return compliance().systems.ImpedanceVelocityController

    def damping_rule(self):
        return compliance().laws.design_impedance_damping


KIND = register(ImpedanceControllerKind())
