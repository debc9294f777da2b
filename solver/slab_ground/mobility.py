"""Cross-modal ground mobilities of the slab modes, by radial product integration.

The ground under the slab is loaded by the traction ``sigma = sum_j s_j Phi_j``; the
Galerkin projection of its surface displacement on mode i is ``sum_j Gamma_ij s_j`` with

    Gamma_ij(f) = (1 / 4 pi^2) int int N(|k|, f) conj(Phi^_i(k)) Phi^_j(k) d^2k        (1)

(Parseval; N the ground's surface kernel, ``solver.ground``). In polar coordinates
``Gamma = (1 / 4 pi^2) int_0^inf N(k, f) k A_ij(k) dk`` with the purely geometric angular
overlap ``A_ij(k) = int_0^2pi Xt_ni Xt_nj (k cos t) Yt_mi Yt_mj (k sin t) dt`` (real for
modes of one parity class; zero between classes). A is computed once per slab at the
Gauss-Legendre nodes of radial panels and represented on each panel by its Lagrange
interpolant; for each frequency the kernel enters only through the product-integration
weights ``c_l(f) = (1 / 4 pi^2) int N(k, f) k l_l(k) dk``, evaluated on a sub-grid that is
fine where the Rayleigh pole and the branch points lie. Then
``Gamma(f) = sum_l c_l(f) A(k_l)``: one matrix product over all frequencies.

The angular integrals use the midpoint rule on a quarter circle (the integrand is even in
k_x and in k_y), which is the trapezoidal rule on the full circle and converges
exponentially once the number of points exceeds the angular bandwidth ``k D`` (D the slab
diagonal). The radial panels are one period ``2 pi / D`` of the fastest oscillation of A
wide, with 10 nodes each; Gamma matches a plain Cartesian quadrature of (1) to ~1e-6
(tests/test_slab_ground.py, benchmarks/bench_slab_ground.py). The ground takes vertical
traction only (smooth, "relaxed" contact under the slab).
References: Sneddon (1951), Fourier Transforms, ch. 2 (the 2D Fourier/Hankel pair);
Davis & Rabinowitz (1984), Methods of Numerical Integration, 2nd ed. (trapezoidal rule
for periodic integrands; product integration).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from solver.errors import ModelInputError
from solver.ground.kernel import GroundKernel
from solver.slab_ground.plate_modes import PlateModes, mode_phase, mode_transform_1d

#: Gauss-Legendre nodes per radial panel
PANEL_ORDER = 10
#: Gauss-Legendre points per integration interval of the product-integration weights
SUBGRID_POINTS = 24
#: widest interval near the poles, in pole half-widths (24 points over 4 half-widths)
POLE_SPAN = 4.0


def _lagrange_matrix(nodes: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Values of the Lagrange basis on ``nodes`` at ``points``: (len(points), len(nodes))."""
    diff = nodes[:, None] - nodes[None, :]
    np.fill_diagonal(diff, 1.0)
    bary = 1.0 / np.prod(diff, axis=1)
    d = points[:, None] - nodes[None, :]
    exact = np.abs(d) <= 1e-15  # np.isclose(d, 0, atol=1e-15) for finite d, without its checks
    d = np.where(exact, 1.0, d)
    terms = bary[None, :] / d
    out = terms / terms.sum(axis=1, keepdims=True)  # barycentric formula, 2nd form
    rows = exact.any(axis=1)
    out[rows] = exact[rows].astype(float)
    return out


