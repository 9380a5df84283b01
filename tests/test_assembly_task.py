"""The peg-in-hole task sequence (hybrid_systems.control.assembly_task).

Transitions of the pure function case by case, the reference it outputs, and
closed-loop insertions on the YuMi arm with the peg-in-hole environment (a
chamfered hole 1 mm off its nominal position: done; 3 mm off, beyond the
chamfer: jammed, "missed the hole"), with the admittance controller designed
for the contact stiffness.
"""

import numpy as np
import pytest

from pydrake.systems.analysis import Simulator

from hybrid_systems.arm import YUMI_HOME_Q
from hybrid_systems.config import AssemblyTask
from hybrid_systems.control import assembly_task as at
from hybrid_systems.errors import ConfigError

from rigs import run_assembly

ENTRANCE = np.array([0.4, -0.2, 0.1])
CFG = AssemblyTask()


def step(state, t, tip, force_z=0.0, lateral=0.0):
    f = np.zeros(6)
    f[5] = force_z
    f[3] = lateral
    return at.assembly_transition(state, time_s=t, tip_position_W=tip, force_W=f,
                                  entrance_W=ENTRANCE, config=CFG)


def above(h):
    return ENTRANCE + [0.0, 0.0, h]


def test_approach_to_contact_on_axial_force():
    s = at.initial_task_state()
    s = step(s, 0.1, above(0.001), force_z=-0.5)
    assert s.phase == at.APPROACH                     # 0.5 N < 1 N threshold
    s = step(s, 0.2, above(0.0005), force_z=-1.5)
    assert s.phase == at.CONTACT and s.contact_time_s == 0.2 and s.phase_since_s == 0.2
    assert s.hold_position_W == pytest.approx(tuple(above(0.0005)))


def test_approach_straight_into_the_hole_without_contact():
    s = step(at.initial_task_state(), 0.3, above(-0.0011))
    assert s.phase == at.INSERT and np.isnan(s.contact_time_s)


def test_contact_to_insert_and_done():
    s = step(at.initial_task_state(), 0.2, above(0.0), force_z=-2.0)
    s = step(s, 0.3, above(-0.0005), force_z=-5.0)
    assert s.phase == at.CONTACT
    s = step(s, 0.4, above(-0.0012), force_z=-5.0)
    assert s.phase == at.INSERT and s.window_depth_m == pytest.approx(0.0012)
    s = step(s, 1.0, above(-0.0149), force_z=-5.0)
    assert s.phase == at.INSERT
    s = step(s, 1.1, above(-0.015), force_z=-5.0)
    assert s.phase == at.DONE and s.end_time_s == 1.1 and s.jam_reason == 0
    # Final.
    assert step(s, 5.0, above(0.01), force_z=-50.0) == s


def test_no_progress_over_the_window_is_a_jam():
    s = step(at.initial_task_state(), 0.0, above(-0.002))
    assert s.phase == at.INSERT
    s = step(s, 0.9, above(-0.0021), force_z=-5.0)
    assert s.phase == at.INSERT
    s = step(s, 1.0, above(-0.0021), force_z=-5.0)    # 0.1 mm < 0.2 mm in 1 s
    assert s.phase == at.JAMMED and at.JAM_REASONS[s.jam_reason] == "no progress"


def test_progress_restarts_the_window():
    s = step(at.initial_task_state(), 0.0, above(-0.002))
    s = step(s, 1.0, above(-0.003), force_z=-5.0)     # 1 mm in 1 s: fine
    assert s.phase == at.INSERT and s.window_since_s == 1.0 and s.window_depth_m == pytest.approx(0.003)


