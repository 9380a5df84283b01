"""The station builder: one place that turns a Scenario into a Drake Diagram.

In the manner of Drake's hardware_sim and ``MakeHardwareStation``: integrators
call ``MakeHybridStation(scenario, ...)`` and hook in through callbacks; the
returned Diagram exports named ports ``{model}.{port}``. The CLI uses it;
nothing else in the project builds the full diagram.

Build order: plant and scene graph, robot, environment (native), servo gains,
``parser_prefinalize_callback``, ``Finalize()``, velocity loop, F/T sensor,
reference, contact switch, controller, FMU environment, monitors, loggers,
visualizer, ``prebuild_callback``, ``Build()``.
"""

import copy
from dataclasses import dataclass, field

import numpy as np

from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (ConstantVectorSource, LogVectorOutput, Multiplexer,
                                        ZeroOrderHold)

from hybrid_systems import config as cfg
from hybrid_systems.arm import add_yumi_right_arm
from hybrid_systems.errors import ConfigError, DimensionError
from hybrid_systems.planar_arm import add_planar_arm
from hybrid_systems.scenario import (PlanarArm, Scenario, ScenarioError, num_joints,
                                     resolve_defaults, validate_scenario)

__all__ = ["Station", "MakeHybridStation", "tcp_pose_at", "exported_port_names",
           "set_consistent_arm_state"]


@dataclass
class Station:
    """What ``MakeHybridStation`` built: the diagram and handles into it."""

    diagram: object
    plant: object
    scene_graph: object
    robot_instance: object
    # The scenario as built: defaults and designed gains filled in (a copy;
    # the caller's scenario is not modified).
    scenario: Scenario
    # TCP pose at the initial posture.
    X_WT0: RigidTransform
    # Named subsystems ("velocity_loop", "controller", "contact_switch",
    # "reference", "sensor", "environment", "contact_monitor").
    systems: dict = field(default_factory=dict)
    # Loggers by name: (VectorLogSink, column names of its rows). The station
    # logs all its signal groups through one multiplexer into "signals".
    loggers: dict = field(default_factory=dict)
    # Result of the gain design, when the scenario asked for one.
    design: object = None
    # Objects that must be closed after the simulation (FMU environments).
    closables: list = field(default_factory=list)

    def close(self):
        for item in self.closables:
            item.close()
        self.closables.clear()


def _tcp_pose_from_plant(plant, instance, q0, tcp_frame_name):
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, instance, q0)
    return plant.CalcRelativeTransform(context, plant.world_frame(),
                                       plant.GetFrameByName(tcp_frame_name, instance))


def _add_robot(plant, scenario):
    if isinstance(scenario.robot, PlanarArm):
        return add_planar_arm(plant, link_lengths_m=scenario.robot.link_lengths_m,
                              link_masses_kg=scenario.robot.link_masses_kg)
    return add_yumi_right_arm(plant)


def tcp_pose_at(scenario, q0=None):
    """TCP pose of the scenario's robot at ``q0`` (default: its initial posture)."""
    plant = MultibodyPlant(0.0)
    instance = _add_robot(plant, scenario)
    plant.Finalize()
    q = np.asarray(q0 if q0 is not None else scenario.initial_joint_positions_rad, float)
    return _tcp_pose_from_plant(plant, instance, q, scenario.controller.tcp_frame)


def joint_inertia_at(scenario, q0):
    """Diagonal of the robot's mass matrix at q0 (reflected rotor inertia included)."""
    plant = MultibodyPlant(0.0)
    instance = _add_robot(plant, scenario)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, instance, q0)
    M = plant.CalcMassMatrix(context)
    starts = sorted(plant.get_joint(j).velocity_start() for j in plant.GetJointIndices(instance)
                    if plant.get_joint(j).num_velocities() == 1)
    return np.array([M[i, i] for i in starts])


def _set_default_positions(plant, instance, q0):
    joints = [plant.get_joint(j) for j in plant.GetJointIndices(instance)
              if plant.get_joint(j).num_positions() == 1]
    if len(joints) != len(q0):
        raise ConfigError(f"needs one value per joint ({len(joints)})",
                          field="initial_joint_positions_rad", value=list(q0))
    for joint, value in zip(joints, q0):
        joint.set_default_positions([float(value)])


