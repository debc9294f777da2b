"""Result series of a tunnel track: the invert receptance and the receivers.

``tunnel.invert_receptance`` (CONTRACT §6.1): the lining's vertical invert displacement
per unit vertical point force there, without the track. Receivers on the tunnel wall
(``tunnel_wall_angle``, downward displacement), on the ground surface and in the soil at
depth ``z`` > 0 outside the lining (vertical, downwards;
:meth:`solver.tunnel.model.TunnelModel.point_kernel`):
``receiver.<name>.transfer`` per unit vertical rail force at the first wheel (both rails
loaded alike, as for ``track.receptance``), and ``receiver.<name>.third_octave`` for the
scenario's roughness with the wheels summed coherently
(:func:`solver.slab_ground.series.receiver_per_roughness`, the same rule as the slab);
with a ``train`` (or the time domain), ``receiver.<name>.time`` and
``receiver.<name>.quasi_static.time``, the pass-by (:mod:`solver.tunnel.passby`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from solver import bands
from solver.quantities import quantity
from solver.receivers import receiver_band_spectrum
from solver.result import Result, Series, frequency_axis
from solver.scenario import Scenario
from solver.tunnel.model import MIN_FREQUENCY, RING_TOLERANCE
from solver.tunnel.track import TunnelTrack


class _Receivers:
    """Receiver responses of a tunnel track for a rail force at ``x_load``."""

    def __init__(self, track: TunnelTrack, receivers) -> None:
        self.track = track
        self.receivers = receivers

    def surface_response(self, frequency, points, x_load=0.0) -> np.ndarray:
        out = np.empty((np.size(frequency), len(self.receivers)), dtype=complex)
        wall = [i for i, r in enumerate(self.receivers) if r.tunnel_wall_angle is not None]
        ground = [i for i, r in enumerate(self.receivers) if r.tunnel_wall_angle is None]
        if wall:
            th = np.array([self.receivers[i].tunnel_wall_angle for i in wall])
            dx = np.array([self.receivers[i].x - x_load for i in wall])
            out[:, wall] = self.track.wall_transfer(frequency, th, dx)
        surface = [i for i in ground if not self.receivers[i].z]
        deep = [i for i in ground if self.receivers[i].z]
        if surface:
            y = np.array([self.receivers[i].y for i in surface])
            dx = np.array([self.receivers[i].x - x_load for i in surface])
            out[:, surface] = self.track.surface_transfer(frequency, y, dx)
        if deep:
            y = np.array([self.receivers[i].y for i in deep])
            z = np.array([self.receivers[i].z for i in deep])
            dx = np.array([self.receivers[i].x - x_load for i in deep])
            out[:, deep] = self.track.point_transfer(frequency, y, z, dx)
        return out


def tunnel_summary(scenario: Scenario, track: TunnelTrack, result: Result) -> dict[str, Any]:
    """Ring modes, rules and the convergence found at the outputs asked for."""
    f = scenario.analysis.frequencies
    probe = f[np.unique(np.linspace(0, f.size - 1, min(f.size, 8)).astype(int))]
    walls = [r.tunnel_wall_angle for r in scenario.receivers if r.tunnel_wall_angle is not None]
    conv = track.tunnel.ring_modes_needed(probe, np.asarray(walls, dtype=float))
    out = {
        "track_foundation": "tunnel: slab_beam on the invert of a pipe-in-pipe tunnel "
        "(Flügge shell lining, full space with a cavity; free surface and layers by the "
        "plane-wave correction)",
        "tunnel.ring_modes_computed": conv["computed"],
        "tunnel.ring_modes_needed": conv["needed"],
        "tunnel.ring_mode_tolerance": RING_TOLERANCE,
        "tunnel.ring_mode_last5_change": conv["worst_change"],
        "tunnel.outer_radius_m": track.tunnel.lining.outer_radius,
        "tunnel.wavenumber_nodes_at_max_frequency": int(track.tunnel.quadrature(f[-1]).xi.size),
        "tunnel.track_wavenumber_nodes_at_max_frequency": int(track.track_rule(f[-1]).xi.size),
    }
    if not conv["converged"]:
        result.warn(
            f"tunnel ring modes: the last five of {conv['computed']} still change the invert "
            f"or wall receptance by {conv['worst_change']:.2%} (> {RING_TOLERANCE:.0%}); "
            "raise track.tunnel.ring_modes"
        )
    if f.min() < MIN_FREQUENCY:
        result.warn(
            f"tunnel: frequencies below {MIN_FREQUENCY} Hz use the PiP model at {MIN_FREQUENCY} Hz"
        )
    return out


def tunnel_series(scenario: Scenario, track: TunnelTrack, fd) -> list[Series]:
    """``tunnel.invert_receptance`` and the receivers' series (module docstring)."""
    f = np.asarray(fd.frequency, dtype=float)
    axis = frequency_axis(f)
    x0 = float(scenario.analysis.track_position)
    series = [
        Series(
            "tunnel.invert_receptance",
            "spectrum",
            "receptance",
            "m/N",
            (axis,),
            track.tunnel.invert_receptance(f),
            attrs={
                "meaning": "lining's vertical invert displacement per unit vertical point "
                "force at the invert, without the track (full-space PiP)",
                "ring_modes": track.tunnel.n_modes + 1,
            },
        )
    ]
    receivers = scenario.receivers
    if not receivers:
        return series
    resp = _Receivers(track, receivers)
    disp = resp.surface_response(f, None, x0)
    omega = 2.0 * np.pi * f
    idx = bands.bands_in_grid(f)
    p = getattr(fd, "force_per_roughness", None)
    n_wheels = int(np.shape(p)[1]) if p is not None and np.ndim(p) == 2 else 1
    per_roughness = None
    if fd.force_psd is not None:
        force_psd = np.asarray(fd.force_psd, dtype=float)
        if n_wheels > 1:
            offsets = np.asarray(fd.wheel_offsets, dtype=float)
            response = disp * p[:, :1]
            for k in range(1, n_wheels):
                response = (
                    response + resp.surface_response(f, None, x0 - offsets[k]) * p[:, k : k + 1]
                )
            p1 = np.abs(p[:, 0]) ** 2
            psd_r = np.divide(force_psd, p1, out=np.zeros_like(force_psd), where=p1 > 0)
            per_roughness = (response, psd_r)
        else:
            per_roughness = (disp, force_psd)
    for j, rec in enumerate(receivers):
        q = quantity(rec.quantity)
        power, unit = q.order, q.per_force().unit
        where = (
            {"tunnel_wall_angle_rad": float(rec.tunnel_wall_angle), "x_m": float(rec.x)}
            if rec.tunnel_wall_angle is not None
            else {"position_m": [float(rec.x), float(rec.y)] + ([float(rec.z)] if rec.z else [])}
        )
        series.append(
            Series(
                f"receiver.{rec.name}.transfer",
                "spectrum",
                rec.quantity,
                unit,
                (axis,),
                disp[:, j] * (1j * omega) ** power,
                attrs={
                    "per": "unit vertical rail force at the first wheel (both rails)",
                    "component": "vertical (z, downwards)",
                    **where,
                },
            )
        )
        if per_roughness is not None and idx.size:
            response, rpsd = per_roughness
            response_j = response[:, j] * (1j * omega) ** power
            attrs = {"wheels_summed": n_wheels}
            series.append(receiver_band_spectrum(rec.name, q, f, response_j, rpsd, idx, attrs))
    if scenario.train is not None or scenario.analysis.time_domain.enabled:
        from solver.tunnel.passby import tunnel_passby_series

        series.extend(tunnel_passby_series(scenario, track, fd))
    return series
