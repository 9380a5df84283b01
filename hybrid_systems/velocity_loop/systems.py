"""Drake wiring of the velocity-controlled arm of eq. (6).

``ConfigureArmServos`` (before ``plant.Finalize()``) sets the implicit joint
PD gains, ``AddVelocityControlledArm`` (after it) adds the "velocity_loop"
Diagram of Drake C++ systems, ``make_arm_rig`` builds the arm alone for
tests and studies. The shared facts about the arm's joints live here once:
``joint_inertia_diagonal``, ``actuator_permutation`` and
``set_consistent_arm_state`` (the station and the analysis import them).

Integration order::

    instance = add_yumi_right_arm(plant)
    ConfigureArmServos(plant=plant, model_instance=instance, config=cfg, q0=q0)
    plant.Finalize()
    plant.SetDefaultPositions(instance, q0)
    arm = AddVelocityControlledArm(builder=builder, plant=plant,
                                   model_instance=instance, config=cfg)
    builder.ExportInput(arm.velocity_command, "velocity_command")

The other order raises :class:`~hybrid_systems.errors.BuildOrderError`.
"""

from dataclasses import dataclass
import math

import numpy as np

from hybrid_systems.arm import YUMI_HOME_Q, YUMI_JOINT_NAMES, add_yumi_right_arm
from hybrid_systems.config import default_plant_config
from hybrid_systems.errors import BuildOrderError, ConfigError, DimensionError
from hybrid_systems.part_registry import kind_in_slot
from hybrid_systems.velocity_loop.design import (
    _as_vector,
    validate_velocity_loop_config,
)
from pydrake.multibody.plant import MultibodyPlant, AddMultibodyPlant
from hybrid_systems.serial_arm import add_serial_arm
from pydrake.multibody.tree import PdControllerGains
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    Adder, ConstantVectorSource, LinearSystem, MatrixGain, LogVectorOutput,
)

__all__ = [
    "ServoDesign",
    "VelocityControlledArm",
    "joint_inertia_diagonal",
    "actuator_permutation",
    "set_consistent_arm_state",
    "arm_joint_inertia",
    "set_servo_gains",
    "velocity_loop_diagram",
    "ConfigureArmServos",
    "AddVelocityControlledArm",
    "ArmRig",
    "make_arm_rig",
]


@dataclass
class ServoDesign:
    """What ConfigureArmServos set on the arm's actuators (actuator order = chain order)."""

    kind: str
    q0: np.ndarray
    joint_inertia_kg_m2: np.ndarray
    time_constants_s: np.ndarray
    # PD stiffness (PI kind: integral gain Ki), N m/rad.
    kp: np.ndarray
    # PD damping (PI kind: proportional velocity gain Kv), N m s/rad.
    kd: np.ndarray
    effort_limits_N_m: np.ndarray
    # PI kind: pole time constants T' = kappa(r) T_VR, s; None for the ideal kind.
    pi_pole_time_constants_s: np.ndarray = None


@dataclass
class VelocityControlledArm:
    """Handles of the velocity-controlled arm inside the integrator's builder."""

    # The "velocity_loop" Diagram.
    system: object
    # Its input port: q'_r, n rad/s, in the arm's velocity (chain) order.
    velocity_command: object
    # The plant's state output of the arm, [q; q'] (2n).
    state: object
    # The posture the reference states are offset from, rad.
    q0: np.ndarray
    kind: str


def _arm_actuators(plant, model_instance):
    """The instance's joint actuators in increasing JointActuatorIndex (also pre-finalize).

    The plant-wide ``GetJointActuatorIndices()`` skips removed actuators (the
    per-instance overload lists nothing before Finalize), so a plant whose
    actuators were removed and added again in another order works as well.
    """
    actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices()]
    return [a for a in actuators if a.model_instance() == model_instance]


def _one_dof_velocity_starts(plant, model_instance):
    """Plant-wide velocity indices of the instance's 1-dof joints, in joint order."""
    return sorted(plant.get_joint(j).velocity_start() for j in plant.GetJointIndices(model_instance)
                  if plant.get_joint(j).num_velocities() == 1)


def joint_inertia_diagonal(plant, context, model_instance):
    """Diagonal of the mass matrix for the instance's 1-dof joints, kg m^2 (or kg).

    ``plant`` finalized, ``context`` its context at the posture wanted. In
    joint (velocity) order of the instance; Drake's ``CalcMassMatrix``
    includes the reflected rotor inertia N^2 I_rotor of each actuator, so
    these are the inertias the joint servos see.

    Returns
    -------
    numpy.ndarray, shape (number of 1-dof joints of the instance,)
    """
    if not plant.is_finalized():
        raise BuildOrderError("joint_inertia_diagonal needs a finalized plant: call "
                              "plant.Finalize() first", required_first="plant.Finalize()")
    mass_matrix = plant.CalcMassMatrix(context)
    return np.array([mass_matrix[s, s] for s in _one_dof_velocity_starts(plant, model_instance)])


