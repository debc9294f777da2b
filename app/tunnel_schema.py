"""Schema of the tunnel foundation (CONTRACT §6.1 ``track.tunnel``, wall receivers; soil
receivers at depth are checked against the lining in :mod:`app.schema`).

:mod:`app.track_schema` takes :class:`Tunnel` (a slab_beam track's ``tunnel``) and
:mod:`app.schema` calls :func:`check_tunnel` from its cross-checks. Every error names its field.
"""

from __future__ import annotations

from typing import Any

from pydantic import ValidationInfo, field_validator

import solver.scenario as sv
from app.schema_base import Strict
from app.units import DENSITY, LENGTH, MODULUS, Dimension, Number, Q

ANGLE = Dimension("angle", "rad")

#: receiver angle on the lining, from the invert (0) through the springline (pi/2)
WallAngle = Q(ANGLE, "angle on the tunnel wall from the invert", ge=-6.3, le=6.3)


class Tunnel(Strict):
    """A circular tunnel lining (CONTRACT §6.1 ``track.tunnel``)."""

    inner_radius: Q(LENGTH, "inner radius of the lining", gt=0.2, le=50.0)
    lining_thickness: Q(LENGTH, "lining thickness", gt=0.0, le=10.0)
    axis_depth: Q(LENGTH, "depth of the tunnel axis below the ground surface", gt=0.0, le=1000.0)
    youngs_modulus: Q(MODULUS, "lining Young's modulus", gt=1e6, le=1e12)
    poisson_ratio: Number("lining Poisson's ratio", ge=0.0, lt=0.5)
    density: Q(DENSITY, "lining density", gt=10.0, le=2e4)
    loss_factor: Number("lining loss factor", ge=0.0, lt=10.0) = 0.0
    ring_modes: int = 30

    @field_validator("lining_thickness")
    @classmethod
    def _thinner_than_radius(cls, v: float, info: ValidationInfo) -> float:
        r = info.data.get("inner_radius")
        if r is not None and v >= r:
            raise ValueError(
                f"lining_thickness {v} m must be smaller than inner_radius {r} m (a thin "
                "shell lining; the Flügge model needs thickness well below the radius)"
            )
        return v

    @field_validator("axis_depth")
    @classmethod
    def _below_surface(cls, v: float, info: ValidationInfo) -> float:
        r, h = info.data.get("inner_radius"), info.data.get("lining_thickness")
        if r is not None and h is not None and v <= r + h:
            raise ValueError(
                f"axis_depth {v} m is shallower than the tunnel's outer radius {r + h} m: "
                "the tunnel would cut the ground surface"
            )
        return v

    @field_validator("ring_modes")
    @classmethod
    def _modes(cls, v: int) -> int:
        if not 4 <= v <= 120:
            raise ValueError(f"ring_modes {v} must be between 4 and 120")
        return v

    def to_solver(self) -> sv.Tunnel:
        return sv.Tunnel(
            inner_radius=self.inner_radius,
            lining_thickness=self.lining_thickness,
            axis_depth=self.axis_depth,
            youngs_modulus=self.youngs_modulus,
            poisson_ratio=self.poisson_ratio,
            density=self.density,
            loss_factor=self.loss_factor,
            ring_modes=self.ring_modes,
        )


def check_tunnel(scenario: Any) -> None:
    """Cross-checks of a scenario with a tunnel or wall receivers (raise ``ValueError``)."""
    track = scenario.track
    walls = [r.name for r in scenario.receivers if r.tunnel_wall_angle is not None]
    if track.foundation != "tunnel":
        if walls:
            raise ValueError(
                f"receivers {', '.join(walls)} on the tunnel wall need track.foundation 'tunnel'"
            )
        return
    if scenario.ground is None:
        raise ValueError("track.foundation 'tunnel' needs a ground (the soil round the tunnel)")
    tunnel = track.tunnel
    crown = tunnel.axis_depth - tunnel.inner_radius - tunnel.lining_thickness
    layers = scenario.ground.layers
    base = sum(layer.thickness for layer in layers)
    if layers and crown < base:
        raise ValueError(
            f"track.tunnel.axis_depth: the tunnel crown at {crown:g} m lies above the base of "
            f"the ground layers at {base:g} m; this version needs the tunnel in the "
            "half-space below them"
        )
    for r in scenario.receivers:
        if r.tunnel_wall_angle is None and r.y is None:
            raise ValueError(
                f"receiver {r.name} needs y (in the soil: on the ground surface or at depth z) "
                "or tunnel_wall_angle"
            )
