"""slab.point_receptance and the slab/ground model's convergence control
(solver.slab_ground.convergence): one refinement step at the scenario's outputs, the
Richardson estimate, self-refinement within a bounded cost, then a warning."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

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
from solver.slab_ground import convergence
from solver.slab_ground.model import Discretisation, SlabOnGround, build_slab_on_ground

STIFF = Medium(800.0, 1800.0, 2500.0, 0.03, 0.03)  # the tram study's stiff ground
SOFT = Medium(160.0, 600.0, 1200.0, 0.03, 0.03)
SMALL = SlabPlate(10.0, 4.0, 0.3, 25e9, 0.3, 2500.0, 0.03, 1.0)


def _scenario(medium: Medium, receivers=()) -> Scenario:
    track = Track(
        "slab_on_ground",
        "continuous",
        Rail(210e9 * 3055e-8, 7800.0 * 76.84e-4, 0.01),
        Spring(459e6, 0.0, 0.25, per_seat=False),
        slab_plate=SMALL,
        rail_model="simplified_springs",
    )
    return Scenario(
        name="small slab",
        speed=50 / 3.6,
        vehicle=Vehicle("wheelset", 350.0, 0.3, 44.1e3),
        track=track,
        excitation=Excitation(),
        analysis=Analysis(4.0, 60.0, 2.0, track_position=0.5),
        ground=Ground(medium),
        receivers=tuple(receivers),
    )


#: the plain truncated modal sum, without the omitted modes' residual flexibility
PLAIN = Discretisation(residual_flexibility=False)


#: the reference's radial quadrature reaches this many times its mode wavenumber limit
#: (the defaults' 2.0 serve every output, off-slab receivers too). Measured on stiff
#: ground, the 9x modes' point receptance moves by 1.9e-4, 4.2e-4, 6.3e-4 and 1.4e-3 dB
#: from 2.0 to 1.5, 1.25, 1.125 and 1.0: at 1.25 0.6 % of the reference's own truncation
#: error (0.066 dB) and 1.3 % of the tests' smallest margin (the plain defaults' 0.531 dB
#: against 0.5), for the overlaps of 2204 modes at 560 radial nodes, not 900
REFERENCE_QUADRATURE_FACTOR = 1.25


def _reference_point(medium: Medium, f: np.ndarray) -> np.ndarray:
    """The plain point receptance with three times the mode wavenumber limit (9x the
    modes; its own truncation error 1/9 of the defaults', ~0.06 dB on stiff ground), its
    radial quadrature to :data:`REFERENCE_QUADRATURE_FACTOR` times that limit."""
    scale = 3.0
    d = Discretisation(
        mode_factor=2.5 * scale,
        rayleigh_factor=1.5 * scale,
        min_modes_across=12,
        residual_flexibility=False,
        quadrature_factor=REFERENCE_QUADRATURE_FACTOR,
    )
    return SlabOnGround(SMALL, Ground(medium), None, 60.0, d).rail_line_point_receptance(
        f, 0.5, exact=True
    )


@pytest.fixture(scope="module")
def stiff_reference() -> tuple[np.ndarray, np.ndarray]:
    """The stiff-ground scenario's check frequencies [Hz] and the 9x-mode plain reference
    there [m/N] (:func:`_reference_point`, ~4.5 s of CPU: 2204 modes), computed once for
    the tests that read it (one xdist group, :data:`reads_stiff_reference`)."""
    f = convergence.check_frequencies(_scenario(STIFF).analysis.frequencies)
    return f, _reference_point(STIFF, f)


#: the tests that read ``stiff_reference`` run in one xdist worker (each worker that ran
#: one of them would compute it again)
reads_stiff_reference = pytest.mark.xdist_group("test_slab_convergence.stiff_reference")


def test_point_receptance_is_the_slabs_point_force_response():
    """slab.point_receptance is X^T H X on the rail line: it must equal the plate/ground
    solve with the point force's own modal load (SlabGround.point_receptance, an
    independent right-hand side) to round-off."""
    model = SlabOnGround(SMALL, Ground(SOFT), None, 40.0)
    f = np.array([0.0, 10.0, 40.0])
    mine = model.rail_line_point_receptance(f, 0.5, exact=True)
    ref = model.point_receptance(f, 0.5, SMALL.rail_lateral_position)
    assert np.allclose(mine, ref, rtol=1e-10, atol=0.0)


@reads_stiff_reference
@pytest.mark.slow(cpu_s=5.5)  # measured with the reference's ~4.5 s (tests/conftest.py)
def test_stiff_ground_point_receptance_is_caught_and_refined(stiff_reference):
    """Issue 11: on stiff ground (Cs 800 m/s) the slab's plain modal sum (no residual
    flexibility) at the defaults is ~0.6 dB off at the point (it converges as K_m^-2:
    measured -0.53 dB against 9x the modes); the check must catch it (estimate > 0.5 dB
    at the defaults), refine once, and then vouch for a result within 0.5 dB of the 9x
    reference, with an estimate that bounds the true error within a factor of two
    (Richardson)."""
    scenario = _scenario(STIFF)
    f, ref = stiff_reference
    plain = build_slab_on_ground(scenario, PLAIN, check_convergence=False)
    error_default = np.abs(20 * np.log10(np.abs(plain.rail_line_point_receptance(f, 0.5) / ref)))
    assert error_default.max() > 0.5
    model = build_slab_on_ground(scenario, PLAIN)
    c = model.convergence
    assert c["slab.convergence_refinements"] == 1
    assert c["slab.convergence_worst_output"] == "slab.point_receptance"
    assert model.modes.count > 2 * plain.modes.count
    error = np.abs(20 * np.log10(np.abs(model.rail_line_point_receptance(f, 0.5) / ref))).max()
    assert error < 0.5
    assert c["slab.convergence_error_estimate_dB"] <= 0.5
    assert 0.5 * error < c["slab.convergence_error_estimate_dB"] < 2.0 * error
    assert not model.warnings


def _per_output(c: dict) -> dict[str, float]:
    return dict(
        (name, float(v))
        for name, v in (p.rsplit(" ", 1) for p in c["slab.convergence_per_output_dB"].split(", "))
    )


@reads_stiff_reference
@pytest.mark.slow(cpu_s=1.0)  # measured beside the reference's first reader (alone ~5 s)
def test_stiff_ground_point_receptance_is_vouched_for_at_the_defaults_with_the_residual(
    stiff_reference,
):
    """With the omitted modes' residual flexibility (solver.slab_ground.residual) the
    stiff-ground point receptance at the defaults is within 0.1 dB of the plain 9x
    reference (measured 0.066 dB, which is the reference's own truncation error: against
    the Richardson extrapolation of the plain 4x and 9x sums the corrected defaults are
    within 0.004 dB, the plain defaults 0.59 dB off); the check vouches for it without
    refining (estimate 0.002 dB) at the cost of the defaults' modes (~1 s CPU)."""
    f, ref = stiff_reference
    model = build_slab_on_ground(_scenario(STIFF))
    error = np.abs(20 * np.log10(np.abs(model.rail_line_point_receptance(f, 0.5) / ref)))
    assert error.max() < 0.1
    c = model.convergence
    assert c["slab.convergence_refinements"] == 0
    assert c["slab.convergence_error_estimate_dB"] < 0.05
    assert not model.warnings