def actuator_permutation(plant, model_instance):
    """P with vector_in_actuator_order = P @ vector_in_joint_order (n_a x n_v).

    Rows: the instance's actuators in increasing JointActuatorIndex (the
    order of ``plant.get_desired_state_input_port(model_instance)``);
    columns: the instance's velocities in joint order (the order of
    ``plant.GetVelocities(context, model_instance)``). ``plant`` finalized.
    """
    if not plant.is_finalized():
        raise BuildOrderError("actuator_permutation needs a finalized plant: call "
                              "plant.Finalize() first", required_first="plant.Finalize()")
    n_v = plant.num_velocities(model_instance)
    # velocity_start() is plant-wide; the instance's velocities are contiguous
    # in joint order, so rank the plant-wide indices within the instance.
    plant_wide = plant.GetVelocitiesFromArray(
        model_instance, np.arange(plant.num_velocities(), dtype=float)).astype(int).tolist()
    local = {start: i for i, start in enumerate(plant_wide)}
    actuators = _arm_actuators(plant, model_instance)
    P = np.zeros((len(actuators), n_v))
    for row, actuator in enumerate(actuators):
        P[row, local[actuator.joint().velocity_start()]] = 1.0
    return P


def set_consistent_arm_state(*, plant: "MultibodyPlant", model_instance: "ModelInstanceIndex",
                             velocity_loop: "Diagram", root_context: "Context", q: "ArrayLike",
                             v: "ArrayLike", q0: "Optional[ArrayLike]") -> "None":
    """Puts the arm at (q, v) in the plant AND in the velocity loop's reference state.

    ``velocity_loop`` is the Diagram of :func:`AddVelocityControlledArm`
    (``VelocityControlledArm.system``); ``q0`` the posture its reference
    states are offset from (``VelocityControlledArm.q0``, the scenario's
    initial posture in the station). With P = :func:`actuator_permutation`:

    - ideal loop: the lag's state is set to [P (q - q0); P v], so the lag and
      the plant start together and T q'' + q' = q'_r holds from t = 0;
    - PI loop: its integrator is set to P (q - q0) (its velocity state is the
      plant's own).

    ``root_context``: the root context of the Diagram that holds both.
    """
    n = plant.num_positions(model_instance)
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    q0 = np.asarray(q0, dtype=float)
    if q.shape != (n,) or v.shape != (n,) or q0.shape != (n,):
        raise DimensionError(f"q, v and q0 must have shape ({n},); got {q.shape}, {v.shape} "
                             f"and {q0.shape}")
    if velocity_loop is None or not velocity_loop.HasSubsystemNamed("reference"):
        raise ConfigError("expected the velocity loop of AddVelocityControlledArm, with a "
                          "'reference' subsystem", field="velocity_loop",
                          value=None if velocity_loop is None else velocity_loop.get_name())
    plant_context = plant.GetMyMutableContextFromRoot(root_context)
    plant.SetPositions(plant_context, model_instance, q)
    plant.SetVelocities(plant_context, model_instance, v)
    reference = velocity_loop.GetSubsystemByName("reference")
    P = actuator_permutation(plant, model_instance)
    reference_context = reference.GetMyMutableContextFromRoot(root_context)
    size = reference_context.get_discrete_state(0).size()
    if size == 2 * n:
        reference_context.SetDiscreteState(0, np.concatenate([P @ (q - q0), P @ v]))
    elif size == n:
        reference_context.SetDiscreteState(0, P @ (q - q0))
    else:
        raise DimensionError(f"unexpected velocity-loop state size {size} for {n} joints")