class RadialQuadrature:
    """Radial panels on [0, k_max] [rad/m] and the product-integration weights of a kernel.

    ``panel_width`` [rad/m]; nodes ``k`` shape (npanels * PANEL_ORDER,).
    """

    def __init__(self, k_max: float, panel_width: float):
        npanels = max(1, int(np.ceil(k_max / panel_width)))
        self.edges = np.linspace(0.0, npanels * panel_width, npanels + 1)
        self.width = float(self.edges[1] - self.edges[0])
        t, _ = np.polynomial.legendre.leggauss(PANEL_ORDER)
        self.reference_nodes = t
        self.k = (self.edges[:-1, None] + 0.5 * self.width * (t[None, :] + 1.0)).ravel()
        self._sub_tau, self._sub_w = np.polynomial.legendre.leggauss(SUBGRID_POINTS)
        self._whole_lagrange: np.ndarray | None = None  # (npanels, SUB, order), on first use

    def _panel_lagrange(self) -> np.ndarray:
        """The Lagrange basis at the sub-grid of each whole panel (an interval that is the
        panel itself, frequency-independent): (npanels, SUBGRID_POINTS, PANEL_ORDER),
        row by row the values :meth:`weights` computes for such an interval."""
        if self._whole_lagrange is None:
            lo, hi = self.edges[:-1], self.edges[1:]
            half = 0.5 * (hi - lo)
            k = lo[:, None] + half[:, None] * (self._sub_tau[None, :] + 1.0)
            t = (k - lo[:, None]) / (0.5 * self.width) - 1.0
            lag = _lagrange_matrix(self.reference_nodes, t.ravel())
            self._whole_lagrange = lag.reshape(t.shape + (-1,))
        return self._whole_lagrange

    @property
    def k_max(self) -> float:
        return float(self.edges[-1])

    @property
    def npanels(self) -> int:
        return self.edges.size - 1

    def subintervals(self, kernel: GroundKernel, frequency: float) -> np.ndarray:
        """Integration intervals (n, 3) = (panel, lo, hi) [rad/m] at ``frequency`` [Hz].

        Each panel is one interval, except below ``1.5 k_s,max`` (the branch points and
        the surface-wave poles), which is cut into pieces at most ``POLE_SPAN`` pole
        half-widths ``eta k_s,min / 2`` wide, so that the sub-grid resolves the poles at
        every frequency, however small k_s is against the panel width.
        """
        lo, hi = self.edges[:-1], self.edges[1:]
        panels = np.arange(self.npanels)
        if frequency <= 0.0:
            return np.stack([panels, lo, hi], axis=1)
        eta = _min_loss_factor(kernel)
        if eta < 1e-3:
            raise ModelInputError(
                "real-axis wavenumber integration needs ground loss factors >= 0.001"
            )
        half_width = 0.5 * eta * kernel.shear_wavenumber_min(frequency)  # ~ Im k_R
        near = 1.5 * kernel.shear_wavenumber_max(frequency)
        step = POLE_SPAN * half_width
        # below `near`: n equal pieces up to top = min(hi, near) (np.linspace's points,
        # lo + j (top - lo) / n), then the rest of the panel (top, hi) if any
        below = lo < near
        top = np.where(below, np.minimum(hi, near), hi)
        pieces = np.where(below, np.ceil((top - lo) / step), 1.0).astype(int)
        count = pieces + (below & (top < hi))
        panel = np.repeat(panels, count)
        j = np.arange(panel.size) - np.repeat(np.cumsum(count) - count, count)
        n, width = pieces[panel], (top - lo)[panel] / pieces[panel]
        start, end = lo[panel] + j * width, lo[panel] + (j + 1) * width
        end = np.where(j == n - 1, top[panel], end)
        rest = j == n  # the part of the panel above `near`
        start, end = np.where(rest, top[panel], start), np.where(rest, hi[panel], end)
        return np.stack([panel, start, end], axis=1).astype(float)

    def weights(
        self, kernel: GroundKernel, frequency: np.ndarray, depth: float = 0.0
    ) -> np.ndarray:
        """``c_l(f) = (1/4pi^2) int N(k, f) k l_l(k) dk`` [m/Pa rad^2/m^2], (nf, nnodes).

        ``depth`` z [m] > 0: ``N`` is the vertical displacement at z per vertical surface
        traction, ``N_z`` of :meth:`GroundKernel.flexibility` (an interface put at z in
        the layer matrices; Lamb's closed form on a half-space), so the weights give the
        field at depth z (it decays as ``exp(-k z)``: the surface's panels serve)."""
        frequency = np.atleast_1d(np.asarray(frequency, dtype=float))
        out = np.zeros((frequency.size, self.npanels, PANEL_ORDER), dtype=complex)
        tau, w = self._sub_tau, self._sub_w
        half_panel = 0.5 * self.width
        for i, f in enumerate(frequency):
            iv = self.subintervals(kernel, float(f))
            panel = iv[:, 0].astype(int)
            half = 0.5 * (iv[:, 2] - iv[:, 1])
            k = iv[:, 1:2] + half[:, None] * (tau[None, :] + 1.0)  # (nint, SUB)
            # the panels' own sub-grids (above the poles) have the same basis values at
            # every frequency: kept (_panel_lagrange); the pieces near the poles are new
            whole = (iv[:, 1] == self.edges[panel]) & (iv[:, 2] == self.edges[panel + 1])
            lag = np.empty(k.shape + (PANEL_ORDER,))
            lag[whole] = self._panel_lagrange()[panel[whole]]
            if not np.all(whole):
                t = (k[~whole] - self.edges[panel[~whole]][:, None]) / half_panel - 1.0
                lag[~whole] = _lagrange_matrix(self.reference_nodes, t.ravel()).reshape(
                    t.shape + (-1,)
                )
            n_k = kernel.flexibility(float(f), k, depth=float(depth))
            integrand = n_k * k * (half[:, None] * w[None, :])
            contrib = np.einsum("is,isg->ig", integrand, lag)
            np.add.at(out[i], panel, contrib)
        return out.reshape(frequency.size, -1) / (4.0 * np.pi**2)  # eq. (1)


