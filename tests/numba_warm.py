"""Compile the solver's numba kernels into the cache once, before the test processes
need them (``tests/conftest.py`` starts this in the background in the xdist controller).

On a fresh checkout every process that first calls a ``cache=True`` kernel compiles it
(numba does not wait for another process's compile): the time-domain loop alone cost
~15 s of CPU per process (17.4 s for the first short run in a process against 2.8 s with
the cache written), and the suite's two test processes and its services' workers each
paid it. Here tiny runs of every shared scenario, of the NORM contact and of a tunnel
compile the kernels they use (the same argument types, so the cached specialisations
are the ones the tests load); with the cache already written this costs the imports and
the tiny runs only."""

from __future__ import annotations

import copy
import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")


def _tiny(doc: dict, contact: str | None = None) -> dict:
    doc = copy.deepcopy(doc)
    doc["analysis"]["frequency"] = {"min": "10 Hz", "max": "500 Hz", "step": "10 Hz"}
    td = doc["analysis"].get("time_domain", {})
    if td.get("enabled"):
        td.update({"track_length": "0.5 m", "sample_rate": "10 kHz"})
        td.pop("duration", None)
        if contact:
            td["contact"] = contact
    return doc


def documents() -> list[dict]:
    """Tiny runs that reach every compiled kernel of the solver, first those of the
    suite's first (costliest) tests, the shared scenarios through the service."""
    import json
    from pathlib import Path

    from tests.conftest import load_raw, scenario_paths

    # the tram scenarios (slab on ground) are left out: their tiny runs cost 15.5 and
    # 7.4 s of CPU with the cache written and compile no kernel the others do not
    names = [p.stem for p in scenario_paths() if not p.stem.startswith("tram_")]
    docs = [_tiny(load_raw(name)) for name in names]
    # Kalker's NORM contact (contact_norm: grid, table, coupled steps)
    docs.append(_tiny(load_raw("ballasted_two_layer_continuous"), contact="norm"))
    # a tunnel (pip ring modes, the half-space correction)
    tunnel = Path(__file__).parent / "data" / "tunnel" / "tunnel_halfspace_tiny.json"
    docs.append(json.loads(tunnel.read_text()))
    return docs


def stamp() -> str:
    """What numba's cache of the solver depends on: numba's and Python's versions and
    every solver source file's path, modification time and size (numba's own index
    key), and this file's."""
    import hashlib
    import sys
    from importlib.metadata import version
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256(f"{version('numba')} {sys.version}".encode())
    for path in [Path(__file__).resolve(), *sorted((root / "solver").rglob("*.py"))]:
        st = path.stat()
        h.update(f"{path} {st.st_mtime_ns} {st.st_size}\n".encode())
    return h.hexdigest()


def main() -> None:
    """Compile, unless a warm-up of these very sources already filled this cache (its
    stamp in ``NUMBA_CACHE_DIR``): then nothing is imported or run (0.05 s, not ~8 s of
    CPU)."""
    from pathlib import Path

    folder = os.environ.get("NUMBA_CACHE_DIR")
    done = Path(folder) / "railvib-warm.stamp" if folder else None
    key = stamp()
    if done is not None and done.is_file() and done.read_text() == key:
        return

    from app.schema import validate
    from solver.chain import run

    for doc in documents():
        run(validate(doc).to_solver())
    if done is not None:
        done.parent.mkdir(parents=True, exist_ok=True)
        done.write_text(key)


if __name__ == "__main__":
    main()
