"""A viscous version of a rail track's hysteretic support damping, for tests.

A loss factor ``k (1 + i eta sgn w)`` has no causal time-domain counterpart: its
impulse response starts before the impulse (Crandall, The role of damping in vibration
theory, J. Sound Vib. 11, 1970). The time domain runs on a causal fit of the scenario's
own track (:mod:`solver.time_domain.causal_fit`); tests that compare a run with the
frequency domain exactly take a track whose support is viscous instead: each support
element's loss factor replaced by the viscous damping equal to it at a stated
frequency, ``c = eta k / w_ref`` (as for the vehicle), with ``w_ref`` the natural
frequency of the mass the element carries: the rail over a bay on the pad, rail and
sleeper on the ballast and subgrade, rail and slab on the slab support. The rail's, the
slab's and the ground's own loss factors (small) are kept. (This was
``solver.time_domain.causal``, on which the seat forces once ran; issue 11.)
"""

from __future__ import annotations

import dataclasses

import numpy as np

from solver.scenario import Mass, Spring, Track

_RAIL_TRACKS = ("rigid_base", "ballasted", "slab_beam", "slab_on_ground")


def _per_length(spring: Spring, spacing: float | None) -> float:
    return spring.per_length(spacing).stiffness if spring.per_seat else spring.stiffness


def _mass_per_length(mass: Mass | None, spacing: float | None) -> float:
    return 0.0 if mass is None else mass.per_length(spacing)


def _viscous(spring: Spring | None, carried: float, spacing: float | None):
    """``spring`` with ``eta k / w_ref`` viscous damping; ``carried`` [kg/m]; and f_ref."""
    if spring is None or spring.loss_factor == 0.0 or carried <= 0.0:
        return spring, None
    omega = np.sqrt(_per_length(spring, spacing) / carried)  # [rad/s]
    damping = spring.damping + spring.loss_factor * spring.stiffness / omega
    return dataclasses.replace(spring, damping=damping, loss_factor=0.0), omega / (2 * np.pi)


def viscous_track(track: Track) -> tuple[Track, dict[str, float]]:
    """``track`` with its support loss factors made viscous; and the frequencies [Hz].

    Returns the track unchanged (and ``{}``) when it has no hysteretic support element.
    For ``slab_on_ground`` only the rail pads are changed (the slab's and the ground's
    small loss factors are kept).
    """
    if track.model not in _RAIL_TRACKS:
        return track, {}
    a = track.sleeper_spacing
    rail = track.rail.mass_per_length
    sleeper = _mass_per_length(track.sleeper, a)
    slab = track.slab_beam.mass_per_length if track.slab_beam is not None else 0.0
    changes: dict[str, Spring | None] = {}
    frequencies: dict[str, float] = {}
    for name, carried in (
        ("pad", rail),
        ("ballast", rail + sleeper),
        ("subgrade", rail + sleeper),
        ("slab_support", rail + sleeper + slab),
    ):
        new, f_ref = _viscous(getattr(track, name), carried, a)
        if f_ref is not None:
            changes[name] = new
            frequencies[name] = float(f_ref)
    if not changes:
        return track, {}
    return dataclasses.replace(track, **changes), frequencies
