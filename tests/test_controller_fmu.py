"""The controller FMU (fmus/src/models/hybrid_controller.c) against the Python controller.

The Python path is the reference: ``HybridForceMotionController.compute_command``
(laws.modified_velocity_command / classical_velocity_command with Drake's
kinematics), ``DecoupledForceMotionController.compute_command``
(decoupled.decoupled_velocity_command) and ``laws.contact_switch_transition``. The FMU gets the same
parameters (control/fmu_controller.controller_parameters) and the same inputs;
its command must agree at every sample. The closed-loop runs in the Drake loop
are further down (Fig. 3-5, peg-in-hole).
"""

import copy
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pydrake")
pytest.importorskip("fmpy")

from fmpy.validation import validate_fmu  # noqa: E402

from hybrid_systems import config as cfg  # noqa: E402
from hybrid_systems import fmu_build  # noqa: E402
from hybrid_systems.control import laws  # noqa: E402
from hybrid_systems.control.decoupled import (  # noqa: E402
    DecoupledForceMotionController, position_null_space_projector)
from hybrid_systems.control.fmu_controller import (  # noqa: E402
    controller_fmu_io_names, controller_parameters, switch_parameters)
from hybrid_systems.control.systems import HybridForceMotionController  # noqa: E402
from hybrid_systems.environments.fmi_instance import FmuInstance  # noqa: E402
from hybrid_systems.robots import robot_plant  # noqa: E402

N = 7
TS = 0.04  # the controllers' default period_s, the FMU's sample_period here
EPS = float(np.finfo(float).eps)


@pytest.fixture(scope="module")
def yumi():
    plant, instance, _ = robot_plant(cfg.Scenario())
    return plant, instance


def _controller(yumi, config):
    plant, instance = yumi
    system = (DecoupledForceMotionController
              if isinstance(config, cfg.DecoupledHybridController)
              else HybridForceMotionController)
    return system(plant, config, model_instance=instance, time_constants_s=[0.03] * N,
                  q_rest=np.zeros(N))


def _fmu(parameters, version=2, path=None):
    inputs, outputs = controller_fmu_io_names(N)
    path = path or fmu_build.ensure_controller_fmu(N, version)
    return FmuInstance(path, inputs=inputs, outputs=outputs,
                       parameters=[cfg.FmuParameter(name=k, value=v)
                                   for k, v in parameters.items()])


def _random_inputs(rng, q):
    v = 0.3 * rng.normal(size=N)
    quat = rng.normal(size=4)
    X_d = np.concatenate([quat / np.linalg.norm(quat), 0.3 * rng.normal(size=3)])
    V_d = rng.normal(size=6)
    F = 3.0 * rng.normal(size=6)
    F_d = rng.normal(size=6)
    selection = rng.integers(0, 2, 6).astype(float)
    return q, v, X_d, V_d, F, selection, F_d


def _step(fmu, inputs):
    return _step_by(fmu, inputs, TS)


def _step_by(fmu, inputs, h):
    q, v, X_d, V_d, F, selection, F_d = inputs
    fmu.input_values[:] = np.concatenate([q, v, F, X_d, V_d, F_d, selection]).tolist()
    out = fmu.step(h)
    return np.array(out[:N]), np.array(out[N:N + 6])


