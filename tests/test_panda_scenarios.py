"""Any serial arm in a scenario: `robot: !SerialArm {...}` from the schema to the station,
the analysis and design reports from the plant, the self-motion posture option, and the
Panda's Fig. 3-5 scenarios (docs/arms.md, docs/full_loop_design.md)."""

import copy
import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest

from hybrid_systems import config as cfg
from hybrid_systems.analysis import kinematics as hand
from hybrid_systems.analysis.full_loop import design_full_loop_damping, full_loop
from hybrid_systems.resolve import resolve_scenario
from hybrid_systems.robots import num_joints, robot_kinematics, robot_mass_matrices
from hybrid_systems.errors import ScenarioError
from hybrid_systems.scenario import dump_scenario, load_scenario
from hybrid_systems.validation import validate_scenario
from hybrid_systems.serial_arm import PANDA_HOME_Q, PANDA_MODEL_PATH, SerialArmError

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
PANDA_FIG5 = SCENARIOS / "panda_fig5_designed.yaml"   # the Fig. 5 scenario, home posture


def _panda(name="panda_fig5_designed", file=None, text=None, validate=True):
    """A shipped Panda scenario: scenarios/<name>.yaml holds the scenario <name>."""
    file = SCENARIOS / f"{name}.yaml" if file is None else file
    return load_scenario(file, name, scenario_text=text, validate=validate)


def _problems(scenario, scenario_dir=SCENARIOS):
    return {p.path: p.message for p in validate_scenario(scenario, scenario_dir=scenario_dir)}


# ---------------------------------------------------------------- schema and resolution


def test_serial_arm_scenario_takes_its_joints_and_home_posture_from_the_robot():
    s, _, folder = _panda()
    assert isinstance(s.robot, cfg.SerialArm)
    assert num_joints(s) == 7
    r = resolve_scenario(s, folder)
    assert np.array_equal(r.q0, np.array(PANDA_HOME_Q))
    # Without initial_joint_positions_rad the posture is home_q (none is given in the file).
    assert s.initial_joint_positions_rad == list(s.robot.home_q)
    # The 1-D design ran on the Panda's own plant: equal T_VR give the YuMi's value.
    assert r.design.D_N_s_per_m[0] == pytest.approx(163.419, abs=1e-3)


def test_a_six_joint_default_loop_is_sized_to_the_arm(tmp_path):
    s, _, _ = _panda(text="{robot: !SerialArm {home_q: [0, -0.3, 0, -2.2, 0, 1.9, 0.785]}, "
                          "velocity_loop: !IdealVelocityLoop {}}")
    assert len(s.velocity_loop.time_constants_s) == 7
    three = cfg.Scenario(robot=cfg.SerialArm(home_q=[0.0, 0.1, 0.2]),
                         initial_joint_positions_rad=None)
    from hybrid_systems.robots import apply_robot_defaults
    apply_robot_defaults(three)
    assert three.velocity_loop.time_constants_s == [cfg.DEFAULT_T_VR_S] * 3
    assert three.initial_joint_positions_rad == [0.0, 0.1, 0.2]


@pytest.mark.parametrize("override, field, words", [
    ("{model_file: no_such_arm.urdf}", "robot.model_file", ["not found", "franka_panda.urdf"]),
    ("{base_frame: panda_base}", "robot.base_frame", ["no base frame 'panda_base'",
                                                       "panda_link0"]),
    ("{flange_frame: panda_link9}", "robot.flange_frame", ["no flange frame", "panda_link8"]),
    ("{tcp_frame: tool_centre}", "robot.tcp_frame", ["no TCP frame", "tcp"]),
    ("{sensor_weld: wrist_sensor}", "robot.sensor_weld", ["no weld joint 'wrist_sensor'",
                                                          "ft_sensor_weld"]),
    ("{home_q: [0.0, 0.1]}", "robot.home_q", ["home_q has 2 values", "panda_joint7"]),
    ("{joint_order: [panda_joint2, panda_joint1, panda_joint3, panda_joint4, panda_joint5, "
     "panda_joint6, panda_joint7]}", "robot.joint_order", ["not the chain's order"]),
])
def test_a_model_that_lacks_what_is_needed_is_a_problem_at_its_field(override, field, words):
    s, _, _ = _panda()
    fields = yaml_fields(override)
    s.robot = dataclasses.replace(s.robot, **fields)
    if "home_q" in fields:
        s.initial_joint_positions_rad = list(fields["home_q"])
        s.velocity_loop.time_constants_s = [0.03] * len(fields["home_q"])
    problems = _problems(s)
    assert field in problems, problems
    for word in words:
        assert word in problems[field]
    with pytest.raises(ScenarioError, match=field.replace(".", r"\.")):
        resolve_scenario(s, SCENARIOS)


