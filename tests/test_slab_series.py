"""Result series of the slab/ground model (CONTRACT §3 names, units, references)."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from solver import bands
from solver.scenario import (
    Analysis,
    Excitation,
    Ground,
    Medium,
    Rail,
    Receiver,
    Scenario,
    SlabPlate,
    Spring,
    Track,
    Vehicle,
)
from solver.slab_ground import Discretisation, build_slab_on_ground, slab_series, slab_summary


def _scenario() -> Scenario:
    """A small slab (10 x 4 x 0.3 m) on the tram study's soft ground, SI values by hand."""
    track = Track(
        model="slab_on_ground",
        support="continuous",
        rail=Rail(210e9 * 3055e-8, 7800.0 * 76.84e-4, 0.01),
        pad=Spring(102e6, 0.0, 0.25, per_seat=False),
        slab_plate=SlabPlate(10.0, 4.0, 0.3, 25e9, 0.3, 2500.0, 0.03, 1.0),
        rail_model="simplified_springs",
    )
    return Scenario(
        name="small slab",
        speed=50 / 3.6,
        vehicle=Vehicle("wheelset", 350.0, 0.3, 44.1e3),
        track=track,
        excitation=Excitation(),
        analysis=Analysis(4.0, 60.0, 1.0, track_position=0.5),
        ground=Ground(Medium(160.0, 600.0, 1200.0, 0.03, 0.03)),
        receivers=(
            Receiver("on_slab_d", 1.0, 1.5, "displacement"),
            Receiver("on_slab_v", 1.0, 1.5, "velocity"),
            Receiver("out_a", 1.0, 9.0, "acceleration"),
            Receiver("out_v", 1.0, 9.0, "velocity"),
        ),
    )


@pytest.fixture(scope="module")
def run():
    scenario = _scenario()
    model = build_slab_on_ground(scenario, Discretisation(mode_factor=2.0))
    f = scenario.analysis.frequencies
    fd = SimpleNamespace(frequency=f, force_psd=np.full(f.size, 4.0), force_per_roughness=None)
    return scenario, model, {s.name: s for s in slab_series(scenario, model, fd)}


def test_series_names_units_and_references(run):
    """CONTRACT §3: slab.receptance, a slab transfer series (frequency x distance) and, per
    receiver, .transfer in the receiver's quantity per newton and .third_octave with its
    reference stated (1e-12 m, 1e-9 m/s, 1e-6 m/s^2)."""
    scenario, model, series = run
    assert series["slab.receptance"].unit == "m/N"
    assert series["slab.receptance"].is_complex
    transfer = series["slab.transfer_receptance"]
    assert [a.name for a in transfer.axes] == ["frequency", "distance"]
    assert series["receiver.on_slab_d.transfer"].unit == "m/N"
    assert series["receiver.out_v.transfer"].unit == "(m/s)/N"
    assert series["receiver.out_a.transfer"].unit == "(m/s^2)/N"
    assert series["receiver.on_slab_d.third_octave"].reference == "1e-12 m"
    assert series["receiver.out_v.third_octave"].reference == "1e-09 m/s"
    assert series["receiver.out_a.third_octave"].reference == "1e-06 m/s^2"
    assert series["receiver.on_slab_d.transfer"].attrs["on_slab"] is True
    assert series["receiver.out_v.transfer"].attrs["on_slab"] is False
    summary = slab_summary(model)
    assert summary["slab.modes"] == model.modes.count
    assert "slab.truncation_rule" in summary


def test_slab_receptance_is_the_models_at_the_track_position(run):
    """slab.receptance is G_s at x = analysis.track_position (0.5 m), exactly the model's
    value on the grid nodes (interpolation is exact at nodes), and the transfer series at
    zero distance is the same number."""
    scenario, model, series = run
    f = scenario.analysis.frequencies
    g = model.slab_receptance(f, [0.5], [0.5], exact=True)[:, 0, 0]
    assert np.allclose(series["slab.receptance"].values, g, rtol=1e-9, atol=0.0)
    transfer = series["slab.transfer_receptance"]
    j = int(np.argmin(np.abs(transfer.axes[1].values)))
    assert transfer.axes[1].values[j] == pytest.approx(0.0, abs=1e-12)
    assert np.allclose(transfer.values[:, j], g, rtol=1e-9, atol=0.0)


def test_quantities_differ_by_powers_of_i_omega(run):
    """Velocity = i w displacement, acceleration = i w velocity (exp(+iwt)), to round-off."""
    scenario, _, series = run
    iw = 2j * np.pi * scenario.analysis.frequencies
    d = series["receiver.on_slab_d.transfer"].values
    assert np.allclose(series["receiver.on_slab_v.transfer"].values, iw * d, rtol=1e-12, atol=0.0)
    v = series["receiver.out_v.transfer"].values
    assert np.allclose(series["receiver.out_a.transfer"].values, iw * v, rtol=1e-12, atol=0.0)


