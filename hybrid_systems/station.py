"""The station builder: one place that turns a resolved scenario into a Drake Diagram.

In the manner of Drake's hardware_sim and ``MakeHardwareStation``: integrators
call ``MakeHybridStation(scenario, ...)`` and hook in through callbacks with
manipulation's names and signatures (``parser_preload_callback(parser)``,
``parser_prefinalize_callback(parser)``, ``prebuild_callback(builder)``); the
returned Station holds the Diagram, whose exported ports are named
``{model}.{port}``. The CLI, the runner and the analysis all use it; nothing
else in the project builds the full diagram.

The scenario is resolved once (``resolve.resolve_scenario``: defaults, K_P,
the designed D, the stiffness estimate, the absolute FMU path) and the station
validates nothing again. It is built by a fixed sequence of Add steps, each
short and each reading one section of the resolved scenario:

    _AddPlant -> parser_preload_callback -> _AddArm -> _AddNativeEnvironment
    -> _ConfigureServos -> parser_prefinalize_callback -> Finalize()
    -> _AddVelocityLoop -> _AddSensor -> _AddController -> _AddEnvironmentSystem
    -> _AddContactMonitor -> _ExportPorts -> _AddLogging -> _AddVisualization
    -> prebuild_callback -> Build()
"""

from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (ConstantVectorSource, LogVectorOutput, Multiplexer,
                                        ZeroOrderHold)

from hybrid_systems import config as cfg
from hybrid_systems.errors import ConfigError
from hybrid_systems.resolve import ResolvedScenario, resolve_scenario
from hybrid_systems.robots import add_robot_arm, robot_plant
from hybrid_systems.velocity_loop import (
    ConfigureArmServos, joint_inertia_diagonal, AddVelocityControlledArm, set_consistent_arm_state,
)
from hybrid_systems.sensing import AddWristForceTorqueSensor
from hybrid_systems.environments.peg_in_hole import PEG_TIP_FRAME_NAME
from hybrid_systems.parts import kind_of

__all__ = ["Station", "MakeHybridStation", "exported_port_names", "set_station_arm_state",
           "log_period_s"]


@dataclass
class Station:
    """What ``MakeHybridStation`` built: the diagram and handles into it.

    A context manager: ``with MakeHybridStation(...) as station:`` closes the
    FMU environments it holds on exit (``close()`` does the same).
    """

    # The built Diagram (None inside ``prebuild_callback``).
    diagram: object
    plant: object
    scene_graph: object
    robot_instance: object
    # The resolved scenario the station was built from.
    resolved: ResolvedScenario
    # TCP pose at the initial posture.
    X_WT0: RigidTransform
    # Named subsystems ("velocity_loop", "controller", "contact_switch",
    # "reference", "sensor", "environment", "contact_monitor"; with a task
    # "task" in place of "contact_switch" and "reference").
    systems: dict = field(default_factory=dict)
    # Loggers by name: (VectorLogSink, column names of its rows). The station
    # logs all its signal groups through one multiplexer into "signals".
    loggers: dict = field(default_factory=dict)
    # Objects that must be closed after the simulation (FMU environments).
    closables: list = field(default_factory=list)
    # A SerialArm's serial_arm.ArmInfo (chain, limits, sensor weld, tool body);
    # None for the YuMi and the planar arm.
    arm_info: object = None

    @property
    def scenario(self) -> cfg.Scenario:
        """The complete scenario as built (defaults and designed gains filled in)."""
        return self.resolved.scenario

    @property
    def design(self):
        """The gain design's result (analysis.design.DesignResult), or None."""
        return self.resolved.design

    def close(self) -> None:
        for item in self.closables:
            item.close()
        self.closables.clear()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


@dataclass
class _Build:
    """What the Add steps share while the station is being built."""

    builder: DiagramBuilder
    resolved: ResolvedScenario
    plant: object = None
    scene_graph: object = None
    robot: object = None
    X_WT0: RigidTransform = None
    arm: object = None
    arm_info: object = None
    native_env: object = None
    force_port: object = None
    contact_port: object = None
    systems: dict = field(default_factory=dict)
    loggers: dict = field(default_factory=dict)
    closables: list = field(default_factory=list)

    @property
    def scenario(self):
        return self.resolved.scenario


