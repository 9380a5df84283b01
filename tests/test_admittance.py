"""Admittance control at the velocity interface (compliance_laws, compliance_systems).

Laws against hand derivations, the design rule against its closed loops and
against the hybrid design of docs/gain_design.md, and closed loops on the
YuMi arm (ideal velocity loop, wrist sensor, a frictionless spring plate as
an ExternallyAppliedSpatialForce: F_z = K_e max(z_s - z_T, 0) on the tool).

The rig (``run_yumi``, ``contact_experiment``) is shared: tests/rigs.py.
"""

import math

import numpy as np
import pytest

from hybrid_systems.analysis import design as hybrid_design
from hybrid_systems.config import AdmittanceController
from hybrid_systems.control import compliance_laws as cl
from hybrid_systems.control import laws
from hybrid_systems.control.compliance_systems import AdmittanceVelocityController
from hybrid_systems.errors import ConfigError, DimensionError

from rigs import contact_experiment, finalized_yumi_plant, simulate_force_row_1d
from rigs import run_yumi_compliant as run_yumi


# --------------------------------------------------------------------------
# Laws against hand derivations

T_VR, TS, K_E = 0.03, 0.04, 1000.0


def test_mass_damper_zoh_matches_the_step_response_by_hand():
    # M e'' + B e' = F from rest: w(t) = F/B (1 - exp(-B t / M)),
    # e(t) = F/B (t - M/B (1 - exp(-B t / M))).
    M, B, F, h = 2.0, 50.0, 3.0, 0.04
    Phi, Gamma = cl.mass_damper_spring_zoh(M, B, 0.0, h)
    x = np.zeros(2)
    for k in range(1, 6):
        x = Phi @ x + Gamma * F
        t = k * h
        decay = math.exp(-B * t / M)
        assert x[1] == pytest.approx(F / B * (1 - decay), rel=1e-12)
        assert x[0] == pytest.approx(F / B * (t - M / B * (1 - decay)), rel=1e-12)
    a, g = cl.mass_damper_zoh(M, B, h)
    assert a == pytest.approx(math.exp(-B * h / M), rel=1e-15)
    assert g == pytest.approx((1 - a) / B, rel=1e-15)
    # B = 0: a free mass, w += F h / M.
    assert cl.mass_damper_zoh(M, 0.0, h) == (1.0, h / M)


def test_undamped_oscillator_zoh_is_a_rotation():
    # M = 1, K = 4, B = 0: omega = 2, Phi = [[cos, sin/2], [-2 sin, cos]] of 2 h.
    h = 0.1
    Phi, Gamma = cl.mass_damper_spring_zoh(1.0, 0.0, 4.0, h)
    c, s = math.cos(2 * h), math.sin(2 * h)
    np.testing.assert_allclose(Phi, [[c, s / 2], [-2 * s, c]], atol=1e-14)
    # Static gain: a held force F ends at F / K; one step from rest: F/K (1 - cos).
    np.testing.assert_allclose(Gamma, [(1 - c) / 4, s / 2], atol=1e-14)


def test_admittance_update_per_row_kind():
    d = cl.admittance_discretization([1.0, 1.0, 1.0], [10.0, 10.0, 10.0], [100.0, 100.0, 100.0],
                                     0.04)
    modes = cl.row_modes([True, True, False], [0, 1, 0])
    assert modes.tolist() == [cl.ROW_COMPLIANT, cl.ROW_FORCE, cl.ROW_POSITION]
    e, w = cl.admittance_update([0.01, 0.5, 0.3], [0.1, 0.2, 0.3], [0.0, 0.002, 0.0],
                                [1.0, 2.0, 3.0], modes, d)
    Phi, Gamma = cl.mass_damper_spring_zoh(1.0, 10.0, 100.0, 0.04)
    np.testing.assert_allclose([e[0], w[0]], Phi @ [0.01, 0.1] + Gamma * 1.0, rtol=1e-14)
    a, g = cl.mass_damper_zoh(1.0, 10.0, 0.04)
    assert w[1] == pytest.approx(a * 0.2 + g * 2.0, rel=1e-14)
    assert e[1] == -0.002           # bumpless: e = x - x_d = -x_e
    assert e[2] == 0.0 and w[2] == 0.0


