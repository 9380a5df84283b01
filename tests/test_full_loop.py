"""The full contact loop: c, every pole, the closed form and its bound, the design of D,
the self-motion that lowers c, and the check against the Drake station (Fig. 5).

Figures (docs/full_loop_design.md): YuMi home, S = z, all six rows, T_VR = 0.03 s,
K_P = 8.33 1/s, K_e = 990.1 N/m, D = 163.42 N s/m, Ts = 0.04 s: c = 0.6592, slow
pole -1.372 1/s (continuous), z = 0.9450 (-1.414 1/s sampled), simulated -1.41 1/s.
"""

from pathlib import Path

import numpy as np
import pytest

from hybrid_systems.analysis.design import contact_closed_loop, sampled_force_poles_1d
from hybrid_systems.analysis.full_loop import (analyze_sampling, coupling, coupling_map, design_full_loop_damping,
                                               full_loop, one_d_promise,
                                               slow_pole_bound, slow_pole_closed_form,
                                               tool_down_postures)
from hybrid_systems.analysis.plots import plot_coupling_map
from hybrid_systems.analysis.plant_kinematics import plant_kinematics
from hybrid_systems.analysis.redundancy import optimize_self_motion, trace_self_motion
from hybrid_systems.errors import ConfigError, DimensionError
from hybrid_systems.serial_arm import franka_panda_config, yumi_right_arm_config

TASK = ["rx", "ry", "rz", "x", "y", "z"]
T, TS = 0.03, 0.04
K_P = 1.0 / (4.0 * T)
K_E = 1000.0 * 1e5 / (1000.0 + 1e5)          # guided spring in series with the contact
D_FIG5 = 163.41909566880372                    # the discrete 1-D design of Fig. 5
KW = dict(time_constants_s=[T] * 7, force_directions=["z"], task_directions=TASK,
          stiffness_N_per_m=K_E, position_gain_per_s=K_P, period_s=TS)
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def yumi():
    return plant_kinematics(yumi_right_arm_config())


@pytest.fixture(scope="module")
def panda():
    return plant_kinematics(franka_panda_config())


def _non_structural(poles, structural_value, count):
    """Drops the `count` poles closest to the structural value (0 or 1)."""
    order = np.argsort(np.abs(poles - structural_value))
    return poles[order[count:]]


def _assert_same_spectrum(a, b, atol):
    """One-to-one optimal matching (defective double poles split by O(sqrt(eps)))."""
    from scipy.optimize import linear_sum_assignment
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape
    cost = np.abs(a[:, None] - b[None, :])
    rows, cols = linear_sum_assignment(cost)
    assert cost[rows, cols].max() < atol, cost[rows, cols].max()


# ---------------------------------------------------------------- coupling c

def test_coupling_at_yumi_home_two_ways(yumi):
    kin, info = yumi
    J = kin.tcp_jacobian(info.home_q)
    c = coupling(J, force_directions=["z"], task_directions=TASK)[0, 0]
    # Second way: cos^2 of the angle between J_f^T and the row space of J_p (least squares).
    J_f, J_p = J[5], J[:5]
    proj = J_p.T @ np.linalg.lstsq(J_p.T, J_f, rcond=None)[0]
    assert c == pytest.approx((proj @ proj) / (J_f @ J_f), abs=1e-12)
    assert c == pytest.approx(0.6592, abs=1e-4)
    # Stacks, and the bounds 0 <= c < 1.
    q = kin.random_postures(300, seed=2)
    cs = coupling(kin.tcp_jacobian(q), force_directions=["z"], task_directions=TASK)[:, 0, 0]
    assert cs.shape == (300,) and np.all(cs >= -1e-12) and np.all(cs < 1.0)


def test_coupling_of_several_force_rows_is_a_matrix_with_eigenvalues_in_0_1(panda):
    kin, info = panda
    c = coupling(kin.tcp_jacobian(info.home_q), force_directions=["x", "z"], task_directions=TASK)
    assert c.shape == (2, 2)
    eig = np.linalg.eigvals(c).real
    assert np.all(eig >= -1e-12) and np.all(eig < 1)