LAWS = {
    "modified": cfg.ModifiedHybridController(),
    "modified_all_options": cfg.ModifiedHybridController(
        velocity_feedback_linear=[0.1, 0.2, 0.3], velocity_feedback_angular=[0.05, 0.0, 0.1],
        feedforward_reference_velocity=True, clamp_null_space_to_joint_speed=True,
        null_space=cfg.PostureNullSpace(q_rest_rad=[0.1, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7],
                                        gain_per_s=2.0)),
    "modified_translation_rows": cfg.ModifiedHybridController(
        task_directions=["x", "y", "z"], null_space=cfg.JointLimitNullSpace(margin_rad=0.5)),
    "modified_strongly_damped": cfg.ModifiedHybridController(
        pseudo_inverse=cfg.PseudoInverseConfig(damping=0.05, manipulability_threshold=0.5),
        null_space=cfg.PostureNullSpace(q_rest_rad=[0.0] * N)),
    "classical": cfg.ClassicalHybridController(),
    "classical_all_options": cfg.ClassicalHybridController(
        feedforward_reference_velocity=True, force_deadband_N=0.5, torque_deadband_N_m=0.1,
        null_space=cfg.JointLimitNullSpace()),
    "decoupled": cfg.DecoupledHybridController(),
    "decoupled_all_options": cfg.DecoupledHybridController(
        velocity_feedback_linear=[0.1, 0.2, 0.3], velocity_feedback_angular=[0.05, 0.0, 0.1],
        feedforward_reference_velocity=True, clamp_null_space_to_joint_speed=True,
        force_deadband_N=0.5, torque_deadband_N_m=0.1,
        null_space=cfg.PostureNullSpace(q_rest_rad=[0.1, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7],
                                        gain_per_s=2.0)),
    "decoupled_translation_rows": cfg.DecoupledHybridController(
        task_directions=["x", "y", "z"], null_space=cfg.JointLimitNullSpace(margin_rad=0.5)),
    # The gain-weighted position part (docs/decoupled_controller.md section 8): unequal
    # K_P, k_bar their geometric mean; then an explicit k_bar with feed-forward, P, a null space.
    "decoupled_gain_weighted": cfg.DecoupledHybridController(
        position_inverse="gain_weighted",
        position_gain_per_s=[5.0, 6.0, 7.0, 8.0, 10.0, 12.0, 14.0]),
    "decoupled_gain_weighted_all_options": cfg.DecoupledHybridController(
        position_inverse="gain_weighted", cartesian_position_gain_per_s=9.5,
        position_gain_per_s=[5.0, 6.0, 7.0, 8.0, 10.0, 12.0, 14.0],
        velocity_feedback_linear=[0.1, 0.2, 0.3], feedforward_reference_velocity=True,
        force_deadband_N=0.5, null_space=cfg.PostureNullSpace(gain_per_s=1.5)),
    "decoupled_strongly_damped": cfg.DecoupledHybridController(
        pseudo_inverse=cfg.PseudoInverseConfig(damping=0.05, manipulability_threshold=0.5),
        force_pseudo_inverse=cfg.PseudoInverseConfig(damping=0.1, manipulability_threshold=0.5),
        null_space=cfg.PostureNullSpace(q_rest_rad=[0.0] * N)),
}


@pytest.mark.parametrize("law", sorted(LAWS))
def test_fmu_command_equals_python_law_on_random_inputs(yumi, law):
    """300 random postures in the limits (about 2 % of them below the damping
    threshold w_0 = 1e-4), random selections, wrenches, references."""
    controller = _controller(yumi, LAWS[law])
    plant, _ = yumi
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    rng = np.random.default_rng(22)
    worst = 0.0
    with _fmu(controller_parameters(controller)) as fmu:
        for _ in range(300):
            inputs = _random_inputs(rng, rng.uniform(lower, upper))
            python = controller.compute_command(*inputs)
            command, active = _step(fmu, inputs)
            assert active.tolist() == inputs[5].tolist()
            worst = max(worst, float(np.max(np.abs(command - python))
                                     / max(1.0, float(np.max(np.abs(python))))))
    assert worst < 1e-10, worst


def _near_singular_postures(rng, count):
    """Postures at distances 1e-9 .. 1e-1 rad from q = 0, where the YuMi's J loses rank
    (sigma_min(J(0)) ~ 4e-13)."""
    for exponent in np.linspace(-9, -1, count):
        yield rng.normal(size=N) * 10.0 ** exponent


@pytest.mark.parametrize("law", ["modified", "classical", "modified_all_options", "decoupled",
                                 "decoupled_all_options", "decoupled_gain_weighted_all_options"])
def test_fmu_command_equals_python_law_near_a_singularity_with_damping(yumi, law):
    """With the default damping (lambda = 0.02 below w_0 = 1e-4) the inverse is
    bounded by 1 / (2 lambda) and the two agree to round-off, singular or not."""
    controller = _controller(yumi, LAWS[law])
    rng = np.random.default_rng(5)
    with _fmu(controller_parameters(controller)) as fmu:
        for q in _near_singular_postures(rng, 60):
            inputs = _random_inputs(rng, q)
            python = controller.compute_command(*inputs)
            command, _ = _step(fmu, inputs)
            assert np.max(np.abs(command - python)) < 1e-10 * max(1.0, np.max(np.abs(python)))


def test_undamped_inverse_near_a_singularity_agrees_to_eps_times_condition(yumi):
    """Without damping (manipulability_threshold = 0) the exact Moore-Penrose
    inverse near a singularity amplifies round-off by cond(J): C and Python
    (Jacobi SVD vs LAPACK dgesvd / Cholesky) then agree only to about
    eps cond(J) relative (measured: 0.05 to 0.5 eps cond(J) for cond(J) up to
    4e9), the documented behaviour (docs/fmus.md)."""
    config = cfg.ModifiedHybridController(
        pseudo_inverse=cfg.PseudoInverseConfig(damping=0.0, manipulability_threshold=0.0))
    controller = _controller(yumi, config)
    rng = np.random.default_rng(6)
    with _fmu(controller_parameters(controller)) as fmu:
        for q in _near_singular_postures(rng, 30):
            inputs = list(_random_inputs(rng, q))
            inputs[5] = np.zeros(6)  # all rows position-controlled: J^+ of the whole J
            python = controller.compute_command(*inputs)
            command, _ = _step(fmu, inputs)
            s = np.linalg.svd(controller.tcp_kinematics(q)[1], compute_uv=False)
            condition = s[0] / s[-1]
            bound = 10.0 * EPS * condition * max(1.0, float(np.max(np.abs(python))))
            assert np.max(np.abs(command - python)) <= bound


