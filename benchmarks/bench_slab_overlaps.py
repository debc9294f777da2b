"""CPU of the slab/ground model's angular overlaps and mobilities against plain references.

For the tram slab on soft ground at the level its result uses (886 modes, 700 radial
nodes) and on stiff ground at its defaults (655 modes), prints the CPU seconds
(``time.process_time``; state ``uptime`` beside them) and the largest relative
difference of:

1. the packed overlaps ``A_ij(k_l)`` (``mobility.overlap_matrices``: one ``dsyrk`` per node
   and one gather of its triangle) against the plain general product ``p @ p.T`` of each
   node and the triangle taken by ``np.triu_indices`` fancy indexing;
2. the unpacked mobilities (``mobility._unpack``: one ``np.take``) against two scattered
   assignments of the triangle;
3. the panel-summed mobilities at the convergence check's frequencies
   (``mobility.mobility_by_panel``: products added in place by ``dgemm``; the stiff
   tram's check level, 1453 modes, takes this path) against the kept overlaps'
   ``mobility_matrices`` (the same sum in one product);
4. the convergence check's pair (``--lend``): the refined level's panel pass at the
   check frequencies with and without lending the nested base level its overlaps
   (``SlabGround.lend_overlaps``: sub-blocks of each panel's), against the base level's
   own ``overlap_matrices``; the lent overlaps' largest difference from its own.
   Peak memory ~1.5 GB.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_slab_overlaps.py [--lend]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from app.schema import load_scenario, solver_scenario
from solver.slab_ground import mobility
from solver.slab_ground.convergence import check_bands, refined
from solver.slab_ground.plate_modes import mode_transform_1d
from solver.slab_ground.slab import Discretisation, SlabGround

SHARED = Path("/work/shared/scenarios")


def plain_overlaps(modes, quadrature) -> list[np.ndarray]:
    """The reference of 1.: ``p @ p.T`` per node, triangles by fancy indexing."""
    diagonal = float(np.hypot(modes.length, modes.width))
    n_all = np.arange(int(modes.n.max()) + 1)
    m_all = np.arange(int(modes.m.max()) + 1)
    packs = [np.triu_indices(c.size) for c in modes.classes]
    out = [np.empty((quadrature.k.size, c.size * (c.size + 1) // 2)) for c in modes.classes]
    for nodes, k_top in mobility._panel_batches(quadrature):
        nq = mobility.angular_points(k_top, diagonal)
        theta = (np.arange(nq) + 0.5) * (0.5 * np.pi / nq)
        k = quadrature.k[nodes][:, None]
        xt = np.swapaxes(mode_transform_1d(n_all, modes.length, k * np.cos(theta)), 0, 1)
        yt = np.swapaxes(mode_transform_1d(m_all, modes.width, k * np.sin(theta)), 0, 1)
        for c, idx in enumerate(modes.classes):
            p = xt[:, modes.n[idx]] * yt[:, modes.m[idx]]
            a = (2.0 * np.pi / nq) * (p @ np.swapaxes(p, 1, 2))
            out[c][nodes] = a[:, packs[c][0], packs[c][1]]
    return out


def plain_unpack(packed: np.ndarray, nc: int) -> np.ndarray:
    """The reference of 2.: two scattered assignments of the triangle."""
    iu = np.triu_indices(nc)
    g = np.empty((packed.shape[0], nc, nc), dtype=packed.dtype)
    g[:, iu[0], iu[1]] = packed
    g[:, iu[1], iu[0]] = packed
    return g


def _cpu(fn, *args):
    t0 = time.process_time()
    out = fn(*args)
    return out, time.process_time() - t0


def _each(unpack, packed: list[np.ndarray], sizes: list[int]) -> list[np.ndarray]:
    return [unpack(p, n) for p, n in zip(packed, sizes, strict=True)]


def _rel(a: list[np.ndarray], b: list[np.ndarray]) -> float:
    return max(float(np.max(np.abs(x - y)) / np.max(np.abs(x))) for x, y in zip(a, b, strict=True))


def lend() -> None:
    """4. of the module docstring."""
    for name in ("tram_slab_soft_ground", "tram_slab_stiff_ground_stiff_pad"):
        sc = solver_scenario(load_scenario(SHARED / f"{name}.json"))
        args = (sc.track.slab_plate, sc.ground, sc.analysis.frequency_max)
        d = Discretisation()
        f, _, _ = check_bands(sc.analysis.frequencies)
        fine = SlabGround(*args, refined(d))
        _, t_alone = _cpu(fine.mobilities, f)
        fine = SlabGround(*args, refined(d))
        base = SlabGround(*args, d)
        fine.lend_overlaps(base)
        _, t_lent = _cpu(fine.mobilities, f)
        own = SlabGround(*args, d)
        mine, t_own = _cpu(getattr, own, "overlaps")
        print(f"{name}: base {base.modes.count} modes in the check level's {fine.modes.count}; "
              f"the check level's pass {t_alone:.2f} s alone, {t_lent:.2f} s lending; the "
              f"base level's own overlaps {t_own:.2f} s; max difference "
              f"{_rel(mine, base.overlaps):.1e}")  # fmt: skip


def main() -> None:
    if "--lend" in sys.argv[1:]:
        lend()
        return
    for name, level in (("tram_slab_soft_ground", 1), ("tram_slab_stiff_ground_stiff_pad", 0)):
        sc = solver_scenario(load_scenario(SHARED / f"{name}.json"))
        d = Discretisation()
        for _ in range(level):
            d = refined(d)
        slab = SlabGround(sc.track.slab_plate, sc.ground, sc.analysis.frequency_max, d)
        modes, quad = slab.modes, slab.quadrature
        print(f"{name}, level {level}: {modes.count} modes, {quad.k.size} radial nodes")
        ref, t_ref = _cpu(plain_overlaps, modes, quad)
        fast, t_fast = _cpu(mobility.overlap_matrices, modes, quad)
        print(f"  1. overlaps: plain {t_ref:.2f} s, dsyrk {t_fast:.2f} s; "
              f"max difference {_rel(ref, fast):.1e}")  # fmt: skip
        del ref
        f, _, _ = check_bands(sc.analysis.frequencies)
        weights = quad.weights(slab.kernel, f)
        packed = [mobility._weighted(weights, a) for a in fast]
        sizes = [c.size for c in modes.classes]
        g_ref, t_ref = _cpu(_each, plain_unpack, packed, sizes)
        g_fast, t_fast = _cpu(_each, mobility._unpack, packed, sizes)
        print(f"  2. unpacking {f.size} frequencies: scattered {t_ref:.3f} s, take "
              f"{t_fast:.3f} s; max difference {_rel(g_ref, g_fast):.1e}")  # fmt: skip
        kept, t_kept = _cpu(mobility.mobility_matrices, weights, fast)
        del fast
        panel, t_panel = _cpu(mobility.mobility_by_panel, modes, quad, weights)
        print(f"  3. mobilities at {f.size} frequencies: kept overlaps {t_kept:.2f} s (after "
              f"1.), panel sums {t_panel:.2f} s (overlaps included); max difference "
              f"{_rel(kept, panel):.1e}")  # fmt: skip


if __name__ == "__main__":
    main()
