"""The suite's own isolation: every pytest-xdist process has its own embedded-default folder.

The workers inherit the controller's environment; with one folder between them, two
processes migrating one SQLite file at once failed ``tests/test_api.py``'s set-up with
"table jobs already exists" (seen in ``make test``)."""

from __future__ import annotations

import os
import subprocess
import sys

from tests.conftest import ROOT

PROBE = """
import os

def test_a():
    print("DATA", os.environ["PYTEST_XDIST_WORKER"], os.environ["RAILVIB_DATA_DIR"])

def test_b():
    print("DATA", os.environ["PYTEST_XDIST_WORKER"], os.environ["RAILVIB_DATA_DIR"])
"""


#: plugins the probe's tests do not use, left out of its three processes (controller and
#: two workers): outside the project's configuration (``--rootdir`` is the probe's folder)
#: the schemathesis plugin is loaded too, and with hypothesis's ~1 s of CPU each (the
#: probe 5.2-5.5 s of CPU, 1.5-1.9 s without them, load ~2)
UNUSED_PLUGINS = ("schemathesis", "hypothesispytest", "anyio")


def _data_dirs(tmp_path, env: dict[str, str]) -> dict[str, str]:
    probe = tmp_path / "test_probe.py"
    probe.write_text(PROBE)
    # its controller starts no numba warm-up (tests/conftest.py: it would compile, or
    # check its stamp, beside the suite's own warm-up; no probe test calls a kernel)
    env = env | {"RAILVIB_TEST_NUMBA_WARM": "0"}
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-n",
            "2",
            "-p",
            "tests.conftest",
            "-p",
            "no:cacheprovider",
            *(f"-pno:{name}" for name in UNUSED_PLUGINS),
            "-rA",
            "-q",
            "--rootdir",
            str(tmp_path),
            str(probe),
        ],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    lines = [line.split() for line in run.stdout.splitlines() if line.startswith("DATA ")]
    return {worker: folder for _, worker, folder in lines}


def test_each_xdist_worker_has_its_own_data_folder(tmp_path):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("RAILVIB_", "PYTEST_"))}
    folders = _data_dirs(tmp_path, env)
    assert set(folders) == {"gw0", "gw1"}
    assert folders["gw0"] != folders["gw1"]
