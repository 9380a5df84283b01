"""Shared test rigs, imported by the test modules as ``from rigs import ...``.

tests/conftest.py puts this folder on the path (pytest's rootdir-relative import of a
conftest without a package); the fixtures over these rigs are in conftest.py.

- ``run_yumi``: the YuMi arm, the ideal velocity loop, the wrist sensor and a controller
  (its Add step passed in; ``run_yumi_hybrid`` and ``run_yumi_compliant`` pass the hybrid
  and the compliant one), optionally against a frictionless plate spring (``PlateSpring``)
  under the TCP; it runs the closed loop and returns the logs.
- ``contact_experiment``: a compliant controller in the paper's approach-and-contact
  experiment in that rig.
- ``finalized_yumi_plant``: the bare YuMi arm in a finalized MultibodyPlant.
- ``build_tool_rig``: a tool body on a prescribed prismatic joint with the arm's gripper
  and TCP names, for the environments (native and FMU).
- ``edited_fmu_copy``: a copy of an FMU archive with its model description edited or its
  binaries dropped;
- ``simulate_force_row_1d``: the 1-D design model of a z force row at the plant step;
- ``yumi_tcp_pose``, ``build_peg_in_hole_rig``: YuMi with the peg-in-hole environment (and
  optionally a compliant controller); ``run_assembly``: that rig with a controller and the
  assembly task sequencer, run, as the assembly metrics' signals frame.
"""

import math
import zipfile

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.geometry import AddContactMaterial, ProximityProperties, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import (AddMultibodyPlant, ExternallyAppliedSpatialForce,
                                     MultibodyPlant)
from pydrake.multibody.tree import (FixedOffsetFrame, PdControllerGains, PrismaticJoint,
                                    SpatialInertia)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from hybrid_systems.arm import GRIPPER_BODY_NAME, TCP_FRAME_NAME, YUMI_HOME_Q, add_yumi_right_arm
from hybrid_systems.assembly_metrics import signals_frame
from hybrid_systems.config import (CartesianApproach, ClassicalHybridController,
                                   ContactSwitchConfig, FtSensorConfig, IdealVelocityLoop,
                                   ModifiedHybridController, default_plant_config)
from hybrid_systems.control import assembly_task as at
from hybrid_systems.control.compliance_systems import (AddCompliantController,
                                                       MakeCompliantController)
from hybrid_systems.control.systems import (AddHybridController, ConnectHybridController,
                                            HybridForceMotionController)
from hybrid_systems.environments.peg_in_hole import PEG_TIP_FRAME_NAME, AddPegInHole
from hybrid_systems.metrics import count_contact_onsets
from hybrid_systems.sensing import AddWristForceTorqueSensor
from hybrid_systems.velocity_loop import AddVelocityControlledArm, ConfigureArmServos


# --------------------------------------------------------------------------
# The YuMi arm


def finalized_yumi_plant(time_step_s):
    """The YuMi right arm alone in a finalized MultibodyPlant: (plant, model instance)."""
    plant = MultibodyPlant(time_step_s)
    instance = add_yumi_right_arm(plant)
    plant.Finalize()
    return plant, instance