def test_force_limit_missed_hole_and_timeout():
    s = step(at.initial_task_state(), 0.1, above(0.0), force_z=-2.0)
    j = step(s, 0.2, above(0.0), force_z=-5.0, lateral=31.0)
    assert j.phase == at.JAMMED and at.JAM_REASONS[j.jam_reason] == "force limit"
    m = step(s, 0.1 + CFG.contact_timeout_s, above(0.0), force_z=-5.0)
    assert m.phase == at.JAMMED and at.JAM_REASONS[m.jam_reason] == "missed the hole"
    t = step(at.initial_task_state(), CFG.time_limit_s, above(0.05))
    assert t.phase == at.JAMMED and at.JAM_REASONS[t.jam_reason] == "timeout"


def test_state_vector_round_trip():
    s = step(at.initial_task_state(), 0.2, above(0.0), force_z=-2.0)
    assert at.TaskState.from_vector(s.to_vector()) == s or np.allclose(
        at.TaskState.from_vector(s.to_vector()).to_vector(), s.to_vector(), equal_nan=True)


def test_reference_per_phase():
    start = above(0.023)
    # Approach: 20 mm to the approach point at 20 mm/s (1 s), then down at 5 mm/s.
    p, v = at.approach_path(0.5, start_W=start, entrance_W=ENTRANCE, config=CFG)
    np.testing.assert_allclose(p, above(0.013), atol=1e-12)
    np.testing.assert_allclose(v, [0, 0, -0.02], atol=1e-12)
    p, v = at.approach_path(1.2, start_W=start, entrance_W=ENTRANCE, config=CFG)
    np.testing.assert_allclose(p, above(0.003 - 0.001), atol=1e-12)
    np.testing.assert_allclose(v, [0, 0, -0.005], atol=1e-12)
    rows = at.validate_task(CFG)
    s = step(at.initial_task_state(), 0.2, above(0.0), force_z=-2.0)
    p, v, sel, f = at.assembly_reference(s, 0.3, start_W=start, entrance_W=ENTRANCE, config=CFG,
                                         compliant_rows=rows)
    np.testing.assert_array_equal(sel, [0, 0, 0, 1, 1, 1])
    np.testing.assert_array_equal(f, [0, 0, 0, 0, 0, -5.0])
    np.testing.assert_allclose(p, above(0.0))
    done = at.TaskState(phase=at.DONE, hold_position_W=tuple(above(-0.015)))
    _, _, sel, f = at.assembly_reference(done, 3.0, start_W=start, entrance_W=ENTRANCE,
                                         config=CFG, compliant_rows=rows)
    assert not sel.any() and not f.any()


def test_spiral_by_hand():
    cfg = AssemblyTask(spiral_after_s=0.5, spiral_pitch_m=0.001, spiral_speed_m_per_s=0.005)
    assert at.spiral_offset(0.4, cfg) is None
    off, vel = at.spiral_offset(0.5, cfg)
    np.testing.assert_array_equal(off, [0.0, 0.0])
    # One full turn (theta = 2 pi, r = pitch) after tau = pitch pi / v.
    tau = 0.001 * np.pi / 0.005
    off, vel = at.spiral_offset(0.5 + tau, cfg)
    np.testing.assert_allclose(off, [0.001, 0.0], atol=1e-15)
    theta = 2 * np.pi
    assert np.linalg.norm(vel) == pytest.approx(0.005 * np.sqrt(1 + theta ** 2) / theta, rel=1e-12)
    # Velocity = derivative of the offset (central difference).
    d = 1e-7
    num = (at.spiral_offset(0.5 + tau + d, cfg)[0] - at.spiral_offset(0.5 + tau - d, cfg)[0]) / (2 * d)
    np.testing.assert_allclose(vel, num, rtol=1e-6)