def arm_joint_inertia(q0=None, *, model_path=None, arm=None):
    """:func:`joint_inertia_diagonal` of an arm at q0, on a scratch plant, kg m^2.

    Built on a scratch plant, because the integrator's plant is not finalized
    yet when the servo gains must be set. The arm: ``arm``, a
    ``config.SerialArm`` (the scenario's ``!SerialArm``) of any
    serial arm; else the YuMi parsed from ``model_path`` (the project's YuMi
    model by default). q0 None: the joints' default angles.
    """

    scratch = MultibodyPlant(time_step=0.0)
    if arm is not None:
        if model_path is not None:
            raise ConfigError("give either arm (any serial arm) or model_path (a YuMi model)",
                              field="model_path", value=str(model_path))
        instance = add_serial_arm(scratch, arm).model_instance
    else:
        instance = add_yumi_right_arm(scratch, model_path=model_path)
    scratch.Finalize()
    context = scratch.CreateDefaultContext()
    if q0 is not None:
        scratch.SetPositions(context, instance,
                             _as_vector(q0, name="q0", n=scratch.num_positions(instance)))
    return joint_inertia_diagonal(scratch, context, instance)


def _velocity_loop_kind(config, field_prefix):
    """The registered kind of a velocity-loop config (ConfigError at ``field_prefix`` else)."""
    return kind_in_slot(config, "velocity_loop", field=field_prefix, what="velocity-loop kind")


def _checked_loop(config, num_joints, field_prefix):
    """(the config's kind, its time constants T_VR,i) after the field checks."""
    kind = _velocity_loop_kind(config, field_prefix)
    time_constants = validate_velocity_loop_config(config, num_joints=num_joints,
                                                   field_prefix=field_prefix)
    kind.check_config(config, num_joints=num_joints, field_prefix=field_prefix)
    return kind, time_constants


def set_servo_gains(actuators, kp, kd, *, lift_effort_limits):
    """Sets the implicit PD gains (K_p, K_d per actuator, in the order given) and,
    with ``lift_effort_limits``, lifts the effort limits to +inf (plant not finalized)."""
    for actuator, p, d in zip(actuators, kp, kd):
        actuator.set_controller_gains(PdControllerGains(p=float(p), d=float(d)))
        if lift_effort_limits:
            actuator.set_effort_limit(math.inf)


def ConfigureArmServos(*, plant: "MultibodyPlant", model_instance: "ModelInstanceIndex",
                       config: "VelocityLoopConfig", q0: "Optional[ArrayLike]" = None,
                       model_path: "Optional[PathLike]" = None,
                       joint_inertia: "Optional[ArrayLike]" = None,
                       field_prefix: "str" = "velocity_loop") -> "ServoDesign":
    """Sets the implicit PD gains (and effort limits) of the arm's actuators.

    Call BEFORE ``plant.Finalize()``. The gains come from the config kind:

    - ideal: Kp = J w^2, Kd = 2 J w with w = SERVO_BANDWIDTH_FACTOR / T_VR,i,
      unless ``servo_stiffness_N_m_per_rad`` / ``servo_damping_N_m_s_per_rad``
      are given; effort limits are lifted (+inf): the paper's model has no
      torque saturation.
    - PI: Kp = Ki = r J / T^2 (integral gain), Kd = Kv = J / T (proportional
      velocity gain); effort limits kept from the model file unless
      ``torque_limits`` is false (then lifted).

    J is the diagonal of the mass matrix at ``q0`` (default: the joints'
    default angles in ``plant``) of the model in ``model_path`` (default: the
    project's YuMi URDF), reflected rotor inertia included; pass
    ``joint_inertia`` (kg m^2, one per joint) for a robot of another model.

    Returns
    -------
    ServoDesign
    """
    if plant.is_finalized():
        raise BuildOrderError("ConfigureArmServos must be called before plant.Finalize(): "
                              "the joint PD gains are fixed once the plant is finalized",
                              required_first="ConfigureArmServos")
    if plant.time_step() <= 0.0:
        raise ConfigError("the joint PD servos need a discrete plant", field="plant.time_step",
                          value=plant.time_step(), allowed="> 0")
    actuators = _arm_actuators(plant, model_instance)
    n = len(actuators)
    kind, time_constants = _checked_loop(config, n, field_prefix)
    if q0 is None:
        joints = [plant.get_joint(j) for j in plant.GetJointIndices(model_instance)]
        q0 = np.concatenate([j.default_positions() for j in joints if j.num_positions() > 0])
    q0 = _as_vector(q0, name="q0", n=n)
    inertia = (arm_joint_inertia(q0, model_path=model_path) if joint_inertia is None
               else _as_vector(joint_inertia, name="joint_inertia", n=n))
    if inertia.shape != (n,):
        raise DimensionError(f"model {model_path} has {inertia.size} joints; the plant's arm has {n}")

    kp, kd, pole_time_constants = kind.servo_design(config, inertia)
    set_servo_gains(actuators, kp, kd, lift_effort_limits=kind.lifts_effort_limits(config))
    return ServoDesign(kind=type(config).__name__, q0=q0.copy(), joint_inertia_kg_m2=inertia,
                       time_constants_s=time_constants, kp=np.array(kp), kd=np.array(kd),
                       pi_pole_time_constants_s=pole_time_constants,
                       effort_limits_N_m=np.array([a.effort_limit() for a in actuators]))


