"""Result storage round trips, on the embedded SQLite and on the real PostgreSQL."""

from __future__ import annotations

import io
import json
import uuid

import numpy as np
import pytest

from app.db import Job, SeriesRow, migrate, session_scope
from app.documents import result_document, series_csv, series_json, series_npy, series_parts
from app.storage import create_job, get_job, list_jobs, load_series, write_result
from solver.result import Axis, Series
from tests.conftest import load_si


def _series() -> list[Series]:
    rng = np.random.default_rng(3)
    f = np.linspace(1.0, 100.0, 37)
    d = np.linspace(0.0, 5.0, 4)
    complex_values = rng.normal(size=37) + 1j * rng.normal(size=37)
    return [
        Series("a.complex", "spectrum", "receptance", "m/N", (Axis("frequency", "Hz", f),),
               complex_values * 1e-9),
        Series("b.real", "time_history", "force", "N", (Axis("time", "s", f / 1e3),),
               rng.normal(size=37) * 1e5 + 1.0 / 3.0, sample_rate=1e3),
        Series("c.two_axes", "spectrum", "receptance", "m/N",
               (Axis("frequency", "Hz", f), Axis("distance", "m", d)),
               rng.normal(size=(37, 4)) + 1j * rng.normal(size=(37, 4))),
        Series("d.band", "band_spectrum", "force", "dB", (Axis("frequency", "Hz", f),),
               rng.normal(size=37), reference="1 N"),
    ]  # fmt: skip


@pytest.fixture(params=["sqlite", "postgres"])
def db_url(request):
    url = request.getfixturevalue(f"{request.param}_url")
    migrate(url)
    return url


def _store(url: str, series: list[Series]) -> str:
    parts = [series_parts(s) for s in series]
    with session_scope(url) as db:
        job = create_job(db=db, scenario_si=load_si("ballasted_two_layer_continuous"))
        job.status = "running"
        write_result(db=db, job=job, summary={"x": 1.5, "flag": True}, series=parts,
                     solver_version="t", solver_seconds=0.1)  # fmt: skip
        return job.id


def test_arrays_come_back_bit_exact(db_url):
    series = _series()
    job_id = _store(db_url, series)
    with session_scope(db_url) as db:
        stored = load_series(db=db, job_id=job_id)
        job = get_job(db=db, job_id=job_id)
        assert job.status == "succeeded" and job.summary == {"x": 1.5, "flag": True}
    assert [m["name"] for m, _, _ in stored] == [s.name for s in series]
    for (meta, values, axes), s in zip(stored, series, strict=True):
        assert values.dtype == np.asarray(s.values).dtype
        assert np.array_equal(values, s.values)  # bit-exact, not approximately
        for a, b in zip(axes, s.axes, strict=True):
            assert np.array_equal(a, b.values)
        assert meta["reference"] == s.reference


def test_csv_and_npy_equal_the_stored_arrays(db_url):
    series = _series()
    job_id = _store(db_url, series)
    with session_scope(db_url) as db:
        stored = load_series(db=db, job_id=job_id)
    for meta, values, axes in stored:
        npy = np.load(io.BytesIO(series_npy(values)), allow_pickle=False)
        assert np.array_equal(npy, values)
        table = np.loadtxt(io.StringIO(series_csv(meta, values, axes)), delimiter=",",
                           skiprows=1, ndmin=2)  # fmt: skip
        n_axes = len(axes)
        if meta["complex"]:
            back = table[:, n_axes] + 1j * table[:, n_axes + 1]
        else:
            back = table[:, n_axes]
        assert np.array_equal(back, values.ravel())  # repr() of floats round-trips exactly
        grid = np.meshgrid(*axes, indexing="ij")
        for i, g in enumerate(grid):
            assert np.array_equal(table[:, i], g.ravel())


