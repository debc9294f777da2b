"""Axial-wavenumber quadrature of the tunnel: Gauss panels and the inverse transform.

Every tunnel response is ``u(x) = (1/2 pi) int H(xi) exp(i xi x) dxi`` with ``H`` even
in ``xi`` for the vertical and lateral components (the tunnel and its loads are
symmetric about x = 0), so ``u(x) = (1/pi) int_0^inf H(xi) cos(xi x) dxi``.

The soil's kernel changes fastest near the body-wave wavenumbers, over a width set by
the damping (``~ eta k_s / 2``); the panels there are narrower than that and than one
period of ``cos(xi x)`` at the farthest distance wanted, and widen geometrically beyond
twice the largest wavenumber of the problem.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

#: Gauss-Legendre points per panel
PANEL_POINTS = 6


@dataclass(frozen=True)
class Quadrature:
    """Nodes ``xi`` [rad/m] and weights on ``[0, xi_max]`` (already divided by pi).

    ``edges`` [rad/m] the panels' ends.
    """

    xi: np.ndarray
    weight: np.ndarray
    xi_max: float
    edges: np.ndarray

    def inverse(self, h: np.ndarray, x: np.ndarray | float = 0.0) -> np.ndarray:
        """``(1/pi) int_0^xi_max H(xi) cos(xi x) dxi`` over the last axis of ``h``.

        ``h`` (..., nxi); ``x`` [m] (nx,) or scalar; returns (..., nx) (or (...)).
        """
        x = np.asarray(x, dtype=float)
        if x.ndim == 0:
            return real_matmul(h, self.weight)
        return real_matmul(h, self.weight[:, None] * np.cos(np.outer(self.xi, x)))


def real_matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` for complex ``a`` and real ``b`` as two real products (numpy's mixed
    complex-by-real matmul takes a loop several times slower than BLAS; the same sums)."""
    a = np.asarray(a)
    if not np.iscomplexobj(a):
        return a @ b
    return (a.real @ b) + 1j * (a.imag @ b)


@functools.lru_cache(maxsize=8)
def _gauss_legendre(points: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [-1, 1] (computed once per order)."""
    g, w = np.polynomial.legendre.leggauss(points)
    g.setflags(write=False)
    w.setflags(write=False)
    return g, w


def panel_quadrature(edges: np.ndarray, points: int = PANEL_POINTS) -> Quadrature:
    """Composite Gauss-Legendre rule over panels ``edges`` (increasing) [rad/m]."""
    g, w = _gauss_legendre(int(points))
    lo, hi = edges[:-1, None], edges[1:, None]
    xi = (0.5 * (hi - lo) * g + 0.5 * (hi + lo)).ravel()
    weight = (0.5 * (hi - lo) * w).ravel() / np.pi
    return Quadrature(xi, weight, float(edges[-1]), np.asarray(edges, dtype=float))


def tunnel_quadrature(
    k_s: float,
    damping: float,
    xi_top: float,
    xi_max: float,
    x_max: float = 0.0,
    refine: float = 1.0,
) -> Quadrature:
    """Panels for one frequency.

    ``k_s`` [rad/m] the soil's shear wavenumber (real part), ``damping`` its loss
    factor, ``xi_top`` [rad/m] the largest wavenumber with a feature (body waves,
    bending waves of track and lining), ``xi_max`` [rad/m] the end of the integral,
    ``x_max`` [m] the farthest distance along the tunnel the rule must resolve,
    ``refine`` > 1 for a finer rule (convergence checks).
    """
    width = max(damping, 0.02) * k_s  # ~ twice the half-width of the kernel near k_s
    width = min(width, 0.25 * k_s)
    if x_max > 0:
        width = min(width, 2.0 * np.pi / x_max)
    width = max(width / refine, 1e-4)
    # dense over the body waves (k_p < k_s), then geometric panels out to xi_max
    dense_end = max(2.0 * k_s, 4.0 * width)
    n_dense = int(np.ceil(dense_end / width))
    edges = list(np.linspace(0.0, dense_end, n_dense + 1))
    step = width
    top = max(xi_top, dense_end)
    while edges[-1] < xi_max:
        grow = 1.0 + 0.5 / refine
        step = step * grow if edges[-1] > top or x_max <= 0 else step
        step = min(step, 2.0 * np.pi / x_max) if x_max > 0 else step
        edges.append(edges[-1] + step)
    return panel_quadrature(np.asarray(edges))