#: frequencies whose radial weights :class:`RadialWeights` keeps from earlier calls (the
#: convergence check's grid, solved in chunks, is at most 40)
WEIGHT_ROWS_KEPT = 64


class RadialWeights:
    """The weights ``c_l(f)`` of one quadrature, kernel and depth
    (:meth:`RadialQuadrature.weights`) that a run has evaluated, for its later calls at
    the same frequencies: those of the latest call and those lent by a finer level
    (:meth:`nested`). Each frequency's row is evaluated on its own, so a row taken from
    here is bitwise the one :meth:`RadialQuadrature.weights` gives (the convergence
    check's frequencies: its levels' weights, the internal grid's receivers)."""

    def __init__(self, quadrature: RadialQuadrature, kernel: GroundKernel, depth: float = 0.0):
        self.quadrature, self.kernel, self.depth = quadrature, kernel, float(depth)
        empty = (np.zeros(0), np.zeros((0, quadrature.k.size), dtype=complex))
        self._latest = self._lent = empty

    def __call__(self, frequency: np.ndarray) -> np.ndarray:
        """``c_l(f)`` (nf, nnodes) at ``frequency`` [Hz]: the rows held, the others
        evaluated; the result is held as the latest call's."""
        frequency = np.atleast_1d(np.asarray(frequency, dtype=float))
        out = np.empty((frequency.size, self.quadrature.k.size), dtype=complex)
        todo = np.ones(frequency.size, dtype=bool)
        for known, rows in (self._lent, self._latest):
            hit = todo & np.isin(frequency, known)
            if np.any(hit):
                out[hit] = rows[np.searchsorted(known, frequency[hit])]
                todo &= ~hit
        if np.any(todo):
            out[todo] = self.quadrature.weights(self.kernel, frequency[todo], self.depth)
        self._hold(frequency, out)
        return out

    def _hold(self, frequency: np.ndarray, rows: np.ndarray) -> None:
        """Hold the rows of the latest call, and those of earlier calls while the total
        stays within ``WEIGHT_ROWS_KEPT`` frequencies (a grid solved in chunks); sorted
        by frequency for the look-up."""
        old_f, old_rows = self._latest
        keep = ~np.isin(old_f, frequency)
        if frequency.size + np.count_nonzero(keep) <= WEIGHT_ROWS_KEPT:
            frequency = np.concatenate([old_f[keep], frequency])
            rows = np.concatenate([old_rows[keep], rows])
        order = np.argsort(frequency, kind="stable")
        self._latest = (frequency[order], rows[order])

    def nested(self, coarse: RadialQuadrature, kernel: GroundKernel) -> RadialWeights:
        """The weights of ``coarse`` on ``kernel`` (the same ground), whose nodes are this
        quadrature's first (the same panels: ``SlabGround.nested_in``), lent the rows this
        one holds (their first columns: a node's weight depends on its panel alone)."""
        out = RadialWeights(coarse, kernel, self.depth)
        nk = coarse.k.size
        f = np.concatenate([self._lent[0], self._latest[0]])
        rows = np.concatenate([self._lent[1], self._latest[1]])[:, :nk]
        f, first = np.unique(f, return_index=True)
        out._lent = (f, rows[first])
        return out


def _min_loss_factor(kernel: GroundKernel) -> float:
    media = (*kernel.layers, kernel.halfspace)
    return float(min(np.imag(m.shear_modulus) / np.real(m.shear_modulus) for m in media))


def angular_points(k: float, radius: float, factor: float = 1.0) -> int:
    """Quarter-circle midpoint count for angular bandwidth ``k * radius`` [-]."""
    return int(np.ceil(factor * (1.1 * k * radius + 24.0) / 4.0))