def test_command_by_hand_on_an_identity_jacobian():
    # J = I (n = m = 3), K_P = k: q'_r = k c + v with c, v per row kind.
    k = 5.0
    modes = np.array([cl.ROW_COMPLIANT, cl.ROW_FORCE, cl.ROW_POSITION])
    q_r = cl.admittance_velocity_command(jacobian=np.eye(3), pose_error=[1.0, 2.0, 3.0],
                                         offset=[0.1, 0.2, 0.3], rate=[0.01, 0.02, 0.03],
                                         modes=modes, position_gain=np.full(3, k))
    np.testing.assert_allclose(q_r, [k * 1.1 + 0.01, 0.02, k * 3.0], rtol=1e-14)
    ff = cl.admittance_velocity_command(jacobian=np.eye(3), pose_error=[1.0, 2.0, 3.0],
                                        offset=[0.1, 0.2, 0.3], rate=[0.01, 0.02, 0.03],
                                        modes=modes, position_gain=np.full(3, k),
                                        reference_velocity=[1.0, 1.0, 1.0])
    np.testing.assert_allclose(ff - q_r, [1.0, 0.0, 1.0], rtol=1e-14)


def _random_case(seed, m=6, n=7):
    rng = np.random.default_rng(seed)
    return (rng.normal(size=(m, n)), rng.normal(size=m), rng.normal(size=m), rng.normal(size=m),
            rng.normal(size=n))


def test_remark_3_position_rows_are_the_hybrid_law_with_J_plus():
    # No force rows and no compliance: (S_perp J)^+ = J^+, the modified law with S = 0.
    J, x_e, f, f_d, qd = _random_case(1)
    kp = np.full(7, 8.0)
    modes = np.full(6, cl.ROW_POSITION)
    ours = cl.admittance_velocity_command(jacobian=J, pose_error=x_e, offset=np.zeros(6),
                                          rate=np.zeros(6), modes=modes, position_gain=kp)
    hybrid = laws.modified_velocity_command(jacobian=J, pose_error=x_e, force_measured=f,
                                            force_desired=f_d, joint_velocity=qd,
                                            selection=np.zeros(6), position_gain=kp,
                                            damping=np.full(6, 100.0))
    np.testing.assert_allclose(ours, hybrid, rtol=1e-10, atol=1e-12)


def test_force_rows_with_a_vanishing_mass_are_the_classical_hybrid_law():
    # M -> 0: w = f_e / B after one sample, and q'_r = K_P J^+ S_perp x_e + J^+ S B^-1 f_e,
    # the classical law (section 2.2) with D = B.
    J, x_e, f, f_d, qd = _random_case(2)
    selection = np.array([0, 0, 0, 0, 1.0, 1.0])
    B = np.full(6, 120.0)
    d = cl.admittance_discretization(np.full(6, 1e-9), B, np.zeros(6), 0.04)
    modes = cl.row_modes(np.zeros(6, bool), selection)
    e, w = cl.admittance_update(np.zeros(6), np.full(6, 3.0), x_e, f_d - f, modes, d)
    kp = np.full(7, 8.0)
    ours = cl.admittance_velocity_command(jacobian=J, pose_error=x_e, offset=e, rate=w,
                                          modes=modes, position_gain=kp)
    classical = laws.classical_velocity_command(jacobian=J, pose_error=x_e, force_measured=f,
                                                force_desired=f_d, selection=selection,
                                                position_gain=kp, damping=B)
    np.testing.assert_allclose(ours, classical, rtol=1e-9, atol=1e-12)


def test_cartesian_rows_decouple_with_equal_gains():
    # J J^+ = I: J q'_r = k c + v row by row.
    J, x_e, _, _, _ = _random_case(3)
    k = 8.0
    modes = np.array([0, 1, 2, 1, 2, 0])
    e, w = np.arange(6) * 0.1, np.arange(6) * 0.01
    q_r = cl.admittance_velocity_command(jacobian=J, pose_error=x_e, offset=e, rate=w,
                                         modes=modes, position_gain=np.full(7, k))
    c = np.where(modes == 2, 0.0, np.where(modes == 1, x_e + e, x_e))
    v = np.where(modes == 0, 0.0, w)
    np.testing.assert_allclose(J @ q_r, k * c + v, rtol=1e-10, atol=1e-12)


# --------------------------------------------------------------------------
# Closed loops and the design rule


def test_force_row_loop_has_the_hand_derived_cubic():
    M, B = 2.0, 150.0
    A, _ = cl.admittance_force_row_loop(mass_kg=M, damping_N_s_per_m=B, env_stiffness_N_per_m=K_E,
                                        time_constant_s=T_VR)
    # M T s^3 + (M + B T) s^2 + B s + K_e, monic.
    expected = np.array([M * T_VR, M + B * T_VR, B, K_E]) / (M * T_VR)
    np.testing.assert_allclose(np.poly(A), expected, rtol=1e-12)