def _stiffness_estimate(scenario):
    env = scenario.environment
    if isinstance(env, cfg.GuidedSpring):
        # Spring in series with the (much stiffer) contact.
        k, kc = env.stiffness_N_per_m, env.contact_stiffness_N_per_m
        return k * kc / (k + kc)
    if isinstance(env, cfg.Wall):
        return env.contact_stiffness_N_per_m
    if isinstance(env, cfg.FmuEnvironment):
        values = {p.name: p.value for p in env.parameters}
        k = values.get("spring_stiffness", values.get("stiffness", 1000.0))
        kc = values.get("contact_stiffness")
        return k * kc / (k + kc) if kc else k
    raise ConfigError("needs a stiffness estimate", field="gain_design.stiffness_estimate_N_per_m")


def apply_gain_design(scenario, plant=None, instance=None):
    """Designs D for the scenario's gain_design and writes it into the scenario.

    Returns the design result (or None when the scenario asks for none).
    """
    gd = scenario.gain_design
    if gd is None:
        return None
    from hybrid_systems.analysis.design import design_force_damping
    from hybrid_systems.analysis.kinematics import tcp_jacobian
    q0 = np.asarray(scenario.initial_joint_positions_rad, float)
    J = tcp_jacobian(q0)
    ctl = scenario.controller
    stiffness = (list(gd.stiffness_estimate_N_per_m) if gd.stiffness_estimate_N_per_m
                 else [_stiffness_estimate(scenario)] * len(scenario.contact_switch.directions))
    P_all = (dict(zip(cfg.DIRECTION_NAMES, list(ctl.velocity_feedback_angular)
                      + list(ctl.velocity_feedback_linear)))
             if isinstance(ctl, cfg.ModifiedHybridController) else {})
    P = [P_all.get(d, 0.0) for d in scenario.contact_switch.directions]
    result = design_force_damping(
        J=J, time_constants_s=scenario.velocity_loop.time_constants_s,
        stiffness_N_per_m=stiffness, damping_ratio=gd.damping_ratio,
        velocity_feedback=P, force_directions=scenario.contact_switch.directions,
        task_directions=ctl.task_directions,
        period_s=ctl.period_s if gd.domain == "discrete" else None)
    designed = result.to_dict()
    values = designed["D_N_s_per_m"]
    damping = list(ctl.damping_N_s_per_m)
    for direction, value in zip(scenario.contact_switch.directions, values):
        damping["xyz".index(direction)] = float(value)
    ctl.damping_N_s_per_m = damping
    return result


def _add_plate_contact_force(builder, plant, native_env):
    """The ground-truth contact force of a frictionless guided spring, in C++ only.

    Without friction the tool can only push the plate along the contact
    normal, and the guide takes every component but the one along its axis,
    so the plate joint's generalized contact force (a C++ output of the plant)
    IS the force the tool exerts on the plate along the guide axis. A
    MatrixGain turns it into ``F_contact_W`` (3, in W) with no Python call per
    logging sample (the Python ContactForceMonitor, which reads the contact
    results, serves walls and plates with friction).
    """
    from pydrake.systems.framework import DiagramBuilder as _Builder
    from pydrake.systems.primitives import MatrixGain
    joint = native_env.joint
    context = plant.CreateDefaultContext()
    R_WF = joint.frame_on_parent().CalcPoseInWorld(context).rotation().matrix()
    axis_W = R_WF @ np.asarray(joint.translation_axis(), float)
    inner = _Builder()
    gain = inner.AddNamedSystem("along_guide_axis", MatrixGain(axis_W.reshape(3, 1)))
    inner.ExportInput(gain.get_input_port(), "generalized_contact_force")
    inner.ExportOutput(gain.get_output_port(), "F_contact_W")
    monitor = builder.AddNamedSystem("contact_monitor", inner.Build())
    builder.Connect(plant.get_generalized_contact_forces_output_port(native_env.model_instance),
                    monitor.GetInputPort("generalized_contact_force"))
    return monitor


def exported_port_names(diagram):
    """Names of the station's exported input and output ports."""
    inputs = [diagram.get_input_port(i).get_name() for i in range(diagram.num_input_ports())]
    outputs = [diagram.get_output_port(i).get_name() for i in range(diagram.num_output_ports())]
    return inputs, outputs


