"""Health checks: each pure check passes and fails on synthetic arrays, the lag
prediction is exact, and the three findings of the issue end status: failed
(exit 3, the check named, no traceback)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hybrid_systems import health as hl
from hybrid_systems.parts.velocity_loops.ideal import mismatch_envelope_ideal
from hybrid_systems.parts.velocity_loops.pi import mismatch_envelope_pi

REPO = Path(__file__).resolve().parents[1]
TEST_FILE = REPO / "scenarios" / "test_scenarios.yaml"


def test_finite_signals_fails_on_nan_and_inf():
    ok = hl.check_finite({"a": np.ones(5), "b": np.zeros(5)})
    assert ok.passed and ok.value == 0
    bad = hl.check_finite({"a": np.array([1.0, np.nan]), "b": np.array([np.inf, 0.0])})
    assert not bad.passed and bad.value == 2 and "a" in bad.detail


def _lag_fine(u_fine, v0, T, h):
    a = np.exp(-h / T)
    v = [v0]
    for u in u_fine[:-1]:
        v.append(a * v[-1] + (1 - a) * u)
    return np.array(v)


def test_lag_prediction_is_exact_for_the_held_command_read_one_step_late():
    # Controller at 40 ms, log at 4 ms, plant at 1 ms; the lag reads the
    # command one plant step after the controller's sample.
    h, T = 0.001, np.array([0.03, 0.05])
    t_fine = np.arange(0, 0.401, h)
    held = np.stack([np.sin(7 * np.floor(t_fine / 0.04 + 1e-9) * 0.04),
                     np.cos(3 * np.floor(t_fine / 0.04 + 1e-9) * 0.04)], axis=1)
    lag_input = np.vstack([held[:1], held[:-1]])          # one step late
    v_fine = np.stack([_lag_fine(lag_input[:, i], 0.0, T[i], h) for i in range(2)], axis=1)
    log = np.arange(0, t_fine.size, 4)
    # The log shows the value held before each instant's update.
    logged_cmd = lag_input[log]
    predicted = hl.predict_lag_velocity(t_fine[log], logged_cmd, np.zeros(2), T, h)
    assert np.max(np.abs(predicted - v_fine[log])) < 1e-12


def test_velocity_tracking_passes_within_and_fails_beyond_the_bound():
    t = np.linspace(0, 1, 251)
    T = np.array([0.03])
    env = mismatch_envelope_pi(T, 0.1, 0.0)
    bound = hl.velocity_tracking_bound(t, [0.1], [np.array([0.2])], env, margin=3.0,
                                       floor=2e-3)
    # At the step the PI loop may deviate by up to 3 x 7 % x 0.2 rad/s + floor.
    assert bound[t >= 0.1].max() == pytest.approx(3 * 0.0699 * 0.2 + 2e-3, rel=0.02)
    assert bound[-1, 0] == pytest.approx(2e-3, rel=1e-3)
    predicted = np.zeros((t.size, 1))
    good = hl.check_velocity_tracking(t, predicted + 0.5 * bound, predicted, bound)
    assert good.passed
    drift = hl.check_velocity_tracking(t, predicted + 0.04, predicted, bound)
    assert not drift.passed and drift.value == pytest.approx(0.04)


def test_ideal_envelope_is_the_servo_lag_of_the_docs():
    # J a / (Kp h + Kd) per unit step with bandwidth 100 / T: about 0.19 %.
    J, T, h = np.array([0.1]), np.array([0.03]), 0.001
    w = 100 / T
    env = mismatch_envelope_ideal(J, J * w ** 2, 2 * J * w, T, h)
    assert env(np.array([0.0]))[0, 0] == pytest.approx(1 / (1e4 * h / 0.03 + 200), rel=1e-9)


def test_penetration_beyond_the_static_depth_fails():
    t = np.arange(5) * 0.004
    force = np.array([0.0, 1.0, 2.0, 0.0, 0.0])
    explained = hl.static_depth_m(force, contact_stiffness_N_per_m=1e5,
                                  spring_stiffness_N_per_m=1000.0, travel_m=0.03)
    assert explained[2] == pytest.approx(2 / 1e5 + 2 / 1000)
    pressing = explained + 1e-4
    assert hl.check_penetration(t, pressing, explained, 0.003).passed
    through = np.array([0.0, 0.001, 0.002, 0.01, 0.02])     # deeper with no force
    res = hl.check_penetration(t, through, explained, 0.003)
    assert not res.passed and res.value == pytest.approx(0.02)
    # On the end stop the depth is travel + F / k_c.
    assert hl.static_depth_m([100.0], contact_stiffness_N_per_m=1e5,
                             spring_stiffness_N_per_m=1000.0, travel_m=0.03)[0] == \
        pytest.approx(0.03 + 1e-3)


def test_force_limit_speed_adhesion_and_passivity():
    t = np.arange(4) * 0.004
    F = np.array([[0, 0, 0], [0, 0, -2.0], [0, 0, -1.0], [0, 0, 0]])
    assert hl.check_contact_force_limit(t, F, 10.0).passed
    assert not hl.check_contact_force_limit(t, 1e6 * F, 1e5).passed
    p = np.array([[0, 0, 0.18], [0, 0, 0.1799], [0, 0, 0.1798], [0, 0, 0.1798]])
    assert hl.check_tcp_speed(t, p, 1.5).passed
    p_jump = p.copy()
    p_jump[2, 2] = 0.5
    assert not hl.check_tcp_speed(t, p_jump, 1.5).passed
    down = np.array([0, 0, -1.0])
    assert hl.check_adhesion(t, F, down, 0.05).passed
    res = hl.check_adhesion(t, -F, down, 0.05)
    assert not res.passed and res.value == pytest.approx(2.0)
    # Pressing down while moving down: positive work (the environment stores it).
    W = hl.environment_work_J(F, p)
    assert W[-1] > 0
    assert hl.check_passivity(t, W, tolerance_J=1e-5, relative_tolerance=0.1).passed
    # The same force while the tool moves up: the environment gives energy.
    W_out = hl.environment_work_J(F, p[::-1])
    assert not hl.check_passivity(t, W_out, tolerance_J=1e-7, relative_tolerance=0.1).passed


def _cli(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "hybrid_systems.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=REPO)


FINDINGS = {
    # The 1e12 N/m spring: the joints drift whatever the command.
    "stiff_spring": ("{duration_s: 0.4, environment: !GuidedSpring {stiffness_N_per_m: 1.0e+12}}",
                     ("velocity_tracking",)),
    # A 1e9 N/m FMU wall at the 1 ms explicit coupling: unstable.
    "fmu_wall_1e9": ("{duration_s: 0.6, environment: !FmuEnvironment {fmu_path: "
                     "fmus/SpringDamperWall_fmi2.fmu, parameters: [{name: stiffness, value: "
                     "1.0e+9, unit: N/m}]}}",
                     ("velocity_tracking", "environment_passivity", "tcp_speed")),
    # The same FMU mapped with sign -1: the wall pulls the tool.
    "fmu_sign_minus": ("{duration_s: 0.4, environment: !FmuEnvironment {fmu_path: "
                       "fmus/SpringDamperWall_fmi2.fmu, sign: -1.0}}", ("adhesion",)),
}


@pytest.mark.parametrize("case", sorted(FINDINGS))
def test_findings_of_the_issue_fail_with_the_check_named(tmp_path, case):
    text, checks = FINDINGS[case]
    out = tmp_path / case
    # The FMU cases are refused before the run by the coupling check (below);
    # allowed anyway, the health checks must catch them during the run.
    allow = ["--allow-unstable-coupling"] if "Fmu" in text else []
    proc = _cli("run", TEST_FILE, "--scenario", "Defaults", "--scenario_text", text,
                "--out", out, "--no-progress", *allow)
    assert proc.returncode == 3, (proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr and "Traceback" not in proc.stdout
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "failed"
    assert any(c in metrics["reason"] for c in checks), metrics["reason"]
    assert any(not metrics["health"][c]["passed"] for c in checks if c in metrics["health"])
    # Everything written so far is kept, and the run stopped early.
    for name in ("signals.csv", "plot.png", "scenario_resolved.yaml"):
        assert (out / name).is_file()
    assert metrics["simulated_time_s"] < float(text.split("duration_s: ")[1].split(",")[0])
    assert metrics["force_settling_time_s"] is None
    assert metrics["null_reasons"]["force_settling_time_s"].startswith("the run failed")


def test_health_config_validation_names_the_field():
    assert hl.validate_health_config(hl.HealthConfig()) == []
    bad = hl.HealthConfig(velocity_tracking_margin=0.5, max_tcp_speed_m_per_s=-1.0)
    paths = [p for p, _ in hl.validate_health_config(bad)]
    assert "health.velocity_tracking_margin" in paths and "health.max_tcp_speed_m_per_s" in paths


def test_load_envelope_peaks_at_one_over_J_omega_e_for_a_critically_damped_joint():
    J, w = np.array([0.2]), 300.0
    env = hl.load_envelope(J, J * w ** 2, 2 * J * w)
    assert env(np.array([0.0]))[0, 0] == pytest.approx(1 / (0.2 * w * np.e), rel=1e-4)
    assert env(np.array([1.0 / w]))[0, 0] == pytest.approx(1 / (0.2 * w * np.e), rel=1e-4)
    assert env(np.array([40.0 / w]))[0, 0] < 1e-12
    # Overdamped (the PI loop's Ki, Kv): the same formula through distinct roots.
    env2 = hl.load_envelope(J, np.array([10.0]), np.array([50.0]))
    t = np.linspace(0, 2, 20001)
    p1, p2 = np.roots([0.2, 50.0, 10.0])
    g = (np.exp(p1 * t) - np.exp(p2 * t)) / (0.2 * (p1 - p2))
    assert env2(np.array([0.0]))[0, 0] == pytest.approx(np.abs(g).max(), rel=1e-3)


def test_an_unstable_fmu_coupling_is_refused_before_the_run_with_its_numbers(tmp_path):
    text, _ = FINDINGS["fmu_wall_1e9"]
    out = tmp_path / "refused"
    proc = _cli("run", TEST_FILE, "--scenario", "Defaults", "--scenario_text", text,
                "--out", out, "--no-progress")
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr
    for fragment in ("environment: the explicit FMU coupling is predicted unstable",
                     "stiffness 1e+09 N/m", "communication step 0.001 s", "stable up to",
                     "--allow-unstable-coupling"):
        assert fragment in proc.stderr, (fragment, proc.stderr)
    assert not (out / "metrics.json").exists()
    allowed = _cli("validate", TEST_FILE, "--scenario", "Defaults", "--scenario_text", text,
                   "--allow-unstable-coupling")
    assert allowed.returncode == 0 and "warning: the explicit FMU coupling" in allowed.stderr
