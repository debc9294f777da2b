"""Compile the solver's numba kernels into the cache once, before the test processes
need them (``tests/conftest.py`` starts this in the background in the xdist controller).

On a fresh checkout the first process that calls a ``cache=True`` kernel compiles it
(``solver.compile_lock`` makes the others that need it meanwhile wait and load it; numba
alone does not): the time-domain loop alone cost ~15 s of CPU (17.4 s for the first
short run in a process against 2.8 s with the cache written), and before the lock the
suite's two test processes and its services' workers could each pay it. Here tiny
runs of every shared scenario, of the NORM contact and of a tunnel
compile the kernels they use (the same argument types, so the cached specialisations
are the ones the tests load), with the periodic track's lattice sums forced onto their
compiled loop and a layered ground's kernel beside (which the full runs and the tests
reach, the tiny runs not); with the cache already written this costs the imports and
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
    """Tiny runs that reach every compiled kernel of the solver, in the order the suite's
    first tests (the costliest, handed out first: tests/conftest.py) need them: a Hertz
    run (the time-domain loop, ~14 s of CPU cold; the lattice sums with
    :func:`_lattice_sums_compiled`), then Kalker's NORM contact (contact_norm: grid,
    table, coupled steps, and the loop's NORM specialisation, ~16 s; tests/
    test_time_domain_norm is among the first), the other shared scenarios (no kernel
    of their own), a tunnel last (pip ring modes, the half-space correction, ~10 s:
    the tunnel tests come late)."""
    import json
    from pathlib import Path

    from tests.conftest import load_raw, scenario_paths

    # the tram scenarios (slab on ground) are left out: their tiny runs cost 15.5 and
    # 7.4 s of CPU with the cache written and compile no kernel the others do not
    names = [p.stem for p in scenario_paths() if not p.stem.startswith("tram_")]
    first = "ballasted_flat_300kmh"
    names.sort(key=lambda name: name != first)
    docs = [_tiny(load_raw(name)) for name in names]
    docs.insert(1, _tiny(load_raw("ballasted_two_layer_continuous"), contact="norm"))
    # a tunnel (pip ring modes, the half-space correction)
    tunnel = Path(__file__).parent / "data" / "tunnel" / "tunnel_halfspace_tiny.json"
    docs.append(json.loads(tunnel.read_text()))
    return docs


def _lattice_sums_compiled() -> None:
    """The periodic track's lattice sums by their compiled loop at any size (in this
    process only): a tiny run sums too few values for it (``COMPILED_ABOVE``), the
    full scenario runs of the suite's first tests and of its services' workers do not
    (~1.5 s of CPU to compile, in every process that first needs it)."""
    from solver.track import periodic

    periodic.COMPILED_ABOVE = 0


def _layered_ground() -> None:
    """The layered ground's compiled layer matrices (``solver.ground.layered_fast``,
    ~3.4 s of CPU cold) and stacked small solves (``solver.ground.small_solve``, ~1.4 s:
    the static kernels), which no tiny run reaches and the layered-ground tests of
    several modules do: the surface and a depth kernel of the metro scenario's
    two-layer ground at one frequency, and at 0 Hz."""
    import numpy as np

    from app.schema import validate
    from solver.ground.kernel import GroundKernel
    from tests.conftest import load_raw

    ground = validate(load_raw("metro_slab_resilient_wheel")).to_solver().ground
    kernel = GroundKernel(ground)
    k = np.linspace(0.05, 2.0, 8)
    for frequency in (20.0, 0.0):
        kernel.flexibility(frequency, k)
        kernel.flexibility(frequency, k, depth=1.0)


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

    _lattice_sums_compiled()
    docs = documents()
    for doc in docs[:2]:  # Hertz, NORM
        run(validate(doc).to_solver())
    _layered_ground()
    for doc in docs[2:]:
        run(validate(doc).to_solver())
    if done is not None:
        done.parent.mkdir(parents=True, exist_ok=True)
        done.write_text(key)


if __name__ == "__main__":
    main()