def AddVelocityControlledArm(*, builder: "DiagramBuilder", plant: "MultibodyPlant",
                             model_instance: "ModelInstanceIndex", config: "VelocityLoopConfig",
                             q0: "Optional[ArrayLike]" = None,
                             field_prefix: "str" = "velocity_loop") -> "VelocityControlledArm":
    """Adds the "velocity_loop" Diagram and wires it to the plant's arm.

    Call AFTER ``plant.Finalize()`` (and after ConfigureArmServos before it).

    Structure (Drake C++ systems only; h = plant step; n = 7)::

        velocity_command (n) -> reference (discrete LinearSystem, step h)
            ideal: x = [q - q0; q'], next state of the ZOH lag T q'' + q' = u
            PI:    x = integral of u, output [x + h u; u]
        reference + [q0; 0] (ConstantVectorSource, Adder) -> desired_state
            -> plant.get_desired_state_input_port(model_instance)
        plant state -> InverseDynamics (gravity compensation) -> rows of the
            arm (MatrixGain) -> plant.get_actuation_input_port(model_instance)

    The reference outputs the state at the END of the current plant step
    (direct feedthrough from velocity_command), which the implicit PD reaches
    at that step: no one-step delay. This is free of algebraic loops because
    the discrete plant's outputs are sampled (``use_sampled_output_ports``,
    Drake's default), i.e. have no direct feedthrough.

    The reference states are deviations from ``q0`` (default: the plant's
    default positions of the instance), so a default context with the arm at
    q0 is at rest.

    Returns
    -------
    VelocityControlledArm
    """
    actuators, kind, time_constants = _checked_arm(plant, model_instance, config, field_prefix)
    n = len(actuators)
    q0 = plant.GetDefaultPositions(model_instance) if q0 is None else q0
    q0 = _as_vector(q0, name="q0", n=n)
    h = plant.time_step()
    P = actuator_permutation(plant, model_instance)
    reference = kind.reference_discretization(config, time_constants, P, h)
    diagram = velocity_loop_diagram(plant, actuators, reference, P, q0)
    # Unique name in the builder when several arms get a loop.
    name = "velocity_loop"
    if _has_system_named(builder, name):
        name = f"{plant.GetModelInstanceName(model_instance)}_velocity_loop"
    diagram.set_name(name)
    builder.AddSystem(diagram)
    builder.Connect(diagram.GetOutputPort("desired_state"),
                    plant.get_desired_state_input_port(model_instance))
    builder.Connect(diagram.GetOutputPort("gravity_feedforward"),
                    plant.get_actuation_input_port(model_instance))
    builder.Connect(plant.get_state_output_port(), diagram.GetInputPort("plant_state"))
    return VelocityControlledArm(system=diagram, velocity_command=diagram.GetInputPort("velocity_command"),
                                 state=plant.get_state_output_port(model_instance), q0=q0.copy(),
                                 kind=kind.loop_name)




def _checked_arm(plant, model_instance, config, field_prefix):
    """The arm's actuators in joint order and the loop's time constants, after checking
    the build order (finalized plant, servo gains set) and that every joint is actuated."""
    if not plant.is_finalized():
        raise BuildOrderError("AddVelocityControlledArm needs a finalized plant: call "
                              "plant.Finalize() before AddVelocityControlledArm",
                              required_first="plant.Finalize()")
    actuators = _arm_actuators(plant, model_instance)
    n = len(actuators)
    kind, time_constants = _checked_loop(config, n, field_prefix)
    missing = [a.name() for a in actuators if not a.has_controller()]
    if missing:
        raise BuildOrderError(f"actuators {missing} have no PD gains: call ConfigureArmServos "
                              "before plant.Finalize() and AddVelocityControlledArm",
                              required_first="ConfigureArmServos")
    if plant.num_positions(model_instance) != n or plant.num_velocities(model_instance) != n:
        raise DimensionError(
            f"the arm instance has {plant.num_positions(model_instance)} positions and "
            f"{n} actuators; every joint must be a 1-DoF actuated joint")
    return actuators, kind, time_constants


