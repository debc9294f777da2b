"""Deployment files, checked by reading (no Docker engine here): they parse, they name
the services and health checks issue 2 asks for, and the commands they run exist."""

from __future__ import annotations

import re
import shlex

import pytest
import yaml

from app.cli import build_parser
from tests.conftest import ROOT


def _railvib_accepts(argv: list[str]) -> None:
    assert argv[0] == "railvib"
    args = build_parser().parse_args(argv[1:])  # SystemExit on an unknown command/flag
    assert callable(args.func)


def test_compose_services_health_checks_and_volume():
    doc = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
    services = doc["services"]
    assert {"api", "worker", "redis", "postgres"} <= set(services)
    for name in ("api", "worker", "redis", "postgres"):
        assert "healthcheck" in services[name], name
    assert "pgdata" in doc["volumes"]
    assert any(v.startswith("pgdata:") for v in services["postgres"]["volumes"])
    for name in ("api", "worker"):
        _railvib_accepts(services[name]["command"])
        env = services[name]["environment"]
        assert env["RAILVIB_BROKER_URL"].startswith("redis://redis:")
        assert env["RAILVIB_DATABASE_URL"].startswith("postgresql://")
        assert set(services[name]["depends_on"]) == {"postgres", "redis"}


def test_dockerfile_runs_as_non_root_with_the_same_entry_points():
    text = (ROOT / "Dockerfile").read_text()
    users = re.findall(r"^USER\s+(\S+)", text, flags=re.M)
    assert users and users[-1] not in ("root", "0")
    cmd = re.search(r"^CMD\s+(\[.*\])", text, flags=re.M).group(1)
    _railvib_accepts(yaml.safe_load(cmd))
    for src in re.findall(r"^COPY\s+(.+?)\s+\S+$", text, flags=re.M):
        for path in shlex.split(src):
            assert (ROOT / path).exists(), path
    assert "HEALTHCHECK" in text and "/health" in text


def test_worker_healthcheck_names_the_celery_app():
    doc = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
    test = doc["services"]["worker"]["healthcheck"]["test"]
    target = test[test.index("-A") + 1]
    module, _, attr = target.partition(":")
    import importlib

    assert hasattr(importlib.import_module(module), attr)


def test_workers_run_one_blas_thread_per_process():
    """The worker's processes each take one core; BLAS threads on top oversubscribe it
    (app.blas_threads.ONE_BLAS_THREAD): the image and the embedded worker set one thread."""
    from app.blas_threads import ONE_BLAS_THREAD

    text = (ROOT / "Dockerfile").read_text()
    for name, value in ONE_BLAS_THREAD.items():
        assert re.search(rf"^\s*(ENV\s+)?{name}={value}\b", text, flags=re.M), name


_BLAS_THREADS_AFTER_CLI = """
import sys
from app.cli import main
main(["validate", sys.argv[1]])
import numpy  # loaded after the command line set its defaults
from threadpoolctl import threadpool_info
print(max(p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"))
"""


@pytest.mark.parametrize(("told", "threads"), [(None, 1), ("2", 2)])
def test_the_command_line_runs_one_blas_thread_unless_told(told, threads):
    """``railvib run`` on one BLAS thread (app.blas_threads: the tram scenario took 43 s
    wall with OpenBLAS's default threads on 2 cores, 20 s with one); a value the user
    set wins."""
    import os
    import subprocess
    import sys

    from app.blas_threads import ONE_BLAS_THREAD
    from tests.conftest import SCENARIOS

    env = {k: v for k, v in os.environ.items() if k not in ONE_BLAS_THREAD}
    if told is not None:
        env["OPENBLAS_NUM_THREADS"] = told
    scenario = str(SCENARIOS / "metro_slab_steel_wheel.json")
    out = subprocess.run([sys.executable, "-c", _BLAS_THREADS_AFTER_CLI, scenario], env=env,
                         cwd=ROOT, capture_output=True, text=True, check=True).stdout  # fmt: skip
    assert int(out.split()[-1]) == threads, out


def test_the_embedded_worker_gets_one_blas_thread_unless_told(monkeypatch):
    import app.supervise as supervise
    from app.config import Settings

    seen = {}

    class Popen:
        pid = 1

        def __init__(self, argv, env, **kwargs):
            seen.update(env)

    monkeypatch.setattr(supervise.subprocess, "Popen", Popen)
    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    monkeypatch.setenv("OMP_NUM_THREADS", "4")
    supervise.WorkerSupervisor(Settings())._spawn()
    assert seen["OPENBLAS_NUM_THREADS"] == "1" and seen["MKL_NUM_THREADS"] == "1"
    assert seen["OMP_NUM_THREADS"] == "4"  # the user's choice wins