def test_spiral_search_in_the_contact_phase():
    cfg = AssemblyTask(spiral_after_s=0.5, spiral_max_radius_m=0.002, contact_timeout_s=30.0)
    rows = at.validate_task(cfg)
    s = at.assembly_transition(at.initial_task_state(), time_s=1.0, tip_position_W=above(0.0),
                               force_W=[0, 0, 0, 0, 0, -2.0], entrance_W=ENTRANCE, config=cfg)
    assert s.phase == at.CONTACT
    p, v, sel, f = at.assembly_reference(s, 1.4, start_W=above(0.02), entrance_W=ENTRANCE,
                                         config=cfg, compliant_rows=rows)
    np.testing.assert_array_equal(sel, [0, 0, 0, 1, 1, 1])            # not yet searching
    tau = 0.001 * np.pi / 0.005
    p, v, sel, f = at.assembly_reference(s, 1.5 + tau, start_W=above(0.02), entrance_W=ENTRANCE,
                                         config=cfg, compliant_rows=rows)
    np.testing.assert_array_equal(sel, [0, 0, 0, 0, 0, 1])            # x, y follow the spiral
    np.testing.assert_allclose(p, above(0.0) + [0.001, 0.0, 0.0], atol=1e-12)
    assert f[5] == -cfg.insertion_force_N
    # A drop of 0.3 mm below the contact depth while searching: over the hole, insert.
    drop = at.assembly_transition(s, time_s=1.5 + tau, tip_position_W=above(-0.00031),
                                  force_W=[0, 0, 0, 0, 0, -5.0], entrance_W=ENTRANCE, config=cfg)
    assert drop.phase == at.INSERT
    # Past the largest radius (2 mm: two turns, tau = 4 pi pitch / v): missed.
    far = 1.5 + 4 * 0.001 * np.pi / 0.005 + 0.01
    j = at.assembly_transition(s, time_s=far, tip_position_W=above(0.0),
                               force_W=[0, 0, 0, 0, 0, -5.0], entrance_W=ENTRANCE, config=cfg)
    assert j.phase == at.JAMMED and at.JAM_REASONS[j.jam_reason] == "missed the hole"


@pytest.mark.parametrize("field, value", [("target_depth_m", 0.0005), ("period_s", 0.0),
                                          ("compliant_directions", ["z"]),
                                          ("compliant_directions", ["w"]),
                                          ("spiral_after_s", -1.0), ("spiral_pitch_m", 0.0)])
def test_bad_task_config(field, value):
    cfg = AssemblyTask()
    setattr(cfg, field, value)
    with pytest.raises(ConfigError, match=f"task.{field}"):
        at.validate_task(cfg)


# --------------------------------------------------------------------------
# Closed loop


def _designed_admittance(k_contact, period_s, ratio=0.3):
    from hybrid_systems.control.compliance_laws import design_admittance_damping
    from hybrid_systems.config import AdmittanceController
    B = design_admittance_damping(mass_kg=1.0, env_stiffness_N_per_m=k_contact,
                                  time_constant_s=0.03, damping_ratio=ratio, period_s=period_s)
    return AdmittanceController(period_s=period_s, damping_N_s_per_m=[B, B, B],
                                selected_axes=[]), B


def test_chamfer_guides_an_offset_peg_in_and_the_task_ends_done():
    from hybrid_systems.config import PegInHole
    env_cfg = PegInHole(clearance_m=3e-4, hole_depth_m=0.010, chamfer_width_m=0.002,
                        lateral_offset_m=[0.001, 0.0], gap_m=0.004)
    ctrl, B = _designed_admittance(env_cfg.contact_stiffness_N_per_m, 0.004)
    task = AssemblyTask(period_s=0.004, target_depth_m=0.006, insertion_force_N=5.0,
                           entry_depth_m=0.0025, time_limit_s=6.0)
    frame, out = run_assembly(env_cfg, ctrl, task, duration_s=4.0)
    final = out["task"].task_state(out["root"])
    assert at.PHASE_NAMES[final.phase] == "done", (final, B)
    phases = frame["task_state"].to_numpy()
    # The logged phases are monotone and went through contact (the chamfer).
    assert np.all(np.diff(phases) >= 0) and at.CONTACT in phases
    # The peg followed the real hole: 1 mm off the nominal axis (within the clearance).
    assert out["lateral"][-1][0] == pytest.approx(0.001, abs=0.5 * env_cfg.clearance_m + 5e-5)
    # And the metrics agree: a success, reached after the contact on the chamfer.
    from hybrid_systems.config import AssemblyMetricsConfig
    from hybrid_systems.assembly_metrics import assembly_metrics, bore_geometry
    m = assembly_metrics(frame, AssemblyMetricsConfig(target_depth_m=0.006, time_limit_s=6.0),
                         bore=bore_geometry(env_cfg))
    assert m["success"], m["reason"]
    assert m["first_contact_time_s"] < m["depth_reached_time_s"] <= m["task_done_time_s"] + 0.008
    assert 0.5 < m["peak_contact_force_N"] < 10.0


