"""The reduced model's speed work changes no prediction, bit for bit.

Its per-step loops are written with preallocated buffers, step-major arrays and
batched log-grid signals for speed (docs/reduced_model.md, "Speed"); these tests
hold them to the plain arithmetic they replace: the predictions of five shipped
sweeps against those stored before the speed work (tests/data/
reduced_model_predictions.json), and the plate loop and the interval's arm state
against the direct formulas, with exact equality (not a tolerance).

Regenerate the stored predictions only with a change meant to change them:
``python3 tests/test_reduced_model_speed.py --write``.
"""

import json
import math
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
if __name__ == "__main__" and str(REPO) not in sys.path:
    sys.path.append(str(REPO))       # after PYTHONPATH: --write may run another tree's model

from hybrid_systems.analysis import reduced_model as rm  # noqa: E402
from hybrid_systems.analysis import reduced_point as rp  # noqa: E402

STORED = REPO / "tests/data/reduced_model_predictions.json"
SWEEP_FILES = REPO / "scenarios/sweeps"


def _predictions(sweep_file, sweep):
    """``robustness.reduced_predictions`` of every point of a shipped sweep, as columns."""
    from hybrid_systems.robustness import _resolved_points, reduced_predictions
    from hybrid_systems.sweep import load_sweep, resolve_sweep

    resolved = resolve_sweep(load_sweep(SWEEP_FILES / sweep_file, sweep))
    rows = reduced_predictions([r for _, r in _resolved_points(resolved)])
    return {c: [row[c] for row in rows] for c in rows[0]}


def _same(stored, got):
    """Exact equality (a bool stays a bool); NaN equals NaN (a metric with no value)."""
    if isinstance(stored, float) and math.isnan(stored):
        return isinstance(got, float) and math.isnan(got)
    return stored == got and isinstance(stored, bool) == isinstance(got, bool)


STORED_SWEEPS = sorted(json.loads(STORED.read_text())["sweeps"])


@pytest.mark.parametrize("sweep", STORED_SWEEPS)
def test_predictions_of_shipped_sweeps_are_those_stored_before_the_speed_work(sweep):
    stored = json.loads(STORED.read_text())["sweeps"][sweep]
    got = _predictions(stored["file"], sweep)
    assert sorted(got) == sorted(stored["columns"])
    for column, values in stored["columns"].items():
        differ = [(i, s, g) for i, (s, g) in enumerate(zip(values, got[column]))
                  if not _same(s, g)]
        assert len(got[column]) == len(values) and not differ, (column, differ[:3])


def _plate_points(stiffnesses):
    """ReducedPoints that differ in their plate's spring (only the plate's fields matter)."""
    n = 7
    return [rp.ReducedPoint(
        jacobian=np.zeros((6, n)), time_constants_s=np.full(n, 0.03), variant="modified",
        period_s=0.04, plant_step_s=1e-3, log_period_s=1e-3, duration_s=1.0,
        position_gain_per_s=np.ones(n), damping=np.ones(6), velocity_feedback=np.zeros(6),
        deadband=np.zeros(6), pinv_damping=0.0, manipulability_threshold=0.0,
        feedforward=False, stiffness_N_per_m=k, gap_m=0.001 * (1 + i))
        for i, k in enumerate(stiffnesses)]


def _bits_equal(a, b):
    return np.array_equal(a, b, equal_nan=True) and np.array_equal(np.signbit(a), np.signbit(b))


def _plate_interval_direct(y, vp, s_start, v_tool_next, c, h):
    """The plate loop as it was before the speed work (allocating NumPy expressions)."""
    depth = -(s_start + c["gap"][:, None])
    a = depth - c["h_tau"][:, None] * v_tool_next
    gammas = np.zeros_like(a)
    for j in range(a.shape[1]):
        v_free = c["mass_over"] * vp - (c["beta"] * c["Ke"]) * y
        gamma = np.where(depth[:, j] + y > 0.0, (c["k"] / c["denominator"]) * np.maximum(
            a[:, j] + y + c["h_tau"] * v_free, 0.0), 0.0)
        vp = v_free - c["beta"] * gamma
        y = y + h * vp
        above = y > 0.0
        y = np.where(above, 0.0, y)
        vp = np.where(above, np.minimum(vp, 0.0), vp)
        gammas[:, j] = gamma
    return y, vp, gammas