def test_receivers_are_checked_by_their_band_levels_not_by_moving_dips():
    """Issue 11: users read a receiver's third-octave band levels; the check measures
    those. Soft ground (Cs 160 m/s) to 60 Hz, receiver 8 m off the track: narrow band,
    at the 8 single check lines of the previous check, it changed by 0.50 dB against one
    refinement step (estimate 0.9 dB) and the model refined; its band levels change by
    <= 0.27 dB (estimate 0.48 dB): vouched for at the defaults, no refinement. Every
    output is reported, the largest is convergence_dB, and the metric is stated in the
    summary."""
    receivers = (Receiver("on", 1.0, 1.5, "velocity"), Receiver("off", 0.0, 8.0, "velocity"))
    scenario = _scenario(SOFT, receivers)
    model = build_slab_on_ground(scenario)
    c = model.convergence
    assert c["slab.convergence_refinements"] == 0
    assert c["slab.convergence_worst_output"] == "receiver.off"
    per_output = _per_output(c)
    assert {"receiver.on", "receiver.off", "slab.point_receptance", "track.receptance"} <= set(
        per_output
    )
    assert c["slab.convergence_dB"] == pytest.approx(max(per_output.values()), abs=1e-3)
    assert c["slab.convergence_error_estimate_dB"] <= 0.5
    assert "third-octave band level" in c["slab.convergence_metric"]
    assert not model.warnings


