"""The velocity-controlled arm of eq. (6): ideal and PI kinds, identification."""

import json
import math

import numpy as np
import pytest
from scipy import signal
from scipy.linalg import expm

from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import AddMultibodyPlant, ExternallyAppliedSpatialForce
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource

from hybrid_systems.arm import GRIPPER_BODY_NAME, TCP_FRAME_NAME, YUMI_HOME_Q, YUMI_JOINT_NAMES, \
    add_yumi_right_arm
from hybrid_systems.config import IdealVelocityLoop, PiVelocityLoop, default_plant_config
from hybrid_systems.errors import BuildOrderError, ConfigError, HybridSystemsError
from hybrid_systems.velocity_loop import (
    FIT_WINDOW_IN_TIME_CONSTANTS, AddVelocityControlledArm, ConfigureArmServos,
    actuator_permutation, arm_joint_inertia, design_pi_gains, fit_first_order_time_constant,
    ideal_lag_discretization, identify_velocity_loop, joint_inertia_diagonal, make_arm_rig,
    pi_closed_loop_poles, pi_pole_time_constant_factor, pi_step_response,
    set_consistent_arm_state)

N = len(YUMI_JOINT_NAMES)
UNEQUAL_T = [0.02, 0.025, 0.03, 0.035, 0.04, 0.045, 0.05]


def _add_tcp_force(rig, force_W):
    """Holds ``force_W`` (N, world) on the gripper at the TCP point."""
    plant = rig.plant
    gripper = plant.GetBodyByName(GRIPPER_BODY_NAME, rig.instance)
    tcp = plant.GetFrameByName(TCP_FRAME_NAME, rig.instance)
    applied = ExternallyAppliedSpatialForce()
    applied.body_index = gripper.index()
    applied.p_BoBq_B = tcp.GetFixedPoseInBodyFrame().translation()
    applied.F_Bq_W = SpatialForce(np.zeros(3), np.asarray(force_W, dtype=float))
    source = rig.builder.AddSystem(ConstantValueSource(AbstractValue.Make([applied])))
    rig.builder.Connect(source.get_output_port(), plant.get_applied_spatial_force_input_port())


def _run(rig, command, duration_s):
    diagram = rig.build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    diagram.GetInputPort("velocity_command").FixValue(context, np.asarray(command, dtype=float))
    simulator.AdvanceTo(duration_s)
    log = rig.logger.FindLog(context)
    return simulator, log.sample_times(), log.data()


def _tcp_jacobian_transpose_force(rig, root_context, force_W):
    """J_v(q)^T F: the joint torques of a force at the TCP, from Drake's Jacobian."""
    plant = rig.plant
    context = plant.GetMyContextFromRoot(root_context)
    tcp = plant.GetFrameByName(TCP_FRAME_NAME, rig.instance)
    jacobian = plant.CalcJacobianTranslationalVelocity(
        context, JacobianWrtVariable.kV, tcp, np.zeros(3), plant.world_frame(), plant.world_frame())
    return jacobian.T @ np.asarray(force_W)


# --------------------------------------------------------------------------
# Design functions (pure NumPy), checked against a second method


def test_ideal_discretization_is_exact_zoh_in_velocity_and_plant_consistent_in_position():
    h = 0.001
    A, B = ideal_lag_discretization(UNEQUAL_T, h)
    for i, t in enumerate(UNEQUAL_T):
        # Continuous lag v' = (u - v) / T, augmented with u' = 0: expm gives the ZOH.
        phi = expm(np.array([[-1.0 / t, 1.0 / t], [0.0, 0.0]]) * h)
        assert A[N + i, N + i] == pytest.approx(phi[0, 0], rel=1e-12)
        assert B[N + i, i] == pytest.approx(phi[0, 1], rel=1e-12)
    # Position row: q[k+1] = q[k] + h v[k+1] for any state and input.
    rng = np.random.default_rng(1)
    x, u = rng.normal(size=2 * N), rng.normal(size=N)
    x_next = A @ x + B @ u
    np.testing.assert_allclose(x_next[:N], x[:N] + h * x_next[N:], rtol=0, atol=1e-15)