def _mixed_selection(rng):
    """A selection with at least one force and one position row (the decoupled law proper)."""
    while True:
        selection = rng.integers(0, 2, 6).astype(float)
        if 0 < selection.sum() < 6:
            return selection


def _force_inverse_condition(controller, q, selection):
    """(sigma_min(J_f N_p), sigma_max(J) / sigma_min(J_f N_p)) at q, from NumPy's SVD."""
    J = controller.tcp_kinematics(q)[1]
    A = J[selection > 0.5] @ position_null_space_projector(J[selection < 0.5])
    sigma = float(np.linalg.svd(A, compute_uv=False).min())
    return sigma, float(np.linalg.svd(J, compute_uv=False)[0]) / sigma


@pytest.mark.parametrize("damped", [True, False])
def test_decoupled_fmu_equals_python_law_near_singularities_of_J_f_N_p(yumi, damped):
    """Near q = 0 the YuMi's J loses rank through every mixed selection's force
    rows (J_p stays well conditioned, sigma_min(J_p) > 1e-2): sigma_min(J_f N_p)
    goes from about 0.1 down to 1e-10 over these 120 postures.

    Damped (the default force_pseudo_inverse, lambda_0 = w_0 = 0.02, and the
    default pseudo_inverse): ||(J_f N_p)^+|| <= 1 / (2 lambda) and C and Python
    agree to round-off (1e-10 relative; measured at most 1.1e-12).
    Undamped (both inverses exact): (J_f N_p)^+ amplifies the round-off of J
    (C's own chain vs Drake's) and of the projector by cond_A = sigma_max(J) /
    sigma_min(J_f N_p), up to 3e10 here: the two agree to 20 eps cond_A plus the
    1e-12 relative floor of well-conditioned samples (measured: at most 7.9 eps
    cond_A over 3 x 300 postures, seeds 1-3; docs/fmus.md)."""
    zero = cfg.PseudoInverseConfig(damping=0.0, manipulability_threshold=0.0)
    config = (cfg.DecoupledHybridController(null_space=cfg.PostureNullSpace(gain_per_s=1.0))
              if damped else
              cfg.DecoupledHybridController(pseudo_inverse=zero, force_pseudo_inverse=zero,
                                            null_space=cfg.PostureNullSpace(gain_per_s=1.0)))
    controller = _controller(yumi, config)
    rng = np.random.default_rng(12)
    sigmas = []
    with _fmu(controller_parameters(controller)) as fmu:
        for q in _near_singular_postures(rng, 120):
            inputs = list(_random_inputs(rng, q))
            inputs[5] = _mixed_selection(rng)
            python = controller.compute_command(*inputs)
            command, _ = _step(fmu, inputs)
            sigma, condition = _force_inverse_condition(controller, q, inputs[5])
            sigmas.append(sigma)
            scale = max(1.0, float(np.max(np.abs(python))))
            bound = (1e-10 if damped else 1e-12 + 20.0 * EPS * condition) * scale
            assert np.max(np.abs(command - python)) <= bound, (sigma, condition)
    # The postures did reach the singularity, and the damped region w < w_0.
    assert min(sigmas) < 1e-8 and np.mean(np.array(sigmas) < 0.02) > 0.5


def test_decoupled_fmu_keeps_the_position_rows_still(yumi):
    """The FMU's force correction lies in ker J_p (the decoupling, J_p (J_f N_p)^+ = 0):
    with x_e = 0 and no null-space input the command moves no position row,
    |J_p q'_r| <= 1e-12 |q'_r|, while the force rows move (checked with Drake's J)."""
    controller = _controller(yumi, cfg.DecoupledHybridController())
    plant, _ = yumi
    from hybrid_systems.control.switch_reference import pose_vector_from_transform
    rng = np.random.default_rng(13)
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    with _fmu(controller_parameters(controller)) as fmu:
        for _ in range(50):
            q = rng.uniform(lower, upper)
            inputs = list(_random_inputs(rng, q))
            X_WT, J = controller.tcp_kinematics(q)
            inputs[2] = pose_vector_from_transform(X_WT)
            inputs[5] = _mixed_selection(rng)
            command, _ = _step(fmu, inputs)
            position_rows = J[inputs[5] < 0.5] @ command
            assert np.max(np.abs(position_rows)) <= 1e-12 * max(1.0, np.max(np.abs(command)))
            assert np.max(np.abs(J[inputs[5] > 0.5] @ command)) > 1e-6


