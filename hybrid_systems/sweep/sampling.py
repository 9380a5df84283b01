"""The points of a sampled sweep design (``spec.RandomDesign``): Latin hypercube or
plain random samples in the unit cube, mapped through each axis' distribution
(uniform, log-uniform, normal). Its own module because it loads scipy.stats
(0.7-1.2 s), which grid sweeps and the sweep workers do not need."""

import math

import numpy as np
from scipy.stats import norm, qmc

__all__ = ["random_rows"]


def _unit_samples(design):
    d = len(design.axes)
    if design.method == "latin_hypercube":
        return qmc.LatinHypercube(d=d, rng=design.seed).random(design.samples)
    u = np.random.default_rng(design.seed).random((design.samples, d))
    # random() is in [0, 1); keep the inverse CDFs finite.
    return np.clip(u, np.finfo(float).tiny, 1.0 - np.finfo(float).eps)


def random_rows(design):
    """The sampled points of a ``RandomDesign``: one {path: value} per sample."""
    u = _unit_samples(design)
    columns = []
    for j, axis in enumerate(design.axes):
        a, b = axis.parameters
        if axis.distribution == "uniform":
            x = a + u[:, j] * (b - a)
        elif axis.distribution == "log_uniform":
            x = np.exp(math.log(a) + u[:, j] * (math.log(b) - math.log(a)))
        else:
            x = norm.ppf(u[:, j], loc=a, scale=b)
        columns.append([float(v) for v in x])
    return [{axis.path: columns[j][k] for j, axis in enumerate(design.axes)}
            for k in range(design.samples)]