@pytest.mark.parametrize("setpoint_weight", [0.0, 0.5, 1.0])
@pytest.mark.parametrize("integral_ratio", [0.05, 0.1, 0.25])
def test_pi_design_poles_response_and_equivalent_time_constant(integral_ratio, setpoint_weight):
    inertia = np.array([0.24, 0.02])
    t_vr = np.array([0.03, 0.05])
    ki, kv, t_pole = design_pi_gains(inertia, t_vr, integral_ratio, setpoint_weight)
    poles = pi_closed_loop_poles(t_pole, integral_ratio)
    for j in range(2):
        # Poles: roots of J s^2 + Kv s + Ki.
        roots = np.sort(np.roots([inertia[j], kv[j], ki[j]]).real)
        np.testing.assert_allclose(roots, np.sort(poles[j]), rtol=1e-6)
        # Step response: closed form vs scipy's simulation of the transfer function.
        t = np.linspace(0.0, FIT_WINDOW_IN_TIME_CONSTANTS * t_vr[j], 801)
        numerator = [setpoint_weight * kv[j], ki[j]] if setpoint_weight else [ki[j]]
        system = signal.lti(numerator, [inertia[j], kv[j], ki[j]])
        _, y_scipy = signal.step(system, T=t)
        y_closed = pi_step_response(t, t_pole[j], integral_ratio, setpoint_weight)
        np.testing.assert_allclose(y_closed, y_scipy, atol=1e-6)
        # The calibrated loop's least-squares equivalent lag is T_VR.
        fitted, _ = fit_first_order_time_constant(t[1:], y_scipy[1:], 1.0, initial_guess_s=0.02)
        assert fitted == pytest.approx(t_vr[j], rel=2e-3)


def test_pi_i_p_form_is_much_stiffer_than_pi_on_error():
    """Load stiffness Ki = r J / (kappa T)^2; the I-P form is ~140x stiffer."""
    k_ip = 0.1 / pi_pole_time_constant_factor(0.1, 0.0) ** 2
    k_pi = 0.1 / pi_pole_time_constant_factor(0.1, 1.0) ** 2
    # kappa(0.1, 0) = 0.0994 and kappa(0.1, 1) = 1.172 (docs/velocity_loop.md):
    # 0.1 / 0.0994^2 = 10.1 and 0.1 / 1.172^2 = 0.073, 139x apart.
    assert k_ip == pytest.approx(10.1, rel=0.01) and k_pi == pytest.approx(0.0728, rel=0.01)
    assert k_ip / k_pi > 100.0


# --------------------------------------------------------------------------
# Wiring and defaults


@pytest.mark.parametrize("config", [IdealVelocityLoop(), PiVelocityLoop()], ids=["ideal", "pi"])
def test_default_context_is_at_rest(config):
    rig = make_arm_rig(config=config)
    _, t, x = _run(rig, np.zeros(N), 0.5)
    assert t[-1] == pytest.approx(0.5)
    np.testing.assert_allclose(x[:N], np.tile(YUMI_HOME_Q[:, None], (1, t.size)), atol=1e-10)
    assert np.max(np.abs(x[N:])) < 1e-10


