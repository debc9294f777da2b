"""Batches, sweeps, identical-scenario reuse and uncertainty bands (issue 16).

The API runs in-process (TestClient); members are computed by calling the worker's
``execute`` in this process, so no broker or worker process is needed. The small
scenario is the shared continuous ballasted track in the frequency domain only (35 ms).
"""

from __future__ import annotations

import copy
import csv
import io
import math

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.api import create_app
from app.config import Settings, get_settings
from app.db import migrate
from app.sweep_spec import SpecError, expand_sweep, get_path, parse_path, set_path
from app.uncertainty import sample_values
from tests.conftest import load_raw
from worker.execution import execute

KEYS = {"X-API-Key": "batch-key"}


def small() -> dict:
    doc = load_raw("ballasted_two_layer_continuous")
    doc["analysis"]["time_domain"] = {"enabled": False}
    doc["analysis"]["frequency"] = {"min": "10 Hz", "max": "2000 Hz", "step": "10 Hz"}
    return doc


@pytest.fixture(scope="module")
def client():
    migrate()
    settings = Settings(**{**get_settings().model_dump(), "api_keys": "batcher:batch-key"})
    with TestClient(create_app(settings, sweep=False), headers=KEYS) as c:
        yield c


def run_members(client, batch_id: str) -> dict:
    batch = client.get(f"/v1/batches/{batch_id}").json()
    for job in batch["jobs"]:
        if job["status"] == "queued" and not job["reused_from"]:
            assert execute(job["id"]) == "succeeded"
    # followers are settled by the sweep (beat) or the worker hook; do it here
    from app.db import session_scope
    from app.reuse import resolve_waiting

    with session_scope() as db:
        assert resolve_waiting(db=db) == []
    return client.get(f"/v1/batches/{batch_id}").json()


# ---------------------------------------------------------------------------------------
# sweep expansion (no database)


def test_paths_parse_get_and_set():
    assert parse_path("excitation.roughness[0].amplitude") == ["excitation", "roughness", 0,
                                                              "amplitude"]  # fmt: skip
    doc = {"a": {"b": [{"c": 1}]}}
    set_path(doc, "a.b[0].c", 2)
    set_path(doc, "x.y.z", 3)  # missing objects are created
    assert get_path(doc, "a.b[0].c") == 2 and doc["x"] == {"y": {"z": 3}}
    with pytest.raises(ValueError, match=r"a\.b has no entry \[3\]"):
        set_path(doc, "a.b[3].c", 1)
    for bad in ("", "a..b", "a.", "[0]", "a[x]", "a b"):
        with pytest.raises(ValueError):
            parse_path(bad)


def test_product_and_zip_expansion_order_and_values():
    base = {"speed": 1, "track": {"pad": {"stiffness": 0}}}
    members = expand_sweep(
        base, {"speed": ["40 km/h", "80 km/h"], "track.pad.stiffness": [1, 2, 3]}, "product"
    )
    assert [v for _, v in members] == [
        {"speed": s, "track.pad.stiffness": k} for s in ("40 km/h", "80 km/h") for k in (1, 2, 3)
    ]
    assert members[4][0] == {"speed": "80 km/h", "track": {"pad": {"stiffness": 2}}}
    assert base == {"speed": 1, "track": {"pad": {"stiffness": 0}}}  # base untouched
    zipped = expand_sweep(base, {"speed": [1, 2], "track.pad.stiffness": [5, 6]}, "zip")
    assert [v for _, v in zipped] == [
        {"speed": 1, "track.pad.stiffness": 5},
        {"speed": 2, "track.pad.stiffness": 6},
    ]
    with pytest.raises(SpecError, match="zip needs lists of one length"):
        expand_sweep(base, {"speed": [1, 2], "track.pad.stiffness": [5]}, "zip")


# each distribution as (scipy.stats name, its positional and keyword arguments), made in
# the test: scipy.stats (~0.5 s of CPU to import, with scipy.signal) is imported only by
# the process that runs these tests, not by every one that collects this module
@pytest.mark.parametrize(
    "spec, dist",
    [
        ({"distribution": "normal", "mean": "160 m/s", "std": "0.024 km/s"},
         ("norm", (160.0, 24.0), {})),
        ({"distribution": "lognormal", "median": "102 MN/m^2", "sigma": 0.2},
         ("lognorm", (0.2,), {"scale": 102.0})),
        ({"distribution": "uniform", "low": 10, "high": 20}, ("uniform", (10.0, 10.0), {})),
    ],
)  # fmt: skip
def test_samples_follow_their_distribution(spec, dist):
    """5/50/95 % of 20000 draws against the distribution's own quantiles (scipy.stats).
    Tolerance: 4 standard errors of a sample quantile, sqrt(p(1-p)/N) / f(x_p)."""
    from scipy import stats

    name, args, kwargs = dist
    dist = getattr(stats, name)(*args, **kwargs)
    n = 20000
    rows = sample_values({"x": spec}, n, seed=7)
    unit = spec.get("mean", spec.get("median", spec.get("low")))
    if isinstance(unit, str):
        assert rows[0]["x"].endswith(unit.split(" ", 1)[1])  # written in the user's unit
        x = np.array([float(r["x"].split()[0]) for r in rows])
    else:
        x = np.array([r["x"] for r in rows])
    for p in (0.05, 0.5, 0.95):
        q = dist.ppf(p)
        se = math.sqrt(p * (1 - p) / n) / dist.pdf(q)
        assert abs(np.percentile(x, 100 * p) - q) < 4 * se, (p, np.percentile(x, 100 * p), q)
    assert sample_values({"x": spec}, 5, seed=7) == rows[:5]  # the seed fixes the members