def test_fmu_kinematics_equal_drake_through_the_position_law(yumi):
    """A pure position sample with K_P = 1 returns J^+ x_e: with x_e = J dq the
    command is dq (J full row rank), which checks the FMU's own J against
    Drake's to round-off without the law's other terms."""
    config = cfg.ModifiedHybridController(position_gain_per_s=[1.0] * N)
    controller = _controller(yumi, config)
    rng = np.random.default_rng(7)
    with _fmu(controller_parameters(controller)) as fmu:
        for _ in range(50):
            q = rng.uniform(-1.5, 1.5, N)
            X_WT, J = controller.tcp_kinematics(q)
            from hybrid_systems.control.switch_reference import pose_vector_from_transform
            inputs = list(_random_inputs(rng, q))
            inputs[2] = pose_vector_from_transform(X_WT)  # x_e = 0
            inputs[5] = np.zeros(6)
            command, _ = _step(fmu, inputs)
            assert np.max(np.abs(command)) < 1e-12
            dp = 1e-3 * rng.normal(size=3)
            inputs[2] = inputs[2].copy()
            inputs[2][4:] += dp  # x_e = [0; dp]
            command, _ = _step(fmu, inputs)
            expected = np.linalg.pinv(J) @ np.concatenate([np.zeros(3), dp])
            assert np.allclose(command, expected, rtol=0, atol=1e-12)


def test_fmu_contact_switch_equals_python_transition():
    """The switch state machine over 400 samples of a force that crosses the
    threshold, dwells between release and threshold, and is lost for longer
    than return_to_position_after_s: the FMU's selection equals
    laws.contact_switch_transition's at every sample."""
    switch = cfg.ContactSwitchConfig(directions=["z", "rx"], threshold_N=0.3, threshold_N_m=0.05,
                                     release_threshold_N=0.1, return_to_position_after_s=0.2)
    Ts = 0.04
    parameters = {"sample_period": Ts, **switch_parameters(switch, Ts)}
    rng = np.random.default_rng(8)
    t = np.arange(400) * Ts
    force = np.zeros((400, 6))
    force[:, 5] = 0.35 * np.sin(0.9 * t) + 0.05 * rng.normal(size=400)
    force[:, 0] = 0.06 * np.sin(1.3 * t + 0.5)
    threshold = np.array([0.05] * 3 + [0.3] * 3)
    release = threshold * (0.1 / 0.3)
    switched = np.array([1, 0, 0, 0, 0, 1], dtype=bool)
    state = laws.SwitchState(np.zeros(6), np.full(6, np.nan), math.nan)
    modes = []
    with _fmu(parameters) as fmu:
        for k in range(400):
            state = laws.contact_switch_transition(
                state, np.abs(force[k]), t[k], switched=switched, threshold=threshold,
                release=release, return_after_s=0.2)
            inputs = (np.zeros(N), np.zeros(N), np.array([1.0, 0, 0, 0, 0, 0, 0]), np.zeros(6),
                      force[k], np.zeros(6), np.zeros(6))
            fmu.time = float(t[k])
            _, active = _step(fmu, inputs)
            assert active.tolist() == state.force_mode.tolist(), k
            modes.append(state.force_mode[5])
    assert 0.0 < np.mean(modes) < 1.0  # both modes visited, with returns
    assert np.count_nonzero(np.diff(modes) < 0) >= 2


def test_fmu_refuses_a_step_that_neither_is_nor_divides_one_sample(yumi):
    controller = _controller(yumi, cfg.ModifiedHybridController())
    from hybrid_systems.environments.fmi_description import FmuStepError
    with _fmu(controller_parameters(controller)) as fmu:
        with pytest.raises(FmuStepError, match="sample_period"):
            fmu.step(0.03)


def test_fmu_stepped_finer_samples_on_multiples_of_the_period_and_holds(yumi):
    """h = Ts / 40 (a co-simulation master at the plant step): the steps from k Ts give
    the command of one Ts step from the same inputs; the others hold it."""
    controller = _controller(yumi, cfg.ModifiedHybridController())
    rng = np.random.default_rng(7)
    q = rng.normal(scale=0.5, size=N)
    parameters = controller_parameters(controller)
    with _fmu(parameters) as coarse, _fmu(parameters) as fine:
        for k in range(3):
            inputs = _random_inputs(rng, q)
            expected, _ = _step(coarse, inputs)
            for j in range(40):
                command, _ = _step_by(fine, inputs if j == 0 else _random_inputs(rng, q),
                                      TS / 40)
                assert command.tolist() == expected.tolist(), (k, j)


