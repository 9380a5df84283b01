"""Tests of the Drake systems of the hybrid controller (hybrid_systems.control.systems).

Closed-loop runs use the project's velocity loop (hybrid_systems.velocity_loop,
ideal kind: T_VR q'' + q' = q'_r) on the YuMi arm (the shared rig of tests/rigs.py),
and a planar 3-link arm built here with its own PD servo loop. The environment spring is an
ExternallyAppliedSpatialForce computed from the TCP's penetration.
"""


import numpy as np
import pytest
from scipy.linalg import expm

from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (PdControllerGains, RevoluteJoint, SpatialInertia,
                                    UnitInertia, FixedOffsetFrame)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LinearSystem, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from hybrid_systems.arm import TCP_FRAME_NAME, YUMI_HOME_Q
from hybrid_systems.config import (CartesianApproach, ClassicalHybridController,
                                   ContactSwitchConfig, JointLimitNullSpace,
                                   ModifiedHybridController, PostureNullSpace)
from hybrid_systems.control import laws
from hybrid_systems.control.systems import (
    AddHybridController, ConnectHybridController, HybridForceMotionController,
)
from hybrid_systems.control.switch_reference import (
    CartesianApproachReference, ContactSwitch, pose_vector_from_transform,
)
from hybrid_systems.errors import ConfigError, DimensionError

from rigs import finalized_yumi_plant
from rigs import run_yumi_hybrid as yumi_run

Z_ONLY = np.array([0, 0, 0, 0, 0, 1.0])


def sampled_lag_step(T, Ts, K, t_end, h=0.001, delay_steps=1):
    """Unit-step response of T x'' + x' = u, u = K (1 - x(t_k)) held over Ts, the command
    reaching the lag ``delay_steps`` plant steps after the sample (exact per step h)."""
    A = np.array([[0.0, 1.0], [0.0, -1.0 / T]])
    B = np.array([0.0, 1.0 / T])
    M = expm(np.block([[A, B[:, None]], [np.zeros((1, 3))]]) * h)
    Ah, Bh = M[:2, :2], M[:2, 2]
    x, u, pending, out = np.zeros(2), 0.0, [], []
    every = int(round(Ts / h))
    for k in range(int(round(t_end / h)) + 1):
        out.append(x[0])
        if k % every == 0:
            pending.append((k + delay_steps, K * (1.0 - x[0])))
        while pending and pending[0][0] <= k:
            u = pending.pop(0)[1]
        x = Ah @ x + Bh * u
    return np.arange(len(out)) * h, np.array(out)


# --------------------------------------------------------------------------
# Free motion (position control, S = 0)


def test_free_motion_small_step_matches_sampled_lag_model():
    """A 2 mm step in z: the TCP follows the sampled-data model of T_VR x'' + x' = K_P x_e
    (K_P = T_VR^-1/4, Ts = 40 ms), i.e. the Cartesian loop decouples as the paper says."""
    step = 0.002
    run = yumi_run(ModifiedHybridController(), duration_s=1.2,
                   reference=CartesianApproach(distance_m=0.0, start_offset_m=[0, 0, -step]))
    t_model, x_model = sampled_lag_step(0.03, 0.04, 0.25 / 0.03, 1.2)
    z = -(run["p"][:, 2] - run["p0"][2]) / step
    model = np.interp(run["t"], t_model, x_model)
    # Measured 0.76 % of the step: the model is the linear, decoupled loop of
    # one direction; the arm's kinematics are nonlinear over the 2 mm.
    assert np.max(np.abs(z - model)) < 0.015
    # Decoupling: with S = 0, equal T_VR and K_P = k I, J K_P J^+ = k I, so the
    # directions decouple to first order; measured 0.1 % of the step sideways.
    lateral = np.linalg.norm(run["p"][:, :2] - run["p0"][:2], axis=1)
    assert np.max(lateral) < 0.01 * step


