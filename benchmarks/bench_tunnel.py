"""Benchmark of the tunnel (pipe-in-pipe) model on the metro study's tunnel.

Prints, for ``metro_tunnel_resilient_wheel.json`` (2-200 Hz at 1 Hz, 30 ring modes):
1. CPU time of the tunnel part as the chain uses it: track receptance (point and one
   transfer), ``tunnel.invert_receptance``, the wall receiver (springline) and two
   ground-surface receivers (above, 20 m aside), split by stage (issue 10's target:
   under 20 s; CPU time, since the shared machine's load inflates wall time);
2. the PiP core (coupled shell/cavity matrices and solves) against a plain reference
   implementation (``scipy.special.kve`` per order, ``numpy.linalg.solve``) in the same
   run, with the largest difference;
3. the ground-surface kernels (free surface and layers) fast, against the plain
   reference (every PiP wavenumber node, uniformly fine k_y panels and stack nodes:
   ``TunnelModel.surface_kernel(adaptive=False)``), with the largest difference;
4. how the cost of the whole tunnel part grows with the number of ring modes and of
   frequencies;
5. the ring-mode convergence check the chain runs (:mod:`solver.tunnel.convergence`:
   one refinement step at 8 of the grid's frequencies, every output) and the critical
   speed (:mod:`solver.tunnel.critical_speed`), CPU time and what they found.

With ``--modes-needed``, instead: every output the chain checks (invert and track
receptances, the three receivers) at ring modes n = 4 .. 40 against n = 60 at the 8
check frequencies, on the default wavenumber rule: how many ring modes the metro
scenario needs.

Run: ``.venv/bin/python benchmarks/bench_tunnel.py [--quick | --modes-needed]``.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from functools import partial
from pathlib import Path

import numpy as np
from scipy.special import kve

from app.schema import validate
from solver.tunnel import cavity
from solver.tunnel.build import build_tunnel_track
from solver.tunnel.pip import PipeInPipe, epsilon

SCENARIO = Path("/work/shared/scenarios-next/metro_tunnel_resilient_wheel.json")


def _reference_modes(pip: PipeInPipe, omega: float, xi: np.ndarray, n_modes: int) -> np.ndarray:
    """Plain PiP: K_{n-1}, K_n, K_{n+1} by kve per order, LAPACK solves."""
    n = np.arange(n_modes + 1)

    def ratios(nn, z):
        k0, km, kp = kve(nn, z), kve(np.abs(nn - 1), z), kve(nn + 1, z)
        dk = -0.5 * (km + kp) / k0
        return np.ones_like(k0), dk, (1 + nn**2 / z**2) - dk / z

    saved = cavity.bessel_ratios
    cavity.bessel_ratios = lambda nn, z, z0=None: ratios(
        np.broadcast_to(nn, np.broadcast_shapes(np.shape(nn), np.shape(z))), z
    )
    try:
        r_o = pip.lining.outer_radius
        xi2, n2 = xi[:, None], n[None, :]
        u, t = cavity.displacement_traction_matrices(pip.soil, omega, xi2, n2, r_o)
    finally:
        cavity.bessel_ratios = saved
    k_soil = -np.swapaxes(np.linalg.solve(np.swapaxes(u, -1, -2), np.swapaxes(t, -1, -2)), -1, -2)
    lin = pip.lining
    coeff = pip._shell_coefficients(n_modes + 1)
    powers = xi[None, :] ** np.arange(5)[:, None]
    k_shell = np.einsum(
        "jx,jnab->xnab", powers, coeff
    ) - lin.density * lin.thickness * omega**2 * np.eye(3)
    k = k_shell + (r_o / lin.mid_radius) * k_soil
    f = np.zeros(k.shape[:-1] + (1,), dtype=complex)
    f[..., 0, 0] = epsilon(n)[None, :] / (2 * np.pi * pip.load_radius)
    return np.linalg.solve(k, f)[..., 0]


def _stages(scenario, f: np.ndarray) -> dict[str, float]:
    """CPU seconds of each stage of the tunnel part on a fresh model (module docstring)."""
    track = build_tunnel_track(scenario)
    out = {}
    c = time.process_time()
    track.transfer_receptance(f, 0.0, [0.0, 2.5])
    out["PiP kernels + track receptance"] = time.process_time() - c
    c = time.process_time()
    track.tunnel.invert_receptance(f)
    out["invert receptance (cached PiP)"] = time.process_time() - c
    c = time.process_time()
    track.wall_transfer(f, np.radians([90.0]), 0.0)
    out["wall receiver (springline)"] = time.process_time() - c
    c = time.process_time()
    track.surface_transfer(f, np.array([0.0, 20.0]), 0.0)
    out["two surface receivers"] = time.process_time() - c
    return out


def _with_modes(scenario, n: int):
    return dataclasses.replace(
        scenario,
        track=dataclasses.replace(
            scenario.track, tunnel=dataclasses.replace(scenario.track.tunnel, ring_modes=n)
        ),
    )


def main(quick: bool) -> None:
    doc = json.loads(SCENARIO.read_text())
    if quick:
        doc["analysis"]["frequency"]["step"] = "10 Hz"
    scenario = validate(doc).to_solver()
    f = scenario.analysis.frequencies
    f = f[f >= 2.0]
    build_tunnel_track(scenario).surface_transfer(np.array([40.0]), np.array([0.0]), 0.0)  # JIT
    w0, c0 = time.perf_counter(), time.process_time()
    stages = _stages(scenario, f)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    n_ring = scenario.track.tunnel.ring_modes
    print(
        f"metro tunnel, {f.size} frequencies {f[0]:g}-{f[-1]:g} Hz, "
        f"{n_ring + 1} ring modes (n = 0..{n_ring})"
    )
    for name, t in stages.items():
        print(f"  {name:34s} {t:7.2f} s CPU")
    print(f"  total                              {cpu:7.2f} s CPU, {wall:.2f} s wall")
    track = build_tunnel_track(scenario)
    conv = track.tunnel.ring_modes_needed(f[:: max(1, f.size // 8)], np.radians([90.0]))
    print(
        f"  ring modes needed for 1 %: {conv['needed']} of {conv['computed']} "
        f"(last five change {conv['worst_change']:.2%})"
    )

    pip = track.tunnel.pip
    probe = np.array([5.0, 50.0, 150.0])
    fast_t = ref_t = 0.0
    diff = 0.0
    for fr in probe:
        rule = track.tunnel.quadrature(fr)
        w = 2 * np.pi * fr
        a = time.process_time()
        fast = pip.invert_modes_and_amplitudes(w, rule.xi, 30)[0]
        b = time.process_time()
        ref = _reference_modes(pip, w, rule.xi, 30)
        c = time.process_time()
        fast_t, ref_t = fast_t + b - a, ref_t + c - b
        diff = max(diff, float(np.abs(fast - ref).max() / np.abs(ref).max()))
    print(
        f"PiP core at {probe.size} frequencies: fast (compiled modes and potentials) "
        f"{fast_t:.3f} s, plain reference {ref_t:.3f} s (x{ref_t / fast_t:.1f}), largest "
        f"difference {diff:.1e}"
    )
    _compiled_parts(track.tunnel)

    model = track.tunnel
    y = np.array([0.0, 20.0])
    probe = np.array([2.0, 5.0, 20.0, 63.0, 125.0, 200.0])
    fast_t = ref_t = 0.0
    worst = 0.0
    for fr in probe:
        rule = model.quadrature(fr)
        a = time.process_time()
        fast = rule.inverse(model.surface_kernel(fr, y).T)
        b = time.process_time()
        ref = rule.inverse(model.surface_kernel(fr, y, adaptive=False).T)
        c = time.process_time()
        fast_t, ref_t = fast_t + b - a, ref_t + c - b
        worst = max(worst, float(np.abs(fast / ref - 1).max()))
    print(
        f"surface kernels (y = 0, 20 m) at {probe.size} frequencies {probe[0]:g}-{probe[-1]:g} Hz: "
        f"fast {fast_t:.3f} s, plain reference (every PiP node, uniformly fine k_y and "
        f"stack rules) {ref_t:.3f} s (x{ref_t / fast_t:.1f}), largest relative difference "
        f"{worst:.1e} ({20 * np.log10(1 + worst):.4f} dB)"
    )

    grid = f[:: max(1, f.size // 20)]
    print(f"cost against ring modes ({grid.size} frequencies, whole tunnel part, CPU):")
    for n in (10, 20, 30, 40):
        t = sum(_stages(_with_modes(scenario, n), grid).values())
        print(f"  {n + 1:3d} modes: {t:6.2f} s ({t / grid.size * 1e3:6.1f} ms/frequency)")
    print("cost against frequencies (30 modes, whole tunnel part, CPU):")
    for count in (25, 50, 100, f.size):
        sub = np.linspace(f[0], f[-1], count)
        t = sum(_stages(scenario, sub).values())
        print(f"  {count:4d} frequencies: {t:6.2f} s ({t / count * 1e3:6.1f} ms/frequency)")

    _checks(scenario)


def _compiled_parts(model) -> None:
    """The surface kernel's compiled parts against their numpy references: the incident
    field (:func:`~solver.tunnel.halfspace_correction.incident_field_plain`) and the
    stack solution (``plain=True``), CPU and largest difference."""
    from solver.tunnel import halfspace_correction as hc

    below = model.axis_depth - model.host_depth
    t = {"inc": [0.0, 0.0], "stack": [0.0, 0.0]}
    diff = {"inc": 0.0, "stack": 0.0}
    for fr in (5.0, 50.0, 150.0):
        rule, _ = model.block(fr)
        w = 2 * np.pi * fr
        amp = model.soil_amplitudes(fr)
        ky = np.linspace(0.0, 3.0, 300)
        k = np.linspace(0.0, 20.0, 1500)
        r_o = model.lining.outer_radius
        inc_args = (model.soil, w, rule.xi, amp, r_o, below, ky)
        runs = {
            "inc": (
                partial(hc.incident_field, *inc_args),
                partial(hc.incident_field_plain, *inc_args),
            ),
            "stack": (
                partial(hc._stack_solution, model.layers, model.soil, w, k),
                partial(hc._stack_solution, model.layers, model.soil, w, k, plain=True),
            ),
        }
        for key, (fast, plain) in runs.items():
            a = time.process_time()
            x = fast()
            b = time.process_time()
            y = plain()
            c = time.process_time()
            t[key][0] += b - a
            t[key][1] += c - b
            diff[key] = max(diff[key], float(np.abs(x - y).max() / np.abs(y).max()))
    for key, name in (("inc", "incident field"), ("stack", "stack solution")):
        print(
            f"{name} at 3 frequencies: compiled {t[key][0]:.3f} s, numpy reference "
            f"{t[key][1]:.3f} s (x{t[key][1] / t[key][0]:.1f}), largest difference "
            f"{diff[key]:.1e}"
        )


def _checks(scenario) -> None:
    """Item 5 of the module docstring: convergence check and critical speed."""
    from solver.track_ground.dispersion import slowest_rayleigh_speed
    from solver.tunnel.critical_speed import tunnel_critical_speed

    c = time.process_time()
    track = build_tunnel_track(scenario, check=True)
    t_check = time.process_time() - c
    s = track.convergence
    print(
        f"convergence check ({s['tunnel.convergence_check_frequencies_Hz']} Hz): "
        f"{t_check:.2f} s CPU; {scenario.track.tunnel.ring_modes} -> "
        f"{s['tunnel.convergence_ring_modes']} ring modes, wavenumber rule refine "
        f"{s['tunnel.convergence_quadrature_refine']:g}; worst change "
        f"{s.get('tunnel.convergence_dB', float('nan')):.3f} dB (estimated error "
        f"{s.get('tunnel.convergence_error_estimate_dB', float('nan')):.3f} dB)"
    )
    for key in ("ring_modes", "quadrature"):
        print(
            f"  {key}: {s.get(f'tunnel.convergence_{key}_dB', float('nan')):.3f} dB against "
            f"{s.get(f'tunnel.convergence_{key}_compared')}; per output [dB]: "
            f"{s.get(f'tunnel.convergence_{key}_per_output_dB')}"
        )
    for w in track.warnings:
        print(f"  warning: {w}")
    f = scenario.analysis.frequencies
    f = f[f >= 2.0]
    c = time.process_time()
    track.transfer_receptance(f, 0.0, [0.0, 2.5])
    track.wall_transfer(f, np.radians([90.0]), 0.0)
    track.surface_transfer(f, np.array([0.0, 20.0]), 0.0)
    print(
        f"  the tunnel part (item 1's stages) on the settled model, {f.size} frequencies: "
        f"{time.process_time() - c:.2f} s CPU (+ {t_check:.2f} s for the check)"
    )
    m = track.tunnel
    c = time.process_time()
    crit = tunnel_critical_speed(
        scenario.track, m.lining, m.soil, m.n_modes, slowest_rayleigh_speed(scenario.ground)
    )
    t_crit = time.process_time() - c
    print(f"critical speed: {t_crit:.2f} s CPU")
    for k, v in crit.items():
        print(f"  {k}: {v}")
    print(
        f"  speed {scenario.speed:.4g} m/s = {scenario.speed / crit['critical_speed_m_s']:.3f} c_cr"
    )


def modes_needed() -> None:
    """The ``--modes-needed`` table (module docstring)."""
    from solver.tunnel import convergence as conv
    from solver.tunnel.build import tunnel_track_maker

    scenario = validate(json.loads(SCENARIO.read_text())).to_solver()
    f = conv.check_frequencies(scenario.analysis.frequencies)
    x0 = float(scenario.analysis.track_position)
    make = tunnel_track_maker(scenario)
    ref = conv.outputs(make(60, 1.0), f, scenario.receivers, x0)
    print(f"each output against n <= 60 at {', '.join(f'{x:g}' for x in f)} Hz [dB]:")
    for n in (4, 6, 8, 10, 12, 16, 20, 24, 30, 40):
        ch = conv.change_dB(conv.outputs(make(n, 1.0), f, scenario.receivers, x0), ref)
        per = ", ".join(f"{k} {v:.3f}" for k, v in ch.items())
        print(f"  n <= {n:2d}: worst {max(ch.values()):6.3f}  ({per})")


if __name__ == "__main__":
    if "--modes-needed" in sys.argv:
        modes_needed()
    else:
        main("--quick" in sys.argv)