def test_fmu_rejects_bad_parameters_with_their_names(yumi):
    controller = _controller(yumi, cfg.ModifiedHybridController())
    parameters = controller_parameters(controller)
    parameters["scheme"] = 4.0
    with pytest.raises(Exception, match=r"scheme must be 1 \(modified\), 2 \(classical\) or 3"):
        _fmu(parameters)


# --------------------------------------------------------------------------
# The archives: validation, fmutool, a run in fmpy


@pytest.mark.parametrize("version", [2, 3])
def test_controller_fmu_passes_fmpy_validation_and_fmutool(version):
    path = fmu_build.ensure_controller_fmu(N, version)
    assert validate_fmu(str(path)) == []
    exe = shutil.which("fmutool")
    if exe is None:
        pytest.skip("fmutool (fmu-manipulation-toolbox) is not installed")
    proc = subprocess.run([exe, "-input", str(path), "-check"], capture_output=True, text=True,
                          timeout=120)
    text = proc.stdout + proc.stderr
    assert "Generic Conformity Checks" in text, text
    assert proc.returncode == 0, text
    assert not [line for line in text.splitlines() if line.startswith(("ERROR", "WARNING"))]


@pytest.mark.parametrize("version", [2, 3])
def test_fmpy_simulate_fmu_runs_the_controller_like_the_python_law(yumi, version, tmp_path):
    """fmpy's own simulate_fmu (its master, not our FmuInstance) at Ts with
    constant inputs: the command at every step is the Python law's; the
    internal switch turns z to force control at the first sample (|f_z| > 0.3 N)."""
    import fmpy

    controller = _controller(yumi, cfg.ModifiedHybridController())
    switch = cfg.ContactSwitchConfig()
    parameters = controller_parameters(controller, switch_config=switch)
    q = np.array([0.3, -0.8, 0.2, 0.4, 0.1, 0.9, -0.2])
    X_WT, _ = controller.tcp_kinematics(q)
    from hybrid_systems.control.switch_reference import pose_vector_from_transform
    X_d = pose_vector_from_transform(X_WT) + np.array([0, 0, 0, 0, 0.01, -0.02, 0.005])
    F = np.array([0.0, 0.0, 0.0, 0.2, -0.1, 0.8])
    inputs_names, _ = controller_fmu_io_names(N)
    values = np.concatenate([q, np.zeros(N), F, X_d, np.zeros(6), np.zeros(6), np.zeros(6)])
    start = dict(parameters)
    start.update(dict(zip(inputs_names, values.tolist())))
    result = fmpy.simulate_fmu(str(fmu_build.ensure_controller_fmu(N, version)), start_time=0.0,
                               stop_time=0.4, step_size=0.04, output_interval=0.04,
                               start_values=start, output=[f"qdot_cmd_{i}" for i in
                                                           range(1, N + 1)] + ["selection_active_z"])
    selection = np.array([0, 0, 0, 0, 0, 1.0])
    python = controller.compute_command(q, np.zeros(N), X_d, None, F, selection, np.zeros(6))
    commands = np.array([[row[f"qdot_cmd_{i}"] for i in range(1, N + 1)] for row in result])
    assert len(result) >= 10
    assert np.allclose(commands[1:], python, rtol=0, atol=1e-12)
    assert result["selection_active_z"][1:].tolist() == [1.0] * (len(result) - 1)


# --------------------------------------------------------------------------
# In the Drake loop: the FmuController in place of the Python controller


def _run_both(file, name, version, tmp_path, scenario_text=None):
    from hybrid_systems.runner import run_scenario
    from hybrid_systems.scenario import load_scenario

    scenario, loaded, folder = load_scenario(file, name, scenario_text=scenario_text)
    out = {}
    for kind in ("python", "fmu"):
        s = copy.deepcopy(scenario)
        if kind == "fmu":
            s.controller.implementation = cfg.FmuImplementation(fmi_version=version)
        result = run_scenario(s, name=loaded, out_dir=tmp_path / kind, scenario_dir=folder,
                              progress=False, plot=False, write_signals=False)
        assert result.ok, result.metrics
        out[kind] = result
    return out["python"], out["fmu"]


def _assert_runs_agree(python, fmu):
    a, b = python.signals, fmu.signals
    assert a.shape == b.shape and list(a.columns) == list(b.columns)
    assert np.array_equal(a["time_s"].values, b["time_s"].values)
    commands = [c for c in a.columns if c.startswith("qdot_cmd_")]
    forces = [c for c in a.columns if c.endswith("_N") and ("force" in c)]
    assert commands and forces
    assert np.max(np.abs(a[commands].values - b[commands].values)) <= 1e-9
    difference = np.abs(a[forces].values - b[forces].values)
    assert np.nanmax(difference) <= 1e-6
    assert python.metrics.get("switch_time_s") == fmu.metrics.get("switch_time_s")


