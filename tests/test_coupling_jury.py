"""The explicit-coupling criterion k < (c / h)(1 - c h / m) is exact (Jury), not conservative.

docs/environments.md derives it: for the free mass the step map's characteristic
polynomial is p(z) = z^3 - 2 z^2 + (1 + alpha + beta) z - beta (alpha = h^2 k / m,
beta = h c / m); Jury's conditions reduce to alpha < beta (1 - beta), and on that
boundary p(z) = (z - beta)(z^2 - (2 - beta) z + 1): a root pair ON the unit circle.
"""

import numpy as np
import pytest

from hybrid_systems.environments.coupling import coupling_map, explicit_coupling_spectral_radius


CASES = [(20.0, 5.69, 1e-3), (100.0, 5.69, 1e-3), (100.0, 0.1, 2e-4), (3.0, 1.0, 1e-2)]


def _limit(c, m, h):
    return (c / h) * (1.0 - c * h / m)


@pytest.mark.parametrize("c, m, h", CASES)
def test_on_the_boundary_two_eigenvalues_lie_on_the_unit_circle(c, m, h):
    k = _limit(c, m, h)
    eig = np.linalg.eigvals(coupling_map(k, c, m, h))
    beta = h * c / m
    magnitudes = np.sort(np.abs(eig))
    # The factorization: one root at beta, a pair of modulus exactly 1.
    assert np.isclose(np.min(np.abs(eig - beta)), 0.0, atol=1e-9)
    assert magnitudes[-1] == pytest.approx(1.0, abs=1e-9)
    assert magnitudes[-2] == pytest.approx(1.0, abs=1e-9)
    pair = np.roots([1.0, -(2.0 - beta), 1.0])
    assert np.allclose(np.sort_complex(pair), np.sort_complex(eig[np.abs(eig - beta) > 1e-6]),
                       atol=1e-8)


@pytest.mark.parametrize("c, m, h", CASES)
def test_just_inside_is_stable_and_just_outside_unstable(c, m, h):
    k = _limit(c, m, h)
    assert explicit_coupling_spectral_radius(0.999 * k, c, m, h) < 1.0
    assert explicit_coupling_spectral_radius(1.001 * k, c, m, h) > 1.0


@pytest.mark.parametrize("c, m, h", CASES)
def test_the_map_has_the_cubic_of_the_derivation(c, m, h):
    k = 0.7 * _limit(c, m, h)
    alpha, beta = h * h * k / m, h * c / m
    eig = np.linalg.eigvals(coupling_map(k, c, m, h))
    cubic = np.roots([1.0, -2.0, 1.0 + alpha + beta, -beta])
    nonzero = eig[np.abs(eig) > 1e-12]
    assert np.allclose(np.sort_complex(nonzero), np.sort_complex(cubic), atol=1e-9)