class PlateSpring(LeafSystem):
    """A frictionless plate at height z_surface under the TCP: F_z = k max(z_s - z_T, 0) on the tool."""

    def __init__(self, plant, stiffness_N_per_m, z_surface):
        LeafSystem.__init__(self)
        self._k, self._z = stiffness_N_per_m, z_surface
        self._gripper = plant.GetBodyByName(GRIPPER_BODY_NAME)
        self._p_GT = plant.GetFrameByName(TCP_FRAME_NAME).GetFixedPoseInBodyFrame().translation()
        self.DeclareAbstractInputPort("body_poses", plant.get_body_poses_output_port().Allocate())
        self.DeclareAbstractOutputPort(
            "spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc)

    def _calc(self, context, output):
        X_WG = self.get_input_port(0).Eval(context)[int(self._gripper.index())]
        z = X_WG.multiply(self._p_GT)[2]
        force = ExternallyAppliedSpatialForce()
        force.body_index = self._gripper.index()
        force.p_BoBq_B = self._p_GT
        force.F_Bq_W = SpatialForce(np.zeros(3), [0.0, 0.0, self._k * max(self._z - z, 0.0)])
        output.set_value([force])


def run_yumi(controller_config, *, add_controller, duration_s, reference=None, selection=None,
             desired_wrench=None, switch_config=None, spring_gap_m=None,
             stiffness_N_per_m=1000.0, log_period_s=0.01, q0=YUMI_HOME_Q):
    """Builds and runs YuMi + ideal velocity loop + sensor + controller (+ plate spring).

    ``add_controller`` is the controller's Add step (AddHybridController or
    AddCompliantController: they take the same arguments). Returns the logs: t, q, the TCP
    positions p, the measured wrench f, the start TCP position p0, and the systems, root
    context and plant.
    """
    loop = IdealVelocityLoop()
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(default_plant_config(), builder)
    instance = add_yumi_right_arm(plant)
    ConfigureArmServos(plant=plant, model_instance=instance, config=loop, q0=q0)
    plant.Finalize()
    plant.SetDefaultPositions(instance, q0)
    arm = AddVelocityControlledArm(builder=builder, plant=plant, model_instance=instance,
                                   config=loop)
    sensor = AddWristForceTorqueSensor(builder=builder, plant=plant, config=FtSensorConfig())
    systems = add_controller(
        builder=builder, plant=plant, model_instance=instance, controller_config=controller_config,
        switch_config=switch_config, reference_config=reference,
        time_constants_s=loop.time_constants_s, q0=q0, fixed_selection=selection,
        fixed_desired_wrench_W=desired_wrench)
    ConnectHybridController(builder=builder, systems=systems, estimated_state=arm.state,
                            F_TCP_W_measured=sensor.GetOutputPort("F_TCP_W_measured"),
                            velocity_command=arm.velocity_command)
    if spring_gap_m is not None:
        z_surface = systems.X_WT0.translation()[2] - spring_gap_m
        spring = builder.AddSystem(PlateSpring(plant, stiffness_N_per_m, z_surface))
        builder.Connect(plant.get_body_poses_output_port(), spring.get_input_port(0))
        builder.Connect(spring.get_output_port(0), plant.get_applied_spatial_force_input_port())
    state_log = LogVectorOutput(arm.state, builder, publish_period=log_period_s)
    force_log = LogVectorOutput(sensor.GetOutputPort("F_TCP_W_measured"), builder,
                                publish_period=log_period_s)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(duration_s)
    root = simulator.get_context()
    states = state_log.FindLog(root)
    tcp = plant.GetFrameByName(TCP_FRAME_NAME)
    ctx = plant.CreateDefaultContext()
    positions = []
    for q in states.data()[:7].T:
        plant.SetPositions(ctx, instance, q)
        positions.append(tcp.CalcPoseInWorld(ctx).translation())
    return dict(t=states.sample_times(), q=states.data()[:7].T, p=np.array(positions),
                f=force_log.FindLog(root).data().T, p0=systems.X_WT0.translation(),
                systems=systems, root=root, plant=plant)


def run_yumi_hybrid(controller_config, **run):
    """``run_yumi`` with the hybrid controllers (modified, classical)."""
    return run_yumi(controller_config, add_controller=AddHybridController, **run)


def run_yumi_compliant(controller_config, **run):
    """``run_yumi`` with the compliant controllers (admittance, impedance)."""
    return run_yumi(controller_config, add_controller=AddCompliantController, **run)


def contact_experiment(controller_config):
    """A compliant controller in the paper's experiment in this rig: approach at 30 mm/s onto K_e = 1000 N/m 5 mm
    below, switch z to force control at |f_z| > 0.3 N with f_d = 0, back to position
    control after 0.2 s below 0.1 N; Ts = 0.04 s. Returns the run and summary figures."""
    reference = CartesianApproach(speed_m_per_s=0.03, distance_m=0.008)
    switch = ContactSwitchConfig(threshold_N=0.3, release_threshold_N=0.1,
                                 return_to_position_after_s=0.2)
    run = run_yumi_compliant(controller_config, duration_s=3.0, reference=reference,
                             switch_config=switch, spring_gap_m=0.005, log_period_s=0.004)
    f = np.abs(run["f"][:, 5])
    k = int(np.argmax(f))
    after = f[k:]
    rebound = max(after[i] - after[:i + 1].min() for i in range(after.size))
    return run, dict(peak=float(f.max()), onsets=count_contact_onsets(f, 0.3, run["t"], 0.05),
                     rebound_fraction=float(rebound / f.max()),
                     xy=float(np.linalg.norm(run["p"][:, :2] - run["p0"][:2], axis=1).max()))


# --------------------------------------------------------------------------
# The tool rig of the environment tests

TIP_RADIUS_M = 0.005
TOOL_MASS_KG = 1.0
SERVO_STIFFNESS_N_PER_M = 1.0e6


def build_tool_rig(times_s, tcp_positions_m, *, add_environment=None, axis=(0.0, 0.0, 1.0),
                   approximation=None, start_W=(0.0, 0.0, 0.0)):
    """A tool on a prismatic joint along ``axis`` whose TCP follows a
    piecewise-linear coordinate ``tcp_positions_m`` (along ``axis``, from
    ``start_W``) at ``times_s``.

    The tool tip sphere's centre is the body origin; the TCP is ``r`` below
    it along -axis (the tool points along -axis). ``add_environment(plant,
    scene_graph)`` is called before Finalize. Returns a dict with builder,
    plant, scene_graph, environment, joint.
    """
    builder = DiagramBuilder()
    config = default_plant_config()
    if approximation is not None:
        config.discrete_contact_approximation = approximation
    plant, scene_graph = AddMultibodyPlant(config, builder)
    instance = plant.AddModelInstance("tool_rig")
    body = plant.AddRigidBody("gripper_r", instance,
                              SpatialInertia.SolidSphereWithMass(TOOL_MASS_KG, TIP_RADIUS_M))
    axis = np.asarray(axis, float)
    start = plant.AddFrame(FixedOffsetFrame("rig_start", plant.world_frame(),
                                            RigidTransform(np.asarray(start_W, float))))
    joint = plant.AddJoint(PrismaticJoint("tool_slide", start, body.body_frame(), axis))
    joint.set_default_translation(tcp_positions_m[0] + TIP_RADIUS_M)
    actuator = plant.AddJointActuator("tool_slide_motor", joint)
    actuator.set_controller_gains(PdControllerGains(
        p=SERVO_STIFFNESS_N_PER_M, d=2.0 * np.sqrt(SERVO_STIFFNESS_N_PER_M * TOOL_MASS_KG)))
    props = ProximityProperties()
    AddContactMaterial(point_stiffness=1.0e9, properties=props)
    plant.RegisterCollisionGeometry(body, RigidTransform(), Sphere(TIP_RADIUS_M), "tool_tip",
                                    props)
    plant.AddFrame(FixedOffsetFrame("tcp", body.body_frame(),
                                    RigidTransform(-TIP_RADIUS_M * axis)))
    environment = add_environment(plant, scene_graph) if add_environment else None
    plant.Finalize()
    joint_path = PiecewisePolynomial.FirstOrderHold(
        list(times_s), (np.asarray(tcp_positions_m, float) + TIP_RADIUS_M).reshape(1, -1))
    source = builder.AddSystem(TrajectorySource(joint_path, output_derivative_order=1))
    builder.Connect(source.get_output_port(), plant.get_desired_state_input_port(instance))
    weight_along_axis = -TOOL_MASS_KG * float(plant.gravity_field().gravity_vector() @ axis)
    feedforward = builder.AddSystem(ConstantVectorSource([weight_along_axis]))
    builder.Connect(feedforward.get_output_port(), plant.get_actuation_input_port(instance))
    return dict(builder=builder, plant=plant, scene_graph=scene_graph, environment=environment,
                joint=joint)


# --------------------------------------------------------------------------
# FMU archives


def edited_fmu_copy(target, source, edit_description=None, drop_binaries=False):
    """Copies the FMU archive ``source`` to ``target``: ``edit_description(xml_text)``
    rewrites modelDescription.xml, ``drop_binaries`` leaves out binaries/. Returns target."""
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w") as dst:
        for item in src.infolist():
            if drop_binaries and item.filename.startswith("binaries/"):
                continue
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml" and edit_description is not None:
                data = edit_description(data.decode()).encode()
            dst.writestr(item, data)
    return target


# --------------------------------------------------------------------------
# The 1-D design model of a force row


def simulate_force_row_1d(*, law, duration_s, gap_m=0.002, f_d=-5.0, K_e=1000.0, T=0.03, Ts=0.04,
                          h=0.001, log_every=10):
    """The 1-D design model of a z force row, simulated at the plant step: the lag integrated
    exactly per step h, the controller ``law(f_e, z_velocity) -> z velocity command`` every
    Ts with the command held; a frictionless plate ``gap_m`` below. Returns f_ext,z at
    every ``log_every`` steps (tool on environment, W)."""
    e = math.exp(-h / T)
    y, v, u = -gap_m, 0.0, 0.0          # penetration (down +) and its rate
    out = []
    every = int(round(Ts / h))
    for k in range(int(round(duration_s / h)) + 1):
        f_ext = -K_e * max(y, 0.0)
        if k % every == 0:
            u = -law(f_d - f_ext, -v)
        if k % log_every == 0:
            out.append(f_ext)
        y, v = y + T * (1 - e) * v + (h - T * (1 - e)) * u, e * v + (1 - e) * u
    return np.array(out)


# --------------------------------------------------------------------------
# Peg-in-hole and the assembly task on the YuMi arm


def yumi_tcp_pose(q):
    """X_WT of the YuMi arm at q (Drake's forward kinematics)."""
    plant, instance = finalized_yumi_plant(0.001)
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, instance, q)
    return plant.GetFrameByName(TCP_FRAME_NAME).CalcPoseInWorld(ctx)


