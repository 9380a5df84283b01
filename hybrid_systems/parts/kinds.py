"""What a part kind is: the hooks validation, resolution, the station and health call.

A kind is an object (usually a module-level instance of a subclass below)
carrying its config dataclass as ``config``; the dataclass's class name is
its YAML tag (``environment: !GuidedSpring {...}``). Every hook has a default
that does nothing, so a kind implements only what it has. The callers iterate
over the scenario's parts and ask each part's kind
(``hybrid_systems.parts.kind_of(config)``); none of them switches on a config
class. docs/architecture.md ("Adding a part kind") shows a whole kind.
"""

import abc
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from hybrid_systems.schema.common import DIRECTION_NAMES

__all__ = ["PartKind", "EnvironmentKind", "EnvironmentGeometry", "DiagramPart",
           "ContactMonitor", "RobotKind", "VelocityLoopKind", "ControllerKind",
           "NullSpaceKind", "TaskKind"]


class PartKind(abc.ABC):
    """A swappable part of a scenario: one config class in one slot. The hooks a kind
    must give are abstract (a kind without one cannot be made, so registering it fails
    at once); the others have defaults."""

    #: The Scenario field the kind fills: "robot", "velocity_loop",
    #: "controller", "environment" or "task".
    slot: str = ""
    #: The config dataclass (its class name is the YAML tag).
    config: type = None

    @property
    def name(self) -> str:
        """The YAML tag (without the "!")."""
        return self.config.__name__

    def validate(self, config, scenario, checker, scenario_dir) -> None:
        """The field rules: add a problem per violated rule to ``checker``, whose
        paths are already prefixed with the slot (``environment.``)."""

    def check_before_run(self, config, scenario, checker, scenario_dir) -> None:
        """Checks across fields that need every field valid (called only when
        the scenario has no problem so far); ``checker`` is unprefixed."""

    def resolve(self, config, scenario_dir) -> dict:
        """Fills in what the kind derives from its own config (in place, on the
        resolution's copy); returns the ResolvedScenario fields it sets
        (by name, e.g. ``{"fmu_path": path}``)."""
        return {}


@dataclass
class EnvironmentGeometry:
    """What the health checks need to know about the environment (W frame)."""

    # Unit direction into the environment (the tool pushes along it).
    into_W: np.ndarray
    # A point of the contact surface at rest.
    surface_W: np.ndarray
    # Stiffness and damping facing the tool (contact), N/m, N s/m.
    contact_stiffness_N_per_m: float
    contact_damping_N_s_per_m: float
    # Spring in series behind the contact (guided spring), N/m; None: a wall.
    spring_stiffness_N_per_m: float = None
    # Travel of the environment (plate travel, wall thickness), m.
    travel_m: float = 0.03


@dataclass
class DiagramPart:
    """What an environment's ``add_to_diagram`` added: its system, the port of
    the contact force it applies (3, W; or None) and whether the station must
    close it after the run (an FMU)."""

    system: object
    contact_port: object = None
    closable: bool = False


@dataclass
class ContactMonitor:
    """What an environment's ``add_contact_monitor`` added: the system whose
    ``F_contact_W`` output is logged, and (optionally) the one whose
    ``penetration_m`` output the clearance check reads."""

    system: object
    penetration: object = None


