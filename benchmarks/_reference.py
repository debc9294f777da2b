"""What the benchmarks that replay captured calls share: a solver module as it was at
an earlier git revision (the plain reference beside the current code), the least CPU of
a few passes over the calls, and the ``--reference REV`` argument."""

from __future__ import annotations

import subprocess
import sys
import time
import types
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def module_at(rev: str, path: str, name: str) -> types.ModuleType:
    """The file ``path`` (relative to the repository) of git revision ``rev``, executed
    as a module called ``name`` (registered in ``sys.modules``: a dataclass of the
    module looks itself up there)."""
    git = ["git", "-C", str(ROOT), "show", f"{rev}:{path}"]
    text = subprocess.run(git, check=True, capture_output=True, text=True).stdout
    module = types.ModuleType(name)
    sys.modules[name] = module
    exec(compile(text, f"{rev}:{path}", "exec"), module.__dict__)
    return module


def timed(calls, fn, repeat: int = 2):
    """Least CPU [s] of ``repeat`` passes of ``fn`` over ``calls`` (``(args, kwargs)``
    pairs) with one BLAS thread, and the last pass's results."""
    from threadpoolctl import threadpool_limits

    best, out = np.inf, []
    with threadpool_limits(limits=1, user_api="blas"):
        for _ in range(repeat):
            t0 = time.process_time()
            out = [fn(*a, **k) for a, k in calls]
            best = min(best, time.process_time() - t0)
    return best, out


def arguments(default_rev: str) -> tuple[list[str], str]:
    """The command line's positional arguments and its ``--reference REV`` (else
    ``default_rev``)."""
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    rev = default_rev
    if "--reference" in sys.argv:
        rev = sys.argv[sys.argv.index("--reference") + 1]
        args.remove(rev)
    return args, rev