def test_servo_gains_and_effort_limits_set_on_the_plant():
    inertia = arm_joint_inertia(YUMI_HOME_Q)
    urdf_limits = [42, 42, 24, 24, 12, 8, 8]
    for config, limits in [(IdealVelocityLoop(), [math.inf] * N),
                           (PiVelocityLoop(), urdf_limits),
                           (PiVelocityLoop(torque_limits=False), [math.inf] * N)]:
        rig = make_arm_rig(config=config, log_state=False)
        actuators = [rig.plant.get_joint_actuator(a)
                     for a in rig.plant.GetJointActuatorIndices(rig.instance)]
        np.testing.assert_array_equal([a.effort_limit() for a in actuators], limits)
        kp = [a.get_controller_gains().p for a in actuators]
        kd = [a.get_controller_gains().d for a in actuators]
        np.testing.assert_allclose(kp, rig.servo.kp, rtol=1e-15)
        np.testing.assert_allclose(kd, rig.servo.kd, rtol=1e-15)
        if isinstance(config, IdealVelocityLoop):
            omega = 100.0 / 0.03
            np.testing.assert_allclose(kp, inertia * omega ** 2, rtol=1e-12)
        # Drake's own mass matrix of the integrator's plant gives the same J.
        context = rig.plant.CreateDefaultContext()
        np.testing.assert_allclose(np.diag(rig.plant.CalcMassMatrix(context)), inertia, rtol=1e-12)
    # Reflected rotor inertia is in J: at least N^2 I_rotor = 100^2 x 1.2e-5 =
    # 0.12 kg m^2 on j1 (gear ratio and rotor inertia of the URDF's actuators).
    assert inertia[0] > 0.12


def test_explicit_servo_gains_are_used():
    config = IdealVelocityLoop(servo_stiffness_N_m_per_rad=[1e4] * N,
                               servo_damping_N_m_s_per_rad=[50.0] * N)
    rig = make_arm_rig(config=config, log_state=False)
    np.testing.assert_array_equal(rig.servo.kp, [1e4] * N)
    np.testing.assert_array_equal(rig.servo.kd, [50.0] * N)


def test_loop_is_one_diagram_of_drake_cxx_systems():
    rig = make_arm_rig(config=PiVelocityLoop(), log_state=False)
    loop = rig.arm.system
    assert loop.get_name() == "velocity_loop"
    assert rig.arm.velocity_command.get_name() == "velocity_command"
    assert rig.arm.velocity_command.size() == N
    assert rig.arm.state.size() == 2 * N
    for system in loop.GetSystems():
        # Python LeafSystems have their class defined outside pydrake.
        assert type(system).__module__.startswith("pydrake"), system.get_name()


# --------------------------------------------------------------------------
# Ideal kind


def test_ideal_step_response_matches_lag_with_unequal_time_constants():
    step = np.array([0.2, -0.2, 0.15, -0.15, 0.3, -0.3, 0.25])
    rig = make_arm_rig(config=IdealVelocityLoop(time_constants_s=UNEQUAL_T))
    _, t, x = _run(rig, step, 10 * max(UNEQUAL_T))
    expected = step[:, None] * (1.0 - np.exp(-t[None, :] / np.array(UNEQUAL_T)[:, None]))
    error = np.abs(x[N:] - expected) / np.abs(step)[:, None]
    print("ideal step, max |error| / step per joint:", np.round(error.max(axis=1), 5))
    # Measured 0.43 % of the step (docs/velocity_loop.md, "Identification"): the
    # servo's error while accelerating is J a / (Kp h + Kd) = 0.19 % of the step
    # per joint ("Servo gains"), plus the coupling of all joints moving at once.
    assert np.max(error) < 0.01
    # The lag is really there (not an instant step): at t = T_i the velocity is 63 %.
    for i, t_i in enumerate(UNEQUAL_T):
        k = int(round(t_i / 0.001))
        assert x[N + i, k] / step[i] == pytest.approx(1.0 - math.exp(-1.0), abs=0.01)


def test_ideal_identification_returns_t_vr_within_one_percent():
    result = identify_velocity_loop(config=IdealVelocityLoop(time_constants_s=UNEQUAL_T))
    print(result.to_table())
    # Measured: within 0.01 % of T_VR, RMS 0.011 % of the step
    # (docs/velocity_loop.md, "Identification"); the bounds leave 100x margin.
    for joint in result.joints:
        assert abs(joint.relative_deviation) < 0.01, joint
        assert joint.relative_rms_fit_error < 0.01


