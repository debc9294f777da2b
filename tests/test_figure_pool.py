"""Issue 14: figures drawn in worker processes (``app.figures``): the first figure asked
of a job queues the job's other series, which are then cached without being asked; a
pool process killed does not fail a request."""

from __future__ import annotations

import os
import signal
import struct
import time

import numpy as np
from fastapi.testclient import TestClient

from app.api import create_app
from app.config import Settings
from app.db import migrate, session_scope
from app.plot_cache import cache_dir
from app.storage import create_job, write_result
from tests.conftest import load_si
from tests.faults import MemoryQueue


def _png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


def _series():
    f = np.arange(2.0, 200.0, 1.0)
    meta = lambda name: {  # noqa: E731
        "name": name, "kind": "spectrum", "quantity": "receptance", "unit": "m/N",
        "axes": [{"name": "frequency", "unit": "Hz"}],
    }  # fmt: skip
    return [(meta(f"s{i}.receptance"), (1e-9 + 0j) / (1 + 1j * f / (20 * (i + 1))), [f])
            for i in range(3)]  # fmt: skip


def test_the_first_figure_queues_the_others_and_a_killed_pool_is_replaced(tmp_path):
    settings = Settings(data_dir=tmp_path, plot_workers=1)
    migrate(settings.sqlalchemy_url)
    with session_scope(settings.sqlalchemy_url) as db:
        job = create_job(db=db, scenario_si=load_si("tram_slab_soft_ground"))
        write_result(db=db, job=job, summary={}, series=_series(), solver_version="t",
                     solver_seconds=0.0)  # fmt: skip
        job_id = job.id
    app = create_app(settings, sweep=False, queue=MemoryQueue())
    folder = cache_dir(settings) / job_id
    with TestClient(app) as client:
        size = {"width": 320, "height": 240}
        r = client.get(f"/v1/jobs/{job_id}/plots/s0.receptance.png", params=size)
        assert r.status_code == 200 and _png_size(r.content) == (320, 240)
        deadline = time.monotonic() + 60
        while len(list(folder.glob("*.320x240.s*.receptance.png"))) < 3:
            assert time.monotonic() < deadline, "the job's other figures were not drawn"
            time.sleep(0.1)
        again = client.get(f"/v1/jobs/{job_id}/plots/s2.receptance.png", params=size)
        assert again.status_code == 200 and _png_size(again.content) == (320, 240)
        pool = app.state.figures._pool
        for pid in list(pool._processes):
            os.kill(pid, signal.SIGKILL)
        # until the executor's manager thread has seen the deaths (a fixed 0.5 s before)
        deadline = time.monotonic() + 30
        while not pool._broken:
            assert time.monotonic() < deadline, "the killed pool was not found broken"
            time.sleep(0.01)
        fresh = client.get(f"/v1/jobs/{job_id}/plots/s1.receptance.svg")
        assert fresh.status_code == 200 and b"<svg" in fresh.content
