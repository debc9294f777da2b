"""``railvib assess`` on generated CSV files: metrics of known signals, bad-file classes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from app.assess import main
from solver.metrics import weighting

FS = 1000.0
ROOT = Path(__file__).resolve().parents[1]


def _write(path: Path, header: str, rows: list[str]) -> Path:
    path.write_text(header + "\n" + "\n".join(rows) + "\n")
    return path


def _signal_csv(path: Path, columns: dict[str, np.ndarray], with_time: bool = True) -> Path:
    n = len(next(iter(columns.values())))
    data = [np.arange(n) / FS] if with_time else []
    data += list(columns.values())
    header = ",".join((["time"] if with_time else []) + list(columns))
    np.savetxt(path, np.column_stack(data), delimiter=",", header=header, comments="", fmt="%.12g")
    return path


def _run(args: list[str], capsys) -> tuple[int, str, str]:
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_good_velocity_file(tmp_path, capsys):
    """A 10 Hz velocity sine of 1 mm/s amplitude over 20 s (whole periods), plus a second
    column at half amplitude. Closed forms: r.m.s. A/sqrt 2; VdB = 20 lg(rms / 2.54e-8)
    (FTA 2018); KB_Fmax = A |H_KB| / sqrt 2 sqrt(1 + 1/sqrt(1 + (4 pi f 0.125)^2)) mm/s
    (DIN 4150-2, see test_metrics_levels); VLz = 20 lg(2 pi f rms / 1e-6) + G (GB 10070:
    G the ISO 2631-1:1985 z-weighted gain of the band filters at 10 Hz, -2 dB in its own
    band plus the neighbours' skirts, see test_metrics_levels), its Wk variant with |Wk(f)|;
    10 Hz band level = 20 lg(rms / 1e-9) (re 1e-9 m/s). Tolerances: 1e-6 for exact
    statistics; 0.1 % for KB (digital filter); 0.05 dB for the weighted level (filter
    start-up over 20 s) and 0.1 dB for the band level (filter-bank tone accuracy)."""
    a, f = 1e-3, 10.0
    t = np.arange(int(20 * FS)) / FS
    v = a * np.sin(2 * np.pi * f * t)
    csv_path = _signal_csv(tmp_path / "v.csv", {"ch1": v, "half": v / 2})
    out_path = tmp_path / "out.json"
    code, out, err = _run([csv_path, "--quantity", "velocity", "-o", out_path], capsys)
    assert code == 0, err
    assert "kb_fmax" in out and "ch1" in out and "half" in out
    doc = json.loads(out_path.read_text())
    assert set(doc) == {"ch1", "half"}
    m = doc["ch1"]
    for key in ("rms", "peak", "crest_factor", "weighted_rms", "mtvv", "vdv", "kb_fmax",
                "vlz_dB", "vlz_max_dB", "vlz_wk_dB", "vlz_wk_max_dB", "vdb", "vdb_max",
                "third_octave"):  # fmt: skip
        assert key in m, key
    assert set(m["weighted_rms"]) == {"Wk", "Wd", "Wb", "Wm"} == set(m["mtvv"])
    assert set(m["vdv"]) == {"Wb", "Wd"}
    rms = a / np.sqrt(2)
    assert m["rms"] == pytest.approx(rms, rel=1e-6)
    assert m["crest_factor"] == pytest.approx(np.sqrt(2), rel=1e-3)
    assert m["vdb"] == pytest.approx(20 * np.log10(rms / 2.54e-8), abs=1e-4)
    h = 1 / np.sqrt(1 + (5.6 / f) ** 2)
    kb = 1e3 * rms * h * np.sqrt(1 + 1 / np.sqrt(1 + (4 * np.pi * f * 0.125) ** 2))
    assert m["kb_fmax"] == pytest.approx(kb, rel=1e-3)
    wk = float(weighting.factor("Wk", f))
    from tests.test_metrics_levels import _filter_bank_z_gain_dB

    vlz_z = 20 * np.log10(2 * np.pi * f * rms / 1e-6) + _filter_bank_z_gain_dB(f, FS)
    assert m["vlz_dB"] == pytest.approx(vlz_z, abs=0.05)
    assert m["vlz_max_dB"] == pytest.approx(vlz_z, abs=0.05)
    assert m["vlz_wk_dB"] == pytest.approx(20 * np.log10(2 * np.pi * f * rms * wk / 1e-6), abs=0.05)
    spec = m["third_octave"]
    assert spec["reference"] == "1e-09 m/s"
    k = spec["centre_Hz"].index(10.0)
    assert spec["level_dB"][k] == pytest.approx(20 * np.log10(rms / 1e-9), abs=0.1)
    assert doc["half"]["vdb"] == pytest.approx(m["vdb"] - 20 * np.log10(2), abs=1e-6)


def test_acceleration_file_weighted_values(tmp_path, capsys):
    """An 8 Hz acceleration sine A = 0.5 m/s^2 over 30 s: weighted r.m.s.
    |W(8 Hz)| A / sqrt 2 for Wk, Wd, Wb, Wm (ISO 2631-1 6.1 with the Annex A weighting),
    VDV(Wb) = |Wb(8)| A (3T/8)^(1/4) (ISO 2631-1 6.3.2). Tolerance 0.3 %: the weighting
    filters' start-up transient (0.4 Hz band limit, decaying as exp(-1.8 t))."""
    a, f, duration = 0.5, 8.0, 30.0
    x = a * np.sin(2 * np.pi * f * np.arange(int(duration * FS)) / FS)
    csv_path = _signal_csv(tmp_path / "a.csv", {"acc": x})
    out_path = tmp_path / "a.json"
    code, _, err = _run([csv_path, "--quantity", "acceleration", "-o", out_path], capsys)
    assert code == 0, err
    m = json.loads(out_path.read_text())["acc"]
    for w in ("Wk", "Wd", "Wb", "Wm"):
        want = float(weighting.factor(w, f)) * a / np.sqrt(2)
        assert m["weighted_rms"][w] == pytest.approx(want, rel=3e-3), w
    want = float(weighting.factor("Wb", f)) * a * (3 * duration / 8) ** 0.25
    assert m["vdv"]["Wb"] == pytest.approx(want, rel=3e-3)


def test_displacement_file_is_converted(tmp_path, capsys):
    """Displacement D sin(w t) at 20 Hz: velocity amplitude w D, so VdB =
    20 lg(w D / sqrt 2 / 2.54e-8); the frequency-domain conversion is exact for whole
    periods away from the record's ends (1e-3 dB allows the ends' share)."""
    d, f = 1e-6, 20.0
    t = np.arange(int(10 * FS)) / FS
    csv_path = _signal_csv(tmp_path / "d.csv", {"disp": d * np.sin(2 * np.pi * f * t)})
    out_path = tmp_path / "d.json"
    code, _, err = _run([csv_path, "--quantity", "displacement", "-o", out_path], capsys)
    assert code == 0, err
    m = json.loads(out_path.read_text())["disp"]
    want = 20 * np.log10(2 * np.pi * f * d / np.sqrt(2) / 2.54e-8)
    assert m["vdb"] == pytest.approx(want, abs=1e-3)
    assert m["third_octave"]["reference"] == "1e-12 m"


def test_sample_rate_option(tmp_path, capsys):
    """--sample-rate without a time column reads every column as a signal; with a time
    column it replaces it (the time values are ignored), so a file written at 1 kHz read
    as 500 Hz halves the tone's frequency: the 10 Hz band holds it at 1 kHz, the 5 Hz band
    at 500 Hz."""
    v = 1e-3 * np.sin(2 * np.pi * 10.0 * np.arange(int(20 * FS)) / FS)
    bare = _signal_csv(tmp_path / "bare.csv", {"v": v}, with_time=False)
    out = tmp_path / "bare.json"
    assert (
        _run([bare, "--quantity", "velocity", "--sample-rate", "1000", "-o", out], capsys)[0] == 0
    )
    spec = json.loads(out.read_text())["v"]["third_octave"]
    assert spec["centre_Hz"][int(np.argmax(spec["level_dB"]))] == 10.0
    timed = _signal_csv(tmp_path / "timed.csv", {"v": v})
    out = tmp_path / "timed.json"
    assert (
        _run([timed, "--quantity", "velocity", "--sample-rate", "500", "-o", out], capsys)[0] == 0
    )
    doc = json.loads(out.read_text())
    assert set(doc) == {"v"}
    spec = doc["v"]["third_octave"]
    assert spec["centre_Hz"][int(np.argmax(spec["level_dB"]))] == 5.0
    assert _run([bare, "--quantity", "velocity", "--sample-rate", "-3"], capsys)[0] == 2


def _good_rows(n: int = 40) -> list[str]:
    return [f"{i / FS:.6f},{np.sin(i / 5):.6f}" for i in range(n)]


@pytest.mark.parametrize(
    ("name", "content", "line"),
    [
        ("empty", "", 1),
        ("header_only", "time,v\n", 2),
        ("missing_column", None, 6),
        ("non_numeric", None, 8),
        ("nan", None, 4),
        ("non_uniform", None, 12),
        ("not_increasing", None, 10),
        ("no_time_column", None, 1),
        ("too_short", "time,v\n0,1\n0.001,2\n0.002,3\n", 4),
    ],
)
def test_bad_files_exit_2_naming_the_line(tmp_path, capsys, name, content, line):
    """Each bad-file class exits 2 and the message names the offending line (header is
    line 1, the first sample line 2)."""
    rows = _good_rows()
    if content is None:
        if name == "missing_column":
            rows[4] = rows[4].split(",")[0]
        elif name == "non_numeric":
            rows[6] = rows[6].split(",")[0] + ",abc"
        elif name == "nan":
            rows[2] = rows[2].split(",")[0] + ",nan"
        elif name == "non_uniform":
            rows[10] = f"{10.5 / FS:.6f}," + rows[10].split(",")[1]
        elif name == "not_increasing":
            rows[8] = rows[7]
        content = ("x,v" if name == "no_time_column" else "time,v") + "\n" + "\n".join(rows)
    path = tmp_path / f"{name}.csv"
    path.write_text(content)
    code, _, err = _run([path, "--quantity", "velocity"], capsys)
    assert code == 2, err
    assert f"line {line}" in err, err


def test_quoted_numbers_and_blank_lines_are_read(tmp_path, capsys):
    """CSV quoting ("0.001") and blank lines are legal; line numbers still count them: a
    bad cell after a blank line is reported at its physical line."""
    rows = [f'"{i / FS:.6f}","{np.sin(i / 5):.6f}"' for i in range(40)]
    good = _write(tmp_path / "q.csv", "time,v", rows[:10] + [""] + rows[10:])
    out = tmp_path / "q.json"
    assert _run([good, "--quantity", "velocity", "-o", out], capsys)[0] == 0
    assert json.loads(out.read_text())["v"]["samples"] == 40
    rows[20] = rows[20].split(",")[0] + ",oops"
    bad = _write(tmp_path / "qb.csv", "time,v", rows[:10] + [""] + rows[10:])
    code, _, err = _run([bad, "--quantity", "velocity"], capsys)
    assert code == 2 and "line 23" in err, err


def test_missing_file_and_bad_arguments_exit_2(tmp_path, capsys):
    assert _run([tmp_path / "nope.csv", "--quantity", "velocity"], capsys)[0] == 2
    good = _write(tmp_path / "g.csv", "time,v", _good_rows())
    assert _run([good, "--quantity", "jerk"], capsys)[0] == 2


def test_other_failure_exits_1(tmp_path, capsys):
    """Writing the output into a directory that does not exist is not a bad input file."""
    good = _write(tmp_path / "g.csv", "time,v", _good_rows(2000))
    code, _, err = _run([good, "--quantity", "velocity", "-o", tmp_path / "no" / "o.json"], capsys)
    assert code == 1 and "error" in err


def test_subprocess(tmp_path, capsys):
    """``python -m app.assess`` as a user runs it: 2 on a bad file, the process's exit
    status being main's (its 0 and the table on success, in this process: one
    interpreter start, ~0.7 s of CPU, fewer)."""
    good = _write(tmp_path / "g.csv", "time,v", _good_rows(2000))
    code, out, err = _run([good, "--quantity", "velocity"], capsys)
    assert code == 0, err
    assert "vdb_max" in out
    bad = _write(tmp_path / "b.csv", "time,v", ["0,1", "0.001,x"])
    run = subprocess.run(
        [sys.executable, "-m", "app.assess", str(bad), "--quantity", "velocity"],
        capture_output=True, text=True, cwd=ROOT, timeout=300,
    )  # fmt: skip
    assert run.returncode == 2 and "line 3" in run.stderr


def test_time_column_is_named_not_guessed(tmp_path, capsys):
    """Issue 15: a column whose name merely starts with "t" (``temperature``,
    ``track_acc``) is a signal, not time. The time column is ``time`` unless
    ``--time-column`` names another, in any position; without it (and no --sample-rate)
    the error names the option and the columns the file has."""
    n = 200
    t = np.arange(n) / FS
    v = 1e-3 * np.sin(2 * np.pi * 50.0 * t)
    path = tmp_path / "mixed.csv"
    np.savetxt(path, np.column_stack([np.full(n, 21.5), t, v]), delimiter=",",
               header="temperature,time,track_acc", comments="", fmt="%.12g")  # fmt: skip
    out = tmp_path / "mixed.json"
    code, _, err = _run([path, "--quantity", "velocity", "-o", out], capsys)
    assert code == 0, err
    doc = json.loads(out.read_text())
    assert set(doc) == {"temperature", "track_acc"}
    assert doc["track_acc"]["sample_rate_Hz"] == pytest.approx(FS, rel=1e-9)
    renamed = tmp_path / "renamed.csv"
    renamed.write_text(path.read_text().replace("temperature,time,", "temperature,t_s,", 1))
    code, _, err = _run([renamed, "--quantity", "velocity"], capsys)
    assert code == 2 and "--time-column" in err and "'t_s'" in err, err
    code, _, err = _run([renamed, "--quantity", "velocity", "--time-column", "t_s"], capsys)
    assert code == 0, err