def velocity_loop_diagram(plant, actuators, reference, P, q0):
    """The loop's Diagram (reference, offset, gravity feed-forward) of a finalized
    plant: ``reference`` (A, B, C, D) the kind's ``reference_discretization`` at
    the plant step, ``P`` the actuator permutation, ``q0`` the rest posture."""
    n = len(actuators)
    h = plant.time_step()
    A, B, C, D = reference
    loop = DiagramBuilder()
    reference = loop.AddNamedSystem("reference", LinearSystem(A, B @ P, C, D @ P, h))
    offset = loop.AddNamedSystem("reference_offset",
                                 ConstantVectorSource(np.concatenate([P @ q0, np.zeros(n)])))
    desired = loop.AddNamedSystem("desired_state", Adder(2, 2 * n))
    loop.Connect(reference.get_output_port(), desired.get_input_port(0))
    loop.Connect(offset.get_output_port(), desired.get_input_port(1))
    loop.ExportInput(reference.get_input_port(), "velocity_command")
    loop.ExportOutput(desired.get_output_port(), "desired_state")

    gravity = loop.AddNamedSystem(
        "gravity_compensation",
        InverseDynamics(plant=plant, mode=InverseDynamics.InverseDynamicsMode.kGravityCompensation))
    select = np.zeros((n, plant.num_velocities()))
    for row, actuator in enumerate(actuators):
        select[row, actuator.joint().velocity_start()] = 1.0
    rows = loop.AddNamedSystem("actuated_rows", MatrixGain(select))
    loop.Connect(gravity.get_output_port(), rows.get_input_port())
    loop.ExportInput(gravity.get_input_port_estimated_state(), "plant_state")
    loop.ExportOutput(rows.get_output_port(), "gravity_feedforward")

    return loop.Build()


def _has_system_named(builder, name):
    return any(system.get_name() == name for system in builder.GetSystems())


# --------------------------------------------------------------------------
# A stand-alone rig: the arm, its loop, a logger


@dataclass
class ArmRig:
    """The arm with its velocity loop in a builder, before ``build()``.

    Tests and studies may add systems to ``builder`` (e.g. an applied force)
    before calling ``build()``.
    """

    builder: object
    plant: object
    instance: object
    arm: VelocityControlledArm
    servo: ServoDesign
    logger: object = None
    diagram: object = None
    # The arm's joint names in the plant's order (the YuMi's by default).
    joint_names: tuple = tuple(YUMI_JOINT_NAMES)

    def build(self):
        """Exports ``velocity_command`` and builds the diagram (once)."""
        if self.diagram is None:
            self.builder.ExportInput(self.arm.velocity_command, "velocity_command")
            self.diagram = self.builder.Build()
        return self.diagram

    def arm_context(self, root_context):
        return self.plant.GetMyContextFromRoot(root_context)


def make_arm_rig(*, config, q0=None, plant_config=None, log_state=True, model_path=None,
                 arm=None):
    """Builder with the plant, the arm at ``q0``, its velocity loop and
    (``log_state``) a VectorLogSink of the arm state at every plant step. Call
    ``rig.build()`` to get the Diagram.

    The arm: ``arm``, a ``config.SerialArm`` (a scenario's
    ``!SerialArm``) of any serial arm, q0 default its ``home_q``; else the
    YuMi from ``model_path``, q0 default YUMI_HOME_Q. ``ArmRig.joint_names``
    are the chain's joints in the plant's order."""

    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(plant_config or default_plant_config(), builder)
    if arm is not None:
        if model_path is not None:
            raise ConfigError("give either arm (any serial arm) or model_path (a YuMi model)",
                              field="model_path", value=str(model_path))
        info = add_serial_arm(plant, arm)
        instance, names = info.model_instance, tuple(info.joint_names)
        q0 = _as_vector(info.home_q if q0 is None else q0, name="q0", n=len(names))
        inertia = arm_joint_inertia(q0, arm=arm)
    else:
        instance, names = add_yumi_right_arm(plant, model_path=model_path), YUMI_JOINT_NAMES
        q0 = _as_vector(YUMI_HOME_Q if q0 is None else q0, name="q0", n=len(names))
        inertia = None
    servo = ConfigureArmServos(plant=plant, model_instance=instance, config=config, q0=q0,
                               model_path=model_path, joint_inertia=inertia)
    plant.Finalize()
    plant.SetDefaultPositions(instance, q0)
    loop = AddVelocityControlledArm(builder=builder, plant=plant, model_instance=instance,
                                    config=config)
    logger = (LogVectorOutput(loop.state, builder, publish_period=plant.time_step())
              if log_state else None)
    return ArmRig(builder=builder, plant=plant, instance=instance, arm=loop, servo=servo,
                  logger=logger, joint_names=tuple(names))