# ---------------------------------------------------------------- the model, three ways

@pytest.mark.parametrize("variant", ["modified", "classical"])
@pytest.mark.parametrize("times", ["equal", "unequal"])
def test_reduced_poles_equal_the_full_2n_loop_of_design_py(yumi, panda, variant, times):
    for kin, info in (yumi, panda):
        J = kin.tcp_jacobian(info.home_q)
        t = [T] * 7 if times == "equal" else [0.04, 0.04, 0.03, 0.03, 0.02, 0.02, 0.02]
        kp = 1.0 / (4.0 * np.asarray(t))
        loop = full_loop(J, time_constants_s=t, force_directions=["z"], task_directions=TASK,
                         damping=D_FIG5, stiffness_N_per_m=K_E, position_gain_per_s=kp,
                         variant=variant, period_s=TS)
        ref = contact_closed_loop(J=J, time_constants_s=t, force_directions=["z"],
                                  task_directions=TASK, damping=[D_FIG5], stiffness_N_per_m=K_E,
                                  position_gain_per_s=kp, variant=variant, period_s=TS)
        assert loop.structural_poles == 1
        _assert_same_spectrum(loop.continuous_poles,
                              _non_structural(ref["continuous_poles"], 0.0, 1), 1e-5)
        _assert_same_spectrum(loop.discrete_poles,
                              _non_structural(ref["discrete_poles"], 1.0, 1), 1e-6)
        # And the 2n-state matrices are the same matrices.
        np.testing.assert_allclose(loop.continuous, ref["continuous"], atol=1e-9)
        np.testing.assert_allclose(loop.discrete, ref["discrete"], atol=1e-12)


def test_fig5_slow_pole_numeric_equals_closed_form(yumi):
    kin, info = yumi
    loop = full_loop(kin.tcp_jacobian(info.home_q), damping=D_FIG5, **KW)
    c = loop.coupling[0, 0]
    cf = slow_pole_closed_form(c, position_gain_per_s=K_P, stiffness_N_per_m=K_E, damping=D_FIG5,
                               time_constant_s=T, period_s=TS)
    assert loop.slow_pole.real == pytest.approx(cf["s_slow"], abs=1e-10)
    assert loop.slow_pole_z.real == pytest.approx(cf["z_slow"].real, abs=1e-12)
    assert loop.slow_pole.real == pytest.approx(-1.3724, abs=1e-4)
    assert loop.discrete_decay_rate_per_s == pytest.approx(1.4138, abs=1e-4)


def test_closed_form_at_random_postures_and_gains(panda):
    kin, _ = panda
    rng = np.random.default_rng(3)
    q = kin.random_postures(20, seed=8)
    Js = kin.tcp_jacobian(q)
    for J in Js:
        if np.linalg.svd(J, compute_uv=False)[-1] < 0.03:
            continue
        k, t, D = rng.uniform(2, 12), rng.uniform(0.01, 0.05), rng.uniform(20, 400)
        if 4 * k * t > 1:
            k = 0.9 / (4 * t)
        loop = full_loop(J, time_constants_s=[t] * 7, force_directions=["z"], task_directions=TASK,
                         damping=D, stiffness_N_per_m=K_E, position_gain_per_s=k, period_s=TS)
        cf = slow_pole_closed_form(loop.coupling[0, 0], position_gain_per_s=k, stiffness_N_per_m=K_E,
                                   damping=D, time_constant_s=t, period_s=TS)
        # The eigenvalues of L_q: lam_slow, lam_fast and k (m - 2 times), 0 on ker J.
        L_q = loop.feedback[:, :7]
        lam = np.sort(np.linalg.eigvalsh(0.5 * (L_q + L_q.T)))
        np.testing.assert_allclose(L_q, L_q.T, atol=1e-12)            # symmetric (equal T, k I)
        np.testing.assert_allclose(lam, np.sort([0, cf["lam_slow"], cf["lam_fast"]] + [k] * 4),
                                   atol=1e-9 * max(1, cf["lam_fast"]))
        slow_c = loop.continuous_poles[np.argmin(np.abs(loop.continuous_poles - cf["s_slow"]))]
        assert slow_c == pytest.approx(cf["s_slow"], abs=1e-8)
        slow_z = loop.discrete_poles[np.argmin(np.abs(loop.discrete_poles - cf["z_slow"]))]
        assert slow_z == pytest.approx(cf["z_slow"], abs=1e-10)


