"""Child processes as Linux lists them: ``/proc/PID/task/TID/children`` (Linux 3.5+,
CONFIG_PROC_CHILDREN), one read per thread instead of a stat read of every process on
the host (``app.supervise.processes``, the test suite's CPU accounting)."""

from __future__ import annotations

import os


def children_files(pid: int) -> list[int] | None:
    """The children of ``pid`` from its threads' children files; [] for a process gone
    meanwhile; None where the kernel has no such files (then read every process)."""
    try:
        tasks = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return [] if os.path.isdir("/proc/self/task") else None
    out: list[int] = []
    for task in tasks:
        try:
            with open(f"/proc/{pid}/task/{task}/children") as f:
                out += map(int, f.read().split())
        except FileNotFoundError:
            if task == str(pid):
                return None  # no children files in this kernel
        except OSError:
            pass  # a thread that ended meanwhile
    return out