class EnvironmentKind(PartKind):
    """What the tool touches. The station calls ``add_to_plant`` before the
    plant is finalized (a native Drake model), ``add_to_diagram`` after it (a
    system of its own beside the plant), then ``add_contact_monitor``."""

    slot = "environment"
    #: The environment touches the TCP body's collision geometry "tool_tip"
    #: (a SerialArm model must then have it).
    touches_tool_tip: bool = False
    #: Nothing to touch (the only environment a planar arm may run with).
    free_motion: bool = False
    #: Holds the assembly fixture an ``AssemblyTask`` needs (its
    #: ``task_entrance`` and ``tip_frame``).
    assembly_fixture: bool = False
    #: Drake's own implicit contact: passive by construction, so the
    #: passivity check allows the log's quadrature error. An explicit coupling
    #: (an FMU, a Python force law) can inject energy: checked strictly.
    passive_by_construction: bool = True
    #: A plate on a linear spring along the contact normal, behind a linear
    #: contact (the guided spring): what ``analysis.reduced_model`` models.
    reduced_model: bool = False

    def stiffness_problem(self, config, scenario_dir) -> Optional[str]:
        """None when the environment states its stiffness; else why a gain design
        needs ``gain_design.stiffness_estimate_N_per_m`` (the message at that path)."""
        return f"must be given: a {type(config).__name__} environment has no stiffness"

    def stiffness_estimate(self, config, fmu_path=None):
        """(stiffness along the contact normal N/m, where it came from), or
        (None, why there is none). Never a guess."""
        return None, f"a {type(config).__name__} environment has no stiffness"

    def environment_file(self, config, scenario_dir) -> Optional[Path]:
        """The file the environment runs (an FMU), found as validation found it, or
        None (none, or not found: validation reports that). A sweep point's
        content hash includes the file's digest."""
        return None

    def contact_normal_W(self, config) -> Optional[np.ndarray]:
        """The outward unit normal of a fixed contact surface (for the check that
        f_d presses into it), or None."""
        return None

    def desired_force_problem(self, config, f_d) -> Optional[str]:
        """Why |f_d| pressing into the environment cannot be reached, or None."""
        return None

    def relax_coupling_check(self, config) -> None:
        """``--allow-unstable-coupling``: a predicted-unstable coupling warns
        instead of refusing (environments with an explicit coupling)."""

    def add_to_plant(self, config, *, plant, scene_graph, X_WT0, arm_info):
        """Adds a native model to the unfinalized plant; returns its handle
        (kept as the station's ``systems["environment"]``) or None."""
        return None

    def add_to_diagram(self, config, *, builder, plant, X_WT0, resolved) -> Optional[DiagramPart]:
        """Adds a system beside the finalized plant (connected to it); or None."""
        return None

    def add_contact_monitor(self, config, *, builder, plant, environment) -> Optional[ContactMonitor]:
        """Adds the ground-truth contact force monitor of a native environment
        (``environment``: what ``add_to_plant`` returned); or None."""
        return None

    def health_geometry(self, config, station, *, scenario_dir=None,
                        default_travel_m=0.03) -> Optional[EnvironmentGeometry]:
        """The geometry the contact checks use; None: they do not run."""
        return None

    def task_entrance_W(self, environment) -> Optional[np.ndarray]:
        """Assembly fixtures: the nominal entrance (W) from ``add_to_plant``'s handle."""
        return None

    def validate_task(self, config, task, assembly_metrics, checker) -> None:
        """Assembly fixtures: the task's fields against the fixture (unprefixed paths)."""

    def tool_coordinate(self, config, p_WT0) -> Optional[tuple]:
        """(a, offset) of a one-dimensional environment: ``a . p_WT - offset`` is
        its tool coordinate (the arm FMU's ``environment_axis_*`` and
        ``environment_offset``), with the TCP at ``p_WT0`` at the start; None:
        the environment has no such coordinate."""
        return None

    def cosimulation_fmu(self, config, *, fmi_version, plant_step_s) -> Optional[tuple]:
        """The environment as a co-simulation FMU (the SSP export): (FMU file,
        {parameter: value}, communication step s, the FmuEnvironment config whose
        port mapping the connections follow, or None for ours); None: it has none.
        ``config`` is the resolved one (an FMU's path is absolute there)."""
        return None


#: The robots' scratch plants (``RobotKind.scratch_plant``), by config and folder.
_SCRATCH_PLANTS = {}