def MakeHybridStation(scenario, *, scenario_dir=None, meshcat=None,
                      parser_prefinalize_callback=None, prebuild_callback=None,
                      add_loggers=True, include_controller=True):
    """Builds the station Diagram of a scenario.

    Parameters
    ----------
    scenario : Scenario
        Not modified; the built copy (with designed gains) is ``station.scenario``.
    scenario_dir : path, optional
        Folder relative FMU paths are taken from.
    meshcat : pydrake.geometry.Meshcat, optional
        Adds a MeshcatVisualizer when given.
    parser_prefinalize_callback : callable(plant, robot_instance), optional
        Called before ``plant.Finalize()``: add models, frames, geometry.
    prebuild_callback : callable(builder, station), optional
        Called before ``builder.Build()``: add and connect systems of your own.
    add_loggers : bool
        Add the VectorLogSinks the runner reads (``station.loggers``).
    include_controller : bool
        False: an open-loop station with no controller, sensor, switch or
        reference (no Python system unless the environment is an FMU); the
        velocity loop's input is exported as ``robot.velocity_command`` for an
        integrator's own controller (and for the benchmarks' floor).

    Exported ports: inputs none (the controller closes the loop); outputs
    ``{model}.{port}``: ``robot.state``, ``sensor.F_TCP_W_measured``,
    ``controller.velocity_command``, ``contact_switch.mode``,
    ``contact_switch.selection``, ``reference.X_WT_desired``,
    ``environment.F_contact_W`` (when the environment provides it),
    ``plant.contact_results``.
    """
    from hybrid_systems.control.systems import (CartesianApproachReference, ContactSwitch,
                                                HybridForceMotionController)
    from hybrid_systems.velocity_loop import AddVelocityControlledArm, ConfigureArmServos

    scenario = copy.deepcopy(scenario)
    resolve_defaults(scenario)
    # A scenario built in code has not been through load_scenario's checks.
    problems = validate_scenario(scenario, scenario_dir=scenario_dir)
    if problems:
        raise ScenarioError(filename=None, problems=problems)
    n = num_joints(scenario)
    q0 = np.asarray(scenario.initial_joint_positions_rad, float)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(scenario.plant, builder)
    plant.set_name("plant")
    robot = _add_robot(plant, scenario)
    _set_default_positions(plant, robot, q0)
    X_WT0 = tcp_pose_at(scenario, q0)
    is_yumi = not isinstance(scenario.robot, PlanarArm)

    systems = {}
    env = scenario.environment
    native_env = None
    if isinstance(env, cfg.GuidedSpring):
        from hybrid_systems.environments.native import AddGuidedSpring
        native_env = AddGuidedSpring(plant=plant, scene_graph=scene_graph, config=env,
                                     X_WT0=X_WT0)
    elif isinstance(env, cfg.Wall):
        from hybrid_systems.environments.native import AddWall
        native_env = AddWall(plant=plant, scene_graph=scene_graph, config=env, X_WT0=X_WT0)

    ConfigureArmServos(plant=plant, model_instance=robot, config=scenario.velocity_loop, q0=q0,
                       joint_inertia=joint_inertia_at(scenario, q0))
    if parser_prefinalize_callback is not None:
        parser_prefinalize_callback(plant, robot)
    plant.Finalize()

    design = apply_gain_design(scenario) if scenario.gain_design is not None else None

    arm = AddVelocityControlledArm(builder=builder, plant=plant, model_instance=robot,
                                   config=scenario.velocity_loop, q0=q0)
    systems["velocity_loop"] = arm.system

    force_port = None
    if include_controller:
        if is_yumi:
            from hybrid_systems.sensing import AddWristForceTorqueSensor
            sensor = AddWristForceTorqueSensor(builder=builder, plant=plant, config=scenario.sensor,
                                               model_instance=robot)
            force_port = sensor.GetOutputPort("F_TCP_W_measured")
        else:
            sensor = builder.AddNamedSystem("sensor", ConstantVectorSource(np.zeros(6)))
            force_port = sensor.get_output_port()
        systems["sensor"] = sensor

        reference = builder.AddNamedSystem(
            "reference", CartesianApproachReference(scenario.reference, X_WT0))
        switch_period = scenario.contact_switch.period_s or scenario.controller.period_s
        switch = builder.AddNamedSystem(
            "contact_switch", ContactSwitch(scenario.contact_switch, period_s=switch_period))
        q_rest = None
        if isinstance(scenario.controller.null_space, cfg.PostureNullSpace):
            q_rest = scenario.controller.null_space.q_rest_rad or list(q0)
        controller = builder.AddNamedSystem("controller", HybridForceMotionController(
            plant, scenario.controller, model_instance=robot,
            time_constants_s=scenario.velocity_loop.time_constants_s, q_rest=q_rest))
        systems.update(reference=reference, contact_switch=switch, controller=controller)

        builder.Connect(arm.state, controller.GetInputPort("estimated_state"))
        builder.Connect(reference.GetOutputPort("X_WT_desired"),
                        controller.GetInputPort("X_WT_desired"))
        builder.Connect(reference.GetOutputPort("V_WT_desired"),
                        controller.GetInputPort("V_WT_desired"))
        builder.Connect(force_port, controller.GetInputPort("F_TCP_W_measured"))
        builder.Connect(force_port, switch.GetInputPort("F_TCP_W_measured"))
        builder.Connect(switch.GetOutputPort("selection"), controller.GetInputPort("selection"))
        builder.Connect(switch.GetOutputPort("F_TCP_W_desired"),
                        controller.GetInputPort("F_TCP_W_desired"))
        builder.Connect(controller.GetOutputPort("velocity_command"), arm.velocity_command)
    else:
        builder.ExportInput(arm.velocity_command, "robot.velocity_command")

    closables = []
    contact_port = None
    if native_env is not None and add_loggers:
        if isinstance(env, cfg.GuidedSpring) and env.friction_coefficient == 0.0:
            monitor = _add_plate_contact_force(builder, plant, native_env)
        else:
            monitor = native_env.AddContactForceMonitor(builder=builder, plant=plant)
        systems["contact_monitor"] = monitor
        contact_port = monitor.GetOutputPort("F_contact_W")
    if native_env is not None:
        systems["environment"] = native_env
    elif isinstance(env, cfg.FmuEnvironment):
        from hybrid_systems.environments.fmu import AddFmuEnvironment
        fmu_env = AddFmuEnvironment(builder=builder, plant=plant, config=env, X_WT0=X_WT0,
                                    scenario_dir=scenario_dir)
        systems["environment"] = fmu_env
        closables.append(fmu_env)
        contact_port = fmu_env.GetOutputPort("F_contact_W")

    builder.ExportOutput(arm.state, "robot.state")
    if include_controller:
        builder.ExportOutput(force_port, "sensor.F_TCP_W_measured")
        builder.ExportOutput(controller.GetOutputPort("velocity_command"),
                             "controller.velocity_command")
        builder.ExportOutput(switch.GetOutputPort("mode"), "contact_switch.mode")
        builder.ExportOutput(switch.GetOutputPort("selection"), "contact_switch.selection")
        builder.ExportOutput(reference.GetOutputPort("X_WT_desired"), "reference.X_WT_desired")
    if contact_port is not None:
        builder.ExportOutput(contact_port, "environment.F_contact_W")
    builder.ExportOutput(plant.get_contact_results_output_port(), "plant.contact_results")

    loggers = {}
    if add_loggers and include_controller:
        period = _log_period(scenario)

        groups = []

        def log(name, port, columns):
            groups.append((name, port, columns))

        log("state", arm.state, [f"q_{i}" for i in range(n)] + [f"qdot_{i}" for i in range(n)])
        log("command", controller.GetOutputPort("velocity_command"),
            [f"qdot_cmd_{i}" for i in range(n)])
        # The reference and the desired force are functions of time and of
        # the logged mode: the runner computes them after the run instead of
        # calling two Python systems at every logging sample.
        logged_force = force_port
        if scenario.logging.measured_force == "controller_samples":
            # What the controller sampled, held by a C++ zero-order hold at its
            # sample times (the same context, so the same cached reading): the
            # Python sensor is not called again per logging sample.
            hold = builder.AddNamedSystem("measured_force_hold", ZeroOrderHold(
                scenario.controller.period_s, 6))
            builder.Connect(force_port, hold.get_input_port())
            logged_force = hold.get_output_port()
        log("force", logged_force, ["torque_x_N_m", "torque_y_N_m", "torque_z_N_m",
                                    "force_x_N", "force_y_N", "force_z_N"])
        # The held selection comes from a state output port (no Python call);
        # "mode" is its first switched direction.
        log("selection", switch.GetOutputPort("latched_selection"),
            [f"selection_{d}" for d in cfg.DIRECTION_NAMES])
        if contact_port is not None:
            log("contact", contact_port,
                ["contact_force_x_N", "contact_force_y_N", "contact_force_z_N"])
        # One C++ multiplexer into one sink: one publish event per logging
        # sample instead of one per signal group (five sinks cost about 2 %
        # of the C++ floor's speed, one costs nothing measurable;
        # docs/benchmarks.md).
        mux = builder.AddNamedSystem("signals_mux", Multiplexer(
            [len(columns) for _, _, columns in groups]))
        for index, (_, port, _) in enumerate(groups):
            builder.Connect(port, mux.get_input_port(index))
        sink = LogVectorOutput(mux.get_output_port(), builder, period)
        sink.set_name("log_signals")
        loggers["signals"] = (sink, [c for _, _, columns in groups for c in columns])

    if meshcat is not None:
        from pydrake.visualization import AddDefaultVisualization
        AddDefaultVisualization(builder=builder, meshcat=meshcat)

    station = Station(diagram=None, plant=plant, scene_graph=scene_graph, robot_instance=robot,
                      scenario=scenario, X_WT0=X_WT0, systems=systems, loggers=loggers,
                      design=design, closables=closables)
    if prebuild_callback is not None:
        prebuild_callback(builder, station)
    diagram = builder.Build()
    diagram.set_name("hybrid_station")
    station.diagram = diagram
    return station