def _panel_batches(quadrature: RadialQuadrature):
    """Node indices of each radial panel and the panel's largest wavenumber [rad/m]."""
    order = quadrature.reference_nodes.size
    for p in range(quadrature.npanels):
        yield np.arange(p * order, (p + 1) * order), float(quadrature.edges[p + 1])


def panel_overlaps(
    modes: PlateModes,
    quadrature: RadialQuadrature,
    angular_factor: float = 1.0,
    into: Callable[[np.ndarray], list[np.ndarray | None]] | None = None,
    classes: Sequence[bool] | None = None,
):
    """Yield ``(nodes, packed)`` per radial panel: the panel's node indices and, per parity
    class, the angular overlaps ``A_ij(k_l)`` [m^4] of its nodes, (G, nc (nc + 1) / 2) in
    the order of ``np.triu_indices(nc)`` (``None`` for an empty class, and for a class
    ``classes`` leaves out: ``classes[c]`` whether class c is wanted, default all; the
    transforms are evaluated for the wanted classes' mode numbers only, each value the
    same as with all). ``into(nodes)``, if given, returns per class the
    (G, nc (nc + 1) / 2) array each panel's overlaps are written to (the caller's storage:
    no copy), else each panel's are new arrays.

    ``A_ij(k) = int_0^2pi Phi^_i Phi^_j dtheta`` on the panel's own angular grid: the
    midpoint rule on a quarter circle (= the trapezoidal rule on the full circle, the
    transforms' parities), ``angular_points(k_top, diagonal)`` points. Per node the
    symmetric product is one BLAS ``dsyrk`` (half a general product's work), and its
    triangle is gathered by :func:`packed_index` (bitwise the same as ``p @ p.T``)."""
    from scipy.linalg.blas import dsyrk

    diagonal = float(np.hypot(modes.length, modes.width))
    wanted = [True] * len(modes.classes) if classes is None else list(classes)
    chosen = [idx for idx, w in zip(modes.classes, wanted, strict=True) if w]
    picked = np.concatenate(chosen) if chosen else np.zeros(0, dtype=int)
    n_all = np.unique(modes.n[picked])  # the mode numbers the wanted classes use
    m_all = np.unique(modes.m[picked])
    packs = [packed_index(c.size)[0] for c in modes.classes]
    works = [np.zeros((c.size, c.size), order="F") for c in modes.classes]
    # the transforms' products of each class, p (G, nc, nq), in two buffers kept for the
    # pass (sized for its widest panel) instead of new arrays per panel and class: the
    # same values, without the page faults of fresh multi-megabyte temporaries (stiff
    # tram's refined level, 2 x 363 modes over 90 panels: 0.75 -> 0.12 s CPU)
    order = quadrature.reference_nodes.size
    widest = order * angular_points(float(quadrature.edges[-1]), diagonal, angular_factor)
    buffers = [
        (np.empty(widest * c.size), np.empty(widest * c.size)) if w else None
        for c, w in zip(modes.classes, wanted, strict=True)
    ]
    for nodes, k_top in _panel_batches(quadrature):
        nq = angular_points(k_top, diagonal, angular_factor)
        theta = (np.arange(nq) + 0.5) * (0.5 * np.pi / nq)
        weight = 2.0 * np.pi / nq  # midpoint on a quarter = trapezoid on the full circle
        k = quadrature.k[nodes][:, None]
        xt = _transforms_at(n_all, modes.length, k * np.cos(theta))  # (G, n_max + 1, nq)
        yt = _transforms_at(m_all, modes.width, k * np.sin(theta))
        packed: list[np.ndarray | None] = []
        targets = into(nodes) if into is not None else None
        for c, idx in enumerate(modes.classes):
            if idx.size == 0 or not wanted[c]:
                packed.append(None)
                continue
            shape = (nodes.size, idx.size, nq)
            size = nodes.size * idx.size * nq
            first, second = buffers[c]
            # p = xt[:, n] * yt[:, m], (G, nc, nq), written over the kept buffers
            p = np.take(xt, modes.n[idx], axis=1, out=first[:size].reshape(shape), mode="wrap")
            p *= np.take(yt, modes.m[idx], axis=1, out=second[:size].reshape(shape), mode="wrap")
            target = None if targets is None else targets[c]
            out = np.empty((nodes.size, packs[c].size)) if target is None else target
            work = works[c]
            for g in range(nodes.size):
                # lower triangle of weight p p^T (Fortran order): its transpose's upper.
                # p[g].T is Fortran-contiguous (no copy for BLAS) and trans=1 is the
                # same product, written over `work` (beta = 0: not read; one array per
                # class for the whole pass instead of a new one per node); take's mode
                # "wrap" (the indices are in range) writes to `out` directly, where
                # "raise" would buffer it
                low = dsyrk(weight, p[g].T, beta=0.0, c=work, lower=1, trans=1, overwrite_c=1)
                np.take(low.T.reshape(-1), packs[c], out=out[g], mode="wrap")
            packed.append(out)
        yield nodes, packed


