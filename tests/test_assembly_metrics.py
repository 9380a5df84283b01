"""Assembly metrics (hybrid_systems.assembly_metrics) on hand-made signals frames."""

import math

import numpy as np
import pytest

from hybrid_systems.config import AssemblyMetricsConfig
from hybrid_systems.assembly_metrics import BoreGeometry, assembly_metrics, jam_time, signals_frame
from hybrid_systems.errors import ConfigError, DimensionError

DT = 0.01
#: A 0.3 mm clearance, no chamfer, 20 mm deep: the bore begins at the top face.
BORE = BoreGeometry(clearance_m=3e-4, chamfer_height_m=0.0, chamfer_width_m=0.0,
                    hole_depth_m=0.02)


def frame(depth, contact_z, *, lateral=None, torque=None, task=None, tip_in_hole=None):
    """Sensor = ground truth; z force = -contact (pushing down), lateral on x."""
    n = len(depth)
    t = np.arange(n) * DT
    wrench = np.zeros((n, 6))
    contact = np.zeros((n, 3))
    contact[:, 2] = -np.asarray(contact_z)
    wrench[:, 5] = -np.asarray(contact_z)
    if lateral is not None:
        wrench[:, 3] = lateral
        contact[:, 0] = lateral
    if torque is not None:
        wrench[:, 0] = torque
    return signals_frame(t=t, depth_m=depth, wrench_W=wrench, contact_force_W=contact,
                         task_state=task, tip_in_hole_m=tip_in_hole)


def test_a_clean_insertion_by_hand():
    # Contact at t = 1.00 s (5 N after a 8 N impact at 1.02 s), depth ramps 0 -> 20 mm
    # from 1 s to 3 s (10 mm/s), target 15 mm reached at 2.50 s.
    n = 401
    t = np.arange(n) * DT
    depth = np.clip((t - 1.0) * 0.01, 0.0, 0.02) - 0.001 * (t < 1.0)
    force = np.where(t >= 1.0, 5.0, 0.0)
    force[102] = 8.0
    lateral = np.where(t >= 1.0, 1.5, 0.0)
    lateral[150] = -3.0
    m = assembly_metrics(frame(depth, force, lateral=lateral, torque=np.full(n, 0.02)),
                         AssemblyMetricsConfig(depth_tolerance_m=0.0), bore=BORE)
    assert m["success"] and m["reason"] == "ok"
    assert m["first_contact_time_s"] == pytest.approx(1.0)
    assert m["depth_reached_time_s"] == pytest.approx(2.5)
    assert m["insertion_time_s"] == pytest.approx(1.5)
    assert m["impact_force_N"] == pytest.approx(math.hypot(8.0, 1.5))
    assert m["peak_contact_force_N"] == pytest.approx(math.hypot(8.0, 1.5))
    assert m["peak_axial_force_N"] == pytest.approx(8.0)
    assert m["peak_lateral_force_N"] == pytest.approx(3.0)
    assert m["peak_torque_N_m"] == pytest.approx(0.02)
    # RMS over [1.0, 2.5]: 151 samples, one at hypot(8, 1.5), one at hypot(5, 3), the rest
    # at hypot(5, 1.5).
    values = np.full(151, 5.0 ** 2 + 1.5 ** 2)
    values[2] = 8.0 ** 2 + 1.5 ** 2
    values[50] = 5.0 ** 2 + 3.0 ** 2
    assert m["rms_contact_force_N"] == pytest.approx(math.sqrt(values.mean()), rel=1e-12)
    assert math.isnan(m["jam_time_s"])
    assert m["max_depth_m"] == pytest.approx(0.02) and m["final_depth_m"] == pytest.approx(0.02)


def test_failed_insertion_is_a_result_with_reasons():
    # Stuck at 3 mm from t = 1.3 s with the force rising 5 -> 9 N: jammed, never reaches depth.
    n = 401
    t = np.arange(n) * DT
    depth = np.clip((t - 1.0) * 0.01, 0.0, 0.003)
    force = np.where(t >= 1.0, 5.0 + np.clip(t - 1.3, 0.0, 2.0) * 2.0, 0.0)
    m = assembly_metrics(frame(depth, force), bore=BORE)
    assert m["success"] is False
    assert "not reached" in m["reason"] and "jammed" in m["reason"]
    # The first full window with < 0.2 mm progress ends 1 s after progress stopped.
    assert m["jam_time_s"] == pytest.approx(1.3 + 1.0 - 0.02 + 0.02, abs=0.021)
    assert math.isnan(m["depth_reached_time_s"]) and math.isnan(m["insertion_time_s"])


