"""Impedance control at the velocity interface (compliance_laws, compliance_systems).

The law against hand derivations (identity Jacobian; the Cartesian lag for
unequal time constants; the paper's force law as the special case
M = T B / (1 + P)), the design rule against the closed loop's poles
(continuous: exact; sampled: the hybrid's discrete design as the special
case), and closed loops on the YuMi arm (the shared rig of tests/rigs.py).
"""

import math

import numpy as np
import pytest

from rigs import contact_experiment, finalized_yumi_plant, simulate_force_row_1d
from rigs import run_yumi_compliant as run_yumi

from hybrid_systems.analysis import design as hybrid_design
from hybrid_systems.control import compliance_laws as cl
from hybrid_systems.control import laws
from hybrid_systems.config import ImpedanceController
from hybrid_systems.control.compliance_systems import ImpedanceVelocityController
from hybrid_systems.errors import ConfigError

T_VR, TS, K_E = 0.03, 0.04, 1000.0


def _call(**overrides):
    args = dict(jacobian=np.eye(3), pose_error=[0.01, 0.02, 0.0], force_measured=[1.0, 0.0, -4.0],
                force_desired=[0.0, 0.0, -5.0], joint_velocity=[0.1, -0.2, 0.05],
                selection=[0, 0, 1], mass=[2.0, 2.0, 2.0], damping=[100.0, 100.0, 100.0],
                stiffness=[500.0, 500.0, 500.0], time_constants_s=[T_VR] * 3)
    args.update(overrides)
    return cl.impedance_velocity_command(**args), args


def test_command_by_hand_on_an_identity_jacobian():
    # u = v + T/M (f_e - B v + K_s x_e), K_s = 0 in the force row z.
    q_r, a = _call()
    v = np.array(a["joint_velocity"])
    f_e = np.array(a["force_desired"]) - np.array(a["force_measured"])
    K_s = np.array([500.0, 500.0, 0.0])
    expected = v + T_VR / 2.0 * (f_e - 100.0 * v + K_s * np.array(a["pose_error"]))
    np.testing.assert_allclose(q_r, expected, rtol=1e-14)
    # Row x by hand: 0.1 + 0.015 (-1 - 10 + 5) = 0.01.
    assert q_r[0] == pytest.approx(0.01, rel=1e-12)


def test_closed_loop_acceleration_is_the_target_for_unequal_time_constants():
    # T q'' + q' = q'_r  =>  x'' = J T^-1 (q'_r - q'); with q' = J^+ x' (row space) the
    # Cartesian acceleration must be M^-1 (f_e - B x' + K x_e).
    rng = np.random.default_rng(4)
    J = rng.normal(size=(3, 5))
    T = np.array([0.02, 0.03, 0.04, 0.025, 0.05])
    xdot = rng.normal(size=3)
    qd = np.linalg.pinv(J) @ xdot
    M, B, K = np.array([1.0, 2.0, 3.0]), np.array([50.0, 60.0, 70.0]), np.array([100.0, 0, 300])
    x_e, f, f_d = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
    q_r = cl.impedance_velocity_command(jacobian=J, pose_error=x_e, force_measured=f,
                                        force_desired=f_d, joint_velocity=qd,
                                        selection=np.zeros(3), mass=M, damping=B, stiffness=K,
                                        time_constants_s=T)
    xddot = J @ ((q_r - qd) / T)
    np.testing.assert_allclose(xddot, (f_d - f - B * xdot + K * x_e) / M, rtol=1e-9)