def test_a_peg_beyond_the_chamfer_misses_and_the_task_ends_jammed():
    from hybrid_systems.config import AssemblyMetricsConfig
    from hybrid_systems.assembly_metrics import assembly_metrics, bore_geometry
    from hybrid_systems.config import PegInHole
    env_cfg = PegInHole(clearance_m=3e-4, hole_depth_m=0.010, chamfer_width_m=0.002,
                        lateral_offset_m=[0.0, 0.0035], gap_m=0.002)
    ctrl, _ = _designed_admittance(env_cfg.contact_stiffness_N_per_m, 0.004)
    task = AssemblyTask(period_s=0.004, target_depth_m=0.006, contact_timeout_s=1.0,
                           time_limit_s=6.0)
    frame, out = run_assembly(env_cfg, ctrl, task, duration_s=2.5)
    final = out["task"].task_state(out["root"])
    assert at.PHASE_NAMES[final.phase] == "jammed"
    assert at.JAM_REASONS[final.jam_reason] == "missed the hole"
    m = assembly_metrics(frame, AssemblyMetricsConfig(target_depth_m=0.006, time_limit_s=2.5),
                         bore=bore_geometry(env_cfg))
    assert not m["success"] and "task sequence ended jammed" in m["reason"]
    # It pressed on the top face with the insertion force, within 10 %.
    assert -frame["force_z_N"].iloc[-int(0.5 / 0.004)] == pytest.approx(5.0, rel=0.1)


# --------------------------------------------------------------------------
# The comparison of docs/assembly.md (slow: about 5 s per run)

STUDY_PERIOD_S = 0.004


def study_controllers():
    """The three controllers with gains designed for 1e5 N/m at Ts = 4 ms, ratio 0.3."""
    from hybrid_systems.analysis.design import discrete_damping_for_ratio_1d
    from hybrid_systems.config import ModifiedHybridController
    from hybrid_systems.config import ImpedanceController
    admittance, _ = _designed_admittance(1e5, STUDY_PERIOD_S)
    D = discrete_damping_for_ratio_1d(1e5, 0.03, 0.3, 0.0, STUDY_PERIOD_S)
    return {
        "hybrid": ModifiedHybridController(period_s=STUDY_PERIOD_S, damping_N_s_per_m=[D] * 3,
                                           damping_N_m_s_per_rad=[0.01 * D] * 3,
                                           force_deadband_N=0.0, torque_deadband_N_m=0.0),
        "admittance": admittance,
        "impedance": ImpedanceController(period_s=STUDY_PERIOD_S, mass_kg=[0.03 * D] * 3,
                                         damping_N_s_per_m=[D] * 3,
                                         stiffness_N_per_m=[D / 0.12] * 3,
                                         inertia_kg_m2=[0.0003 * D] * 3,
                                         damping_N_m_s_per_rad=[0.01 * D] * 3,
                                         stiffness_N_m_per_rad=[D / 12.0] * 3),
    }