# --------------------------------------------------------------------------
# The Add steps, in build order


def _AddPlant(b: _Build):
    b.plant, b.scene_graph = AddMultibodyPlant(b.scenario.plant, b.builder)
    b.plant.set_name("plant")


def _AddArm(b: _Build):
    b.robot, b.arm_info = add_robot_arm(b.plant, b.scenario)
    joints = [b.plant.get_joint(j) for j in b.plant.GetJointIndices(b.robot)
              if b.plant.get_joint(j).num_positions() == 1]
    for joint, value in zip(joints, b.resolved.q0):
        joint.set_default_positions([float(value)])
    # The TCP pose before Finalize(): from the robot's own scratch plant.
    plant, instance, context = robot_plant(b.scenario)
    b.X_WT0 = plant.CalcRelativeTransform(
        context, plant.world_frame(),
        plant.GetFrameByName(b.scenario.controller.tcp_frame, instance))


def _AddNativeEnvironment(b: _Build):
    """The environment kind's native model, added to the unfinalized plant (or none)."""
    env = b.scenario.environment
    b.native_env = kind_of(env).add_to_plant(env, plant=b.plant, scene_graph=b.scene_graph,
                                             X_WT0=b.X_WT0, arm_info=b.arm_info)
    if b.native_env is not None:
        b.systems["environment"] = b.native_env


def _ConfigureServos(b: _Build):
    plant, instance, context = robot_plant(b.scenario)
    ConfigureArmServos(plant=b.plant, model_instance=b.robot, config=b.scenario.velocity_loop,
                       q0=b.resolved.q0,
                       joint_inertia=joint_inertia_diagonal(plant, context, instance))


def _AddVelocityLoop(b: _Build):
    b.arm = AddVelocityControlledArm(builder=b.builder, plant=b.plant, model_instance=b.robot,
                                     config=b.scenario.velocity_loop, q0=b.resolved.q0)
    b.systems["velocity_loop"] = b.arm.system


def _AddSensor(b: _Build):
    if not kind_of(b.scenario.robot).spatial:
        # A planar arm runs in free motion: no wrist sensor, a zero reading.
        sensor = b.builder.AddNamedSystem("sensor", ConstantVectorSource(np.zeros(6)))
        b.force_port = sensor.get_output_port()
    else:
        names = {} if b.arm_info is None else {
            "weld_joint_name": b.arm_info.sensor_weld.name(),
            "tcp_frame_name": b.arm_info.tcp_frame.name()}
        sensor = AddWristForceTorqueSensor(builder=b.builder, plant=b.plant,
                                           config=b.scenario.sensor, model_instance=b.robot,
                                           **names)
        b.force_port = sensor.GetOutputPort("F_TCP_W_measured")
    b.systems["sensor"] = sensor


def _AddController(b: _Build):
    """The controller chosen by the config's tag; the reference and contact switch,
    or, with a task, the assembly sequencer in their place. Same ports either way."""
    # lazy: control.systems loads pydrake, scipy.linalg; keeps it out of importing station
    from hybrid_systems.control.systems import AddHybridController, ConnectHybridController

    s = b.scenario
    if s.task is not None:
        _AddTaskController(b)
        return
    kind = kind_of(s.controller)
    # The kind's system (None: AddHybridController's default); the compliant laws'
    # reference starts from their own TCP kinematics (their tcp_frame).
    factory = kind.controller_factory(s.controller, s.contact_switch)
    X_WT0 = b.X_WT0 if kind.reference_from_station_pose else None
    parts = AddHybridController(
        builder=b.builder, plant=b.plant, model_instance=b.robot,
        controller_config=s.controller, switch_config=s.contact_switch,
        reference_config=s.reference, time_constants_s=b.resolved.time_constants_assumed_s,
        q0=b.resolved.q0, X_WT0=X_WT0, name_prefix="", controller_factory=factory)
    ConnectHybridController(builder=b.builder, systems=parts, estimated_state=b.arm.state,
                            F_TCP_W_measured=b.force_port,
                            velocity_command=b.arm.velocity_command)
    b.systems.update(reference=parts.reference, contact_switch=parts.switch,
                     controller=parts.controller)
    if kind.runs_fmu(s.controller):
        b.closables.append(parts.controller)


