"""End to end through a real worker process: the embedded default (SQLite + filesystem
queue), and the real Redis broker with the real PostgreSQL database of this machine.

Includes the crash test of issue 2: SIGKILL of the worker process in the middle of a job;
the job must still end ``succeeded`` with exactly one set of results. The jobs that are
killed or cancelled while running are held at the start of their computation by the
test gate (``Service.held``) instead of being long scenarios: they are certainly running
when the signal or the cancel comes, and cost no CPU meanwhile. The jobs of the tests of
the service itself are :func:`tests.service.light_scenario` (both domains, every series
of the two-layer scenario, a viscous track: 0.85 s of CPU instead of 5.7 s); the shared
scenarios as written run in ``test_every_shared_scenario_succeeds_through_the_service``.
"""

from __future__ import annotations

import io
import os
import signal
import time
import uuid

import numpy as np
import pytest

from tests.conftest import count_cpu_of_family, load_raw
from tests.service import Service, light_scenario, wait_for


def fresh() -> dict:
    """The light job with a seed of its own: identical scenarios are computed once
    (issue 16), and these tests need a job that really runs."""
    return light_scenario(seed=uuid.uuid4().int % 2**31)


pytestmark = [pytest.mark.service, pytest.mark.slow]


@pytest.fixture(scope="module")
def redis_postgres_service(tmp_path_factory):
    """One service on the real Redis broker and a private PostgreSQL schema."""
    from tests.conftest import postgres_schema, redis_db

    with redis_db() as broker, postgres_schema() as database:
        env = {"RAILVIB_BROKER_URL": broker, "RAILVIB_DATABASE_URL": database}
        svc = Service(tmp_path_factory.mktemp("redis_postgres"), env).start()
        try:
            yield svc
        finally:
            svc.kill()


@pytest.fixture(
    scope="module",
    params=[
        "embedded",
        # its tests run one after another in the xdist group "redis" (~8 s of CPU with
        # the service's start, session 13): slow(cpu_s) weighs the group for scheduling
        pytest.param(
            "redis_postgres",
            marks=[pytest.mark.redis, pytest.mark.postgres, pytest.mark.slow(cpu_s=2.0)],
        ),
    ],
)
def service(request):
    """The same tests on both stacks; each stack is started once for the module (the
    tests share it: each submits its own jobs and reads only those)."""
    return request.getfixturevalue(f"{request.param}_service")


def test_job_runs_to_succeeded_with_result_and_series(service):
    with service.client() as c:
        health = c.get("/health").json()
        assert health["checks"] == {"database": "ok", "broker": "ok", "workers": "ok"}
        r = c.post("/v1/jobs", json=fresh())
        assert r.status_code == 202
        job = wait_for(c, r.json()["id"])
        assert job["status"] == "succeeded", job.get("error")
        assert "p2_frequency_Hz" in job["summary"]
        doc = c.get(f"/v1/jobs/{job['id']}/result").json()
        names = [s["name"] for s in doc["series"]]
        assert len(names) == len(set(names))
        assert {"track.receptance", "wheel.receptance", "contact_force.per_roughness"} <= set(names)
        s = c.get(f"/v1/jobs/{job['id']}/series/track.receptance").json()
        npy = np.load(io.BytesIO(c.get(
            f"/v1/jobs/{job['id']}/series/track.receptance", params={"format": "npy"}
        ).content))  # fmt: skip
        assert np.array_equal(npy, np.array(s["real"]) + 1j * np.array(s["imag"]))
        csv = c.get(f"/v1/jobs/{job['id']}/series/track.receptance", params={"format": "csv"})
        assert csv.headers["content-type"].startswith("text/csv")
        assert len(csv.text.strip().splitlines()) == len(s["real"]) + 1


def test_worker_killed_mid_job_still_succeeds_once(service):
    with service.client() as c, service.held():
        job_id = c.post("/v1/jobs", json=fresh()).json()["id"]
        job = wait_for(c, job_id, until=lambda j: j["status"] == "running" and j["worker"])
        pid = int(job["worker"].rsplit(":", 1)[1])
        os.kill(pid, signal.SIGKILL)
        service.release()  # the second attempt computes
        job = wait_for(c, job_id)
        assert job["status"] == "succeeded", (job.get("error"), service.read_log()[-2000:])
        assert job["attempts"] == 2
        names = c.get(f"/v1/jobs/{job_id}/series").json()["names"]
        assert len(names) == len(set(names)) and "contact_force.time" in names


