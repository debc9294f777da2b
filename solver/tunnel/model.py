"""The tunnel's responses to a vertical point force at its invert, per frequency.

:class:`TunnelModel` evaluates the PiP model (:mod:`solver.tunnel.pip`) on an axial
wavenumber rule per frequency (:mod:`solver.tunnel.wavenumber`) and caches the ring-mode
amplitudes of the wall, from which it builds the invert flexibility ``H_inv(xi)`` (the
kernel of ``tunnel.invert_receptance`` and of the track coupling), the wall kernels at
any angle and, through :mod:`solver.tunnel.halfspace_correction`, the ground surface and
any point of the soil outside the lining (:meth:`TunnelModel.point_kernel`).

Ring modes: ``n_modes`` are computed (default :data:`RING_MODES`); since every mode is
solved on its own, the partial sums show where the sum converged, and
:meth:`TunnelModel.ring_modes_needed` reports the fewest modes that hold every output
asked for within ``tolerance``.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from solver.ground.media import ComplexMedium
from solver.tunnel.pip import Lining, PipeInPipe, vertical_at
from solver.tunnel.wavenumber import (
    Quadrature,
    panel_quadrature,
    real_matmul,
    tunnel_quadrature,
)

#: a receiver closer to the ground surface than this [m] is on it (the surface kernel)
SURFACE_TOLERANCE = 1e-9

#: ring modes computed by default (n = 0 .. RING_MODES)
RING_MODES = 30
#: relative change of an output allowed from the last ring modes (a point force on a
#: shell converges like 1/N^2: 30 modes hold the invert point receptance to ~1 %)
RING_TOLERANCE = 1e-2
#: lowest frequency the full-space model is evaluated at [Hz]; below it, its value there
#: (the static limit of an elastic full space with a cavity is reached well above 0)
MIN_FREQUENCY = 0.5


class TunnelModel:
    """PiP tunnel ``lining`` in the full space of ``soil`` (the medium around the tunnel).

    ``n_modes`` ring modes (n = 0 .. n_modes), ``refine`` > 1 a finer wavenumber rule,
    ``xi_top`` [rad/m] a callable ``omega -> wavenumber`` of the largest feature the
    rule must resolve besides the soil's (the track's bending waves), ``x_max`` [m]
    the farthest distance along the tunnel the rule itself must resolve (0: the kernels
    are only splined onto a finer rule, :class:`solver.tunnel.track.TunnelTrack`, or
    integrated at x = 0). ``axis_depth`` [m] below the ground surface and ``layers``
    (top first, with thicknesses) above the medium ``soil`` that holds the tunnel, for
    the ground-surface kernels (:mod:`solver.tunnel.halfspace_correction`).
    """

    def __init__(
        self,
        lining: Lining,
        soil: ComplexMedium,
        n_modes: int = RING_MODES,
        refine: float = 1.0,
        xi_top=None,
        x_max: float = 0.0,
        axis_depth: float | None = None,
        layers: tuple[ComplexMedium, ...] = (),
    ) -> None:
        self.axis_depth = axis_depth
        self.layers = list(layers)
        self.lining = lining
        self.soil = soil
        self.pip = PipeInPipe(lining, soil)
        self.n_modes = int(n_modes)
        self.refine = float(refine)
        self.xi_top = xi_top
        self.x_max = float(x_max)
        self._cache: dict[float, tuple[Quadrature, np.ndarray]] = {}
        self._amplitudes: dict[float, np.ndarray] = {}
        self.attrs: dict[str, Any] = {
            "ring_modes_computed": self.n_modes + 1,
            "min_frequency_Hz": MIN_FREQUENCY,
        }

    def quadrature(self, frequency: float) -> Quadrature:
        """The axial wavenumber rule at ``frequency`` [Hz]."""
        return self.block(frequency)[0]

    def _rule(self, frequency: float) -> Quadrature:
        omega = 2.0 * np.pi * frequency
        k_s = float(np.real(self.soil.wavenumbers(omega)[1]))
        eta = float(np.imag(self.soil.shear_modulus) / np.real(self.soil.shear_modulus))
        top = k_s
        if self.xi_top is not None:
            top = max(top, float(self.xi_top(omega)))
        a = self.lining.mid_radius
        xi_max = max(3.0 * top, 2.0 * self.n_modes / a, 10.0 / self.lining.outer_radius)
        return tunnel_quadrature(k_s, eta, top, xi_max, self.x_max, self.refine)

    def block(self, frequency: float) -> tuple[Quadrature, np.ndarray]:
        """(rule, wall ring-mode amplitudes (nxi, nn, 3) [m/N]) per unit invert force."""
        f = max(float(frequency), MIN_FREQUENCY)
        hit = self._cache.get(f)
        if hit is None:
            rule = self._rule(f)
            modes, amp = self.pip.invert_modes_and_amplitudes(
                2.0 * np.pi * f, rule.xi, self.n_modes
            )
            hit = (rule, modes)
            self._cache[f] = hit
            self._amplitudes[f] = amp
        return hit

    def soil_amplitudes(self, frequency: float) -> np.ndarray:
        """The soil's potential amplitudes (nxi, nn, 3) of :meth:`block`'s wall modes
        (:meth:`solver.tunnel.pip.PipeInPipe.soil_amplitudes`, kept with them)."""
        f = max(float(frequency), MIN_FREQUENCY)
        self.block(f)
        return self._amplitudes[f]

    def invert_kernel(self, frequency: float, n_modes: int | None = None) -> np.ndarray:
        """``H_inv(xi)`` [m/N per unit force at wavenumber xi], (nxi,) on the rule."""
        modes = self.block(frequency)[1]
        n = modes.shape[1] if n_modes is None else n_modes + 1
        return modes[:, :n, 0].sum(axis=1)

    def wall_kernel(self, frequency: float, theta: np.ndarray, n_modes: int | None = None):
        """Downward wall displacement at angles ``theta`` [rad], (nxi, ntheta) [m/N]."""
        modes = self.block(frequency)[1]
        n = modes.shape[1] if n_modes is None else n_modes + 1
        return vertical_at(modes[:, :n], theta)

    def invert_receptance(self, frequency: np.ndarray, n_modes: int | None = None) -> np.ndarray:
        """The lining's invert point receptance [m/N], (nf,) (``tunnel.invert_receptance``)."""
        out = []
        for f in np.atleast_1d(np.asarray(frequency, dtype=float)):
            rule = self.quadrature(f)
            out.append(rule.inverse(self.invert_kernel(f, n_modes)))
        return np.asarray(out)

    def ring_modes_needed(self, frequency: np.ndarray, theta: np.ndarray = ()) -> dict[str, Any]:
        """The fewest ring modes holding the invert and wall receptances within tolerance.

        Returns ``{"needed": N, "converged": bool, "worst_change": c}``: N the smallest
        number such that every partial sum from N to ``n_modes`` stays within
        :data:`RING_TOLERANCE` of the full sum at every frequency (``c`` the largest
        relative change of the last five modes).
        """
        theta = np.atleast_1d(np.asarray(theta, dtype=float))
        angles = np.concatenate([[0.0], theta])
        needed, worst = 0, 0.0
        for f in np.atleast_1d(np.asarray(frequency, dtype=float)):
            rule, modes = self.block(f)
            n = np.arange(modes.shape[1])
            c = np.cos(np.outer(n, angles))
            s = np.sin(np.outer(n, angles))
            # per-mode contribution of u_z at each angle after the xi integral
            ur = np.einsum("xn,x->n", modes[..., 0], rule.weight)[:, None] * c
            ut = np.einsum("xn,x->n", modes[..., 1], rule.weight)[:, None] * s
            terms = ur * np.cos(angles) - ut * np.sin(angles)
            partial = np.cumsum(terms, axis=0)
            total = partial[-1]
            rel = np.abs(partial - total) / np.maximum(np.abs(total), 1e-300)
            bad = np.nonzero((rel > RING_TOLERANCE).any(axis=1))[0]
            needed = max(needed, int(bad[-1]) + 1 if bad.size else 0)
            tail = min(5, modes.shape[1] - 1)
            worst = max(worst, float(rel[-tail - 1].max()))
        return {
            "needed": needed,
            "computed": self.n_modes + 1,
            "converged": worst <= RING_TOLERANCE,
            "worst_change": worst,
        }

    @property
    def host_depth(self) -> float:
        """Depth [m] of the top of the medium holding the tunnel (0: homogeneous ground)."""
        return float(sum(m.thickness for m in self.layers))

    def surface_kernel(
        self, frequency: float, y: np.ndarray, refine: float = 1.0, adaptive: bool = True
    ):
        """Vertical ground-surface displacement at lateral offsets ``y`` [m] per unit
        invert force, on the PiP rule: (nxi, ny) [m/N], through the free surface and the
        layers (:mod:`solver.tunnel.halfspace_correction`).

        ``adaptive``: axial wavenumbers whose waves die out before the surface
        (:func:`~solver.tunnel.halfspace_correction.evanescent_cutoff`) are skipped (zero)
        and the k_y panels and stack nodes are fine only over the propagating waves;
        ``False`` is the plain reference (every node, uniformly fine rules)."""
        if self.axis_depth is None:
            raise ValueError("surface kernels need the tunnel's axis_depth")
        y = np.atleast_1d(np.asarray(y, dtype=float))
        f = max(float(frequency), MIN_FREQUENCY)
        omega = 2.0 * np.pi * f
        rule, modes = self.block(f)
        amp = self.soil_amplitudes(f)
        return self.surface_kernel_at(omega, rule.xi, modes, y, refine, adaptive, amplitudes=amp)

    def surface_kernel_at(
        self,
        omega: float,
        xi: np.ndarray,
        modes: np.ndarray,
        y: np.ndarray,
        refine: float = 1.0,
        adaptive: bool = True,
        ky_edges: np.ndarray | None = None,
        amplitudes: np.ndarray | None = None,
    ) -> np.ndarray:
        """:meth:`surface_kernel` for wall amplitudes ``modes`` (nxi, nn, 3) at
        wavenumbers ``xi`` [rad/m] and ``omega`` [rad/s] (any pairs, e.g. a moving load's
        ``omega = xi v``); (nxi, ny) [m/N]. ``ky_edges`` [rad/m]: extra k_y panel edges
        merged into the rule (a moving load's kernel varies on the scale of ``xi``
        near ``k_y = 0``), and the stack solved at every node rather than splined
        (:func:`~solver.tunnel.halfspace_correction.surface_spectrum`, ``exact``).
        ``amplitudes``: the soil's potentials of ``modes`` when known (otherwise solved)."""
        from solver.tunnel import halfspace_correction as hc

        if self.axis_depth is None:
            raise ValueError("surface kernels need the tunnel's axis_depth")
        xi = np.asarray(xi, dtype=float)
        y = np.atleast_1d(np.asarray(y, dtype=float))
        below = self.axis_depth - self.host_depth
        r_o = self.lining.outer_radius
        media = [*self.layers, self.soil]
        out = np.zeros((xi.size, y.size), dtype=complex)
        k_cut = None
        keep = np.ones(xi.size, dtype=bool)
        if adaptive:
            k_cut = hc.evanescent_cutoff(self.layers, self.soil, omega, below - r_o)
            keep = xi <= k_cut
            if not keep.any():
                return out
        xk = xi[keep]
        if amplitudes is None:
            amp = self.pip.soil_amplitudes(omega, xk, modes[keep])
        else:
            amp = amplitudes[keep]
        kr = hc.ky_rule(media, omega, below, float(np.abs(y).max()), refine, k_cut)
        if ky_edges is not None:
            edges = np.unique(np.concatenate([kr.edges, np.asarray(ky_edges, dtype=float)]))
            kr = panel_quadrature(edges[edges <= kr.edges[-1]])
        inc = hc.incident_field(self.soil, omega, xk, amp, r_o, below, kr.xi)
        nodes = None
        if adaptive:
            nodes = hc.stack_nodes(media, omega, float(np.hypot(xk.max(), kr.xi.max())), kr)
        exact = ky_edges is not None
        spec = hc.surface_spectrum(
            self.layers, self.soil, omega, xk, kr.xi, inc, None if exact else nodes, exact
        )
        out[keep] = real_matmul(spec, kr.weight[:, None] * np.cos(np.outer(kr.xi, y)))
        return out

    def point_kernel(
        self, frequency: float, points: np.ndarray, refine: float = 1.0, adaptive: bool = True
    ) -> np.ndarray:
        """Vertical (downward) soil displacement at points ``(y, z)`` [m] (lateral offset,
        depth below the ground surface) per unit invert force, on the PiP rule:
        (nxi, npoints) [m/N]; ``z`` 0 is :meth:`surface_kernel` (module
        :mod:`solver.tunnel.halfspace_correction` for the rest, :meth:`point_kernel_at`)."""
        points = np.atleast_2d(np.asarray(points, dtype=float))
        f = max(float(frequency), MIN_FREQUENCY)
        rule, modes = self.block(f)
        return self.point_kernel_at(
            2.0 * np.pi * f, rule.xi, modes, points, refine, adaptive, None, self.soil_amplitudes(f)
        )

    def point_kernel_at(
        self,
        omega: float,
        xi: np.ndarray,
        modes: np.ndarray,
        points: np.ndarray,
        refine: float = 1.0,
        adaptive: bool = True,
        ky_edges: np.ndarray | None = None,
        amplitudes: np.ndarray | None = None,
    ) -> np.ndarray:
        """:meth:`point_kernel` for wall amplitudes ``modes`` (nxi, nn, 3) at ``xi``
        [rad/m] and ``omega`` [rad/s] (arguments as :meth:`surface_kernel_at`).

        Depth receivers (issue 9: ``receivers[i].z`` > 0), with the approximation of
        Hussein et al. (2014) (the cavity does not re-scatter the field reflected by the
        surface and the layers):

        - in the layers above the tunnel's medium: the stack's whole field at that depth
          (an interface put there, :func:`~solver.tunnel.halfspace_correction.layer_response`);
        - in the medium holding the tunnel: the PiP full-space field at the point itself
          (the soil's ring modes at its radius from the axis,
          :meth:`solver.tunnel.pip.PipeInPipe.soil_modes_at`, vertical component at its
          angle from the invert) plus the field the surface and the layers reflect down
          (:func:`~solver.tunnel.halfspace_correction.depth_spectrum`).

        Points must lie outside the lining (distance from the axis >= its outer radius).
        """
        points = np.atleast_2d(np.asarray(points, dtype=float))
        xi = np.asarray(xi, dtype=float)
        out = np.zeros((xi.size, points.shape[0]), dtype=complex)
        if amplitudes is None:
            amplitudes = self.pip.soil_amplitudes(omega, xi, modes)
        for z in np.unique(points[:, 1]):
            sel = np.nonzero(points[:, 1] == z)[0]
            y = points[sel, 0]
            if z <= SURFACE_TOLERANCE:
                out[:, sel] = self.surface_kernel_at(
                    omega, xi, modes, y, refine, adaptive, ky_edges, amplitudes
                )
            else:
                out[:, sel] = self._depth_kernel(
                    omega, xi, amplitudes, y, float(z), refine, adaptive, ky_edges
                )
        return out

    def _depth_kernel(
        self,
        omega: float,
        xi: np.ndarray,
        amp_all: np.ndarray,
        y: np.ndarray,
        z: float,
        refine: float,
        adaptive: bool,
        ky_edges: np.ndarray | None,
    ) -> np.ndarray:
        """Vertical displacement kernel (nxi, ny) at lateral offsets ``y`` and one depth
        ``z`` > 0 [m] (:meth:`point_kernel_at`) from the soil's potential amplitudes
        ``amp_all`` (nxi, nn, 3)."""
        from solver.tunnel import halfspace_correction as hc

        if self.axis_depth is None:
            raise ValueError("depth kernels need the tunnel's axis_depth")
        below = self.axis_depth - self.host_depth
        r_o = self.lining.outer_radius
        media = [*self.layers, self.soil]
        in_host = z > self.host_depth + SURFACE_TOLERANCE
        out = np.zeros((xi.size, y.size), dtype=complex)
        if in_host:
            # the PiP full-space field at the point (cylindrical coordinates of the
            # tunnel: theta from the invert, straight down, towards +y)
            zz = z - self.axis_depth
            for j, yj in enumerate(y):
                r = float(np.hypot(yj, zz))
                if r < r_o * (1.0 - 1e-9):
                    raise ValueError(
                        f"point (y {yj:g} m, z {z:g} m) inside the tunnel's outer radius {r_o:g} m"
                    )
                theta = float(np.arctan2(yj, zz))
                at = self.pip.soil_modes_at(omega, xi, amp_all, max(r, r_o))
                out[:, j] = vertical_at(at, np.array([theta]))[:, 0]
            # the reflected field travels from the tunnel up to the top of its medium and
            # back down to the receiver, through no layer at least (its decay counts
            # that path in the host only)
            path_layers: list[ComplexMedium] = []
            distance = below + (z - self.host_depth)
        else:
            # waves reach a point in the layers through the layers below it only
            path_layers, top = [], 0.0
            for m in self.layers:
                h = float(m.thickness)
                if top + h > z:
                    path_layers.append(replace(m, thickness=top + h - max(top, z)))
                top += h
            distance = below + sum(float(m.thickness) for m in path_layers)
        k_cut = None
        keep = np.ones(xi.size, dtype=bool)
        if adaptive:
            gap = distance - sum(float(m.thickness) for m in path_layers) - r_o
            k_cut = hc.evanescent_cutoff(path_layers, self.soil, omega, gap)
            keep = xi <= k_cut
            if not keep.any():
                return out
        xk = xi[keep]
        amp = amp_all[keep]
        kr = hc.ky_rule(media, omega, below, float(np.abs(y).max()), refine, k_cut, distance)
        if ky_edges is not None:
            edges = np.unique(np.concatenate([kr.edges, np.asarray(ky_edges, dtype=float)]))
            kr = panel_quadrature(edges[edges <= kr.edges[-1]])
        inc = hc.incident_field(self.soil, omega, xk, amp, r_o, below, kr.xi)
        nodes = None
        if adaptive:
            nodes = hc.stack_nodes(media, omega, float(np.hypot(xk.max(), kr.xi.max())), kr)
        exact = ky_edges is not None
        spec = hc.depth_spectrum(
            self.layers, self.soil, omega, xk, kr.xi, inc, z, None if exact else nodes, exact
        )
        out[keep] += real_matmul(spec, kr.weight[:, None] * np.cos(np.outer(kr.xi, y)))
        return out
