"""Issue 14: a result as HDF5, MATLAB and Parquet (bit-exact against the JSON series),
figures of the stated size, the XLSX writer, examples, validation and metrics.

The job's series are made here (every kind and shape the solver writes: complex spectra
over one, two and three axes, band spectra with a reference, time histories, a real
spectrum) and stored through ``app.storage`` as the worker stores them; the API reads
them back as for a job the solver ran.
"""

from __future__ import annotations

import io
import json
import re
import struct

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.api import create_app
from app.config import get_settings
from app.db import migrate, session_scope
from app.documents import series_parts
from app.storage import create_job, write_result
from solver.result import Axis, Series
from tests.conftest import SCENARIOS, load_si

RNG = np.random.default_rng(14)


def _series() -> list[Series]:
    f = np.arange(2.0, 300.0, 0.5)
    x = np.linspace(0.0, 5.0, 7)
    t = np.arange(4000) / 5e3
    bands = np.array([4.0, 5.0, 6.3, 8.0, 10.0, 12.5, 16.0, 20.0, 25.0, 31.5, 40.0, 50.0])
    cplx = lambda *shape: RNG.normal(size=shape) * 1e-9 + 1j * RNG.normal(size=shape) * 1e-9  # noqa: E731
    fa, xa, wa = (
        Axis("frequency", "Hz", f),
        Axis("distance", "m", x),
        Axis("wheel", "1", np.arange(3.0)),
    )
    return [
        Series("track.receptance", "spectrum", "receptance", "m/N", (fa,), cplx(f.size)),
        Series("wheel.receptance", "spectrum", "receptance", "m/N", (fa,), cplx(f.size)),
        Series("track.transfer_receptance", "spectrum", "receptance", "m/N", (fa, xa),
               cplx(f.size, x.size)),
        Series("vehicle.receptance_matrix", "spectrum", "receptance", "m/N", (fa, wa, wa),
               cplx(f.size, 3, 3)),
        Series("contact_force.psd", "spectrum", "force_psd", "N^2/Hz", (fa,),
               RNG.random(f.size) * 1e3),
        Series("contact_force.third_octave", "band_spectrum", "force", "dB",
               (Axis("frequency", "Hz", bands),), RNG.random(bands.size) * 60, reference="1 N"),
        Series("receiver.ground_8m.third_octave", "band_spectrum", "velocity", "dB",
               (Axis("frequency", "Hz", bands),), 40 + RNG.random(bands.size) * 50,
               reference="1e-09 m/s"),
        Series("contact_force.time", "time_history", "force", "N", (Axis("time", "s", t),),
               5e4 + RNG.normal(size=t.size) * 3e3, sample_rate=5e3),
    ]  # fmt: skip


SUMMARY = {
    "p2_frequency_Hz": 97.5,
    "contact_force_max_N": 63975.63652723229,
    "loss_of_contact": False,
    "track_foundation": "rigid",
    "assessment.ground_8m.fta_2018.limit": 72.0,
    "assessment.ground_8m.fta_2018.margin_dB": -3.25,
    "assessment.ground_8m.fta_2018.pass": False,
}


@pytest.fixture(scope="module")
def settings(tmp_path_factory):
    """The module's own database and figure cache: the default data directory is shared
    by the suite's xdist processes (their tests' jobs would appear in its metrics).
    Figures drawn in the API's threads (plot_workers 0): each request draws the figure
    it asks for; the pool of processes and its drawing of a job's other series are
    tests/test_figure_pool.py's (two spawned processes importing matplotlib, and ~12
    figures no test here reads, ~5 s of CPU)."""
    data_dir = tmp_path_factory.mktemp("results-formats")
    return get_settings().model_copy(update={"plot_workers": 0, "data_dir": data_dir})


@pytest.fixture(scope="module")
def job(settings):
    """(client, job id, the series as stored) of a succeeded job."""
    migrate(settings.sqlalchemy_url)
    scenario = load_si("tram_slab_soft_ground")
    scenario["assessment"] = {
        "receivers": ["ground_8m"],
        "criteria": [
            {"standard": "fta_2018", "land_use_category": 2, "event_frequency": "frequent"}
        ],
    }
    parts = [series_parts(s) for s in _series()]
    with session_scope(settings.sqlalchemy_url) as db:
        row = create_job(db=db, scenario_si=scenario)
        write_result(
            db=db, job=row, summary=SUMMARY, series=parts, solver_version="0.1.0",
            solver_seconds=1.25, warnings=["a test warning"],
        )  # fmt: skip
        job_id = row.id
    with TestClient(create_app(settings, sweep=False)) as client:
        yield client, job_id, parts


def _json_values(s: dict) -> np.ndarray:
    if "real" in s:
        return np.asarray(s["real"]) + 1j * np.asarray(s["imag"])
    return np.asarray(s["values"])