class RobotKind(PartKind):
    """The arm. ``spatial``: a spatial serial arm (6-D task, kinematics read from
    its plant, a wrist F/T sensor, joint limits, any environment); a planar arm
    is not one (task (x, y), free motion only, closed-form kinematics)."""

    slot = "robot"
    spatial: bool = True
    #: Carries the YuMi gripper body the PegInHole fixture welds its peg to.
    carries_yumi_gripper: bool = False

    @abc.abstractmethod
    def num_joints(self, config) -> int:
        ...

    @abc.abstractmethod
    def default_posture(self, config) -> list:
        """The initial posture when the scenario gives none, rad."""

    def task_direction_names(self, config) -> tuple:
        """The task directions the robot can have."""
        return DIRECTION_NAMES

    @abc.abstractmethod
    def add_to_plant(self, config, plant):
        """Adds the arm to an unfinalized plant: (model instance, serial_arm.ArmInfo or None)."""

    @abc.abstractmethod
    def kinematics_model(self, config):
        """(SerialArm config of the model, hashable cache key) for the plant kinematics;
        ConfigError for a robot without them."""

    @abc.abstractmethod
    def mass_matrices(self, config, q):
        """M(q) (reflected rotor inertia included), (..., n, n)."""

    def postures(self, config) -> list:
        """(field, posture) of the joint postures the config itself gives (checked
        against the joint limits at ``robot.<field>``)."""
        return []

    def scratch_plant(self, config):
        """(finalized continuous plant of the robot alone, its model instance).

        Built once per config (and folder, for a relative model file) and
        shared read-only: resolution, the station build and the health set-up
        ask for the kinematics and the mass matrix several times; the model is
        parsed once. Every caller makes a context of its own."""
        key = (repr(config), str(Path.cwd()))
        if key not in _SCRATCH_PLANTS:
            plant = MultibodyPlant(0.0)
            instance, _ = self.add_to_plant(config, plant)
            plant.Finalize()
            _SCRATCH_PLANTS[key] = (plant, instance)
        return _SCRATCH_PLANTS[key]

    def plant_at(self, config, q):
        """(plant, instance, context): the scratch plant and a new context at ``q``."""
        plant, instance = self.scratch_plant(config)
        context = plant.CreateDefaultContext()
        plant.SetPositions(context, instance, np.asarray(q, dtype=float))
        return plant, instance, context

    def report_name(self, config) -> str:
        return type(config).__name__

    def sensor_and_tcp_frames(self, config) -> Optional[tuple]:
        """(F/T sensor weld joint, TCP frame) names of the model, for the arm FMU's
        chain; None: the robot has no arm FMU."""
        return None

    def same_model(self, a, b) -> bool:
        """Whether two configs of this kind are the same arm model."""
        return True


class VelocityLoopKind(PartKind):
    """The inner joint velocity loop of eq. (6)."""

    slot = "velocity_loop"
    #: The loop is eq. (6) exactly, T_VR q'' + q' = q'_r (the arm FMU and the
    #: sampled-map cross-check model only this loop).
    exact_lag: bool = False

    #: The loop's short name (``VelocityControlledArm.kind``, reports).
    loop_name: str = ""

    @abc.abstractmethod
    def servo_gains(self, config, joint_inertia):
        """(K_s, B_s) per joint, chain order: the PD the plant's joint servo runs."""

    def check_config(self, config, *, num_joints, field_prefix) -> None:
        """The public builders' field check of the kind's own fields (beyond
        ``time_constants_s``): raises ConfigError at ``field_prefix.<field>``."""

    def servo_design(self, config, joint_inertia):
        """(K_p, K_d, the closed-loop pole time constants or None) per joint:
        what ``velocity_loop.ConfigureArmServos`` sets and reports."""
        kp, kd = self.servo_gains(config, joint_inertia)
        return kp, kd, None

    def lifts_effort_limits(self, config) -> bool:
        """The actuators' effort limits are lifted (+inf) (else kept from the model)."""
        return False

    @abc.abstractmethod
    def reference_discretization(self, config, time_constants_s, permutation, time_step_s):
        """(A, B, C, D) of the loop's reference LinearSystem at the plant step, in
        actuator order (``permutation`` P maps chain order to it): its output is
        the desired state [q - q0; q'] of the plant's joint PD at the end of the step."""

    @abc.abstractmethod
    def tracking_envelope(self, config, *, joint_inertia, plant_step_s):
        """The loop's own deviation from eq. (6) after a unit command step: a
        function of (tau (s)) -> (..., n) envelope (the velocity_tracking check)."""


