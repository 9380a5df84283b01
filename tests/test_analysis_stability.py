"""Free-motion linearization (eqs. 8, 13), the instability cases, scans and maps."""

import itertools

import numpy as np
import pytest

from hybrid_systems.analysis.instability import (
    PLANAR_LINK_LENGTHS_M,
    classical_selection_spectrum,
    elbow_is_up,
    instability_cases,
    mirror_planar_posture,
    planar_elbow_cases,
    search_instability,
)
from hybrid_systems.analysis.kinematics import planar_forward, planar_jacobian, tcp_jacobian
from hybrid_systems.analysis.linearization import (
    free_motion_eigenvalues,
    free_motion_matrix,
    joint_grid_map,
    max_real_part,
    sampled_spectral_radius,
    scan_postures,
)
from hybrid_systems.analysis.plots import plot_stability_maps
from hybrid_systems.errors import ConfigError

SELECTIONS = [np.array(b, dtype=float) for b in itertools.product((0, 1), repeat=6)
              if 0 < sum(b) < 6]


def _yumi_postures(count, seed):
    return np.random.default_rng(seed).uniform(-2.0, 2.0, (count, 7))


def test_classical_selection_is_an_oblique_projector_with_eigenvalues_0_and_1():
    J = tcp_jacobian(_yumi_postures(50, 0))
    for s in SELECTIONS[::7]:
        eig = classical_selection_spectrum(J, s)
        dist = np.minimum(np.abs(eig), np.abs(eig - 1.0))
        assert dist.max() < 1e-8
        assert np.allclose(np.sort(eig.real, axis=-1)[:, -int(6 - s.sum()):], 1.0, atol=1e-8)


def test_equal_gains_never_destabilize_the_classical_scheme():
    J = tcp_jacobian(_yumi_postures(400, 1))
    for s in SELECTIONS:
        assert max_real_part(J, s, np.full(7, 8.0), np.full(7, 0.03), "classical").max() < 0


def test_modified_scheme_is_stable_for_any_gains():
    rng = np.random.default_rng(2)
    J = tcp_jacobian(_yumi_postures(300, 2))
    for s in SELECTIONS[::3]:
        T = rng.uniform(0.01, 0.06, 7)
        K = rng.uniform(0.05, 1.0, 7) / T
        assert max_real_part(J, s, K, T, "modified").max() < 0


def test_reduced_spectrum_is_the_full_one_without_structural_zeros():
    J = tcp_jacobian(np.array([0.3, -0.6, -0.9, 0.8, -1.7, 0.5, 1.1]))
    s = np.array([0, 0, 0, 1.0, 0, 1])
    K, T = np.array([8, 8, 6, 6, 5, 5, 5.0]), np.array([0.04, 0.04, 0.03, 0.03, 0.02, 0.02, 0.02])
    for variant in ("classical", "modified"):
        full = np.linalg.eigvals(free_motion_matrix(J, s, K, T, variant))
        red = free_motion_eigenvalues(J, s, K, T, variant)
        zeros = full[np.abs(full) < 1e-7]
        assert zeros.size == 7 - 4 and red.size == 14 - zeros.size
        rest = np.sort_complex(full[np.abs(full) >= 1e-7])
        np.testing.assert_allclose(np.sort_complex(red), rest, atol=1e-6)


def test_shipped_instability_cases_hold_continuous_and_sampled():
    for case in instability_cases():
        assert "instability" in case.name
        assert np.all(np.asarray(case.position_gain_per_s) * case.time_constants_s <= 1.0)
        assert case.max_real_part("classical") > 1.0, case.name
        assert case.max_real_part("modified") < 0.0, case.name
        J = case.jacobian()
        args = (case.selection, case.position_gain_per_s, case.time_constants_s)
        assert sampled_spectral_radius(J, *args, "classical", 0.04) > 1.0
        assert sampled_spectral_radius(J, *args, "modified", 0.04) < 1.0
        data = case.to_dict()
        assert data["classical_max_real_part"] == pytest.approx(case.max_real_part("classical"))


def test_footnote_elbow_down_unstable_elbow_up_stable():
    down, up = planar_elbow_cases()
    L = np.array(PLANAR_LINK_LENGTHS_M)
    np.testing.assert_allclose(planar_forward(np.array(down.posture_rad), L),
                               planar_forward(np.array(up.posture_rad), L), atol=1e-12)
    assert not elbow_is_up(np.array(down.posture_rad), L) and elbow_is_up(np.array(up.posture_rad), L)
    assert down.max_real_part("classical") > 0 > up.max_real_part("classical")
    assert down.max_real_part("modified") < 0 and up.max_real_part("modified") < 0