def yaml_fields(text):
    import yaml
    return yaml.safe_load(text)


def test_branches_and_non_revolute_joints_are_named(tmp_path):
    text = PANDA_MODEL_PATH.read_text()
    bad = text.replace('<joint name="panda_joint3" type="revolute">',
                       '<joint name="panda_joint3" type="prismatic">')
    assert bad != text
    (tmp_path / "arm.urdf").write_text(bad)
    s, _, _ = _panda()
    s.robot = dataclasses.replace(s.robot, model_file="arm.urdf")
    problems = _problems(s, tmp_path)
    assert "panda_joint3" in problems["robot.model_file"]
    assert "prismatic" in problems["robot.model_file"]


def test_a_tool_without_the_tool_tip_geometry_is_a_problem_for_a_native_environment(tmp_path):
    text = PANDA_MODEL_PATH.read_text()
    bad = text.replace('<collision name="tool_tip">', '<collision name="finger_pad">')
    assert bad != text
    (tmp_path / "arm.urdf").write_text(bad)
    s, _, _ = _panda()
    s.robot = dataclasses.replace(s.robot, model_file="arm.urdf")
    message = _problems(s, tmp_path)["robot.model_file"]
    assert "'panda_hand' has no collision geometry named 'tool_tip'" in message
    assert "finger_pad" in message
    s.environment = cfg.NoEnvironment()
    s.gain_design = None
    assert _problems(s, tmp_path) == {}     # free motion touches nothing


def test_the_controller_must_control_the_robots_tcp():
    s, _, _ = _panda()
    s.controller.tcp_frame = "panda_hand"
    assert "robot.tcp_frame = 'tcp'" in _problems(s)["controller.tcp_frame"]


def test_a_model_beside_the_scenario_is_found_there_and_made_absolute(tmp_path):
    shutil.copy(PANDA_MODEL_PATH, tmp_path / "my_arm.urdf")
    text = PANDA_FIG5.read_text().replace("model_file: franka_panda.urdf",
                                          "model_file: my_arm.urdf")
    (tmp_path / "s.yaml").write_text(text)
    s, name, folder = load_scenario(tmp_path / "s.yaml", "panda_fig5_designed")
    r = resolve_scenario(s, folder)
    assert r.scenario.robot.model_file == str((tmp_path / "my_arm.urdf").resolve())
    again = tmp_path / "resolved.yaml"
    again.write_text(dump_scenario(r.scenario, name))
    assert not validate_scenario(load_scenario(again, name)[0], scenario_dir=ROOT)


# ---------------------------------------------------------------- station


def test_the_station_takes_sensor_tcp_and_tool_body_from_the_arm():
    from hybrid_systems.station import MakeHybridStation
    s, _, folder = _panda()
    station = MakeHybridStation(s, scenario_dir=folder)
    info = station.arm_info
    assert info.tool_body_name == "panda_hand" and info.sensor_weld.name() == "ft_sensor_weld"
    assert station.systems["environment"].tool_body_name == "panda_hand"
    # The TCP at the Panda home (docs/arms.md), second way: the plant kinematics.
    np.testing.assert_allclose(station.X_WT0.translation(), [0.4635, 0.0, 0.3678], atol=1e-4)
    kin = robot_kinematics(s.robot)
    np.testing.assert_allclose(kin.tcp_pose(np.array(PANDA_HOME_Q))[:3, 3],
                               station.X_WT0.translation(), atol=1e-12)
    # The sensor compensates the tool beyond the weld: the hand, 0.73 kg (assumed, docs/arms.md).
    assert station.systems["sensor"].tool_mass_kg == pytest.approx(0.73, abs=1e-12)


# ---------------------------------------------------------------- analysis from the plant