def _AddTaskController(b: _Build):
    """Controller + AssemblyTaskSequencer: the sequencer's four reference outputs
    feed the controller's ports of the same names (validation guarantees a
    PegInHole environment and task.period_s == controller.period_s)."""
    # lazy: control.assembly_task loads scipy.linalg; keeps it out of importing station
    from hybrid_systems.control.assembly_task import AssemblyTaskSequencer

    s = b.scenario
    kind = kind_of(s.controller)
    make = kind.task_controller_factory(s.controller)
    controller = b.builder.AddNamedSystem("controller", make(
        b.plant, s.controller, model_instance=b.robot,
        time_constants_s=b.resolved.time_constants_assumed_s, q_rest=b.resolved.q0))
    task = b.builder.AddNamedSystem("task", AssemblyTaskSequencer(
        b.plant, s.task, entrance_W=kind_of(s.environment).task_entrance_W(b.native_env), q0=b.resolved.q0,
        model_instance=b.robot, tcp_frame=s.controller.tcp_frame, tip_frame=PEG_TIP_FRAME_NAME))
    connect = b.builder.Connect
    connect(b.arm.state, controller.GetInputPort("estimated_state"))
    connect(b.arm.state, task.GetInputPort("estimated_state"))
    connect(b.force_port, controller.GetInputPort("F_TCP_W_measured"))
    connect(b.force_port, task.GetInputPort("F_TCP_W_measured"))
    for name in ("X_WT_desired", "V_WT_desired", "selection", "F_TCP_W_desired"):
        connect(task.GetOutputPort(name), controller.GetInputPort(name))
    connect(controller.GetOutputPort("velocity_command"), b.arm.velocity_command)
    b.systems.update(controller=controller, task=task)
    if kind.runs_fmu(s.controller):
        b.closables.append(controller)


def _AddEnvironmentSystem(b: _Build):
    """The environment kind's system beside the finalized plant (an FMU), or none."""
    env = b.scenario.environment
    added = kind_of(env).add_to_diagram(env, builder=b.builder, plant=b.plant, X_WT0=b.X_WT0,
                                        resolved=b.resolved)
    if added is None:
        return
    b.systems["environment"] = added.system
    if added.closable:
        b.closables.append(added.system)
    if added.contact_port is not None:
        b.contact_port = added.contact_port


def _AddContactMonitor(b: _Build):
    """The ground-truth contact force of a native environment (for the logs)."""
    env = b.scenario.environment
    if b.native_env is None:
        return
    added = kind_of(env).add_contact_monitor(env, builder=b.builder, plant=b.plant,
                                             environment=b.native_env)
    if added is None:
        return
    if added.penetration is not None:
        b.systems["penetration_monitor"] = added.penetration
    b.systems["contact_monitor"] = added.system
    b.contact_port = added.system.GetOutputPort("F_contact_W")


def _ExportPorts(b: _Build, include_controller: bool):
    export = b.builder.ExportOutput
    export(b.arm.state, "robot.state")
    if include_controller:
        controller = b.systems["controller"]
        export(b.force_port, "sensor.F_TCP_W_measured")
        export(controller.GetOutputPort("velocity_command"), "controller.velocity_command")
        task = b.systems.get("task")
        if task is None:
            switch = b.systems["contact_switch"]
            export(switch.GetOutputPort("mode"), "contact_switch.mode")
            export(switch.GetOutputPort("selection"), "contact_switch.selection")
            export(b.systems["reference"].GetOutputPort("X_WT_desired"), "reference.X_WT_desired")
        else:
            for name in ("task_state", "selection", "X_WT_desired"):
                export(task.GetOutputPort(name), f"task.{name}")
    if b.contact_port is not None:
        export(b.contact_port, "environment.F_contact_W")
    export(b.plant.get_contact_results_output_port(), "plant.contact_results")