def test_compliant_row_loop_has_the_hand_derived_quartic_and_separates_in_free_space():
    M, B, K, k = 2.0, 40.0, 500.0, 1 / (4 * T_VR)
    A, _ = cl.admittance_compliant_row_loop(mass_kg=M, damping_N_s_per_m=B, stiffness_N_per_m=K,
                                            env_stiffness_N_per_m=K_E, time_constant_s=T_VR,
                                            position_gain_per_s=k)
    expected = np.polyadd(np.polymul([M, B, K], [T_VR, 1.0, k]), [K_E, K_E * k]) / (M * T_VR)
    np.testing.assert_allclose(np.poly(A), expected, rtol=1e-12)
    # K_e = 0: the virtual poles of M s^2 + B s + K and the position loop's T s^2 + s + k.
    A0, _ = cl.admittance_compliant_row_loop(mass_kg=M, damping_N_s_per_m=B, stiffness_N_per_m=K,
                                             env_stiffness_N_per_m=0.0, time_constant_s=T_VR,
                                             position_gain_per_s=k)
    got = np.sort_complex(np.linalg.eigvals(A0))
    want = np.sort_complex(np.concatenate([np.roots([M, B, K]), np.roots([T_VR, 1.0, k])]))
    np.testing.assert_allclose(got, want, atol=1e-5)


def test_sampled_force_row_reduces_to_the_hybrid_sampled_loop_as_the_mass_vanishes():
    # M -> 0: w = -K_e x / B, u = w: the hybrid loop of docs/gain_design.md with D = B.
    B = 165.0
    _, Phi = cl.admittance_force_row_loop(mass_kg=1e-9, damping_N_s_per_m=B,
                                          env_stiffness_N_per_m=K_E, time_constant_s=T_VR,
                                          period_s=TS)
    hybrid = hybrid_design.sampled_force_loop_1d(K_E, T_VR, B, 0.0, TS)
    np.testing.assert_allclose(Phi[:2, :2], hybrid, atol=1e-12)


@pytest.mark.parametrize("period_s", [None, TS])
@pytest.mark.parametrize("ratio", [0.5, 0.7, 1.0])
def test_designed_force_row_damping_gives_the_target_ratio(period_s, ratio):
    M = 1.0
    B = cl.design_admittance_damping(mass_kg=M, env_stiffness_N_per_m=K_E, time_constant_s=T_VR,
                                     damping_ratio=ratio, period_s=period_s)
    A, Phi = cl.admittance_force_row_loop(mass_kg=M, damping_N_s_per_m=B,
                                          env_stiffness_N_per_m=K_E, time_constant_s=T_VR,
                                          period_s=period_s)
    poles = np.linalg.eigvals(A if period_s is None else Phi)
    got = cl.least_damping_ratio(poles, period_s)
    if ratio < 1.0:
        assert got == pytest.approx(ratio, abs=1e-9)
    else:
        # Critical: all poles real, and just below B a complex pair appears (a double pole).
        assert got >= 1.0 - 1e-9
        A2, Phi2 = cl.admittance_force_row_loop(mass_kg=M, damping_N_s_per_m=B * (1 - 1e-4),
                                                env_stiffness_N_per_m=K_E, time_constant_s=T_VR,
                                                period_s=period_s)
        below = cl.least_damping_ratio(np.linalg.eigvals(A2 if period_s is None else Phi2),
                                       period_s)
        assert below < 1.0 - 1e-8


def test_force_row_design_with_vanishing_mass_is_the_hybrid_design():
    # Continuous: B -> 4 K_e T = 120 N s/m (gain_design.md section 3);
    # sampled: the hybrid's discrete critical D = 165.05 N s/m (section 4).
    B_c = cl.design_admittance_damping(mass_kg=1e-7, env_stiffness_N_per_m=K_E,
                                       time_constant_s=T_VR, damping_ratio=1.0)
    assert B_c == pytest.approx(4 * K_E * T_VR, rel=1e-4)
    B_d = cl.design_admittance_damping(mass_kg=1e-7, env_stiffness_N_per_m=K_E,
                                       time_constant_s=T_VR, damping_ratio=1.0, period_s=TS)
    D_d = hybrid_design.discrete_damping_for_ratio_1d(K_E, T_VR, 1.0, 0.0, TS)
    assert B_d == pytest.approx(D_d, rel=1e-6)
    assert D_d == pytest.approx(165.05, abs=0.01)


