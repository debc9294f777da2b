"""The model chain: a whole scenario from receptances to contact force and vibration.

``run(scenario)`` composes the physics modules in the order of DESIGN §2: track model,
vehicle model, frequency-domain interaction, ground receivers, time domain, metrics.
Each step is a plain function of its own module; this one only orders them and
collects their series and summary values. Pure: no I/O.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from solver import __version__
from solver.errors import SolverError, UnsupportedModel
from solver.result import Result
from solver.scenario import Scenario

#: progress callback: (fraction done in [0, 1], message)
Progress = Callable[[float, str], None]


def _no_progress(fraction: float, message: str) -> None:
    return None


def build_track(scenario: Scenario):
    """The track model for the scenario (a :class:`solver.interfaces.TrackModel`)."""
    if scenario.track.foundation == "ground":
        from solver.track_ground import build_coupled_track

        return build_coupled_track(scenario)
    if scenario.track.model == "slab_on_ground":
        from solver.slab_ground import build_slab_on_ground

        return build_slab_on_ground(scenario)
    if scenario.track.foundation == "tunnel":  # issue 10
        from solver.tunnel.build import build_tunnel_track

        return build_tunnel_track(scenario, check=True)
    if scenario.track.foundation == "ground":
        raise UnsupportedModel("track.foundation 'ground' is not in this version")
    from solver.track import build_track as build_beam_track

    return build_beam_track(scenario.track)


#: failures a step may end in without losing the other steps' results: the solver's
#: own errors and numerical breakdowns (a bug of another kind still fails the run)
STEP_FAILURES: tuple[type[BaseException], ...] = (
    SolverError,
    ArithmeticError,
    np.linalg.LinAlgError,
    ValueError,
)


def run(scenario: Scenario, progress: Progress | None = None) -> Result:
    """Compute every series the scenario asks for (CONTRACT §3).

    The track model, the vehicle and the frequency-domain interaction are the core: a
    failure there fails the run. Each later step (receivers, the time domain, metrics)
    that fails with one of :data:`STEP_FAILURES` is left out: its failure is a warning,
    ``summary.failed_steps`` names it (comma-separated) and ``summary.complete`` is
    false; everything the other steps computed stays in the result.
    """
    progress = progress or _no_progress
    result = Result()
    result.summary["solver_version"] = __version__
    from solver.track_ground import foundation_notes

    foundation_notes(scenario, result)
    from solver.damping import damping_summary

    damping_keys, damping_warnings = damping_summary(scenario)
    result.summary.update(damping_keys)
    for w in damping_warnings:
        result.warn(w)
    _check_receivers(scenario)
    track, vehicle, fd = _core(scenario, result, progress)
    for name, fraction, message, step in _steps(scenario):
        progress(fraction, message)
        _attempt(
            result, name, lambda step=step: step(scenario, track, vehicle, fd, result, progress)
        )
    for w in getattr(track, "warnings", ()):  # limits met by the track model
        result.warn(w)
    _slab_speed_check(scenario, result)
    progress(0.96, "metrics")
    _attempt(result, "metrics", lambda: _metrics(scenario, result))
    result.summary["complete"] = "failed_steps" not in result.summary
    progress(1.0, "done")
    return result


def _check_receivers(scenario: Scenario) -> None:
    foundation = scenario.track.foundation
    if (
        scenario.receivers
        and scenario.track.model != "slab_on_ground"
        and foundation not in ("ground", "tunnel")
    ):
        raise UnsupportedModel(
            "ground receivers need a track on the ground: track.model 'slab_on_ground', or "
            "'ballasted'/'slab_beam' with track.foundation 'ground'"
        )


def _core(scenario: Scenario, result: Result, progress: Progress) -> tuple[Any, Any, Any]:
    """Track model, vehicle model and frequency-domain interaction, added to ``result``."""
    progress(0.02, "track model")
    track = build_track(scenario)
    from solver.track import track_series

    for s in track_series(scenario, track):
        result.add(s)

    progress(0.15, "vehicle model")
    from solver.vehicle import build_vehicle

    vehicle = build_vehicle(scenario.vehicle)

    progress(0.25, "frequency-domain interaction")
    from solver.interaction import frequency_domain

    fd = frequency_domain(scenario, track, vehicle)
    for s in fd.series:
        result.add(s)
    result.summary.update(fd.summary)
    for w in fd.warnings:
        result.warn(w)
    return track, vehicle, fd


def _attempt(result: Result, name: str, step: Callable[[], None]) -> None:
    """Run ``step``; on a :data:`STEP_FAILURES` failure record it instead of raising."""
    try:
        step()
    except STEP_FAILURES as exc:
        failed = result.summary.get("failed_steps")
        result.summary["failed_steps"] = name if not failed else f"{failed},{name}"
        result.warn(
            f"step {name!r} failed and is left out ({type(exc).__name__}: {exc}); the "
            "results of the other steps stand"
        )


Step = Callable[[Scenario, Any, Any, Any, Result, Progress], None]


def _steps(scenario: Scenario) -> list[tuple[str, float, str, Step]]:
    """The steps after the core the scenario asks for: (name, progress, message, step)."""
    steps: list[tuple[str, float, str, Step]] = []
    if scenario.track.model == "slab_on_ground":
        steps.append(("slab_receivers", 0.45, "slab and ground receivers", _slab_receivers))
    if scenario.track.foundation == "ground":
        steps.append(
            (
                "ground_receivers",
                0.45,
                "track/ground coupling: receivers and critical speed",
                _ground_receivers,
            )
        )
    if scenario.track.foundation == "tunnel":
        steps.append(
            ("tunnel_checks", 0.4, "tunnel: convergence and critical speed", _tunnel_checks)
        )
        steps.append(("tunnel_receivers", 0.45, "tunnel and receivers", _tunnel_receivers))
    if scenario.analysis.time_domain.enabled:
        steps.append(("time_domain", 0.55, "time-domain interaction", _time_domain))
    return steps


def _slab_receivers(
    scenario: Scenario, track: Any, vehicle: Any, fd: Any, result: Result, progress: Progress
) -> None:
    from solver.slab_ground import slab_series, slab_summary

    for s in slab_series(scenario, track, fd):
        result.add(s)
    result.summary.update(slab_summary(track))


def _ground_receivers(
    scenario: Scenario, track: Any, vehicle: Any, fd: Any, result: Result, progress: Progress
) -> None:
    from solver.track_ground import coupled_results

    coupled_results(scenario, track, fd, result)


def _tunnel_checks(
    scenario: Scenario, track: Any, vehicle: Any, fd: Any, result: Result, progress: Progress
) -> None:
    from solver.tunnel.critical_speed import critical_speed_results

    result.summary.update(track.convergence)
    critical_speed_results(scenario, track, result)


def _tunnel_receivers(
    scenario: Scenario, track: Any, vehicle: Any, fd: Any, result: Result, progress: Progress
) -> None:
    from solver.tunnel.series import tunnel_series, tunnel_summary

    for s in tunnel_series(scenario, track, fd):
        result.add(s)
    result.summary.update(tunnel_summary(scenario, track, result))


def _time_domain(
    scenario: Scenario, track: Any, vehicle: Any, fd: Any, result: Result, progress: Progress
) -> None:
    from solver.time_domain import simulate

    td = simulate(  # on the model build_track gave: coupled, slab on ground, rigid base
        scenario,
        track,
        vehicle,
        progress=lambda x, msg: progress(0.55 + 0.4 * x, msg),
    )
    from solver.track.seat_forces import time_domain_seat_forces

    progress(0.95, "pad and sleeper forces")
    time_domain_seat_forces(scenario, vehicle, td, track)  # issue 12
    for s in td.series:
        result.add(s)
    result.summary.update(td.summary)
    for w in td.warnings:
        result.warn(w)


def _slab_speed_check(scenario: Scenario, result: Result) -> None:
    """A slab on the ground keeps the stationary receptance and has no critical speed of
    its own here: above 0.3 of the ground's slowest Rayleigh wave speed (an upper bound
    of the critical speed of a track on that ground) that is a warning, with the
    expected error (:func:`solver.interaction.moving_load_warning`)."""
    if scenario.track.model != "slab_on_ground" or scenario.ground is None:
        return
    from solver.ground.halfspace import rayleigh_speed_ratio
    from solver.interaction import moving_load_warning

    def rayleigh(m: Any) -> float:
        r2 = (m.compression_wave_speed / m.shear_wave_speed) ** 2
        nu = (r2 - 2.0) / (2.0 * (r2 - 1.0))
        return float(m.shear_wave_speed * rayleigh_speed_ratio(nu))

    c_r = min(rayleigh(m) for m in (*scenario.ground.layers, scenario.ground.halfspace))
    result.summary["ground.rayleigh_speed_m_s"] = c_r
    warning = moving_load_warning(
        scenario.speed,
        c_r,
        "the ground's Rayleigh wave speed (an upper bound of the track's critical speed)",
    )
    if warning:
        result.warn(warning)


def _metrics(scenario: Scenario, result: Result) -> None:
    from solver.metrics import result_metrics

    metric_series, metric_summary = result_metrics(scenario, result)
    for s in metric_series:
        result.add(s)
    result.summary.update(metric_summary)
    if scenario.receivers and scenario.track.foundation in ("ground", "tunnel"):
        from solver.receivers import passby_summary

        result.summary.update(passby_summary(scenario, result.summary))
