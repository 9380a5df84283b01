"""The ``!PegInHole`` kind: a square peg on the gripper and a square hole in a fixture.

The Drake model is ``environments.peg_in_hole.AddPegInHole``; the task that
inserts the peg is the ``!AssemblyTask`` (``control.assembly_task``). This
module holds the fixture's field rules (with the clearance the contact model
can resolve), its stiffness estimate, its Add steps, and what an assembly
task needs of it (the nominal entrance, the task's depths against the hole).
"""

import math

from hybrid_systems.config import PEG_CONTACT_MODELS, PegInHole, chamfer_height_m
from hybrid_systems.environments.peg_in_hole import AddPegInHole, hole_box_layout
from hybrid_systems.errors import ConfigError
from hybrid_systems.parts.kinds import ContactMonitor, EnvironmentKind
from hybrid_systems.part_registry import kind_of, register

__all__ = ["PegInHoleKind", "KIND"]


def _positive_number(value):
    return isinstance(value, (int, float)) and math.isfinite(value) and value > 0


class PegInHoleKind(EnvironmentKind):
    config = PegInHole
    assembly_fixture = True

    def validate(self, env, scenario, c, scenario_dir):
        """The fields (the rules AddPegInHole enforces, with dotted paths)."""
        before = len(c.problems)
        if not kind_of(scenario.robot).carries_yumi_gripper:
            c.add("", "a !PegInHole environment welds its peg to the YuMi gripper "
                  f"body (gripper_r); got robot !{type(scenario.robot).__name__}")
        c.choice("contact_model", env.contact_model, list(PEG_CONTACT_MODELS))
        for name in ("peg_side_m", "peg_length_m", "peg_mass_kg", "clearance_m",
                     "hole_depth_m", "wall_thickness_m", "bottom_thickness_m", "gap_m"):
            c.number(name, getattr(env, name), low=0.0, low_open=True)
        c.number("peg_tip_offset_m", env.peg_tip_offset_m)
        c.number("chamfer_width_m", env.chamfer_width_m, low=0.0)
        c.number("chamfer_angle_deg", env.chamfer_angle_deg, low=0.0, high=90.0,
                 low_open=True, high_open=True)
        c.number("friction_coefficient", env.friction_coefficient, low=0.0)
        c.vector("hole_position_m", env.hole_position_m, length=3, allow_none=True)
        c.vector("lateral_offset_m", env.lateral_offset_m, length=2)
        c.vector("tilt_rad", env.tilt_rad, length=2, low=-0.5, high=0.5)
        c.number("contact_stiffness_N_per_m", env.contact_stiffness_N_per_m, low=0.0,
                 low_open=True)
        c.number("contact_damping_N_s_per_m", env.contact_damping_N_s_per_m, low=0.0)
        c.number("peg_hydroelastic_modulus_Pa", env.peg_hydroelastic_modulus_Pa, low=0.0,
                 low_open=True)
        c.number("hunt_crossley_dissipation_s_per_m", env.hunt_crossley_dissipation_s_per_m,
                 low=0.0)
        c.number("hydroelastic_margin_m", env.hydroelastic_margin_m, low=0.0)
        if _positive_number(env.clearance_m) and _positive_number(
                env.contact_stiffness_N_per_m) and isinstance(env.hydroelastic_margin_m,
                                                              (int, float)):
            self._check_clearance(env, scenario, c.root())
        if len(c.problems) == before:
            # The fixture's sizes against each other (chamfer inside the wall, the
            # funnel shorter than the hole): the layout's own rules.
            try:
                hole_box_layout(env)
            except ConfigError as exc:
                c.root().add(exc.field or "environment", str(exc))

    @staticmethod
    def _check_clearance(env, scenario, c):
        """The clearance against what the contact model can resolve, naming the clearance.

        Hydroelastic: the margin of both geometries must stay below a quarter of the
        clearance (or the peg touches the walls early). Point contact: the smallest
        force the task counts as contact sinks the peg ``F / k`` into a wall, which
        must stay below the clearance_penetration health check's share of the
        clearance."""
        c_m = env.clearance_m
        if env.contact_model == "hydroelastic":
            margin = env.hydroelastic_margin_m
            if margin < 0.25 * c_m:
                return
            # Named: the field the scenario moved from its default (the margin if it
            # did, else the clearance), both in the message.
            if margin != PegInHole.hydroelastic_margin_m:
                c.add("environment.hydroelastic_margin_m", f"{margin!r} m is too large for "
                      f"environment.clearance_m = {c_m:g} m: the margin must stay below a "
                      f"quarter of the clearance (else the peg touches the walls early); "
                      f"give a margin < {0.25 * c_m:g} m")
            else:
                c.add("environment.clearance_m", f"{c_m!r} m is too small for the "
                      f"hydroelastic margin environment.hydroelastic_margin_m = {margin:g} m: "
                      f"the margin must stay below a quarter of the clearance (else the peg "
                      f"touches the walls early); give clearance_m > {4.0 * margin:g} m or a "
                      f"margin < {0.25 * c_m:g} m")
            return
        if scenario.task is None:
            return
        fraction = scenario.health.penetration_fraction_of_clearance
        force = scenario.task.contact_threshold_N
        k = env.contact_stiffness_N_per_m
        if _positive_number(fraction) and _positive_number(force) and \
                force / k >= fraction * c_m:
            c.add("environment.clearance_m", f"{c_m!r} m is below what the point contact can "
                  f"resolve: at the task's contact threshold task.contact_threshold_N = "
                  f"{force:g} N the peg already sinks {force / k:g} m into a wall "
                  f"(environment.contact_stiffness_N_per_m = {k:g} N/m), more than "
                  f"health.penetration_fraction_of_clearance = {fraction:g} of the clearance; "
                  f"give clearance_m > {force / (k * fraction):g} m or a stiffer contact")

    def validate_task(self, env, task, assembly_metrics, c):
        """The task's depths against the hole (and its entrance funnel)."""
        if task.target_depth_m > env.hole_depth_m:
            c.add("task.target_depth_m", f"must not exceed environment.hole_depth_m = "
                  f"{env.hole_depth_m:g} m (got {task.target_depth_m!r})")
        _check_target_below_funnel(c, env, task.target_depth_m, "task.target_depth_m")
        if assembly_metrics is not None:
            _check_target_below_funnel(c, env, assembly_metrics.target_depth_m,
                                       "assembly_metrics.target_depth_m")

    def stiffness_problem(self, env, scenario_dir):
        return None

    def stiffness_estimate(self, env, fmu_path=None):
        if env.contact_model == "point":
            return env.contact_stiffness_N_per_m, "environment.contact_stiffness_N_per_m"
        # A compliant box pressed face-on: the pressure field rises from 0 at the
        # surface to E at the centre, a / 2 inside, so k ~ E a^2 / (a / 2) = 2 E a
        # (measured 50 um at 5 N for the default, docs/assembly.md).
        return (2.0 * env.peg_hydroelastic_modulus_Pa * env.peg_side_m,
                "environment (hydroelastic peg tip face, 2 E a)")

    def add_to_plant(self, env, *, plant, scene_graph, X_WT0, arm_info):
        # Welds the peg below the F/T weld (the sensor counts it as tool) and,
        # with hydroelastic contact, sets the plant's contact model itself.
        return AddPegInHole(plant=plant, scene_graph=scene_graph, config=env, X_WT0=X_WT0)

    def add_contact_monitor(self, env, *, builder, plant, environment):
        if env.contact_model == "point":
            # The contact force and the penetration from one Python system: every
            # Python system costs a call per plant step (docs/benchmarks.md).
            # Point contact only: hydroelastic contacts have a pressure field, no
            # depth (the clearance check then does not run; docs/health.md).
            monitor = environment.AddContactAndPenetrationMonitor(builder=builder, plant=plant)
            return ContactMonitor(monitor, penetration=monitor)
        return ContactMonitor(environment.AddContactForceMonitor(builder=builder, plant=plant))

    def task_entrance_W(self, environment):
        return environment.X_WN.translation()


def _check_target_below_funnel(c, env, target_depth_m, path):
    """A target depth inside the entrance funnel is no insertion (the bore begins
    under the chamfer): refused before the run, not judged a success after it."""
    try:
        h = chamfer_height_m(float(env.chamfer_width_m), float(env.chamfer_angle_deg))
        target = float(target_depth_m)
    except (TypeError, ValueError):
        return   # the fields' own checks report the bad values
    if math.isfinite(h) and math.isfinite(target) and h > 0.0 and target <= h:
        c.add(path, f"must be deeper than the chamfer's height {1e3 * h:.4g} mm "
              f"(environment.chamfer_width_m x tan(chamfer_angle_deg)): the bore begins "
              f"below the funnel, a target inside it is no insertion (got {target!r})")


KIND = register(PegInHoleKind())