def test_an_off_slab_receiver_beyond_the_modes_rayleigh_resolution_drives_the_refinement():
    """Issue 11: off the slab the response is the wave the slab's ground traction
    radiates at the ground's Rayleigh wavenumber k_R; the traction's modes resolve it
    only while k_R is below about K_m / 1.3 (tram soft ground: third-octave levels 8 and
    16 m off change by 2.2-2.5 dB in the 125 and 160 Hz bands from 405 to 886 modes,
    then 0.2 / 0.7 dB to 1567 modes; benchmarks/slab_receiver_convergence.py). A 0.6 m
    slab on soft ground to 100 Hz (k_R 4.2 rad/m at 100 Hz against K_m 3.1 rad/m at the
    defaults, the plate too stiff for the Rayleigh tie): the check must name the
    receiver, refine once, and vouch for the refined level."""
    slab = SlabPlate(10.0, 4.0, 0.6, 25e9, 0.3, 2500.0, 0.03, 1.0)
    scenario = dataclasses.replace(
        _scenario(SOFT, (Receiver("off", 0.0, 8.0, "velocity"),)),
        analysis=Analysis(4.0, 100.0, 1.0, track_position=0.5),
    )
    scenario = dataclasses.replace(
        scenario, track=dataclasses.replace(scenario.track, slab_plate=slab)
    )
    plain = build_slab_on_ground(scenario, check_convergence=False)
    assert plain.k_rayleigh > 1.3 * plain.modes.wavenumber_limit
    model = build_slab_on_ground(scenario)
    c = model.convergence
    assert c["slab.convergence_refinements"] == 1
    assert c["slab.convergence_worst_output"] == "receiver.off"
    assert c["slab.convergence_error_estimate_dB"] <= 0.5
    assert model.modes.count > 2 * plain.modes.count
    assert not model.warnings


@pytest.mark.slow(cpu_s=1.0)  # measured 0.8 s (two stiff-ground builds)
def test_bounded_cost_warns(monkeypatch):
    """Beyond the bound the model stops and says so: the stiff case (plain modal sum)
    allowed no refinement keeps the defaults and warns that it did not converge, naming the output,
    the change and the estimate; with a mode bound below the refinement step it warns
    that the check could not be made."""
    monkeypatch.setattr(convergence, "MAX_REFINEMENTS", 0)
    model = build_slab_on_ground(_scenario(STIFF), PLAIN)
    assert model.convergence["slab.convergence_refinements"] == 0
    assert model.convergence["slab.convergence_error_estimate_dB"] > 0.5
    (warning,) = model.warnings
    assert "not converged" in warning and "slab.point_receptance" in warning
    monkeypatch.setattr(convergence, "MAX_MODES", 10)
    model = build_slab_on_ground(_scenario(STIFF), PLAIN)
    assert any("not checked" in w and "bound 10" in w for w in model.warnings)


def test_check_bands_skip_bands_a_coarse_grid_has_no_line_in():
    """A 4 Hz grid has no line in the 5 Hz band (4.47-5.62 Hz): the check's band
    selection raised IndexError for such a scenario; bands without lines are skipped and
    every check frequency is a line of the grid."""
    from solver.slab_ground.convergence import check_bands

    grid = np.arange(4.0, 21.0, 4.0)
    f, _, members = check_bands(grid)
    assert f.size and np.all(np.isin(f, grid))
    assert all(m.size for m in members)


