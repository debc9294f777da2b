"""The finite slab on the layered ground (the tram study's slab/ground part), no rail.

Plate (guided-edge modes, ``solver.slab_ground.plate_modes``):
``M_i p_i q_i = F_i - M_i s_i`` with ``p_i = D (1 + i eta) k_i^4 - rho h w^2`` and
``M_i = int Phi_i^2 dA`` (Kirchhoff plate, Leissa 1969), where the ground traction under
the slab is ``sigma = sum_j s_j Phi_j``. Ground (Galerkin, ``mobility``):
``M_i q_i = sum_j Gamma_ij s_j``. Eliminating q:

    [diag(p) Gamma + diag(M)] s = F,   q = Gamma s / M                           (1)

which needs no inverse of Gamma and stays regular at 0 Hz, where the rigid mode has
p = 0. Each of the four parity classes of modes is solved on its own.

Discretisation (``Discretisation``): modes up to ``K_m = mode_factor * max(k_b, k_c)``
with ``k_b = (w_max^2 rho h / D)^(1/4)`` the slab bending wavenumber at the design
frequency and ``k_c = (mu / ((1 - nu) D))^(1/3)`` the static plate-on-ground wavenumber
(Biot 1937), extended to ``rayleigh_factor k_R`` (k_R the surface medium's Rayleigh
wavenumber at the design frequency) when the plate is less than
``rayleigh_stiffness_ratio`` times stiffer than the static ground there,
``(k_R / k_c)^3 < 200``: modes near k_R then still couple to the ground (a 10 x 4 m slab
on soft ground at 80 Hz: 8 % -> 3 %), whereas a Rayleigh wave much shorter than the slab's
waves meets only plate-dominated modes (the tram slab: ratio 2800), and at least
``min_modes_across`` half-waves across the slab's shorter side
(the ground traction's own resolution); radial quadrature to
``k_max = max(quadrature_factor K_m, 1.5 k_s, min_quadrature_periods 2 pi / L_short)`` so
the ground's Rayleigh pole and branch points at the design frequency and the main lobes
of the mode transforms lie inside, panels ``2 pi / D_slab`` wide. The omitted modes'
quasi-static part (residual flexibility, ``solver.slab_ground.residual``) is added to
every displacement on the slab (``Discretisation.residual_flexibility``, default on): the
modal sum at a point load otherwise converges only as ``K_m^-2``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from solver.damping import column, modulus_factor
from solver.errors import ModelInputError
from solver.ground.halfspace import rayleigh_wavenumber
from solver.ground.kernel import GroundKernel
from solver.scenario import Ground, SlabPlate
from solver.slab_ground.mobility import (
    PackedMobility,
    RadialQuadrature,
    RadialWeights,
    mobility_by_panel,
    mobility_full,
    mobility_matrices,
    mobility_rows,
    mode_positions,
    nested_maps,
    overlap_matrices,
    receiver_transforms,
    weighted_products,
)
from solver.slab_ground.plate_modes import PlateModes, mode_shape_1d, truncate
from solver.slab_ground.residual import ModalResidual

#: most frequencies whose unit line solutions are kept (the convergence check's grid)
UNIT_CACHE_FREQUENCIES = 16
#: packed angular overlaps larger than this [bytes] are not built for a grid of at most
#: ``PANEL_SUM_FREQUENCIES`` frequencies (a convergence check's finer level): its
#: mobilities are summed panel by panel instead (``mobility.mobility_by_panel``)
OVERLAP_BYTES_KEPT = 1e9
PANEL_SUM_FREQUENCIES = 64
#: below this relative size of ``F - M s`` a mode's displacement is taken as
#: ``Gamma s / M`` (:meth:`SlabGround.class_displacements`), not from the difference
CANCELLATION = 1.0 / 16.0
#: frequencies whose mobilities' real products (``mobility.weighted_products``) are formed
#: at once on the kept overlaps (whole chunks of ``Discretisation.frequency_chunk``)
PRODUCT_FREQUENCIES = 64


@dataclass(frozen=True)
class Discretisation:
    """Truncation and quadrature factors of the slab/ground model (module docstring)."""

    mode_factor: float = 2.5
    rayleigh_factor: float = 1.5
    rayleigh_stiffness_ratio: float = 200.0
    min_modes_across: int = 4
    quadrature_factor: float = 2.0
    min_quadrature_periods: float = 8.0
    angular_factor: float = 1.0
    panel_factor: float = 1.0
    frequency_chunk: int = 32
    #: add the omitted modes' quasi-static part (``solver.slab_ground.residual``)
    residual_flexibility: bool = True


class SlabGround:
    """Finite Kirchhoff slab on a layered ground: modes and ground mobilities, eq. (1).

    ``slab`` the plate, ``ground`` below it, ``design_frequency`` [Hz] the highest
    frequency the truncation is chosen for. Positions (x, y) on the surface are from the
    slab centre [m]; the rail line is at ``slab.rail_lateral_position``.
    """

    def __init__(
        self,
        slab: SlabPlate,
        ground: Ground,
        design_frequency: float,
        discretisation: Discretisation | None = None,
    ):
        for name in ("length", "width", "thickness", "youngs_modulus", "density"):
            if not getattr(slab, name) > 0:
                raise ModelInputError(f"slab.{name} must be positive")
        self.slab = slab
        self.kernel = GroundKernel(ground)
        self.design_frequency = float(design_frequency)
        self.discretisation = discretisation or Discretisation()
        d = self.discretisation
        # hysteretic D*; per frequency (any damping model): plate_stiffness
        self.bending_stiffness = slab.bending_stiffness * (1.0 + 1j * slab.loss_factor)
        self.mass_per_area = slab.density * slab.thickness
        omega = 2.0 * np.pi * self.design_frequency
        top = self.kernel.top
        self.k_bending = float((omega**2 * self.mass_per_area / slab.bending_stiffness) ** 0.25)
        g = float(np.real(1.0 / top.static_flexibility_factor()))  # mu / (1 - nu) [Pa]
        self.k_static = float((g / slab.bending_stiffness) ** (1.0 / 3.0))  # Biot (1937)
        short = min(slab.length, slab.width)
        k_modes = max(
            d.mode_factor * max(self.k_bending, self.k_static), d.min_modes_across * np.pi / short
        )
        self.k_rayleigh = float(np.real(rayleigh_wavenumber(top, omega))) if omega > 0 else 0.0
        # plate against static ground stiffness at k_R: D k_R^4 / (mu k_R / (1 - nu))
        plate_over_ground = (self.k_rayleigh / self.k_static) ** 3
        if 0.0 < plate_over_ground < d.rayleigh_stiffness_ratio:
            # modes near the Rayleigh wavenumber still couple to the ground: keep them
            k_modes = max(k_modes, d.rayleigh_factor * self.k_rayleigh)
        self.modes: PlateModes = truncate(slab.length, slab.width, k_modes)
        k_s = self.kernel.shear_wavenumber_max(self.design_frequency)
        k_max = max(
            d.quadrature_factor * k_modes,
            1.5 * k_s,
            d.min_quadrature_periods * 2.0 * np.pi / short,
        )
        self.diagonal = float(np.hypot(slab.length, slab.width))
        self.quadrature = RadialQuadrature(k_max, 2.0 * np.pi / self.diagonal / d.panel_factor)
        #: the mobilities' radial weights evaluated so far (the convergence check's are lent)
        self._weights = RadialWeights(self.quadrature, self.kernel)
        #: per parity class, its packed overlaps (``None`` for a class not yet computed)
        self._overlaps: list[np.ndarray | None] | None = None
        #: a coarser level whose overlaps this level's next panel pass fills (lend_overlaps)
        self._borrower: tuple[SlabGround, list[np.ndarray], list[np.ndarray]] | None = None
        #: per parity class, whether the modal system is solved for it (solve_only)
        self._solved = [True] * len(self.modes.classes)
        self._borrowed: list[bool] = []  # the borrower's classes the panel pass filled
        self._residual: ModalResidual | None = None
        self._line_cache: dict[bytes, np.ndarray] = {}  # the latest grid only
        self._receiver_cache: tuple | None = None  # the latest off-slab points only
        self._receiver_weights: dict[float, RadialWeights] = {}  # theirs, per depth
        self._unit_cache: tuple | None = None  # unit line solutions of a short grid
        y_rail = slab.rail_lateral_position
        if abs(y_rail) > 0.5 * slab.width:
            raise ModelInputError("slab.rail_lateral_position lies outside the slab width")
        self.n_values = np.arange(int(self.modes.n.max()) + 1)
        # unit x-mode line loads on the rail line: R[i, n] = delta(n_i, n) Y_mi(y_rail)
        y_shape = mode_shape_1d(self.modes.m, slab.width, np.array([y_rail]))[:, 0]
        self.line_rhs = (self.modes.n[:, None] == self.n_values[None, :]) * y_shape[:, None]

    def plate_stiffness(self, frequency: np.ndarray) -> complex | np.ndarray:
        """``D* = D F(eta, w)`` [N m] at ``frequency`` [Hz] (nf,): the complex scalar
        ``D (1 + i eta)`` when hysteretic, else (nf,) (:func:`solver.damping.modulus_factor`)."""
        slab = self.slab
        omega = 2.0 * np.pi * np.asarray(frequency, dtype=float)
        return slab.bending_stiffness * modulus_factor(slab.loss_factor, omega, slab.damping_model)

    @property
    def overlaps(self) -> list[np.ndarray]:
        """The frequency-independent angular overlaps (computed on first use, kept: a
        rail coupling built on this slab, e.g. with other pads, reuses them); the classes
        a finer level's pass did not lend (:meth:`lend_overlaps`) are computed here."""
        held = self._overlaps or [None] * len(self.modes.classes)
        missing = [a is None for a in held]
        if any(missing):
            own = overlap_matrices(
                self.modes, self.quadrature, self.discretisation.angular_factor, self._lent(),
                missing,
            )  # fmt: skip
            self._lent_done()
            held = [b if a is None else a for a, b in zip(held, own, strict=True)]
            self._overlaps = held
        return cast(list[np.ndarray], held)  # every class's, now

    def nested_in(self, fine: SlabGround) -> list[np.ndarray] | None:
        """Per parity class, where this level's packed overlaps lie among those of a finer
        level ``fine`` of the same slab and ground (``mobility.nested_maps``), or ``None``
        unless the levels are nested: every mode of this level a mode of ``fine``, and
        this level's radial nodes and panels (so their angular grids) ``fine``'s first
        ones, bitwise (the convergence check's pairs: the same panel width)."""
        q, qf = self.quadrature, fine.quadrature
        same = (
            self.slab == fine.slab
            and self.kernel.ground == fine.kernel.ground
            and self.discretisation.angular_factor == fine.discretisation.angular_factor
            and q.k.size <= qf.k.size
            and np.array_equal(q.edges, qf.edges[: q.edges.size])
            and np.array_equal(q.k, qf.k[: q.k.size])
        )
        return nested_maps(self.modes, fine.modes) if same else None

    def lend_overlaps(self, coarse: SlabGround | None) -> None:
        """Let this level's next pass over the radial panels (its kept overlaps or its
        panel-summed mobilities, :meth:`mobilities`) also give ``coarse``'s overlaps, when
        ``coarse`` is nested in it (:meth:`nested_in`) and has none yet: the sub-blocks of
        each panel's overlaps at ``coarse``'s modes, for its nodes (the same values as
        ``coarse``'s own pass; the convergence check's base level). ``None`` cancels."""
        self._borrower = None
        if coarse is None or coarse._overlaps is not None:
            return
        maps = coarse.nested_in(self)
        if maps is not None:
            nk = coarse.quadrature.k.size
            store = [np.empty((nk, c.size * (c.size + 1) // 2)) for c in coarse.modes.classes]
            self._borrower = (coarse, maps, store)
            self._borrowed = [c.size == 0 for c in coarse.modes.classes]

    def _lent(self):
        """The ``on_panel`` hook of a pass that fills the borrower's overlaps, or ``None``."""
        if self._borrower is None:
            return None
        _, maps, store = self._borrower
        nk = store[0].shape[0]
        filled = self._borrowed

        def on_panel(nodes: np.ndarray, packed: list) -> None:
            if nodes[-1] < nk:  # the coarse nodes are the first ones, whole panels
                for c, (a, index, out) in enumerate(zip(packed, maps, store, strict=True)):
                    if a is not None:
                        np.take(a, index, axis=1, out=out[nodes[0] : nodes[-1] + 1], mode="wrap")
                        filled[c] = True

        return on_panel

    def _lent_done(self) -> None:
        """After a pass with :meth:`_lent`'s hook: the borrower holds the overlaps of the
        classes the pass computed (those of a class it left out, :meth:`solve_only`, are
        the borrower's own to compute, :attr:`overlaps`)."""
        if self._borrower is not None:
            coarse, _, store = self._borrower
            coarse._overlaps = [
                a if done else None for a, done in zip(store, self._borrowed, strict=True)
            ]
            self._borrower = None

    def lend_receivers(self, coarse: SlabGround) -> None:
        """Give ``coarse`` (nested: :meth:`nested_in`) the transforms of the off-slab points
        this level last computed (:meth:`_receiver_transforms`), the sub-block at its modes
        and radial nodes, and their radial weights evaluated so far (the columns of its
        nodes), unless it holds its own: each entry is the same angular sum
        (``mobility.receiver_transforms``: the panels' angular grids depend on the
        distance and the panel only), each weight the same panel's integral. The classes
        this level left out (:meth:`solve_only`) ``coarse`` computes for itself."""
        if self._receiver_cache is None or coarse._receiver_cache is not None:
            return
        if coarse.discretisation.panel_factor != self.discretisation.panel_factor:
            return
        if coarse.nested_in(self) is None:
            return
        key, quad, b = self._receiver_cache
        coarse_quad = coarse._receiver_quadrature(np.frombuffer(key).reshape(-1, 2))
        nk = coarse_quad.k.size
        if not (
            nk <= quad.k.size
            and np.array_equal(coarse_quad.edges, quad.edges[: coarse_quad.edges.size])
            and np.array_equal(coarse_quad.k, quad.k[:nk])
        ):
            return
        pos = mode_positions(coarse.modes.n, coarse.modes.m, self.modes.n, self.modes.m)
        if pos is None:
            return
        lent = np.take(b[:, :nk], pos, axis=2)
        missing = [not solved for solved in self._solved]
        if any(missing):  # the classes this level left out (solve_only): coarse's own
            off = np.frombuffer(key).reshape(-1, 2)
            own = receiver_transforms(
                coarse.modes, coarse_quad, off, coarse.discretisation.angular_factor, missing
            )
            for idx, left_out in zip(coarse.modes.classes, missing, strict=True):
                if left_out:
                    lent[:, :, idx] = own[:, :, idx]
        coarse._receiver_cache = (key, coarse_quad, lent)
        coarse._receiver_weights = {
            z: w.nested(coarse_quad, coarse.kernel) for z, w in self._receiver_weights.items()
        }

    def lend_weights(self, coarse: SlabGround) -> None:
        """Give ``coarse`` (nested: :meth:`nested_in`) the mobilities' radial weights this
        level has evaluated (:class:`~solver.slab_ground.mobility.RadialWeights`), the
        columns of its nodes: the convergence check's frequencies, solved for both."""
        if coarse.nested_in(self) is not None:
            coarse._weights = self._weights.nested(coarse.quadrature, coarse.kernel)

    @property
    def residual(self) -> ModalResidual | None:
        """The omitted modes' quasi-static part (``solver.slab_ground.residual``), or
        ``None`` when ``discretisation.residual_flexibility`` is off."""
        if not self.discretisation.residual_flexibility:
            return None
        if self._residual is None:
            self._residual = ModalResidual(self)
        return self._residual

    def add_line_residual(self, frequency: np.ndarray, h: np.ndarray) -> np.ndarray:
        """``H + H_res`` in place for ``h`` (nf, nx, nx) of the retained modes [m/N]."""
        if self.residual is not None:
            diag = np.arange(self.n_values.size)
            h[:, diag, diag] += self.residual.line(frequency, self.n_values.size)
        return h

    def residual_on_slab(
        self, frequency: np.ndarray, points: np.ndarray, line_load: np.ndarray
    ) -> np.ndarray:
        """The omitted modes' displacement (nf, npts) [m/N] at ``points`` (npts, 2 or 3) [m] for
        the x-mode line loads ``line_load`` (nf, nx) on the rail line (those that gave
        the retained modes' q and s); zero off the slab, whose field is the retained
        tractions' (``solver.slab_ground.residual``)."""
        points = np.atleast_2d(np.asarray(points, dtype=float))
        out = np.zeros((np.size(frequency), points.shape[0]), dtype=complex)
        # a point at depth z > 0 (column 2) is in the ground: its field is the retained
        # tractions' (the omitted ones' short waves decay as exp(-K_m z) below the slab)
        depth = points[:, 2] if points.shape[1] > 2 else np.zeros(points.shape[0])
        on = self.on_slab(points[:, :2]) & (depth == 0.0)
        if self.residual is not None and np.any(on):
            res = self.residual.to_points(frequency, self.n_values.size, points[on, :2])
            out[:, on] = np.einsum("fn,fnp->fp", line_load, res)
        return out

    def remember_line(self, frequency: np.ndarray, h: np.ndarray) -> None:
        """Keep ``H`` of :meth:`line_modal_receptance` for the grid ``frequency`` (the
        latest grid only: bounded memory)."""
        self._line_cache = {np.asarray(frequency, dtype=float).tobytes(): h}

    def cached_line(self, frequency: np.ndarray) -> np.ndarray | None:
        """``H`` for ``frequency`` if the latest solve was on that grid, else None."""
        return self._line_cache.get(np.asarray(frequency, dtype=float).tobytes())

    def _panel_sum(self, nf: int) -> bool:
        """Whether the mobilities of ``nf`` frequencies are summed panel by panel, the
        overlaps not kept (a short grid on a level whose overlaps would be large and are
        not built yet: ``OVERLAP_BYTES_KEPT``)."""
        if self._overlaps is not None or nf > PANEL_SUM_FREQUENCIES:
            return False
        packed = sum(c.size * (c.size + 1) // 2 for c in self.modes.classes)
        return 8.0 * packed * self.quadrature.k.size > OVERLAP_BYTES_KEPT

    def mobilities(self, frequency: np.ndarray) -> list[np.ndarray | None]:
        """``Gamma(f)`` [m^5/N] per parity class, (nf, nc, nc), at ``frequency`` [Hz]
        (``mobility.mobility_matrices`` on the kept overlaps, or summed panel by panel
        for a short grid: :meth:`_panel_sum`, ``None`` for a class :meth:`solve_only`
        leaves out)."""
        weights = self._weights(frequency)
        if self._panel_sum(frequency.size):
            out = mobility_by_panel(
                self.modes, self.quadrature, weights, self.discretisation.angular_factor,
                self._lent(), self._solved,
            )  # fmt: skip
            self._lent_done()
            return out
        return mobility_matrices(weights, self.overlaps)

    def solve_only(self, x_load: float, nf: int) -> bool:
        """Solve only the parity classes a rail load at ``x_load`` [m] excites, for a grid
        of ``nf`` frequencies whose outputs all come from that load (the convergence
        check's refined level, ``convergence.outputs``), when that level's mobilities are
        summed panel by panel (:meth:`_panel_sum`: its overlaps are not kept, so the pass
        leaves the other classes out). A load at the slab centre, ``x_load = 0``, on the
        slab, rail and ground that are symmetric in x, is symmetric: its modal loads on
        the x-odd modes (n odd) are zero, ``X_n(0) = cos(n pi / 2)`` and the rail's pad
        load even in x, so their q and s are zero and are not solved (to round-off the
        same outputs: the omitted classes' terms are ``X_n(0) ~ 1e-16`` times their
        response). Returns whether classes were left out; :meth:`solve_all` undoes it."""
        if float(x_load) != 0.0 or not self._panel_sum(nf):
            return False
        self._solved = [c // 2 == 0 for c in range(len(self.modes.classes))]  # n even
        return True

    def solve_all(self) -> None:
        """Solve every class again (:meth:`solve_only` undone) and forget the solutions
        kept from the restricted solves."""
        self._solved = [True] * len(self.modes.classes)
        self._line_cache = {}
        self._unit_cache = None
        self._receiver_cache = None  # the omitted classes' transforms are zeros

    def solve_chunks(self, frequency: np.ndarray, rhs: np.ndarray):
        """Yield ``(slice, q, s)`` per frequency chunk for the modal loads ``rhs`` (nm, nr).

        ``q`` plate modal displacements [m/N per unit rhs], ``s`` traction coefficients
        [Pa per unit rhs], both (chunk, nm, nr); eq. (1). A short grid summed panel by
        panel (:meth:`_panel_sum`) is one chunk. The blocks of :meth:`class_solutions`.
        """
        norm = self.modes.norm
        for sl, parts in self.class_solutions(frequency, rhs):
            nf = sl.stop - sl.start
            q = np.zeros((nf, self.modes.count, rhs.shape[1]), dtype=complex)
            s = np.zeros_like(q)
            for idx, cols, gamma, s_c, _ in parts:
                block = block_index(idx, cols)
                s[block] = s_c
                q[block] = (mobility_full(gamma) @ s_c) / norm[idx][None, :, None]
            yield sl, q, s

    def class_solutions(self, frequency: np.ndarray, rhs: np.ndarray):
        """Yield ``(slice, parts)`` per frequency chunk of eq. (1) for the modal loads
        ``rhs`` (nm, nr): per parity class solved with a nonzero load, ``(idx, cols,
        gamma, s_c, p)``, its modes ``idx``, the load columns ``cols`` that reach it, its
        mobilities ``Gamma`` (chunk, nc, nc) [m^5/N] (an array, or on the kept overlaps a
        ``mobility.PackedMobility`` that unpacks the rows asked for), traction coefficients
        ``s_c``
        (chunk, nc, ncols) [Pa per unit rhs] (``q_c = Gamma s_c / M``) and the plate
        terms ``p`` (chunk, nc) [N/m^3]. A short grid summed panel by panel
        (:meth:`_panel_sum`) is one chunk.
        """
        norm = self.modes.norm
        kk4 = self.modes.wavenumber**4
        step = self.discretisation.frequency_chunk
        panel = self._panel_sum(frequency.size)
        if panel:
            step = max(step, frequency.size)
        # on the kept overlaps, the real products of PRODUCT_FREQUENCIES at a time (whole
        # chunks), each chunk's and class's system built from them when it is solved
        # (system.system_matrices: Gamma itself is not unpacked, its rows are when read)
        span = step * max(1, PRODUCT_FREQUENCIES // step)
        held, products, gammas = slice(0, 0), [], []
        # one system buffer kept over the chunks: the same values as new arrays, without
        # faulting in tens of megabytes of fresh temporaries per chunk and class; a
        # chunk's Gamma is valid until the next chunk is asked for
        sizes = [c.size for c in self.modes.classes]
        rows_max = min(step, frequency.size)
        system = np.empty(rows_max * max(sizes) ** 2, dtype=complex)
        if not panel:
            from solver.slab_ground.system import system_matrices  # compiled (numba)
        for start in range(0, frequency.size, step):
            f = frequency[start : start + step]
            omega2 = (2.0 * np.pi * f) ** 2
            plate = column(self.plate_stiffness(f))
            if panel:
                gammas = self.mobilities(f)
            elif start >= held.stop:
                held = slice(start, min(frequency.size, start + span))
                products = weighted_products(self._weights(frequency[held]), self.overlaps)
            rows = slice(start - held.start, start - held.start + f.size)
            parts = []
            for c, (idx, solved) in enumerate(zip(self.modes.classes, self._solved, strict=True)):
                if idx.size == 0 or not solved or (panel and gammas[c] is None):
                    continue
                cols = np.flatnonzero(np.any(rhs[idx] != 0, axis=0))
                if cols.size == 0:
                    continue
                p = plate * kk4[idx][None, :] - self.mass_per_area * omega2[:, None]
                if panel:
                    gamma = gammas[c]
                    mat = system[: gamma.size].reshape(gamma.shape)
                    np.multiply(p[:, :, None], gamma, out=mat)
                    mat.reshape(f.size, -1)[:, :: idx.size + 1] += norm[idx][None, :]  # diagonal
                else:  # Fortran-ordered matrices, from the products in one pass
                    gamma = PackedMobility(products[c], rows, idx.size)
                    mat = system_matrices(products[c], rows, p, norm[idx], system)
                b = np.broadcast_to(rhs[np.ix_(idx, cols)], (f.size, idx.size, cols.size))
                parts.append((idx, cols, gamma, np.linalg.solve(mat, b), p))
            yield slice(start, start + f.size), parts

    def class_displacements(
        self, idx: np.ndarray, cols: np.ndarray, gamma: np.ndarray, s_c: np.ndarray,
        p: np.ndarray, rhs: np.ndarray,
    ) -> np.ndarray:  # fmt: skip
        """``q_c = Gamma s_c / M`` (chunk, nc, ncols) [m per unit rhs] of a parity class
        (:meth:`class_solutions`' parts, ``rhs`` its loads (nm, nr)) from eq. (1)'s plate
        rows themselves, ``M p q = F - M s``: ``q = (F - M s) / (M p)``, ``O(nc ncols)``
        instead of the ``O(nc^2 ncols)`` of the product. Where that difference cancels
        (``|F - M s| < CANCELLATION (|F| + |M s|)``: the ground carries the load, a
        mode of small ``|p|`` at low frequency) or ``p = 0`` (the rigid mode at 0 Hz), the
        mode's row is ``Gamma s_c / M`` as before; so every entry is within
        ``~eps / CANCELLATION`` of the product's (round-off). The test reads the loaded
        entries only (``F != 0``: one per mode for the unit line loads), and ``q`` is
        formed in one array, ``M s``, then ``F - M s``, then the division, in place
        (the same values as three new arrays)."""
        norm = self.modes.norm[idx]
        load = rhs[np.ix_(idx, cols)]  # (nc, ncols)
        ii, jj = np.nonzero(load)  # the loaded entries, where the test applies
        ms_at = norm[ii][None, :] * s_c[:, ii, jj]  # (chunk, nnz): M s there
        q = np.multiply(norm[None, :, None], s_c)  # M s, then F - M s, then q
        np.subtract(load[None], q, out=q)
        diff_at = q[:, ii, jj]
        with np.errstate(divide="ignore", invalid="ignore"):
            np.divide(q, (p * norm[None, :])[:, :, None], out=q)
        cancels = np.abs(diff_at) < CANCELLATION * (np.abs(load[ii, jj])[None, :] + np.abs(ms_at))
        hit = np.zeros(idx.size, dtype=bool)
        hit[ii[np.any(cancels, axis=0)]] = True
        rows = np.flatnonzero(hit | np.any(p == 0, axis=0))
        if rows.size:
            q[:, rows] = (mobility_rows(gamma, rows) @ s_c) / norm[rows][None, :, None]
        return q

    def point_receptance(self, frequency: np.ndarray, x: float, y: float) -> np.ndarray:
        """Slab displacement at (x, y) per unit vertical point force there [m/N], (nf,)."""
        frequency = np.atleast_1d(np.asarray(frequency, dtype=float))
        phi = self.modes.shape([x], [y])  # (nm, 1)
        out = np.empty(frequency.size, dtype=complex)
        for sl, q, _ in self.solve_chunks(frequency, phi):
            out[sl] = q[:, :, 0] @ phi[:, 0]
        if self.residual is not None:
            out += self.residual.point(frequency, x, y)
        return out

    def line_modal_receptance(self, frequency: np.ndarray) -> np.ndarray:
        """Slab displacement on the rail line in x-mode n' per unit x-mode load n, (nf, nx, nx).

        ``H[n', n] = sum_(i: n_i = n') Y_mi(y_R) q_i(load n)`` [m/N] plus the omitted
        modes' diagonal ``H_res`` (``solver.slab_ground.residual``), computed exactly at
        every frequency of ``frequency`` [Hz]; the latest grid is cached, and on a short
        grid (at most ``UNIT_CACHE_FREQUENCIES``, the convergence check's) also the unit
        line loads' q and s (:meth:`unit_line_solution`), so that the receivers reuse the
        solve.
        """
        frequency = np.atleast_1d(np.asarray(frequency, dtype=float))
        key = frequency.tobytes()
        if key not in self._line_cache:
            h = np.empty((frequency.size, self.n_values.size, self.n_values.size), dtype=complex)
            keep = frequency.size <= UNIT_CACHE_FREQUENCIES
            if keep:
                shape = (frequency.size, self.modes.count, self.n_values.size)
                q_all, s_all = np.empty(shape, dtype=complex), np.empty(shape, dtype=complex)
            for sl, q, s in self.solve_chunks(frequency, self.line_rhs):
                h[sl] = self.line_rhs.T[None] @ q
                if keep:
                    q_all[sl], s_all[sl] = q, s
            self.remember_line(frequency, self.add_line_residual(frequency, h))
            if keep:
                self._unit_cache = (key, q_all, s_all)
        return self._line_cache[key]

    def unit_line_solution(self, frequency: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """q and s (nf, nm, nx) of the unit x-mode line loads at ``frequency`` if the latest
        short-grid :meth:`line_modal_receptance` solved them, else ``None``."""
        key = np.asarray(frequency, dtype=float).tobytes()
        if self._unit_cache is not None and self._unit_cache[0] == key:
            return self._unit_cache[1], self._unit_cache[2]
        return None

    def on_slab(self, points: np.ndarray) -> np.ndarray:
        """Whether each (x, y) [m] lies on the slab (edges included)."""
        points = np.atleast_2d(points)
        tol = 1e-9 * self.diagonal
        return (np.abs(points[:, 0]) <= 0.5 * self.slab.length + tol) & (
            np.abs(points[:, 1]) <= 0.5 * self.slab.width + tol
        )

    def _receiver_transforms(self, off: np.ndarray):
        """The radial quadrature for off-slab points (npts, 2) [m] and their transforms
        ``B`` (``mobility.receiver_transforms``); the latest points' are kept (the
        convergence check and the receivers' series ask for the same ones)."""
        key = np.ascontiguousarray(off, dtype=float).tobytes()
        if self._receiver_cache is None or self._receiver_cache[0] != key:
            quad = self._receiver_quadrature(off)
            b = receiver_transforms(
                self.modes, quad, off, self.discretisation.angular_factor, self._solved
            )
            self._receiver_cache = (key, quad, b)
            self._receiver_weights = {}
        return self._receiver_cache[1], self._receiver_cache[2]

    def _receiver_weights_at(self, quad: RadialQuadrature, depth: float) -> RadialWeights:
        """The radial weights at ``depth`` [m] of the latest off-slab points' quadrature
        ``quad`` (:meth:`_receiver_transforms`), those evaluated so far held."""
        if depth not in self._receiver_weights:
            self._receiver_weights[depth] = RadialWeights(quad, self.kernel, depth)
        return self._receiver_weights[depth]

    def _receiver_quadrature(self, off: np.ndarray) -> RadialQuadrature:
        """Radial panels for off-slab points (npts, 2) [m]: one period ``2 pi / radius``
        of the transforms' fastest oscillation wide, ``radius`` from the slab's far corner."""
        radius = 0.5 * self.diagonal + float(np.hypot(off[:, 0], off[:, 1]).max())
        return RadialQuadrature(
            self.quadrature.k_max, 2.0 * np.pi / radius / self.discretisation.panel_factor
        )

    def surface_from_modal(
        self, frequency: np.ndarray, q: np.ndarray, s: np.ndarray, points: np.ndarray
    ) -> np.ndarray:
        """Ground displacement (nf, npts) from modal displacements q and tractions s (nf, nm).

        ``points`` (npts, 2 or 3): x, y [m] from the slab centre and the depth z [m] below
        the surface (column 2; 0 or absent: the surface). On the slab at z = 0: the
        plate's modal sum. Elsewhere, and at any depth z > 0 (under the slab too): the
        ground field of the modal traction ``w = sum_l c_l(f, z) sum_i B_li s_i``, the
        weights ``c_l`` of the depth kernel ``N_z`` (:meth:`RadialQuadrature.weights`).
        """
        points = np.atleast_2d(np.asarray(points, dtype=float))
        depth = points[:, 2] if points.shape[1] > 2 else np.zeros(points.shape[0])
        on = self.on_slab(points[:, :2]) & (depth == 0.0)
        out = np.empty((frequency.size, points.shape[0]), dtype=complex)
        out[:, on] = q @ self.modes.shape(points[on, 0], points[on, 1])
        off = ~on
        if np.any(off):
            quad, b = self._receiver_transforms(points[off, :2])
            for z in np.unique(depth[off]):
                sel = depth[off] == z
                c = self._receiver_weights_at(quad, float(z))(frequency)  # (nf, nnodes)
                # w_p(f) = sum_l c_l(f) sum_i B_pli s_i(f): the modal sum as a product first
                bs = s @ np.swapaxes(b[sel], 1, 2)  # (npts, nf, nnodes)
                out[:, np.flatnonzero(off)[sel]] = np.einsum("fl,pfl->fp", c, bs)
        return out


def block_index(rows: np.ndarray, cols: np.ndarray) -> tuple:
    """The index of the (rows, cols) block of a stacked (nf, nm, nr) array: slices where the
    indices are evenly spaced (a parity class's modes are contiguous, its line loads every
    other x-mode number), so the block is a strided view instead of a gathered copy."""
    r, c = _as_slice(rows), _as_slice(cols)
    if r is None or c is None:
        return (slice(None), rows[:, None], cols[None, :])
    return (slice(None), r, c)


def _as_slice(index: np.ndarray) -> slice | None:
    """``index`` (ascending, distinct) as an equal slice, or ``None`` if it is not evenly
    spaced."""
    if index.size == 1:
        return slice(int(index[0]), int(index[0]) + 1)
    step = int(index[1] - index[0])
    if step <= 0 or np.any(np.diff(index) != step):
        return None
    return slice(int(index[0]), int(index[-1]) + 1, step)