def test_free_motion_2cm_step_converges():
    step = 0.02
    run = yumi_run(ModifiedHybridController(), duration_s=1.6,
                   reference=CartesianApproach(distance_m=0.0, start_offset_m=[0, 0, -step]))
    target = run["p0"] + [0, 0, -step]
    # After 1.6 s = 15 time constants of the slow pole (~0.1 s) the error is
    # round-off (measured 1e-11 m); 0.1 mm only flags a loop that does not converge.
    assert np.linalg.norm(run["p"][-1] - target) < 1e-4
    overshoot = (run["p0"][2] - step - run["p"][:, 2].min()) / step
    # Sampling at Ts = 40 ms > T_VR = 30 ms: the linear sampled-data model predicts 1.7 %
    # overshoot for K_P = T_VR^-1/4 (critically damped only in continuous time).
    _, x_model = sampled_lag_step(0.03, 0.04, 0.25 / 0.03, 1.6)
    assert overshoot <= (x_model.max() - 1.0) + 0.002
    assert np.max(np.abs(run["f"])) < 1e-3  # free motion: the sensor reads ~0


def test_free_motion_fast_sampling_has_no_overshoot():
    """With a 5 ms controller period the loop is close to the continuous design
    (double pole at -1/(2 T_VR)): overshoot < 1 % of the step."""
    step = 0.02
    run = yumi_run(ModifiedHybridController(period_s=0.005), duration_s=1.2,
                   reference=CartesianApproach(distance_m=0.0, start_offset_m=[0, 0, -step]))
    overshoot = (run["p0"][2] - step - run["p"][:, 2].min()) / step
    assert overshoot < 0.01
    assert np.linalg.norm(run["p"][-1] - (run["p0"] + [0, 0, -step])) < 1e-4


# --------------------------------------------------------------------------
# Force control against a spring


def test_force_control_against_spring_reaches_desired_force():
    """S_z = 1 from the start, f_d = -5 N (pressing down), K_e = 1000 N/m, D = 100 N s/m."""
    cfg = ModifiedHybridController(damping_N_s_per_m=[100.0, 100.0, 100.0], force_deadband_N=0.0)
    # (S J)^+ moves the TCP also in x, y (J_xy (S J)^+ != 0 for the redundant arm): the
    # position loop pulls it back with a slow coupled mode (~0.5 s), hence 3 s.
    run = yumi_run(cfg, duration_s=3.0, selection=Z_ONLY,
                   desired_wrench=[0, 0, 0, 0, 0, -5.0], spring_gap_m=0.002)
    f_z = run["f"][:, 5]
    assert f_z[-1] == pytest.approx(-5.0, rel=0.02)
    # Spring balance: the penetration is |f| / K_e below the surface at 2 mm under the start.
    z_end = run["p"][-1, 2]
    assert run["p0"][2] - 0.002 - z_end == pytest.approx(5.0 / 1000.0, rel=0.02)
    # The position-controlled x, y stay put.
    assert np.linalg.norm(run["p"][-1, :2] - run["p0"][:2]) < 1e-4


def test_contact_switch_in_closed_loop():
    """Approach at 20 mm/s onto the spring 5 mm below; the switch fires once |f_z| > 0.3 N
    at a controller sample, after which f_d = 0 brings the force back towards 0."""
    cfg = ModifiedHybridController(damping_N_s_per_m=[100.0, 100.0, 100.0])
    run = yumi_run(cfg, duration_s=3.0, reference=CartesianApproach(speed_m_per_s=0.02,
                                                                   distance_m=0.03),
                   switch_config=ContactSwitchConfig(), spring_gap_m=0.005)
    switch = run["systems"].switch
    t_switch = switch.latched_switch_time(run["root"])
    assert np.isfinite(t_switch)
    assert t_switch / 0.04 == pytest.approx(round(t_switch / 0.04), abs=1e-9)
    assert 0.25 < t_switch < 0.5  # contact after 5 mm at 20 mm/s, plus the loop's lag
    # The contact force first exceeded the threshold, then f_d = 0 with the 0.3 N deadband
    # brings it back to the deadband's edge (approached from outside).
    assert np.max(np.abs(run["f"][:, 5])) > 0.5
    # The deadband's edge is 0.3 N (f_d = 0 regulates the deadbanded force to 0).
    assert abs(run["f"][-1, 5]) < 0.32


