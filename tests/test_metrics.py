"""Metrics on synthetic signals whose answers are known by construction."""

import math

import numpy as np
import pandas as pd
import pytest

from hybrid_systems.metrics import (NULL_REASONS, compute_metrics, count_contact_onsets,
                                    settling_time, settling_time_where)


def _frame(t, force, contact=None, mode=None, dev=0.0):
    contact = force if contact is None else contact
    mode = np.zeros_like(t) if mode is None else mode
    return pd.DataFrame({
        "time_s": t, "force_z_N": force, "contact_force_z_N": contact, "mode": mode,
        "tcp_x_m": np.full_like(t, 0.3) + dev * np.sin(t), "tcp_ref_x_m": np.full_like(t, 0.3),
        "tcp_y_m": np.zeros_like(t), "tcp_ref_y_m": np.zeros_like(t),
    })


def test_contact_onsets_counts_rising_crossings():
    assert count_contact_onsets([0, 0, 1, 1, 0, 0, 2, 0, 3], 0.5) == 3
    assert count_contact_onsets([1, 1, 0], 0.5) == 1
    assert count_contact_onsets([0, 0.2, 0.4], 0.5) == 0


def test_contact_onsets_merge_gaps_shorter_than_the_separation():
    t = np.arange(10) * 0.01
    f = [0, 1, 0, 1, 1, 0, 0, 0, 1, 0]
    # Gaps: 0.01 s (t = 0.02) and 0.03 s (t = 0.05 .. 0.08).
    assert count_contact_onsets(f, 0.5, t, 0.02) == 2
    assert count_contact_onsets(f, 0.5, t, 0.005) == 3
    assert count_contact_onsets(f, 0.5) == 3


def test_settling_time_is_the_last_exit_from_the_band():
    t = np.linspace(0, 1, 11)
    s = np.array([5, 4, 3, 2, 1, 0.5, 0.05, 0.2, 0.05, 0.0, 0.0])
    # Last sample outside |s| <= 0.1 is t = 0.7 (0.2), so it settles at 0.8.
    assert settling_time(t, s, 0.0, 0.1) == pytest.approx(0.8)
    assert math.isnan(settling_time(t, np.ones(11) * 5, 0.0, 0.1))


def test_decaying_force_metrics():
    t = np.linspace(0, 2, 2001)
    f = np.where(t > 0.5, -4.0 * np.exp(-(t - 0.5) / 0.1) * (t > 0.5), 0.0)
    mode = (t >= 0.52).astype(float)
    m = compute_metrics(_frame(t, f, mode=mode, dev=1e-4))
    # The first sample after onset is 1 ms in: 4 exp(-0.01).
    assert m["peak_force_N"] == pytest.approx(4.0 * math.exp(-0.01), rel=1e-6)
    assert m["contact_onsets"] == 1
    assert m["switch_time_s"] == pytest.approx(0.52, abs=1e-3)
    # |4 exp(-tau/0.1)| <= 0.1 from tau = 0.1 ln 40 = 0.3689.
    assert m["force_settling_time_s"] == pytest.approx(0.5 + 0.1 * math.log(40), abs=2e-3)
    assert m["max_position_deviation_m"] == pytest.approx(1e-4, rel=1e-2)
    assert m["force_rebound_fraction"] < 1e-9


def test_bounce_and_rebound_are_detected():
    t = np.linspace(0, 2, 2001)
    f = np.maximum(0.0, 3 * np.sin(2 * np.pi * 2 * t)) * np.exp(-t)
    m = compute_metrics(_frame(t, -f))
    assert m["contact_onsets"] == 4
    # The second lobe's peak, 3 exp(-0.625), relative to the first, 3 exp(-0.125).
    assert m["force_rebound_fraction"] == pytest.approx(math.exp(-0.5), rel=2e-2)


def _contact_run(duration, fd=-1.0, deadband=0.3):
    # Touch at 0.2 s, force control from 0.24 s, then the force decays onto
    # f_d - deadband (the controller does not act inside the deadband).
    t = np.arange(0.0, duration + 1e-9, 0.004)
    target = fd - deadband
    f = np.where(t < 0.2, 0.0, target + (-3.0 - target) * np.exp(-(t - 0.2) / 0.15))
    mode = (t >= 0.24).astype(float)
    frame = _frame(t, f, mode=mode)
    frame["force_ref_z_N"] = np.where(mode > 0.5, fd, 0.0)
    return frame