def _transforms_at(numbers: np.ndarray, length: float, k: np.ndarray) -> np.ndarray:
    """``Xt_n(k)`` (:func:`mode_transform_1d`) at ``k`` (G, nq) [rad/m] as (G, n_max + 1, nq),
    indexed by the mode number n itself, evaluated for ``numbers`` only (the other rows
    are left unset); elementwise, so each value is the one all the numbers give."""
    top = int(numbers.max(initial=0)) + 1
    if numbers.size == top:  # all of 0..n_max
        return np.swapaxes(mode_transform_1d(numbers, length, k), 0, 1)
    out = np.empty((k.shape[0], top, k.shape[1]))
    if numbers.size:
        out[:, numbers] = np.swapaxes(mode_transform_1d(numbers, length, k), 0, 1)
    return out


def packed_index(nc: int) -> tuple[np.ndarray, np.ndarray]:
    """Flat indices of a packed symmetric (nc, nc) matrix: ``upper`` (nc (nc + 1) / 2,),
    the positions ``i nc + j`` of ``np.triu_indices(nc)`` (what packing gathers), and
    ``full`` (nc nc,), for each entry (i, j) its place among the packed values (what
    unpacking gathers: ``packed[..., full]``, one ``np.take`` instead of two scattered
    assignments)."""
    cached = _PACKED_INDEX.get(nc)
    if cached is None:
        iu, ju = np.triu_indices(nc)
        full = np.empty((nc, nc), dtype=np.intp)
        full[iu, ju] = full[ju, iu] = np.arange(iu.size)
        cached = (iu * nc + ju, full.reshape(-1))
        if len(_PACKED_INDEX) >= 16:  # a few slab levels at a time: bounded
            _PACKED_INDEX.clear()
        _PACKED_INDEX[nc] = cached
    return cached


