"""The public scenario schema (CONTRACT §2) as pydantic v2 models: the one scenario model.

Every quantity is parsed and dimension-checked by :mod:`app.units` and stored in SI.
Unknown keys are errors. ``track`` and ``vehicle`` are tagged unions on their ``model``
(:data:`app.track_schema.Track`, :data:`app.vehicle_schema.Vehicle`): each model is a
class that lists the fields it needs (required), the ones it may take (optional, with
the contract's default) and, by leaving them out, the ones it refuses; what is left as a
validator is a rule between values (a rail given by EI or by its section, a slab's width
and the rail's position on it).

Two outputs, one per consumer:

- ``to_si()``: the plain dict of SI numbers, stored with a job and echoed in the result
  document (CONTRACT §3 ``scenario``); it validates again to itself;
- ``to_solver()``: the solver's frozen dataclasses (:mod:`solver.scenario`), built by each
  model's own ``to_solver`` from its typed fields; what the solver derives from a document
  (EI = E I, a slab beam's E b h^3 / 12, wave speeds from E and nu) is written there, once.

The worker keeps only the SI dict: :func:`solver_scenario` validates it again and converts
it. Adding a field therefore means: the field on its model class (here, or in
:mod:`app.track_schema`, :mod:`app.vehicle_schema`), its use in that class's
``to_solver`` (a track's or a vehicle's ``_solver_parts``) and, if the solver needs it,
the dataclass field in :mod:`solver.scenario`. Error paths are dotted field paths without
pydantic's union tags (:func:`error_path`, :func:`error_message`).
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Annotated, Any, Literal, get_args

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator, model_validator

import solver.scenario as sv
from app.assessment_schema import Assessment, Criterion
from app.profile_schema import MeasuredProfileRoughness, NormSettings, check_norm_contact
from app.scenario_json import ScenarioError as ScenarioError  # re-exported: defined apart
from app.scenario_json import parse_json as parse_json  # for the commands without a schema
from app.schema_base import LossFactor, Position, Strict, given
from app.track_schema import SUBSTRUCTURE_KINDS, Track, _substructure_kind
from app.train_schema import Train
from app.tunnel_schema import WallAngle, check_tunnel
from app.units import (
    DENSITY,
    FREQUENCY,
    HERTZ_CONSTANT,
    LENGTH,
    MODULUS,
    SPEED,
    TIME,
    Number,
    Q,
)
from app.vehicle_schema import Vehicle
from solver.damping import (
    DEFAULT_BAND,
    DEFAULT_REFERENCE_FREQUENCY,
    HYSTERETIC,
    DampingModel,
    with_damping,
)
from solver.train import from_dict as train_from_dict

#: the largest number of time steps one scenario may ask for
MAX_SAMPLES = 1_000_000
#: the largest narrow-band grid: measured, 10^6 frequencies of a half car took 146 s,
#: 9.9 GB of memory and a 2.2 GB result document; 2 x 10^5 is 0.01 Hz steps to 2 kHz
MAX_FREQUENCIES = 200_000

# ---------------------------------------------------------------------------------------
# Ground


class Medium(Strict):
    """A ground medium by wave speeds, or by Young's modulus and Poisson's ratio."""

    thickness: Q(LENGTH, "layer thickness", gt=0.0, le=1000.0) | None = None
    shear_wave_speed: Q(SPEED, "shear wave speed", gt=0.0, le=1e4) | None = None
    compression_wave_speed: Q(SPEED, "compression wave speed", gt=0.0, le=2e4) | None = None
    density: Q(DENSITY, "density", gt=0.0, le=1e5)
    shear_loss_factor: LossFactor | None = None
    compression_loss_factor: LossFactor | None = None
    youngs_modulus: Q(MODULUS, "Young's modulus", gt=0.0, le=1e13) | None = None
    poisson_ratio: Number("Poisson's ratio", ge=0.0, lt=0.5) | None = None
    loss_factor: LossFactor | None = None

    @model_validator(mode="after")
    def _one_kind(self) -> Medium:
        speeds = self.shear_wave_speed is not None or self.compression_wave_speed is not None
        moduli = self.youngs_modulus is not None or self.poisson_ratio is not None
        if speeds == moduli:
            raise ValueError(
                "give either shear_wave_speed and compression_wave_speed, or youngs_modulus "
                "and poisson_ratio"
            )
        if speeds:
            if self.shear_wave_speed is None or self.compression_wave_speed is None:
                raise ValueError("give both shear_wave_speed and compression_wave_speed")
            if self.compression_wave_speed <= self.shear_wave_speed * math.sqrt(4.0 / 3.0):
                raise ValueError(
                    "compression_wave_speed must exceed sqrt(4/3) x shear_wave_speed "
                    "(positive bulk modulus)"
                )
            if self.loss_factor is not None:
                raise ValueError("with wave speeds give shear_ and compression_loss_factor")
        else:
            if self.youngs_modulus is None or self.poisson_ratio is None:
                raise ValueError("give both youngs_modulus and poisson_ratio")
            if self.shear_loss_factor is not None or self.compression_loss_factor is not None:
                raise ValueError("with youngs_modulus give loss_factor")
        return self

    def to_solver(self) -> sv.Medium:
        """By wave speeds; from E and nu: mu = E / (2 (1 + nu)), lambda + 2 mu =
        E (1 - nu) / ((1 + nu)(1 - 2 nu)), c = sqrt(modulus / rho). Absent loss factors
        are zero."""
        if self.shear_wave_speed is not None:
            return sv.Medium(
                self.shear_wave_speed,
                given(self.compression_wave_speed),
                self.density,
                self.shear_loss_factor or 0.0,
                self.compression_loss_factor or 0.0,
                self.thickness,
            )
        e, nu, rho = given(self.youngs_modulus), given(self.poisson_ratio), self.density
        mu = e / (2.0 * (1.0 + nu))
        lam_2mu = e * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu))
        eta = self.loss_factor or 0.0
        return sv.Medium(
            math.sqrt(mu / rho), math.sqrt(lam_2mu / rho), rho, eta, eta, self.thickness
        )


class Layer(Medium):
    @model_validator(mode="after")
    def _thick(self) -> Layer:
        if self.thickness is None:
            raise ValueError("a layer needs thickness")
        return self


class Halfspace(Medium):
    @model_validator(mode="after")
    def _no_thickness(self) -> Halfspace:
        if self.thickness is not None:
            raise ValueError("the half-space has no thickness")
        return self


class Ground(Strict):
    layers: list[Layer] = Field(default_factory=list, max_length=50)
    halfspace: Halfspace

    def to_solver(self) -> sv.Ground:
        return sv.Ground(
            halfspace=self.halfspace.to_solver(),
            layers=tuple(layer.to_solver() for layer in self.layers),
        )


# ---------------------------------------------------------------------------------------
# Excitation


class ThirdOctaveRoughness(Strict):
    type: Literal["third_octave_spectrum"]
    wavelength: list[Q(LENGTH, "band centre wavelength", gt=1e-4, le=1000.0)] = Field(
        min_length=1, max_length=200
    )
    level_dB_re_1um: list[Number("roughness level in dB re 1 um", ge=-100.0, le=120.0)] = Field(
        min_length=1, max_length=200
    )

    @model_validator(mode="after")
    def _same_length(self) -> ThirdOctaveRoughness:
        if len(self.wavelength) != len(self.level_dB_re_1um):
            raise ValueError(
                f"wavelength has {len(self.wavelength)} entries but level_dB_re_1um has "
                f"{len(self.level_dB_re_1um)}"
            )
        if len(set(self.wavelength)) != len(self.wavelength):
            raise ValueError("wavelengths must be distinct")
        return self

    def to_solver(self) -> sv.RoughnessComponent:
        return sv.RoughnessComponent(
            type=self.type,
            wavelength=tuple(self.wavelength),
            level_dB_re_1um=tuple(self.level_dB_re_1um),
        )


class FraRoughness(Strict):
    type: Literal["fra_class"]
    class_: int = Field(alias="class", ge=1, le=6, description="FRA track class 1..6")

    model_config = ConfigDict(extra="forbid", populate_by_name=True)

    def to_solver(self) -> sv.RoughnessComponent:
        return sv.RoughnessComponent(type=self.type, fra_class=self.class_)


class SinusoidRoughness(Strict):
    type: Literal["sinusoid"]
    wavelength: Q(LENGTH, "wavelength", gt=1e-4, le=1000.0)
    amplitude: Q(LENGTH, "amplitude", gt=0.0, le=0.05)

    def to_solver(self) -> sv.RoughnessComponent:
        return sv.RoughnessComponent(
            type=self.type, wavelength=self.wavelength, amplitude=self.amplitude
        )


RoughnessComponent = Annotated[
    ThirdOctaveRoughness | FraRoughness | SinusoidRoughness | MeasuredProfileRoughness,
    Field(discriminator="type"),
]


class WheelFlat(Strict):
    depth: Q(LENGTH, "flat depth", gt=0.0, le=0.02)
    shape: Literal["fresh", "rounded", "haversine"]
    length: Q(LENGTH, "flat length", gt=0.0, le=0.5) | None = None
    first_impact: Position | None = None

    def to_solver(self) -> sv.WheelFlat:
        return sv.WheelFlat(self.depth, self.shape, self.length, self.first_impact)


class Excitation(Strict):
    roughness: list[RoughnessComponent] = Field(default_factory=list, max_length=20)
    wheel_flat: WheelFlat | None = None
    random_seed: int | None = Field(default=None, ge=0, le=2**32 - 1)

    def to_solver(self) -> sv.Excitation:
        return sv.Excitation(
            roughness=tuple(c.to_solver() for c in self.roughness),
            wheel_flat=None if self.wheel_flat is None else self.wheel_flat.to_solver(),
            random_seed=self.random_seed,
        )


# ---------------------------------------------------------------------------------------
# Analysis, receivers


class FrequencyGrid(Strict):
    min: Q(FREQUENCY, "lowest frequency", ge=0.0, le=1e5)
    max: Q(FREQUENCY, "highest frequency", gt=0.0, le=1e5)
    step: Q(FREQUENCY, "frequency step", gt=0.0, le=1e5)

    @model_validator(mode="after")
    def _grid(self) -> FrequencyGrid:
        if self.max <= self.min:
            raise ValueError(f"max ({self.max} Hz) must exceed min ({self.min} Hz)")
        n = (self.max - self.min) / self.step + 1
        if n > MAX_FREQUENCIES:
            raise ValueError(f"the grid has {n:.3g} frequencies; at most {MAX_FREQUENCIES} allowed")
        return self


class TimeDomain(Strict):
    enabled: bool = False
    duration: Q(TIME, "simulated duration", gt=0.0, le=1e3) | None = None
    track_length: Q(LENGTH, "length of track travelled", gt=0.0, le=1e5) | None = None
    # 200 kHz is 4x the seed studies' 50 kHz; above it the kernels outgrow the machine
    sample_rate: Q(FREQUENCY, "sample rate (at most 200 kHz)", gt=0.0, le=2e5) | None = None
    contact: Literal["hertz", "linear", "norm"] = "hertz"
    contact_constant: Q(HERTZ_CONSTANT, "Hertz constant C_H", gt=0.0, le=1e15) | None = None
    norm: NormSettings | None = None  # Kalker's NORM grid (contact "norm")
    # the rail seat whose pad/sleeper forces are reported (the one nearest; issue 12)
    seat_force_position: Position | None = None

    def to_solver(self) -> sv.TimeDomain:
        return sv.TimeDomain(
            enabled=self.enabled,
            duration=self.duration,
            track_length=self.track_length,
            sample_rate=self.sample_rate,
            contact=self.contact,
            contact_constant=self.contact_constant,
            norm=None if self.norm is None else _si_dict(self.norm),
            seat_force_position=self.seat_force_position,
        )


ReferenceFrequency = Q(
    FREQUENCY, "frequency where the causal storage stiffness equals the given one", gt=0.0, le=1e5
)
BandEdge = Q(FREQUENCY, "edge of the band of constant causal loss factor", gt=0.0, le=1e6)
BandEdges = Annotated[list[BandEdge], Field(min_length=2, max_length=2)]


class Damping(Strict):
    """How every loss factor becomes a complex modulus (:mod:`solver.damping`):
    ``hysteretic`` ``k (1 + i eta)`` (the default), or ``causal``, a ladder of Zener
    mechanisms whose loss factor is ``eta`` over ``band`` and whose storage stiffness is
    ``k`` at ``reference_frequency``."""

    model: Literal["hysteretic", "causal"] = "hysteretic"
    reference_frequency: ReferenceFrequency = DEFAULT_REFERENCE_FREQUENCY
    # [low, high]: where the causal loss factor is the given one (default 1 Hz - 20 kHz)
    band: BandEdges | None = None

    @field_validator("band")
    @classmethod
    def _band(cls, band: list[float] | None) -> list[float] | None:
        if band is not None:
            lo, hi = band
            if not hi > lo:
                raise ValueError(f"the upper edge ({hi} Hz) must exceed the lower ({lo} Hz)")
            if hi / lo > 1e7:
                raise ValueError(f"at most 7 decades ({lo} to {hi} Hz)")
        return band

    def to_solver(self) -> DampingModel:
        band = DEFAULT_BAND if self.band is None else (self.band[0], self.band[1])
        return DampingModel(self.model, self.reference_frequency, band)


class Analysis(Strict):
    frequency: FrequencyGrid
    track_position: Position = 0.0
    time_domain: TimeDomain = Field(default_factory=TimeDomain)
    # the frequency domain's roughness averaged over the contact patch (solver.contact_filter)
    contact_filter: bool = False
    # how loss factors become moduli (solver.damping; issue 11): absent = hysteretic
    damping: Damping | None = None

    def to_solver(self) -> sv.Analysis:
        return sv.Analysis(
            frequency_min=self.frequency.min,
            frequency_max=self.frequency.max,
            frequency_step=self.frequency.step,
            track_position=self.track_position,
            time_domain=self.time_domain.to_solver(),
            contact_filter=self.contact_filter,
            damping=HYSTERETIC if self.damping is None else self.damping.to_solver(),
        )


class Receiver(Strict):
    """A receiver (CONTRACT §2 ``receivers[i]``): at ``x`` along the track and ``y``
    across it on the ground surface, or at depth ``z`` > 0 below it (in the soil:
    a slab_on_ground track, a ballasted or slab_beam track on foundation 'ground', or a
    tunnel, outside the lining's outer radius), or on the tunnel lining at
    ``tunnel_wall_angle`` (from the invert)."""

    name: str = Field(pattern=r"^[A-Za-z0-9_\-]{1,64}$")
    x: Position
    y: Position | None = None
    z: Q(LENGTH, "depth below the ground surface", ge=0.0, le=1.0e3) | None = None
    quantity: Literal["displacement", "velocity", "acceleration"]
    tunnel_wall_angle: WallAngle | None = None  # issue 10: on the tunnel lining

    @model_validator(mode="after")
    def _where(self) -> Receiver:
        if (self.y is None) == (self.tunnel_wall_angle is None):
            raise ValueError("a receiver needs exactly one of y (ground) or tunnel_wall_angle")
        return self

    def to_solver(self) -> sv.Receiver:
        """A receiver without ``z`` is on the ground surface (z = 0)."""
        return sv.Receiver(
            self.name,
            self.x,
            self.y,
            self.quantity,
            z=self.z or 0.0,
            tunnel_wall_angle=self.tunnel_wall_angle,
        )


class Scenario(Strict):
    """A scenario document, version 1 (CONTRACT §2)."""

    schema_version: Literal[1]
    name: str = Field(min_length=1, max_length=500)
    description: str | None = Field(default=None, max_length=20000)
    speed: Q(SPEED, "train speed; 0 only for a receptance-only scenario", ge=0.0, le=250.0)
    vehicle: Vehicle
    track: Track
    ground: Ground | None = None
    excitation: Excitation = Field(default_factory=Excitation)
    analysis: Analysis
    receivers: list[Receiver] = Field(default_factory=list, max_length=100)
    assessment: Assessment | None = None
    train: Train | None = None

    @field_validator("receivers")
    @classmethod
    def _receivers_need_a_ground(cls, receivers: list[Receiver], info: ValidationInfo):
        track, ground = info.data.get("track"), info.data.get("ground")
        deep = [f"receivers[{i}].z ({r.name})" for i, r in enumerate(receivers) if r.z]
        if deep and track is not None:
            # depth receivers: the strip kernels of the 2.5D track on the layered ground
            # (solver.track_ground) and the slab-on-ground's modal traction
            # (solver.slab_ground) put an interface at z; the tunnel's PiP soil field plus
            # the field its free surface and layers reflect (solver.tunnel.model
            # point_kernel) is known anywhere in the soil outside the lining
            on_ground = track.model == "slab_on_ground" or (
                track.model in ("ballasted", "slab_beam")
                and track.foundation in ("ground", "tunnel")
            )
            if not on_ground:
                raise ValueError(
                    f"{', '.join(deep)}: receivers at depth (z > 0) are computed for a "
                    "slab_on_ground track or a ballasted or slab_beam track with "
                    f"track.foundation 'ground' or 'tunnel' only; track.model {track.model!r} "
                    f"with foundation {track.foundation!r} gives ground-surface receivers (z = 0)"
                )
            tunnel = getattr(track, "tunnel", None)
            if track.foundation == "tunnel" and tunnel is not None:
                r_o = tunnel.inner_radius + tunnel.lining_thickness
                inside = [
                    f"receivers[{i}].z ({r.name}: {math.hypot(r.y, r.z - tunnel.axis_depth):.4g} m "
                    "from the axis)"
                    for i, r in enumerate(receivers)
                    if r.z
                    and r.y is not None
                    and math.hypot(r.y, r.z - tunnel.axis_depth) < r_o * (1.0 - 1e-9)
                ]
                if inside:
                    raise ValueError(
                        f"{', '.join(inside)}: a soil receiver must lie outside the tunnel's "
                        f"outer radius {r_o:g} m (axis at depth {tunnel.axis_depth:g} m); "
                        "receivers on the lining take tunnel_wall_angle"
                    )
        walls_deep = [
            f"receivers[{i}].z ({r.name})"
            for i, r in enumerate(receivers)
            if r.z and r.tunnel_wall_angle is not None
        ]
        if walls_deep:
            raise ValueError(f"{', '.join(walls_deep)}: a tunnel-wall receiver takes no z")
        walls = [r.name for r in receivers if r.tunnel_wall_angle is not None]
        if walls and track is not None and track.foundation != "tunnel":
            raise ValueError(
                f"receivers {', '.join(walls)} on the tunnel wall (tunnel_wall_angle) need "
                "track.foundation 'tunnel'"
            )
        if receivers and track is not None:
            if ground is None:
                raise ValueError("receivers on the ground need a ground")
            if track.model == "rigid_base" or (
                track.model in ("ballasted", "slab_beam") and track.foundation == "rigid"
            ):
                raise ValueError(
                    f"receivers need a track coupled to the ground: track.model {track.model!r} "
                    f"with foundation {track.foundation!r} stands on a rigid base (set "
                    "track.foundation to 'ground' with ground_contact_width)"
                )
        return receivers

    @model_validator(mode="after")
    def _cross_checks(self) -> Scenario:
        if self.track.foundation == "ground" and self.ground is None:
            raise ValueError("track.foundation 'ground' needs a ground")
        names = [r.name for r in self.receivers]
        if len(set(names)) != len(names):
            raise ValueError("receiver names must be unique")
        if self.track.model == "slab_on_ground" and self.ground is None:
            raise ValueError("a slab_on_ground track needs a ground")
        check_tunnel(self)  # issue 10
        self._causal_models()
        self._standing_still()
        td = self.analysis.time_domain
        if td.enabled:
            if (td.duration is None) == (td.track_length is None):
                raise ValueError(
                    "analysis.time_domain needs exactly one of duration or track_length"
                )
            if td.sample_rate is None:
                raise ValueError("analysis.time_domain needs sample_rate")
            duration = td.duration if td.duration is not None else td.track_length / self.speed
            steps = duration * td.sample_rate
            if steps > MAX_SAMPLES:
                raise ValueError(
                    f"analysis.time_domain asks for {steps:.3g} time steps; at most "
                    f"{MAX_SAMPLES} allowed"
                )
            run = self.speed * duration  # the leading wheel's run from x = 0 [m]
            x_seat = td.seat_force_position
            if x_seat is not None and not 0.0 <= x_seat <= run:
                raise ValueError(
                    f"analysis.time_domain.seat_force_position ({x_seat:.4g} m) is off the "
                    f"leading wheel's run (0 to {run:.4g} m)"
                )
        return self

    def _causal_models(self) -> None:
        """``analysis.damping.model`` 'causal' reaches the track's beams and springs and
        the ground's media; the tunnel lining and soil and the continuum substructure
        assemble their moduli once for all frequencies and stay hysteretic: refused."""
        damping = self.analysis.damping
        if damping is None or damping.model != "causal":
            return
        if self.track.foundation == "tunnel":
            raise ValueError(
                "analysis.damping.model: 'causal' is not available for track.foundation "
                "'tunnel' in this version (the lining and soil moduli are hysteretic)"
            )
        stack = getattr(self.track, "substructure", None) or ()
        if any(_substructure_kind(s) == "continuum" for s in stack):
            raise ValueError(
                "analysis.damping.model: 'causal' is not available with a continuum "
                "track.substructure in this version (its moduli are hysteretic)"
            )

    def _standing_still(self) -> None:
        """Speed 0 is a receptance-only scenario (receptances, the standing wheel's
        contact-force transfer and P2): nothing that moves along the track."""
        if self.speed != 0.0:
            return
        moving = [
            name
            for name, asked in (
                ("excitation.roughness", bool(self.excitation.roughness)),
                ("excitation.wheel_flat", self.excitation.wheel_flat is not None),
                ("analysis.time_domain", self.analysis.time_domain.enabled),
                ("receivers", bool(self.receivers)),
                ("train", self.train is not None),
            )
            if asked
        ]
        if moving:
            raise ValueError(
                f"speed: 0 is allowed only for a receptance-only scenario; this one asks for "
                f"{', '.join(moving)}, which need a train speed > 0"
            )

    def to_si(self) -> dict[str, Any]:
        """The validated scenario as a plain dict of SI numbers (CONTRACT §3 ``scenario``)."""
        return _si_dict(self)

    def to_solver(self) -> sv.Scenario:
        """The solver's scenario (:mod:`solver.scenario` dataclasses, SI)."""
        scenario = sv.Scenario(
            name=self.name,
            speed=self.speed,
            vehicle=self.vehicle.to_solver(),
            track=self.track.to_solver(),
            excitation=self.excitation.to_solver(),
            analysis=self.analysis.to_solver(),
            ground=None if self.ground is None else self.ground.to_solver(),
            receivers=tuple(r.to_solver() for r in self.receivers),
            assessment=None if self.assessment is None else _si_dict(self.assessment),
            train=None if self.train is None else train_from_dict(_si_dict(self.train)),
        )
        damping = scenario.analysis.damping
        return with_damping(scenario, damping) if damping.causal else scenario


def scenario_json_schema(ref_template: str = "#/$defs/{model}") -> dict[str, Any]:
    """The JSON Schema of :class:`Scenario`, its tagged unions named in ``$defs`` as
    ``Track`` and ``Vehicle`` (``oneOf`` the models, with the ``model`` discriminator)
    instead of inline, so a client can refer to them."""
    schema = Scenario.model_json_schema(by_alias=True, ref_template=ref_template)
    for field, name in (("track", "Track"), ("vehicle", "Vehicle")):
        union = schema["properties"][field]
        union.setdefault("description", f"the {field}, by its model (one of the classes)")
        schema["$defs"][name] = union
        schema["properties"][field] = {"$ref": ref_template.format(model=name)}
    return schema


def _si_dict(model: BaseModel) -> dict[str, Any]:
    """A validated model as its plain dict of SI numbers (JSON names, no absent fields)."""
    return model.model_dump(mode="json", by_alias=True, exclude_none=True)


# ---------------------------------------------------------------------------------------
# Loading


def _tags(union: Any, tag: str) -> dict[str, type[BaseModel]]:
    """The classes of an ``Annotated`` tagged union by their ``tag`` literal."""
    members = get_args(get_args(union)[0])
    return {get_args(cls.model_fields[tag].annotation)[0]: cls for cls in members}


#: the tagged unions of the schema: the field, its discriminator and its classes by tag
#: (pydantic puts the tag in an error's location: ``track.ballasted.pad``)
UNIONS: dict[str, tuple[str, dict[str, type[BaseModel]]]] = {
    "track": ("model", _tags(Track, "model")),
    "vehicle": ("model", _tags(Vehicle, "model")),
    "roughness": ("type", _tags(RoughnessComponent, "type")),
    "criteria": ("standard", _tags(Criterion, "standard")),
    "substructure": ("kind", SUBSTRUCTURE_KINDS),
}


def error_path(loc: tuple[Any, ...]) -> str:
    """A pydantic error location as a dotted field path (``track.rail.area``, ``receivers[1]``),
    without the tags pydantic adds after a tagged union's field (:data:`UNIONS`)."""
    parts: list[str] = []
    field: Any = None
    for item in loc:
        if isinstance(item, int):
            parts.append(f"[{item}]")
            continue
        if field in UNIONS and item in UNIONS[field][1]:
            field = None
            continue  # the tag of a union's member
        field = item
        parts.append(("." if parts else "") + str(item))
    return "".join(parts) or "(document)"


def error_message(error: Any) -> tuple[str, str]:
    """A pydantic error as (field path, message). A union's own errors name its tag field
    (``track.model``); in a member of a union, a missing field says which model needs it,
    and a field or value that only other models take says which (:func:`_member_message`)."""
    loc, msg = tuple(error["loc"]), error["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    located = re.match(r"([a-z_]+(?:\.[a-z_]+)*): (.*)", msg, re.S)
    if not loc and located:  # a document-level check that names its field
        return located.group(1), located.group(2)
    kind = error["type"]
    if kind in ("union_tag_invalid", "union_tag_not_found") and loc and loc[-1] in UNIONS:
        tag, members = UNIONS[str(loc[-1])]
        if kind == "union_tag_not_found":
            return f"{error_path(loc)}.{tag}", "Field required"
        expected = [repr(t) for t in members]
        return f"{error_path(loc)}.{tag}", (
            f"Input should be {', '.join(expected[:-1])} or {expected[-1]}"
        )
    if len(loc) >= 3 and loc[-3] in UNIONS and loc[-2] in UNIONS[str(loc[-3])][1]:
        msg = _member_message(str(loc[-3]), str(loc[-2]), str(loc[-1]), kind, error) or msg
    return error_path(loc), msg


def _member_message(union: str, model: str, name: str, kind: str, error: Any) -> str | None:
    """The message of a field error directly in ``union``'s member ``model``, or None."""
    tag, members = UNIONS[union]
    if kind == "missing":
        return f"a {model} {union} needs {name}"
    if kind == "extra_forbidden":
        others = [t for t, cls in members.items() if name in cls.model_fields]
        if not others:
            return None
        about = members[others[0]].model_fields[name].description
        return (f"a {model} {union} has no {name} (a field of {tag} {', '.join(others)}"
                + (f": {about})" if about else ")"))  # fmt: skip
    if kind == "literal_error":
        value = error.get("input")
        others = [
            t for t, cls in members.items()
            if name in cls.model_fields and value in get_args(cls.model_fields[name].annotation)
        ]  # fmt: skip
        if others:
            return f"{name} {value!r} is for {tag} {', '.join(others)}, not {model}"
    return None


def validate(doc: Any) -> Scenario:
    """Validate a scenario document; raise :class:`ScenarioError` naming every bad field."""
    from pydantic import ValidationError

    try:
        scenario = Scenario.model_validate(doc)
    except ValidationError as exc:
        errors = [error_message(e) for e in exc.errors(include_url=False)]
        raise ScenarioError(errors) from None
    norm = check_norm_contact(scenario)
    if norm:
        raise ScenarioError(norm)
    return scenario


def load_scenario(path: str | Path) -> dict[str, Any]:
    """Read, validate and convert a scenario file to the SI dict the solver takes."""
    text = Path(path).read_text(encoding="utf-8")
    try:
        doc = parse_json(text)
    except ValueError as exc:
        raise ScenarioError([("(document)", f"not valid JSON: {exc}")]) from None
    from app.profile_files import inline_profile_files

    return validate(inline_profile_files(doc, Path(path).parent)).to_si()


def solver_scenario(scenario_si: dict[str, Any]) -> sv.Scenario:
    """The solver's scenario of a stored SI scenario dict (``to_si()``; what the database
    keeps): validated again (SI numbers are valid input), then converted (``to_solver``).

    Raises :class:`ScenarioError` if the dict no longer validates."""
    return validate(scenario_si).to_solver()
