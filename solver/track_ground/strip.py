"""The ground under a uniformly loaded strip, in the wavenumber kx along the track (2.5D).

A vertical traction ``q(kx) / (2 b)`` uniform across a strip ``|y| <= b`` of the ground
surface (a force ``q`` per unit length of track, ``exp(+i w t)``) gives the vertical
displacement at lateral offset ``y`` (Sheng, Jones & Petyt 1999, J. Sound Vib. 225(1),
3-28, eq. 15-17; DESIGN §5.1)::

    u(kx, y) / q = G(kx, y) = (1 / 2 pi) int N(sqrt(kx^2 + ky^2)) sinc(ky b) exp(-i ky y) dky
                 = (1 / pi) int_0^inf N(k) sinc(ky b) cos(ky y) dky,

``N(k)`` the ground's surface flexibility (:class:`solver.ground.GroundKernel`, layer
stiffness matrices of Kausel & Roesset 1981), ``sinc(t) = sin(t) / t``. ``H(kx) =
G(kx, 0)`` is the centre-line flexibility the track is made compatible with.

How the ky integral is made cheap and accurate (vectorised over kx, y):

- ``N`` depends on ``k = |(kx, ky)|`` only: it is evaluated once per frequency on a
  radial grid (fine and uniform through the poles below ``1.5 k_s``, the spacing an
  eighth of the damping width ``eta k_s / 2`` of the slowest medium; geometric beyond)
  and interpolated linearly in ``k N(k)`` (exact for the static ``1 / k`` kernel);
  where ``k > 10^3 k_s`` the static kernel is used (the Rayleigh denominator cancels to
  round-off there, DESIGN §5.1).
- The static kernel of the top medium, regularised as ``N_ref = C / sqrt(k^2 + kappa^2)``
  (``C = (1 - nu*) / mu*``, Boussinesq), is subtracted and its strip integral added in
  closed form: ``int_0^inf sin(c t) / (t sqrt(t^2 + q^2)) dt = (1/q) int_0^{q c} K0(u) du``
  (Gradshteyn & Ryzhik 3.754.2 integrated in c; ``int K0`` by ``scipy.special.iti0k0``).
  The remainder falls as ``k^-3``, so the quadrature stops at a few shear wavenumbers
  whatever ``y`` and ``b`` are.
- The remainder's peak of width ``|kx|`` near ``ky = 0`` (low frequency, small kx: a log
  singularity of ``H`` as ``kx -> 0``) is resolved per kx by the map
  ``ky = s sinh(u)``, ``s ~ |kx|``, on ``[0, B]`` (rows with ``|kx| >= B`` have no peak
  there and share two Gauss panels); above ``B`` common Gauss-Legendre panels resolve
  the poles (a quarter of their width), ``sinc(ky b)`` and ``cos(ky y)``.

At depth z > 0 (receivers below the surface, CONTRACT §6.1 ``receivers`` ``z``) ``N`` is
the vertical displacement at z per surface traction, ``N_z`` of
:meth:`solver.ground.GroundKernel.flexibility` (an interface put at z in the layer
matrices). It decays as ``exp(-k z)``, so no static reference is subtracted: the ky
integral of ``N_z`` itself runs to ``DEPTH_DECAY / z`` (cost grows as 1 / z for shallow
receivers; z -> 0 tends to the surface result, tests/test_ground_depth.py).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.special import iti0k0

from solver.ground.kernel import GroundKernel
from solver.track_ground import strip_sums

_GAUSS = 8
_T, _W = np.polynomial.legendre.leggauss(_GAUSS)
#: static kernel replaces the dynamic one above this multiple of the largest k_s
_STATIC_RATIO = 1.0e3
#: at depth z the ky integral stops where exp(-k z) is below exp(-DEPTH_DECAY)
DEPTH_DECAY = 30.0


def _gauss_panels(edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on consecutive panels ``edges``."""
    t, w = _T, _W
    lo, hi = edges[:-1, None], edges[1:, None]
    half = 0.5 * (hi - lo)
    return (lo + half * (t + 1.0)).ravel(), (half * w).ravel()


