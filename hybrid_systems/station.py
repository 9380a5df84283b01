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
short, each a function of the resolved scenario and the handles it connects to
(builder, plant, ...) that returns what it added; MakeHybridStation hands
those on (no build state is shared):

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


# --------------------------------------------------------------------------
# The Add steps, in build order. Each is a function of the resolved scenario and
# the handles it needs (builder, plant, ...); it returns what it added, and
# MakeHybridStation passes that on to the steps that connect to it.


def _AddPlant(builder, resolved):
    """(plant, scene_graph) of ``scenario.plant``."""
    plant, scene_graph = AddMultibodyPlant(resolved.scenario.plant, builder)
    plant.set_name("plant")
    return plant, scene_graph


def _AddArm(plant, resolved):
    """(model instance, serial_arm.ArmInfo or None, X_WT0): the robot kind's arm at q0,
    and the TCP pose there (from the robot's own scratch plant: the station's plant is
    not finalized yet)."""
    scenario = resolved.scenario
    robot, arm_info = add_robot_arm(plant, scenario)
    joints = [plant.get_joint(j) for j in plant.GetJointIndices(robot)
              if plant.get_joint(j).num_positions() == 1]
    for joint, value in zip(joints, resolved.q0):
        joint.set_default_positions([float(value)])
    scratch, instance, context = robot_plant(scenario)
    X_WT0 = scratch.CalcRelativeTransform(
        context, scratch.world_frame(),
        scratch.GetFrameByName(scenario.controller.tcp_frame, instance))
    return robot, arm_info, X_WT0


def _AddNativeEnvironment(resolved, *, plant, scene_graph, X_WT0, arm_info):
    """The environment kind's native model, added to the unfinalized plant: its
    handle, or None."""
    env = resolved.scenario.environment
    return kind_of(env).add_to_plant(env, plant=plant, scene_graph=scene_graph,
                                     X_WT0=X_WT0, arm_info=arm_info)


def _ConfigureServos(resolved, *, plant, robot):
    """The plant's joint servos of the velocity loop (velocity_loop.ServoDesign)."""
    scenario = resolved.scenario
    scratch, instance, context = robot_plant(scenario)
    return ConfigureArmServos(plant=plant, model_instance=robot, config=scenario.velocity_loop,
                              q0=resolved.q0,
                              joint_inertia=joint_inertia_diagonal(scratch, context, instance))


def _AddVelocityLoop(resolved, *, builder, plant, robot):
    """The velocity loop's handles (velocity_loop.VelocityControlledArm)."""
    return AddVelocityControlledArm(builder=builder, plant=plant, model_instance=robot,
                                    config=resolved.scenario.velocity_loop, q0=resolved.q0)


def _AddSensor(resolved, *, builder, plant, robot, arm_info):
    """(sensor system, its measured-wrench port F_TCP_W_measured)."""
    scenario = resolved.scenario
    if not kind_of(scenario.robot).spatial:
        # A planar arm runs in free motion: no wrist sensor, a zero reading.
        sensor = builder.AddNamedSystem("sensor", ConstantVectorSource(np.zeros(6)))
        return sensor, sensor.get_output_port()
    names = {} if arm_info is None else {
        "weld_joint_name": arm_info.sensor_weld.name(),
        "tcp_frame_name": arm_info.tcp_frame.name()}
    sensor = AddWristForceTorqueSensor(builder=builder, plant=plant, config=scenario.sensor,
                                       model_instance=robot, **names)
    return sensor, sensor.GetOutputPort("F_TCP_W_measured")