def test_force_limit_and_time_limit():
    n = 301
    t = np.arange(n) * DT
    depth = np.clip((t - 0.5) * 0.01, -0.001, 0.02)
    force = np.where(t >= 0.5, 5.0, 0.0)
    force[60] = 40.0
    m = assembly_metrics(frame(depth, force), bore=BORE)
    assert not m["success"] and "exceeded 30 N" in m["reason"]
    late = assembly_metrics(frame(depth, np.where(t >= 0.5, 5.0, 0.0)),
                            AssemblyMetricsConfig(time_limit_s=1.5), bore=BORE)
    # Depth 15 mm reached at 2.0 s > 1.5 s.
    assert not late["success"] and "within 1.5 s" in late["reason"]


def test_pressing_without_force_rise_is_not_a_jam():
    # No progress, but the force falls (the contact relaxes): not "rising with no progress".
    n = 301
    depth = np.zeros(n)
    force = np.linspace(6.0, 3.0, n)
    cfg = AssemblyMetricsConfig()
    assert math.isnan(jam_time(frame(depth, force), cfg))
    # The same with the force constant at 3 N >= jam_force_N: a jam at the first full window.
    assert jam_time(frame(depth, np.full(n, 3.0)), cfg) == pytest.approx(1.0)


def test_task_state_is_read():
    n = 101
    depth = np.linspace(0, 0.02, n)
    task = np.where(np.arange(n) < 80, 2.0, 3.0)
    m = assembly_metrics(frame(depth, np.full(n, 2.0), task=task), bore=BORE)
    assert m["task_final_state"] == 3 and m["task_done_time_s"] == pytest.approx(0.8)
    assert m["success"], m["reason"]
    jammed = assembly_metrics(frame(depth, np.full(n, 2.0), task=np.full(n, 4.0)), bore=BORE)
    assert not jammed["success"] and "ended jammed" in jammed["reason"]


def test_bad_frames():
    with pytest.raises(DimensionError):
        signals_frame(t=[0, 1], depth_m=[0], wrench_W=np.zeros((2, 6)),
                      contact_force_W=np.zeros((2, 3)))
    f = frame(np.zeros(3), np.zeros(3)).drop(columns=["force_z_N"])
    with pytest.raises(ConfigError, match="force_z_N"):
        assembly_metrics(f, bore=BORE)
    empty = frame(np.zeros(0), np.zeros(0))
    assert assembly_metrics(empty, bore=BORE) == {"success": False, "reason": "no samples"}
    with pytest.raises(DimensionError, match="tip_in_hole_m"):
        frame(np.zeros(3), np.zeros(3), tip_in_hole=np.zeros((3, 2)))


# --------------------------------------------------------------------------
# The verdict on the real geometry (issue 19): each case of the issue by hand.

def _descent(n=301, *, contact_from_s=1.0):
    """Nominal depth -1 mm -> 20 mm at 10 mm/s from 0.9 s, 2 N of contact from
    ``contact_from_s``: the task's own view of a clean insertion."""
    t = np.arange(n) * DT
    depth = np.clip((t - 1.0) * 0.01, -0.001, 0.02)
    force = np.where(t >= contact_from_s, 2.0, 0.0)
    return t, depth, force


def test_a_fixture_moved_away_is_a_miss_not_a_success():
    # The task's depth says 20 mm, but the real fixture is 30 mm to the side: the tip
    # went down beside it (the lateral_offset_m: [0.03, 0]).
    t, depth, _ = _descent()
    tip = np.column_stack([np.full(t.size, -0.03), np.zeros(t.size), -depth])
    m = assembly_metrics(frame(depth, np.zeros(t.size), tip_in_hole=tip),
                         AssemblyMetricsConfig(target_depth_m=0.015), bore=BORE)
    assert m["success"] is False
    assert "missed the hole" in m["reason"] and "30 mm" in m["reason"]
    assert "never touched" in m["reason"]
    assert math.isnan(m["depth_reached_time_s"])
    assert m["final_lateral_error_m"] == pytest.approx(0.03)


def test_a_peg_only_in_the_funnel_is_no_insertion():
    # chamfer_width_m 9 mm at 45 deg: the bore begins 9 mm below the top face; the
    # tip stops at 6 mm, inside the funnel, with no contact.
    bore = BoreGeometry(clearance_m=3e-4, chamfer_height_m=0.009, chamfer_width_m=0.009,
                        hole_depth_m=0.010)
    t = np.arange(301) * DT
    depth = np.clip((t - 1.0) * 0.01, -0.001, 0.006)
    m = assembly_metrics(frame(depth, np.zeros(t.size)),
                         AssemblyMetricsConfig(target_depth_m=0.006, require_contact=False),
                         bore=bore)
    assert m["success"] is False
    assert "never entered the bore" in m["reason"] and "in the funnel" in m["reason"]
    # Deeper than the funnel, the same descent is in the bore.
    bore_shallow = BoreGeometry(clearance_m=3e-4, chamfer_height_m=0.002,
                                chamfer_width_m=0.002, hole_depth_m=0.010)
    ok = assembly_metrics(frame(depth, np.zeros(t.size)),
                          AssemblyMetricsConfig(target_depth_m=0.006, require_contact=False),
                          bore=bore_shallow)
    assert ok["success"], ok["reason"]