ROOT = Path(__file__).resolve().parents[1]
FIGURE_RUNS = [("fig3_damping_40", 2), ("fig4_damping_5", 3), ("fig5_designed", 2)]


@pytest.mark.parametrize("name,version", FIGURE_RUNS[:1])
def test_fig3_run_with_the_controller_fmu_equals_the_python_run(name, version, tmp_path):
    """Fig. 3 (switch, hysteresis, return to position control) in the Drake
    loop: every logged command within 1e-9 rad/s, every force within 1e-6 N."""
    _assert_runs_agree(*_run_both(ROOT / "scenarios" / f"{name}.yaml", name, version, tmp_path))


@pytest.mark.slow
@pytest.mark.parametrize("name,version", FIGURE_RUNS[1:])
def test_fig4_fig5_runs_with_the_controller_fmu_equal_the_python_runs(name, version, tmp_path):
    _assert_runs_agree(*_run_both(ROOT / "scenarios" / f"{name}.yaml", name, version, tmp_path))


#: The Fig. 5 experiment with the decoupled scheme (its D_z designed as the modified's).
DECOUPLED = "{controller: !DecoupledHybridController {period_s: 0.04}}"


@pytest.mark.parametrize("version", [2, pytest.param(3, marks=pytest.mark.slow)])
def test_decoupled_fig5_run_with_the_controller_fmu_equals_the_python_run(version, tmp_path):
    """The decoupled Fig. 5 run (3 s: approach, impact, switch, f_d = 0 regulation) with
    the DecoupledFmuController in the loop: every logged command within 1e-9 rad/s of
    the Python DecoupledForceMotionController's, every force within 1e-6 N."""
    python, fmu = _run_both(ROOT / "scenarios" / "fig5_designed.yaml", "fig5_designed", version,
                            tmp_path, scenario_text=DECOUPLED)
    from hybrid_systems.control.decoupled import DecoupledForceMotionController
    from hybrid_systems.control.fmu_controller import DecoupledFmuController
    assert type(python.station.systems["controller"]) is DecoupledForceMotionController
    assert type(fmu.station.systems["controller"]) is DecoupledFmuController
    assert fmu.station.systems["controller"].fmu_parameters["scheme"] == 3.0
    assert python.metrics.get("switch_time_s") is not None  # the run did reach the contact
    _assert_runs_agree(python, fmu)


@pytest.mark.slow
def test_peg_in_hole_run_with_the_controller_fmu_equals_the_python_run(tmp_path):
    """The assembly task drives the FMU's selection and f_d inputs (its own
    switch off); 6 s at Ts = 4 ms with the peg's point contact, classical
    scheme. (The modified-scheme run, assembly_hybrid_offset_1mm, amplifies
    round-off in its stick-slip phase: a 1-ulp change of the Python command
    alone moves it by as much as the FMU does; docs/fmus.md.)"""
    python, fmu = _run_both(ROOT / "scenarios" / "assembly_peg_in_hole.yaml",
                            "assembly_classical_offset_1mm", 2, tmp_path)
    _assert_runs_agree(python, fmu)
    assert python.metrics["assembly"]["success"] == fmu.metrics["assembly"]["success"]


# --------------------------------------------------------------------------
# hybrid-sim export-controller


def test_export_controller_writes_fmus_whose_start_values_are_the_scenario(tmp_path):
    """The exported FMU, run with its start values only (no parameter set by
    us), computes the Python controller's command of the resolved scenario."""
    from hybrid_systems.cli import main
    from hybrid_systems.controller_export import controller_start_values
    from hybrid_systems.resolve import resolve_scenario
    from hybrid_systems.scenario import load_scenario

    file = ROOT / "scenarios" / "fig5_designed.yaml"
    assert main(["export-controller", str(file), "--scenario", "fig5_designed",
                 "--out", str(tmp_path)]) == 0
    readme = (tmp_path / "README.md").read_text()
    for needed in ("tool exerts on the environment", "wrench_measured_fz", "qdot_cmd_7",
                   "sample_period = 0.04 s", "damping_z = 163.4"):
        assert needed in readme, needed
    scenario, _, folder = load_scenario(file, "fig5_designed")
    resolved = resolve_scenario(scenario, folder)
    values, controller = controller_start_values(resolved)
    assert values["damping_z"] == resolved.damping_per_direction["z"]
    inputs_names, outputs = controller_fmu_io_names(N)
    for version in (2, 3):
        path = tmp_path / f"HybridController7_fmi{version}.fmu"
        assert validate_fmu(str(path)) == []
        rng = np.random.default_rng(version)
        with FmuInstance(path, inputs=inputs_names, outputs=outputs) as fmu:
            state = laws.SwitchState(np.zeros(6), np.full(6, np.nan), math.nan)
            for k in range(20):
                q = resolved.q0 + 0.05 * rng.normal(size=N)
                inputs = list(_random_inputs(rng, q))
                inputs[6] = np.zeros(6)
                state = laws.contact_switch_transition(
                    state, np.abs(inputs[4]), k * TS, switched=np.eye(6)[5] > 0,
                    threshold=np.array([0.05] * 3 + [0.3] * 3),
                    release=np.array([0.05] * 3 + [0.3] * 3) * (0.1 / 0.3), return_after_s=0.2)
                inputs[5] = state.force_mode
                command, active = _step(fmu, inputs)
                assert active.tolist() == state.force_mode.tolist()
                python = controller.compute_command(*inputs)
                assert np.max(np.abs(command - python)) < 1e-10 * max(1, np.max(np.abs(python)))