def log_period_s(scenario: cfg.Scenario) -> float:
    """The logging period: ``logging.period_s`` rounded to a whole number of plant steps."""
    h = scenario.plant.time_step
    if h <= 0:
        return scenario.logging.period_s
    return max(1, round(scenario.logging.period_s / h)) * h


def _AddLogging(b: _Build):
    s = b.scenario
    n = b.resolved.num_joints
    controller = b.systems["controller"]
    groups = [
        (b.arm.state, [f"q_{i}" for i in range(n)] + [f"qdot_{i}" for i in range(n)]),
        (controller.GetOutputPort("velocity_command"), [f"qdot_cmd_{i}" for i in range(n)]),
    ]
    # The reference and the desired force are functions of time and of the
    # logged mode: the runner computes them after the run instead of calling
    # two Python systems at every logging sample.
    logged_force = b.force_port
    if s.logging.measured_force == "controller_samples":
        # What the controller sampled, held by a C++ zero-order hold at its
        # sample times (the same context, so the same cached reading): the
        # Python sensor is not called again per logging sample.
        hold = b.builder.AddNamedSystem("measured_force_hold",
                                        ZeroOrderHold(s.controller.period_s, 6))
        b.builder.Connect(b.force_port, hold.get_input_port())
        logged_force = hold.get_output_port()
    groups.append((logged_force, ["torque_x_N_m", "torque_y_N_m", "torque_z_N_m",
                                  "force_x_N", "force_y_N", "force_z_N"]))
    task = b.systems.get("task")
    if task is None:
        # The held selection comes from a state output port (no Python call).
        groups.append((b.systems["contact_switch"].GetOutputPort("latched_selection"),
                       [f"selection_{d}" for d in cfg.DIRECTION_NAMES]))
    else:
        # Assembly scenarios only (the other scenarios' columns are unchanged):
        # the sequencer's selection, its phase (logged, not inferred) and its
        # TCP reference (the runner's tcp_ref_* columns).
        groups.append((task.GetOutputPort("selection"),
                       [f"selection_{d}" for d in cfg.DIRECTION_NAMES]))
        groups.append((task.GetOutputPort("task_state"), ["task_state"]))
        groups.append((task.GetOutputPort("X_WT_desired"),
                       ["task_ref_qw", "task_ref_qx", "task_ref_qy", "task_ref_qz",
                        "task_ref_x_m", "task_ref_y_m", "task_ref_z_m"]))
    if b.contact_port is not None:
        groups.append((b.contact_port,
                       ["contact_force_x_N", "contact_force_y_N", "contact_force_z_N"]))
    penetration = b.systems.get("penetration_monitor")
    if penetration is not None:
        # PegInHole only: the health check of penetration against the clearance.
        groups.append((penetration.GetOutputPort("penetration_m"),
                       ["peg_wall_penetration_m", "peg_max_penetration_m"]))
    # One C++ multiplexer into one sink: one publish event per logging sample
    # instead of one per signal group (docs/benchmarks.md).
    mux = b.builder.AddNamedSystem("signals_mux", Multiplexer([len(c) for _, c in groups]))
    for index, (port, _) in enumerate(groups):
        b.builder.Connect(port, mux.get_input_port(index))
    sink = LogVectorOutput(mux.get_output_port(), b.builder, log_period_s(s))
    sink.set_name("log_signals")
    b.loggers["signals"] = (sink, [c for _, columns in groups for c in columns])


def _AddVisualization(b: _Build, meshcat):
    if meshcat is None:
        return
    # lazy: pydrake.visualization is heavy; loaded only when this runs
    from pydrake.visualization import AddDefaultVisualization
    AddDefaultVisualization(builder=b.builder, meshcat=meshcat)


# --------------------------------------------------------------------------
# The station