@pytest.mark.parametrize("command", [np.zeros(N), np.array([0.1, -0.1, 0.1, 0.1, -0.1, 0.1, 0.1])],
                         ids=["at_rest", "moving"])
def test_ideal_holds_velocity_under_a_10_newton_tcp_force(command):
    t_vr = 0.03
    force = np.array([3.0, -4.0, -np.sqrt(100.0 - 25.0)])  # 10 N
    rig = make_arm_rig(config=IdealVelocityLoop())
    _add_tcp_force(rig, force)
    simulator, t, x = _run(rig, command, 1.0)
    lag = command[:, None] * (1.0 - np.exp(-t / t_vr))
    late = t >= 5 * t_vr
    error = np.max(np.abs(x[N:, late] - lag[:, late]))
    # The stiff servo's velocity error is J a / (Kp h + Kd), 0.19 % of the
    # command while the lag accelerates (docs/velocity_loop.md, "Servo gains"),
    # 2e-4 rad/s for 0.1 rad/s; the 10 N load only deflects by Kp^-1 J^T F.
    print(f"ideal, 10 N on the TCP ({'moving' if command.any() else 'at rest'}): "
          f"max velocity error after 5 T_VR = {error:.2e} rad/s")
    assert error < 1e-3
    if not command.any():
        # The force really acts: the static deflection is Kp^-1 J^T F (tiny, stiff servo).
        deflection = x[:N, -1] - YUMI_HOME_Q
        expected = _tcp_jacobian_transpose_force(rig, simulator.get_context(), force) / rig.servo.kp
        np.testing.assert_allclose(deflection, expected, rtol=0.02, atol=1e-9)
        assert np.max(np.abs(expected)) > 1e-7


# --------------------------------------------------------------------------
# PI kind


@pytest.mark.parametrize("setpoint_weight", [0.0, 1.0], ids=["i_p", "pi_on_error"])
def test_pi_identified_time_constants_match_design(setpoint_weight):
    config = PiVelocityLoop(setpoint_weight=setpoint_weight)
    result = identify_velocity_loop(config=config)
    print(result.to_table())
    # Second method: the continuous loop on a pure inertia, fitted the same way.
    kappa = pi_pole_time_constant_factor(config.integral_ratio, setpoint_weight)
    t = np.arange(1, 301) * 0.001
    y = pi_step_response(t, kappa * 0.03, config.integral_ratio, setpoint_weight)
    _, rms_continuous = fit_first_order_time_constant(t, y, 1.0, initial_guess_s=0.03)
    for joint in result.joints:
        assert abs(joint.relative_deviation) < 0.20, joint  # the bound
        assert abs(joint.relative_deviation) < 0.06, joint  # what the design achieves
        # The arm's inertial coupling shifts the overshoot of the PI-on-error
        # form by a few % of the step; the I-P form is insensitive to it.
        assert joint.relative_rms_fit_error == pytest.approx(
            rms_continuous, abs=0.003 if setpoint_weight == 0 else 0.02)
    assert max(j.relative_rms_fit_error for j in result.joints) < (0.02 if setpoint_weight == 0 else 0.07)


def test_pi_holds_position_and_velocity_against_a_tcp_force():
    """Unlike a velocity-only loop, the integral rejects the load: no drift."""
    force = np.array([0.0, 0.0, -10.0])
    rig = make_arm_rig(config=PiVelocityLoop())
    _add_tcp_force(rig, force)
    simulator, t, x = _run(rig, np.zeros(N), 2.0)
    late = t >= 1.0
    # Measured 1.2e-8 rad/s after 1 s (docs/velocity_loop.md, "Why beta = 0"):
    # the integral carries the load, so the joints settle and do not drift.
    assert np.max(np.abs(x[N:, late])) < 1e-5
    drift = np.max(np.abs(x[:N, -1] - x[:N, np.argmax(late)]))
    assert drift < 1e-6
    # Static deflection = Ki^-1 J^T F exactly (decentralized PD, gravity compensated).
    deflection = x[:N, -1] - YUMI_HOME_Q
    expected = _tcp_jacobian_transpose_force(rig, simulator.get_context(), force) / rig.servo.kp
    np.testing.assert_allclose(deflection, expected, rtol=1e-3, atol=1e-8)
    print("PI, 10 N on the TCP: static deflection (mrad)", np.round(deflection * 1e3, 3))