def test_export_controller_writes_the_decoupled_scheme(tmp_path):
    """A decoupled scenario (gain-weighted position part) exports with scheme = 3, its
    force_pseudo_inverse, position_inverse and k_bar; the FMU
    run on its start values computes the Python decoupled law, and the README names it."""
    from hybrid_systems.cli import main
    from hybrid_systems.controller_export import controller_start_values
    from hybrid_systems.resolve import resolve_scenario
    from hybrid_systems.scenario import load_scenario

    file = ROOT / "scenarios" / "fig5_designed.yaml"
    text = ("{controller: !DecoupledHybridController {period_s: 0.04, "
            "force_pseudo_inverse: {damping: 0.03, manipulability_threshold: 0.05}, "
            "position_inverse: gain_weighted, cartesian_position_gain_per_s: 7.5}}")
    assert main(["export-controller", str(file), "--scenario", "fig5_designed",
                 "--scenario_text", text, "--out", str(tmp_path)]) == 0
    readme = (tmp_path / "README.md").read_text()
    for needed in ("decoupled (modified position part", "(S J N_p)^+", "lambda = 0.03",
                   "manipulability 0.05 of S J N_p", "damping_z = 163.4",
                   "gain-weighted (position_inverse = 1)", "k_bar = 7.5 1/s"):
        assert needed in readme, needed
    scenario, _, folder = load_scenario(file, "fig5_designed", scenario_text=text)
    resolved = resolve_scenario(scenario, folder)
    values, controller = controller_start_values(resolved)
    assert isinstance(controller, DecoupledForceMotionController)
    assert (values["scheme"], values["force_pinv_damping"],
            values["force_manipulability_threshold"], values["position_inverse"],
            values["cartesian_position_gain"]) == (3.0, 0.03, 0.05, 1.0, 7.5)
    inputs_names, outputs = controller_fmu_io_names(N)
    rng = np.random.default_rng(23)
    with FmuInstance(tmp_path / "HybridController7_fmi3.fmu", inputs=inputs_names,
                     outputs=outputs) as fmu:
        for k in range(20):
            inputs = list(_random_inputs(rng, resolved.q0 + 0.05 * rng.normal(size=N)))
            inputs[4] = np.zeros(6)  # below every switch threshold: the switch stays off
            inputs[6] = np.zeros(6)
            command, active = _step(fmu, inputs)
            inputs[5] = active
            python = controller.compute_command(*inputs)
            assert np.max(np.abs(command - python)) < 1e-10 * max(1, np.max(np.abs(python)))


def test_export_controller_refuses_a_compliant_controller(tmp_path, capsys):
    from hybrid_systems.cli import main

    code = main(["export-controller", str(ROOT / "scenarios" / "assembly_peg_in_hole.yaml"),
                 "--scenario", "assembly_admittance_offset_1mm", "--out", str(tmp_path)])
    assert code == 2
    err = capsys.readouterr().err
    assert "controller" in err and "ModifiedHybridController" in err and "Admittance" in err


def test_fmu_controller_stops_a_run_whose_fmu_switch_disagrees_with_the_station(
        tmp_path, monkeypatch):
    """The station's Python switch checks the FMU's own at every sample: an FMU
    switch with another threshold (0.9 N instead of 0.3 N) makes the run fail
    at the sample where the two part, instead of reporting a run the Python
    path would not have made."""
    from hybrid_systems.control import fmu_controller
    from hybrid_systems.runner import run_scenario
    from hybrid_systems.scenario import load_scenario

    original = fmu_controller.switch_parameters

    def shifted(switch_config, period_s):
        values = original(switch_config, period_s)
        values["switch_threshold_force"] = 0.9
        return values

    monkeypatch.setattr(fmu_controller, "switch_parameters", shifted)
    scenario, name, folder = load_scenario(ROOT / "scenarios" / "fig3_damping_40.yaml")
    scenario.controller.implementation = cfg.FmuImplementation()
    scenario.duration_s = 1.0
    result = run_scenario(scenario, name=name, out_dir=tmp_path, scenario_dir=folder,
                          progress=False, plot=False, write_signals=False)
    assert not result.ok
    assert "contact switch selected" in result.metrics["reason"]
    assert "t = 0.32 s" in result.metrics["reason"]  # the Python switch's sample