def test_natural_mass_gives_the_papers_force_law():
    # M = T B / (1 + P), K = 0 (all rows force): u = -P x' + (1 + P)/B f_e, i.e. the
    # modified law with S = I (so (S J)^+ = J^+), D = B / (1 + P) and feedback P.
    rng = np.random.default_rng(5)
    J = rng.normal(size=(6, 7))
    B, P = 150.0, 0.5
    f, f_d, qd, x_e = (rng.normal(size=6), rng.normal(size=6), rng.normal(size=7),
                       rng.normal(size=6))
    ours = cl.impedance_velocity_command(
        jacobian=J, pose_error=x_e, force_measured=f, force_desired=f_d, joint_velocity=qd,
        selection=np.ones(6), mass=np.full(6, T_VR * B / (1 + P)), damping=np.full(6, B),
        stiffness=np.full(6, 1e3), time_constants_s=[T_VR] * 7)
    hybrid = laws.modified_velocity_command(
        jacobian=J, pose_error=x_e, force_measured=f, force_desired=f_d, joint_velocity=qd,
        selection=np.ones(6), position_gain=np.full(7, 1.0), damping=np.full(6, B / (1 + P)),
        velocity_feedback=np.full(6, P))
    np.testing.assert_allclose(ours, hybrid, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("ratio", [0.4, 0.7, 1.0])
def test_continuous_design_gives_the_target_ratio_exactly(ratio):
    M, K = 2.0, 500.0
    B = cl.design_impedance_damping(mass_kg=M, env_stiffness_N_per_m=K_E, time_constant_s=T_VR,
                                    damping_ratio=ratio, stiffness_N_per_m=K)
    assert B == pytest.approx(2 * ratio * math.sqrt(M * (K + K_E)), rel=1e-14)
    A, _ = cl.impedance_row_loop(mass_kg=M, damping_N_s_per_m=B, stiffness_N_per_m=K,
                                 env_stiffness_N_per_m=K_E, time_constant_s=T_VR)
    s = np.linalg.eigvals(A)
    assert cl.least_damping_ratio(s) == pytest.approx(ratio, abs=1e-6)
    # omega_n^2 = (K + K_e) / M.
    assert np.prod(s).real == pytest.approx((K + K_E) / M, rel=1e-9)


def test_sampled_loop_with_the_natural_mass_is_the_hybrid_sampled_loop():
    B = 140.0
    _, Phi = cl.impedance_row_loop(mass_kg=T_VR * B, damping_N_s_per_m=B, stiffness_N_per_m=0.0,
                                   env_stiffness_N_per_m=K_E, time_constant_s=T_VR, period_s=TS)
    np.testing.assert_allclose(Phi, hybrid_design.sampled_force_loop_1d(K_E, T_VR, B, 0.0, TS),
                               atol=1e-13)


@pytest.mark.parametrize("ratio", [0.5, 0.7])
def test_sampled_design_gives_the_target_ratio(ratio):
    M = 3.0
    B = cl.design_impedance_damping(mass_kg=M, env_stiffness_N_per_m=K_E, time_constant_s=T_VR,
                                    damping_ratio=ratio, period_s=TS)
    _, Phi = cl.impedance_row_loop(mass_kg=M, damping_N_s_per_m=B, stiffness_N_per_m=0.0,
                                   env_stiffness_N_per_m=K_E, time_constant_s=T_VR, period_s=TS)
    assert cl.least_damping_ratio(np.linalg.eigvals(Phi), TS) == pytest.approx(ratio, abs=1e-9)


def test_sampled_critical_design_with_the_natural_mass_is_the_hybrid_design():
    D = hybrid_design.discrete_damping_for_ratio_1d(K_E, T_VR, 1.0, 0.0, TS)   # 165.05
    B = cl.design_impedance_damping(mass_kg=T_VR * D, env_stiffness_N_per_m=K_E,
                                    time_constant_s=T_VR, damping_ratio=1.0, period_s=TS)
    assert B == pytest.approx(D, rel=1e-6)


def test_a_light_target_mass_cannot_be_critically_damped_at_the_papers_period():
    # M = 0.5 kg: u = (1 - T B / M) x' feeds back ~ -1 .. -4 x' through a 40 ms sample.
    # Proof by the closed form (tr and det of Phi linear in B): no B makes both poles real
    # and positive (tr^2 - 4 det >= 0 and det > 0 and tr > 0 never hold together).
    M = 0.5

    def phi(B):
        return cl.impedance_row_loop(mass_kg=M, damping_N_s_per_m=B, stiffness_N_per_m=0.0,
                                     env_stiffness_N_per_m=K_E, time_constant_s=T_VR,
                                     period_s=TS)[1]

    tr = np.polyfit([10.0, 90.0], [np.trace(phi(10.0)), np.trace(phi(90.0))], 1)
    det = np.polyfit([10.0, 90.0], [np.linalg.det(phi(10.0)), np.linalg.det(phi(90.0))], 1)
    disc = np.polysub(np.polymul(tr, tr), 4.0 * np.asarray(det))
    # The set {disc >= 0} ∩ {det > 0} ∩ {tr > 0} of B > 0, from the exact roots.
    cuts = sorted({0.0} | {float(r.real) for p in (disc, det, tr) for r in np.roots(p)
                           if abs(r.imag) < 1e-9 and r.real > 0} | {1e5})
    mids = [0.5 * (a + b) for a, b in zip(cuts[:-1], cuts[1:])]
    feasible = [B for B in mids if np.polyval(disc, B) >= 0 and np.polyval(det, B) > 0
                and np.polyval(tr, B) > 0]
    assert feasible == []
    with pytest.raises(ConfigError, match="largest reached"):
        cl.design_impedance_damping(mass_kg=M, env_stiffness_N_per_m=K_E, time_constant_s=T_VR,
                                    damping_ratio=1.0, period_s=TS)


def test_impedance_needs_time_constants():
    with pytest.raises(ConfigError, match="time constants"):
        ImpedanceVelocityController(finalized_yumi_plant(0.001)[0], ImpedanceController())


def test_closed_loop_force_row_reaches_the_desired_force():
    cfg = ImpedanceController()
    run = run_yumi(cfg, duration_s=2.0, selection=[0, 0, 0, 0, 0, 1.0],
                   desired_wrench=[0, 0, 0, 0, 0, -5.0], spring_gap_m=0.002)
    f_z = run["f"][:, 5]
    assert f_z[-1] == pytest.approx(-5.0, abs=0.02)
    assert np.linalg.norm(run["p"][:, :2] - run["p0"][:2], axis=1).max() < 2e-4
    assert f_z.min() > -5.0 * 1.02


def test_closed_loop_static_stiffness_is_K():
    # No contact: f_d = +2 N in x on a position (K) row moves the TCP by f / K.
    cfg = ImpedanceController()
    run = run_yumi(cfg, duration_s=2.0, selection=np.zeros(6),
                   desired_wrench=[0, 0, 0, 2.0, 0, 0])
    dx = run["p"][-1] - run["p0"]
    assert dx[0] == pytest.approx(2.0 / cfg.stiffness_N_per_m[0], rel=0.01)
    assert abs(dx[1]) < 1e-5 and abs(dx[2]) < 1e-5


def test_guided_spring_experiment_with_the_designed_impedance():

    _, s = contact_experiment(ImpedanceController(force_deadband_N=0.3))
    assert s["onsets"] == 1
    assert s["rebound_fraction"] < 1e-3
    assert 1.2 < s["peak"] < 1.7
    assert s["xy"] < 5e-5


def test_guided_spring_experiment_bounces_with_the_papers_trial_and_error_damping():
    # B = 40 with the natural mass T B (= the hybrid's D = 40 in z, sampled zeta 0.287):
    # without the modified scheme's coupling to the position rows, the decoupled row
    # bounces (7 contact phases here, where the hybrid D = 40 has 2).
    cfg = ImpedanceController(force_deadband_N=0.3, mass_kg=[1.2] * 3, damping_N_s_per_m=[40.0] * 3,
                              stiffness_N_per_m=[333.3] * 3)
    _, s = contact_experiment(cfg)
    assert s["onsets"] >= 3
    assert s["rebound_fraction"] > 0.5


def test_the_sampled_design_model_predicts_the_arm():
    """Impedance force row with M = 2 kg, B designed for ratio 0.5 at Ts: the YuMi closed
    loop's force equals the 1-D sampled model's (u = x' + T/M (f_e - B x'))."""
    M = 2.0
    B = cl.design_impedance_damping(mass_kg=M, env_stiffness_N_per_m=K_E, time_constant_s=T_VR,
                                    damping_ratio=0.5, period_s=TS)
    model = simulate_force_row_1d(law=lambda f_e, vz: vz + T_VR / M * (f_e - B * vz),
                                  duration_s=2.0)
    run = run_yumi(ImpedanceController(mass_kg=[M] * 3, damping_N_s_per_m=[B] * 3,
                                       stiffness_N_per_m=[B / (4 * T_VR)] * 3),
                   duration_s=2.0, selection=[0, 0, 0, 0, 0, 1.0],
                   desired_wrench=[0, 0, 0, 0, 0, -5.0], spring_gap_m=0.002, log_period_s=0.01)
    sim = run["f"][:model.size, 5]
    err = np.abs(sim - model)
    assert err.max() < 0.3 and np.sqrt(np.mean(err ** 2)) < 0.06
    assert sim.min() == pytest.approx(model.min(), abs=0.08)


def test_sampled_design_finds_the_narrow_window_of_the_light_mass():
    """M = 1 kg, K_e = 1000 N/m, T = 0.03 s, Ts = 0.04 s: both sampled poles are real and
    positive only for B in [60.784, 60.947] N s/m, a window the 400-point grid steps over.

    By hand: Phi(B) = Ad + Bd [-beta, alpha(B)] with alpha = 1 - T B / M linear in B, so
    tr Phi and det Phi are linear in B; the poles are real where tr^2 - 4 det >= 0 (a
    quadratic in B: its larger root is the window's lower edge) and both positive while
    det > 0 (its root is the upper edge)."""
    M, K_e, T, Ts = 1.0, 1000.0, 0.03, 0.04

    def phi(B):
        return cl.impedance_row_loop(mass_kg=M, damping_N_s_per_m=B, stiffness_N_per_m=0.0,
                                     env_stiffness_N_per_m=K_e, time_constant_s=T,
                                     period_s=Ts)[1]

    tr = np.polyfit([50.0, 70.0], [np.trace(phi(50.0)), np.trace(phi(70.0))], 1)
    det = np.polyfit([50.0, 70.0], [np.linalg.det(phi(50.0)), np.linalg.det(phi(70.0))], 1)
    disc = np.polysub(np.polymul(tr, tr), 4.0 * np.asarray(det))
    lower = max(np.roots(disc).real)
    upper = float(np.roots(det)[0].real)
    assert lower == pytest.approx(60.784, abs=1e-3) and upper == pytest.approx(60.947, abs=1e-3)
    grid = np.geomspace(1e-2, 1e5, 400)
    assert not np.any((grid >= lower) & (grid <= upper))          # the old search's blind spot
    B = cl.design_impedance_damping(mass_kg=M, env_stiffness_N_per_m=K_e, time_constant_s=T,
                                    damping_ratio=1.0, period_s=Ts)
    assert B == pytest.approx(lower, rel=1e-9)
    for inside in np.linspace(lower + 1e-6, upper - 1e-6, 7):
        z = np.linalg.eigvals(phi(inside))
        assert np.all(np.abs(z.imag) < 1e-12) and np.all(z.real > 0)
        assert cl.least_damping_ratio(z, Ts) == pytest.approx(1.0)
    assert cl.least_damping_ratio(np.linalg.eigvals(phi(lower * (1 - 1e-4))), Ts) < 1.0
    # Below 1, the ratio 0.9 is reached just before the window (brentq in the refined bracket).
    B9 = cl.design_impedance_damping(mass_kg=M, env_stiffness_N_per_m=K_e, time_constant_s=T,
                                     damping_ratio=0.9, period_s=Ts)
    assert cl.least_damping_ratio(np.linalg.eigvals(phi(B9)), Ts) == pytest.approx(0.9, abs=1e-9)