# --------------------------------------------------------------------------
# Null space


def test_null_space_changes_no_tcp_and_no_force():
    base = dict(damping_N_s_per_m=[100.0, 100.0, 100.0], force_deadband_N=0.0)
    # Compared at 5 s, when the slow coupled mode of the force-position transient has
    # decayed (see test_force_control_against_spring_reaches_desired_force).
    common = dict(duration_s=5.0, log_period_s=0.05, selection=Z_ONLY, desired_wrench=[0, 0, 0, 0, 0, -5.0],
                  spring_gap_m=0.002)
    q_rest = YUMI_HOME_Q + np.array([0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0])
    plain = yumi_run(ModifiedHybridController(**base), **common)
    posture = yumi_run(ModifiedHybridController(
        null_space=PostureNullSpace(q_rest_rad=list(q_rest), gain_per_s=2.0), **base), **common)
    # Not vacuous: the elbow moved in the null space.
    assert np.linalg.norm(posture["q"][-1] - plain["q"][-1]) > 0.05
    assert np.linalg.norm(posture["p"][-1] - plain["p"][-1]) < 1e-6
    assert abs(posture["f"][-1, 5] - plain["f"][-1, 5]) < 1e-3


def test_joint_limit_avoidance_pushes_joint_away_and_holds_tcp():
    """Start 2.25 rad along a self-motion of the home posture (integrated here with Drake's
    Jacobian), which brings yumi_joint_5_r (chain index 5) within 0.47 rad and
    yumi_joint_3_r (index 3) within 0.41 rad of their upper limits; with a 0.55 rad margin
    the null space pushes them back while position control holds the TCP."""
    from pydrake.multibody.tree import JacobianWrtVariable

    plant, _ = _yumi_plant()
    ctx = plant.CreateDefaultContext()
    tcp = plant.GetFrameByName(TCP_FRAME_NAME)
    q0 = YUMI_HOME_Q.copy()
    for _ in range(450):
        plant.SetPositions(ctx, q0)
        J = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, tcp, np.zeros(3),
                                              plant.world_frame(), plant.world_frame())
        null = np.linalg.svd(J)[2][-1]
        q0 = q0 - 0.005 * null * np.sign(null[1])
    upper = plant.GetPositionUpperLimits()
    lower = plant.GetPositionLowerLimits()
    margin = 0.55
    inside = (upper - q0 < margin) | (q0 - lower < margin)
    assert inside.tolist() == [False, False, False, True, False, True, False]
    free = yumi_run(ModifiedHybridController(), duration_s=2.0, q0=q0, log_period_s=0.05)
    pushed = yumi_run(ModifiedHybridController(
        null_space=JointLimitNullSpace(margin_rad=margin, gain_per_s=2.0)),
        duration_s=2.0, q0=q0, log_period_s=0.05)
    assert np.max(np.abs(free["q"][-1] - q0)) < 1e-3
    gain_in_distance = (upper - pushed["q"][-1]) - (upper - q0)
    assert gain_in_distance[5] > 0.05 and gain_in_distance[3] > 0.0
    assert np.max(np.linalg.norm(pushed["p"] - pushed["p0"], axis=1)) < 2e-4
    assert np.linalg.norm(pushed["p"][-1] - pushed["p0"]) < 1e-5


# --------------------------------------------------------------------------
# A planar 3-link arm with its own PD servo velocity loop (integrators' example)