def test_compliant_row_design_tends_to_the_ideal_rule_for_a_fast_loop():
    # T -> 0 with k = 1/(4T): the arm tracks the compliant frame; B = 2 delta sqrt(M (K + K_e)).
    M, K, ratio = 2.0, 500.0, 0.7
    B = cl.design_admittance_damping(mass_kg=M, env_stiffness_N_per_m=K_E, time_constant_s=1e-5,
                                     damping_ratio=ratio, row="compliant", stiffness_N_per_m=K)
    assert B == pytest.approx(cl.ideal_admittance_damping(M, K, K_E, ratio), rel=2e-3)
    assert cl.ideal_admittance_damping(M, K, K_E, ratio) == pytest.approx(
        2 * 0.7 * math.sqrt(2 * 1500), rel=1e-14)


def test_critical_compliant_row_is_out_of_reach_and_says_so():
    with pytest.raises(ConfigError, match="largest reached"):
        cl.design_admittance_damping(mass_kg=2.0, env_stiffness_N_per_m=K_E, time_constant_s=T_VR,
                                     damping_ratio=1.0, row="compliant")


def test_sampled_design_differs_from_the_continuous_one():
    B_c = cl.design_admittance_damping(mass_kg=1.0, env_stiffness_N_per_m=K_E,
                                       time_constant_s=T_VR, damping_ratio=1.0)
    B_d = cl.design_admittance_damping(mass_kg=1.0, env_stiffness_N_per_m=K_E,
                                       time_constant_s=T_VR, damping_ratio=1.0, period_s=TS)
    assert B_d > B_c * 1.05
    # The continuous design, sampled, is oscillatory.
    _, Phi = cl.admittance_force_row_loop(mass_kg=1.0, damping_N_s_per_m=B_c,
                                          env_stiffness_N_per_m=K_E, time_constant_s=T_VR,
                                          period_s=TS)
    assert cl.least_damping_ratio(np.linalg.eigvals(Phi), TS) < 0.95


def test_default_damping_is_the_documented_design():
    B = cl.design_admittance_damping(mass_kg=1.0, env_stiffness_N_per_m=K_E, time_constant_s=T_VR,
                                     damping_ratio=1.0, period_s=TS)
    assert AdmittanceController().damping_N_s_per_m[0] == pytest.approx(B, abs=0.05)


# --------------------------------------------------------------------------
# The Drake system


def test_admittance_system_ports_match_the_hybrid_controller():
    from hybrid_systems.config import ModifiedHybridController
    from hybrid_systems.control.systems import HybridForceMotionController
    plant = finalized_yumi_plant(0.001)[0]
    ours = AdmittanceVelocityController(plant, AdmittanceController(), time_constants_s=[T_VR] * 7)
    theirs = HybridForceMotionController(plant, ModifiedHybridController(),
                                         time_constants_s=[T_VR] * 7)
    for kind in ("input", "output"):
        count = getattr(ours, f"num_{kind}_ports")()
        assert count == getattr(theirs, f"num_{kind}_ports")()
        for i in range(count):
            a = getattr(ours, f"get_{kind}_port")(i)
            b = getattr(theirs, f"get_{kind}_port")(i)
            assert (a.get_name(), a.size()) == (b.get_name(), b.size())


@pytest.mark.parametrize("make, fragment", [
    (lambda: AdmittanceController(mass_kg=[0.0, 1.0, 1.0]), "controller.mass_kg"),
    (lambda: AdmittanceController(damping_N_s_per_m=[1.0, 1.0]), "damping_N_s_per_m"),
    (lambda: AdmittanceController(selected_axes=["q"]), "controller.selected_axes"),
    (lambda: AdmittanceController(stiffness_N_m_per_rad=[-1.0, 0, 0]),
     "controller.stiffness_N_m_per_rad"),
])
def test_bad_admittance_config(make, fragment):
    plant = finalized_yumi_plant(0.001)[0]
    with pytest.raises((ConfigError, DimensionError), match=fragment):
        AdmittanceVelocityController(plant, make(), time_constants_s=[T_VR] * 7)


def test_admittance_needs_time_constants_for_the_default_gain():
    with pytest.raises(ConfigError, match="time_constants_s"):
        AdmittanceVelocityController(finalized_yumi_plant(0.001)[0], AdmittanceController())