def test_yumi_kinematics_and_mass_matrix_from_the_plant_equal_the_hand_written_ones():
    kin = robot_kinematics(cfg.YumiRightArm())
    q = kin.random_postures(300, seed=3)
    assert np.abs(kin.tcp_jacobian(q) - hand.tcp_jacobian(q)).max() < 1e-12
    assert np.abs(kin.tcp_pose(q) - hand.tcp_pose(q)).max() < 1e-12
    from hybrid_systems.analysis.bounds import yumi_mass_matrix
    from hybrid_systems.serial_arm import mass_matrices, yumi_right_arm_config
    assert np.abs(mass_matrices(yumi_right_arm_config(), q[:20])
                  - yumi_mass_matrix(q[:20])).max() < 1e-12
    assert robot_kinematics(cfg.YumiRightArm()) is kin     # read once


class _HandKinematics:
    """The hand-written YuMi kinematics behind the PlantKinematics interface."""

    def __init__(self, kin):
        self.kin = kin
        self.joint_names, self.num_joints = kin.joint_names, kin.num_joints
        self.position_lower_rad, self.position_upper_rad = (kin.position_lower_rad,
                                                            kin.position_upper_rad)

    def tcp_jacobian(self, q):
        return hand.tcp_jacobian(q)

    def random_postures(self, *a, **k):
        return self.kin.random_postures(*a, **k)


def _flat(x, path=""):
    if isinstance(x, dict):
        for k, v in x.items():
            yield from _flat(v, f"{path}.{k}")
    elif isinstance(x, (list, tuple)):
        for i, v in enumerate(x):
            yield from _flat(v, f"{path}[{i}]")
    else:
        yield path, x


def test_yumi_analyze_report_from_the_plant_equals_the_hand_written_kinematics(monkeypatch):
    """Every number to 1e-12, except the continuous eigenvalues: with 4 K_P T_VR = 1 the
    joint modes are defective double poles at -1/(2 T_VR), which eigvals resolves only to
    O(sqrt(eps)) (docs/arms.md; Jacobians 2e-16 apart move them 5e-7): there 1e-5."""
    from hybrid_systems import scenario_analysis as sa
    s, _, folder = load_scenario(SCENARIOS / "fig5_designed.yaml")
    plant = sa.analyze_scenario(s, scenario_dir=folder)["json"]
    kin = robot_kinematics(s.robot)
    monkeypatch.setattr(sa, "scenario_kinematics", lambda scenario: _HandKinematics(kin))
    handed = sa.analyze_scenario(s, scenario_dir=folder)["json"]
    a, b = dict(_flat(plant)), dict(_flat(handed))
    assert a.keys() == b.keys()
    defective = 0
    for key, value in a.items():
        if isinstance(value, float):
            tol = 1e-5 if key.startswith((".eigenvalues", ".max_real_part",
                                          ".full_loop.continuous_poles")) else 1e-12
            defective += tol == 1e-5
            assert abs(value - b[key]) <= tol * max(1.0, abs(value)), key
        else:
            assert value == b[key], key
    assert defective > 10


