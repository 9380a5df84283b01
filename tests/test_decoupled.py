"""The decoupled hybrid law (hybrid_systems/control/decoupled.py, docs/decoupled_controller.md).

Hand checks of the law (J_p times the force correction is 0, the block
pseudo-inverse identity with J^+ S, the free-motion identity with the modified
law, damping near a singularity of J_f N_p), of the closed loop (triangular
structure, force poles equal to the 1-D design with equal T_VR), and of the
Drake system against the analysis model (finite-difference linearization of
the LeafSystem's command at a YuMi posture, with Drake's kinematics).
"""

import numpy as np
import pytest

from hybrid_systems import config as cfg
from hybrid_systems.analysis.design import (design_force_damping, discrete_damping_for_ratio_1d,
                                            reduced_force_model, sampled_force_poles_1d)
from hybrid_systems.analysis.full_loop import full_loop
from hybrid_systems.analysis.plant_kinematics import plant_kinematics
from hybrid_systems.control import laws
from hybrid_systems.control.decoupled import (decoupled_force_inverse, decoupled_velocity_command,
                                              position_null_space_projector)
from hybrid_systems.errors import ConfigError
from hybrid_systems.schema.common import UNEQUAL_T_VR_SPREAD_S
from hybrid_systems.serial_arm import yumi_right_arm_config

TASK = ["rx", "ry", "rz", "x", "y", "z"]
T, TS = 0.03, 0.04
K_E = 1000.0 * 1e5 / (1000.0 + 1e5)
SEL_Z = np.array([0, 0, 0, 0, 0, 1.0])


@pytest.fixture(scope="module")
def yumi():
    return plant_kinematics(yumi_right_arm_config())


def _random_case(rng, m=6, n=7):
    J = rng.normal(size=(m, n))
    return dict(jacobian=J, pose_error=rng.normal(size=m), force_measured=rng.normal(size=m),
                force_desired=rng.normal(size=m), joint_velocity=rng.normal(size=n),
                position_gain=rng.uniform(2, 12, size=n), damping=rng.uniform(5, 200, size=m))


def _force_part(case, selection, **kw):
    """The command minus its position part (x_e = 0): the force correction alone."""
    args = dict(case, pose_error=np.zeros(len(selection)), selection=selection)
    args.update(kw)
    return decoupled_velocity_command(**args)


@pytest.mark.parametrize("selection", [SEL_Z, np.array([0, 0, 0, 1.0, 0, 1.0]),
                                       np.array([1.0, 1, 0, 0, 0, 1])])
def test_position_rows_do_not_see_the_force_correction(selection):
    rng = np.random.default_rng(3)
    for _ in range(20):
        case = _random_case(rng)
        J = case["jacobian"]
        P = rng.uniform(0, 1, 6)
        u = _force_part(case, selection, velocity_feedback=P)
        J_p, J_f = J[selection == 0], J[selection == 1]
        assert np.abs(J_p @ u).max() < 1e-12 * max(1.0, np.abs(u).max())
        # The force rows get exactly D^-1 f_e - P J q' (J full row rank, undamped).
        v = (case["force_desired"] - case["force_measured"]) / case["damping"] \
            - P * (J @ case["joint_velocity"])
        np.testing.assert_allclose(J_f @ u, v[selection == 1], rtol=1e-10, atol=1e-12)


def test_force_rows_get_the_force_law_exactly():
    rng = np.random.default_rng(4)
    case = _random_case(rng)
    u = _force_part(case, SEL_Z)
    f_e = (case["force_desired"] - case["force_measured"]) / case["damping"]
    assert (case["jacobian"][5] @ u) == pytest.approx(f_e[5], rel=1e-12)