def _AddController(resolved, *, builder, plant, robot, X_WT0, arm, force_port,
                   native_environment):
    """The controller chosen by the config's tag; the reference and contact switch,
    or, with a task, the assembly sequencer in their place. Same ports either way.
    Returns (its systems by name, the ones to close after the run)."""
    # lazy: control.systems loads pydrake, scipy.linalg; keeps it out of importing station
    from hybrid_systems.control.systems import AddHybridController, ConnectHybridController

    s = resolved.scenario
    if s.task is not None:
        return _AddTaskController(resolved, builder=builder, plant=plant, robot=robot, arm=arm,
                                  force_port=force_port, native_environment=native_environment)
    kind = kind_of(s.controller)
    # The kind's system (None: AddHybridController's default); the compliant laws'
    # reference starts from their own TCP kinematics (their tcp_frame).
    factory = kind.controller_factory(s.controller, s.contact_switch)
    parts = AddHybridController(
        builder=builder, plant=plant, model_instance=robot,
        controller_config=s.controller, switch_config=s.contact_switch,
        reference_config=s.reference, time_constants_s=resolved.time_constants_assumed_s,
        q0=resolved.q0, X_WT0=X_WT0 if kind.reference_from_station_pose else None,
        name_prefix="", controller_factory=factory)
    ConnectHybridController(builder=builder, systems=parts, estimated_state=arm.state,
                            F_TCP_W_measured=force_port, velocity_command=arm.velocity_command)
    systems = dict(reference=parts.reference, contact_switch=parts.switch,
                   controller=parts.controller)
    return systems, [parts.controller] if kind.runs_fmu(s.controller) else []


def _AddTaskController(resolved, *, builder, plant, robot, arm, force_port, native_environment):
    """Controller + AssemblyTaskSequencer: the sequencer's four reference outputs
    feed the controller's ports of the same names (validation guarantees a
    PegInHole environment and task.period_s == controller.period_s).
    Returns (its systems by name, the ones to close after the run)."""
    # lazy: control.assembly_task loads scipy.linalg; keeps it out of importing station
    from hybrid_systems.control.assembly_task import AssemblyTaskSequencer

    s = resolved.scenario
    kind = kind_of(s.controller)
    make = kind.task_controller_factory(s.controller)
    controller = builder.AddNamedSystem("controller", make(
        plant, s.controller, model_instance=robot,
        time_constants_s=resolved.time_constants_assumed_s, q_rest=resolved.q0))
    entrance_W = kind_of(s.environment).task_entrance_W(native_environment)
    task = builder.AddNamedSystem("task", AssemblyTaskSequencer(
        plant, s.task, entrance_W=entrance_W, q0=resolved.q0, model_instance=robot,
        tcp_frame=s.controller.tcp_frame, tip_frame=PEG_TIP_FRAME_NAME))
    connect = builder.Connect
    connect(arm.state, controller.GetInputPort("estimated_state"))
    connect(arm.state, task.GetInputPort("estimated_state"))
    connect(force_port, controller.GetInputPort("F_TCP_W_measured"))
    connect(force_port, task.GetInputPort("F_TCP_W_measured"))
    for name in ("X_WT_desired", "V_WT_desired", "selection", "F_TCP_W_desired"):
        connect(task.GetOutputPort(name), controller.GetInputPort(name))
    connect(controller.GetOutputPort("velocity_command"), arm.velocity_command)
    return dict(controller=controller, task=task), \
        [controller] if kind.runs_fmu(s.controller) else []


def _AddEnvironmentSystem(resolved, *, builder, plant, X_WT0):
    """The environment kind's system beside the finalized plant (an FMU): its
    parts.DiagramPart, or None."""
    env = resolved.scenario.environment
    return kind_of(env).add_to_diagram(env, builder=builder, plant=plant, X_WT0=X_WT0,
                                       resolved=resolved)


def _AddContactMonitor(resolved, *, builder, plant, native_environment):
    """The ground-truth contact force of a native environment (for the logs): its
    parts.ContactMonitor, or None."""
    if native_environment is None:
        return None
    env = resolved.scenario.environment
    return kind_of(env).add_contact_monitor(env, builder=builder, plant=plant,
                                            environment=native_environment)