def test_pi_velocity_error_under_force_while_moving_is_small():
    command = np.array([0.1, -0.1, 0.1, 0.1, -0.1, 0.1, 0.1])
    rig = make_arm_rig(config=PiVelocityLoop())
    _add_tcp_force(rig, [0.0, 0.0, -10.0])
    _, t, x = _run(rig, command, 1.5)
    late = t >= 0.5
    error = np.max(np.abs(x[N:, late] - command[:, None]))
    # The configuration-dependent load J(q)^T F changes by ~0.2 N m/s; the error
    # is d(tau / Ki)/dt, measured < 7e-4 rad/s (docs/velocity_loop.md, "Why beta = 0").
    print(f"PI, moving under 10 N: max velocity error after 0.5 s = {error:.2e} rad/s")
    assert error < 2e-3


def test_pi_effort_limits_clamp_the_servo_torque():
    """A 300 N push exceeds the wrist's 8 N m: with limits the arm yields, without it holds."""
    force = [0.0, 300.0, 0.0]
    speeds = {}
    for limits in (True, False):
        rig = make_arm_rig(config=PiVelocityLoop(torque_limits=limits))
        _add_tcp_force(rig, force)
        _, t, x = _run(rig, np.zeros(N), 0.5)
        speeds[limits] = np.max(np.abs(x[N:, t >= 0.4]))
    # 300 N at the TCP needs far more than the wrist's 8 N m: clamped, the
    # joint yields (> 0.1 rad/s); unclamped, the integral holds it (docs/velocity_loop.md,
    # "Torque limits").
    assert speeds[False] < 1e-4
    assert speeds[True] > 0.1


# --------------------------------------------------------------------------
# Result formats


def test_identification_result_formats():
    result = identify_velocity_loop(config=IdealVelocityLoop(), joints=["yumi_joint_4_r", 0],
                                    duration_s=0.1)
    data = json.loads(json.dumps(result.to_dict()))
    assert [j["joint"] for j in data["joints"]] == ["yumi_joint_4_r", "yumi_joint_1_r"]
    assert data["joints"][0]["duration_s"] == 0.1
    table = result.to_table()
    assert "yumi_joint_4_r" in table and "T fit ms" in table


# --------------------------------------------------------------------------
# Bad input


@pytest.mark.parametrize("config, field, value", [
    (IdealVelocityLoop(time_constants_s=[0.03, 0.03, 0.03, 0.0, 0.03, 0.03, 0.03]),
     "velocity_loop.time_constants_s[3]", "0.0"),
    (PiVelocityLoop(time_constants_s=[0.03, -0.01, 0.03, 0.03, 0.03, 0.03, 0.03]),
     "velocity_loop.time_constants_s[1]", "-0.01"),
    (IdealVelocityLoop(time_constants_s=[0.03] * 6), "velocity_loop.time_constants_s", "6"),
    (PiVelocityLoop(time_constants_s=[0.03] * 6 + [float("nan")]),
     "velocity_loop.time_constants_s[6]", "nan"),
    (IdealVelocityLoop(time_constants_s=[float("inf")] + [0.03] * 6),
     "velocity_loop.time_constants_s[0]", "inf"),
    (PiVelocityLoop(integral_ratio=0.3), "velocity_loop.integral_ratio", "0.3"),
    (PiVelocityLoop(setpoint_weight=1.5), "velocity_loop.setpoint_weight", "1.5"),
    (IdealVelocityLoop(servo_stiffness_N_m_per_rad=[1e4] * 8),
     "velocity_loop.servo_stiffness_N_m_per_rad", "8"),
    (IdealVelocityLoop(servo_damping_N_m_s_per_rad=[1.0] * 6 + [-1.0]),
     "velocity_loop.servo_damping_N_m_s_per_rad[6]", "-1.0"),
    ("fast", "velocity_loop", "str"),
])
def test_bad_config_raises_config_error_naming_field_and_value(config, field, value):
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(default_plant_config(), builder)
    instance = add_yumi_right_arm(plant)
    with pytest.raises(ConfigError) as info:
        ConfigureArmServos(plant=plant, model_instance=instance, config=config)
    assert info.value.field == field
    assert field in str(info.value) and value in str(info.value)