def test_closed_loop_force_row_reaches_the_desired_force_and_lateral_rows_hold():
    """z force row from the start (f_d = -5 N) against K_e = 1000 N/m 2 mm below; x, y
    compliant (K = 500 N/m), rotations compliant; designed B for M = 1 kg."""
    cfg = AdmittanceController()
    run = run_yumi(cfg, duration_s=2.0, selection=[0, 0, 0, 0, 0, 1.0],
                   desired_wrench=[0, 0, 0, 0, 0, -5.0], spring_gap_m=0.002)
    f_z = run["f"][:, 5]
    assert f_z[-1] == pytest.approx(-5.0, abs=0.02)
    z_end = run["p"][-1, 2]
    assert run["p0"][2] - 0.002 - z_end == pytest.approx(0.005, rel=0.02)
    # J^+ decouples the rows: no lateral drift (the modified scheme's (S J)^+ moves 7 mm here).
    assert np.linalg.norm(run["p"][:, :2] - run["p0"][:2], axis=1).max() < 2e-4
    # Designed critical: no overshoot of the force beyond 2 % of f_d.
    assert f_z.min() > -5.0 * 1.02


def test_closed_loop_compliant_row_yields_to_a_push_by_K():
    """No contact; a desired wrench of +2 N in x on a compliant row moves the compliant
    frame by f / K = 2 / 500 = 4 mm (the static admittance, by hand)."""
    cfg = AdmittanceController(damping_N_s_per_m=[60.0, 60.0, 60.0])
    run = run_yumi(cfg, duration_s=2.5, selection=np.zeros(6),
                   desired_wrench=[0, 0, 0, 2.0, 0, 0])
    dx = run["p"][-1] - run["p0"]
    assert dx[0] == pytest.approx(2.0 / 500.0, rel=0.01)
    assert abs(dx[1]) < 1e-5 and abs(dx[2]) < 1e-5


def test_guided_spring_experiment_with_the_designed_admittance():
    """Designed B (critical at Ts for M = 1 kg): one contact, no rebound, the force settles
    at the deadband's edge, and no sideways motion (J^+ decouples the rows; the modified
    hybrid scheme moves 1.2 mm sideways in the same run)."""
    _, s = contact_experiment(AdmittanceController(force_deadband_N=0.3))
    assert s["onsets"] == 1
    assert s["rebound_fraction"] < 1e-3
    assert 1.2 < s["peak"] < 1.7
    assert s["xy"] < 5e-5


def test_the_sampled_design_model_predicts_the_arm():
    """Admittance force row designed for ratio 0.5 (sampled): the YuMi closed loop's
    force equals the 1-D model's within 0.2 N (RMS 0.05 N), overshoot included (the
    remaining difference is the plant's one-step output sampling during the ramp)."""
    M = 1.0
    B = cl.design_admittance_damping(mass_kg=M, env_stiffness_N_per_m=K_E, time_constant_s=T_VR,
                                     damping_ratio=0.5, period_s=TS)
    a, g = cl.mass_damper_zoh(M, B, TS)
    state = {"w": 0.0}

    def law(f_e, _):
        state["w"] = a * state["w"] + g * f_e
        return state["w"]

    model = simulate_force_row_1d(law=law, duration_s=2.0)
    run = run_yumi(AdmittanceController(damping_N_s_per_m=[B] * 3), duration_s=2.0,
                   selection=[0, 0, 0, 0, 0, 1.0], desired_wrench=[0, 0, 0, 0, 0, -5.0],
                   spring_gap_m=0.002, log_period_s=0.01)
    sim = run["f"][:model.size, 5]
    err = np.abs(sim - model)
    assert err.max() < 0.2 and np.sqrt(np.mean(err ** 2)) < 0.05
    assert sim.min() == pytest.approx(model.min(), abs=0.05)
    assert model.min() < -5.5          # the designed 0.5 overshoots (about 18 %)


def test_null_space_term_moves_no_cartesian_row():
    J, x_e, _, _, _ = _random_case(6)
    zeta = np.linspace(-1.0, 1.0, 7)
    modes = np.array([0, 1, 2, 1, 2, 0])
    args = dict(jacobian=J, pose_error=x_e, offset=np.full(6, 0.01), rate=np.full(6, 0.02),
                modes=modes, position_gain=np.full(7, 8.0))
    with_zeta = cl.admittance_velocity_command(null_space_vector=zeta, **args)
    without = cl.admittance_velocity_command(**args)
    np.testing.assert_allclose(J @ (with_zeta - without), 0.0, atol=1e-12)
    assert np.linalg.norm(with_zeta - without) > 0.1
    imp = dict(jacobian=J, pose_error=x_e, force_measured=np.zeros(6), force_desired=np.ones(6),
               joint_velocity=np.zeros(7), selection=np.zeros(6), mass=np.ones(6),
               damping=np.full(6, 10.0), stiffness=np.full(6, 100.0), time_constants_s=[T_VR] * 7)
    delta = (cl.impedance_velocity_command(null_space_vector=zeta, **imp)
             - cl.impedance_velocity_command(**imp))
    np.testing.assert_allclose(J @ delta, 0.0, atol=1e-12)