def test_band_levels_integrate_the_response_psd(run):
    """Band level = 10 log10(sum over the band of |T|^2 S_F df / ref^2) for the flat force
    PSD 4 N^2/Hz (IEC 61260-1 bands); checked for one whole band against a direct sum of
    the lines inside it, to 0.5 dB (bin-overlap weighting at the band edges)."""
    scenario, _, series = run
    f = scenario.analysis.frequencies
    band = series["receiver.out_v.third_octave"]
    t = series["receiver.out_v.transfer"].values
    i = int(np.argmin(np.abs(band.axes[0].values - 20.0)))
    lo, hi = bands.band_edges(np.asarray(band.attrs["exact_centre_Hz"])[i])
    inside = (f >= lo) & (f < hi)
    direct = 10 * np.log10(np.sum(np.abs(t[inside]) ** 2 * 4.0 * 1.0) / 1e-9**2)
    assert band.values[i] == pytest.approx(direct, abs=0.5)


def test_no_force_psd_gives_transfers_only(run):
    """Without roughness (fd.force_psd None) only the transfer series are produced."""
    scenario, model, _ = run
    f = scenario.analysis.frequencies
    fd = SimpleNamespace(frequency=f, force_psd=None, force_per_roughness=None)
    names = {s.name for s in slab_series(scenario, model, fd)}
    assert "receiver.out_v.transfer" in names
    assert not any(n.endswith("third_octave") for n in names)


def test_unsupported_rail_model_is_a_domain_error():
    """The rail models are simplified_springs and beam; any other is refused with
    UnsupportedModel (the schema refuses it first, with a 422)."""
    from solver.errors import UnsupportedModel

    scenario = _scenario()
    bad = dataclasses.replace(
        scenario, track=dataclasses.replace(scenario.track, rail_model="finite_elements")
    )
    with pytest.raises(UnsupportedModel):
        build_slab_on_ground(bad)


def test_several_wheels_add_coherently_at_the_receivers(run):
    """With contact forces P_k per unit roughness, the receiver response per roughness is
    sum_k T_k P_k (superposition, linear model), T_k at wheel k's position x0 - D_k, and the
    roughness PSD is force_psd / |P_1|^2. A silent second wheel leaves the single-wheel
    result; a second wheel alone gives the response to a load at x0 - D_2 (to round-off).
    """
    from solver.slab_ground.series import receiver_per_roughness

    scenario, model, _ = run
    f = scenario.analysis.frequencies
    points = np.array([[1.0, 1.5], [1.0, 9.0]])
    disp = model.surface_response(f, points)
    p1 = np.full(f.size, 2.0 + 1.0j)
    psd = np.abs(p1) ** 2 * 3.0  # roughness PSD 3 m^2/Hz
    silent = SimpleNamespace(
        frequency=f, force_psd=psd, force_per_roughness=np.stack([p1, 0 * p1], 1)
    )
    resp, rough = receiver_per_roughness(model, silent, points, disp, 0.5, [0.0, 2.0])
    assert np.allclose(rough, 3.0, rtol=1e-12, atol=0.0)
    assert np.allclose(resp, disp * p1[:, None], rtol=1e-12, atol=0.0)
    alone = SimpleNamespace(
        frequency=f, force_psd=psd, force_per_roughness=np.stack([0 * p1 + 1e-30, p1], 1)
    )
    resp2, _ = receiver_per_roughness(model, alone, points, disp, 0.5, [0.0, 2.0])
    other = model.surface_response(f, points, x_load=0.5 - 2.0)
    assert np.allclose(resp2, other * p1[:, None], rtol=1e-9, atol=1e-40)


def test_tram_scenario_file_builds_the_model_it_describes():
    """The shared tram scenario through the public schema (app.schema.load_scenario, SI) and
    app.schema.solver_scenario: a 28 x 6.6 x 0.4 m slab, E = 25 GPa, so the bending
    wavenumber at the 250 Hz design frequency is (w^2 rho h / D)^(1/4) = 2.026 rad/m with
    D = E h^3 / (12 (1 - nu^2)) (Leissa 1969); at the Rayleigh wavenumber of the Cs 160 m/s
    ground (10.3 rad/m) the plate is ~2800 x stiffer than the ground, so the truncation
    stays at the plate rule's K_m = 2.5 k_b (no solve is run here: the overlaps are built
    on first use)."""

    from app.schema import load_scenario, solver_scenario
    from tests.conftest import SCENARIOS

    path = SCENARIOS / "tram_slab_soft_ground.json"
    scenario = solver_scenario(load_scenario(path))
    model = build_slab_on_ground(scenario, check_convergence=False)
    d = 25e9 * 0.4**3 / (12 * (1 - 0.3**2))
    k_b = ((2 * np.pi * 250.0) ** 2 * 2500.0 * 0.4 / d) ** 0.25
    assert model.k_bending == pytest.approx(k_b, rel=1e-12)
    assert k_b == pytest.approx(2.026, abs=5e-4)
    assert (model.k_rayleigh / model.k_static) ** 3 > 200.0
    assert model.modes.wavenumber_limit == pytest.approx(2.5 * k_b, rel=1e-12)
    assert model.base._overlaps is None
    assert model.internal_frequency[0] == 0.0
    assert np.all(np.isin(scenario.analysis.frequencies, model.internal_frequency))
