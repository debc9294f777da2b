"""Frequency weightings against the standards' tables and the digital filters against
their analogue definitions."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from solver import bands
from solver.metrics import levels, weighting

TESTS_DATA_DIR = Path(__file__).parent / "data" / "metrics"
TABLES = json.loads((TESTS_DATA_DIR / "weighting_tables.json").read_text())


@pytest.mark.parametrize("name", ["Wk", "Wd", "Wm", "Wb"])
def test_factors_match_iso_8041_annex_b(name):
    """ISO 8041-1:2017 Annex B (Tables B.1, B.3, B.8, B.9) prints the design-goal factors
    of Wb, Wd, Wk and Wm (ISO 2631-1 / -2 / -4 weightings) at the exact band centres,
    1 to 80 Hz here. The tables are four significant figures, i.e. at most 0.05 %
    (0.005 dB) rounding; 0.01 dB allows that and nothing else."""
    table = TABLES["iso_8041_1_annex_b"]
    f = 10.0 ** (np.asarray(table["band_number"]) / 10.0)
    got = weighting.factor_dB(name, f)
    want = 20.0 * np.log10(np.asarray(table[name]))
    np.testing.assert_allclose(got, want, atol=0.01)


@pytest.mark.parametrize("name", ["Wk", "Wd"])
def test_factors_match_iso_2631_1_table_3(name):
    """ISO 2631-1:1997 Table 3 gives Wk and Wd x 1000 at the nominal centres 1..80 Hz to
    three significant figures; the coarsest rounding is half a unit in 132 (Wk, 80 Hz),
    0.033 dB, so 0.04 dB bounds the table's own rounding (inside the 0.1 dB asked for)."""
    table = TABLES["iso_2631_1_table_3"]
    f = np.asarray(table["nominal_Hz"])
    want = np.asarray([np.nan if v is None else v for v in table[name]])
    ok = np.isfinite(want)
    got = weighting.factor(name, f[ok])
    np.testing.assert_allclose(20 * np.log10(got / want[ok]), 0.0, atol=0.04)


def test_kb_factor_is_first_order_high_pass():
    """DIN 4150-2 (and DIN 45669-1): |H_KB(f)| = 1 / sqrt(1 + (5.6 Hz / f)^2), a closed
    form, so the tolerance is round-off."""
    f = np.geomspace(0.5, 315.0, 40)
    np.testing.assert_allclose(
        weighting.factor("KB", f), 1 / np.sqrt(1 + (5.6 / f) ** 2), rtol=1e-12
    )


def test_unknown_weighting_names_the_table():
    with pytest.raises(KeyError, match="WEIGHTINGS"):
        weighting.factor("Wz", 10.0)


@pytest.mark.parametrize("fs", [200.0, 1000.0, 5000.0])
@pytest.mark.parametrize("name", ["Wk", "Wd", "Wb", "Wm", "KB"])
def test_filtered_sine_has_the_analogue_gain(name, fs):
    """A steady sine through the digital weighting keeps amplitude |H(f)|, H the analogue
    ISO 2631-1 Annex A function: 0.05 dB is the ISO 8041-1 design-goal spirit (its class
    tolerances are 0.5 dB and more); the bilinear warping left after pre-warping and
    interpolation is below 0.02 dB at these rates (measured)."""
    duration = 25.0
    t = np.arange(int(fs * duration)) / fs
    for f in (1.0, 4.0, 12.5, 40.0, 80.0):
        if f > 0.4 * fs:
            continue
        y = weighting.apply(np.sin(2 * np.pi * f * t), fs, name)[int(15 * fs) :]
        gain_dB = 20 * np.log10(levels.rms(y) * np.sqrt(2))
        assert gain_dB == pytest.approx(float(weighting.factor_dB(name, f)), abs=0.05), f


def test_digital_response_matches_at_corners():
    """The pre-warped bilinear transform makes each section exact at its own corner
    frequency: at 2 kHz the complex response (magnitude and phase) at f4 = 12.5 Hz (Wk)
    agrees with the analogue one to 2e-3 relative (0.02 dB, 0.1 degree); what is left is
    the other sections' warping at 12.5 Hz, O((f/fs)^2) = 4e-5 times their phase slope
    (measured 1.4e-3)."""
    from scipy import signal  # here: ~0.5 s of CPU (with scipy.stats) to import

    fs = 2000.0
    _, h = signal.sosfreqz(weighting.sos("Wk", fs), worN=[12.5], fs=fs)
    np.testing.assert_allclose(h, weighting.response("Wk", 12.5), rtol=2e-3)


def test_z1985_factors_match_the_1985_table():
    """ISO 2631-1:1985 z weighting (GB 10070 VLz) against its table (tests/data/metrics/
    weighting_tables.json, ``iso_2631_1_1985_z``: two independent public transcriptions
    agree): the factors at the nominal centres 1..80 Hz exactly (the table is whole dB),
    at the exact centres of those bands by band index too, and NaN outside 1..80 Hz."""
    from solver.metrics import vlz

    table = TABLES["iso_2631_1_1985_z"]
    np.testing.assert_array_equal(weighting.z1985_factor_dB(table["nominal_Hz"]), table["z_dB"])
    np.testing.assert_array_equal(vlz.z1985_band_factors_dB(vlz.Z1985_BANDS), table["z_dB"])
    outside = weighting.z1985_factor_dB(bands.nominal_centre(np.array([-31, -10, -9])))
    assert np.all(np.isnan(outside))


def test_wk_and_z1985_differ_by_3_to_4_dB_at_16_to_63_Hz():
    """The defect of issue 15: Wk (ISO 2631-1:1997) is 3.4 to 4.2 dB above the 1985 z
    weighting at 16-63 Hz, where metro vibration lives. Wk is checked at the nominal
    centres against the Wk attenuations printed beside the 1985 table (2 decimals:
    0.03 dB covers their rounding and the nominal/exact centre difference is not involved,
    both are at nominal centres), and the difference against the two tables."""
    table = TABLES["iso_2631_1_1985_z"]
    f = np.asarray(table["nominal_Hz"])
    wk = weighting.factor_dB("Wk", f)
    np.testing.assert_allclose(wk, -np.asarray(table["wk_attenuation_dB"]), atol=0.03)
    band = (f >= 16.0) & (f <= 63.0)
    diff = wk[band] - np.asarray(table["z_dB"])[band]
    assert np.all((diff > 3.3) & (diff < 4.3)), diff


@pytest.mark.parametrize("name", ["Wk", "Wd", "Wb", "Wm"])
def test_band_factor_and_filter_routes_agree(name):
    """ISO 2631-1 gives the weighted r.m.s. either by filtering the time history or from
    its third-octave spectrum with the band factors (sum of (W_i a_i)^2). For 200 s of
    white acceleration noise at 1 kHz the two routes must agree within 0.1 dB: the band
    route takes W at each band centre (W changes by under 1 dB across a band, and the
    errors of a smooth curve over a flat spectrum largely cancel) and leaves out the
    content above 224 Hz, which the weightings put at least 37 dB down (measured: < 0.03 dB)."""
    from solver.metrics import evaluate, filterbank

    fs, duration = 1000.0, 200.0
    a = np.random.default_rng(5).standard_normal(int(fs * duration))
    index = bands.bands_covering(0.25, 200.0)
    power = filterbank.spectral_power(a, fs, index)
    band_route = evaluate.band_metrics(bands.exact_centre(index), power, "acceleration")
    filtered = levels.rms(weighting.apply(a, fs, name))
    assert 20 * np.log10(band_route["weighted_rms"][name] / filtered) == pytest.approx(0.0, abs=0.1)