# ---------------------------------------------------------------- the bound

def test_no_D_lifts_the_slow_eigenvalue_above_KP_one_minus_c(yumi):
    kin, info = yumi
    J = kin.tcp_jacobian(info.home_q)
    c = coupling(J, force_directions=["z"], task_directions=TASK)[0, 0]
    bound = slow_pole_bound(c, position_gain_per_s=K_P, time_constant_s=T, period_s=TS)
    assert bound["lam_bound"] == pytest.approx(K_P * (1 - c))
    assert bound["lam_bound"] == pytest.approx(2.840, abs=1e-3)
    lams, rates_c, rates_d = [], [], []
    for D in np.geomspace(1e-3, 1e5, 161):
        cf = slow_pole_closed_form(c, position_gain_per_s=K_P, stiffness_N_per_m=K_E, damping=D,
                                   time_constant_s=T, period_s=TS)
        lams.append(cf["lam_slow"])
        rates_c.append(-np.real(cf["s_slow"]))
        rates_d.append(-np.real(cf["s_slow_sampled"]))
        # Also below kappa (1 - c): a soft D-side ceiling.
        assert cf["lam_slow"] < (K_E / D) * (1 - c) + 1e-12
    lams, rates_c, rates_d = map(np.array, (lams, rates_c, rates_d))
    assert np.all(lams < bound["lam_bound"]) and np.all(np.diff(lams) < 0)   # falls with D
    assert lams[0] > 0.999 * bound["lam_bound"]                              # approached as D -> 0
    assert np.all(rates_c < bound["rate_bound_continuous_per_s"])
    assert np.all(rates_d < bound["rate_bound_sampled_per_s"] + 1e-12)
    # The pole itself can go above K_P (1 - c): the claim holds for lam, not for the rate.
    assert bound["rate_bound_continuous_per_s"] == pytest.approx(3.135, abs=1e-3)
    assert rates_c.max() > bound["lam_bound"]


def test_bound_holds_on_the_full_numeric_loop(yumi):
    kin, info = yumi
    J = kin.tcp_jacobian(info.home_q)
    c = coupling(J, force_directions=["z"], task_directions=TASK)[0, 0]
    bound = slow_pole_bound(c, position_gain_per_s=K_P, time_constant_s=T)
    for D in np.geomspace(0.05, 1e4, 25):
        loop = full_loop(J, damping=D, **{**KW, "period_s": None})
        # The slowest real pole of the loop (complex fast pair excluded).
        real = loop.continuous_poles[np.abs(loop.continuous_poles.imag) < 1e-9].real
        assert -real.max() < bound["rate_bound_continuous_per_s"]


def test_bound_holds_numerically_with_velocity_feedback(yumi):
    """Not proven for P > 0 (docs/full_loop_design.md, section 3); checked on a grid."""
    kin, info = yumi
    J = kin.tcp_jacobian(info.home_q)
    c = coupling(J, force_directions=["z"], task_directions=TASK)[0, 0]
    bound = slow_pole_bound(c, position_gain_per_s=K_P, time_constant_s=T, period_s=TS)
    for P in (0.25, 1.0, 3.0):
        for D in np.geomspace(0.05, 1e4, 15):
            loop = full_loop(J, damping=D, velocity_feedback=P, **KW)
            s = loop.continuous_poles
            assert -s[np.abs(s.imag) < 1e-9].real.max() < bound["rate_bound_continuous_per_s"]
            z = loop.discrete_poles
            real = z[(np.abs(z.imag) < 1e-9) & (z.real > 0)].real
            assert -np.log(real.max()) / TS < bound["rate_bound_sampled_per_s"]