def test_a_run_that_never_touched_is_not_a_success_unless_asked():
    t, depth, _ = _descent()
    untouched = frame(depth, np.zeros(t.size))
    m = assembly_metrics(untouched, AssemblyMetricsConfig(target_depth_m=0.015,
                                                          depth_tolerance_m=1e-4), bore=BORE)
    assert m["success"] is False and "never touched the fixture" in m["reason"]
    # The tip IS in the bore at depth: the geometry alone says so.
    # 15 mm less the 0.1 mm depth tolerance at 10 mm/s: 2.49 s.
    assert m["depth_reached_time_s"] == pytest.approx(2.49)
    geometry_only = assembly_metrics(untouched, AssemblyMetricsConfig(
        target_depth_m=0.015, require_contact=False), bore=BORE)
    assert geometry_only["success"] and geometry_only["reason"] == "ok"


def test_depth_is_measured_from_the_real_hole_not_the_nominal_entrance():
    # The task believes 20 mm; the real fixture's top face is 8 mm lower (its tip
    # is only 12 mm deep in the real hole): not at the 15 mm target.
    t, depth, force = _descent()
    tip = np.column_stack([np.zeros(t.size), np.zeros(t.size), -(depth - 0.008)])
    m = assembly_metrics(frame(depth, force, tip_in_hole=tip),
                         AssemblyMetricsConfig(target_depth_m=0.015), bore=BORE)
    assert m["success"] is False and "not reached" in m["reason"]
    assert m["max_depth_m"] == pytest.approx(0.012)
    # The other way round: the real hole is 8 mm higher, so the tip is deeper in it
    # (28 mm nominal would not exist; here 15 mm is reached when the task says 7 mm).
    tip_up = np.column_stack([np.zeros(t.size), np.zeros(t.size), -(depth + 0.008)])
    up = assembly_metrics(frame(depth, force, tip_in_hole=tip_up),
                          AssemblyMetricsConfig(target_depth_m=0.015, depth_tolerance_m=1e-4),
                          bore=BORE)
    assert up["success"], up["reason"]
    assert up["depth_reached_time_s"] == pytest.approx(1.69)


def test_lateral_limit_is_half_the_clearance_plus_the_tolerance():
    t, depth, force = _descent()
    config = AssemblyMetricsConfig(target_depth_m=0.015)
    limit = 0.5 * BORE.clearance_m + config.lateral_tolerance_m
    for lateral, succeeds in ((0.99 * limit, True), (1.01 * limit, False)):
        tip = np.column_stack([np.zeros(t.size), np.full(t.size, lateral), -depth])
        m = assembly_metrics(frame(depth, force, tip_in_hole=tip), config, bore=BORE)
        assert m["success"] is succeeds, (lateral, m["reason"])
        assert m["in_bore_limit_m"] == pytest.approx(limit)


def test_a_peg_pressed_into_the_wall_is_not_in_the_bore():
    # 0.23 mm off the axis at depth (the hydroelastic peg under the modified scheme's
    # 8 N sideways push, 0.1 mm clearance): inside the wall's footprint, below the
    # entrance: sank into the wall, not a miss beside the fixture.
    t, depth, force = _descent()
    bore = BoreGeometry(clearance_m=1e-4, chamfer_height_m=0.0, chamfer_width_m=0.0,
                        hole_depth_m=0.02)
    tip = np.column_stack([np.full(t.size, 2.3e-4), np.zeros(t.size), -depth])
    m = assembly_metrics(frame(depth, force, tip_in_hole=tip),
                         AssemblyMetricsConfig(target_depth_m=0.015), bore=bore)
    assert m["success"] is False and "sank into the bore wall" in m["reason"]
    assert "0.18 mm beyond the clearance per side" in m["reason"]


def test_a_peg_pulled_out_after_reaching_the_depth_fails():
    t, depth, force = _descent()
    depth = np.where(t > 2.8, 0.001, depth)     # back up to 1 mm at the end
    m = assembly_metrics(frame(depth, force), AssemblyMetricsConfig(target_depth_m=0.015),
                         bore=BORE)
    assert m["success"] is False and "left the bore" in m["reason"]