@pytest.mark.parametrize("panel_sum", [False, True])
def test_the_coarse_level_takes_its_overlaps_and_receiver_transforms_from_the_finer(
    monkeypatch, panel_sum
):
    """The check's levels are nested (every mode of the coarse level is a mode of the
    refined one, and its radial panels are the refined level's first ones): the refined
    level's pass over the panels gives the coarse level's angular overlaps, and its
    receivers' transforms the coarse ones, as sub-blocks. Each entry is the same angular
    sum of the same transforms, so they must equal the coarse level's own computation
    (bitwise with OpenBLAS; 1e-14 allows another BLAS's blocking), whether the refined
    level keeps its overlaps or sums its mobilities panel by panel."""
    from solver.slab_ground import slab as slab_module
    from solver.slab_ground.slab import SlabGround

    if panel_sum:  # the refined level's mobilities summed panel by panel (the stiff tram)
        monkeypatch.setattr(slab_module, "OVERLAP_BYTES_KEPT", 0.0)
    d = Discretisation()
    coarse = SlabGround(SMALL, Ground(SOFT), 60.0, d)
    fine = SlabGround(SMALL, Ground(SOFT), 60.0, convergence.refined(d))
    assert coarse.modes.count < fine.modes.count and coarse.nested_in(fine) is not None
    off = np.array([[8.0, 3.0], [-2.0, 6.5]])
    fine.lend_overlaps(coarse)
    fine.mobilities(np.array([10.0, 40.0]))
    fine._receiver_transforms(off)
    fine.lend_receivers(coarse)
    assert coarse._overlaps is not None and coarse._receiver_cache is not None
    own = SlabGround(SMALL, Ground(SOFT), 60.0, d)
    for lent, mine in zip(coarse.overlaps, own.overlaps, strict=True):
        assert lent.shape == mine.shape
        assert np.max(np.abs(lent - mine)) <= 1e-14 * np.max(np.abs(mine))
    quad, b = coarse._receiver_transforms(off)
    quad_own, b_own = own._receiver_transforms(off)
    assert np.array_equal(quad.k, quad_own.k) and b.shape == b_own.shape
    assert np.max(np.abs(b - b_own)) <= 1e-14 * np.max(np.abs(b_own))
    # a level that is not nested (a wider panel) lends nothing
    wide = SlabGround(SMALL, Ground(SOFT), 60.0, dataclasses.replace(d, panel_factor=0.7))
    assert wide.nested_in(fine) is None
    fine.lend_overlaps(wide)
    fine.mobilities(np.array([10.0]))
    assert wide._overlaps is None


def test_the_coarse_level_takes_the_check_frequencies_radial_weights_from_the_finer(
    monkeypatch,
):
    """A node's radial weight c_l(f) depends on its panel alone, so the coarse level of a
    nested pair takes the weights of the check frequencies, for its mobilities and for its
    receivers, from the refined level (their first columns: RadialWeights.nested) instead
    of evaluating them again, and a later grid holding some of them (the internal grid's
    receivers) evaluates only the others. Each row is evaluated on its own, so the rows
    taken are the coarse level's own (bitwise with numpy; 1e-14 allows another build's
    vectorised loops)."""
    from solver.slab_ground import mobility
    from solver.slab_ground.slab import SlabGround

    d = Discretisation()
    coarse = SlabGround(SMALL, Ground(SOFT), 60.0, d)
    fine = SlabGround(SMALL, Ground(SOFT), 60.0, convergence.refined(d))
    off = np.array([[8.0, 3.0], [-2.0, 6.5]])
    f = np.array([10.0, 25.0, 40.0])
    fine.mobilities(f)
    quad_fine, _ = fine._receiver_transforms(off)
    fine._receiver_weights_at(quad_fine, 0.0)(f)
    fine.lend_receivers(coarse)
    fine.lend_weights(coarse)
    evaluated: list[int] = []
    real = mobility.RadialQuadrature.weights

    def counted(self, kernel, frequency, depth=0.0):
        evaluated.append(np.size(frequency))
        return real(self, kernel, frequency, depth)

    monkeypatch.setattr(mobility.RadialQuadrature, "weights", counted)
    main = coarse._weights(f)
    quad, _ = coarse._receiver_transforms(off)
    receivers = coarse._receiver_weights_at(quad, 0.0)
    lent = receivers(f)
    assert evaluated == []
    grid = np.array([0.0, 10.0, 17.5, 25.0, 40.0, 55.0])
    on_grid = receivers(grid)
    assert evaluated == [3]  # 0, 17.5 and 55 Hz only
    monkeypatch.undo()
    own = SlabGround(SMALL, Ground(SOFT), 60.0, d)
    quad_own, _ = own._receiver_transforms(off)
    for mine, reference in (
        (main, own.quadrature.weights(own.kernel, f)),
        (lent, quad_own.weights(own.kernel, f)),
        (on_grid, quad_own.weights(own.kernel, grid)),
    ):
        assert mine.shape == reference.shape
        assert np.max(np.abs(mine - reference)) <= 1e-14 * np.max(np.abs(reference))


