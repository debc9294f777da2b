"""Tenants and API keys, ownership, per-tenant limits, Idempotency-Key (issue 16,
CONTRACT §6.3). In-process API (TestClient); keys from RAILVIB_API_KEYS-style settings
and, for ``railvib keys``, a private database."""

from __future__ import annotations

import sqlite3
import subprocess
import sys

import pytest
from fastapi.testclient import TestClient

from app.api import create_app
from app.cli import main
from app.config import Settings, get_settings
from app.db import migrate, session_factory
from app.tenants import AuthError, authenticate, create_key, revoke_key
from tests.conftest import ROOT
from tests.test_batches import small

ALICE, BOB = {"X-API-Key": "alice-key"}, {"X-API-Key": "bob-key"}
LIMITED = {"X-API-Key": "carol-key"}


def sweep(*speeds: str, step: str = "10 Hz") -> dict:
    base = small()
    base["analysis"]["frequency"]["step"] = step
    return {"base": base, "sweep": {"speed": list(speeds)}}


@pytest.fixture(scope="module")
def client():
    migrate()
    settings = Settings(
        **{
            **get_settings().model_dump(),
            "api_keys": "alice:alice-key, bob:bob-key,carol:carol-key,dan:dan-key",
            "tenant_limits": {
                "carol": {"max_queued_jobs": 2, "rate_per_s": 0.01, "rate_burst": 6,
                          "max_body_bytes": 20000, "max_frequencies": 100},
                "dan": {"max_queued_jobs": 1},
            },
            "retry_after_s": 17,
        }
    )  # fmt: skip
    with TestClient(create_app(settings, sweep=False)) as c:
        yield c


def test_missing_or_wrong_key_is_401(client):
    for headers in ({}, {"X-API-Key": "nope"}, {"X-API-Key": ""}):
        for method, url in (("get", "/v1/batches"), ("get", "/v1/schedules"),
                            ("post", "/v1/batches"), ("get", "/v1/batches/x")):  # fmt: skip
            r = client.request(method, url, headers=headers, json={})
            assert r.status_code == 401, (method, url, headers)
            assert r.headers["content-type"].startswith("application/problem+json")
            assert "X-API-Key" in r.headers["www-authenticate"]


def test_another_tenants_batch_and_schedule_are_404_and_lists_are_own(client):
    mine = client.post("/v1/batches", json=sweep("41 km/h"), headers=ALICE).json()
    theirs = client.post("/v1/batches", json=sweep("42 km/h"), headers=BOB).json()
    for suffix in ("", "/summary", "/bands"):
        assert client.get(f"/v1/batches/{mine['id']}{suffix}", headers=BOB).status_code == 404
    assert client.delete(f"/v1/batches/{mine['id']}", headers=BOB).status_code == 404
    assert client.get(f"/v1/batches/{mine['id']}", headers=ALICE).status_code == 200
    ids = {b["id"] for b in client.get("/v1/batches", headers=ALICE).json()["items"]}
    assert mine["id"] in ids and theirs["id"] not in ids
    sched = client.post("/v1/schedules", json={"batch": sweep("43 km/h"), "cron": "0 3 * * *"},
                        headers=ALICE)  # fmt: skip
    assert sched.status_code == 201, sched.text
    sid = sched.json()["id"]
    assert client.get(f"/v1/schedules/{sid}", headers=BOB).status_code == 404
    assert client.delete(f"/v1/schedules/{sid}", headers=BOB).status_code == 404
    assert sid not in {s["id"] for s in client.get("/v1/schedules", headers=BOB).json()["items"]}
    assert sid in {s["id"] for s in client.get("/v1/schedules", headers=ALICE).json()["items"]}
    assert client.delete(f"/v1/schedules/{sid}", headers=ALICE).status_code == 204