def _AddFinalizedPlant(builder, resolved, *, parser_preload_callback,
                       parser_prefinalize_callback):
    """The plant's phase, up to ``Finalize()``: plant, arm, native environment, servos
    and the parser callbacks between them. Returns (plant, scene_graph, robot
    instance, arm_info, X_WT0, native environment handle or None)."""
    plant, scene_graph = _AddPlant(builder, resolved)
    parser = Parser(plant)
    if parser_preload_callback is not None:
        parser_preload_callback(parser)
    robot, arm_info, X_WT0 = _AddArm(plant, resolved)
    native_environment = _AddNativeEnvironment(resolved, plant=plant, scene_graph=scene_graph,
                                               X_WT0=X_WT0, arm_info=arm_info)
    _ConfigureServos(resolved, plant=plant, robot=robot)
    if parser_prefinalize_callback is not None:
        parser_prefinalize_callback(parser)
    plant.Finalize()
    return plant, scene_graph, robot, arm_info, X_WT0, native_environment


def _AddEnvironmentParts(resolved, *, builder, plant, X_WT0, native_environment, add_monitor):
    """The environment's system beside the plant (an FMU) and, with ``add_monitor``,
    a native model's contact monitor. Returns (systems by name, the ones to close
    after the run, the contact-force port the logs and exports read, or None)."""
    systems, closables, contact_port = {}, [], None
    environment = _AddEnvironmentSystem(resolved, builder=builder, plant=plant, X_WT0=X_WT0)
    if environment is not None:
        systems["environment"] = environment.system
        if environment.closable:
            closables.append(environment.system)
        contact_port = environment.contact_port
    monitor = (_AddContactMonitor(resolved, builder=builder, plant=plant,
                                  native_environment=native_environment)
               if add_monitor else None)
    if monitor is not None:
        if monitor.penetration is not None:
            systems["penetration_monitor"] = monitor.penetration
        systems["contact_monitor"] = monitor.system
        contact_port = monitor.system.GetOutputPort("F_contact_W")
    return systems, closables, contact_port


def _ExportPorts(builder, *, plant, arm, systems, force_port, contact_port,
                 include_controller: bool):
    export = builder.ExportOutput
    export(arm.state, "robot.state")
    if include_controller:
        controller = systems["controller"]
        export(force_port, "sensor.F_TCP_W_measured")
        export(controller.GetOutputPort("velocity_command"), "controller.velocity_command")
        task = systems.get("task")
        if task is None:
            switch = systems["contact_switch"]
            export(switch.GetOutputPort("mode"), "contact_switch.mode")
            export(switch.GetOutputPort("selection"), "contact_switch.selection")
            export(systems["reference"].GetOutputPort("X_WT_desired"), "reference.X_WT_desired")
        else:
            for name in ("task_state", "selection", "X_WT_desired"):
                export(task.GetOutputPort(name), f"task.{name}")
    if contact_port is not None:
        export(contact_port, "environment.F_contact_W")
    export(plant.get_contact_results_output_port(), "plant.contact_results")


def log_period_s(scenario: cfg.Scenario) -> float:
    """The logging period: ``logging.period_s`` rounded to a whole number of plant steps."""
    h = scenario.plant.time_step
    if h <= 0:
        return scenario.logging.period_s
    return max(1, round(scenario.logging.period_s / h)) * h


