"""Schedules (issue 16): cron parsing, validation at creation, and a schedule firing on
the real Celery beat of ``railvib serve`` (embedded default), its batch run by the real
worker."""

from __future__ import annotations

import time
from datetime import UTC, datetime, timedelta

import httpx
import pytest
import yaml
from sqlalchemy import create_engine, text

from app.schedules import next_run, parse_cron
from tests.conftest import ROOT
from tests.test_batches import small
from tests.test_deployment import _railvib_accepts


@pytest.mark.parametrize(
    "cron, after, expected",
    [
        ("*/15 * * * *", datetime(2026, 12, 17, 10, 7, tzinfo=UTC),
         datetime(2026, 12, 17, 10, 15, tzinfo=UTC)),
        # day of week is the 5th field (Celery's crontab() takes it 3rd when positional)
        ("0 3 * * 1-5", datetime(2026, 12, 18, 4, 0, tzinfo=UTC),  # a Friday
         datetime(2026, 12, 21, 3, 0, tzinfo=UTC)),  # the Monday
        ("30 2 1 * *", datetime(2026, 12, 17, 0, 0, tzinfo=UTC),
         datetime(2027, 1, 1, 2, 30, tzinfo=UTC)),
        ("0 0 29 2 *", datetime(2026, 3, 1, tzinfo=UTC), datetime(2028, 2, 29, tzinfo=UTC)),
    ],
)  # fmt: skip
def test_cron_next_run(cron, after, expected):
    assert next_run(cron, after) == expected


@pytest.mark.parametrize(
    "cron, message",
    [("* * * *", "5 fields"), ("61 * * * *", "minute field"), ("* 24 * * *", "hour field"),
     ("* * 0 * *", "day-of-month field"), ("* * * 13 *", "month-of-year field"),
     ("* * * * funday", "day-of-week field"), ("", "5 fields")],
)  # fmt: skip
def test_bad_cron_names_the_field(cron, message):
    with pytest.raises(ValueError, match=message):
        parse_cron(cron)


def test_compose_runs_one_beat():
    doc = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
    services = doc["services"]
    _railvib_accepts(services["beat"]["command"])
    assert services["beat"]["command"] == ["railvib", "beat"]
    assert "--no-beat" in services["api"]["command"]
    assert services.get("beat", {}).get("deploy", {}).get("replicas", 1) == 1


@pytest.fixture
def service(embedded_service):
    """The shared embedded service (tests/conftest.py): its beat re-reads the schedules
    every 0.5 s."""
    assert embedded_service.env["RAILVIB_BEAT_RELOAD_S"] == "0.5"
    return embedded_service


@pytest.mark.service
def test_schedule_is_validated_at_creation(service):
    with service.client() as c:
        r = c.post("/v1/schedules", json={"batch": {"base": small(), "sweep": {"speed": ["0 m/s"]}},
                                          "cron": "61 * * * *"})  # fmt: skip
        assert r.status_code == 422
        fields = {e["field"] for e in r.json()["errors"]}
        assert fields == {"cron", "batch.members[0].speed"}


@pytest.mark.service
def test_schedule_fires_on_the_real_beat(service):
    """A schedule made through the API, due now (its creation time moved two minutes back
    in the database, as if it had waited), fires on beat once; the batch runs."""
    body = {"batch": {"name": "nightly", "base": small(), "sweep": {"speed": ["70 km/h"]}},
            "cron": "* * * * *", "enabled": False}  # fmt: skip
    with service.client() as c:
        r = c.post("/v1/schedules", json=body)
        assert r.status_code == 201, r.text
        sid = r.json()["id"]
        assert r.json()["next_run_at"] is None and r.json()["runs"] == []
        engine = create_engine(f"sqlite:///{service.data_dir / 'railvib.db'}")
        with engine.begin() as conn:
            conn.execute(
                text("UPDATE schedules SET created_at = :t, enabled = 1 WHERE id = :id"),
                {"t": (datetime.now(UTC) - timedelta(minutes=2)).replace(tzinfo=None), "id": sid},
            )
        engine.dispose()
        deadline = time.monotonic() + 60
        view = {}
        while time.monotonic() < deadline:
            asked_at = datetime.now(UTC)  # the view's next run is later than its request
            view = c.get(f"/v1/schedules/{sid}").json()
            if view["runs"]:
                break
            time.sleep(0.2)
        assert view["runs"], (view, service.read_log()[-3000:])
        assert view["run_count"] >= 1 and view["last_error"] is None
        batch_id = view["runs"][-1]["batch_id"]
        while time.monotonic() < deadline:
            batch = c.get(f"/v1/batches/{batch_id}").json()
            if batch["status"] not in ("queued", "running"):
                break
            time.sleep(0.2)
        assert batch["status"] == "succeeded", batch
        assert batch["schedule_id"] == sid and batch["name"] == "nightly"
        # against when the view was asked for, not now: a minute that ends while the batch
        # runs (the cron is every minute) made the view's next run a past one (flaky)
        assert datetime.fromisoformat(view["next_run_at"]) > asked_at
        assert c.delete(f"/v1/schedules/{sid}").status_code == 204
        assert c.get(f"/v1/batches/{batch_id}").status_code == 200  # its batches stay
        with pytest.raises(httpx.HTTPStatusError):
            c.get(f"/v1/schedules/{sid}").raise_for_status()


@pytest.mark.service
def test_railvib_batch_waits_and_writes_the_summary(service, tmp_path):
    import json
    import subprocess
    import sys
    from pathlib import Path

    body = tmp_path / "sweep.json"
    body.write_text(json.dumps({"base": small(), "sweep": {"speed": ["81 km/h", "82 km/h"]}}))
    out = tmp_path / "summary.csv"
    exe = Path(sys.executable).parent / "railvib"
    argv = [str(exe), "batch", str(body), "--url", service.url, "--wait", "--poll", "0.2",
            "-o", str(out)]  # fmt: skip
    r = subprocess.run(argv, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "succeeded" in r.stderr and "%" in r.stderr
    lines = out.read_text().splitlines()
    assert lines[0].startswith("member,job_id,status,speed,") and len(lines) == 3
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"base": small(), "sweep": {"speed": ["-1 km/h"]}}))
    r = subprocess.run([str(exe), "batch", str(bad), "--url", service.url],
                       capture_output=True, text=True, timeout=60)  # fmt: skip
    assert r.returncode == 2 and "members[0].speed" in r.stderr