def _log_period(scenario):
    h = scenario.plant.time_step
    if h <= 0:
        return scenario.logging.period_s
    return max(1, round(scenario.logging.period_s / h)) * h


def _lag_permutation(plant, instance):
    """P with (vector in actuator order) = P (vector in the instance's joint order)."""
    from pydrake.multibody.tree import JointActuatorIndex

    starts = sorted(plant.get_joint(j).velocity_start() for j in plant.GetJointIndices(instance)
                    if plant.get_joint(j).num_velocities() > 0)
    local = {start: i for i, start in enumerate(starts)}
    actuators = [plant.get_joint_actuator(JointActuatorIndex(i))
                 for i in range(plant.num_actuators())]
    actuators = [a for a in actuators if a.model_instance() == instance]
    P = np.zeros((len(actuators), len(starts)))
    for row, actuator in enumerate(actuators):
        P[row, local[actuator.joint().velocity_start()]] = 1.0
    return P


def _lag_system(station):
    loop = station.systems.get("velocity_loop")
    if loop is None or not loop.HasSubsystemNamed("reference"):
        raise ConfigError("the station has no velocity loop with a 'reference' lag",
                          field="velocity_loop", value=None)
    return loop.GetSubsystemByName("reference")


def set_consistent_arm_state(station, root_context, q, v):
    """Puts the arm at (q, v) in the plant AND in the ideal velocity loop's lag.

    The lag's state is [q - q0; q'] in actuator order (``AddVelocityControlledArm``),
    q0 the scenario's initial posture. Only the ideal loop has that state; a PI
    loop's integrator state is set to q - q0 (its velocity state is the plant's).
    """
    plant, instance = station.plant, station.robot_instance
    n = plant.num_positions(instance)
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    if q.shape != (n,) or v.shape != (n,):
        raise DimensionError(f"q and v must have shape ({n},); got {q.shape} and {v.shape}")
    plant_context = plant.GetMyMutableContextFromRoot(root_context)
    plant.SetPositions(plant_context, instance, q)
    plant.SetVelocities(plant_context, instance, v)
    lag = _lag_system(station)
    P = _lag_permutation(plant, instance)
    q0 = np.asarray(station.scenario.initial_joint_positions_rad, dtype=float)
    lag_context = lag.GetMyMutableContextFromRoot(root_context)
    size = lag_context.get_discrete_state(0).size()
    if size == 2 * n:
        lag_context.SetDiscreteState(0, np.concatenate([P @ (q - q0), P @ v]))
    elif size == n:
        lag_context.SetDiscreteState(0, P @ (q - q0))
    else:
        raise DimensionError(f"unexpected velocity-loop state size {size} for {n} joints")