def study_run(controller, offset_m, *, clearance_m=3e-4, compliant=("x", "y")):
    from hybrid_systems.config import AssemblyMetricsConfig
    from hybrid_systems.assembly_metrics import assembly_metrics, bore_geometry
    from hybrid_systems.config import PegInHole
    env_cfg = PegInHole(clearance_m=clearance_m, hole_depth_m=0.010, chamfer_width_m=0.002,
                        lateral_offset_m=[offset_m, 0.0], gap_m=0.004)
    task = AssemblyTask(period_s=STUDY_PERIOD_S, target_depth_m=0.006, time_limit_s=6.0,
                           entry_depth_m=0.0025, contact_timeout_s=2.0,
                           compliant_directions=list(compliant))
    frame, out = run_assembly(env_cfg, study_controllers()[controller], task, duration_s=5.0)
    return assembly_metrics(frame, AssemblyMetricsConfig(target_depth_m=0.006, time_limit_s=6.0),
                         bore=bore_geometry(env_cfg))


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["admittance", "impedance"])
@pytest.mark.parametrize("offset_mm, succeeds", [(0.0, True), (1.0, True), (2.0, True),
                                                 (2.5, False)])
def test_study_offset_sweep_compliance_controllers(controller, offset_mm, succeeds):
    # The chamfer (2 mm) plus half the clearance (0.15 mm) is the reach of the guidance.
    m = study_run(controller, 1e-3 * offset_mm)
    if offset_mm == 0.0:
        # Centred, the peg drops into the bore without touching it: in the bore at
        # depth, but no contact history of an insertion (docs/assembly.md 3.1).
        assert m["success"] is False and "never touched" in m["reason"], m["reason"]
        assert m["depth_reached_time_s"] < 6.0
        return
    assert m["success"] is succeeds, m["reason"]
    if succeeds and offset_mm > 0:
        assert 7.0 < m["peak_contact_force_N"] < 9.0


@pytest.mark.slow
def test_study_modified_scheme_pushes_the_peg_into_the_wall_unless_all_rows_are_force():
    # Rotations position-controlled: the (S J)^+ / (S_perp J)^+ split drives the centred
    # peg into the bore wall (about 8 N sideways; the others: none), and a peg 1 mm off
    # stalls on the chamfer where the others slide in.
    centred = study_run("hybrid", 0.0)
    assert centred["peak_lateral_force_N"] > 5.0
    split = study_run("hybrid", 1e-3)
    assert not split["success"]
    # All six rows force-controlled (S = I, (S J)^+ = J^+): it inserts like the others.
    full = study_run("hybrid", 1e-3, compliant=("x", "y", "rx", "ry", "rz"))
    assert full["success"], full["reason"]