def _planar_three_link(builder, time_step=0.001):
    """Three links (0.4, 0.3, 0.2 m, 1 kg) turning about W y: motion in the x-z plane.
    ``builder`` None: a stand-alone plant (kinematics only)."""
    plant = MultibodyPlant(time_step)
    if builder is not None:
        builder.AddSystem(plant)
    instance = plant.AddModelInstance("three_link")
    parent = plant.world_frame()
    lengths = [0.4, 0.3, 0.2]
    for i, length in enumerate(lengths):
        body = plant.AddRigidBody(f"link{i}", instance, SpatialInertia.MakeFromCentralInertia(
            1.0, [length / 2, 0, 0], UnitInertia.SolidBox(length, 0.03, 0.03) * 1.0))
        joint = plant.AddJoint(RevoluteJoint(f"j{i}", parent, body.body_frame(), [0, 1.0, 0]))
        plant.AddJointActuator(f"m{i}", joint).set_controller_gains(
            PdControllerGains(p=4000.0, d=80.0))
        parent = plant.AddFrame(FixedOffsetFrame(f"end{i}", body.body_frame(),
                                                 RigidTransform([length, 0, 0])))
    plant.AddFrame(FixedOffsetFrame("tcp", parent, RigidTransform()))
    plant.Finalize()
    return plant, instance


def _lag_loop(builder, plant, instance, T, q0):
    """The exact ZOH discretization of T q'' + q' = u at the plant step, into the PD servo."""
    n = len(T)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [np.zeros((n, n)), -np.diag(1 / T)]])
    B = np.vstack([np.zeros((n, n)), np.diag(1 / T)])
    h = plant.time_step()
    M = expm(np.block([[A, B], [np.zeros((n, 3 * n))]]) * h)
    lag = builder.AddSystem(LinearSystem(M[:2 * n, :2 * n], M[:2 * n, 2 * n:], np.eye(2 * n),
                                         np.zeros((2 * n, n)), h))
    builder.Connect(lag.get_output_port(), plant.get_desired_state_input_port(instance))
    return lag


def test_planar_three_link_reaches_cartesian_target():
    builder = DiagramBuilder()
    plant, instance = _planar_three_link(builder)
    T = np.array([0.02, 0.03, 0.04])
    q0 = np.array([0.3, -0.9, -0.8])
    lag = _lag_loop(builder, plant, instance, T, q0)
    cfg = ModifiedHybridController(task_directions=["x", "z"])
    target = [0.03, 0.0, -0.04]
    systems = AddHybridController(
        builder=builder, plant=plant, model_instance=instance, controller_config=cfg,
        switch_config=None, reference_config=CartesianApproach(
            direction=target, speed_m_per_s=0.1, distance_m=float(np.linalg.norm(target))),
        time_constants_s=T, q0=q0)
    zero_wrench = builder.AddSystem(ConstantVectorSource(np.zeros(6)))
    ConnectHybridController(builder=builder, systems=systems,
                            estimated_state=plant.get_state_output_port(instance),
                            F_TCP_W_measured=zero_wrench.get_output_port(),
                            velocity_command=lag.get_input_port())
    diagram = builder.Build()
    root = diagram.CreateDefaultContext()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(root), instance, q0)
    lag.GetMyMutableContextFromRoot(root).SetDiscreteState(np.concatenate([q0, np.zeros(3)]))
    Simulator(diagram, root).AdvanceTo(2.5)
    ctx = plant.GetMyContextFromRoot(root)
    p = plant.GetFrameByName("tcp").CalcPoseInWorld(ctx).translation()
    np.testing.assert_allclose(p, systems.X_WT0.translation() + target, atol=1e-4)
    assert systems.controller.position_gain == pytest.approx(0.25 / T)


# --------------------------------------------------------------------------
# Contact switch timing (open loop)