class ControllerKind(PartKind):
    """The task-space controller. ``variant`` names its law in reports and in the
    analysis models; the station builds it through ``AddHybridController`` with
    the kind's ``controller_factory`` (None: the modified / classical system)."""

    slot = "controller"
    #: "modified", "classical", "decoupled", "admittance", "impedance".
    variant: str = ""
    #: Virtual dynamics of its own in every row (admittance, impedance): each
    #: force row is designed on its own 1-D loop, and there is no full-loop model.
    compliant: bool = False
    #: The free-motion model of eqs. (8)/(13) its position part follows.
    free_motion_variant: str = "modified"
    #: The (virtual) damping may be 0 (an undamped compliant row); else D > 0.
    zero_damping_allowed: bool = False
    #: The reference starts at the station's TCP pose (else at the controller's own).
    reference_from_station_pose: bool = True
    #: The controller FMU's ``scheme`` that runs the law
    #: (``fmu_models.CONTROLLER_SCHEMES``); None: the law has no controller FMU.
    fmu_scheme: Optional[str] = None

    def velocity_feedback(self, config):
        """(P of rx, ry, rz; P of x, y, z), dimensionless: the -P J q' feedback."""
        return [0.0] * 3, [0.0] * 3

    def direction_lists(self, config) -> list:
        """(field, directions) of the config's own lists of direction names (each
        direction at most once)."""
        return []

    def validate_gain_design(self, config, scenario, c) -> None:
        """Rules the kind's gain design adds (``c`` unprefixed)."""

    @abc.abstractmethod
    def design(self, resolved, *, directions, stiffness):
        """Runs the gain design of ``directions`` against ``stiffness`` (one per
        direction), writes the designed damping into the resolved scenario's
        controller and returns the design's result."""

    def runs_fmu(self, config) -> bool:
        """The law runs in the controller FMU (the station closes it after the run)."""
        return False

    def controller_factory(self, config, switch_config):
        """``AddHybridController``'s ``controller_factory`` (None: its default)."""
        return None

    @abc.abstractmethod
    def task_controller_factory(self, config):
        """The controller system's factory ``make(plant, config, model_instance=,
        time_constants_s=, q_rest=)`` beside an assembly task (no contact switch)."""


class NullSpaceKind(PartKind):
    """The null-space input zeta of (I - J^+ J) zeta (``controller.null_space``)."""

    slot = "controller.null_space"
    #: The law's name: ``control.systems`` sets up and evaluates zeta by it, the
    #: controller FMU reads it as its ``null_space`` parameter (a key of
    #: ``fmu_models.CONTROLLER_NULL_SPACES``), the reduced model follows it.
    #: "none": zeta = 0; "posture": zeta = gain (q_rest - q); "joint_limit":
    #: zeta pushes joints away from their limits inside a margin.
    mode: str = ""

    def postures(self, config) -> list:
        """(field, posture) of the joint postures the config gives (limits check)."""
        return []


class TaskKind(PartKind):
    """A reference sequence in place of the contact switch and the Cartesian
    reference (``task:``; None: the switch and the approach)."""

    slot = "task"

    @abc.abstractmethod
    def force_directions(self, config) -> list:
        """The translational force rows the task drives (x, y, z order)."""

    def direction_lists(self, config) -> list:
        """(field, directions) of the config's lists of direction names."""
        return []