def test_hand_calculation_three_joints():
    """J = [[1, 0, 0], [1, 1, 0]] (row 0 position, row 1 force), by hand:
    N_p = diag(0, 1, 1), J_f N_p = [0, 1, 0], (J_f N_p)^+ = [0, 1, 0]^T."""
    J = np.array([[1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    np.testing.assert_allclose(position_null_space_projector(J[:1]), np.diag([0.0, 1.0, 1.0]))
    F, info = decoupled_force_inverse(J[1:], J[:1])
    np.testing.assert_allclose(F, [[0.0], [1.0], [0.0]], atol=1e-15)
    u = decoupled_velocity_command(jacobian=J, pose_error=[0.1, 0.0], force_measured=[0.0, 2.0],
                                   force_desired=[0.0, 0.0], joint_velocity=np.zeros(3),
                                   selection=[0.0, 1.0], position_gain=[2.0, 3.0, 4.0],
                                   damping=[1.0, 10.0])
    # K_P J_p^+ x_e = [2 * 0.1, 0, 0]; force: (J_f N_p)^+ (-2 / 10) = [0, -0.2, 0].
    np.testing.assert_allclose(u, [0.2, -0.2, 0.0], atol=1e-15)
    # The modified law moves joint 0 too (J_f^+ = [0.5, 0.5, 0]^T): row 0 sees -0.1.
    v = laws.modified_velocity_command(jacobian=J, pose_error=[0.0, 0.0],
                                       force_measured=[0.0, 2.0], force_desired=[0.0, 0.0],
                                       joint_velocity=np.zeros(3), selection=[0.0, 1.0],
                                       position_gain=[2.0, 3.0, 4.0], damping=[1.0, 10.0])
    assert J[0] @ v == pytest.approx(-0.1)


def test_force_correction_equals_the_classical_J_plus_S():
    """Block pseudo-inverse: the force columns of J^+ are (J_f N_p)^+ (J full row rank)."""
    rng = np.random.default_rng(5)
    for _ in range(10):
        J = rng.normal(size=(6, 7))
        J_plus = np.linalg.pinv(J)
        F, _ = decoupled_force_inverse(J[[3, 5]], J[[0, 1, 2, 4]])
        np.testing.assert_allclose(F, J_plus[:, [3, 5]], atol=1e-10)


def test_free_motion_and_all_force_rows_are_the_modified_law():
    rng = np.random.default_rng(6)
    case = _random_case(rng)
    zeta = rng.normal(size=7)
    for selection in (np.zeros(6), np.ones(6)):
        args = dict(case, selection=selection, null_space_vector=zeta,
                    velocity_feedback=np.full(6, 0.3), deadband=np.full(6, 0.1))
        np.testing.assert_array_equal(decoupled_velocity_command(**args),
                                      laws.modified_velocity_command(**args))
    # Mixed selection: the position part is the modified one's (force error 0, P = 0).
    args = dict(case, selection=SEL_Z, force_measured=case["force_desired"])
    np.testing.assert_allclose(decoupled_velocity_command(**args),
                               laws.modified_velocity_command(**args), atol=1e-13)


def test_null_space_term_moves_no_task_row():
    rng = np.random.default_rng(7)
    case = _random_case(rng)
    base = dict(case, selection=SEL_Z)
    with_zeta = decoupled_velocity_command(**base, null_space_vector=rng.normal(size=7))
    without = decoupled_velocity_command(**base)
    assert np.abs(case["jacobian"] @ (with_zeta - without)).max() < 1e-12


def test_deadband_on_the_force_rows():
    rng = np.random.default_rng(8)
    case = _random_case(rng)
    case["force_desired"] = np.zeros(6)
    case["force_measured"] = np.array([0, 0, 0, 0, 0, 0.25])
    u = _force_part(case, SEL_Z, deadband=np.full(6, 0.3))
    assert np.abs(u).max() == 0.0                    # inside the band: no correction
    case["force_measured"] = np.array([0, 0, 0, 0, 0, 1.3])
    u = _force_part(case, SEL_Z, deadband=np.full(6, 0.3))
    assert case["jacobian"][5] @ u == pytest.approx(-1.0 / case["damping"][5], rel=1e-12)


def test_damping_near_a_singularity_of_J_f_N_p_keeps_the_decoupling():
    """J_f approaching the row space of J_p: sigma = |J_f N_p| -> 0. Undamped the
    command grows like 1/sigma; damped it stays below 1/(2 lambda) per unit input, the
    force-row gain is sigma^2 / (sigma^2 + lambda^2), and J_p u stays 0."""
    J_p = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    for eps in (1e-1, 1e-3, 1e-6):
        J_f = np.array([[1.0, 1.0, eps]])
        F, info = decoupled_force_inverse(J_f, J_p, 0.02, 0.02)
        sigma = eps
        lam = 0.02 * (1 - sigma / 0.02) if sigma < 0.02 else 0.0
        assert info.singular_values[0] == pytest.approx(sigma, rel=1e-9)
        assert info.damping == pytest.approx(lam, rel=1e-9)
        assert np.abs(J_p @ F).max() < 1e-15
        gain = (J_f @ F).item()
        assert gain == pytest.approx(sigma ** 2 / (sigma ** 2 + lam ** 2), rel=1e-9)
        assert np.linalg.norm(F) <= (1.0 / (2 * lam) if lam > 0 else 1.0 / sigma) * (1 + 1e-12)
    F0, _ = decoupled_force_inverse(np.array([[1.0, 1.0, 1e-6]]), J_p)
    assert np.linalg.norm(F0) == pytest.approx(1e6, rel=1e-6)


# ------------------------------------------------------------------ closed loop


def _design(J, t, force_map):
    return design_force_damping(J=J, time_constants_s=t, stiffness_N_per_m=K_E,
                                damping_ratio=1.0, velocity_feedback=0.0, force_directions=["z"],
                                task_directions=TASK, period_s=TS, force_map=force_map)


def test_equal_joints_force_poles_are_the_1d_design_and_the_loop_is_triangular(yumi):
    kin, info = yumi
    rng = np.random.default_rng(9)
    postures = [info.home_q] + list(kin.random_postures(5, seed=11))
    for q in postures:
        J = kin.tcp_jacobian(q)
        if np.linalg.svd(J, compute_uv=False)[-1] < 0.03:
            continue
        t = np.full(7, T)
        design = _design(J, t, "decoupled")
        D = design.D_N_s_per_m[0]
        assert design.equivalent_time_constants_s[0] == pytest.approx(T, rel=1e-12)
        assert D == pytest.approx(discrete_damping_for_ratio_1d(K_E, T, 1.0, 0.0, TS), rel=1e-10)
        loop = full_loop(J, time_constants_s=t, force_directions=["z"], task_directions=TASK,
                         damping=D, stiffness_N_per_m=K_E, position_gain_per_s=0.25 / T,
                         variant="decoupled", period_s=TS)
        # Spectrum = the 1-D force pair + the position loop's 5 pairs (no coupling pole).
        z_force = sampled_force_poles_1d(K_E, T, D, 0.0, TS)
        z_pos = sampled_force_poles_1d(0.25 / T, T, 1.0, 0.0, TS)  # T s^2 + s + k, sampled
        expected = np.concatenate([z_force, np.tile(z_pos, 5)])
        got = loop.discrete_poles
        cost = np.abs(np.sort_complex(got)[:, None] - expected[None, :])
        from scipy.optimize import linear_sum_assignment
        r, c = linear_sum_assignment(cost)
        assert cost[r, c].max() < 2e-4        # a double pole splits by O(sqrt(eps))
        # Triangular in task coordinates: position rows never see the force state.
        L = loop.feedback
        n = 7
        J_f = J[5:6]
        J_p = J[:5]
        # d(J_p q'_r)/d(force displacement) = 0: L_q's response to J_f^+ (force row motion).
        probe = np.linalg.pinv(J)[:, 5]                 # moves row z only
        assert np.abs(J_p @ (L[:, :n] @ probe)).max() < 1e-9 * np.abs(L).max()
        assert rng is not None and J_f.shape == (1, 7)


def test_modified_loop_has_the_coupling_pole_the_decoupled_does_not(yumi):
    kin, info = yumi
    J = kin.tcp_jacobian(info.home_q)
    t = np.full(7, T)
    D = _design(J, t, "decoupled").D_N_s_per_m[0]
    kw = dict(time_constants_s=t, force_directions=["z"], task_directions=TASK, damping=D,
              stiffness_N_per_m=K_E, position_gain_per_s=0.25 / T, period_s=TS)
    modified = full_loop(J, variant="modified", **kw)
    decoupled = full_loop(J, variant="decoupled", **kw)
    assert modified.discrete_decay_rate_per_s == pytest.approx(1.414, abs=2e-3)
    one_d = -np.log(np.abs(sampled_force_poles_1d(K_E, T, D, 0.0, TS)).max()) / TS
    # Decoupled: the slowest pole is the position loop's own (K_P, T_VR), faster than 12 1/s.
    assert decoupled.discrete_decay_rate_per_s > 12.0
    assert one_d == pytest.approx(13.724, abs=1e-3)


def test_unequal_joints_design_uses_the_decoupled_force_map(yumi):
    kin, info = yumi
    J = kin.tcp_jacobian(info.home_q)
    t = np.array(UNEQUAL_T_VR_SPREAD_S)
    F, _ = decoupled_force_inverse(J[5:], J[:5])
    a = float((J[5] * t) @ F[:, 0])
    assert reduced_force_model(J[5:], t, J[:5])[0, 0] == pytest.approx(a, rel=1e-12)
    # A weighted mean of the T_i with weights J_fi F_i summing to 1 (not all positive).
    assert float(J[5] @ F[:, 0]) == pytest.approx(1.0, rel=1e-12)
    design = _design(J, t, "decoupled")
    assert design.equivalent_time_constants_s[0] == pytest.approx(a, rel=1e-12)
    with pytest.raises(ConfigError):
        _design(J, t, "bogus")


# ------------------------------------------------------------------ the Drake system


def _controller(force_pinv_threshold=0.0):
    from hybrid_systems.control.decoupled import DecoupledForceMotionController
    from rigs import finalized_yumi_plant

    plant, instance = finalized_yumi_plant(0.0)
    config = cfg.DecoupledHybridController(
        damping_N_s_per_m=[40.0, 40.0, 163.4], force_deadband_N=0.0, torque_deadband_N_m=0.0,
        pseudo_inverse=cfg.PseudoInverseConfig(damping=0.0, manipulability_threshold=0.0),
        force_pseudo_inverse=cfg.PseudoInverseConfig(damping=0.0,
                                                     manipulability_threshold=force_pinv_threshold),
        velocity_feedback_linear=[0.0, 0.0, 0.4])
    return DecoupledForceMotionController(plant, config, model_instance=instance,
                                          time_constants_s=list(UNEQUAL_T_VR_SPREAD_S))


def test_leaf_system_linearization_equals_the_analysis_feedback(yumi):
    """d q'_r / d[q, q'] of the LeafSystem (Drake kinematics, f = K_e J_f dq read through the
    force port) by central differences equals -L of full_loop(variant='decoupled')."""
    kin, info = yumi
    controller = _controller()
    q0 = np.asarray(info.home_q, dtype=float)
    X0, J = controller.tcp_kinematics(q0)
    quat = X0.rotation().ToQuaternion().wxyz()
    X_d = np.concatenate([quat, X0.translation()])
    t = np.array(UNEQUAL_T_VR_SPREAD_S)
    kp = 0.25 / t

    def command(x):
        dq, v = x[:7], x[7:]
        _, Jq = controller.tcp_kinematics(q0 + dq)
        f = np.zeros(6)
        f[5] = K_E * (J[5] @ dq)              # the linear contact of the model
        return controller.compute_command(q0 + dq, v, X_d, np.zeros(6), f, SEL_Z, np.zeros(6))

    h = 1e-6
    M = np.empty((7, 14))
    for j in range(14):
        e = np.zeros(14)
        e[j] = h
        M[:, j] = (command(e) - command(-e)) / (2 * h)
    loop = full_loop(J, time_constants_s=t, force_directions=["z"], task_directions=TASK,
                     damping=163.4, stiffness_N_per_m=K_E, position_gain_per_s=kp,
                     velocity_feedback=0.4, variant="decoupled", period_s=TS)
    np.testing.assert_allclose(M, -loop.feedback, atol=2e-6 * np.abs(loop.feedback).max())
    assert controller.position_gain == pytest.approx(kp)
    # With no force row selected the system's command is the modified law's.
    free = controller.compute_command(q0 + 1e-3, np.zeros(7), X_d, np.zeros(6), np.zeros(6),
                                      np.zeros(6), np.zeros(6))
    _, Jq = controller.tcp_kinematics(q0 + 1e-3)
    x_e = controller._task_sample(q0 + 1e-3, np.zeros(7), X_d, None, np.zeros(6), np.zeros(6),
                                  np.zeros(6))[1]
    expected = laws.modified_velocity_command(
        jacobian=Jq, pose_error=x_e, force_measured=np.zeros(6), force_desired=np.zeros(6),
        joint_velocity=np.zeros(7), selection=np.zeros(6), position_gain=kp,
        damping=np.array([4.0, 4.0, 4.0, 40.0, 40.0, 163.4]))
    np.testing.assert_array_equal(free, expected)


def test_bad_config_names_the_field():
    from hybrid_systems.control.decoupled import DecoupledForceMotionController
    from rigs import finalized_yumi_plant

    plant, instance = finalized_yumi_plant(0.0)
    bad = cfg.DecoupledHybridController(
        force_pseudo_inverse=cfg.PseudoInverseConfig(damping=-1.0))
    with pytest.raises(ConfigError, match="controller.force_pseudo_inverse.damping"):
        DecoupledForceMotionController(plant, bad, model_instance=instance,
                                       time_constants_s=[0.03] * 7)
    with pytest.raises(ConfigError, match="controller"):
        DecoupledForceMotionController(plant, cfg.ModifiedHybridController(),
                                       model_instance=instance, time_constants_s=[0.03] * 7)


def test_station_free_motion_map_of_the_decoupled_tag_is_eq_13_where_classical_is_unstable():
    """Finite-difference Jacobian of the REAL station over one period (the Drake diagram:
    SAP plant, velocity loop, the decoupled LeafSystem) at the posture and per-joint gains
    where the classical scheme is unstable: it matches the modified scheme's eq. (13) model."""
    from pathlib import Path
    from hybrid_systems.analysis.crosscheck import finite_difference_sampled_map
    from hybrid_systems.scenario import load_scenario

    path = Path(__file__).resolve().parents[1] / "scenarios" / \
        "instability_yumi_z_critical_per_joint.yaml"
    s = load_scenario(path, "yumi_right_instability_z_critical_per_joint_modified")[0]
    template = s.controller
    s.controller = cfg.DecoupledHybridController(
        period_s=template.period_s, task_directions=list(template.task_directions),
        position_gain_per_s=list(template.position_gain_per_s))
    check = finite_difference_sampled_map(s)
    assert check.variant == "decoupled"
    assert check.max_difference_to_implemented < 2e-3
    assert check.max_difference_to_analysis < 1e-2
    assert abs(check.finite_difference_leading_pole) < 0.7       # stable (classical: > 1.05)


def test_scenario_validation_names_the_decoupled_fields():
    from pathlib import Path
    from hybrid_systems.errors import ScenarioError
    from hybrid_systems.scenario import load_scenario

    path = Path(__file__).resolve().parents[1] / "scenarios" / "fig5_designed.yaml"
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, "fig5_designed", scenario_text=(
            "{controller: !DecoupledHybridController {period_s: 0.04, "
            "force_pseudo_inverse: {damping: -1.0}, velocity_feedback_linear: [0, 0, -2]}}"))
    text = str(info.value)
    assert "controller.force_pseudo_inverse.damping" in text
    assert "controller.velocity_feedback_linear[2]" in text
    s = load_scenario(path, "fig5_designed",
                      scenario_text="{controller: !DecoupledHybridController {period_s: 0.04}}")[0]
    assert isinstance(s.controller, cfg.DecoupledHybridController)


def test_resolve_designs_the_decoupled_force_row_with_the_1d_rule():
    """Equal T_VR: the designed D of a decoupled Fig. 5 scenario is the 1-D sampled design
    (163.42 N s/m, as the modified scheme's: A = T in both)."""
    from pathlib import Path
    from hybrid_systems.resolve import resolve_scenario
    from hybrid_systems.scenario import load_scenario

    path = Path(__file__).resolve().parents[1] / "scenarios" / "fig5_designed.yaml"
    s = load_scenario(path, "fig5_designed",
                      scenario_text="{controller: !DecoupledHybridController {period_s: 0.04}}")[0]
    r = resolve_scenario(s, path.parent)
    assert r.variant == "decoupled"
    D = r.scenario.controller.damping_N_s_per_m[2]
    assert D == pytest.approx(discrete_damping_for_ratio_1d(K_E,
                                                           T, 1.0, 0.0, TS), rel=1e-9)
    assert D == pytest.approx(163.419, abs=1e-3)


# ------------------------------------------------------------------ gain-weighted position part


def test_gain_weighted_position_part_is_isotropic_and_reduces_to_the_joint_one():
    rng = np.random.default_rng(12)
    case = _random_case(rng)
    J = case["jacobian"]
    x_e = case["pose_error"]
    args = dict(case, force_measured=case["force_desired"], selection=SEL_Z)
    u = decoupled_velocity_command(**args, cartesian_gain=7.0)
    # S_perp J q'_r = k_bar x_e (by hand: W J_p^T (J_p W J_p^T)^-1 k_bar x_e).
    np.testing.assert_allclose(J[:5] @ u, 7.0 * x_e[:5], rtol=1e-10, atol=1e-12)
    W = case["position_gain"]
    by_hand = (W[:, None] * J[:5].T) @ np.linalg.solve((J[:5] * W) @ J[:5].T, 7.0 * x_e[:5])
    np.testing.assert_allclose(u, by_hand, rtol=1e-10, atol=1e-12)
    # Equal K_P = k: k_bar = k gives the joint position part, i.e. the modified law.
    equal = dict(args, position_gain=np.full(7, 7.0))
    np.testing.assert_allclose(decoupled_velocity_command(**equal, cartesian_gain=7.0),
                               decoupled_velocity_command(**equal), rtol=1e-10, atol=1e-13)
    # The force correction still moves no position row.
    full = dict(case, selection=SEL_Z)
    du = decoupled_velocity_command(**full, cartesian_gain=7.0) - u
    assert np.abs(J[:5] @ du).max() < 1e-12


def test_gain_weighted_free_motion_is_a_mechanical_system(yumi):
    """K_P^-1 G_w = k_bar J_p^T (J_p K_P J_p^T)^-1 J_p is symmetric PSD, so the free-motion
    loop is stable at every posture; checked on 500 random YuMi postures, unequal spread."""
    kin, _ = yumi
    t = np.array(UNEQUAL_T_VR_SPREAD_S)
    kp = 0.25 / t
    k_bar = float(np.exp(np.mean(np.log(kp))))
    assert k_bar == pytest.approx(0.25 / T, rel=1e-12)       # the spread is geometric about T
    for J in kin.tcp_jacobian(kin.random_postures(500, seed=4)):
        G = np.column_stack([decoupled_velocity_command(
            jacobian=J, pose_error=-J @ e, force_measured=np.zeros(6), force_desired=np.zeros(6),
            joint_velocity=np.zeros(7), selection=SEL_Z, position_gain=kp,
            damping=np.full(6, 100.0), cartesian_gain=k_bar) for e in np.eye(7)]) * -1.0
        S = G / kp[:, None]
        assert np.allclose(S, S.T, atol=1e-9 * np.abs(S).max())
        assert np.linalg.eigvalsh(0.5 * (S + S.T)).min() > -1e-9 * np.abs(S).max()
        A = np.block([[np.zeros((7, 7)), np.eye(7)], [-G / t[:, None], -np.diag(1.0 / t)]])
        s = np.sort_complex(np.linalg.eigvals(A))
        assert s.real.max() < 1e-6                              # structural zeros only
        assert np.sort(s.real)[-3] < -1.0                       # the rest strictly stable


def test_gain_weighted_config_is_validated():
    from pathlib import Path
    from hybrid_systems.errors import ScenarioError
    from hybrid_systems.scenario import load_scenario
    path = Path(__file__).resolve().parents[1] / "scenarios" / "fig5_designed.yaml"
    with pytest.raises(ScenarioError, match="controller.position_inverse"):
        load_scenario(path, "fig5_designed", scenario_text=(
            "{controller: !DecoupledHybridController {period_s: 0.04, position_inverse: cartesian}}"))


def test_the_shipped_decoupled_fig5_scenarios_settle_as_designed_and_hold_x_y(tmp_path):
    """scenarios/fig5_decoupled.yaml: one contact phase, the force settles with the designed
    pole at equal joints (0.684 s, as classical/admittance/impedance in
    docs/controller_comparison.md, against the modified scheme's 1.924 s), and the force
    correction leaves the position rows alone: x/y stay within 0.1 mm (the modified
    scheme's (SJ)^+ pushes them 1.1 mm, README)."""
    import json
    from pathlib import Path

    from hybrid_systems.runner import run_scenario
    from hybrid_systems.scenario import load_scenario

    path = Path(__file__).resolve().parents[1] / "scenarios" / "fig5_decoupled.yaml"
    scenario, name, folder = load_scenario(path, "fig5_decoupled")
    assert list(scenario.velocity_loop.time_constants_s) == [0.03] * 7
    unequal, _, _ = load_scenario(path, "fig5_decoupled_unequal")
    assert tuple(unequal.velocity_loop.time_constants_s) == UNEQUAL_T_VR_SPREAD_S
    run_scenario(scenario, name=name, out_dir=tmp_path, scenario_dir=folder, progress=False,
                 plot=False)
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["status"] == "ok"
    assert m["contact_onsets"] == 1
    assert m["force_settling_time_s"] == pytest.approx(0.684, abs=0.021)
    assert m["max_position_deviation_m"] < 1e-4