def test_switch_selection_seen_by_controller_at_the_same_sample():
    """A force ramp |f_z| = 2 t N crosses 0.3 N at 0.15 s; the first sample above it is
    0.16 s. The switch latches at 0.16 and the controller's command computed at 0.16
    already uses S_z = 1."""
    builder = DiagramBuilder()
    plant, instance = _planar_three_link(None)
    ramp = PiecewisePolynomial.FirstOrderHold([0.0, 1.0], np.array(
        [[0, 0], [0, 0], [0, 0], [0, 0], [0, 0], [0.0, -2.0]], dtype=float))
    force = builder.AddSystem(TrajectorySource(ramp))
    cfg = ModifiedHybridController(task_directions=["x", "z"], force_deadband_N=0.0)
    q0 = np.array([0.3, -0.9, -0.8])
    systems = AddHybridController(builder=builder, plant=plant, model_instance=instance,
                                  controller_config=cfg, switch_config=ContactSwitchConfig(),
                                  reference_config=None, time_constants_s=[0.03] * 3, q0=q0)
    state = builder.AddSystem(ConstantVectorSource(np.concatenate([q0, np.zeros(3)])))
    builder.Connect(state.get_output_port(), systems.controller.GetInputPort("estimated_state"))
    builder.Connect(force.get_output_port(), systems.controller.GetInputPort("F_TCP_W_measured"))
    builder.Connect(force.get_output_port(), systems.switch.GetInputPort("F_TCP_W_measured"))
    diagram = builder.Build()
    sim = Simulator(diagram)
    root = sim.get_context()
    sim.AdvanceTo(0.121)
    assert np.isnan(systems.switch.latched_switch_time(root))
    sim.AdvanceTo(0.161)
    assert systems.switch.latched_switch_time(root) == pytest.approx(0.16)
    command = systems.controller.GetOutputPort("velocity_command").Eval(
        systems.controller.GetMyContextFromRoot(root))
    _, J = systems.controller.tcp_kinematics(q0)
    expected = laws.modified_velocity_command(
        jacobian=J, pose_error=np.zeros(2), force_measured=[0.0, -0.32], force_desired=[0.0, 0.0],
        joint_velocity=np.zeros(3), selection=[0.0, 1.0], position_gain=np.full(3, 0.25 / 0.03),
        damping=[40.0, 40.0])
    np.testing.assert_allclose(command, expected, atol=1e-9)
    assert np.linalg.norm(command) > 1e-4


def test_switch_outputs_follow_input_before_latching():
    switch = ContactSwitch(ContactSwitchConfig(desired_force=[-2.0], release_threshold_N=0.1,
                                               return_to_position_after_s=0.1), period_s=0.04)
    ctx = switch.CreateDefaultContext()
    port = switch.GetInputPort("F_TCP_W_measured")
    port.FixValue(ctx, np.zeros(6))
    assert switch.GetOutputPort("mode").Eval(ctx)[0] == 0.0
    assert np.isnan(switch.GetOutputPort("switch_time").Eval(ctx)[0])
    ctx.SetTime(0.08)
    port.FixValue(ctx, [0, 0, 0, 0, 0, -0.5])
    np.testing.assert_array_equal(switch.GetOutputPort("selection").Eval(ctx), Z_ONLY)
    np.testing.assert_array_equal(switch.GetOutputPort("F_TCP_W_desired").Eval(ctx), -2.0 * Z_ONLY)
    assert switch.GetOutputPort("switch_time").Eval(ctx)[0] == 0.08
    assert np.isnan(switch.latched_switch_time(ctx))  # not latched yet
    ctx.SetDiscreteState(switch.EvalUniquePeriodicDiscreteUpdate(ctx))  # both state groups
    assert switch.latched_switch_time(ctx) == 0.08
    np.testing.assert_array_equal(switch.latched_selection(ctx), Z_ONLY)


# --------------------------------------------------------------------------
# Reference