def test_analyze_reports_the_full_loop_and_the_coupling_map_of_both_arms(tmp_path):
    from hybrid_systems.scenario_analysis import analyze_scenario
    yumi = analyze_scenario(load_scenario(SCENARIOS / "fig5_designed.yaml")[0],
                            scenario_dir=SCENARIOS, out_dir=tmp_path / "y")
    panda = analyze_scenario(_panda()[0], scenario_dir=SCENARIOS, out_dir=tmp_path / "p")
    # docs/full_loop_design.md: c and the sampled slow pole at each home posture.
    assert yumi["json"]["full_loop"]["coupling"][0][0] == pytest.approx(0.6592, abs=1e-4)
    assert yumi["json"]["full_loop"]["slow_pole_z"][0] == pytest.approx(0.94502, abs=1e-5)
    assert panda["json"]["full_loop"]["coupling"][0][0] == pytest.approx(0.8101, abs=1e-4)
    assert panda["json"]["full_loop"]["slow_pole_z"][0] == pytest.approx(0.97137, abs=1e-5)
    # The bound of section 3 (no D lifts the slow pole above it) holds at the posture.
    for report in (yumi, panda):
        loop, bound = report["json"]["full_loop"], report["json"]["slow_pole_bound"]
        assert loop["discrete_decay_rate_per_s"] < bound["rate_bound_sampled_per_s"]
        assert "coupling map" in report["text"] and "every pole" in report["text"]
        assert any(p.endswith("coupling_map.png") for p in report["plots"])
        assert any(p.endswith("stability_map.png") for p in report["plots"])
    assert yumi["json"]["coupling_map"]["postures"] == 149
    assert panda["json"]["coupling_map"]["postures"] == 164
    # Both arms in each report: the other arm's map equals its own scenario's.
    assert yumi["json"]["coupling_map_other_arms"]["SerialArm franka_panda.urdf"] == \
        panda["json"]["coupling_map"]
    assert panda["json"]["coupling_map_other_arms"]["YumiRightArm"] == yumi["json"]["coupling_map"]
    assert yumi["json"]["coupling_map"]["coupling_median"] == pytest.approx(0.895, abs=1e-3)
    assert panda["json"]["coupling_map"]["coupling_median"] == pytest.approx(0.877, abs=1e-3)
    assert panda["json"]["joint_names"][0] == "panda_joint1"
    # Second way: the full loop computed here from the plant Jacobian.
    kin = robot_kinematics(_panda()[0].robot)
    loop = full_loop(kin.tcp_jacobian(np.array(PANDA_HOME_Q)), time_constants_s=[0.03] * 7,
                     force_directions=["z"], task_directions=list(cfg.DIRECTION_NAMES),
                     damping=[163.4190956688], stiffness_N_per_m=1000.0 * 1e5 / (1000.0 + 1e5),
                     position_gain_per_s=[0.25 / 0.03] * 7, period_s=0.04)
    assert loop.slow_pole_z.real == pytest.approx(panda["json"]["full_loop"]["slow_pole_z"][0],
                                                  abs=1e-9)


def test_design_prints_both_designs_and_says_the_promise_is_not_kept(tmp_path):
    from hybrid_systems.scenario_analysis import design_scenario
    s, name, folder = _panda()
    report = design_scenario(s, name=name, out_dir=tmp_path, scenario_dir=folder)
    data, text = report["json"], report["text"]
    assert not data["one_d_promise"]["promise_kept"]
    assert data["one_d_promise"]["promised_rate_per_s"] == pytest.approx(13.7, abs=0.05)
    assert data["one_d_promise"]["delivered_rate_per_s"] == pytest.approx(0.726, abs=1e-3)
    assert "WARNING: the 1-D rule promises" in text and "full-loop design of D" in text
    at = data["full_loop_design"]["at_delivered_damping"]
    # At P = 0 the 1-D D is already the fastest at the damping it delivers (monotone trade-off).
    assert at["D_N_s_per_m"][0] == pytest.approx(data["D_N_s_per_m"][0], rel=2e-3)
    assert not data["full_loop_design"]["at_requested_damping"]["target_met"]


# ---------------------------------------------------------------- the self-motion posture


def test_the_least_coupled_posture_is_resolved_once_and_keeps_the_tcp_pose(tmp_path):
    s, name, folder = _panda("panda_fig5_least_coupled")
    r = resolve_scenario(s, folder)
    assert r.scenario.initial_posture_optimization is None
    assert r.posture_optimization.coupling_start == pytest.approx(0.8101, abs=1e-4)
    assert r.posture_optimization.coupling_best == pytest.approx(0.6571, abs=1e-3)
    kin = robot_kinematics(s.robot)
    assert np.abs(kin.tcp_pose(r.q0) - kin.tcp_pose(np.array(PANDA_HOME_Q))).max() < 1e-10
    assert np.all(r.q0 > kin.position_lower_rad + 0.1)
    assert np.all(r.q0 < kin.position_upper_rad - 0.1)
    # Second way: c at the resolved posture from the plant Jacobian.
    from hybrid_systems.analysis.full_loop import coupling
    c = coupling(kin.tcp_jacobian(r.q0), force_directions=["z"],
                 task_directions=list(cfg.DIRECTION_NAMES))
    assert float(c[0, 0]) == pytest.approx(r.posture_optimization.coupling_best, abs=1e-12)
    # The resolved scenario holds the posture: loading it again changes nothing.
    path = tmp_path / "resolved.yaml"
    path.write_text(dump_scenario(r.scenario, name))
    again = resolve_scenario(load_scenario(path, name)[0], tmp_path)
    assert np.array_equal(again.q0, r.q0) and again.posture_optimization is None
    assert s.initial_posture_optimization is not None      # the caller's copy is untouched