def test_classical_scheme_with_equal_joints_has_no_coupling(yumi):
    kin, info = yumi
    J = kin.tcp_jacobian(info.home_q)
    loop = full_loop(J, damping=D_FIG5, variant="classical", **KW)
    pair = sampled_force_poles_1d(K_E, T, D_FIG5, 0.0, TS)                  # the 1-D promise
    for p in pair:
        assert np.min(np.abs(loop.discrete_poles - p)) < 1e-6
    # Everything else is the position loop's pair at K_P (c plays no part) and the bare
    # lag exp(-Ts / T) of the joint velocity in the null space.
    rest = np.r_[sampled_force_poles_1d(1.0, T, 1.0 / K_P, 0.0, TS), np.exp(-TS / T)]
    for p in loop.discrete_poles:
        assert min(np.min(np.abs(pair - p)), np.min(np.abs(rest - p))) < 1e-5
    assert loop.discrete_decay_rate_per_s > 12.0


# ---------------------------------------------------------------- design of D

def test_full_loop_design_and_the_one_d_promise(yumi):
    kin, info = yumi
    J = kin.tcp_jacobian(info.home_q)
    fast = design_full_loop_damping(J, **KW)
    grid_rho = [full_loop(J, damping=D, **KW).spectral_radius for D in np.geomspace(1, 1e4, 60)]
    assert fast.loop.spectral_radius <= min(grid_rho) + 1e-9
    assert fast.objective == "decay_rate"
    assert fast.decay_rate_per_s == pytest.approx(2.874, abs=2e-3)
    assert fast.decay_rate_per_s < slow_pole_bound(0.6592, position_gain_per_s=K_P,
                                                   time_constant_s=T, period_s=TS)[
        "rate_bound_sampled_per_s"]
    assert fast.min_damping_ratio < 0.2                          # the price: a ringing pair
    damped = design_full_loop_damping(J, target_damping_ratio=0.7, **KW)
    assert damped.target_met and damped.min_damping_ratio >= 0.7 - 1e-6
    assert damped.decay_rate_per_s < 1.41                         # slower than the 1-D design
    unreachable = design_full_loop_damping(J, target_damping_ratio=1.0, **KW)
    assert not unreachable.target_met and "no D" in unreachable.note
    # The 1-D design is, on the full loop, the fastest D at the damping ratio it delivers.
    promise = one_d_promise(J, **KW)
    assert promise["D_N_s_per_m"][0] == pytest.approx(D_FIG5, rel=1e-9)
    assert not promise["promise_kept"]
    assert promise["promised_rate_per_s"] == pytest.approx(13.7, abs=0.05)
    assert promise["delivered_rate_per_s"] == pytest.approx(1.414, abs=1e-3)
    same = design_full_loop_damping(J, target_damping_ratio=promise["delivered_min_damping_ratio"],
                                    **KW)
    assert same.D_N_s_per_m[0] == pytest.approx(D_FIG5, rel=2e-3)
    # The classical scheme keeps the 1-D promise.
    assert one_d_promise(J, variant="classical", **KW)["promise_kept"]


def test_argument_errors(yumi):
    kin, info = yumi
    J = kin.tcp_jacobian(info.home_q)
    with pytest.raises(ConfigError, match="force directions"):
        full_loop(J, damping=1.0, **{**KW, "force_directions": ["q"]})
    with pytest.raises(DimensionError):
        full_loop(J[:, :6], damping=1.0, **KW)
    with pytest.raises(ConfigError, match="velocity feedback"):
        full_loop(J, damping=1.0, variant="classical", velocity_feedback=0.5, **KW)
    with pytest.raises(ConfigError, match="damping"):
        full_loop(J, damping=-1.0, **KW)


# ---------------------------------------------------------------- maps and postures