def test_writing_a_result_twice_leaves_one_set(db_url):
    series = _series()
    job_id = _store(db_url, series)
    parts = [series_parts(s) for s in series]
    with session_scope(db_url) as db:
        job = get_job(db=db, job_id=job_id)
        write_result(db=db, job=job, summary={}, series=parts, solver_version="t",
                     solver_seconds=0.2)  # fmt: skip
    with session_scope(db_url) as db:
        n = db.query(SeriesRow).filter(SeriesRow.job_id == job_id).count()
        assert n == len(series)
        assert db.query(Job).count() == 1


def test_series_json_shape_follows_contract():
    s = _series()
    one = series_json(*series_parts(s[0]))
    assert set(one) >= {"name", "kind", "quantity", "unit", "axis", "real", "imag"}
    two = series_json(*series_parts(s[2]))
    assert "axes" in two and len(two["real"]) == 37 and len(two["real"][0]) == 4
    band = series_json(*series_parts(s[3]))
    assert band["reference"] == "1 N" and "values" in band


def test_non_finite_series_is_refused():
    from solver.errors import SolverError

    bad = Series("x", "spectrum", "receptance", "m/N", (Axis("frequency", "Hz", [1.0, 2.0]),),
                 np.array([1.0, np.nan]))  # fmt: skip
    with pytest.raises(SolverError, match="non-finite"):
        series_parts(bad)


def test_result_document_top_level():
    doc = result_document({"name": "n"}, {"a": np.float64(2.0)}, [series_parts(_series()[1])])
    assert doc["schema_version"] == 1 and doc["summary"] == {"a": 2.0}
    assert isinstance(doc["solver_version"], str)


def test_result_json_of_arrays_is_the_json_of_lists():
    # the CLI leaves float64 series as numpy arrays for orjson (issue 11: the lists of a
    # 2 x 10^5-step run cost ~0.1 s); the text must be the lists' byte for byte, for
    # complex, two-axis, band, extreme and non-contiguous values too
    from app.cli import result_json

    extreme = np.array([5e-324, 1e-320, -0.0, 0.0, 1.0, 1e16, 1e22, 123456789.0, 1.0 / 3.0])
    series = [*_series(),
              Series("e.extreme", "time_history", "force", "N",
                     (Axis("time", "s", np.arange(9.0)),), extreme, sample_rate=1.0),
              Series("f.strided", "time_history", "force", "N",
                     (Axis("time", "s", np.arange(5.0)),), np.arange(10.0)[::2] / 7.0,
                     sample_rate=1.0)]  # fmt: skip
    parts = [series_parts(s) for s in series]
    lists = result_document({"name": "n"}, {"a": 1.5}, parts)
    arrays = result_document({"name": "n"}, {"a": 1.5}, parts, arrays=True)
    assert isinstance(arrays["series"][1]["values"], np.ndarray)
    assert result_json(arrays) == result_json(lists)
    assert json.loads(result_json(arrays))["series"][4]["values"] == extreme.tolist()


def test_listing_count_is_exact_below_its_cap_and_a_lower_bound_past_it(db_url):
    # issue 13: the exact count of 10^5 jobs was the listing's cost; it stops at a cap
    tenant = f"cap-{uuid.uuid4().hex[:8]}"
    with session_scope(db_url) as db:
        for i in range(5):
            job = create_job(db=db, scenario_si=load_si("ballasted_two_layer_continuous"))
            job.tenant, job.status = tenant, ("failed" if i < 2 else "queued")
    with session_scope(db_url) as db:
        for cap, status, expected in ((10, None, (5, False)), (5, None, (5, False)),
                                      (4, None, (4, True)), (1, "failed", (1, True)),
                                      (2, "failed", (2, False))):  # fmt: skip
            items, total, at_least = list_jobs(db=db, tenant=tenant, status=status, limit=2,
                                               count_cap=cap)  # fmt: skip
            assert (total, at_least) == expected, (cap, status)
            assert len(items) == 2
