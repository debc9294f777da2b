"""CPU time of ``railvib run`` before the solver starts and in it (issue 11, start-up).

    .venv/bin/python benchmarks/bench_startup.py ROOT SCENARIO.json

``ROOT`` is a checkout (this one, or another to compare: its ``app`` and ``solver`` are
imported from there). Prints the process CPU time up to ``solver.chain.run``, in it
(lazy imports of the solver included) and in all; report ``uptime`` beside it.
"""

from __future__ import annotations

import contextlib
import io
import resource
import sys
import time


def main() -> None:
    if len(sys.argv) != 3 or sys.argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        sys.exit(0 if sys.argv[1:] in (["-h"], ["--help"]) else 2)
    root, scenario = sys.argv[1], sys.argv[2]
    sys.path.insert(0, root)
    sys.argv = ["railvib", "run", scenario, "-o", "/dev/null"]
    import app.cli
    import solver.chain as chain

    assert app.cli.__file__.startswith(root), app.cli.__file__
    marks: dict[str, float] = {}
    original = chain.run

    def run(*args, **kwargs):
        marks["start"] = time.process_time()
        out = original(*args, **kwargs)
        marks["end"] = time.process_time()
        return out

    chain.run = run
    with contextlib.redirect_stderr(io.StringIO()):
        app.cli.main()
    usage = resource.getrusage(resource.RUSAGE_SELF)
    print(
        f"{root}: before the solver {marks['start']:.2f} s CPU, solver "
        f"{marks['end'] - marks['start']:.2f} s, total {time.process_time():.2f} s "
        f"(user {usage.ru_utime:.2f}, sys {usage.ru_stime:.2f})"
    )


if __name__ == "__main__":
    main()
