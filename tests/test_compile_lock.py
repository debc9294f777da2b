"""solver.compile_lock: processes that need the same kernel compile it once.

Three processes call one small ``cache=True`` kernel decorated with
:func:`solver.compile_lock.locked`, with the same argument types and an empty numba
cache (their own folder). The first holds the lock and stops at the start of its compile
(a numba compile listener waits there); the other two, started after, wait at the lock
(neither has finished 0.5 s later, while a compile of this kernel takes ~0.1 s). The
holder is then SIGKILLed: the operating system frees its lock, one of the two compiles,
the other loads what that one wrote (numba's cache hit, no compile event): one compile,
not two. The loader does so without numba's registry refresh
(:func:`~solver.compile_lock.load_cached`; the refresh counted), and the kernel's array
of numba's runtime works there (a crash without the runtime initialised). Without the
lock both compile (``[(1, 0), (1, 0)]``: checked by making
:func:`~solver.compile_lock.compile_once` return at once).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

from tests.conftest import ROOT

KERNEL = """
import numba
import numpy as np

from solver.compile_lock import locked


@locked
@numba.njit(cache=True)
def scaled_sum(x):
    weights = np.empty(x.size)  # an array of numba's runtime (NRT)
    for i in range(x.size):
        weights[i] = i + 1
    total = 0.0
    for i in range(x.size):
        total += weights[i] * x[i]
    return total
"""

CHILD = """
import json
import sys
import time

import numpy as np
from numba.core import base, event

import kernel

hold = sys.argv[1] == "hold"
compiles = []
refreshes = []
refresh = base.BaseContext.refresh


def counted_refresh(self):
    refreshes.append(1)
    refresh(self)


base.BaseContext.refresh = counted_refresh


class Listener(event.Listener):
    def on_start(self, ev):
        if ev.data["dispatcher"] is kernel.scaled_sum:
            compiles.append(ev.data["args"])
            if hold:
                print("holding", flush=True)
                time.sleep(600)

    def on_end(self, ev):
        pass


event.register("numba:compile", Listener())
x = np.arange(4.0)
print("ready", flush=True)
value = kernel.scaled_sum(x)
hits = sum(kernel.scaled_sum.stats.cache_hits.values())
out = {"compiles": len(compiles), "hits": hits, "value": value, "refreshed": bool(refreshes)}
print(json.dumps(out), flush=True)
"""


def _start(folder, role: str) -> subprocess.Popen:
    env = os.environ | {
        "NUMBA_CACHE_DIR": str(folder / "cache"),
        "PYTHONPATH": os.pathsep.join([str(folder), str(ROOT)]),
    }
    return subprocess.Popen(
        [sys.executable, str(folder / "child.py"), role],
        cwd=folder,
        env=env,
        stdout=subprocess.PIPE,
        text=True,
    )


def test_one_compile_and_a_killed_holder_blocks_nobody(tmp_path):
    (tmp_path / "kernel.py").write_text(textwrap.dedent(KERNEL))
    (tmp_path / "child.py").write_text(textwrap.dedent(CHILD))
    holder = _start(tmp_path, "hold")
    waiters = []
    try:
        assert holder.stdout.readline() == "ready\n"
        assert holder.stdout.readline() == "holding\n"
        waiters = [_start(tmp_path, "wait") for _ in range(2)]
        for proc in waiters:
            assert proc.stdout.readline() == "ready\n"
        time.sleep(0.5)
        assert [proc.poll() for proc in waiters] == [None, None], "a waiter did not wait"
        holder.send_signal(signal.SIGKILL)
        holder.wait(timeout=10)
        outs = [json.loads(proc.communicate(timeout=60)[0]) for proc in waiters]
    finally:
        for proc in (holder, *waiters):
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    assert [proc.returncode for proc in waiters] == [0, 0]
    # 1*0 + 2*1 + 3*2 + 4*3 = 20, exactly, in both
    assert [out["value"] for out in outs] == [20.0, 20.0]
    assert sorted((out["compiles"], out["hits"]) for out in outs) == [(0, 1), (1, 0)]
    # the one that loads does so without numba's registry refresh (compile_lock's
    # load_cached), the one that compiles refreshes (numba's compile needs it)
    assert sorted((out["compiles"], out["refreshed"]) for out in outs) == [(0, False), (1, True)]


def test_no_lock_without_fcntl_or_a_writable_folder(monkeypatch):
    """No error, no lock: a lock file that cannot be created (its folder under a plain
    file), and no ``fcntl`` (the lock path is None: the call compiles as numba does)."""
    from solver import compile_lock

    with compile_lock._locked(os.path.join(os.devnull, "cache", "k.compile.lock")):
        pass

    class Dispatcher:
        _cache = type("Cache", (), {"_cache_path": "/tmp"})()
        py_func = test_no_lock_without_fcntl_or_a_writable_folder

    assert compile_lock._lock_path(Dispatcher(), ()) is not None
    monkeypatch.setattr(compile_lock, "fcntl", None)
    assert compile_lock._lock_path(Dispatcher(), ()) is None
