"""Kernel normalisation, symmetry, gradient and support (tier 1)."""

import numpy as np
import pytest

from smoothflow.kernels import KERNELS, Kernel

CASES = [(name, dim) for name in KERNELS for dim in (1, 2, 3)]


@pytest.mark.parametrize("name,dim", CASES)
def test_moments_on_lattice(name, dim):
    """Zeroth moment sum_j W(x_j) dx^d = 1 and first moment sum_j x_j W dx^d = 0
    at a node of a unit lattice, h = 2 dx. Tolerance 2e-3: the lattice
    quadrature error of these kernels at h = 2 dx is at most 1.2e-3
    (Wendland C2, 2D); it reaches ~1e-2 for the Wendland kernels at h = 1.3 dx,
    their known bias at small neighbour numbers (Dehnen & Aly 2012)."""
    K = Kernel(name, dim)
    h = 2.0
    n = int(np.ceil(K.kappa * h)) + 1
    axis = np.arange(-n, n + 1.0)
    pts = np.stack([g.ravel() for g in np.meshgrid(*[axis] * dim, indexing="ij")], axis=1)
    w, _ = K(np.linalg.norm(pts, axis=1), h)
    assert abs(w.sum() - 1.0) < 2e-3
    assert np.abs((pts * w[:, None]).sum(0)).max() < 1e-12


@pytest.mark.parametrize("name,dim", CASES)
def test_continuous_normalisation(name, dim):
    """The radial integral of W over its support is 1 to quadrature accuracy."""
    K = Kernel(name, dim)
    h = 0.7
    r = np.linspace(0, K.kappa * h, 200001)
    w, _ = K(r, h)
    shell = {1: 2.0, 2: 2 * np.pi * r, 3: 4 * np.pi * r**2}[dim]
    assert np.trapezoid(w * shell, r) == pytest.approx(1.0, rel=1e-6)


@pytest.mark.parametrize("name,dim", CASES)
def test_gradient_matches_finite_difference(name, dim):
    """F = (dW/dr)/r against a central difference of W (step 1e-6 h: error
    O(1e-12) relative)."""
    K = Kernel(name, dim)
    h = 1.1
    r = np.linspace(0.01, K.kappa * h * 0.999, 400)
    eps = 1e-6 * h
    wp, _ = K(r + eps, h)
    wm, _ = K(r - eps, h)
    _, f = K(r, h)
    fd = (wp - wm) / (2 * eps)
    assert np.allclose(f * r, fd, rtol=1e-6, atol=1e-8 * np.abs(fd).max())


@pytest.mark.parametrize("name,dim", CASES)
def test_compact_support_and_positivity(name, dim):
    K = Kernel(name, dim)
    h = 0.5
    r_in = np.linspace(0, K.kappa * h * (1 - 1e-9), 1000)
    w_in, f_in = K(r_in, h)
    assert np.all(w_in > 0)
    assert np.all(f_in[1:] < 0)  # monotonically decreasing
    w_out, f_out = K(np.array([K.kappa * h, K.kappa * h * 1.5, 10.0]), h)
    assert np.all(w_out == 0) and np.all(f_out == 0)


def test_unknown_kernel_is_a_clear_error():
    with pytest.raises(ValueError, match="allowed: cubic"):
        Kernel("gaussian", 2)