def test_sequencer_outputs_the_tcp_pose_of_the_tip_reference_and_latches_per_sample():
    from rigs import build_peg_in_hole_rig as build
    from hybrid_systems.environments.peg_in_hole import PEG_TIP_FRAME_NAME
    from hybrid_systems.config import PegInHole
    rig = build(PegInHole(peg_tip_offset_m=0.012, gap_m=0.005))
    plant, env = rig["plant"], rig["env"]
    cfg = AssemblyTask()
    seq = at.AssemblyTaskSequencer(plant, cfg, entrance_W=env.X_WN.translation(), q0=YUMI_HOME_Q,
                                   model_instance=rig["instance"], tip_frame=PEG_TIP_FRAME_NAME)
    ports = ([seq.get_input_port(i).get_name() for i in range(seq.num_input_ports())],
             [seq.get_output_port(i).get_name() for i in range(seq.num_output_ports())])
    assert ports == (["estimated_state", "F_TCP_W_measured"],
                     ["X_WT_desired", "V_WT_desired", "selection", "F_TCP_W_desired",
                      "task_state"])
    ctx = seq.CreateDefaultContext()
    seq.GetInputPort("estimated_state").FixValue(ctx, np.concatenate([YUMI_HOME_Q, np.zeros(7)]))
    seq.GetInputPort("F_TCP_W_measured").FixValue(ctx, np.zeros(6))
    X0 = rig["X_WT0"]
    pose = seq.GetOutputPort("X_WT_desired").Eval(ctx)
    np.testing.assert_allclose(pose[4:], X0.translation(), atol=1e-12)
    # 2 mm to the approach point (5 mm gap - 3 mm height) at 20 mm/s: at 0.05 s the
    # reference is 1 mm lower, for the TCP as for the tip.
    ctx.SetTime(0.05)
    pose = seq.GetOutputPort("X_WT_desired").Eval(ctx)
    np.testing.assert_allclose(pose[4:], X0.translation() - [0, 0, 0.001], atol=1e-12)
    np.testing.assert_allclose(seq.GetOutputPort("V_WT_desired").Eval(ctx), [0, 0, 0, 0, 0, -0.02],
                               atol=1e-12)
    # A contact force: the phase changes only when the periodic update latches it.
    seq.GetInputPort("F_TCP_W_measured").FixValue(ctx, [0, 0, 0, 0, 0, -2.0])
    assert seq.GetOutputPort("task_state").Eval(ctx)[0] == at.APPROACH
    simulator = Simulator(seq, ctx)
    simulator.AdvanceTo(0.0519)          # no sample in (0.05, 0.0519]
    assert seq.GetOutputPort("task_state").Eval(ctx)[0] == at.APPROACH
    simulator.AdvanceTo(0.0521)          # the sample at 0.052 latches the contact
    assert seq.GetOutputPort("task_state").Eval(ctx)[0] == at.CONTACT
    assert seq.task_state(ctx).contact_time_s == pytest.approx(0.052)
    np.testing.assert_array_equal(seq.GetOutputPort("selection").Eval(ctx), [0, 0, 0, 1, 1, 1])
    np.testing.assert_array_equal(seq.GetOutputPort("F_TCP_W_desired").Eval(ctx),
                                  [0, 0, 0, 0, 0, -5.0])


def test_spiral_search_finds_a_hole_beyond_the_chamfer():
    """2.5 mm off (beyond the chamfer's 2.15 mm reach, where direct insertion misses):
    the spiral (1 mm pitch, 5 mm/s) starts 0.3 s after contact and the peg drops in."""
    from hybrid_systems.config import AssemblyMetricsConfig
    from hybrid_systems.assembly_metrics import assembly_metrics, bore_geometry
    from hybrid_systems.config import PegInHole
    env_cfg = PegInHole(clearance_m=3e-4, hole_depth_m=0.010, chamfer_width_m=0.002,
                        lateral_offset_m=[0.0025, 0.0], gap_m=0.004)
    ctrl, _ = _designed_admittance(env_cfg.contact_stiffness_N_per_m, 0.004)
    task = AssemblyTask(period_s=0.004, target_depth_m=0.006, spiral_after_s=0.3,
                           contact_timeout_s=4.0, time_limit_s=8.0)
    frame, out = run_assembly(env_cfg, ctrl, task, duration_s=5.0)
    final = out["task"].task_state(out["root"])
    assert at.PHASE_NAMES[final.phase] == "done", final
    m = assembly_metrics(frame, AssemblyMetricsConfig(target_depth_m=0.006, time_limit_s=8.0),
                         bore=bore_geometry(env_cfg))
    assert m["success"], m["reason"]


