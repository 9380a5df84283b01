"""Assembly metrics (hybrid_systems.assembly_metrics) on hand-made signals frames."""

import math

import numpy as np
import pytest

from hybrid_systems.assembly_metrics import (AssemblyMetricsConfig, assembly_metrics, jam_time,
                                             signals_frame)
from hybrid_systems.errors import ConfigError, DimensionError

DT = 0.01


def frame(depth, contact_z, *, lateral=None, torque=None, task=None):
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
                         task_state=task)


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
    m = assembly_metrics(frame(depth, force, lateral=lateral, torque=np.full(n, 0.02)))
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
    m = assembly_metrics(frame(depth, force))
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
    m = assembly_metrics(frame(depth, force))
    assert not m["success"] and "exceeded 30 N" in m["reason"]
    late = assembly_metrics(frame(depth, np.where(t >= 0.5, 5.0, 0.0)),
                            AssemblyMetricsConfig(time_limit_s=1.5))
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
    m = assembly_metrics(frame(depth, np.zeros(n), task=task))
    assert m["task_final_state"] == 3 and m["task_done_time_s"] == pytest.approx(0.8)
    jammed = assembly_metrics(frame(depth, np.zeros(n), task=np.full(n, 4.0)))
    assert not jammed["success"] and "ended jammed" in jammed["reason"]


def test_bad_frames():
    with pytest.raises(DimensionError):
        signals_frame(t=[0, 1], depth_m=[0], wrench_W=np.zeros((2, 6)),
                      contact_force_W=np.zeros((2, 3)))
    f = frame(np.zeros(3), np.zeros(3)).drop(columns=["force_z_N"])
    with pytest.raises(ConfigError, match="force_z_N"):
        assembly_metrics(f)
    empty = frame(np.zeros(0), np.zeros(0))
    assert assembly_metrics(empty) == {"success": False, "reason": "no samples"}
