"""The slab track on the tunnel invert: rail, pads, slab beam, slab support, tunnel.

Per axial wavenumber ``xi`` (Forrest & Hunt 2006, sec. 4, the track coupled at the
invert through its support, here with the slab beam of CONTRACT §2 between):

- the tunnel's invert flexibility ``H_inv(xi)`` (:mod:`solver.tunnel.model`) in series
  with the slab support ``k_f``; both rails load the slab, so each rail sees the tunnel
  under twice its own force: ``k_t = 1 / (1/k_f + 2 H_inv)`` [N/m^2] (DESIGN §5.1);
- the slab beam ``S = EI_s xi^4 - m_s w^2 + k_t`` (embedded sleeper mass smeared);
- the rail on its pads ``D_r = a/d + k_p S / (S + k_p)`` (``a/d`` the free rail of
  :mod:`solver.track.beam`, Euler or Timoshenko);
- the rail receptance ``(1/pi) int cos(xi x) / D_r dxi`` and the force on the invert per
  unit rail force (both rails) ``T = 2 k_t k_p / ((S + k_p) D_r)``.

The tunnel kernels are cubic splines over the PiP rule's nodes (smooth on the scale of
the soil's damping); the track's own bending waves, whose poles are as sharp as the
rail's loss factor, get a finer rule of their own (:func:`track_rule`). All units SI,
``exp(+i w t)``, displacements downwards.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.linalg import solve_banded

from solver.damping import modulus_factor
from solver.scenario import Track
from solver.track.beam import rail_polynomials
from solver.track.continuous import ContinuousTrack
from solver.track.kernel import polyval
from solver.tunnel.model import TunnelModel
from solver.tunnel.wavenumber import Quadrature, panel_quadrature

#: rail and wall responses :class:`TunnelTrack` keeps for later calls with the same
#: frequencies and distances (a run's wheels, other vehicles on the same track)
KEPT_RESPONSES = 64


def not_a_knot_spline(x: np.ndarray, y: np.ndarray, xq: np.ndarray) -> np.ndarray:
    """The not-a-knot cubic spline through ``(x, y)`` evaluated at ``xq`` (the end
    polynomials continued outside): ``scipy.interpolate.CubicSpline(x, y, axis=0)(xq)``
    built directly (slopes from the same banded system, de Boor 1978, A Practical Guide
    to Splines, ch. IV; Hermite cubics per interval), without its per-call overhead.
    ``x`` (n,) increasing, n >= 4; ``y`` (n, ...) real or complex."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y)
    dx = np.diff(x)
    shape = (-1,) + (1,) * (y.ndim - 1)
    slope = np.diff(y, axis=0) / dx.reshape(shape)
    n = x.size
    band = np.zeros((3, n))
    band[1, 1:-1] = 2.0 * (dx[:-1] + dx[1:])
    band[0, 2:] = dx[:-1]
    band[-1, :-2] = dx[1:]
    b = np.empty(y.shape, dtype=np.result_type(y, float))
    b[1:-1] = 3.0 * (dx[1:].reshape(shape) * slope[:-1] + dx[:-1].reshape(shape) * slope[1:])
    d0, d1 = x[2] - x[0], x[-1] - x[-3]
    band[1, 0], band[0, 1] = dx[1], d0
    b[0] = ((dx[0] + 2.0 * d0) * dx[1] * slope[0] + dx[0] ** 2 * slope[1]) / d0
    band[1, -1], band[-1, -2] = dx[-2], d1
    b[-1] = (dx[-1] ** 2 * slope[-2] + (2.0 * d1 + dx[-1]) * dx[-2] * slope[-1]) / d1
    sl = solve_banded((1, 1), band, b, overwrite_ab=True, overwrite_b=True, check_finite=False)
    i = np.clip(np.searchsorted(x, xq, side="right") - 1, 0, n - 2)
    t = (xq - x[i]).reshape(shape)
    h = dx[i].reshape(shape)
    s0, s1, m = sl[i], sl[i + 1], slope[i]
    c0 = (s0 + s1 - 2.0 * m) / (h * h)
    c1 = (3.0 * m - 2.0 * s0 - s1) / h
    return ((c0 * t + c1) * t + s0) * t + y[i]