def test_cancel_a_queued_or_running_job(service):
    with service.client() as c:
        with service.held():
            job_id = c.post("/v1/jobs", json=fresh()).json()["id"]
            r = c.delete(f"/v1/jobs/{job_id}")
            assert r.status_code == 200 and r.json()["status"] == "cancelled"
        # released: a job wrongly claimed after its cancel would now run and end
        # "succeeded" at once instead of staying held until the timeout
        job = wait_for(c, job_id, timeout=120)
        assert job["status"] == "cancelled"


def test_a_job_the_broker_lost_is_sent_again_by_the_sweep(service):
    """A committed job whose message never reached the broker (a send that failed, or a
    broker restarted without persistence) must still run: the sweep re-sends it.

    The job is committed as it would look ``RAILVIB_QUEUED_STALE_S`` after its submit
    (created that long ago, never enqueued): the service's beat finds it at its next
    sweep instead of the test first waiting the stale time out (3 s on each stack)."""
    from datetime import timedelta

    from app.config import Settings
    from app.db import session_scope
    from app.schema import validate
    from app.storage import create_job

    url = Settings(**{
        "data_dir": service.env["RAILVIB_DATA_DIR"],
        "database_url": service.env.get("RAILVIB_DATABASE_URL"),
    }).sqlalchemy_url  # fmt: skip
    stale = timedelta(seconds=float(service.env["RAILVIB_QUEUED_STALE_S"]))
    with session_scope(url) as db:
        job = create_job(db=db, scenario_si=validate(fresh()).to_si())  # no message sent
        assert job.enqueued_at is None  # the sweep goes by its creation time
        job.created_at -= stale
        job_id = job.id
    with service.client() as c:
        job = wait_for(c, job_id, timeout=120)
        assert job["status"] == "succeeded", job.get("error")
        assert job["attempts"] == 1


def _expected_series(doc: dict) -> set[str]:
    names = {"track.receptance", "track.transfer_receptance", "wheel.receptance",
             "contact_force.per_roughness"}  # fmt: skip
    if doc["excitation"].get("roughness") or doc["excitation"].get("wheel_flat"):
        names.add("contact_force.third_octave")
    if doc["vehicle"]["model"] == "half_car":
        names.add("vehicle.receptance_matrix")
    if doc["analysis"].get("time_domain", {}).get("enabled"):
        names |= {"contact_force.time", "wheel.displacement.time", "rail.displacement.time"}
    if doc["track"]["model"] == "slab_on_ground":
        names.add("slab.receptance")
    for r in doc.get("receivers", []):
        names |= {f"receiver.{r['name']}.transfer", f"receiver.{r['name']}.third_octave"}
    return names