def test_the_plate_loop_is_its_direct_form_bit_for_bit():
    points = _plate_points([500.0, 4000.0, 30000.0, 1000.0])
    c = rm._plate_constants(points)
    gap = np.array([p.gap_m for p in points])
    rng = np.random.default_rng(11)
    L = 120
    # A tool that strikes 2 mm into the plate and leaves fast: the plate is pushed
    # down, then springs back past its rest and is stopped by the end stop.
    dip = 2e-3 * np.sin(np.linspace(0.0, np.pi, 30))
    s_start = np.tile(np.r_[dip * -1.0, np.full(L - 30, 0.01)], (4, 1)) - gap[:, None]
    v_tool = np.r_[np.full(15, -0.1), np.full(15, 0.1), np.full(L - 30, 0.5)][None, :] \
        + rng.normal(0.0, 0.01, size=(4, L))
    v_tool[3, 2] = np.nan               # one diverged point must not touch the others
    y1, vp1, block = rm._plate_interval(np.zeros(4), np.zeros(4), s_start, v_tool, c, 1e-3)
    y, vp, direct = _plate_interval_direct(np.zeros(4), np.zeros(4), s_start, v_tool, c, 1e-3)
    assert _bits_equal(block, direct) and _bits_equal(y1, y) and _bits_equal(vp1, vp)
    # The cases the loop's branches exist for: contact, and the end stop catching
    # the rebound (the plate ends at rest at y = 0 after being pushed down).
    history = [_plate_interval_direct(np.zeros(4), np.zeros(4), s_start[:, :j], v_tool[:, :j],
                                      c, 1e-3)[0] for j in (25, L)]
    assert block[:3].max() > 0.0
    assert np.all(history[0][:3] < 0.0) and np.all(history[1][:3] == 0.0)
    assert np.isnan(y1[3]) and np.all(np.isfinite(y1[:3]))


def test_the_interval_arm_state_is_the_direct_formula_bit_for_bit():
    rng = np.random.default_rng(5)
    points = _plate_points([1000.0] * 5)
    for p, T in zip(points, rng.uniform(0.01, 0.06, size=(5, 7))):
        p.time_constants_s = T
    ns, N, n = 40, 5, 7
    cv, cp, cu, sv, sp, su = rp.arm_interval_matrices(points, ns)
    H = rng.normal(size=(N, n, n))
    H = 0.5 * (H + H.transpose(0, 2, 1))
    b = SimpleNamespace(cv=cv, cp=cp, cu=cu, sv=sv, sp=sp, su=su, Hz=H,
                        Jz=rng.normal(size=(N, n)), curved=True)
    for name in ("cv", "cp", "cu", "sv", "sp", "su"):
        setattr(b, f"steps_{name}", np.ascontiguousarray(getattr(b, name).transpose(1, 0, 2)))
    buffers = [np.empty((ns, N, n)) for _ in range(3)] + [np.empty((N, ns, n))]
    for _ in range(3):
        dq, v, u_prev, u = (0.05 * rng.normal(size=(N, n)) for _ in range(4))
        s_tool, v_tool, dq_end, v_end = rm._tool_over_interval(b, dq, v, u_prev, u, buffers)
        dq_steps = (dq[:, None, :] + sv * v[:, None, :] + sp * u_prev[:, None, :]
                    + su * u[:, None, :])
        v_steps = cv * v[:, None, :] + cp * u_prev[:, None, :] + cu * u[:, None, :]
        Hdq = dq_steps @ H
        s_direct = (dq_steps @ b.Jz[:, :, None])[..., 0] + 0.5 * np.einsum(
            "nsj,nsj->ns", dq_steps, Hdq)
        v_direct = (v_steps @ b.Jz[:, :, None])[..., 0] + np.einsum("nsj,nsj->ns", v_steps, Hdq)
        assert _bits_equal(s_tool, s_direct) and _bits_equal(v_tool, v_direct)
        # The next sample's state: the update simulate made before, dq + sv v + ... at the end.
        assert _bits_equal(dq_end, dq + sv[:, -1] * v + sp[:, -1] * u_prev + su[:, -1] * u)
        assert _bits_equal(v_end, cv[:, -1] * v + cp[:, -1] * u_prev + cu[:, -1] * u)


def _write():
    stored = json.loads(STORED.read_text())
    for sweep, entry in stored["sweeps"].items():
        entry["columns"] = _predictions(entry["file"], sweep)
    STORED.write_text(json.dumps(stored, indent=1) + "\n")


if __name__ == "__main__" and "--write" in sys.argv:
    _write()
