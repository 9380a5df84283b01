"""What the three hybrid force/motion kinds share (modified, classical, decoupled):
the controller-FMU option (``implementation: !FmuImplementation``), the gain
design of D on the robot's plant (generalized eigenvalues, docs/gain_design.md)
and the systems the station builds for them."""

from hybrid_systems.config import DIRECTION_NAMES, FmuImplementation
from hybrid_systems.control.fmu_controller import MakeFmuController
from hybrid_systems.control.systems import HybridForceMotionController
from hybrid_systems.parts.kinds import ControllerKind
from hybrid_systems.part_registry import kind_of

__all__ = ["HybridControllerKind"]


class HybridControllerKind(ControllerKind):
    #: The force map the gain design models ("modified" or "decoupled").
    force_map = "modified"

    @property
    def fmu_scheme(self):
        """The controller FMU runs each hybrid law under its own variant's name."""
        return self.variant

    def validate(self, ctl, scenario, c, scenario_dir):
        impl = ctl.implementation
        if self.runs_fmu(ctl):
            c.choice("implementation.fmi_version", impl.fmi_version, [2, 3])
            switch = scenario.contact_switch
            if switch is not None and scenario.task is None and \
                    switch.period_s not in (None, ctl.period_s):
                c.root().add("contact_switch.period_s",
                             f"must be None or controller.period_s = {ctl.period_s} with the "
                             f"controller FMU (it runs its switch at every sample); got "
                             f"{switch.period_s}")

    def runs_fmu(self, ctl):
        return isinstance(ctl.implementation, FmuImplementation)

    def python_factory(self):
        """The Python system of the law for ``AddHybridController`` (None: its default)."""
        return None

    def python_task_factory(self):
        """The Python system of the law, ``make(plant, config, model_instance=,
        time_constants_s=, q_rest=)`` (beside a task, and what the FMU export reads)."""
        return HybridForceMotionController

    def controller_factory(self, ctl, switch_config):
        if self.runs_fmu(ctl):
            # The controller FMU in place of the Python law, with its own contact
            # switch (the Python switch stays for the logs and checks it each sample).
            return MakeFmuController(switch_config=switch_config,
                                     fmi_version=ctl.implementation.fmi_version)
        return self.python_factory()

    def task_controller_factory(self, ctl):
        if self.runs_fmu(ctl):
            # The controller FMU; the task sets its selection and f_d (no switch of its own).
            return MakeFmuController(fmi_version=ctl.implementation.fmi_version)
        return self.python_task_factory()

    def design(self, resolved, *, directions, stiffness):
        """D of the force rows on the robot's plant at the initial posture."""
        # lazy: the design pulls scipy.optimize (~0.4 s of import), which validate does not need
        from hybrid_systems.analysis.design import design_force_damping_at

        scenario = resolved.scenario
        gd, ctl = scenario.gain_design, scenario.controller
        # The design's per-direction inputs are positional in spatial order
        # (rx ry rz x y z); the scenario gives them in contact_switch order.
        order = sorted(range(len(directions)), key=lambda i: DIRECTION_NAMES.index(directions[i]))
        plant, instance, context = kind_of(scenario.robot).plant_at(scenario.robot, resolved.q0)
        result = design_force_damping_at(
            plant, context, model_instance=instance, tcp_frame=ctl.tcp_frame,
            time_constants_s=resolved.time_constants_assumed_s,
            stiffness_N_per_m=[stiffness[i] for i in order],
            damping_ratio=[gd.damping_ratio[i] for i in order],
            velocity_feedback=[resolved.velocity_feedback_per_direction[directions[i]]
                               for i in order],
            force_directions=[directions[i] for i in order],
            task_directions=ctl.task_directions,
            period_s=ctl.period_s if gd.domain == "discrete" else None,
            force_map=self.force_map)
        damping = list(ctl.damping_N_s_per_m)
        for direction, value in zip(result.force_directions, result.D_N_s_per_m):
            damping["xyz".index(direction)] = float(value)
        ctl.damping_N_s_per_m = damping
        return result


def validate_velocity_feedback(ctl, c):
    """P >= 0, three per group (modified and decoupled kinds)."""
    c.vector("velocity_feedback_linear", ctl.velocity_feedback_linear, length=3, low=0.0)
    c.vector("velocity_feedback_angular", ctl.velocity_feedback_angular, length=3, low=0.0)