def test_idempotency_key_replays_and_refuses_a_different_body(client):
    body = sweep("44 km/h", "45 km/h")
    key = {"Idempotency-Key": "study-2026-12-17"}
    first = client.post("/v1/batches", json=body, headers=ALICE | key)
    again = client.post("/v1/batches", json=body, headers=ALICE | key)
    assert first.status_code == again.status_code == 202
    assert again.json()["id"] == first.json()["id"]
    assert again.headers["idempotent-replayed"] == "true"
    assert again.headers["location"] == first.headers["location"]
    other = client.post("/v1/batches", json=sweep("46 km/h"), headers=ALICE | key)
    assert other.status_code == 422 and other.json()["errors"][0]["field"] == "Idempotency-Key"
    # keys are per tenant: the same key from another tenant is a new batch
    bobs = client.post("/v1/batches", json=body, headers=BOB | key)
    assert bobs.status_code == 202 and bobs.json()["id"] != first.json()["id"]


def test_queued_jobs_limit_is_429_with_retry_after(client):
    coarse = "40 Hz"  # 50 lines: within carol's scenario size
    r = client.post("/v1/batches", json=sweep("50 km/h", "51 km/h", "52 km/h", step=coarse),
                    headers=LIMITED)  # fmt: skip
    assert r.status_code == 429
    assert r.headers["retry-after"] == "17"
    assert "at most 2" in r.json()["detail"]
    r = client.post("/v1/batches", json=sweep("50 km/h", "51 km/h", step=coarse), headers=LIMITED)
    assert r.status_code == 202
    r = client.post("/v1/batches", json=sweep("53 km/h", step=coarse), headers=LIMITED)
    assert r.status_code == 429  # 2 queued now


def test_scenario_size_and_body_size_limits(client):
    r = client.post("/v1/batches", json=sweep("50 km/h"), headers=LIMITED)
    assert r.status_code == 422
    assert r.json()["errors"][0]["field"] == "members[0].analysis.frequency.step"
    big = {"scenarios": [small()] * 40}
    assert client.post("/v1/batches", json=big, headers=LIMITED).status_code == 413
    # the same body is fine for a tenant with the default limits
    assert client.post("/v1/batches", json=sweep("47 km/h"), headers=BOB).status_code == 202


def test_request_rate_is_429_with_retry_after(client):
    # carol: bursts of 6, then 0.01/s; the tests above used some of the burst
    codes = [client.get("/v1/batches", headers=LIMITED) for _ in range(8)]
    limited = [r for r in codes if r.status_code == 429]
    assert limited and int(limited[0].headers["retry-after"]) >= 1
    assert client.get("/v1/batches", headers=ALICE).status_code == 200  # others unaffected


def test_keyless_only_when_allowed():
    settings = Settings(**{**get_settings().model_dump(), "api_keys": ""})
    with TestClient(create_app(settings, sweep=False, allow_keyless=False)) as c:
        r = c.get("/v1/batches")
        assert r.status_code == 401 and "loopback" in r.json()["detail"]
    with TestClient(create_app(settings, sweep=False, allow_keyless=True)) as c:
        assert c.get("/v1/batches").status_code == 200


def test_database_keys_are_hashed_and_revocable(sqlite_url):
    migrate(sqlite_url)
    settings = Settings(database_url=sqlite_url)
    db = session_factory(sqlite_url)()
    row, key = create_key(db=db, tenant="dora")
    db.commit()
    assert authenticate(key, settings=settings, db=db, allow_keyless=False) == "dora"
    with pytest.raises(AuthError):
        authenticate(None, settings=settings, db=db, allow_keyless=True)  # keys exist now
    assert [r.id for r in revoke_key(db=db, key_id_or_prefix=row.id)] == [row.id]
    db.commit()
    with pytest.raises(AuthError, match="unknown or revoked"):
        authenticate(key, settings=settings, db=db, allow_keyless=False)
    db.close()