def test_wiring_errors():
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(default_plant_config(), builder)
    instance = add_yumi_right_arm(plant)
    with pytest.raises(BuildOrderError, match=r"call plant.Finalize\(\) before "
                       "AddVelocityControlledArm") as info:
        AddVelocityControlledArm(builder=builder, plant=plant, model_instance=instance,
                                 config=IdealVelocityLoop())
    assert info.value.required_first == "plant.Finalize()"
    plant.Finalize()
    with pytest.raises(BuildOrderError, match="call ConfigureArmServos before") as info:
        AddVelocityControlledArm(builder=builder, plant=plant, model_instance=instance,
                                 config=IdealVelocityLoop())
    assert info.value.required_first == "ConfigureArmServos"
    with pytest.raises(BuildOrderError, match=r"must be called before plant.Finalize\(\)") as info:
        ConfigureArmServos(plant=plant, model_instance=instance, config=IdealVelocityLoop())
    assert info.value.required_first == "ConfigureArmServos"
    # Catchable as the project's base error and as the built-in it extends.
    assert isinstance(info.value, HybridSystemsError) and isinstance(info.value, RuntimeError)
    assert not isinstance(info.value, ConfigError)


# --------------------------------------------------------------------------
# Shared facts of the arm's joints


def _plant_with_shuffled_actuators():
    """The YuMi arm whose actuators are declared in reverse joint order (a URDF may do so)."""
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import JointActuatorIndex

    plant = MultibodyPlant(0.001)
    instance = add_yumi_right_arm(plant)
    # Remove the parsed actuators and add them again, last joint first.
    joints = []
    for i in range(plant.num_actuators()):
        actuator = plant.get_joint_actuator(JointActuatorIndex(i))
        joints.append((actuator.joint(), actuator.effort_limit()))
    for i in reversed(range(plant.num_actuators())):
        plant.RemoveJointActuator(plant.get_joint_actuator(JointActuatorIndex(i)))
    for joint, limit in reversed(joints):
        plant.AddJointActuator(f"{joint.name()}_motor", joint, limit)
    return plant, instance


def test_actuator_permutation_maps_joint_order_to_actuator_order():
    rig = make_arm_rig(config=IdealVelocityLoop(), log_state=False)
    # The YuMi URDF declares its actuators in joint order: P = I.
    np.testing.assert_array_equal(actuator_permutation(rig.plant, rig.instance), np.eye(N))
    plant, instance = _plant_with_shuffled_actuators()
    plant.Finalize()
    P = actuator_permutation(plant, instance)
    joint_values = np.arange(N, dtype=float) + 10.0
    # Actuator k drives the joint of the k-th actuator's joint: read the plant's own map.
    actuators = [plant.get_joint_actuator(a) for a in plant.GetJointActuatorIndices(instance)]
    expected = [joint_values[plant.GetVelocitiesFromArray(
        instance, np.arange(plant.num_velocities(), dtype=float)).tolist().index(
            a.joint().velocity_start())] for a in actuators]
    np.testing.assert_array_equal(P @ joint_values, expected)
    assert not np.array_equal(P, np.eye(N))  # really a permutation here
    np.testing.assert_array_equal(P @ P.T, np.eye(N))