@pytest.mark.parametrize("text, field", [
    ("{initial_posture_optimization: {objective: fastest}}",
     "initial_posture_optimization.objective"),
    ("{initial_posture_optimization: {step_rad: 0.0}}", "initial_posture_optimization.step_rad"),
    ("{initial_posture_optimization: {}, controller: !ModifiedHybridController "
     "{task_directions: [x, y, z]}}", "initial_posture_optimization"),
])
def test_posture_option_problems(text, field):
    s, _, _ = _panda(text=text, validate=False)
    assert field in _problems(s)


def test_full_loop_design_scenario_holds_the_designed_d():
    s, _, folder = _panda("panda_fig5_full_loop_design")
    r = resolve_scenario(s, folder)
    kin = robot_kinematics(s.robot)
    res = design_full_loop_damping(
        kin.tcp_jacobian(r.q0), time_constants_s=r.time_constants_assumed_s,
        force_directions=["z"], task_directions=list(cfg.DIRECTION_NAMES),
        stiffness_N_per_m=r.stiffness_estimate_N_per_m, position_gain_per_s=r.position_gain_per_s,
        velocity_feedback=[0.5], period_s=0.04, target_damping_ratio=0.564)
    assert res.D_N_s_per_m[0] == pytest.approx(r.damping_per_direction["z"], abs=2e-3)


# ---------------------------------------------------------------- against the station


def _fit_rate(run, start_s=0.8, period_s=0.04):
    from scipy.optimize import curve_fit
    t = run.signals["time_s"].to_numpy()
    f = run.signals["contact_force_z_N"].to_numpy()
    on = (np.abs(t / period_s - np.round(t / period_s)) < 1e-6) & (t >= start_s)
    p, _ = curve_fit(lambda x, a, r, f_inf: f_inf + a * np.exp(r * (x - start_s)), t[on], f[on],
                     p0=[-0.4, -1.0, -0.3], maxfev=20000)
    return p[1], p[2]


def _predicted_rate(scenario, folder):
    from hybrid_systems.scenario_analysis import contact_loop_inputs, _loop_kwargs
    inputs, _ = contact_loop_inputs(scenario, folder)
    loop = full_loop(inputs["J"], damping=inputs["damping"], **_loop_kwargs(inputs))
    return -np.log(abs(loop.slow_pole_z)) / 0.04


def test_panda_fig5_decays_with_the_full_loop_slow_pole(tmp_path):
    from hybrid_systems.runner import run_scenario
    s, name, folder = _panda()
    run = run_scenario(s, name=name, progress=False, out_dir=tmp_path, scenario_dir=folder)
    assert run.ok
    rate, f_inf = _fit_rate(run)
    predicted = _predicted_rate(s, folder)
    assert predicted == pytest.approx(0.7263, abs=1e-3)
    assert -rate == pytest.approx(predicted, rel=0.03)     # measured 0.737 (1.5 %)
    assert f_inf == pytest.approx(-0.3, abs=0.01)          # decays to the deadband's edge


@pytest.mark.slow
@pytest.mark.parametrize("name, predicted, settling_below_s", [
    ("panda_fig5_least_coupled", 1.4245, 2.0),
    ("panda_fig5_full_loop_design", 2.4915, 1.0),
])
def test_redundancy_and_full_loop_design_against_the_station(tmp_path, name, predicted,
                                                             settling_below_s):
    from hybrid_systems.runner import run_scenario
    s, _, folder = _panda(name)
    run = run_scenario(s, name=name, progress=False, out_dir=tmp_path, scenario_dir=folder)
    assert run.ok
    assert _predicted_rate(s, folder) == pytest.approx(predicted, abs=1e-3)
    assert -_fit_rate(run)[0] == pytest.approx(predicted, rel=0.03)
    # Home posture, same experiment: 3.284 s (force_settling_time_s).
    assert run.metrics["force_settling_time_s"] < settling_below_s


