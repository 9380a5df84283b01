"""The per-call fast paths of issue 23 (part 3) give the values of the general forms, bit for bit.

Each fast path is compared with the form it replaced (spelled out here, or
the general branch that still serves other callers) on random values,
including NaN, signed zeros and the boundaries of each branch:

- the admittance update of one sample (rows picked per kind) against its
  element-wise batch branch (``np.where`` over all rows);
- the admittance command's targets c, v against the ``np.where`` selections;
- the hybrid laws' deadband of the force rows (Python floats) against the
  element-wise loop it replaced;
- the contact switch's transition with tuple constants against array ones;
- the task's force-limit magnitude against ``np.max(np.abs(...))``.
"""

import itertools

import numpy as np
import pytest

from hybrid_systems.control import compliance_laws as cl
from hybrid_systems.control import laws
from hybrid_systems.control.assembly_task import _largest_magnitude

RNG = np.random.default_rng(20261218)
M = 6
MODE_PATTERNS = [np.array(p) for p in itertools.product(
    (cl.ROW_POSITION, cl.ROW_COMPLIANT, cl.ROW_FORCE), repeat=3)]
MODE_PATTERNS = [np.concatenate([p, p[::-1]]) for p in MODE_PATTERNS]


def _discretization():
    mass = RNG.uniform(0.01, 2.0, M)
    damping = RNG.uniform(0.0, 2000.0, M)
    stiffness = RNG.uniform(0.0, 800.0, M)
    return cl.admittance_discretization(mass, damping, stiffness, 0.004)


def _vectors(count):
    values = RNG.normal(size=(count, M)) * 10.0 ** RNG.integers(-8, 3, size=(count, M))
    values[0, :2] = (0.0, -0.0)
    values[1, 0] = np.nan
    return values


def _bits(a):
    return np.asarray(a, dtype=float).tobytes()


@pytest.mark.parametrize("modes", MODE_PATTERNS, ids=lambda p: "".join(map(str, p)))
def test_admittance_update_of_one_sample_equals_the_element_wise_form(modes):
    d = _discretization()
    batch = cl.AdmittanceDiscretization(d.Phi[None], d.Gamma[None], d.a[None], d.g[None])
    e, w, x_e, f_e = (_vectors(4) for _ in range(4))
    for k in range(4):
        fast = cl.admittance_update(e[k], w[k], x_e[k], f_e[k], modes, d)
        general = cl.admittance_update(e[k][None], w[k][None], x_e[k][None], f_e[k][None],
                                       modes[None], batch)
        assert _bits(fast[0]) == _bits(general[0][0])
        assert _bits(fast[1]) == _bits(general[1][0])


@pytest.mark.parametrize("modes", MODE_PATTERNS, ids=lambda p: "".join(map(str, p)))
def test_admittance_targets_equal_the_np_where_selections(modes):
    x_e, offset, rate, ff = (_vectors(3) for _ in range(4))
    for k in range(3):
        c, v = cl._admittance_targets(x_e[k], offset[k], rate[k], cl._row_kinds(modes))
        c_ref = np.where(modes == cl.ROW_FORCE, 0.0,
                         np.where(modes == cl.ROW_COMPLIANT, x_e[k] + offset[k], x_e[k]))
        v_ref = np.where(modes == cl.ROW_POSITION, 0.0, rate[k])
        assert _bits(c) == _bits(c_ref) and _bits(v) == _bits(v_ref)
    # With feed-forward, through the law: the same command as from the np.where form.
    J = RNG.normal(size=(M, 7))
    kp = RNG.uniform(1.0, 10.0, 7)
    command = cl.admittance_velocity_command(
        jacobian=J, pose_error=x_e[2], offset=offset[2], rate=rate[2], modes=modes,
        position_gain=kp, reference_velocity=ff[2])
    v_ref = (np.where(modes == cl.ROW_POSITION, 0.0, rate[2])
             + np.where(modes == cl.ROW_FORCE, 0.0, ff[2]))
    c_ref = np.where(modes == cl.ROW_FORCE, 0.0,
                     np.where(modes == cl.ROW_COMPLIANT, x_e[2] + offset[2], x_e[2]))
    factors = cl._pinv_factors(J, 0.0, 0.0)
    reference = kp * cl.pinv._pinv_apply(factors, c_ref) + cl.pinv._pinv_apply(factors, v_ref)
    assert _bits(command) == _bits(reference)


def _deadband_rows_elementwise(f, width, rows):
    # The form the hybrid laws used before (NumPy element access).
    out = f.copy()
    widths = np.asarray(width, dtype=float)
    for i in rows:
        value, w = float(out[i]), float(widths[i])
        out[i] = value - w if value > w else (value + w if value < -w else 0.0)
    return out


def test_deadband_rows_equals_the_element_wise_loop():
    width = np.array([0.03, 0.03, 0.03, 0.3, 0.3, 0.3])
    cases = [np.array([0.3, -0.3, 0.2999999, -0.30000001, np.nan, -0.0]),
             np.array([0.03, -0.03, 1e-300, -5.0, 5.0, 0.0])] + list(_vectors(20))
    for f in cases:
        for rows in (np.array([5]), np.array([0, 3, 4]), np.arange(6), np.array([], int)):
            assert _bits(laws._deadband_rows(f, width, rows)) == _bits(
                _deadband_rows_elementwise(f, width, rows))


def test_contact_switch_transition_with_tuple_constants_equals_arrays():
    switched = np.array([False, False, True, False, True, True])
    threshold = np.array([0.5, 0.5, 0.5, 2.0, 2.0, 2.0])
    release = threshold * 0.4
    state = laws.SwitchState(np.zeros(6), np.full(6, np.nan), np.nan)
    tuple_state = state
    modes_seen = set()
    for k in range(300):
        force = np.abs(RNG.normal(size=6) * (3.0 if k % 50 < 25 else 0.2))
        t = 0.004 * k
        state = laws.contact_switch_transition(
            state, force, t, switched=switched, threshold=threshold, release=release,
            return_after_s=0.02)
        tuple_state = laws.contact_switch_transition(
            tuple_state, tuple(force.tolist()), t,
            switched=tuple(bool(s) for s in switched.tolist()),
            threshold=tuple(threshold.tolist()), release=tuple(release.tolist()),
            return_after_s=0.02)
        assert _bits(state.force_mode) == _bits(tuple_state.force_mode)
        assert _bits(state.lost_since) == _bits(tuple_state.lost_since)
        assert _bits([state.switch_time]) == _bits([tuple_state.switch_time])
        modes_seen.add(tuple(state.force_mode.tolist()))
    # The sequence switched to force control and returned (both branches ran).
    assert len(modes_seen) >= 3 and (0.0,) * 6 in modes_seen


@pytest.mark.parametrize("values", [(1.0, -3.0, 2.0), (-0.0, 0.0, -1e-300), (np.nan, 5.0, 1.0),
                                    (5.0, np.nan, 1.0), (1.0, 2.0, np.nan), (-np.inf, 1.0, 0.0)])
def test_largest_magnitude_is_np_max_of_np_abs(values):
    expected = float(np.max(np.abs(np.array(values))))
    got = _largest_magnitude(*values)
    assert _bits([got]) == _bits([expected])