def test_joint_inertia_diagonal_is_the_mass_matrix_diagonal_and_needs_a_finalized_plant():
    rig = make_arm_rig(config=IdealVelocityLoop(), log_state=False)
    context = rig.plant.CreateDefaultContext()
    q = YUMI_HOME_Q + 0.1
    rig.plant.SetPositions(context, rig.instance, q)
    inertia = joint_inertia_diagonal(rig.plant, context, rig.instance)
    np.testing.assert_array_equal(inertia, np.diag(rig.plant.CalcMassMatrix(context)))
    # It depends on the posture (j1 sees the whole arm's inertia about its axis).
    assert not np.allclose(inertia, arm_joint_inertia(YUMI_HOME_Q), rtol=1e-6)
    np.testing.assert_array_equal(arm_joint_inertia(q), inertia)
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(default_plant_config(), builder)
    instance = add_yumi_right_arm(plant)
    with pytest.raises(BuildOrderError, match="Finalize"):
        joint_inertia_diagonal(plant, None, instance)


@pytest.mark.parametrize("config", [IdealVelocityLoop(), PiVelocityLoop()], ids=["ideal", "pi"])
def test_set_consistent_arm_state_starts_plant_and_loop_together(config):
    """From a consistent (q, v), a constant command v keeps the arm at velocity v."""
    rig = make_arm_rig(config=config)
    diagram = rig.build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    q = YUMI_HOME_Q + np.linspace(-0.05, 0.05, N)
    v = np.array([0.1, -0.1, 0.05, 0.1, -0.05, 0.1, 0.1])
    set_consistent_arm_state(plant=rig.plant, model_instance=rig.instance,
                             velocity_loop=rig.arm.system, root_context=context, q=q, v=v,
                             q0=rig.arm.q0)
    reference = rig.arm.system.GetSubsystemByName("reference")
    state = reference.GetMyContextFromRoot(context).get_discrete_state(0).get_value()
    expected = np.concatenate([q - rig.arm.q0, v]) if isinstance(config, IdealVelocityLoop) \
        else q - rig.arm.q0
    np.testing.assert_array_equal(state, expected)  # P = I for the YuMi URDF
    diagram.GetInputPort("velocity_command").FixValue(context, v)
    simulator.AdvanceTo(0.5)
    x = rig.logger.FindLog(context).data()
    if isinstance(config, IdealVelocityLoop):
        # The lag starts at its equilibrium v and the stiff servo follows it:
        # only the Coriolis load of the motion, through Kp ~ 1e6 N m/rad,
        # remains (measured 2e-7 rad/s, 4e-10 rad).
        assert np.max(np.abs(x[N:] - v[:, None])) < 1e-6
        np.testing.assert_allclose(x[:N, -1], q + 0.5 * v, rtol=0, atol=1e-8)
    else:
        # I-P form (beta = 0): the P term acts on the measurement, so moving at
        # v needs Kv (0 - v) + Ki (z - q) = 0, i.e. the joint runs a steady
        # (Kv / Ki) v = (T' / r) v behind the integrator z = P (q(0) - q0) + t v
        # (T' / r = 2.98 ms / 0.1 = 29.8 ms, docs/velocity_loop.md). Reached
        # after the slow pole's transient (37.8 1/s: e^-19 by 0.5 s).
        lag = rig.servo.pi_pole_time_constants_s / PiVelocityLoop().integral_ratio
        np.testing.assert_allclose(x[N:, -1], v, rtol=0, atol=1e-5)
        np.testing.assert_allclose(x[:N, -1], q + 0.5 * v - lag * v, rtol=0, atol=1e-6)
    with pytest.raises(ConfigError, match="velocity_loop"):
        set_consistent_arm_state(plant=rig.plant, model_instance=rig.instance,
                                 velocity_loop=None, root_context=context, q=q, v=v,
                                 q0=rig.arm.q0)