def test_fmu_controller_refuses_to_go_back_in_time(yumi):
    from hybrid_systems.control.fmu_controller import FmuController
    from hybrid_systems.errors import SimulationError

    plant, instance = yumi
    controller = FmuController(plant, cfg.ModifiedHybridController(), model_instance=instance,
                               time_constants_s=[0.03] * N, q_rest=np.zeros(N))
    context = controller.CreateDefaultContext()
    X_WT, _ = controller.tcp_kinematics(np.zeros(N))
    from hybrid_systems.control.switch_reference import pose_vector_from_transform
    for name, value in (("estimated_state", np.full(2 * N, 0.1)),
                        ("X_WT_desired", pose_vector_from_transform(X_WT)),
                        ("V_WT_desired", np.zeros(6)), ("F_TCP_W_measured", np.zeros(6)),
                        ("selection", np.zeros(6)), ("F_TCP_W_desired", np.zeros(6))):
        controller.GetInputPort(name).FixValue(context, value)
    for k in range(3):
        context.SetTime(k * TS)
        first = controller.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0).get_value()
    python = controller.compute_command(np.full(N, 0.1), np.full(N, 0.1),
                                        pose_vector_from_transform(X_WT), None, np.zeros(6),
                                        np.zeros(6), np.zeros(6))
    assert np.allclose(first, python, rtol=0, atol=1e-12)
    context.SetTime(TS)
    with pytest.raises(SimulationError, match="cannot go to"):
        controller.EvalUniquePeriodicDiscreteUpdate(context)
    controller.close()


def _panda_robot():
    from hybrid_systems.scenario import load_scenario
    scenario, _, _ = load_scenario(ROOT / "scenarios" / "panda_fig3_damping_40.yaml")
    return scenario.robot


@pytest.mark.parametrize("robot,task", [
    ("planar3", ["x", "y"]),                  # k = 2 < n = 3
    ("planar3", ["rz", "x", "y"]),            # k = n = 3
    ("planar3", ["rx", "ry", "rz", "x", "y", "z"]),  # k = 6 > n = 3: rank 3, the columns side
    ("panda", ["rx", "ry", "rz", "x", "y", "z"]),     # another 7-joint chain (SerialArm)
])
def test_fmu_command_equals_python_law_on_other_arms(robot, task, tmp_path):
    """Other chains through the same parameters: the planar 3-joint arm (also
    with more task rows than joints, where the Jacobi SVD rotates J's columns
    and the zero singular values are cut at max(k, n) eps sigma_max) and the
    Franka Panda read from its URDF."""
    robot_config = cfg.PlanarArm() if robot == "planar3" else _panda_robot()
    plant, instance, _ = robot_plant(cfg.Scenario(robot=robot_config))
    n = plant.num_positions(instance)
    config = cfg.ModifiedHybridController(task_directions=task,
                                          null_space=cfg.PostureNullSpace(gain_per_s=0.5))
    controller = HybridForceMotionController(plant, config, model_instance=instance,
                                             time_constants_s=[0.03] * n, q_rest=np.zeros(n))
    inputs_names, outputs = controller_fmu_io_names(n)
    path = fmu_build.build_controller_fmu(n, 2, out_dir=tmp_path)
    rng = np.random.default_rng(11)
    with FmuInstance(path, inputs=inputs_names, outputs=outputs,
                     parameters=[cfg.FmuParameter(name=k, value=v)
                                 for k, v in controller_parameters(controller).items()]) as fmu:
        for k in range(100):
            # Also the stretched q = 0, where the planar arm's x row is zero exactly.
            q = np.zeros(n) if k < 3 else rng.uniform(-2.0, 2.0, n)
            v = 0.3 * rng.normal(size=n)
            X_WT, _ = controller.tcp_kinematics(q)
            from hybrid_systems.control.switch_reference import pose_vector_from_transform
            X_d = pose_vector_from_transform(X_WT) + np.concatenate(
                [0.05 * rng.normal(size=4), 0.02 * rng.normal(size=3)])
            F, F_d = rng.normal(size=6), rng.normal(size=6)
            selection = rng.integers(0, 2, 6).astype(float)
            python = controller.compute_command(q, v, X_d, None, F, selection, F_d)
            fmu.input_values[:] = np.concatenate(
                [q, v, F, X_d, np.zeros(6), F_d, selection]).tolist()
            command = np.array(fmu.step(TS)[:n])
            assert np.max(np.abs(command - python)) < 1e-10 * max(1.0, np.max(np.abs(python)))