def test_coupling_map_over_the_analyze_sampling(yumi, panda, tmp_path):
    maps = []
    for name, (kin, info) in (("yumi", yumi), ("panda", panda)):
        rng = np.random.default_rng(0)
        lo, hi = kin.position_lower_rad + 0.3, kin.position_upper_rad - 0.3
        P = np.vstack([info.home_q, lo + (hi - lo) * rng.random((200, 7))])   # as analyze does
        np.testing.assert_array_equal(analyze_sampling(kin, info.home_q), P)
        cm = coupling_map(kin.tcp_jacobian, P, arm=name, damping=D_FIG5, **KW)
        # Vectorized figures equal one-posture full loops.
        for i in (0, 7, 31):
            loop = full_loop(kin.tcp_jacobian(cm.postures[i]), damping=D_FIG5, **KW)
            assert cm.coupling[i] == pytest.approx(loop.coupling[0, 0], abs=1e-12)
            assert cm.slow_pole_z[i] == pytest.approx(loop.slow_pole_z, abs=1e-10)
        maps.append(cm)
        assert 0.8 < cm.summary()["coupling_median"] < 0.95
    assert maps[0].coupling[0] == pytest.approx(0.6592, abs=1e-4)
    assert Path(plot_coupling_map(maps, tmp_path / "coupling.png")).stat().st_size > 10_000


def test_tool_down_postures_point_down(panda):
    kin, _ = panda
    q = tool_down_postures(kin, 300, seed=4)
    assert q.shape[0] > 100
    np.testing.assert_allclose(kin.tcp_pose(q)[:, :3, 2], np.tile([0, 0, -1.0], (q.shape[0], 1)),
                               atol=1e-8)
    assert np.all(q > kin.position_lower_rad) and np.all(q < kin.position_upper_rad)


def test_self_motion_keeps_the_pose_and_lowers_c(yumi):
    kin, info = yumi
    curve = trace_self_motion(kin, info.home_q, step_rad=0.02)
    X0 = kin.tcp_pose(info.home_q)
    assert np.abs(kin.tcp_pose(curve.postures) - X0).max() < 1e-10
    assert curve.postures.shape[0] > 200
    result = optimize_self_motion(kin, info.home_q, damping=D_FIG5, **KW)
    assert result.coupling_start == pytest.approx(0.6592, abs=1e-4)
    assert result.coupling_best == pytest.approx(0.5145, abs=2e-3)
    assert result.slow_rate_best_per_s == pytest.approx(2.21, abs=0.02)
    assert result.min_limit_distance_best_rad > 0.1
    assert np.abs(kin.tcp_pose(result.q_best) - X0).max() < 1e-10
    # With equal joints the slow rate falls with c, so both objectives agree.
    other = optimize_self_motion(kin, info.home_q, damping=D_FIG5, objective="slow_pole", **KW)
    assert other.slow_rate_best_per_s == pytest.approx(result.slow_rate_best_per_s, abs=1e-3)
    with pytest.raises(ConfigError):
        optimize_self_motion(kin, info.home_q, damping=D_FIG5, objective="speed", **KW)


# ---------------------------------------------------------------- against the Drake station

Q_BEST = [-2.605069885029, -1.261002908062, 0.979006056408, 0.872694771938, 1.921570684284,
          1.235641134944, -1.648573468466]


def _run(tmp_path, text=None, scenario="fig5_designed", file="fig5_designed.yaml"):
    from hybrid_systems.runner import run_scenario
    from hybrid_systems.scenario import load_scenario
    s = load_scenario(ROOT / "scenarios" / file, scenario, scenario_text=text)[0]
    return s, run_scenario(s, name=scenario, progress=False, out_dir=tmp_path)