# ---------------------------------------------------------------------------------------
# through the API


def test_sweep_batch_fans_out_and_summarises(client):
    body = {
        "name": "speed x pad",
        "base": small(),
        "sweep": {"speed": ["60 km/h", "120 km/h"], "track.pad.stiffness": ["200 MN/m",
                                                                           "500 MN/m"]},
        "mode": "product",
    }  # fmt: skip
    r = client.post("/v1/batches", json=body)
    assert r.status_code == 202, r.text
    batch = r.json()
    assert r.headers["location"] == f"/v1/batches/{batch['id']}"
    assert batch["members"] == 4 and batch["counts"]["queued"] == 4
    assert batch["status"] == "queued" and batch["progress"] == 0.0
    batch = run_members(client, batch["id"])
    assert batch["status"] == "succeeded" and batch["counts"]["succeeded"] == 4
    assert batch["progress"] == 1.0
    summary = client.get(f"/v1/batches/{batch['id']}/summary").json()
    rows = summary["rows"]
    assert [r["values"]["speed"] for r in rows] == pytest.approx([60 / 3.6] * 2 + [120 / 3.6] * 2)
    assert [r["values"]["track.pad.stiffness"] for r in rows] == pytest.approx([2e8, 5e8] * 2)
    assert all("p2_frequency_Hz" in r["summary"] for r in rows)
    # a stiffer pad raises the P2 resonance (Thompson 2009, ch. 3: f ~ sqrt(k / m))
    assert rows[1]["summary"]["p2_frequency_Hz"] > rows[0]["summary"]["p2_frequency_Hz"]
    text = client.get(f"/v1/batches/{batch['id']}/summary", params={"format": "csv"})
    assert text.headers["content-type"].startswith("text/csv")
    table = list(csv.DictReader(io.StringIO(text.text)))
    assert len(table) == 4 and float(table[3]["speed"]) == pytest.approx(120 / 3.6)
    assert float(table[2]["p2_frequency_Hz"]) == rows[2]["summary"]["p2_frequency_Hz"]


def test_bad_member_is_422_naming_member_and_field(client):
    body = {"base": small(), "sweep": {"speed": ["60 km/h", "-3 km/h", "5 kg"]}}
    r = client.post("/v1/batches", json=body)
    assert r.status_code == 422
    fields = [e["field"] for e in r.json()["errors"]]
    assert fields == ["members[1].speed", "members[2].speed"]
    assert "speed='5 kg'" in r.json()["errors"][1]["message"]
    r = client.post("/v1/batches", json={"base": small(), "sweep": {"track.pad.stifness": [1]}})
    assert r.status_code == 422
    assert r.json()["errors"][0]["field"] == "members[0].track.pad.stifness"
    scenarios = [small(), small()]
    scenarios[1]["vehicle"]["wheelset_mass"] = "NaN kg"
    r = client.post("/v1/batches", json={"scenarios": scenarios})
    assert [e["field"] for e in r.json()["errors"]] == ["scenarios[1].vehicle.wheelset_mass"]
    for body in ({}, {"base": small()}, {"scenarios": [small()], "sweep": {"speed": [1]}},
                 {"base": small(), "sample": {"speed": {"distribution": "normal", "mean": 1,
                                                        "std": 0}}}):  # fmt: skip
        assert client.post("/v1/batches", json=body).status_code == 422