def build_peg_in_hole_rig(config, *, controller_config=None, reference=None, selection=None,
          desired_wrench=None, q0=YUMI_HOME_Q, plant_config=None):
    """YuMi + peg-in-hole (+ velocity loop, sensor and a compliant controller): a dict of
    builder, plant, scene_graph, env, instance, X_WT0 (and arm, sensor, systems)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(plant_config or default_plant_config(), builder)
    instance = add_yumi_right_arm(plant)
    loop = IdealVelocityLoop()
    ConfigureArmServos(plant=plant, model_instance=instance, config=loop, q0=q0)
    X_WT0 = yumi_tcp_pose(q0)
    env = AddPegInHole(plant=plant, scene_graph=scene_graph, config=config, X_WT0=X_WT0)
    plant.Finalize()
    plant.SetDefaultPositions(instance, q0)
    out = dict(builder=builder, plant=plant, scene_graph=scene_graph, env=env, instance=instance,
               X_WT0=X_WT0)
    if controller_config is None:
        return out
    arm = AddVelocityControlledArm(builder=builder, plant=plant, model_instance=instance,
                                   config=loop)
    sensor = AddWristForceTorqueSensor(builder=builder, plant=plant, config=FtSensorConfig())
    systems = AddCompliantController(
        builder=builder, plant=plant, model_instance=instance, controller_config=controller_config,
        switch_config=None, reference_config=reference, time_constants_s=loop.time_constants_s,
        q0=q0, fixed_selection=selection, fixed_desired_wrench_W=desired_wrench)
    ConnectHybridController(builder=builder, systems=systems, estimated_state=arm.state,
                            F_TCP_W_measured=sensor.GetOutputPort("F_TCP_W_measured"),
                            velocity_command=arm.velocity_command)
    out.update(arm=arm, sensor=sensor, systems=systems)
    return out


def run_assembly(env_config, controller_config, task_config, *, duration_s, log_period_s=0.004):
    """YuMi + peg-in-hole + sensor + velocity loop + controller + task sequencer.
    Returns the signals frame of hybrid_systems.assembly_metrics and the run's systems."""
    rig = build_peg_in_hole_rig(env_config)
    builder, plant, env = rig["builder"], rig["plant"], rig["env"]
    loop = IdealVelocityLoop()
    arm = AddVelocityControlledArm(builder=builder, plant=plant, model_instance=rig["instance"],
                                   config=loop)
    sensor = AddWristForceTorqueSensor(builder=builder, plant=plant, config=FtSensorConfig())
    if isinstance(controller_config, (ModifiedHybridController, ClassicalHybridController)):
        make = HybridForceMotionController
    else:
        make = MakeCompliantController
    controller = builder.AddSystem(make(
        plant, controller_config, model_instance=rig["instance"],
        time_constants_s=loop.time_constants_s, q_rest=YUMI_HOME_Q))
    task = builder.AddSystem(at.AssemblyTaskSequencer(
        plant, task_config, entrance_W=env.X_WN.translation(), q0=YUMI_HOME_Q,
        model_instance=rig["instance"], tip_frame=PEG_TIP_FRAME_NAME))
    F = sensor.GetOutputPort("F_TCP_W_measured")
    builder.Connect(arm.state, controller.GetInputPort("estimated_state"))
    builder.Connect(arm.state, task.GetInputPort("estimated_state"))
    builder.Connect(F, controller.GetInputPort("F_TCP_W_measured"))
    builder.Connect(F, task.GetInputPort("F_TCP_W_measured"))
    for name in ("X_WT_desired", "V_WT_desired", "selection", "F_TCP_W_desired"):
        builder.Connect(task.GetOutputPort(name), controller.GetInputPort(name))
    builder.Connect(controller.GetOutputPort("velocity_command"), arm.velocity_command)
    monitor = env.AddContactForceMonitor(builder=builder, plant=plant)
    logs = dict(
        state=LogVectorOutput(arm.state, builder, log_period_s),
        force=LogVectorOutput(F, builder, log_period_s),
        contact=LogVectorOutput(monitor.GetOutputPort("F_contact_W"), builder, log_period_s),
        task=LogVectorOutput(task.GetOutputPort("task_state"), builder, log_period_s))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(duration_s)
    root = simulator.get_context()
    data = {k: v.FindLog(root) for k, v in logs.items()}
    depth = []
    ctx = plant.CreateDefaultContext()
    tip = plant.GetFrameByName(PEG_TIP_FRAME_NAME)
    lateral = []
    tip_in_hole = []
    for q in data["state"].data()[:7].T:
        plant.SetPositions(ctx, rig["instance"], q)
        p = tip.CalcPoseInWorld(ctx).translation()
        depth.append(env.X_WN.translation()[2] - p[2])
        lateral.append(p[:2] - env.X_WN.translation()[:2])
        tip_in_hole.append(env.X_WH.inverse().multiply(p))
    frame = signals_frame(t=data["state"].sample_times(), depth_m=np.array(depth),
                          wrench_W=data["force"].data().T,
                          contact_force_W=data["contact"].data().T,
                          task_state=data["task"].data()[0], tip_in_hole_m=np.array(tip_in_hole))
    return frame, dict(task=task, root=root, env=env, lateral=np.array(lateral))
