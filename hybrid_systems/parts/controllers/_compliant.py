"""What the admittance and impedance kinds share (docs/compliance_controllers.md):
their virtual (target) dynamics' fields, the 1-D design of B per force row,
the sampled free-space stability of every row before a run, and their system
``control.compliance_systems.MakeCompliantController``."""

import abc
import math
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Optional

from hybrid_systems.force_rows import force_directions
from hybrid_systems.parts.kinds import ControllerKind

__all__ = ["CompliantControllerKind", "CompliantDesign", "compliance"]


def compliance():
    """The compliant laws' modules: ``.laws`` (control.compliance_laws: the row
    designs) and ``.systems`` (control.compliance_systems: the LeafSystems)."""
    # lazy: both load scipy (~0.4 s), which validating a hybrid scenario does not need
    from hybrid_systems.control import compliance_laws, compliance_systems
    return SimpleNamespace(laws=compliance_laws, systems=compliance_systems)


@dataclass
class CompliantDesign:
    """The designed B of the admittance / impedance force rows (one per direction).

    Each row is designed on its own 1-D closed loop, exact for these laws since
    J J^+ = I decouples the Cartesian rows when the joints' T_VR are equal
    (docs/compliance_controllers.md sections 1.2 and 2.1).
    """

    # "admittance" or "impedance".
    law: str
    # Force-controlled directions designed, x / y / z.
    force_directions: list
    # Virtual (admittance) or target (impedance) mass of each row, kg.
    mass_kg: list
    # Target damping ratio of each row's least-damped pole.
    damping_ratio: list
    # Environment stiffness of each row, N/m.
    stiffness_N_per_m: list
    # T_VR the design assumed, s.
    time_constant_s: float
    # Sample period of the sampled design, s (None: continuous).
    period_s: Optional[float]
    # The designed B, N s/m.
    B_N_s_per_m: list

    def to_dict(self):
        return {"law": self.law, "force_directions": list(self.force_directions),
                "mass_kg": list(self.mass_kg), "damping_ratio": list(self.damping_ratio),
                "stiffness_N_per_m": list(self.stiffness_N_per_m),
                "time_constant_s": self.time_constant_s, "period_s": self.period_s,
                "B_N_s_per_m": list(self.B_N_s_per_m)}


class CompliantControllerKind(ControllerKind):
    compliant = True
    # Its reference starts from its own TCP kinematics (its tcp_frame).
    reference_from_station_pose = False

    @abc.abstractmethod
    def velocity_controller_class(self):
        """The LeafSystem of the law (``control.compliance_systems``), built by
        ``MakeCompliantController`` as ``cls(plant, config, model_instance=,
        time_constants_s=, q_rest=)``."""

    @abc.abstractmethod
    def damping_rule(self):
        """The 1-D design of a force row's B: f(mass_kg=, env_stiffness_N_per_m=,
        time_constant_s=, damping_ratio=, period_s=) (control.compliance_laws)."""

    def validate(self, ctl, scenario, c, scenario_dir):
        c.vector("mass_kg", ctl.mass_kg, length=3, low=0.0, low_open=True)
        c.vector("inertia_kg_m2", ctl.inertia_kg_m2, length=3, low=0.0, low_open=True)
        c.vector("stiffness_N_per_m", ctl.stiffness_N_per_m, length=3, low=0.0)
        c.vector("stiffness_N_m_per_rad", ctl.stiffness_N_m_per_rad, length=3, low=0.0)

    def validate_gain_design(self, ctl, scenario, c):
        gd, vl = scenario.gain_design, scenario.velocity_loop
        assumed = gd.time_constants_estimate_s or vl.time_constants_s
        if len(set(float(v) for v in assumed)) > 1:
            c.add("gain_design.time_constants_estimate_s" if gd.time_constants_estimate_s
                  else "velocity_loop.time_constants_s",
                  "the admittance / impedance design needs equal time constants on all "
                  "joints (then J J^+ = I decouples the rows and the 1-D design is exact, "
                  f"docs/compliance_controllers.md); got {list(assumed)!r}")

    def check_before_run(self, ctl, scenario, c, scenario_dir):
        """The sampled virtual dynamics of every row in free space
        (analysis.compliant_rows): unstable at Ts, the law diverges whatever it touches."""
        # lazy: the row loops need scipy (expm); only compliant controllers get here
        from hybrid_systems.analysis.compliant_rows import scenario_rows
        reported = set()
        for path, row in scenario_rows(scenario, variant=self.variant,
                                       force_directions=force_directions(scenario)):
            if row.stable or path in reported:
                continue
            reported.add(path)
            linear = row.direction in ("x", "y", "z")
            i = int(path.rsplit("[", 1)[1].rstrip("]"))
            mass = (ctl.mass_kg if linear else ctl.inertia_kg_m2)[i]
            damping = (ctl.damping_N_s_per_m if linear else ctl.damping_N_m_s_per_rad)[i]
            T, e = row.time_constant_s, math.exp(-ctl.period_s / row.time_constant_s)
            c.add(path, f"{mass!r} makes the sampled {self.variant} row {row.direction} "
                  f"({row.mode} row, free space) unstable at controller.period_s = "
                  f"{ctl.period_s:g} s with T_VR = {row.time_constant_s:g} s: largest |z| = "
                  f"{row.spectral_radius:.4g} > 1 with its damping {damping:g} "
                  f"(docs/compliance_controllers.md){self.stability_hint(T, damping, e)}")

    def stability_hint(self, time_constant_s, damping, decay) -> str:
        """What to change, appended to an unstable row's message."""
        return ""

    def design(self, resolved, *, directions, stiffness):
        """B of every force row; writes B in."""
        scenario = resolved.scenario
        gd, ctl = scenario.gain_design, scenario.controller
        # Validation requires equal time constants for this design (the rows decouple).
        T = float(resolved.time_constants_assumed_s[0])
        period = ctl.period_s if gd.domain == "discrete" else None
        rule = self.damping_rule()
        damping = list(ctl.damping_N_s_per_m)
        masses, values = [], []
        for i, d in enumerate(directions):
            k = "xyz".index(d)
            mass = float(ctl.mass_kg[k])
            B = float(rule(mass_kg=mass, env_stiffness_N_per_m=stiffness[i], time_constant_s=T,
                           damping_ratio=float(gd.damping_ratio[i]), period_s=period))
            damping[k] = B
            masses.append(mass)
            values.append(B)
        ctl.damping_N_s_per_m = damping
        return CompliantDesign(law=self.variant, force_directions=directions, mass_kg=masses,
                               damping_ratio=[float(v) for v in gd.damping_ratio],
                               stiffness_N_per_m=stiffness, time_constant_s=T, period_s=period,
                               B_N_s_per_m=values)

    def _factory(self):
        return compliance().systems.MakeCompliantController

    def controller_factory(self, ctl, switch_config):
        return self._factory()

    def task_controller_factory(self, ctl):
        return self._factory()