def test_latch_decodes_each_state_once_and_reuses_outputs_only_while_they_cannot_change(
        monkeypatch):
    # The latch's state is decoded by a one-entry memo (no cache entry: one call
    # into Python less per sample), and task_outputs is reused only for an
    # unchanged state whose reference does not depend on time. Each evaluation
    # must equal assembly_reference at that state and time.
    from rigs import build_peg_in_hole_rig as build
    from hybrid_systems.config import PegInHole
    from hybrid_systems.environments.peg_in_hole import PEG_TIP_FRAME_NAME
    rig = build(PegInHole(peg_tip_offset_m=0.012, gap_m=0.005))
    plant, env = rig["plant"], rig["env"]
    cfg = AssemblyTask(spiral_after_s=0.1)
    seq = at.AssemblyTaskSequencer(plant, cfg, entrance_W=env.X_WN.translation(), q0=YUMI_HOME_Q,
                                   model_instance=rig["instance"], tip_frame=PEG_TIP_FRAME_NAME)
    latch = seq.latch
    ctx = latch.CreateDefaultContext()
    latch.GetInputPort("estimated_state").FixValue(ctx, np.concatenate([YUMI_HOME_Q, np.zeros(7)]))
    latch.GetInputPort("F_TCP_W_measured").FixValue(ctx, np.zeros(6))
    decoded = []
    from_vector = at.TaskState.from_vector
    monkeypatch.setattr(at.TaskState, "from_vector",
                        staticmethod(lambda x: decoded.append(1) or from_vector(x)))
    references = []
    reference = at.assembly_reference
    monkeypatch.setattr(at, "assembly_reference",
                        lambda *a, **k: references.append(1) or reference(*a, **k))
    port = latch.GetOutputPort("task_outputs")
    tip_to_tcp = latch._tip_to_tcp_W

    def expected(state, t):
        p, v, selection, wrench = reference(
            state, t, start_W=latch._start, entrance_W=latch._entrance, config=cfg,
            compliant_rows=latch._compliant)
        return np.concatenate([latch._quaternion, p - tip_to_tcp, np.zeros(3), v, selection,
                               wrench, [state.phase]])

    def outputs_at(state, times):
        ctx.SetDiscreteState(0, state.to_vector())
        values = []
        for t in times:
            ctx.SetTime(t)
            values.append(port.Eval(ctx).copy())
            np.testing.assert_array_equal(values[-1], expected(state, t))
        return values

    approach = at.initial_task_state()
    values = outputs_at(approach, [0.01, 0.02, 0.03])
    assert len(decoded) == 1                      # one state value, decoded once
    assert not np.array_equal(values[0], values[1])  # the approach moves with time
    assert len(references) == 3                   # so it is computed at each time
    hold = tuple(env.X_WN.translation().tolist())
    contact = at.TaskState(phase=at.CONTACT, phase_since_s=0.0, hold_position_W=hold,
                           window_depth_m=0.0, window_since_s=0.0, contact_time_s=0.0)
    values = outputs_at(contact, [0.05, 0.2, 0.3])   # the spiral starts at 0.1 s in contact
    assert not np.array_equal(values[1], values[2])
    assert len(references) == 6                   # searching: it depends on time
    insert = at.replace(contact, phase=at.INSERT)
    outputs_at(insert, [0.4, 0.5, 0.6])
    assert len(decoded) == 3
    assert len(references) == 7                   # inserting: constant, computed once
    # The latch writes its state only when the transition changes it (Drake
    # preloads the update with the current values).
    ctx.SetDiscreteState(0, insert.to_vector())
    ctx.SetTime(0.61)
    update = latch.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector(0).CopyToVector()
    np.testing.assert_array_equal(update, insert.to_vector())
    latch.GetInputPort("F_TCP_W_measured").FixValue(ctx, [0, 0, 0, 0, 0, -1e3])  # force limit
    ctx.SetTime(0.62)
    update = latch.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector(0).CopyToVector()
    jammed = at.TaskState.from_vector(update)
    assert jammed.phase == at.JAMMED
    # A final phase keeps its state whatever the inputs: the latch then reads
    # neither them nor the tip's kinematics.
    ctx.SetDiscreteState(0, update)
    monkeypatch.setattr(latch, "tip_position", lambda q: pytest.fail("kinematics in a final phase"))
    ctx.SetTime(0.63)
    again = latch.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector(0).CopyToVector()
    np.testing.assert_array_equal(again, update)
    assert at.assembly_transition(jammed, time_s=0.63, tip_position_W=np.zeros(3),
                                  force_W=np.zeros(6), entrance_W=ENTRANCE, config=cfg) is jammed