def _AddLogging(resolved, *, builder, arm, systems, force_port, contact_port):
    """The one signals logger: {"signals": (VectorLogSink, column names)}."""
    s = resolved.scenario
    n = resolved.num_joints
    controller = systems["controller"]
    groups = [
        (arm.state, [f"q_{i}" for i in range(n)] + [f"qdot_{i}" for i in range(n)]),
        (controller.GetOutputPort("velocity_command"), [f"qdot_cmd_{i}" for i in range(n)]),
    ]
    # The reference and the desired force are functions of time and of the
    # logged mode: the runner computes them after the run instead of calling
    # two Python systems at every logging sample.
    logged_force = force_port
    if s.logging.measured_force == "controller_samples":
        # What the controller sampled, held by a C++ zero-order hold at its
        # sample times (the same context, so the same cached reading): the
        # Python sensor is not called again per logging sample.
        hold = builder.AddNamedSystem("measured_force_hold",
                                      ZeroOrderHold(s.controller.period_s, 6))
        builder.Connect(force_port, hold.get_input_port())
        logged_force = hold.get_output_port()
    groups.append((logged_force, ["torque_x_N_m", "torque_y_N_m", "torque_z_N_m",
                                  "force_x_N", "force_y_N", "force_z_N"]))
    task = systems.get("task")
    if task is None:
        # The held selection comes from a state output port (no Python call).
        groups.append((systems["contact_switch"].GetOutputPort("latched_selection"),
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
    if contact_port is not None:
        groups.append((contact_port,
                       ["contact_force_x_N", "contact_force_y_N", "contact_force_z_N"]))
    penetration = systems.get("penetration_monitor")
    if penetration is not None:
        # PegInHole only: the health check of penetration against the clearance.
        groups.append((penetration.GetOutputPort("penetration_m"),
                       ["peg_wall_penetration_m", "peg_max_penetration_m"]))
    # One C++ multiplexer into one sink: one publish event per logging sample
    # instead of one per signal group (docs/benchmarks.md).
    mux = builder.AddNamedSystem("signals_mux", Multiplexer([len(c) for _, c in groups]))
    for index, (port, _) in enumerate(groups):
        builder.Connect(port, mux.get_input_port(index))
    sink = LogVectorOutput(mux.get_output_port(), builder, log_period_s(s))
    sink.set_name("log_signals")
    return {"signals": (sink, [c for _, columns in groups for c in columns])}


def _AddVisualization(builder, meshcat):
    if meshcat is None:
        return
    # lazy: pydrake.visualization is heavy; loaded only when this runs
    from pydrake.visualization import AddDefaultVisualization
    AddDefaultVisualization(builder=builder, meshcat=meshcat)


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
        False: an open-loop station with no controller, sensor, switch or reference
        (no Python system unless the environment is an FMU); the velocity loop's input
        is exported as ``robot.velocity_command`` (an integrator's own controller).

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
    builder = DiagramBuilder()
    plant, scene_graph, robot, arm_info, X_WT0, native_environment = _AddFinalizedPlant(
        builder, resolved, parser_preload_callback=parser_preload_callback,
        parser_prefinalize_callback=parser_prefinalize_callback)
    systems = {} if native_environment is None else {"environment": native_environment}
    closables, loggers, force_port = [], {}, None
    arm = _AddVelocityLoop(resolved, builder=builder, plant=plant, robot=robot)
    systems["velocity_loop"] = arm.system
    if include_controller:
        systems["sensor"], force_port = _AddSensor(resolved, builder=builder, plant=plant,
                                                   robot=robot, arm_info=arm_info)
        added, to_close = _AddController(resolved, builder=builder, plant=plant, robot=robot,
                                         X_WT0=X_WT0, arm=arm, force_port=force_port,
                                         native_environment=native_environment)
        systems.update(added)
        closables += to_close
    else:
        builder.ExportInput(arm.velocity_command, "robot.velocity_command")
    added, to_close, contact_port = _AddEnvironmentParts(
        resolved, builder=builder, plant=plant, X_WT0=X_WT0,
        native_environment=native_environment, add_monitor=add_loggers)
    systems.update(added)
    closables += to_close
    _ExportPorts(builder, plant=plant, arm=arm, systems=systems, force_port=force_port,
                 contact_port=contact_port, include_controller=include_controller)
    if add_loggers and include_controller:
        loggers = _AddLogging(resolved, builder=builder, arm=arm, systems=systems,
                              force_port=force_port, contact_port=contact_port)
    _AddVisualization(builder, meshcat)
    station = Station(diagram=None, plant=plant, scene_graph=scene_graph, robot_instance=robot,
                      resolved=resolved, X_WT0=X_WT0, systems=systems, loggers=loggers,
                      closables=closables, arm_info=arm_info)
    if prebuild_callback is not None:
        prebuild_callback(builder)
    diagram = builder.Build()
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