def _cli(*args: str, data_dir) -> subprocess.CompletedProcess:
    env = {"RAILVIB_DATA_DIR": str(data_dir), "PATH": "/usr/bin:/bin"}
    return subprocess.run([sys.executable, "-m", "app.cli", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=60)  # fmt: skip


def _cli_in_process(capsys, *args: str, data_dir) -> subprocess.CompletedProcess:
    """``railvib ARGS`` as :func:`_cli` runs it, in this process (main's return value is
    the console script's exit status), without an interpreter start and the imports
    (~0.7 s of CPU each): the settings read with ``RAILVIB_DATA_DIR`` set to
    ``data_dir``, and read afresh again afterwards."""
    capsys.readouterr()
    with pytest.MonkeyPatch.context() as env:
        env.setenv("RAILVIB_DATA_DIR", str(data_dir))
        get_settings.cache_clear()
        try:
            code = main(list(args))
        finally:
            get_settings.cache_clear()
    out, err = capsys.readouterr()
    return subprocess.CompletedProcess(["railvib", *args], code, out, err)


def test_cli_keys_store_only_hashes_and_serve_refuses_public_address(tmp_path, capsys):
    """``keys create`` and the refused ``serve`` as processes of the command (the key
    alone on stdout, the data directory from the environment, the exit statuses);
    ``keys list`` and ``keys revoke`` on the same database in this process."""
    made = _cli("keys", "create", "erin", data_dir=tmp_path)
    assert made.returncode == 0, made.stderr
    key = made.stdout.strip()
    assert key.startswith("rvk_") and len(key) > 40
    listing = _cli_in_process(capsys, "keys", "list", data_dir=tmp_path).stdout
    assert "erin" in listing and key not in listing and key[:12] in listing
    raw = sqlite3.connect(tmp_path / "railvib.db").execute("SELECT * FROM api_keys").fetchall()
    assert key not in repr(raw)
    revoked = _cli_in_process(capsys, "keys", "revoke", key[:12], data_dir=tmp_path)
    assert revoked.returncode == 0 and "erin" in revoked.stdout
    raw = sqlite3.connect(tmp_path / "railvib.db").execute("SELECT revoked_at FROM api_keys")
    assert raw.fetchone()[0] is not None
    assert main(["keys", "create", "bad name!"]) == 2  # refused before any database work
    refused = _cli("serve", "--host", "0.0.0.0", "--port", "1", "--no-worker", "--no-beat",
                   data_dir=tmp_path / "fresh")  # fmt: skip
    assert refused.returncode == 2 and "refusing to serve on 0.0.0.0" in refused.stderr


def test_another_tenants_job_is_404_and_job_lists_are_own(client):
    r = client.post("/v1/jobs", json=small(), headers=ALICE)
    assert r.status_code == 202, r.text
    job_id = r.json()["id"]
    for url in (f"/v1/jobs/{job_id}", f"/v1/jobs/{job_id}/result", f"/v1/jobs/{job_id}/series",
                f"/v1/jobs/{job_id}/series/track.receptance"):  # fmt: skip
        assert client.get(url, headers=BOB).status_code == 404, url
        assert client.get(url, headers={}).status_code == 401, url
    assert client.delete(f"/v1/jobs/{job_id}", headers=BOB).status_code == 404
    assert client.get(f"/v1/jobs/{job_id}", headers=ALICE).json()["status"] == "queued"
    assert job_id not in {j["id"] for j in client.get("/v1/jobs", headers=BOB).json()["items"]}
    assert job_id in {j["id"] for j in client.get("/v1/jobs", headers=ALICE).json()["items"]}
    assert client.post("/v1/jobs", json=small(), headers={}).status_code == 401


def test_idempotency_key_on_jobs(client):
    key = {"Idempotency-Key": "job-1"}
    doc = small()
    doc["speed"] = "33 km/h"
    first = client.post("/v1/jobs", json=doc, headers=BOB | key)
    again = client.post("/v1/jobs", json=doc, headers=BOB | key)
    assert first.status_code == again.status_code == 202
    assert again.json()["id"] == first.json()["id"] and again.headers["location"]
    doc["speed"] = "34 km/h"
    other = client.post("/v1/jobs", json=doc, headers=BOB | key)
    assert other.status_code == 422 and other.json()["errors"][0]["field"] == "Idempotency-Key"


def test_queued_jobs_limit_on_jobs_is_429(client):
    dan = {"X-API-Key": "dan-key"}
    doc = small()
    doc["speed"] = "35 km/h"
    assert client.post("/v1/jobs", json=doc, headers=dan).status_code == 202
    doc["speed"] = "36 km/h"
    r = client.post("/v1/jobs", json=doc, headers=dan)
    assert r.status_code == 429 and r.headers["retry-after"] == "17"
    assert "queued or running" in r.json()["detail"]