@pytest.fixture(scope="module")
def checker():
    """The shared contract checker (``../shared/tools/check_contract.py``) as a module."""
    import importlib.util

    from tests.conftest import SHARED

    spec = importlib.util.spec_from_file_location(
        "check_contract", SHARED / "tools" / "check_contract.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.print = lambda *a, **k: None  # keep the failures, not the ok lines
    return module


#: CPU of each shared scenario's test [s], for scheduling only: the costliest start first
#: (tests/conftest.py). Measured with `pytest --durations-cpu=0` in `make test` on main
#: 3b05116 (session 13, warm numba cache, load ~2.5)
SCENARIO_CPU_S = {
    "tram_slab_soft_ground": 20.8,
    "tram_slab_stiff_ground_stiff_pad": 18.9,
    "slab_track_flat_300kmh": 5.1,
    "ballasted_flat_300kmh": 2.2,
    "ballasted_two_layer_continuous": 1.9,
    "metro_slab_resilient_wheel": 0.3,
    "metro_slab_steel_wheel": 0.3,
}


def _shared_scenarios() -> list:
    from tests.conftest import SLOW_CPU_S, scenario_paths

    names = [p.stem for p in scenario_paths()]
    assert len(names) >= 7, names  # the shared folder was found and is whole
    return [
        pytest.param(n, marks=pytest.mark.slow(cpu_s=SCENARIO_CPU_S.get(n, SLOW_CPU_S)), id=n)
        for n in names
    ]


@pytest.mark.timeout(900)  # one scenario: seconds quiet, minutes on a loaded machine
@pytest.mark.parametrize("name", _shared_scenarios())
def test_every_shared_scenario_succeeds_through_the_service(embedded_service, checker, name):
    """Issues 3 and 4: every shared scenario runs to ``succeeded`` through the service,
    with the series and summary values CONTRACT §3 asks for. One test per scenario, so
    that the xdist workers compute them side by side (each on its own service)."""
    doc = load_raw(name)
    with embedded_service.client() as c:
        job_id = c.post("/v1/jobs", json=doc).json()["id"]
        job = wait_for(c, job_id, timeout=850)
        assert job["status"] == "succeeded", (name, job.get("error"))
        result = c.get(f"/v1/jobs/{job_id}/result").json()
    names = {s["name"] for s in result["series"]}
    missing = _expected_series(doc) - names
    assert not missing, (name, missing)
    checker.problems.clear()
    for s in result["series"]:
        checker.check_series(s)
    assert not checker.problems, (name, checker.problems)
    summary = job["summary"]
    assert 0 < summary["p2_frequency_Hz"] < 300, name
    # issue 13 item 14: no two keys that differ only by "_" and "."
    folded = {k.replace(".", "_") for k in summary}
    assert len(folded) == len(summary), (name, sorted(summary))
    if doc["analysis"].get("time_domain", {}).get("enabled"):
        for key in ("contact_force_max_N", "contact_force_min_N", "loss_of_contact",
                    "dynamic_amplification_factor"):  # fmt: skip
            assert key in summary, (name, key)


def test_railvib_submit_waits_with_progress_and_writes_the_result(
    embedded_service, tmp_path, capsys
):
    import json
    import subprocess
    import sys
    from pathlib import Path

    src = tmp_path / "light.json"
    src.write_text(json.dumps(fresh()))
    out = tmp_path / "result.json"
    exe = Path(sys.executable).parent / "railvib"
    r = subprocess.run(
        [str(exe), "submit", str(src), "--url", embedded_service.url,
         "--wait", "-o", str(out), "--poll", "0.1"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "succeeded" in r.stderr and "%" in r.stderr
    doc = json.loads(out.read_text())
    assert doc["schema_version"] == 1 and doc["series"]
    # the refused one in this process (main's return value is the console script's exit
    # status; the installed command's exit path is the one above): an interpreter start
    # and the command's imports less (~0.3 s of CPU)
    from app.cli import main

    bad = tmp_path / "bad.json"
    raw = light_scenario()
    raw["speed"] = "-3 km/h"
    bad.write_text(json.dumps(raw))
    capsys.readouterr()
    assert main(["submit", str(bad), "--url", embedded_service.url]) == 2
    assert "speed" in capsys.readouterr().err


def _children(pid: int) -> list[int]:
    from app.supervise import processes

    return processes(parent=pid, zombies=True)


def _roles(pid: int) -> dict[str, int]:
    """The children of ``railvib serve`` ``pid`` by role: "worker", "beat"."""
    roles = {}
    for child in _children(pid):
        try:
            argv = open(f"/proc/{child}/cmdline", "rb").read().split(b"\0")
        except OSError:
            continue
        for role in ("worker", "beat"):
            if role.encode() in argv:
                roles[role] = child
    return roles


def test_the_worker_does_not_outlive_a_killed_server(tmp_path):
    """``railvib serve`` killed outright (no clean-up runs): its worker, the worker's
    pool children and its beat end within seconds instead of living on as orphans.

    Killed as soon as that family is there (the worker's pool child forked, so the
    worker has started Celery), not once /health answers: each child watches serve
    itself (``app.cli._exit_with_parent``, set up before its imports; a serve already
    gone is seen by its parent pid), whatever serve was doing, so the API's import,
    its app and the worker's first heartbeat (~1 s of CPU) are not waited for."""

    svc = Service(tmp_path).spawn()
    try:
        deadline = time.monotonic() + 90
        while True:
            assert svc.proc.poll() is None, svc.read_log()[-3000:]
            roles = _roles(svc.proc.pid)
            pool = _children(roles["worker"]) if "worker" in roles else []
            if "beat" in roles and pool:
                break
            assert time.monotonic() < deadline, f"no worker pool and beat: {roles}"
            time.sleep(0.05)
        workers = _children(svc.proc.pid)
        family = workers + [c for w in workers for c in _children(w)]
        count_cpu_of_family(svc.proc.pid)  # its orphans' CPU (--durations-cpu)
        os.kill(svc.proc.pid, signal.SIGKILL)
        svc.proc.wait()
        deadline = time.monotonic() + 15
        alive = family
        while alive and time.monotonic() < deadline:
            alive = [
                p
                for p in family
                if os.path.exists(f"/proc/{p}")
                and open(f"/proc/{p}/stat").read().rsplit(")", 1)[1].split()[0] != "Z"
            ]
            time.sleep(0.05)  # the group ends within ~0.05 s (a pidfd of serve)
        assert not alive, f"orphaned worker processes {alive}"
    finally:
        svc.stop()