def test_elbow_mirror_is_spectrally_neutral_when_the_tip_is_on_an_axis():
    """Tip on the x axis: reflection y -> -y keeps S, so up and down share their spectrum."""
    L = np.array(PLANAR_LINK_LENGTHS_M)
    q = np.array([0.5, -0.7, -0.6])
    tip = planar_forward(q, L)
    q = q - np.array([np.arctan2(tip[1], tip[0]), 0, 0])     # rotate the tip onto the x axis
    mirrored = mirror_planar_posture(q, L)
    K, T = np.array([2.0, 8.33, 12.5]), np.array([0.05, 0.03, 0.02])
    for s in (np.array([1.0, 0]), np.array([0, 1.0])):
        a = free_motion_eigenvalues(planar_jacobian(q, L), s, K, T, "classical")
        b = free_motion_eigenvalues(planar_jacobian(mirrored, L), s, K, T, "classical")
        np.testing.assert_allclose(np.sort_complex(a), np.sort_complex(b), atol=1e-9)


def test_search_finds_planar_instabilities_only_with_unequal_gains():
    q = np.random.default_rng(4).uniform(-np.pi, np.pi, (4000, 3))
    T = np.array([0.05, 0.03, 0.02])
    result = search_instability(arm="planar3", postures=q, task_directions=["x", "y"],
                                min_singular_value=0.1,
                                gain_sets={"equal": (np.full(3, 5.0), np.full(3, 0.03)),
                                           "unequal": (np.array([2.0, 8.33, 12.5]), T)})
    assert result.fraction("equal") == 0.0
    assert result.fraction("unequal") > 0.005
    assert result.modified_unstable() == 0
    best = result.best["unequal"]
    assert best.max_real_part("classical") > 0 > best.max_real_part("modified")
    with pytest.raises(ConfigError, match="Sigma"):
        search_instability(arm="planar3", postures=q[:5], task_directions=["x", "y"],
                           gain_sets={"hot": (np.full(3, 50.0), np.full(3, 0.03))})


def test_ten_thousand_posture_scan_prints_its_time():
    q = _yumi_postures(10_000, 9)
    s = np.array([0, 0, 0, 0, 0, 1.0])
    T = np.array([0.04, 0.04, 0.03, 0.03, 0.02, 0.02, 0.02])
    result = scan_postures(tcp_jacobian, q, s, 1 / (4 * T), T)
    print(f"\n10,000 YuMi postures, both variants: {result['elapsed_s']:.2f} s; classical unstable "
          f"{(result['classical'] > 0).mean():.2%}, modified {(result['modified'] > 0).mean():.2%}")
    assert result["classical"].shape == (10_000,)
    assert (result["modified"] < 0).all()
    # The vectorized scan gives, posture by posture, what max_real_part gives
    # for that posture alone (first, middle and last few of the stack).
    for i in (0, 1, 4_999, 9_998, 9_999):
        for variant in ("classical", "modified"):
            alone = max_real_part(tcp_jacobian(q[i]), s, 1 / (4 * T), T, variant)
            assert result[variant][i] == pytest.approx(float(alone), rel=1e-9, abs=1e-12)


def test_grid_map_and_plot(tmp_path):
    case = instability_cases()[1]
    m = joint_grid_map(tcp_jacobian, case.posture_rad, (3, 4), ((-2.0, 1.3), (-4.0, 4.0)),
                       case.selection, case.position_gain_per_s, case.time_constants_s, points=31)
    assert m["classical"].shape == (31, 31)
    assert m["classical"].max() > 0 and m["modified"].max() < 0
    # Entry [b, a] is the posture with joint 3 at q_a[a] and joint 4 at q_b[b]
    # (image convention, joint_grid_map's docstring).
    a_index, b_index = 7, 20
    q = np.array(case.posture_rad, dtype=float)
    q[3], q[4] = m["q_a"][a_index], m["q_b"][b_index]
    alone = max_real_part(tcp_jacobian(q), case.selection, case.position_gain_per_s,
                          case.time_constants_s, "classical")
    assert m["classical"][b_index, a_index] == pytest.approx(float(alone), rel=1e-9, abs=1e-12)
    path = plot_stability_maps(m, tmp_path / "map.png")
    assert path.stat().st_size > 10_000