def _fitted_slow_rate(run, start_s=0.8):
    """Decay of the contact force toward its final value (3-parameter fit and log fit)."""
    from scipy.optimize import curve_fit
    sig = run.signals
    t = sig["time_s"].to_numpy()
    f = sig["contact_force_z_N"].to_numpy()
    on = (np.abs(t / TS - np.round(t / TS)) < 1e-6) & (t >= start_s)
    t, f = t[on], f[on]
    p, _ = curve_fit(lambda x, a, r, f_inf: f_inf + a * np.exp(r * (x - start_s)), t, f,
                     p0=[-0.4, -1.4, -0.3])
    return p[1], p[2]


def test_fig5_simulated_slow_pole_is_the_full_loop_prediction(yumi, tmp_path):
    kin, info = yumi
    scenario, run = _run(tmp_path)
    assert run.ok
    rate, f_inf = _fitted_slow_rate(run)
    D = run.metrics["designed_D_N_s_per_m"][0]
    assert D == pytest.approx(D_FIG5, rel=1e-9)
    predicted = -full_loop(kin.tcp_jacobian(info.home_q), damping=D,
                           **KW).discrete_decay_rate_per_s
    print("fig5 simulated", rate, "final", f_inf, "predicted", predicted)
    assert rate == pytest.approx(predicted, rel=0.02)
    assert f_inf == pytest.approx(-0.3, abs=0.01)                 # the deadband's edge


@pytest.mark.slow
def test_optimized_posture_settles_faster_in_simulation(yumi, tmp_path):
    kin, info = yumi
    home = _run(tmp_path / "home")[1]
    text = "{initial_joint_positions_rad: [%s]}" % ", ".join(repr(v) for v in Q_BEST)
    scenario, best = _run(tmp_path / "best", text)
    _, classical = _run(tmp_path / "cl", "{controller: !ClassicalHybridController {period_s: 0.04}}")
    rate_best, _ = _fitted_slow_rate(best)
    predicted = -full_loop(kin.tcp_jacobian(np.array(Q_BEST)),
                           damping=best.metrics["designed_D_N_s_per_m"][0],
                           **KW).discrete_decay_rate_per_s
    print("best simulated", rate_best, "predicted", predicted)
    assert rate_best == pytest.approx(predicted, rel=0.03)
    t = {k: r.metrics["force_settling_time_s"] for k, r in
         (("home", home), ("best", best), ("classical", classical))}
    print(t)
    assert t["classical"] < t["best"] < t["home"] - 0.3
    assert best.metrics["contact_onsets"] == 1


@pytest.mark.slow
def test_velocity_feedback_and_posture_reach_the_classical_settling(yumi, tmp_path):
    """P = 0.5 lets the full-loop design lower D at the same damping ratio (0.564): the slow
    pole moves from -1.41 to -2.47 1/s at home and to -3.99 1/s at the optimized posture,
    where the force settles as fast as with the classical scheme (0.684 s)."""
    kin, info = yumi
    cases = {}
    for name, q in (("home", info.home_q), ("best", np.array(Q_BEST))):
        J = kin.tcp_jacobian(q)
        design = design_full_loop_damping(J, velocity_feedback=0.5, target_damping_ratio=0.564,
                                          **KW)
        assert design.target_met
        D = design.D_N_s_per_m[0]
        text = ("{initial_joint_positions_rad: [%s], gain_design: null, controller: "
                "!ModifiedHybridController {period_s: 0.04, damping_N_s_per_m: [40.0, 40.0, %r], "
                "velocity_feedback_linear: [0.0, 0.0, 0.5]}}"
                % (", ".join(repr(float(v)) for v in q), D))
        _, run = _run(tmp_path / name, text)
        rate, _ = _fitted_slow_rate(run)
        print(name, "D", D, "predicted", -design.decay_rate_per_s, "simulated", rate,
              run.metrics["force_settling_time_s"])
        assert rate == pytest.approx(-design.decay_rate_per_s, rel=0.03)
        cases[name] = run.metrics["force_settling_time_s"]
    _, classical = _run(tmp_path / "cl", "{controller: !ClassicalHybridController {period_s: 0.04}}")
    assert cases["home"] < 1.2
    assert cases["best"] <= classical.metrics["force_settling_time_s"] + 0.05