def _json_axes(s: dict) -> list[np.ndarray]:
    return [np.asarray(a["values"]) for a in ([s["axis"]] if "axis" in s else s["axes"])]


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal bit for bit: same dtype kind, shape and every value."""
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def test_hdf5_round_trip_is_bit_exact_with_units_and_references(job):
    import h5py

    client, job_id, _ = job
    doc = client.get(f"/v1/jobs/{job_id}/result").json()
    r = client.get(f"/v1/jobs/{job_id}/result", params={"format": "hdf5"})
    assert r.status_code == 200 and r.headers["content-type"] == "application/x-hdf5"
    with h5py.File(io.BytesIO(r.content), "r") as f:
        assert json.loads(f.attrs["scenario"]) == doc["scenario"]
        assert json.loads(f.attrs["warnings"]) == ["a test warning"]
        assert f["summary"].attrs["p2_frequency_Hz"] == 97.5
        assert bool(f["summary"].attrs["loss_of_contact"]) is False
        assert set(f["series"]) == {s["name"] for s in doc["series"]}
        for s in doc["series"]:
            ds = f["series"][s["name"]]
            assert _same(ds[()], _json_values(s)), s["name"]
            assert ds.attrs["unit"] == s["unit"] and ds.attrs["kind"] == s["kind"]
            assert ds.attrs.get("reference") == s.get("reference")
            for dim, axis in zip(ds.dims, _json_axes(s), strict=True):
                assert _same(dim[0][()], axis)
                assert dim[0].attrs["unit"] in ("Hz", "m", "s", "1")


def test_mat_round_trip_is_bit_exact(job):
    from scipy.io import loadmat

    client, job_id, _ = job
    doc = client.get(f"/v1/jobs/{job_id}/result").json()
    r = client.get(f"/v1/jobs/{job_id}/result", params={"format": "mat"})
    assert r.status_code == 200
    mat = loadmat(io.BytesIO(r.content), simplify_cells=True)
    by_name = {v["name"]: v for v in mat["series"].values()}
    assert set(by_name) == {s["name"] for s in doc["series"]}
    assert "track_receptance" in mat["series"]
    for s in doc["series"]:
        m = by_name[s["name"]]
        assert _same(np.asarray(m["values"]).reshape(_json_values(s).shape), _json_values(s))
        for i, axis in enumerate(_json_axes(s), start=1):
            assert _same(np.asarray(m[f"axis{i}"], dtype=float).ravel(), axis)
        reference = m["reference"] if isinstance(m["reference"], str) else ""  # '' loads as []
        assert m["unit"] == s["unit"] and reference == (s.get("reference") or "")
    assert mat["summary"]["p2_frequency_Hz"] == 97.5
    assert json.loads(mat["scenario_json"]) == doc["scenario"]


def test_parquet_series_round_trip_is_bit_exact(job):
    import pyarrow.parquet as pq

    client, job_id, _ = job
    from app.formats import axis_labels

    for name in (
        "track.transfer_receptance",
        "vehicle.receptance_matrix",
        "contact_force.third_octave",
    ):
        s = client.get(f"/v1/jobs/{job_id}/series/{name}").json()
        r = client.get(f"/v1/jobs/{job_id}/series/{name}", params={"format": "parquet"})
        assert r.status_code == 200
        table = pq.read_table(io.BytesIO(r.content))
        meta = json.loads(table.schema.metadata[b"railvib"])
        assert meta["unit"] == s["unit"] and meta["shape"] == list(_json_values(s).shape)
        values = _json_values(s)
        if np.iscomplexobj(values):
            got = table["real"].to_numpy() + 1j * table["imag"].to_numpy()
        else:
            got = table["value"].to_numpy()
        assert _same(got.reshape(values.shape), values)
        grids = np.meshgrid(*_json_axes(s), indexing="ij")
        for label, g in zip(axis_labels(meta), grids, strict=True):
            assert _same(table[label].to_numpy(), g.ravel())


def _png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


def _svg_size(data: bytes) -> tuple[str, str]:
    head = re.search(rb"<svg[^>]*>", data).group(0).decode()
    return re.search(r'width="([^"]+)"', head).group(1), re.search(r'height="([^"]+)"', head).group(
        1
    )


@pytest.mark.parametrize(
    ("name", "fmt"),
    [("track.receptance", "png"), ("vehicle.receptance_matrix", "svg"),
     ("receiver.ground_8m.third_octave", "png"), ("contact_force.time", "svg"),
     ("contact_force.psd", "png")],
)  # fmt: skip
def test_plot_endpoints_return_images_of_the_stated_size(job, name, fmt):
    client, job_id, _ = job
    if fmt == "png":
        r = client.get(f"/v1/jobs/{job_id}/plots/{name}.png", params={"width": 640, "height": 400})
        assert r.status_code == 200 and r.headers["content-type"] == "image/png"
        assert _png_size(r.content) == (640, 400)
    else:
        r = client.get(f"/v1/jobs/{job_id}/plots/{name}.svg")
        assert r.status_code == 200 and r.headers["content-type"].startswith("image/svg+xml")
        assert _svg_size(r.content) == ("900px", "600px")
        assert b"<path" in r.content


def test_summary_figure_is_one_a4_page_and_cached(job, settings):
    from app.plot_cache import cache_dir

    client, job_id, _ = job
    size = {"width": 620, "height": 877}
    first = client.get(f"/v1/jobs/{job_id}/plots/summary.png", params=size)
    assert first.status_code == 200 and _png_size(first.content) == (620, 877)
    cached = list((cache_dir(settings) / job_id).glob("*.620x877.summary.png"))
    assert len(cached) == 1
    again = client.get(f"/v1/jobs/{job_id}/plots/summary.png", params=size)
    assert again.content == first.content
    listing = client.get(f"/v1/jobs/{job_id}/plots").json()
    assert listing["names"][0] == "summary" and "track.receptance" in listing["names"]


def test_plot_errors_are_problems_not_500(job, settings):
    client, job_id, _ = job
    assert client.get(f"/v1/jobs/{job_id}/plots/nope.png").status_code == 404
    assert client.get(f"/v1/jobs/{job_id}/plots/track.receptance.gif").status_code == 404
    assert (
        client.get("/v1/jobs/00000000-0000-0000-0000-000000000000/plots/x.png").status_code == 404
    )
    r = client.get(f"/v1/jobs/{job_id}/plots/track.receptance.png", params={"width": 10})
    assert r.status_code == 422
    with session_scope(settings.sqlalchemy_url) as db:
        queued = create_job(db=db, scenario_si=load_si("tram_slab_soft_ground")).id
    assert client.get(f"/v1/jobs/{queued}/plots/summary.png").status_code == 409
    assert client.get(f"/v1/jobs/{queued}/result", params={"format": "hdf5"}).status_code == 409


def test_criterion_line_is_the_fta_limit_in_the_bars_reference():
    """72 VdB re 1 micro-inch/s = 72 + 20 log10(25.4e-9 / 1e-9) = 100.10 dB re 1e-9 m/s."""
    from app.plots import criterion_line

    meta = {"name": "receiver.r.third_octave", "quantity": "velocity", "reference": "1e-09 m/s"}
    values = np.array([80.0, 95.0, 90.0])
    summary = {"assessment.r.fta_2018.limit": 72.0, "assessment.r.fta_2018.margin_dB": 1.5}
    scenario = {"assessment": {"criteria": [{"standard": "fta_2018"}]}}
    line = criterion_line(meta, values, summary, scenario)
    assert line["level_dB"] == pytest.approx(72.0 + 20 * np.log10(25.4), abs=1e-12)
    assert line["level_dB"] == pytest.approx(100.0966, abs=1e-4)
    assert line["band_margin_dB"] == pytest.approx(line["level_dB"] - 95.0)
    assert line["overall_margin_dB"] == 1.5
    assert criterion_line(meta | {"quantity": "displacement"}, values, summary, scenario) is None


def test_rows_xlsx_keeps_types_and_the_union_of_columns():
    from openpyxl import load_workbook

    from app.formats import rows_xlsx

    rows = [
        {"member": 0, "speed": 13.9, "p2_frequency_Hz": 97.5, "loss_of_contact": False},
        {"member": 1, "speed": 20.0, "p2_frequency_Hz": None, "note": "failed: x"},
        {"member": 2, "speed": np.float64(25.0), "bands": [1, 2]},
    ]
    ws = load_workbook(io.BytesIO(rows_xlsx(rows))).active
    table = [list(r) for r in ws.iter_rows(values_only=True)]
    assert table[0] == ["member", "speed", "p2_frequency_Hz", "loss_of_contact", "note", "bands"]
    assert table[1] == [0, 13.9, 97.5, False, None, None]
    assert table[2] == [1, 20.0, None, None, "failed: x", None]
    assert table[3] == [2, 25.0, None, None, None, "[1, 2]"]
    assert ws.freeze_panes == "A2" and ws.auto_filter.ref == "A1:F4"
    assert rows_xlsx([])  # an empty batch is still a workbook


def test_examples_are_the_shared_scenarios_and_validate(job):
    from app.routes.results import EXAMPLES_DIR

    client, _, _ = job
    shared = sorted(p.name for p in SCENARIOS.glob("*.json"))
    assert sorted(p.name for p in EXAMPLES_DIR.glob("*.json")) == shared
    for name in shared:
        assert (EXAMPLES_DIR / name).read_bytes() == (SCENARIOS / name).read_bytes(), name
    items = client.get("/v1/examples").json()["items"]
    assert len(items) == len(shared)
    doc = client.get(f"/v1/examples/{items[0]['id']}").json()
    assert client.post("/v1/validate", json=doc).json()["valid"] is True
    doc["vehicle"]["wheelset_mass"] = -1
    r = client.post("/v1/validate", json=doc)
    assert r.status_code == 422
    assert "vehicle.wheelset_mass" in {e["field"] for e in r.json()["errors"]}
    assert client.get("/v1/examples/nope").status_code == 404


def test_metrics_give_latency_job_counts_queue_and_solver_seconds(job):
    client, job_id, _ = job
    client.get(f"/v1/jobs/{job_id}")
    text = client.get("/metrics").text
    assert (
        'railvib_http_request_duration_seconds_count{method="GET",route="/v1/jobs/{job_id}"' in text
    )
    succeeded = re.search(r'^railvib_jobs\{status="succeeded"\} (\S+)$', text, re.M)
    assert succeeded and float(succeeded.group(1)) >= 1
    assert re.search(r'^railvib_jobs\{status="queued"\} ', text, re.M)
    solver = (
        r'^railvib_solver_seconds_count\{track_model="slab_on_ground",'
        r'vehicle_model="wheelset"\} (\S+)'
    )
    count = re.search(solver, text, re.M)
    assert count and float(count.group(1)) >= 1
    assert "railvib_broker_up" in text
    again = client.get("/metrics").text  # the second scrape adds no job twice
    assert re.search(solver, again, re.M).group(1) == count.group(1)


def test_json_log_lines_carry_the_job_id():
    import logging

    from app.observability import JOB_ID, configure_logging

    root = logging.getLogger()
    saved = root.handlers[:], root.level
    try:
        configure_logging("json", "INFO")
        stream = io.StringIO()
        root.handlers[0].stream = stream
        token = JOB_ID.set("job-123")
        logging.getLogger("solver").warning("truncation not converged at %s Hz", 250)
        JOB_ID.reset(token)
        logging.getLogger("app").info("no job here")
    finally:
        root.handlers, _ = saved[0], root.setLevel(saved[1])
    first, second = (json.loads(line) for line in stream.getvalue().splitlines())
    assert first["job_id"] == "job-123" and first["level"] == "WARNING"
    assert first["message"] == "truncation not converged at 250 Hz" and first["logger"] == "solver"
    assert second["job_id"] is None


def test_railvib_plot_writes_every_series_and_the_summary(tmp_path):
    from app.cli import main
    from app.documents import result_document

    doc = result_document(
        load_si("tram_slab_soft_ground"), SUMMARY, [series_parts(s) for s in _series()]
    )
    path = tmp_path / "result.json"
    path.write_text(json.dumps(doc))
    out = tmp_path / "figures"
    assert main(["plot", str(path), "-o", str(out), "--width", "500", "--height", "300"]) == 0
    names = [s["name"] for s in doc["series"]]
    for name in names:
        assert _png_size((out / f"{name}.png").read_bytes()) == (500, 300)
    assert _png_size((out / "summary.png").read_bytes()) == (1240, 1754)
    assert len(list(out.iterdir())) == len(names) + 1
    svg = tmp_path / "svg"
    argv = ["plot", str(path), "-o", str(svg), "--format", "svg", "--series", "track.receptance"]
    assert main(argv) == 0
    assert [p.name for p in svg.iterdir()] == ["track.receptance.svg"]
    assert _svg_size((svg / "track.receptance.svg").read_bytes()) == ("900px", "600px")
    assert main(["plot", str(tmp_path / "missing.json"), "-o", str(out)]) == 2
    (tmp_path / "bad.json").write_text('{"series": 3}')
    assert main(["plot", str(tmp_path / "bad.json"), "-o", str(out)]) == 2


def test_deleting_a_job_drops_its_cached_figures(job, settings):
    from app.plot_cache import cache_dir

    client, _, _ = job
    with session_scope(settings.sqlalchemy_url) as db:
        row = create_job(db=db, scenario_si=load_si("tram_slab_soft_ground"))
        write_result(
            db=db, job=row, summary={}, series=[series_parts(_series()[0])],
            solver_version="0.1.0", solver_seconds=0.1,
        )  # fmt: skip
        job_id = row.id
    assert client.get(f"/v1/jobs/{job_id}/plots/track.receptance.png").status_code == 200
    assert (cache_dir(settings) / job_id).is_dir()
    assert client.delete(f"/v1/jobs/{job_id}").status_code == 204
    assert not (cache_dir(settings) / job_id).exists()
    assert client.get(f"/v1/jobs/{job_id}/plots/track.receptance.png").status_code == 404
