"""A train passing through the tunnel: the receivers' pass-by time histories.

The superposition of moving axles is the one of the surface tracks
(:func:`solver.receivers.passby_series`, issue 9): the quasi-static part is each
axle's static load moving at the train's speed (exact Doppler,
:mod:`solver.moving_load`), the dynamic part each axle's contact force applied where
the axle is. This module gives that superposition what it needs of the tunnel, one
receiver at a time (:class:`TunnelReceiver`, a
:class:`solver.receivers.GroundTransferModel`):

- the stationary transfer ``T(x, f)`` from a vertical force on each rail to the
  receiver, ``x`` the receiver's distance along the tunnel ahead of the force: the
  tunnel track's wall or surface transfer (:class:`solver.tunnel.track.TunnelTrack`),
  at many uniformly spaced ``x`` by one FFT over a uniform wavenumber grid finer than
  the track rule's narrowest panel (trapezoid rule of ``(1/pi) int K cos(xi x) dxi``);
- the steady response to a unit force on each rail moving at speed v: the kernel
  ``R(xi, w = xi v)`` evaluated exactly at each wavenumber (the PiP model at
  ``w = xi v``, the track chain, the wall's ring modes or the ground surface), which
  :func:`solver.moving_load.moving_load_response` transforms (Sheng, Jones & Petyt 1999,
  eq. 4).

Distances: ``x`` along the tunnel [m]; displacements downwards [m/N]; SI throughout.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from solver.moving_load import moving_load_response
from solver.receivers import axles_of, passby_series
from solver.result import Series
from solver.scenario import Receiver, Scenario
from solver.tunnel.pip import vertical_at
from solver.tunnel.track import TunnelTrack, _spline
from solver.tunnel.wavenumber import real_matmul

#: wavenumber step of the FFT grid: this fraction of the track rule's narrowest panel
FFT_PANEL_FRACTION = 0.25
#: largest FFT length of the uniform transform
MAX_FFT = 2**21


class TunnelReceiver:
    """``receiver`` (on the tunnel wall, the ground surface or in the soil at depth) of ``track``.

    The ``points`` arguments of the :class:`solver.receivers.GroundTransferModel`
    methods give the number of outputs and their x offsets only: every output is this
    receiver (the pass-by is superposed one receiver at a time).
    """

    def __init__(self, track: TunnelTrack, receiver: Receiver) -> None:
        self.track = track
        self.receiver = receiver
        self.on_wall = receiver.tunnel_wall_angle is not None
        #: depth below the ground surface [m] of a soil receiver (0: on the surface)
        self.depth = 0.0 if self.on_wall else float(receiver.z or 0.0)

    @property
    def distance(self) -> float:
        """Distance [m] from the rail forces' line (the invert) to the receiver: the chord
        of the lining's inner surface on the wall, the invert's height above the receiver
        and the lateral offset in the soil (at least the lining's thickness)."""
        lin = self.track.tunnel.lining
        if self.on_wall:
            chord = (
                2.0 * lin.inner_radius * np.sin(0.5 * abs(float(self.receiver.tunnel_wall_angle)))
            )
            return max(chord, lin.thickness)
        depth = float(self.track.tunnel.axis_depth or 0.0) + lin.inner_radius - self.depth
        return max(float(np.hypot(depth, float(self.receiver.y or 0.0))), lin.thickness)

    def slowest_wave_speed(self) -> float:
        """The slowest shear wave speed of the soil around and above the tunnel [m/s]."""
        media = [*self.track.tunnel.layers, self.track.tunnel.soil]
        return float(min(np.real(m.shear_wave_speed) for m in media))

    # -- stationary transfer ----------------------------------------------------------
    def _coarse_kernel(self, f: float) -> tuple[np.ndarray, np.ndarray]:
        """(PiP rule nodes, the receiver's kernel per unit invert force) at ``f`` [Hz]."""
        tunnel = self.track.tunnel
        rule = tunnel.quadrature(f)
        if self.on_wall:
            theta = np.array([float(self.receiver.tunnel_wall_angle)])
            return rule.xi, tunnel.wall_kernel(f, theta)[:, 0]
        if self.depth:
            return rule.xi, tunnel.point_kernel(f, self._point())[:, 0]
        return rule.xi, tunnel.surface_kernel(f, np.array([float(self.receiver.y or 0.0)]))[:, 0]

    def _point(self) -> np.ndarray:
        """The soil receiver's ``(y, z)`` [m], (1, 2)."""
        return np.array([[float(self.receiver.y or 0.0), self.depth]])

    def _direct(self, f: float, x: np.ndarray) -> np.ndarray:
        """``T(x, f)`` on the track rule (any ``x`` [m]), shape of ``x``."""
        rule, t = self.track.invert_force_kernel(f)
        if self.on_wall:
            where, kind = np.array([float(self.receiver.tunnel_wall_angle)]), "wall"
        elif self.depth:
            where, kind = self._point(), "point"
        else:
            where, kind = np.array([float(self.receiver.y or 0.0)]), "surface"
        kern = self.track._kernel(f, kind, where, t)[:, 0]
        flat = np.abs(x).ravel()
        return real_matmul(kern * rule.weight, np.cos(np.outer(rule.xi, flat))).reshape(x.shape)

    def fft_grid(self, f: float, step: float, span: float) -> tuple[float, int]:
        """(wavenumber step [rad/m], FFT length) for outputs ``step`` [m] apart up to
        ``span`` [m]: the grid's X step is ``step``, its period at least four spans and
        its wavenumber step at most FFT_PANEL_FRACTION of the narrowest panel of the
        track rule (which resolves the sharpest pole of the track)."""
        rule = self.track.track_rule(f)
        dk_needed = FFT_PANEL_FRACTION * float(np.diff(rule.edges).min())
        n = max(2.0 * np.pi / (dk_needed * step), 4.0 * span / step, 64.0)
        n_fft = int(min(2 ** np.ceil(np.log2(n)), MAX_FFT))
        return 2.0 * np.pi / (n_fft * step), n_fft

    def _uniform(self, f: float, x: np.ndarray) -> np.ndarray:
        """``T(x, f)`` at uniformly spaced ``x`` (npts, nrel) [m] by one FFT."""
        step = float(x[0, 1] - x[0, 0])
        dk, n_fft = self.fft_grid(f, step, float(np.max(np.abs(x))))
        rule = self.track.track_rule(f)
        k = dk * np.arange(n_fft)
        inside = k <= rule.xi_max
        ku = k[inside]
        omega = 2.0 * np.pi * max(f, 1e-3)
        coarse = self.track.tunnel.quadrature(f)
        h_inv = _spline(coarse, self.track.tunnel.invert_kernel(f), ku)
        _, to_invert = self.track.chain(omega, ku, h_inv)
        xi_c, kern_c = self._coarse_kernel(f)
        seq = np.zeros(n_fft, dtype=complex)
        seq[inside] = to_invert * _spline(coarse, kern_c, ku)
        seq[0] *= 0.5
        spec = np.fft.fft(seq)  # sum_n seq_n exp(-i k_n X_m), X_m = m step
        m = np.rint(x / step).astype(int) % n_fft
        return dk / (2.0 * np.pi) * (spec[m] + spec[(-m) % n_fft])

    def receiver_transfer(
        self, frequency: np.ndarray, points: np.ndarray, x_rel: np.ndarray = (0.0,)
    ) -> np.ndarray:
        """Receiver displacement per unit force on each rail at x = 0 [m/N], stationary:
        the receiver at ``points[:, 0] + x_rel`` [m] along the tunnel; (nf, npts, nrel)."""
        f = np.atleast_1d(np.asarray(frequency, dtype=float))
        points = np.atleast_2d(np.asarray(points, dtype=float))
        x_rel = np.atleast_1d(np.asarray(x_rel, dtype=float))
        x = points[:, 0][:, None] + x_rel[None, :]
        uniform = x_rel.size > 64 and np.allclose(np.diff(x_rel), x_rel[1] - x_rel[0])
        out = np.empty((f.size, x.shape[0], x.shape[1]), dtype=complex)
        for i, fi in enumerate(f):
            out[i] = self._uniform(float(fi), x) if uniform else self._direct(float(fi), x)
        return out

    # -- moving load ------------------------------------------------------------------
    def moving_wavenumber_response(self, kx: float, omega: float) -> complex:
        """``R(kx, w)``: the receiver's displacement per unit force on each rail at one
        wavenumber ``kx`` [rad/m] and frequency ``omega`` [rad/s] > 0 [m/N per m]."""
        tunnel = self.track.tunnel
        xi = np.array([float(kx)])
        # the wall modes and the soil's potentials of them from one evaluation of the
        # soil's matrices (the compiled kernel the frequency blocks use, TunnelModel.block)
        modes, amp = tunnel.pip.invert_modes_and_amplitudes(float(omega), xi, tunnel.n_modes)
        h_inv = modes[:, :, 0].sum(axis=1)
        _, to_invert = self.track.chain(float(omega), xi, h_inv)
        if self.on_wall:
            kern = vertical_at(modes, np.array([float(self.receiver.tunnel_wall_angle)]))[0, 0]
        elif self.depth:
            kern = tunnel.point_kernel_at(
                float(omega),
                xi,
                modes,
                self._point(),
                ky_edges=_graded_edges(float(kx)),
                amplitudes=amp,
            )[0, 0]
        else:
            kern = tunnel.surface_kernel_at(
                float(omega),
                xi,
                modes,
                np.array([float(self.receiver.y or 0.0)]),
                ky_edges=_graded_edges(float(kx)),
                amplitudes=amp,
            )[0, 0]
        return complex(to_invert[0] * kern)

    def quasi_static_response(
        self, speed: float, points: np.ndarray, x_rel: np.ndarray, power: int = 0
    ) -> np.ndarray:
        """Steady response to a unit force on each rail moving at ``speed`` [m/s] at
        receiver-minus-load offsets ``x_rel`` [m]: displacement, velocity or
        acceleration for ``power`` 0, 1, 2; (npts, nrel) real (every row this receiver)."""
        npts = np.atleast_2d(np.asarray(points, dtype=float)).shape[0]
        row = moving_load_response(
            lambda kx, omega: np.array([self.moving_wavenumber_response(kx, omega)]),
            float(speed),
            np.asarray(x_rel, dtype=float),
            distance=np.array([self.distance]),
            power=power,
        )
        return np.repeat(row, npts, axis=0)


def _graded_edges(kx: float, count: int = 24) -> np.ndarray:
    """k_y edges graded geometrically away from 0 on the scale of ``kx`` [rad/m]: a
    moving load's surface kernel at ``(kx, w = kx v)``, v below the ground's wave
    speeds, varies like ``1 / sqrt(k_y^2 + kx^2)`` there."""
    near = max(kx, 1e-6)
    return np.concatenate([np.linspace(0.0, near, 5), near * 1.35 ** np.arange(1, count)])


def tunnel_passby_series(scenario: Scenario, track: TunnelTrack, fd) -> list[Series]:
    """``receiver.<name>.quasi_static.time`` and ``receiver.<name>.time`` of every
    receiver (:func:`solver.receivers.passby_series`, one receiver at a time)."""
    axles = axles_of(scenario, fd)
    out: list[Series] = []
    for rec in scenario.receivers:
        model = TunnelReceiver(track, rec)
        one = dataclasses.replace(scenario, receivers=[rec])
        points = np.array([[rec.x - scenario.analysis.track_position, model.distance]])
        out.extend(passby_series(one, model, fd, points, axles))
    return out