def _spline(rule: Quadrature, values: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """Complex cubic spline of ``values`` (nxi, ...) over ``rule.xi`` at ``xi``; 0 beyond."""
    out = not_a_knot_spline(rule.xi, np.asarray(values, dtype=complex), xi)
    out[xi > rule.xi[-1]] = 0.0
    return out


class TunnelTrack:
    """A continuous ``slab_beam`` track on the invert of ``tunnel`` (a :class:`TunnelModel`).

    Receptances depend on ``x_response - x_load`` only (uniform track and tunnel);
    ``x_max`` [m] the farthest distance resolved (panels narrower than one period of
    ``cos(xi x_max)``).
    """

    def __init__(self, track: Track, tunnel: TunnelModel, x_max: float = 40.0) -> None:
        self.track = track
        self.x_max = float(x_max)
        self.tunnel = tunnel
        self._beam = ContinuousTrack(track)  # pads, slab support, smeared slab mass
        self._cache: dict[float, dict[str, Any]] = {}
        #: summary entries of the ring-mode convergence check and the limits met
        #: (:mod:`solver.tunnel.convergence`)
        self.convergence: dict[str, Any] = {}
        self.warnings: list[str] = []
        self.attrs: dict[str, Any] = {
            "model": "slab_beam",
            "support": "continuous",
            "foundation": "tunnel",
        }

    def track_wavenumber(self, omega: float) -> float:
        """The largest free bending wavenumber of rail and slab [rad/m] (rule design)."""
        rail, slab = self.track.rail, self._beam._slab()
        k_pad = self._beam.layers.pad.stiffness
        static = (k_pad / (4.0 * rail.bending_stiffness)) ** 0.25
        xr = (rail.mass_per_length * omega**2 / rail.bending_stiffness) ** 0.25
        xs = (slab.mass_per_length * omega**2 / slab.bending_stiffness) ** 0.25
        return float(max(static, xr, xs))

    def track_rule(self, frequency: float) -> Quadrature:
        """Panels fine enough for the track's least damped bending wave at ``frequency``."""
        omega = 2.0 * np.pi * max(frequency, 1e-3)
        coarse = self.tunnel.quadrature(frequency)
        top = self.track_wavenumber(omega)
        eta = max(min(self.track.rail.loss_factor, self._beam._slab().loss_factor), 0.005)
        width = min(0.25 * eta * top, coarse.edges[1] - coarse.edges[0])
        band = np.linspace(0.0, 2.0 * top, int(np.ceil(2.0 * top / width)) + 1)
        end = max(coarse.xi_max, 20.0 * top)
        tail = coarse.edges[coarse.edges > band[-1]]
        edges = np.unique(np.concatenate([band, tail, [end]]))
        edges = edges[edges <= end]
        # no panel wider than one period of cos(xi x_max)
        limit = 2.0 * np.pi / max(self.x_max, 1.0)
        parts = np.maximum(np.ceil(np.diff(edges) / limit).astype(int), 1)
        start = np.repeat(edges[:-1], parts)
        step = np.repeat(np.diff(edges) / parts, parts)
        offset = np.arange(parts.sum()) - np.repeat(np.cumsum(parts) - parts, parts)
        return panel_quadrature(np.append(start + step * offset, edges[-1]))

    def _block(self, frequency: float) -> dict[str, Any]:
        f = float(frequency)
        hit = self._cache.get(f)
        if hit is not None:
            return hit
        omega = 2.0 * np.pi * max(f, 1e-3)
        rule = self.track_rule(f)
        xi = rule.xi
        coarse = self.tunnel.quadrature(f)
        h_inv = _spline(coarse, self.tunnel.invert_kernel(f), xi)
        g, to_invert = self.chain(omega, xi, h_inv)
        hit = {
            "rule": rule,
            "rail": g,
            "to_invert": to_invert,
            "tail": 1.0 / (3.0 * np.pi * self.track.rail.bending_stiffness * rule.xi_max**3),
        }
        self._cache[f] = hit
        return hit

    def chain(
        self, omega: float, xi: np.ndarray, h_inv: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Rail receptance ``1 / D_r`` [m/N per m] and force on the invert per unit rail
        force ``T`` [-] at wavenumbers ``xi`` [rad/m] for the invert flexibility
        ``h_inv`` [m/N per m] there (module docstring), at ``omega`` [rad/s] >= 0."""
        xi = np.asarray(xi, dtype=float)
        lay = self._beam.layers
        k_p = complex(lay.pad.complex_stiffness(omega))
        k_f = complex(lay.slab_support.complex_stiffness(omega))
        k_t = 1.0 / (1.0 / k_f + 2.0 * h_inv)
        slab = self._beam._slab()
        factor = modulus_factor(slab.loss_factor, omega, slab.damping_model)
        s = slab.bending_stiffness * factor * xi**4
        s = s - slab.mass_per_length * omega**2 + k_t
        a, d = rail_polynomials(self.track.rail, np.array([omega]))
        free = polyval(a, xi[None, :] ** 2)[0] / polyval(d, xi[None, :] ** 2)[0]
        d_r = free + k_p * s / (s + k_p)
        return 1.0 / d_r, 2.0 * k_t * k_p / ((s + k_p) * d_r)

    def transfer_receptance(
        self, frequency: np.ndarray, x_load: float, x_response: np.ndarray
    ) -> np.ndarray:
        """Rail displacement at ``x_response`` [m] per unit force at ``x_load`` [m], (nf, nx).

        It depends on the distances ``x_response - x_load`` alone: those of the latest
        grids are kept (:meth:`_kept`), so vehicles run on this track with the same wheel
        spacing (``solver.tunnel.study.wall_levels``' variants) reuse them (a copy)."""
        x = np.atleast_1d(np.asarray(x_response, dtype=float)) - float(x_load)
        frequency = np.atleast_1d(np.asarray(frequency, dtype=float))

        def compute() -> np.ndarray:
            out = np.empty((frequency.size, x.size), dtype=complex)
            for i, f in enumerate(frequency):
                b = self._block(f)
                out[i] = b["rule"].inverse(b["rail"], x) + b["tail"] * (np.abs(x) < 1e-9)
            return out

        return self._kept(("rail", frequency.tobytes(), x.tobytes()), compute)

    def _kept(self, key: tuple, compute) -> np.ndarray:
        """``compute()``'s array, kept under ``key`` for the track's later calls with the
        same arguments (at most ``KEPT_RESPONSES`` kept; each caller gets a copy)."""
        kept = self.__dict__.setdefault("_kept_responses", {})
        hit = kept.get(key)
        if hit is None:
            hit = compute()
            if len(kept) >= KEPT_RESPONSES:
                kept.clear()
            kept[key] = hit
        return hit.copy()

    def invert_force_kernel(self, frequency: float) -> tuple[Quadrature, np.ndarray]:
        """(track rule, force on the invert per unit rail force ``T(xi)``) at ``frequency``."""
        b = self._block(frequency)
        return b["rule"], b["to_invert"]

    def _kernel(self, f: float, kind: str, where: np.ndarray, t: np.ndarray) -> np.ndarray:
        """``T(xi)`` times the splined wall or surface kernel, cached per frequency and
        point set (several wheels reuse it)."""
        key = (float(f), kind, where.tobytes())
        cache = self.__dict__.setdefault("_kernels", {})
        hit = cache.get(key)
        if hit is None:
            rule = self._block(f)["rule"]
            coarse = self.tunnel.quadrature(f)
            if kind == "wall":
                raw = self.tunnel.wall_kernel(f, where)
            elif kind == "point":
                raw = self.tunnel.point_kernel(f, where.reshape(-1, 2))
            else:
                raw = self.tunnel.surface_kernel(f, where)
            hit = t[:, None] * _spline(coarse, raw, rule.xi)
            if len(cache) > 4096:
                cache.clear()
            cache[key] = hit
        return hit

    def wall_transfer(self, frequency: np.ndarray, theta: np.ndarray, dx: np.ndarray) -> np.ndarray:
        """Downward wall displacement at angles ``theta`` [rad] and distances ``dx`` [m]
        from the rail force, per unit rail force (both rails loaded), (nf, npoints)."""
        theta = np.atleast_1d(np.asarray(theta, dtype=float))
        dx = np.ascontiguousarray(np.broadcast_to(np.asarray(dx, dtype=float), theta.shape))
        frequency = np.atleast_1d(np.asarray(frequency, dtype=float))

        def compute() -> np.ndarray:
            out = np.empty((frequency.size, theta.size), dtype=complex)
            for i, f in enumerate(frequency):
                rule, t = self.invert_force_kernel(f)
                kern = self._kernel(f, "wall", theta, t)
                cosx = np.cos(np.outer(rule.xi, dx))
                out[i] = np.einsum("xp,x,xp->p", kern, rule.weight, cosx)
            return out

        return self._kept(("wall", frequency.tobytes(), theta.tobytes(), dx.tobytes()), compute)

    def surface_transfer(self, frequency: np.ndarray, y: np.ndarray, dx: np.ndarray) -> np.ndarray:
        """Vertical ground-surface displacement at lateral offsets ``y`` [m] and distances
        ``dx`` [m] from the rail force, per unit rail force (both rails), (nf, npoints)."""
        y = np.atleast_1d(np.asarray(y, dtype=float))
        dx = np.broadcast_to(np.asarray(dx, dtype=float), y.shape)
        out = np.empty((np.size(frequency), y.size), dtype=complex)
        for i, f in enumerate(np.atleast_1d(frequency)):
            rule, t = self.invert_force_kernel(f)
            kern = self._kernel(f, "surface", y, t)
            cosx = np.cos(np.outer(rule.xi, dx))
            out[i] = np.einsum("xp,x,xp->p", kern, rule.weight, cosx)
        return out

    def point_transfer(
        self, frequency: np.ndarray, y: np.ndarray, z: np.ndarray, dx: np.ndarray
    ) -> np.ndarray:
        """Vertical (downward) soil displacement at lateral offsets ``y`` [m], depths ``z``
        [m] below the ground surface and distances ``dx`` [m] from the rail force, per
        unit rail force (both rails), (nf, npoints) (:meth:`TunnelModel.point_kernel`)."""
        where = np.stack(
            np.broadcast_arrays(np.asarray(y, dtype=float), np.asarray(z, dtype=float)), axis=-1
        ).reshape(-1, 2)
        dx = np.broadcast_to(np.asarray(dx, dtype=float), where.shape[:1])
        out = np.empty((np.size(frequency), where.shape[0]), dtype=complex)
        for i, f in enumerate(np.atleast_1d(frequency)):
            rule, t = self.invert_force_kernel(f)
            kern = self._kernel(f, "point", where, t)
            cosx = np.cos(np.outer(rule.xi, dx))
            out[i] = np.einsum("xp,x,xp->p", kern, rule.weight, cosx)
        return out