def _int_k0(x: np.ndarray) -> np.ndarray:
    """``int_0^x K0(u) du`` for real or complex ``x`` with Re x >= 0 (real part used)."""
    x = np.asarray(x)
    return iti0k0(np.real(x))[1]


def static_strip_integral(c_static: complex, q: np.ndarray, b: float, y: np.ndarray) -> np.ndarray:
    """``(1/pi) int_0^inf C / sqrt(q^2 + ky^2) sinc(ky b) cos(ky y) dky`` [m/N per m].

    ``c_static`` C [1/Pa], ``q`` (nkx,) > 0 [rad/m], ``b`` strip half width [m], ``y``
    (ny,) [m]. Closed form (module docstring): ``C / (2 pi b) [J(y + b) - J(y - b)]``,
    ``J(c) = sign(c) (1/q) int_0^{q |c|} K0``. Returns (nkx, ny).
    """
    q = np.asarray(q, dtype=float)[:, None]
    y = np.asarray(y, dtype=float)[None, :]

    def j(c: np.ndarray) -> np.ndarray:
        return np.sign(c) * _int_k0(q * np.abs(c)) / q

    return c_static / (2.0 * np.pi * b) * (j(y + b) - j(y - b))


def cosine_weights(edges: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Product-integration weights ``W[j, m]`` with ``int F(t) cos(t y_m) dt ~ sum_j
    F(t_j) W[j, m]`` over the Gauss panels ``edges`` [rad/m] (nodes ``t_j`` of
    :func:`_gauss_panels`), for ``y`` (ny,) [m]; (8 npanels, ny).

    ``F`` is taken as its degree-7 interpolant on each panel's Gauss nodes and the
    interpolant times ``cos(t y)`` is integrated by Gauss rules on sub-panels at most
    half a period of ``cos(t y)`` wide: the panels need to resolve ``F`` only, not the
    oscillation (Davis & Rabinowitz 1984, Methods of Numerical Integration, sec. 2.10,
    product integration). Where a panel is already narrower than half a period the
    weights are the Gauss weights times ``cos(t_j y)``.
    """
    t, w = _T, _W
    lo, hi = edges[:-1, None], edges[1:, None]
    half = 0.5 * (hi - lo)  # (npan, 1)
    nodes = lo + half * (t + 1.0)
    y = np.atleast_1d(np.asarray(y, dtype=float))
    out = np.empty((nodes.size, y.size))
    for m, ym in enumerate(np.abs(y)):
        n_sub = int(np.ceil(float(np.max(2.0 * half)) * ym / np.pi))
        if n_sub <= 1:
            out[:, m] = (half * w * np.cos(ym * nodes)).ravel()
            continue
        s, ws, basis = _sub_rule(n_sub)
        c = np.cos(ym * (lo + half * (s + 1.0))) * ws * half  # (npan, 8 n_sub)
        out[:, m] = (c @ basis.T).ravel()
    return out


def _mapped_nodes(kx: np.ndarray, b0: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-row nodes and weights on ``[0, b0]`` [rad/m], (nkx, 80): ``ky = s sinh(u)``
    with ``s ~ |kx|``, geometric from ``|kx|`` up (the remainder's peak of width |kx|
    near ky = 0, module docstring)."""
    s = np.clip(kx, b0 * 1e-6, b0)[:, None]
    u_max = np.arcsinh(b0 / s)
    n_pan = int(np.ceil(np.arcsinh(1e6) / 1.5))
    pan = np.linspace(0.0, 1.0, n_pan + 1)
    tt = (pan[:-1, None] + 0.5 * (pan[1:, None] - pan[:-1, None]) * (_T + 1.0)).ravel()
    ww = (0.5 * (pan[1:, None] - pan[:-1, None]) * _W).ravel()
    u = u_max * tt[None, :]
    return s * np.sinh(u), s * np.cosh(u) * u_max * ww[None, :]


@functools.lru_cache(maxsize=256)
def _sub_rule(n_sub: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gauss nodes ``s`` and weights on ``n_sub`` equal sub-panels of [-1, 1] and the
    Lagrange basis of the panel's Gauss nodes there, (8, 8 n_sub)."""
    t, w = _T, _W
    sub = np.linspace(-1.0, 1.0, n_sub + 1)
    s = (sub[:-1, None] + 0.5 * (sub[1:, None] - sub[:-1, None]) * (t + 1.0)).ravel()
    ws = np.repeat(0.5 * (sub[1:] - sub[:-1]), _GAUSS) * np.tile(w, n_sub)
    basis = np.ones((_GAUSS, s.size))
    for j in range(_GAUSS):
        for i in range(_GAUSS):
            if i != j:
                basis[j] *= (s - t[i]) / (t[j] - t[i])
    for a in (s, ws, basis):
        a.setflags(write=False)
    return s, ws, basis


@dataclass(frozen=True)
class RadialKernel:
    """``N(k)`` sampled on a radial grid at one frequency, interpolated in ``k N(k)``;
    beyond the table ``N = c_static / k`` (the static kernel; 0 at depth, where the
    table reaches past the decay of ``exp(-k z)``)."""

    k: np.ndarray
    kn: np.ndarray
    c_static: complex

    def __call__(self, k: np.ndarray) -> np.ndarray:
        k = np.asarray(k, dtype=float)
        kk = np.clip(k, self.k[0], None)
        re = np.interp(kk, self.k, self.kn.real)
        im = np.interp(kk, self.k, self.kn.imag)
        far = k > self.k[-1]
        out = (re + 1j * im) / kk
        if np.any(far):
            out = np.where(far, self.c_static / np.maximum(k, 1e-300), out)
        return out


def _common_edges(
    start: float, w_pole: float, w_far: float, k_pole: float, k_end: float, res: float
) -> np.ndarray:
    """Panel edges from ``start`` to ``k_end`` [rad/m]: ``w_pole`` wide below ``k_pole``,
    then growing as a quarter of the wavenumber (a 1/k tail stays resolved) up to
    ``w_far``."""
    edges = [start]
    e = start
    while e < k_end:
        w = w_pole if e < k_pole else min(w_far, max(0.25 * e / res, w_pole))
        e = e + w
        edges.append(e)
    return np.asarray(edges)


class StripGround:
    """The strip flexibilities ``G(kx, y)`` of one ground and strip half width ``b`` [m].

    ``ground`` a :class:`solver.scenario.Ground` or :class:`GroundKernel`;
    ``resolution`` scales every grid density (1 is the default accuracy, ~0.5 %).
    """

    def __init__(
        self, ground, half_width: float, resolution: float = 1.0, depth: float = 0.0
    ) -> None:
        self.kernel = ground if isinstance(ground, GroundKernel) else GroundKernel(ground)
        self.b = float(half_width)
        self.resolution = float(resolution)
        if depth < 0:
            raise ValueError("depth must be >= 0")
        #: receiver depth z [m]: G is the vertical displacement at z below (kx, y)
        self.depth = float(depth)
        top = self.kernel.top
        self.c_static = complex(top.static_flexibility_factor())
        #: the reference kernel's factor: C on the surface; none at depth, where N_z
        #: decays as exp(-k z) and is integrated as it is (module docstring)
        self.c_ref = self.c_static if self.depth == 0.0 else 0j
        #: with causal damping the large-k limit follows the moduli at each frequency
        self.causal = self.kernel.causal
        media = (*self.kernel.layers, self.kernel.halfspace)
        self.eta = max(
            min(float(np.imag(m.shear_modulus) / np.real(m.shear_modulus)) for m in media), 1e-3
        )
        self._radial_cache: dict[float, RadialKernel] = {}
        #: fewer kx than this: N is evaluated at each (kx, ky) node, not tabulated
        self.direct_below = 4

    def _c_static(self, frequency: float) -> complex:
        """C [1/Pa] of the static kernel ``C / k`` with the moduli at ``frequency`` [Hz]
        (``c_static`` unless the ground's damping is causal, :mod:`solver.damping`)."""
        if not self.causal:
            return self.c_static
        return complex(self.kernel.top_at(frequency).static_flexibility_factor())

    def _c_ref(self, frequency: float) -> complex:
        """The reference kernel's factor at ``frequency`` [Hz] (``c_ref``; 0 at depth)."""
        return self._c_static(frequency) if self.depth == 0.0 else 0j

    # -- wavenumber scales -------------------------------------------------------------
    def _ks(self, frequency: float) -> tuple[float, float]:
        return (
            self.kernel.shear_wavenumber_min(frequency),
            self.kernel.shear_wavenumber_max(frequency),
        )

    def radial(self, frequency: float, k_top: float) -> RadialKernel:
        """``N(k)`` at ``frequency`` [Hz] on a radial grid up to ``k_top`` [rad/m].

        Geometric (60 per decade; 10 per decade below 1 % of the slowest shear
        wavenumber, where ``N`` is flat), uniform through the poles (module docstring),
        geometric around the layers' scales and, at depth z, uniform to ``30 / z`` (the
        decay ``exp(-k z)``). A table asked to reach further than the cached one is
        extended, not rebuilt.
        """
        key = float(frequency)
        cached = self._radial_cache.get(key)
        if cached is not None and cached.k[-1] >= k_top:  # a longer table serves too
            return cached
        res = self.resolution
        if cached is not None:  # extend geometrically from the cached table's end
            k0 = float(cached.k[-1])
            n = max(int(np.ceil(60 * res * np.log10(k_top / k0))), 2)
            k_new = np.geomspace(k0, k_top, n + 1)[1:]
            kn = k_new * self._kernel_at(frequency, k_new, self._ks(frequency)[1])
            rk = RadialKernel(
                np.concatenate([cached.k, k_new]),
                np.concatenate([cached.kn, kn]),
                self._c_ref(frequency),
            )
            self._radial_cache[key] = rk
            return rk
        ks_min, ks_max = self._ks(frequency)
        h_min = min((m.thickness for m in self.kernel.layers), default=np.inf)
        k_lo = 1e-7 * max(k_top, 1.0)
        k_flat = min(max(1e-2 * ks_min, k_lo), k_top)
        parts = [
            np.geomspace(k_lo, k_flat, max(int(10 * res * np.log10(k_flat / k_lo)), 2)),
            np.geomspace(k_flat, k_top, max(int(60 * res * np.log10(k_top / k_flat)), 2)),
        ]
        if ks_max > 0:
            width = self.eta * ks_min / 2.0  # damping width of the slowest pole
            step = width / (8.0 * res)
            n = int(min(1.5 * ks_max / step, 20000))
            parts.append(np.linspace(step, 1.5 * ks_max, max(n, 2)))
        if np.isfinite(h_min):
            parts.append(np.geomspace(0.01 / h_min, min(100.0 / h_min, k_top), 200))
        if self.depth > 0:
            parts.append(np.linspace(0.0, DEPTH_DECAY / self.depth, int(600 * res))[1:])
        k = np.unique(np.concatenate(parts))
        k = k[(k > 0) & (k <= k_top)]
        rk = RadialKernel(k, k * self._kernel_at(frequency, k, ks_max), self._c_ref(frequency))
        if len(self._radial_cache) > 512:
            self._radial_cache.clear()
        self._radial_cache[key] = rk
        return rk

    def _kernel_at(self, frequency: float, k: np.ndarray, ks_max: float) -> np.ndarray:
        """``N(k)`` [m/Pa] at the receiver depth, evaluated at ``k`` [rad/m] (any shape;
        static far above k_s)."""
        out = np.empty(k.shape, dtype=complex)
        dynamic = k <= _STATIC_RATIO * ks_max if ks_max > 0 else np.zeros(k.shape, bool)
        kk = np.maximum(k, 1e-12)
        if np.any(dynamic):
            out[dynamic] = self.kernel.flexibility(frequency, kk[dynamic], depth=self.depth)
        if np.any(~dynamic):
            out[~dynamic] = self.kernel.flexibility(
                frequency, kk[~dynamic], depth=self.depth, quasi_static=True
            )
        return out

    def _kappa(self, frequency: float) -> float:
        """Regularisation of the reference kernel [rad/m]: the top medium's k_s."""
        omega = 2.0 * np.pi * frequency
        return float(np.real(self.kernel.top.wavenumbers(omega)[1]))

    def flexibility(
        self,
        frequency: float,
        kx: np.ndarray,
        y: np.ndarray = (0.0,),
        y_span: float | None = None,
        plain: bool = False,
    ) -> np.ndarray:
        """``G(kx, y)`` [m/N per m of track] at ``frequency`` [Hz], (nkx, ny).

        ``kx`` (nkx,) [rad/m] (sign irrelevant), ``y`` (ny,) lateral offsets [m].
        ``y_span`` the largest |y| the ky grid resolves (default ``max |y|``).
        ``plain`` sums in numpy on the stored (nkx, nky) integrand instead of the
        compiled fused loops of :mod:`solver.track_ground.strip_sums` (same grids, same
        result to round-off; the reference of ``benchmarks/bench_ground_train.py``).
        """
        kx = np.abs(np.atleast_1d(np.asarray(kx, dtype=float)))
        y = np.atleast_1d(np.asarray(y, dtype=float))
        y_span = float(np.max(np.abs(y))) if y_span is None else float(y_span)
        edges, b0 = self._ky_panels(frequency, float(kx.max(initial=0.0)), y_span, plain)
        if kx.size < self.direct_below and not plain:
            g = self._direct_sums(frequency, kx, y, edges, b0)
        else:
            g = self._grid_sums(frequency, kx, y, edges, b0, plain)
        g /= np.pi
        if self.depth > 0:
            return g
        q = np.sqrt(kx**2 + self._kappa(frequency) ** 2)
        q = np.maximum(q, 1e-12)
        return g + static_strip_integral(self._c_static(frequency), q, b=self.b, y=y)

    def _ky_panels(
        self, frequency: float, kx_top: float, y_span: float, plain: bool
    ) -> tuple[np.ndarray, float]:
        """The ky panel edges [rad/m] common to every kx row, and ``b0`` [rad/m]: below
        it the rows with ``kx < b0`` get mapped nodes of their own (their peak)."""
        res = self.resolution
        ks_min, ks_max = self._ks(frequency)
        b = self.b
        h_min = min((m.thickness for m in self.kernel.layers), default=np.inf)
        # common panels: poles (a quarter of their width) below 1.5 k_s, then sinc(ky b)
        # and the layers; the plain form also resolves cos(ky y) (half a period a panel)
        period = 2.0 * np.pi / (b + y_span)
        w_layer = 4.0 / h_min if np.isfinite(h_min) else 1e9
        w_osc = min(period / 2.0, 2.0 * np.pi / b / 2.0, w_layer) / res
        w_far = w_osc if plain else min(2.0 * np.pi / b / 2.0, w_layer) / res
        w_pole = max(self.eta * ks_min / 2.0, 1e-12) * 2.0 / res
        # the remainder falls as k^-3 above the shear wavenumbers (the strip's sinc only
        # matters while the remainder does)
        k_end = max(
            3.0 * ks_max,
            min(40.0 / b, 8.0 * ks_max + 4.0),
            20.0 / h_min if np.isfinite(h_min) else 0.0,
        )
        # above the ground's wavenumbers the remainder is ~(k_s/k)^2 of the static kernel:
        # follow it to 3 kx, but not beyond 10 k_s past the strip's own scale
        k_end = max(k_end, min(3.0 * kx_top, 10.0 * ks_max + 40.0 / b) + 1e-9)
        if self.depth > 0:  # at depth z the integrand itself decays as exp(-k z)
            k_end = max(k_end, DEPTH_DECAY / self.depth)
        b0 = min(w_osc, w_pole) if ks_max > 0 else w_osc
        return _common_edges(b0, w_pole, w_far, 1.5 * ks_max, k_end, res), b0

    def _remainder(self, frequency: float, rk) -> Callable[[np.ndarray], np.ndarray]:
        """``N(k) - N_ref(k)`` of squared wavenumbers [m/N m]: the kernel less the reference
        ``C / sqrt(k^2 + kappa^2)``, whose strip integral is closed form; ``rk`` the radial
        interpolant of the kernel, or ``None`` to evaluate it at the nodes themselves."""
        ks_max = self._ks(frequency)[1]
        kap2 = self._kappa(frequency) ** 2
        c_ref = self._c_ref(frequency)

        def remainder(kk2: np.ndarray) -> np.ndarray:
            kk = np.sqrt(kk2)
            n_k = self._kernel_at(frequency, kk, ks_max) if rk is None else rk(kk)
            return n_k - c_ref / np.sqrt(kk2 + kap2)

        return remainder

    def _strip_weight(self, ky: np.ndarray) -> np.ndarray:
        """The uniform traction over the width ``2 b``: ``sinc(ky b)`` [-]."""
        return np.sinc(ky * self.b / np.pi)

    def _direct_sums(self, frequency, kx, y, edges, b0) -> np.ndarray:
        """A few kx (moving loads): the kernel at the quadrature nodes themselves."""
        ky_c, _ = _gauss_panels(edges)
        ky_n, wy_n = _mapped_nodes(kx, b0)
        remainder = self._remainder(frequency, None)
        kx2 = (kx**2)[:, None]
        w_y = cosine_weights(edges, y) * self._strip_weight(ky_c)[:, None]
        g = remainder(kx2 + ky_c[None, :] ** 2) @ w_y
        f_n = remainder(kx2 + ky_n**2) * self._strip_weight(ky_n) * wy_n
        return g + np.einsum("ij,ijk->ik", f_n, np.cos(ky_n[:, :, None] * y[None, None, :]))

    def _grid_sums(self, frequency, kx, y, edges, b0, plain) -> np.ndarray:
        """Many kx: the kernel's radial interpolant, summed by the compiled fused loops of
        :mod:`solver.track_ground.strip_sums`, or (``plain``) in numpy on the stored
        (nkx, nky) integrand (the reference of ``benchmarks/bench_ground_train.py``)."""
        ky_c, wy_c = _gauss_panels(edges)
        # rows with |kx| >= b0 have no peak on [0, b0] (the compiled path gives them two
        # common Gauss panels there); the others get mapped nodes of their own
        near = np.ones(kx.size, bool) if plain else kx < b0
        ky_n, wy_n = _mapped_nodes(kx[near], b0)
        k_top = float(np.sqrt(kx.max(initial=0.0) ** 2 + edges[-1] ** 2)) * 1.01 + 1e-9
        rk = self.radial(frequency, k_top)
        weight = self._strip_weight
        if plain:
            remainder = self._remainder(frequency, rk)
            kx2 = (kx**2)[:, None]
            f_c = remainder(kx2 + ky_c[None, :] ** 2) * (weight(ky_c) * wy_c)[None, :]
            f_n = remainder(kx2 + ky_n**2) * weight(ky_n) * wy_n
            g = f_c @ np.cos(np.multiply.outer(ky_c, y))
            return g + np.einsum("ij,ijk->ik", f_n, np.cos(ky_n[:, :, None] * y[None, None, :]))
        args = (rk.k, rk.kn, self._c_ref(frequency), self._kappa(frequency) ** 2)
        kx2 = kx**2
        g = np.empty((kx.size, y.size), dtype=complex)
        # the far rows' two panels on [0, b0] come first: the weights on ``edges``
        # are the rest of the same array (each panel's product rule is its own)
        full = np.concatenate([[0.0, 0.5 * b0], edges])
        ky_f, _ = _gauss_panels(full)
        w_f = cosine_weights(full, y) * weight(ky_f)[:, None]
        if np.any(~near):
            g[~near] = strip_sums.common_sums(kx2[~near], ky_f, w_f, *args)
        if np.any(near):
            head = 2 * _GAUSS
            g[near] = strip_sums.common_sums(kx2[near], ky_f[head:], w_f[head:], *args)
            g[near] += strip_sums.row_sums(kx2[near], ky_n, weight(ky_n) * wy_n, y, *args)
        return g

    def static_limit(self, kx: np.ndarray, y: np.ndarray = (0.0,)) -> np.ndarray:
        """The static strip flexibility of a homogeneous half-space (Boussinesq), (nkx, ny)."""
        kx = np.abs(np.atleast_1d(np.asarray(kx, dtype=float)))
        return static_strip_integral(self.c_static, np.maximum(kx, 1e-12), self.b, y)