def test_servo_inertia_and_scenario_jacobian_of_any_arm():
    from hybrid_systems.analysis.simulated import scenario_jacobian
    from hybrid_systems.errors import ConfigError
    from hybrid_systems.serial_arm import franka_panda_config, mass_matrices
    from hybrid_systems.velocity_loop import arm_joint_inertia
    q = np.array(PANDA_HOME_Q)
    inertia = arm_joint_inertia(q, arm=franka_panda_config())
    np.testing.assert_allclose(inertia, np.diag(mass_matrices(franka_panda_config(), q)),
                               rtol=1e-12)
    # Reflected rotor inertia is in it: 100^2 * 1.5e-5 = 0.15 kg m^2 on joints 1-4.
    assert np.all(inertia[:4] > 0.15)
    with pytest.raises(ConfigError, match="either arm"):
        arm_joint_inertia(q, arm=franka_panda_config(), model_path="x.urdf")
    s, _, _ = _panda()
    np.testing.assert_allclose(scenario_jacobian(s), robot_kinematics(s.robot).tcp_jacobian(q),
                               atol=0)
    yumi = load_scenario(SCENARIOS / "fig5_designed.yaml")[0]
    assert np.abs(scenario_jacobian(yumi)
                  - hand.tcp_jacobian(np.array(yumi.initial_joint_positions_rad))).max() < 1e-12


@pytest.mark.parametrize("config, bound", [
    (cfg.IdealVelocityLoop(), 0.01),     # the lag itself: within 0.01 % measured
    (cfg.PiVelocityLoop(), 0.06),        # PI gains from the Panda's own inertias
], ids=["ideal", "pi"])
def test_the_panda_velocity_loop_is_identified_on_its_own_plant(config, bound):
    from hybrid_systems.serial_arm import franka_panda_config
    from hybrid_systems.velocity_loop import identify_velocity_loop
    result = identify_velocity_loop(config=config, arm=franka_panda_config(),
                                    joints=["panda_joint1", "panda_joint4", 6])
    assert [j.joint for j in result.joints] == ["panda_joint1", "panda_joint4", "panda_joint7"]
    for joint in result.joints:
        assert joint.design_time_constant_s == pytest.approx(0.03)
        assert abs(joint.relative_deviation) < bound, joint
    with pytest.raises(Exception, match="unknown joint"):
        identify_velocity_loop(config=config, arm=franka_panda_config(), joints=["yumi_joint_1_r"])


def test_the_instability_search_runs_on_any_arm_from_its_plant():
    """Unequal T_VR (critical K_P per joint): the classical scheme is unstable at some
    Panda postures, the modified one never; the YuMi counts equal the hand-written search's."""
    from hybrid_systems.analysis.instability import (YUMI_VARIED_TIME_CONSTANTS_S,
                                                     search_instability)
    from hybrid_systems.analysis.linearization import max_real_part, selection_vector
    from hybrid_systems.serial_arm import franka_panda_config, load_serial_arm
    T = np.array(YUMI_VARIED_TIME_CONSTANTS_S)
    gains = {"critical_per_joint": (0.25 / T, T)}
    task = list(cfg.DIRECTION_NAMES)
    yumi = robot_kinematics(cfg.YumiRightArm())
    q = yumi.random_postures(300, seed=0)
    plant_based = search_instability(arm=yumi, gain_sets=gains, postures=q, task_directions=task)
    assert plant_based.counts == search_instability(arm="yumi_right", gain_sets=gains,
                                                    postures=q, task_directions=task).counts
    panda = robot_kinematics(cfg.SerialArm())
    result = search_instability(arm=panda, gain_sets=gains, task_directions=task,
                                postures=panda.random_postures(300, seed=0), arm_name="panda")
    unstable = sum(v[0] for v in result.counts.values())
    assert unstable > 20 and result.modified_unstable() == 0
    case = result.best["critical_per_joint"]
    assert case.arm == "panda"
    # Second way: the Jacobian from Drake's CalcJacobianSpatialVelocity at the found posture.
    from pydrake.multibody.tree import JacobianWrtVariable
    plant, info = load_serial_arm(franka_panda_config())
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, np.array(case.posture_rad))
    J = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, info.tcp_frame,
                                          np.zeros(3), plant.world_frame(), plant.world_frame())
    s = selection_vector(case.force_directions, task)
    assert max_real_part(J, s, 0.25 / T, T, "classical") > 0
    assert max_real_part(J, s, 0.25 / T, T, "modified") < 0
