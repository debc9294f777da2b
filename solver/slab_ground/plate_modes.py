"""Modes of a rectangular Kirchhoff plate with guided edges, and their Fourier transforms.

Guided edges (zero slope and zero Kirchhoff shear on every edge) make
``Phi_nm(x, y) = X_n(x) Y_m(y)``, ``X_n(x) = cos(n pi (x + L_x/2) / L_x)``, exact modes of
the plate with wavenumbers ``k_nm^2 = (n pi / L_x)^2 + (m pi / L_y)^2``, modal stiffness
``D (1 + i eta) k_nm^4`` and mass ``rho h`` per unit ``int Phi^2 dA = L_x L_y e_n e_m``
(``e_0 = 1``, ``e_n = 1/2``) (Leissa 1969, Vibration of Plates, NASA SP-160, sec. 4.3).
x, y are measured from the slab centre. The transform used everywhere is
``X^(k) = int X_n(x) exp(i k x) dx = iota_n Xt_n(k)`` with ``iota_n = 1`` for even n and
``i`` for odd n, and ``Xt_n`` real:

    even n:  Xt_n = (-1)^(n/2) (L/2) [sinc((k - k_n) L/2) + sinc((k + k_n) L/2)]
    odd n:   Xt_n = -(-1)^((n-1)/2) (L/2) [sinc((k - k_n) L/2) - sinc((k + k_n) L/2)]

with ``sinc z = sin z / z``, ``k_n = n pi / L``. Modes of one parity class
(n mod 2, m mod 2) are the only ones that couple through a ground whose kernel depends
on |k| alone, because the product of two transforms of unequal parity is odd in k_x or k_y.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.errors import ModelInputError


def mode_shape_1d(n: np.ndarray, length: float, x: np.ndarray) -> np.ndarray:
    """``cos(n pi (x + L/2) / L)`` [-], shape ``n.shape + x.shape``; ``x`` [m] from the centre."""
    n = np.asarray(n)
    x = np.asarray(x, dtype=float)
    return np.cos(np.multiply.outer(n * np.pi / length, x + 0.5 * length))


def mode_transform_1d(n: np.ndarray, length: float, k: np.ndarray) -> np.ndarray:
    """Real part ``Xt_n(k)`` [m] of the modes' Fourier transforms (module docstring).

    ``n`` mode numbers (1D), ``length`` [m], ``k`` [rad/m] any shape; returns
    ``(len(n),) + k.shape``. The two sincs of the module docstring share their numerators
    (``sin(a -+ b)`` with ``a = k L/2``, ``b = n pi/2``, is ``+-sin a`` or ``+-cos a``), so

        even n:  Xt_n = L a sin(a) / (a^2 - b^2),      odd n:  Xt_n = L a cos(a) / (a^2 - b^2)

    one sine and cosine per wavenumber instead of two sines per mode and wavenumber. Within
    ``NEAR_NODE`` of a node ``a = +-b`` (the removable singularity) the sinc form is used.
    """
    n = np.asarray(n)
    k = np.asarray(k, dtype=float)
    shape = (-1,) + (1,) * k.ndim
    a = (0.5 * length) * k
    b = (0.5 * np.pi * n).reshape(shape)
    odd = n % 2 == 1
    out = np.empty((n.size,) + k.shape)
    denominator = (a * a)[None] - b * b  # (a - b)(a + b)
    # each mode's numerator row (even: L a sin a, odd: L a cos a) gathered, then one
    # division over all modes (the same quotients as dividing the two parities apart)
    numerators = np.stack([length * a * np.sin(a), length * a * np.cos(a)])
    with np.errstate(divide="ignore", invalid="ignore"):  # the nodes are replaced below
        np.divide(np.take(numerators, odd.astype(np.intp), axis=0), denominator, out=out)
    # |a -+ b| < NEAR_NODE implies |a^2 - b^2| < NEAR_NODE (|a| + b)
    near = np.nonzero(np.abs(denominator) < NEAR_NODE * (np.abs(a)[None] + b + NEAR_NODE))
    if near[0].size:
        out[near] = _sinc_transform(n[near[0]], length, k[near[1:]])
    return out


#: distance ``|a -+ b|`` [-] from a node within which :func:`mode_transform_1d` takes the
#: sinc form (the closed form's relative round-off is ~ eps (1 + b / |a - b|))
NEAR_NODE = 1.0


def _sinc_transform(n: np.ndarray, length: float, k: np.ndarray) -> np.ndarray:
    """``Xt_n(k)`` [m] by the module docstring's sinc sums, elementwise in ``n`` and ``k``."""
    kn = n * np.pi / length
    half = 0.5 * length
    minus = np.sinc((k - kn) * half / np.pi)  # numpy sinc(x) = sin(pi x) / (pi x)
    plus = np.sinc((k + kn) * half / np.pi)
    odd = n % 2 == 1
    sign = np.where(odd, -((-1.0) ** ((n - 1) // 2)), (-1.0) ** (n // 2))
    return sign * half * np.where(odd, minus - plus, minus + plus)


def mode_phase(n: np.ndarray) -> np.ndarray:
    """``iota_n``: 1 for even n, i for odd n, so that ``X^ = iota_n Xt_n``."""
    return np.where(np.asarray(n) % 2 == 1, 1j, 1.0 + 0j)


@dataclass(frozen=True)
class PlateModes:
    """A truncated set of guided-edge modes of a rectangular slab, grouped by parity class.

    ``length`` L_x, ``width`` L_y [m]; ``n``, ``m`` mode numbers (all modes, ordered by
    class); ``classes[c]`` the indices into ``n``/``m`` of parity class c
    ((n mod 2, m mod 2) = (0,0), (0,1), (1,0), (1,1)); ``wavenumber_limit`` [rad/m].
    """

    length: float
    width: float
    n: np.ndarray
    m: np.ndarray
    classes: tuple[np.ndarray, ...]
    wavenumber_limit: float

    @property
    def count(self) -> int:
        return int(self.n.size)

    @property
    def wavenumber(self) -> np.ndarray:
        """k_nm [rad/m]."""
        return np.hypot(self.n * np.pi / self.length, self.m * np.pi / self.width)

    @property
    def norm(self) -> np.ndarray:
        """``int Phi_nm^2 dA = L_x L_y e_n e_m`` [m^2]."""
        en = np.where(self.n == 0, 1.0, 0.5)
        em = np.where(self.m == 0, 1.0, 0.5)
        return self.length * self.width * en * em

    def shape(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Mode shapes at points (x, y) [m] from the slab centre: (count, npoints)."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        y = np.atleast_1d(np.asarray(y, dtype=float))
        return mode_shape_1d(self.n, self.length, x) * mode_shape_1d(self.m, self.width, y)


def truncate(length: float, width: float, wavenumber_limit: float) -> PlateModes:
    """All modes with ``k_nm <= wavenumber_limit`` [rad/m] (at least the rigid mode)."""
    if not (length > 0 and width > 0):
        raise ModelInputError("the slab needs a positive length and width")
    n_max = int(np.floor(wavenumber_limit * length / np.pi))
    m_max = int(np.floor(wavenumber_limit * width / np.pi))
    nn, mm = np.meshgrid(np.arange(n_max + 1), np.arange(m_max + 1), indexing="ij")
    nn, mm = nn.ravel(), mm.ravel()
    keep = np.hypot(nn * np.pi / length, mm * np.pi / width) <= wavenumber_limit * (1 + 1e-12)
    nn, mm = nn[keep], mm[keep]
    order = np.lexsort((mm, nn, mm % 2, nn % 2))
    nn, mm = nn[order], mm[order]
    parity = 2 * (nn % 2) + (mm % 2)
    classes = tuple(np.flatnonzero(parity == c) for c in range(4))
    return PlateModes(length, width, nn, mm, classes, float(wavenumber_limit))
