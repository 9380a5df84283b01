"""The admittance and impedance laws in the reduced model: one controller sample of the
model (its ``_command``, the admittance's virtual state included) against the
LeafSystem's own discrete update on random inputs, the batched state update against
the per-point one, and (slow) the model against Drake runs it was not fitted to."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

from hybrid_systems.analysis import reduced_model as rm
from hybrid_systems.analysis import reduced_point as rp
from hybrid_systems.control import compliance_laws as cl

REPO = Path(__file__).resolve().parents[1]
COMPLIANT = REPO / "scenarios" / "assembly_guided_spring_compliance.yaml"

#: Random law settings on top of the shipped scenario: the posture null space,
#: feed-forward and (admittance) a position row, so every block of the law is used.
_OVERRIDES = {
    "admittance": "{controller: !AdmittanceController {period_s: 0.04, mass_kg: [1.0, 2.0, 1.5], "
                  "damping_N_s_per_m: [60.0, 90.0, 165.2], "
                  "stiffness_N_per_m: [500.0, 300.0, 200.0], "
                  "force_deadband_N: 0.3, feedforward_reference_velocity: true, "
                  "selected_axes: [rx, ry, x, y, z], "
                  "null_space: !PostureNullSpace {gain_per_s: 0.7}}}",
    "impedance": "{controller: !ImpedanceController {period_s: 0.04, mass_kg: [4.95, 3.0, 4.95], "
                 "damping_N_s_per_m: [165.0, 100.0, 120.0], stiffness_N_per_m: [1375.0, 800.0, "
                 "1375.0], force_deadband_N: 0.3, feedforward_reference_velocity: true, "
                 "null_space: !PostureNullSpace {gain_per_s: 0.7}}, "
                 "velocity_loop: !IdealVelocityLoop {time_constants_s: "
                 "[0.02, 0.03, 0.045, 0.03, 0.025, 0.035, 0.03]}}",
}


def _resolved(kind):
    from hybrid_systems.resolve import resolve_scenario
    from hybrid_systems.scenario import load_scenario

    # The impedance case has unequal T_VR, which the 1-D B design refuses: the
    # trial-and-error scenario (no design) carries it.
    name = ("guided_spring_admittance_designed" if kind == "admittance"
            else "guided_spring_impedance_trial_and_error")
    scenario, _, folder = load_scenario(COMPLIANT, name, scenario_text=_OVERRIDES[kind])
    return resolve_scenario(scenario, folder)


def _skew(r):
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


@pytest.mark.parametrize("kind", ["admittance", "impedance"])
def test_one_model_sample_is_the_leafsystems_own_discrete_update(kind):
    """At a random joint state, force, mode and virtual state, the model's command and
    the admittance's (e, w) equal what the LeafSystem's periodic update computes from
    the same inputs (the pose error handed to it exactly: R_d = exp([e_R]) R)."""
    from pydrake.math import RotationMatrix

    from hybrid_systems.control.compliance_systems import MakeCompliantController
    from hybrid_systems.robots import robot_plant

    resolved = _resolved(kind)
    scenario = resolved.scenario
    plant, instance, _ = robot_plant(scenario)
    system = MakeCompliantController(plant, scenario.controller, model_instance=instance,
                                     time_constants_s=resolved.time_constants_assumed_s,
                                     q_rest=resolved.q0)
    base = rp.point_from_resolved(resolved)
    rng = np.random.default_rng(7)
    context = system.CreateDefaultContext()
    for trial in range(6):
        # A joint state near the handover posture; J at that state (the model's frozen J).
        dq = 0.02 * rng.standard_normal(7)
        q = _handover_posture(resolved, base) + dq
        X, J = system.tcp_kinematics(q)
        point = dataclasses.replace(base, jacobian=J)
        b = rm._batch([point], int(round(point.period_s / point.plant_step_s)))
        k = int(rng.integers(0, b.K))
        v = 0.05 * rng.standard_normal(7)
        f_z = float(rng.normal(-1.0, 1.5))
        mode = float(trial % 2)
        state = None
        if kind == "admittance":
            state = (0.01 * rng.standard_normal((1, 6)), 0.02 * rng.standard_normal((1, 6)))
        u, new_state = rm._command(b, k, dq[None], v[None], np.array([f_z]),
                                   np.array([mode]), state)

        # The same sample through the LeafSystem.
        x_e = b.x_ref[0, k] - b.offset[0] - J @ dq
        R_d = expm(_skew(x_e[:3])) @ X.rotation().matrix()
        quat = RotationMatrix(R_d).ToQuaternion().wxyz()
        p_d = X.translation() + x_e[3:]
        system.GetInputPort("estimated_state").FixValue(context, np.r_[q, v])
        system.GetInputPort("X_WT_desired").FixValue(context, np.r_[quat, p_d])
        system.GetInputPort("V_WT_desired").FixValue(context, b.v_ref[0, k])
        system.GetInputPort("F_TCP_W_measured").FixValue(context,
                                                                   np.r_[np.zeros(5), f_z])
        system.GetInputPort("selection").FixValue(context, np.r_[np.zeros(5), mode])
        system.GetInputPort("F_TCP_W_desired").FixValue(
            context, np.r_[np.zeros(5), point.desired_force_N * mode])
        if kind == "admittance":
            context.SetDiscreteState(1, np.concatenate([state[0][0], state[1][0]]))
        updated = system.EvalUniquePeriodicDiscreteUpdate(context)
        assert np.allclose(u[0], updated.get_vector(0).get_value(), rtol=1e-9, atol=1e-12)
        if kind == "admittance":
            ew = updated.get_vector(1).get_value()
            assert np.allclose(new_state[0][0], ew[:6], rtol=1e-12, atol=1e-15)
            assert np.allclose(new_state[1][0], ew[6:], rtol=1e-12, atol=1e-15)


def _handover_posture(resolved, point):
    """q_h: the posture the model linearizes at (q0 + the approach's dq offset)."""
    # approach_dq[0] = q_0 - q_h (the first sample is the initial posture).
    return np.asarray(resolved.q0, dtype=float) - point.approach_dq[0]


def test_the_batched_virtual_update_is_the_per_point_one():
    """admittance_update on (N, 6) arrays with stacked ZOH matrices: each row equal to the
    LeafSystem's (6,) call, bit for bit."""
    rng = np.random.default_rng(3)
    mass = rng.uniform(0.5, 3.0, (4, 6))
    damping = rng.uniform(10.0, 300.0, (4, 6))
    stiffness = rng.uniform(0.0, 800.0, (4, 6))
    discretizations = [cl.admittance_discretization(m, d, s, 0.04)
                       for m, d, s in zip(mass, damping, stiffness)]
    stacked = cl.AdmittanceDiscretization(*(np.stack([getattr(d, a) for d in discretizations])
                                            for a in ("Phi", "Gamma", "a", "g")))
    e, w, x_e, f_e = (rng.standard_normal((4, 6)) for _ in range(4))
    mask = rng.random((4, 6)) > 0.3
    selection = (rng.random((4, 6)) > 0.6).astype(float)
    modes = cl.row_modes(mask, selection)
    e_all, w_all = cl.admittance_update(e, w, x_e, f_e, modes, stacked)
    for i, d in enumerate(discretizations):
        e_i, w_i = cl.admittance_update(e[i], w[i], x_e[i], f_e[i], modes[i], d)
        assert np.array_equal(e_all[i], e_i) and np.array_equal(w_all[i], w_i)


def test_the_compliant_law_matrices_reproduce_the_laws_on_random_inputs():
    rng = np.random.default_rng(5)
    for kind in ("admittance", "impedance"):
        p = rp.point_from_resolved(_resolved(kind))
        p = dataclasses.replace(p, jacobian=p.jacobian + 0.01 * rng.standard_normal((6, 7)))
        for selection in (np.zeros(6), np.r_[np.zeros(5), 1.0]):
            G = rp.law_matrices(p, selection)
            for _ in range(4):
                blocks = [rng.standard_normal(s) for s in (6, 6, 6, 7, 7, 6)]
                direct = rp._law(p, selection, *blocks)
                assert np.allclose(G @ np.concatenate(blocks), direct, rtol=1e-10, atol=1e-12)


def test_compliant_gains_and_refusals_name_their_field():
    from hybrid_systems.errors import ConfigError

    resolved = _resolved("admittance")
    p = rp.point_from_resolved(resolved, gains={"damping_z": 300.0, "mass_z": 2.5,
                                                "null_space_gain_per_s": 1.3})
    assert p.damping[5] == 300.0 and p.mass[5] == 2.5 and p.null_space_gain_per_s == 1.3
    assert p.variant == "admittance" and p.compliant_mask.tolist() == [True, True, False,
                                                                        True, True, True]
    clamp = dataclasses.replace(resolved.scenario.controller,
                                clamp_null_space_to_joint_speed=True)
    with pytest.raises(ConfigError, match="clamp_null_space_to_joint_speed"):
        rp._check_supported(dataclasses.replace(resolved.scenario, controller=clamp))


_DRAKE_CASES = ["guided_spring_admittance_designed", "guided_spring_impedance_designed",
                "guided_spring_admittance_trial_and_error",
                "guided_spring_impedance_trial_and_error"]


@pytest.mark.slow
@pytest.mark.parametrize("name", _DRAKE_CASES)
def test_it_predicts_the_shipped_compliant_runs_of_drake(tmp_path, name):
    """Out of sample: the shipped compliant scenarios' Drake runs against the model's
    prediction (nothing of these runs went into the model)."""
    from hybrid_systems.resolve import resolve_scenario
    from hybrid_systems.runner import run_scenario
    from hybrid_systems.scenario import load_scenario

    scenario, _, folder = load_scenario(COMPLIANT, name)
    predicted = rm.predict([rp.point_from_resolved(resolve_scenario(scenario, folder))])[0]
    run_scenario(scenario, name=name, out_dir=tmp_path, scenario_dir=folder, progress=False,
                 plot=False)
    run = json.loads((tmp_path / "metrics.json").read_text())
    assert run["status"] == "ok"
    assert (predicted["contact_onsets"] > 1) == (run["contact_onsets"] > 1)
    assert predicted["force_settling_time_s"] == pytest.approx(run["force_settling_time_s"],
                                                               rel=0.10)
    if "designed" in name:
        # One contact phase: the controlled peak is the dynamics' (in the bouncing
        # trial-and-error runs it depends on which sample sees the impact spike).
        assert predicted["contact_onsets"] == run["contact_onsets"] == 1
        assert predicted["controlled_peak_force_N"] == pytest.approx(
            run["controlled_peak_force_N"], rel=0.10)


@pytest.mark.parametrize("unequal", [False, True])
def test_the_null_space_input_leaks_into_the_task_space_only_through_unequal_lags(unequal):
    """The model's path of zeta: its column block of the law matrix, then the joint lags
    over one sample. Equal T_VR: the tool does not move (J (I - J^+ J) = 0 and every joint
    lags alike); unequal: the lags reshape the null-space command and the tool moves."""
    from hybrid_systems.resolve import resolve_scenario
    from hybrid_systems.scenario import load_scenario
    from hybrid_systems.schema.common import UNEQUAL_T_VR_SPREAD_S

    text = "{controller: {null_space: !PostureNullSpace {gain_per_s: 1.0}}"
    if unequal:
        text += (", velocity_loop: !IdealVelocityLoop {time_constants_s: "
                 f"{list(UNEQUAL_T_VR_SPREAD_S)}}}, gain_design: {{damping_ratio: [1.0], "
                 "domain: discrete, time_constants_estimate_s: [0.03, 0.03, 0.03, 0.03, "
                 "0.03, 0.03, 0.03]}")
    scenario, _, folder = load_scenario(REPO / "scenarios" / "fig5_designed.yaml",
                                        scenario_text=text + "}")
    p = rp.point_from_resolved(resolve_scenario(scenario, folder))
    G = rp.law_matrices(p, np.zeros(6))
    zeta = np.random.default_rng(11).standard_normal(7) * 0.1
    u = G[:, 18 + 7:18 + 14] @ zeta                 # the command of zeta alone (its block)
    assert np.linalg.norm(u) > 0.05
    ns = int(round(p.period_s / p.plant_step_s))
    cv, cp, cu, sv, sp, su = (c[0] for c in rp.arm_interval_matrices([p], ns))
    dq = sp[-1] * u + su[-1] * u                    # held from the previous sample on
    tool = p.jacobian @ dq
    if unequal:
        assert np.linalg.norm(tool) > 1e-2 * np.linalg.norm(dq)
    else:
        assert np.linalg.norm(tool) < 1e-12 * max(np.linalg.norm(dq), 1.0)