def test_identical_scenarios_are_computed_once(client):
    doc = small()
    doc["speed"] = "77 km/h"
    other = copy.deepcopy(doc)
    other["name"] = "the same track under another name"
    r = client.post("/v1/batches", json={"scenarios": [doc, other, doc]})
    batch = r.json()
    followers = [j for j in batch["jobs"] if j["reused_from"]]
    assert len(followers) == 2 and {j["reused_from"] for j in followers} == {batch["jobs"][0]["id"]}
    batch = run_members(client, batch["id"])
    assert batch["counts"]["succeeded"] == 3 and batch["reused"] == 2
    first, second = (client.get(f"/v1/jobs/{j['id']}").json() for j in batch["jobs"][:2])
    assert "reused from job" in second["progress_message"]
    assert second["summary"] == first["summary"]
    res = client.get(f"/v1/jobs/{batch['jobs'][1]['id']}/result").json()
    assert res["scenario"]["name"] == other["name"]  # its own scenario, the shared numbers
    # a later batch finds the stored result at once
    again = client.post("/v1/batches", json={"scenarios": [doc]}).json()
    assert again["status"] == "succeeded" and again["reused"] == 1


def test_study_bands_of_a_known_distribution(client):
    """The sinusoidal roughness amplitude lognormal (median 20 um, sigma 0.3). The contact
    force is linear in the roughness (frequency domain, CONTRACT §1), so its dynamic RMS is
    c * amplitude: the bands of the RMS are exactly c times the percentiles of the drawn
    amplitudes (linear interpolation commutes with a linear map), to round-off; the band
    level of the corrugation's third-octave is 20 log10 of the amplitude plus a constant, so
    its median (an order statistic, N odd) is that of the median amplitude, to 1e-9 dB."""
    n, seed = 31, 3
    sample = {"excitation.roughness[0].amplitude": {"distribution": "lognormal",
                                                   "median": "20 um", "sigma": 0.3}}  # fmt: skip
    body = {"base": small(), "sample": sample, "count": n, "seed": seed}
    batch = client.post("/v1/batches", json=body).json()
    assert batch["kind"] == "study" and batch["links"]["bands"]
    batch = run_members(client, batch["id"])
    assert batch["counts"]["succeeded"] == n
    bands = client.get(f"/v1/batches/{batch['id']}/bands").json()
    assert bands["members_used"] == n and bands["warnings"] == []
    a = np.array([float(v[next(iter(sample))].split()[0]) * 1e-6
                  for v in sample_values(sample, n, seed)])  # fmt: skip
    base = client.post("/v1/batches", json={"scenarios": [small()]}).json()
    base = run_members(client, base["id"])
    job = client.get(f"/v1/jobs/{base['jobs'][0]['id']}").json()
    c = job["summary"]["contact_force_dynamic_rms_N"] / 20e-6
    rms = bands["summary"]["contact_force_dynamic_rms_N"]
    expected = c * np.percentile(a, [5, 50, 95])
    assert [rms["p5"], rms["p50"], rms["p95"]] == pytest.approx(expected, rel=1e-9)
    level = next(s for s in bands["series"] if s["name"] == "contact_force.third_octave")
    base_level = client.get(f"/v1/jobs/{job['id']}/series/contact_force.third_octave").json()
    k = int(np.argmax(base_level["values"]))
    median_level = base_level["values"][k] + 20 * np.log10(np.median(a) / 20e-6)
    assert level["p50"][k] == pytest.approx(median_level, abs=1e-9)
    assert level["p5"][k] < level["p50"][k] < level["p95"][k]
    # 90 % of a lognormal with sigma 0.3 spans 2 x 1.645 x 0.3 x 20/ln 10 = 8.6 dB; with
    # 31 members the sample span is within +-50 % of it (3 standard errors)
    assert level["p95"][k] - level["p5"][k] == pytest.approx(8.57, rel=0.5)
    assert client.get(f"/v1/batches/{base['id']}/bands").status_code == 409


def test_delete_cancels_the_rest_then_deletes(client):
    body = {"base": small(), "sweep": {"speed": ["61 km/h", "62 km/h", "63 km/h"]}}
    batch = client.post("/v1/batches", json=body).json()
    assert execute(batch["jobs"][0]["id"]) == "succeeded"
    r = client.delete(f"/v1/batches/{batch['id']}")
    assert r.status_code == 200
    assert r.json()["status"] == "cancelled"
    assert r.json()["counts"] == {"queued": 0, "running": 0, "succeeded": 1, "failed": 0,
                                  "cancelled": 2}  # fmt: skip
    assert client.delete(f"/v1/batches/{batch['id']}").status_code == 204
    assert client.get(f"/v1/batches/{batch['id']}").status_code == 404
    assert client.get(f"/v1/jobs/{batch['jobs'][0]['id']}").status_code == 404


def test_a_base_completed_by_its_sweep_is_valid(client):
    base = small()
    del base["speed"]
    r = client.post("/v1/batches", json={"base": base, "sweep": {"speed": ["64 km/h"]}})
    assert r.status_code == 202, r.text
    r = client.post("/v1/batches", json={"base": base, "sweep": {"name": ["no speed"]}})
    assert r.status_code == 422 and r.json()["errors"][0]["field"] == "members[0].speed"