def test_cartesian_approach_reference():
    X0 = RigidTransform(pose_rotation(0.4), [0.3, -0.2, 0.2])
    cfg = CartesianApproach(direction=[0, 0, -2.0], speed_m_per_s=0.02, distance_m=0.03,
                            start_delay_s=0.5, start_offset_m=[0.01, 0, 0])
    ref = CartesianApproachReference(cfg, X0)
    ctx = ref.CreateDefaultContext()
    quat = pose_vector_from_transform(X0)[:4]
    start = np.array([0.31, -0.2, 0.2])
    for t, s, v in ((0.0, 0.0, 0.0), (0.4999, 0.0, 0.0), (1.0, 0.01, 0.02), (2.0001, 0.03, 0.0),
                    (9.0, 0.03, 0.0)):
        ctx.SetTime(t)
        X = ref.GetOutputPort("X_WT_desired").Eval(ctx)
        V = ref.GetOutputPort("V_WT_desired").Eval(ctx)
        np.testing.assert_allclose(X[:4], quat, atol=1e-15)
        np.testing.assert_allclose(X[4:], start + [0, 0, -s], atol=1e-15)
        np.testing.assert_allclose(V, [0, 0, 0, 0, 0, -v], atol=1e-15)
    # The Python evaluation for post-processing agrees with the simulated one,
    # also at the break instants.
    for t in (0.0, 0.5, 1.0, 2.0, 2.5):
        ctx.SetTime(t)
        p, v = ref.position_at(t)
        np.testing.assert_allclose(ref.GetOutputPort("X_WT_desired").Eval(ctx)[4:], p, atol=1e-15)
        np.testing.assert_allclose(ref.GetOutputPort("V_WT_desired").Eval(ctx)[3:], v, atol=1e-15)


def pose_rotation(angle):
    from pydrake.math import RotationMatrix
    return RotationMatrix.MakeXRotation(np.pi) @ RotationMatrix.MakeZRotation(angle)


# --------------------------------------------------------------------------
# Cost of the update


class _CountingPort:
    """Stands in for an input port of the controller and counts its evaluations."""

    def __init__(self, port):
        self.port = port
        self.evaluations = 0

    def Eval(self, context):
        self.evaluations += 1
        return self.port.Eval(context)


@pytest.mark.parametrize("feedforward", [False, True])
def test_update_reads_each_input_once_and_recomputes_per_sample(feedforward):
    """What the update's cost rests on, without timing (benchmarks/bench_per_call.py
    prices it: ``controller_update_mixed_posture_null_space``): every nudged
    evaluation runs the update body once (the cache is not what is measured), reads
    each input port once (V_WT_desired only with feed-forward), computes the
    kinematics once, and gives compute_command's value on the same inputs."""
    plant, instance = finalized_yumi_plant(0.001)
    controller = HybridForceMotionController(
        plant, ModifiedHybridController(null_space=PostureNullSpace(),
                                        feedforward_reference_velocity=feedforward),
        model_instance=instance, time_constants_s=[0.03] * 7, q_rest=YUMI_HOME_Q)
    ctx = controller.CreateDefaultContext()
    X0, _ = controller.tcp_kinematics(YUMI_HOME_Q)
    inputs = {"estimated_state": np.concatenate([YUMI_HOME_Q + 0.01, np.full(7, 0.1)]),
              "X_WT_desired": pose_vector_from_transform(X0),
              "V_WT_desired": np.array([0.0, 0.0, 0.0, 0.01, 0.0, -0.02]),
              "F_TCP_W_measured": -2.0 * Z_ONLY, "selection": Z_ONLY,
              "F_TCP_W_desired": np.zeros(6)}
    for name, value in inputs.items():
        controller.GetInputPort(name).FixValue(ctx, value)
    attributes = {"estimated_state": "_state_port", "X_WT_desired": "_X_desired_port",
                  "V_WT_desired": "_V_desired_port", "F_TCP_W_measured": "_F_measured_port",
                  "selection": "_selection_port", "F_TCP_W_desired": "_F_desired_port"}
    counters = {}
    for name, attribute in attributes.items():
        counters[name] = _CountingPort(getattr(controller, attribute))
        setattr(controller, attribute, counters[name])
    kinematics_calls = [0]
    original_kinematics = controller.tcp_kinematics

    def counted_kinematics(q):
        kinematics_calls[0] += 1
        return original_kinematics(q)

    controller.tcp_kinematics = counted_kinematics
    samples = 5
    for k in range(1, samples + 1):
        ctx.SetTime(k * 1e-6)  # invalidates the cached update, so each call recomputes it
        command = np.asarray(controller.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector(0)
                             .get_value()).copy()
    assert kinematics_calls[0] == samples
    for name, counter in counters.items():
        expected = samples if (name != "V_WT_desired" or feedforward) else 0
        assert counter.evaluations == expected, name
    x = inputs["estimated_state"]
    direct = controller.compute_command(
        x[:7], x[7:], inputs["X_WT_desired"], inputs["V_WT_desired"],
        inputs["F_TCP_W_measured"], inputs["selection"], inputs["F_TCP_W_desired"])
    np.testing.assert_array_equal(command, direct)
    assert np.all(np.isfinite(command)) and np.any(command != 0.0)