_PACKED_INDEX: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def overlap_matrices(
    modes: PlateModes,
    quadrature: RadialQuadrature,
    angular_factor: float = 1.0,
    on_panel: Callable[[np.ndarray, list], None] | None = None,
    classes: Sequence[bool] | None = None,
) -> list[np.ndarray | None]:
    """Angular overlaps ``A_ij(k_l)`` [m^4] per parity class, packed upper triangles.

    Returns a list over the classes of (nnodes, nc (nc + 1) / 2) arrays in the order of
    ``np.triu_indices(nc)`` (:func:`panel_overlaps`), ``None`` for a class ``classes``
    leaves out (default: all wanted). The nodes of a panel share the panel's angular
    grid. ``on_panel(nodes, packed)`` sees each panel's overlaps (:func:`panel_overlaps`'
    pairs), e.g. to take a nested level's from them (:func:`nested_maps`).
    """
    wanted = [True] * len(modes.classes) if classes is None else list(classes)
    out = [
        np.empty((quadrature.k.size, c.size * (c.size + 1) // 2)) if w else None
        for c, w in zip(modes.classes, wanted, strict=True)
    ]

    def into(nodes: np.ndarray) -> list[np.ndarray | None]:
        # a panel's nodes are contiguous
        return [None if o is None else o[nodes[0] : nodes[-1] + 1] for o in out]

    for nodes, packed in panel_overlaps(modes, quadrature, angular_factor, into, wanted):
        if on_panel is not None:
            on_panel(nodes, packed)
    return out


def nested_maps(coarse: PlateModes, fine: PlateModes) -> list[np.ndarray] | None:
    """Where a coarse level's packed overlaps lie among a finer level's: per parity class,
    the indices (ncc (ncc + 1) / 2,) into the fine class's packed triangle of the coarse
    pairs (i <= j), or ``None`` unless every coarse mode is a mode of the fine level (the
    same slab; truncations by wavenumber are nested). With the same radial nodes and
    angular grids, ``A_coarse(k_l) = A_fine(k_l)[maps]``: each entry is the same angular
    sum of the same two transforms (bitwise with OpenBLAS's dsyrk, whose entries do not
    depend on the other rows)."""
    if (coarse.length, coarse.width) != (fine.length, fine.width):
        return None
    maps = []
    for cc, cf in zip(coarse.classes, fine.classes, strict=True):
        pos = mode_positions(coarse.n[cc], coarse.m[cc], fine.n[cf], fine.m[cf])
        if pos is None:
            return None
        iu, ju = np.triu_indices(cc.size)
        maps.append(packed_index(cf.size)[1][pos[iu] * cf.size + pos[ju]])
    return maps


def mode_positions(
    n: np.ndarray, m: np.ndarray, n_fine: np.ndarray, m_fine: np.ndarray
) -> np.ndarray | None:
    """Positions of the modes (n, m) among (n_fine, m_fine) (both in the truncation's
    order, ascending in (n, m) within a class), or ``None`` if one is missing."""
    width = int(max(np.max(m, initial=0), np.max(m_fine, initial=0))) + 1
    key, key_fine = n * width + m, n_fine * width + m_fine
    order = np.argsort(key_fine, kind="stable")
    at = np.minimum(np.searchsorted(key_fine[order], key), max(key_fine.size - 1, 0))
    if key_fine.size == 0 or np.any(key_fine[order][at] != key):
        return None
    return order[at]


def _unpack(packed: np.ndarray, nc: int) -> np.ndarray:
    """Symmetric (nf, nc, nc) from packed upper triangles (nf, nc (nc + 1) / 2)."""
    return np.take(packed, packed_index(nc)[1], axis=1).reshape(packed.shape[0], nc, nc)


def _weighted(weights: np.ndarray, a: np.ndarray) -> np.ndarray:
    """``sum_l c_l A_l`` (nf, npacked) complex for complex ``weights`` (nf, nl) and real
    packed overlaps ``a`` (nl, npacked): one real product of the stacked real and
    imaginary parts."""
    nf = weights.shape[0]
    both = np.concatenate([weights.real, weights.imag], axis=0) @ a  # (2 nf, npacked)
    out = np.empty((nf, a.shape[1]), dtype=complex)  # the same values as re + 1j im
    out.real, out.imag = both[:nf], both[nf:]
    return out


def weighted_products(weights: np.ndarray, overlaps: list[np.ndarray]) -> list[np.ndarray]:
    """Per class the real product (2 nf, npacked) of the stacked real and imaginary parts
    of ``weights`` (nf, nl) with the packed overlaps ``a`` (nl, npacked): rows ``:nf`` the
    real parts of ``sum_l c_l A_l``, rows ``nf:`` the imaginary parts (:func:`_weighted`'s
    product; a row does not depend on the others, so the values are bitwise those of a
    product over fewer frequencies, and a taller product runs nearer the core's peak:
    measured 24 -> 30 GFlop/s from 32 to 64 frequencies, one core)."""
    stacked = np.concatenate([weights.real, weights.imag], axis=0)
    return [stacked @ a for a in overlaps]


def unpack_products(
    both: np.ndarray, rows: slice, out: np.ndarray | None = None, work: np.ndarray | None = None
) -> np.ndarray:
    """``Gamma`` (nrows, nc, nc) complex of the frequencies ``rows`` of a class's
    :func:`weighted_products` ``both``: the same values as ``_unpack(_weighted(...))``.
    ``out`` (at least nrows nc nc complex) and ``work`` (at least nrows nc (nc + 1) / 2
    complex), if given, are flat buffers the result and the packed complex values are
    written to (a caller's, kept over its chunks: no fresh temporaries to fault in)."""
    nf = both.shape[0] // 2
    nc = int(round((np.sqrt(8 * both.shape[1] + 1) - 1) / 2))
    re, im = both[rows], both[nf + rows.start : nf + rows.stop]
    if work is None:
        packed = np.empty(re.shape, dtype=complex)  # then one take of the complex values
    else:
        packed = work[: re.size].reshape(re.shape)
    packed.real, packed.imag = re, im
    if out is None:
        return _unpack(packed, nc)
    gamma = out[: re.shape[0] * nc * nc].reshape(re.shape[0], nc * nc)
    np.take(packed, packed_index(nc)[1], axis=1, out=gamma, mode="wrap")
    return gamma.reshape(re.shape[0], nc, nc)


class PackedMobility:
    """``Gamma`` (nrows, nc, nc) of one chunk of frequencies and one class, held as its
    rows ``rows`` of the real products ``both`` (``mobility.weighted_products``) and
    unpacked on demand: the same values as ``mobility.unpack_products(both, rows)``.
    Valid while ``both`` is (its span of frequencies)."""

    def __init__(self, both: np.ndarray, rows: slice, nc: int):
        self.both, self.slice, self.nc = both, rows, nc
        self.shape = (rows.stop - rows.start, nc, nc)

    def rows(self, index: np.ndarray) -> np.ndarray:
        """``Gamma[:, index]`` (nrows, len(index), nc) complex."""
        nf = self.both.shape[0] // 2
        at = packed_index(self.nc)[1].reshape(self.nc, self.nc)[index]
        out = np.empty((self.shape[0], len(index), self.nc), dtype=complex)
        out.real = self.both[self.slice][:, at]
        out.imag = self.both[nf + self.slice.start : nf + self.slice.stop][:, at]
        return out

    def full(self) -> np.ndarray:
        """``Gamma`` (nrows, nc, nc) complex, a new array."""
        return unpack_products(self.both, self.slice)


def mobility_rows(gamma: np.ndarray | PackedMobility, index: np.ndarray) -> np.ndarray:
    """``Gamma[:, index]`` of a class's mobilities, an array or :class:`PackedMobility`."""
    return gamma.rows(index) if isinstance(gamma, PackedMobility) else gamma[:, index]


def mobility_full(gamma: np.ndarray | PackedMobility) -> np.ndarray:
    """``Gamma`` (nrows, nc, nc) of an array or :class:`PackedMobility`."""
    return gamma.full() if isinstance(gamma, PackedMobility) else gamma


def mobility_matrices(
    weights: np.ndarray, overlaps: list[np.ndarray], chunk: int = 64
) -> list[np.ndarray]:
    """``Gamma(f) = sum_l c_l(f) A(k_l)`` [m^5/N] per class: list of (nf, nc, nc).

    ``overlaps`` packed as :func:`overlap_matrices` returns them; Gamma is symmetric.
    """
    nf = weights.shape[0]
    out = []
    for a in overlaps:
        nc = int(round((np.sqrt(8 * a.shape[1] + 1) - 1) / 2))
        g = np.empty((nf, nc, nc), dtype=complex)
        for start in range(0, nf, chunk):
            g[start : start + chunk] = _unpack(_weighted(weights[start : start + chunk], a), nc)
        out.append(g)
    return out


#: radial nodes whose overlaps :func:`mobility_by_panel` gathers before each product
PANEL_GROUP_NODES = 100


def mobility_by_panel(
    modes: PlateModes,
    quadrature: RadialQuadrature,
    weights: np.ndarray,
    angular_factor: float = 1.0,
    on_panel: Callable[[np.ndarray, list], None] | None = None,
    classes: Sequence[bool] | None = None,
) -> list[np.ndarray | None]:
    """:func:`mobility_matrices` without keeping the overlaps: ``Gamma(f)`` (nf, nc, nc)
    [m^5/N] per class summed over groups of about ``PANEL_GROUP_NODES`` radial nodes as
    :func:`panel_overlaps` yields them, for ``weights`` (nf, nnodes) of a few
    frequencies (memory O((nf + PANEL_GROUP_NODES) nc^2) instead of O(nnodes nc^2); the
    same sum, so the same values to round-off). The real and imaginary parts of the
    weights are one real matrix (as :func:`_weighted`), and each group's product is
    added to the running sums by BLAS ``dgemm`` itself (``beta = 1``): no temporary per
    group. ``on_panel`` and ``classes`` as in :func:`overlap_matrices` (``None`` for a
    class left out)."""
    from scipy.linalg.blas import dgemm

    nf = weights.shape[0]
    wanted = [True] * len(modes.classes) if classes is None else list(classes)
    stacked = np.asfortranarray(np.concatenate([weights.real, weights.imag], axis=0))
    sizes = [
        c.size * (c.size + 1) // 2 if w else 0 for c, w in zip(modes.classes, wanted, strict=True)
    ]
    sums = [np.zeros((2 * nf, n), order="F") for n in sizes]  # real parts, then imaginary
    order = quadrature.reference_nodes.size
    rows = max(order, PANEL_GROUP_NODES - PANEL_GROUP_NODES % order)
    buffers = [np.empty((rows, n)) for n in sizes]
    held: list[np.ndarray] = []

    def flush() -> None:
        if held:
            nodes = np.concatenate(held)
            w = np.asfortranarray(stacked[:, nodes])
            for total, buffer in zip(sums, buffers, strict=True):
                if buffer.shape[1]:  # total += w @ buffer, in place (buffer^T is Fortran)
                    dgemm(1.0, w, buffer[: nodes.size].T, 1.0, total, trans_b=1, overwrite_c=1)
            held.clear()

    def into(nodes: np.ndarray) -> list[np.ndarray | None]:
        start = sum(h.size for h in held)  # after the previous panel's flush, if any
        return [b[start : start + nodes.size] for b in buffers]

    for nodes, _packed in panel_overlaps(modes, quadrature, angular_factor, into, wanted):
        if on_panel is not None:
            on_panel(nodes, _packed)
        start = sum(h.size for h in held)
        held.append(nodes)
        if start + 2 * nodes.size > rows:
            flush()
    flush()
    return [
        _unpack(g[:nf] + 1j * g[nf:], c.size) if w else None
        for g, c, w in zip(sums, modes.classes, wanted, strict=True)
    ]


def receiver_transforms(
    modes: PlateModes,
    quadrature: RadialQuadrature,
    points: np.ndarray,
    angular_factor: float = 1.0,
    classes: Sequence[bool] | None = None,
) -> np.ndarray:
    """``B_li = int Phi^_i(k_l, t) exp(-i k_l (x cos t + y sin t)) dt`` [m^2], (npts, nnodes, nm).

    ``points`` (npts, 2) [m] from the slab centre; the ground displacement there is
    ``w = sum_l c_l(f) sum_i B_li s_i``. Trapezoidal rule on the full circle; the
    separable mode transforms make it ``Xt diag(e) Yt^T`` per node. ``classes`` as in
    :func:`overlap_matrices`: the modes of a class left out get zeros.
    """
    points = np.atleast_2d(np.asarray(points, dtype=float))
    half_diag = 0.5 * float(np.hypot(modes.length, modes.width))
    wanted = [True] * len(modes.classes) if classes is None else list(classes)
    chosen = [idx for idx, w in zip(modes.classes, wanted, strict=True) if w]
    picked = np.sort(np.concatenate(chosen)) if chosen else np.zeros(0, dtype=int)
    every = picked.size == modes.count
    n, m = modes.n[picked], modes.m[picked]
    phase = mode_phase(n) * mode_phase(m)
    n_all, m_all = np.unique(n), np.unique(m)  # all of 0..max when every mode is wanted
    rows, cols = np.searchsorted(n_all, n), np.searchsorted(m_all, m)
    shape = (points.shape[0], quadrature.k.size, modes.count)
    out = np.empty(shape, dtype=complex) if every else np.zeros(shape, dtype=complex)
    if picked.size == 0:
        return out
    radius = half_diag + float(np.hypot(points[:, 0], points[:, 1]).max())
    for nodes, k_top in _panel_batches(quadrature):
        nt = 4 * angular_points(k_top, radius, angular_factor)
        theta = np.arange(nt) * (2.0 * np.pi / nt)
        k = quadrature.k[nodes][:, None]
        kx, ky = k * np.cos(theta), k * np.sin(theta)  # (G, nt)
        xt = np.moveaxis(mode_transform_1d(n_all, modes.length, kx), 0, 1)  # (G, nx, nt)
        yt = np.swapaxes(np.moveaxis(mode_transform_1d(m_all, modes.width, ky), 0, 1), 1, 2)
        for p, (x, y) in enumerate(points):
            e = np.exp(-1j * (kx * x + ky * y)) * (2.0 * np.pi / nt)
            # (G, nx, ny): the real and imaginary parts as two real products
            sep = np.empty((k.shape[0], xt.shape[1], yt.shape[2]), dtype=complex)
            sep.real, sep.imag = (xt * e.real[:, None, :]) @ yt, (xt * e.imag[:, None, :]) @ yt
            if every:
                out[p, nodes] = phase * sep[:, rows, cols]
            else:
                out[p, nodes[:, None], picked[None, :]] = phase * sep[:, rows, cols]
    return out