def MakeHybridStation(scenario: "Scenario | ResolvedScenario", *,
                      scenario_dir: "Optional[PathLike]" = None,
                      meshcat: "Optional[Meshcat]" = None,
                      parser_preload_callback: Optional[Callable] = None,
                      parser_prefinalize_callback: Optional[Callable] = None,
                      prebuild_callback: Optional[Callable] = None,
                      add_loggers: bool = True, include_controller: bool = True) -> Station:
    """Builds the station Diagram of a scenario.

    Parameters
    ----------
    scenario : Scenario or ResolvedScenario
        A Scenario is resolved (and validated) first with ``scenario_dir``; a
        ResolvedScenario is used as it is. The caller's object is not modified.
    scenario_dir : path, optional
        Folder relative FMU paths are taken from (with a Scenario).
    meshcat : pydrake.geometry.Meshcat, optional
        Adds Drake's default visualization when given.
    parser_preload_callback : callable(parser), optional
        Called before the robot is added; ``parser.plant()`` is the station's plant.
    parser_prefinalize_callback : callable(parser), optional
        Called before ``plant.Finalize()``: add models, frames, geometry.
    prebuild_callback : callable(builder), optional
        Called before ``builder.Build()``: add and connect systems of your own
        (``builder.GetSubsystemByName("controller")`` etc. reach the station's).
    add_loggers : bool
        Add the VectorLogSink the runner reads (``station.loggers``).
    include_controller : bool
        False: an open-loop station with no controller, sensor, switch or
        reference (no Python system unless the environment is an FMU); the
        velocity loop's input is exported as ``robot.velocity_command`` for an
        integrator's own controller (and for the benchmarks' floor).

    Exported ports: inputs none (the controller closes the loop) or
    ``robot.velocity_command``; outputs ``robot.state``,
    ``sensor.F_TCP_W_measured``, ``controller.velocity_command``,
    ``contact_switch.mode``, ``contact_switch.selection``,
    ``reference.X_WT_desired`` (with a task: ``task.task_state``,
    ``task.selection``, ``task.X_WT_desired`` in place of the switch's and the
    reference's), ``environment.F_contact_W`` (when the environment provides
    it), ``plant.contact_results``.
    """
    resolved = resolve_scenario(scenario, scenario_dir)
    b = _Build(builder=DiagramBuilder(), resolved=resolved)
    _AddPlant(b)
    parser = Parser(b.plant)
    if parser_preload_callback is not None:
        parser_preload_callback(parser)
    _AddArm(b)
    _AddNativeEnvironment(b)
    _ConfigureServos(b)
    if parser_prefinalize_callback is not None:
        parser_prefinalize_callback(parser)
    b.plant.Finalize()
    _AddVelocityLoop(b)
    if include_controller:
        _AddSensor(b)
        _AddController(b)
    else:
        b.builder.ExportInput(b.arm.velocity_command, "robot.velocity_command")
    _AddEnvironmentSystem(b)
    if add_loggers:
        _AddContactMonitor(b)
    _ExportPorts(b, include_controller)
    if add_loggers and include_controller:
        _AddLogging(b)
    _AddVisualization(b, meshcat)
    station = Station(diagram=None, plant=b.plant, scene_graph=b.scene_graph,
                      robot_instance=b.robot, resolved=resolved, X_WT0=b.X_WT0,
                      systems=b.systems, loggers=b.loggers, closables=b.closables,
                      arm_info=b.arm_info)
    if prebuild_callback is not None:
        prebuild_callback(b.builder)
    diagram = b.builder.Build()
    diagram.set_name("hybrid_station")
    station.diagram = diagram
    return station


def exported_port_names(diagram) -> tuple:
    """Names of the station's exported (input, output) ports."""
    inputs = [diagram.get_input_port(i).get_name() for i in range(diagram.num_input_ports())]
    outputs = [diagram.get_output_port(i).get_name() for i in range(diagram.num_output_ports())]
    return inputs, outputs


def set_station_arm_state(station: Station, root_context, q, v) -> None:
    """Puts the station's arm at (q, v) in the plant AND in the velocity loop's state.

    ``velocity_loop.set_consistent_arm_state`` with the plant, arm instance,
    velocity loop and q0 (the scenario's initial posture, the lag's origin)
    taken from ``station``.
    """
    loop = station.systems.get("velocity_loop")
    if loop is None:
        raise ConfigError("the station has no velocity loop", field="velocity_loop")
    set_consistent_arm_state(plant=station.plant, model_instance=station.robot_instance,
                             velocity_loop=loop, root_context=root_context, q=q, v=v,
                             q0=station.resolved.q0)