# --------------------------------------------------------------------------
# Bad input


def _yumi_plant():
    return finalized_yumi_plant(0.001)


@pytest.mark.parametrize("make, error, fragments", [
    (lambda: ModifiedHybridController(tcp_frame="nope"), ConfigError,
     ["controller.tcp_frame", "'nope'", "tcp", "world"]),
    (lambda: ModifiedHybridController(task_frame="nope"), ConfigError,
     ["controller.task_frame", "'nope'", "['world']"]),
    # A frame that exists is refused too: the task rows are W's (the only task frame).
    (lambda: ModifiedHybridController(task_frame="tcp"), ConfigError,
     ["controller.task_frame", "'tcp'", "['world']"]),
    (lambda: ModifiedHybridController(task_directions=["x", "w"]), ConfigError,
     ["controller.task_directions", "'w'", "'rx'"]),
    (lambda: ModifiedHybridController(position_gain_per_s=[1.0] * 6 + [0.0]), ConfigError,
     ["controller.position_gain_per_s", "> 0"]),
    (lambda: ModifiedHybridController(position_gain_per_s=[1.0] * 6), DimensionError,
     ["controller.position_gain_per_s", "(7,)", "(6,)"]),
    (lambda: ModifiedHybridController(damping_N_s_per_m=[40.0, 0.0, 40.0]), ConfigError,
     ["controller.damping_N_s_per_m", "> 0"]),
    (lambda: ModifiedHybridController(damping_N_s_per_m=[40.0]), DimensionError,
     ["controller.damping_N_s_per_m", "3 entries"]),
    (lambda: ModifiedHybridController(velocity_feedback_linear=[0, 0, -1.0]), ConfigError,
     ["controller.velocity_feedback_linear", ">= 0"]),
    (lambda: ModifiedHybridController(period_s=0.0), ConfigError, ["controller.period_s", "> 0"]),
    (lambda: ModifiedHybridController(null_space=PostureNullSpace(q_rest_rad=[0.0] * 3)),
     DimensionError, ["q_rest_rad", "(7,)"]),
    (lambda: ClassicalHybridController(force_deadband_N=-0.1), ConfigError,
     ["controller.force_deadband_N", ">= 0"]),
])
def test_bad_controller_config(make, error, fragments):
    plant, instance = _yumi_plant()
    with pytest.raises(error) as info:
        HybridForceMotionController(plant, make(), model_instance=instance,
                                    time_constants_s=[0.03] * 7)
    for fragment in fragments:
        assert fragment in str(info.value)