def test_the_check_builds_the_overlaps_once_per_nested_pair(monkeypatch):
    """converge solves the refined level first and the coarse level takes its overlaps
    from that pass: one overlap computation per check level (the base level's own is
    not made), and the same check outputs as the base level's own overlaps give (to
    1e-12: they are the same values)."""
    from solver.slab_ground import slab as slab_module

    calls = []
    real = slab_module.overlap_matrices

    def counted(modes, *args):
        calls.append(modes.count)
        return real(modes, *args)

    scenario = _scenario(SOFT, [Receiver("on", 2.0, 1.0, "displacement")])
    points = np.array([[2.0, 1.0, 0.0]])
    alone = build_slab_on_ground(scenario, check_convergence=False)  # the base level
    monkeypatch.setattr(slab_module, "overlap_matrices", counted)
    monkeypatch.setattr(convergence, "MAX_REFINEMENTS", 0)  # the base level is kept
    model = build_slab_on_ground(scenario)
    assert model.modes.count == alone.modes.count
    assert len(calls) == 1 and calls[0] > alone.modes.count  # the refined level's only
    text = model.convergence["slab.convergence_check_frequencies_Hz"]
    f = np.array([float(x) for x in text.split(", ")])
    mine = convergence.outputs(model, f, 0.5, points, exact=True)
    own = convergence.outputs(alone, f, 0.5, points, exact=True)
    for name, value in own.items():
        assert np.allclose(mine[name], value, rtol=1e-12, atol=0.0), name


def test_a_centred_load_checks_only_the_classes_it_excites(monkeypatch):
    """A rail load at the slab centre (x0 = 0) is symmetric in x and excites no x-odd
    mode (X_n(0) = cos(n pi / 2) = 0 for odd n, the pad load even in x): the check's
    refined level, when its mobilities are summed panel by panel (its overlaps not
    kept), solves only the x-even classes (SlabGround.solve_only), and the coarse level
    computes the x-odd classes' overlaps itself. The check's figures, and the series of
    that level once it is adopted (transfers between other positions need every class:
    SlabGround.solve_all), must be those of solving every class, to 1e-12 (the omitted
    terms are X_n(0) ~ 1e-16 times theirs)."""
    from solver.slab_ground import slab as slab_module

    monkeypatch.setattr(slab_module, "OVERLAP_BYTES_KEPT", 0.0)  # every check level
    monkeypatch.setattr(convergence, "THRESHOLD_DB", 0.0)  # adopt the refined level
    monkeypatch.setattr(convergence, "MAX_REFINEMENTS", 1)
    receivers = (Receiver("on", 1.0, 1.5, "velocity"), Receiver("off", 2.0, 8.0, "velocity"))
    scenario = dataclasses.replace(
        _scenario(SOFT, receivers), analysis=Analysis(4.0, 40.0, 2.0, track_position=0.0)
    )
    real = slab_module.SlabGround.solve_only
    restricted: list[bool] = []

    def spied(self, x_load, nf):
        restricted.append(real(self, x_load, nf))
        return restricted[-1]

    monkeypatch.setattr(slab_module.SlabGround, "solve_only", spied)
    model = build_slab_on_ground(scenario)
    assert restricted == [True, True]  # both check levels
    assert all(model.base._solved)
    monkeypatch.setattr(slab_module.SlabGround, "solve_only", lambda self, x, nf: False)
    every = build_slab_on_ground(scenario)
    c, ref = model.convergence, every.convergence
    assert c["slab.convergence_refinements"] == ref["slab.convergence_refinements"] == 1
    assert model.modes.count == every.modes.count
    for key, value in ref.items():
        if isinstance(value, float):
            assert c[key] == pytest.approx(value, rel=1e-10, abs=1e-12), key
        else:
            assert c[key] == value, key
    f = scenario.analysis.frequencies
    x = np.array([-3.0, 0.0, 2.5])
    mine, own = model.transfer_receptance(f, 1.0, x), every.transfer_receptance(f, 1.0, x)
    assert np.max(np.abs(mine - own)) <= 1e-12 * np.max(np.abs(own))
    points = np.array([[r.x, r.y] for r in receivers])
    mine, own = model.surface_response(f, points), every.surface_response(f, points)
    assert np.max(np.abs(mine - own)) <= 1e-12 * np.max(np.abs(own))