def test_settling_is_against_the_reference_with_the_deadband_and_independent_of_length():
    values = []
    for duration in (1.0, 3.0, 6.0):
        m = compute_metrics(_contact_run(duration), force_deadband_N=0.3)
        assert m["force_settling_band_N"] == pytest.approx(0.4)
        values.append(m["force_settling_time_s"])
    # |f - f_d| = 0.3 + 1.7 exp(-tau/0.15) <= 0.4 from tau = 0.15 ln 17.
    expected = 0.2 + 0.15 * math.log(17.0)
    assert values == pytest.approx([expected] * 3, abs=0.0041)
    # Without the deadband in the band the same run never settles: null, with a reason.
    m = compute_metrics(_contact_run(3.0), force_deadband_N=0.0)
    assert m["force_settling_time_s"] is None
    assert m["null_reasons"]["force_settling_time_s"] == NULL_REASONS["not_settled"]


def test_settling_is_null_without_contact_and_for_a_failed_run():
    t = np.linspace(0, 1, 251)
    m = compute_metrics(_frame(t, np.zeros_like(t)))
    assert m["contact_onsets"] == 0
    assert m["force_settling_time_s"] is None
    assert m["null_reasons"]["force_settling_time_s"] == NULL_REASONS["no_contact"]
    assert m["force_rebound_fraction"] is None and "force_rebound_fraction" in m["null_reasons"]
    m = compute_metrics(_contact_run(3.0), force_deadband_N=0.3, failed=True)
    assert m["force_settling_time_s"] is None and m["final_force_N"] is None
    assert m["null_reasons"]["force_settling_time_s"] == NULL_REASONS["failed"]
    # Every null metric has its reason.
    assert set(m["null_reasons"]) == {k for k, v in m.items() if v is None}


# --------------------------------------------------------------------------
# Settling only while the force is regulated (issue 19)

def _pull_run():
    """f_d = +5 N (a pull) on a push-only contact: each touch switches z to force
    control, the controller backs off, contact is lost, the switch falls back to
    position control after 0.2 s and the reference presses in again. Six touches;
    the run ends in position control at 0 N."""
    t = np.arange(0.0, 3.0 + 1e-9, 0.004)
    phase = np.mod(t, 0.5)
    touching = phase < 0.06
    contact = np.where(touching, -2.0 * np.sin(np.pi * phase / 0.06), 0.0)
    mode = ((phase >= 0.01) & (phase < 0.26)).astype(float)
    frame = _frame(t, contact, mode=mode)
    frame["force_ref_z_N"] = np.where(mode > 0.5, 5.0, 0.0)
    return frame


def test_a_pull_that_falls_back_to_position_control_has_not_settled():
    m = compute_metrics(_pull_run())
    assert m["contact_onsets"] == 6
    assert m["final_force_N"] == pytest.approx(0.0)
    # |f - force_ref| is 0 from the last fallback at 2.76 s (position control, force_ref
    # 0): the former definition called that settled.
    frame = _pull_run()
    assert settling_time(frame["time_s"], frame["force_z_N"] - frame["force_ref_z_N"], 0.0,
                         0.1) == pytest.approx(2.76, abs=1e-9)
    for key in ("force_settling_time_s", "force_settling_to_final_time_s"):
        assert m[key] is None
        assert m["null_reasons"][key] == NULL_REASONS["not_in_force_control"]


def test_a_push_that_loses_contact_in_force_control_has_not_settled():
    # f_d = -1 N, in force control to the end, but the tool left the surface at 2 s:
    # 0 N is not the force asked for.
    t = np.arange(0.0, 3.0 + 1e-9, 0.004)
    f = np.where((t >= 0.2) & (t < 2.0), -1.0, 0.0)
    mode = (t >= 0.24).astype(float)
    frame = _frame(t, f, mode=mode)
    frame["force_ref_z_N"] = np.where(mode > 0.5, -1.0, 0.0)
    m = compute_metrics(frame)
    assert m["force_settling_time_s"] is None
    assert m["null_reasons"]["force_settling_time_s"] == NULL_REASONS["no_contact_at_end"]
    # Still in contact at the end: settled at the first force-control sample in band.
    frame["force_z_N"] = frame["contact_force_z_N"] = np.where(t >= 0.2, -1.0, 0.0)
    assert compute_metrics(frame)["force_settling_time_s"] == pytest.approx(0.24, abs=1e-9)


def test_settling_time_where_needs_the_last_sample():
    t = np.linspace(0, 1, 5)
    assert settling_time_where(t, [False, True, False, True, True]) == pytest.approx(0.75)
    assert settling_time_where(t, [True] * 5) == 0.0
    assert math.isnan(settling_time_where(t, [True, True, True, True, False]))
    assert math.isnan(settling_time_where([], []))