def test_bad_controller_construction():
    plant, instance = _yumi_plant()
    with pytest.raises(ConfigError, match="time_constants_s"):
        HybridForceMotionController(plant, ModifiedHybridController(), model_instance=instance)
    with pytest.raises(DimensionError, match=r"time_constants_s must have shape \(7,\)"):
        HybridForceMotionController(plant, ModifiedHybridController(), model_instance=instance,
                                    time_constants_s=[0.03] * 6)
    with pytest.raises(ConfigError, match="ModifiedHybridController or ClassicalHybridController"):
        HybridForceMotionController(plant, ContactSwitchConfig(), model_instance=instance)
    unfinalized = MultibodyPlant(0.001)
    with pytest.raises(ConfigError, match="finalized"):
        HybridForceMotionController(unfinalized, ModifiedHybridController())
    controller = HybridForceMotionController(plant, ModifiedHybridController(),
                                             model_instance=instance, time_constants_s=[0.03] * 7)
    with pytest.raises(ConfigError, match="selection.*0.5"):
        X0, _ = controller.tcp_kinematics(YUMI_HOME_Q)
        controller.compute_command(YUMI_HOME_Q, np.zeros(7), pose_vector_from_transform(X0),
                                   np.zeros(6), np.zeros(6), [0, 0, 0, 0, 0, 0.5], np.zeros(6))


@pytest.mark.parametrize("config, fragments", [
    (ContactSwitchConfig(directions=["up"]), ["contact_switch.directions", "'up'", "'z'"]),
    (ContactSwitchConfig(threshold_N=0.0), ["contact_switch.threshold_N", "> 0"]),
    (ContactSwitchConfig(release_threshold_N=0.5), ["release_threshold_N", "0 < release <= threshold_N"]),
    (ContactSwitchConfig(return_to_position_after_s=-1.0), ["return_to_position_after_s"]),
])
def test_bad_switch_config(config, fragments):
    with pytest.raises(ConfigError) as info:
        ContactSwitch(config, period_s=0.04)
    for fragment in fragments:
        assert fragment in str(info.value)
    with pytest.raises(DimensionError, match="desired_force.*one value per direction"):
        ContactSwitch(ContactSwitchConfig(desired_force=[0.0, 1.0]), period_s=0.04)
    with pytest.raises(ConfigError, match="reference.direction.*non-zero"):
        CartesianApproachReference(CartesianApproach(direction=[0, 0, 0]), RigidTransform())


def test_contact_switch_computes_its_transition_once_per_context():
    from unittest import mock

    from hybrid_systems.config import ContactSwitchConfig
    from hybrid_systems.control import laws as switch_laws
    switch = ContactSwitch(ContactSwitchConfig(directions=["z"]), period_s=0.04)
    context = switch.CreateDefaultContext()
    force = switch.GetInputPort("F_TCP_W_measured")
    force.FixValue(context, np.array([0, 0, 0, 0, 0, -0.5]))
    names = ["selection", "F_TCP_W_desired", "mode", "switch_time"]
    with mock.patch.object(switch_laws, "contact_switch_transition",
                           wraps=switch_laws.contact_switch_transition) as transition:
        values = [switch.GetOutputPort(name).Eval(context).copy() for name in names]
        latched = switch.EvalUniquePeriodicDiscreteUpdate(context)
        assert transition.call_count == 1  # four outputs and the latch share it
        assert values[0][5] == 1.0 and latched.get_vector(0).get_value()[5] == 1.0
        # A new input, time or state is a new transition.
        force.FixValue(context, np.array([0, 0, 0, 0, 0, -0.1]))
        assert switch.GetOutputPort("selection").Eval(context)[5] == 0.0
        context.SetTime(0.04)
        switch.GetOutputPort("selection").Eval(context)
        context.SetDiscreteState(0, np.eye(6)[5])
        # Held force control stays on (no return to position control configured).
        assert switch.GetOutputPort("selection").Eval(context)[5] == 1.0
        assert transition.call_count == 4
