"""The slab on the ground under a rail (the tram study's track) as a TrackModel.

The slab/ground part is :class:`solver.slab_ground.slab.SlabGround` (plate modes and
ground mobilities, its eq. (1)); this module couples the rail to it. The rail is either
the simplified rail (``rail_springs``, ``rail_model: simplified_springs``): rail-head
receptance ``alpha_R(x_r - x_l) + G_s(x_r, x_l)``, with ``G_s`` the slab displacement
under the rail line for the pad line load, seen through the same load spreading
(reciprocal); or the rail with mass (``rail_beam``, ``rail_model: beam``): ``g(x_r - x_l)
+ c(x_r)^T H b(x_l)`` with the rail on a rigid base ``g``, its projections ``c`` and the
coupled slab loads ``b = (I - M H)^-1 c`` (``rail_beam`` eq. (3)); ``G_s`` is then the
slab's part ``c^T H b``. A model
with other pads on the same slab and ground shares the slab part (``base``): its angular
overlaps and modal solutions are computed once, held by whoever holds the slab part.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from solver.errors import ModelInputError, UnsupportedModel
from solver.scenario import Ground, Scenario, SlabPlate, Track
from solver.slab_ground.plate_modes import mode_shape_1d
from solver.slab_ground.rail_beam import BeamRail
from solver.slab_ground.rail_springs import SimplifiedRail
from solver.slab_ground.slab import Discretisation, SlabGround, block_index

#: frequency nodes of the rail's load spreading on long grids with viscous pads
SPREAD_NODES = 33
#: most internal grid points (finer scenario grids are interpolated from this many)
MAX_INTERNAL = 1000
#: a receiver at depth z under the slab is warned about when k_max z is below this
#: (the traction's truncated wavenumbers reach it as exp(-k_max z) > 1e-3)
SHALLOW_DECAY = 7.0

__all__ = ["MAX_INTERNAL", "Discretisation", "SlabOnGround", "build_slab_on_ground", "rail_for"]


class SlabOnGround:
    """Finite Kirchhoff slab on a layered ground under a simplified rail.

    ``slab`` the plate, ``ground`` below it, ``rail`` the simplified rail (or ``None``
    for the bare slab), ``design_frequency`` [Hz] the highest frequency the truncation
    is chosen for; ``base`` an existing slab part of the same slab, ground, design
    frequency and discretisation to share. Positions x along the rail line and (x, y) on
    the surface are from the slab centre [m].
    """

    def __init__(
        self,
        slab: SlabPlate,
        ground: Ground,
        rail: SimplifiedRail | BeamRail | None,
        design_frequency: float,
        discretisation: Discretisation | None = None,
        *,
        internal_step: float | None = None,
        internal_grid: np.ndarray | None = None,
        reference_position: float = 0.0,
        base: SlabGround | None = None,
    ):
        if base is None:
            base = SlabGround(slab, ground, design_frequency, discretisation)
        elif (base.slab, base.kernel.ground, base.design_frequency) != (
            slab,
            ground,
            float(design_frequency),
        ) or (discretisation is not None and discretisation != base.discretisation):
            raise ValueError("base is the slab part of another slab, ground or truncation")
        self.base = base
        self.rail = rail
        self.reference_position = float(reference_position)
        step = internal_step or max(base.design_frequency / 500.0, 0.05)
        grid = np.arange(0.0, base.design_frequency + 0.5 * step, step)
        if internal_grid is not None:
            grid = np.union1d(grid[grid < np.min(internal_grid)], internal_grid)
        self._internal_frequency = np.unique(np.concatenate([[0.0], grid]))
        self._internal_state: tuple | None = None
        #: (frequency, H, q, s, line loads) of the latest :meth:`solve_exact` grid
        self._exact_state: tuple | None = None
        #: convergence check (``solver.slab_ground.convergence``) and limits met
        self.convergence: dict[str, Any] = {}
        self.warnings: list[str] = []

    def with_rail(self, rail: SimplifiedRail | BeamRail | None) -> SlabOnGround:
        """The same slab on the same ground (shared) under another rail."""
        b = self.base
        return SlabOnGround(
            b.slab, b.kernel.ground, rail, b.design_frequency, b.discretisation,
            internal_grid=self._internal_frequency, reference_position=self.reference_position,
            base=b,
        )  # fmt: skip

    # -- the slab part's choices, for the summary and the callers ----------------------

    slab = property(lambda self: self.base.slab)
    kernel = property(lambda self: self.base.kernel)
    design_frequency = property(lambda self: self.base.design_frequency)
    discretisation = property(lambda self: self.base.discretisation)
    modes = property(lambda self: self.base.modes)
    quadrature = property(lambda self: self.base.quadrature)
    overlaps = property(lambda self: self.base.overlaps)
    n_values = property(lambda self: self.base.n_values)
    bending_stiffness = property(lambda self: self.base.bending_stiffness)
    mass_per_area = property(lambda self: self.base.mass_per_area)
    k_bending = property(lambda self: self.base.k_bending)
    k_static = property(lambda self: self.base.k_static)
    k_rayleigh = property(lambda self: self.base.k_rayleigh)
    diagonal = property(lambda self: self.base.diagonal)

    @property
    def attrs(self) -> dict:
        """Truncation and quadrature choices (:func:`slab_summary`)."""
        return slab_summary(self)

    def point_receptance(self, frequency: np.ndarray, x: float, y: float) -> np.ndarray:
        """Slab displacement at (x, y) per unit vertical point force there [m/N], (nf,)."""
        return self.base.point_receptance(frequency, x, y)

    def line_modal_receptance(self, frequency: np.ndarray) -> np.ndarray:
        """The slab part's ``H`` (:meth:`SlabGround.line_modal_receptance`)."""
        return self.base.line_modal_receptance(frequency)

    def on_slab(self, points: np.ndarray) -> np.ndarray:
        """Whether each (x, y) [m] lies on the slab (edges included)."""
        return self.base.on_slab(points)

    # -- the rail on the slab ----------------------------------------------------------

    def _line_pass(self, frequency: np.ndarray, x_load: float | None):
        """H (nf, nx, nx) (the omitted modes' part included) and, for a unit rail force at
        ``x_load``, q and s (nf, nm) and its x-mode line loads (nf, nx).

        Per parity class (``SlabGround.class_solutions``) the unit line loads' ``q_c``
        from the plate rows of eq. (1) (``SlabGround.class_displacements``, not the
        ``nc^2 ncols`` product ``Gamma s_c / M``), ``H[cols, cols] += R_c^T q_c`` and, for
        the rail force's line loads ``l``, ``s = s_c l[cols]``, ``q = q_c l[cols]``."""
        b = self.base
        nx = b.n_values.size
        h = np.empty((frequency.size, nx, nx), dtype=complex)
        q_out = s_out = load_out = None
        if x_load is not None:
            spread = self._spread(frequency, np.array([float(x_load)]))  # (nf, nx, 1)
            q_out = np.zeros((frequency.size, b.modes.count), dtype=complex)
            s_out = np.zeros_like(q_out)
            load_out = np.empty((frequency.size, nx), dtype=complex)
        rhs = b.line_rhs
        for sl, parts in b.class_solutions(frequency, rhs):
            retained = np.zeros((sl.stop - sl.start, nx, nx), dtype=complex)
            q_parts = []
            for idx, cols, gamma, s_c, p in parts:
                q_c = b.class_displacements(idx, cols, gamma, s_c, p, rhs)
                # the (cols, cols) block, a strided view where cols are evenly spaced
                block = block_index(cols, cols)
                retained[block] += rhs[np.ix_(idx, cols)].T[None] @ q_c
                q_parts.append(q_c)
            h[sl] = b.add_line_residual(frequency[sl], retained)
            if x_load is not None:
                load = self._couple(frequency[sl], spread[sl], h[sl])  # (chunk, nx, 1)
                for (idx, cols, _, s_c, _), q_c in zip(parts, q_parts, strict=True):
                    s_out[sl, idx] = (s_c @ load[:, cols])[:, :, 0]
                    q_out[sl, idx] = (q_c @ load[:, cols])[:, :, 0]
                load_out[sl] = load[:, :, 0]
        return h, q_out, s_out, load_out

    def _couple(self, frequency: np.ndarray, spread: np.ndarray, h: np.ndarray) -> np.ndarray:
        """The slab's modal line loads ``b`` (nf, nx, npos) of unit rail forces whose
        response projections are ``spread``: ``b = spread`` for the simplified rail, and
        ``b = (I - M H)^-1 c`` for the rail with mass (``rail_beam`` eq. (2))."""
        coupling = getattr(self.rail, "coupling", None)
        if coupling is None:
            return spread
        m = coupling(frequency, self.base.n_values, self.base.slab.length)
        eye = np.eye(self.base.n_values.size)[None]
        return np.linalg.solve(eye - m @ h, spread)

    @property
    def internal_frequency(self) -> np.ndarray:
        """The internal grid [Hz]: 0 to the design frequency at ``internal_step``."""
        return self._internal_frequency

    def _internal_line(self) -> np.ndarray:
        """H on the internal grid: rail-independent, so a shared slab part's is reused."""
        h = self.base.cached_line(self._internal_frequency)
        return h if h is not None else self._internal()[0]

    def _internal(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """H, q, s and the line loads on the internal grid (q, s and the loads for a unit
        rail force at the reference); the frequencies the latest :meth:`solve_exact` grid
        shares with it (the convergence check's, all nodes of the internal grid when it is
        the scenario's own) are taken from there, not solved again."""
        if self._internal_state is None:
            f = self._internal_frequency
            known = self._exact_state
            shared = np.zeros(f.size, dtype=bool) if known is None else np.isin(f, known[0])
            kept = () if known is None else known[1:]
            solved = None
            if not np.all(shared):
                solved = self._line_pass(f[~shared], self.reference_position)
            parts = [np.empty((f.size, *a.shape[1:]), dtype=complex) for a in solved or kept]
            for full, part in zip(parts, solved or (), strict=False):
                full[~shared] = part
            if known is not None and np.any(shared):
                rows = np.searchsorted(known[0], f[shared])
                for full, part in zip(parts, kept, strict=True):
                    full[shared] = part[rows]
            self.base.remember_line(f, parts[0])
            self._internal_state = tuple(parts)
        return self._internal_state

    def solve_exact(self, frequency: np.ndarray) -> None:
        """Solve the modal system once at ``frequency`` [Hz] for ``H`` and for a unit rail
        force at the reference position (its q, s and line loads: :meth:`_line_pass`), and
        keep them (the latest grid only): the exact outputs at that grid
        (:meth:`slab_receptance`, :meth:`rail_line_point_receptance`,
        :meth:`surface_response` with ``exact=True``) read them, and the internal grid
        reuses the frequencies it shares (the convergence check's, ``convergence.outputs``)."""
        frequency = np.unique(np.asarray(frequency, dtype=float))
        h, q, s, load = self._line_pass(frequency, self.reference_position)
        self.base.remember_line(frequency, h)
        self._exact_state = (frequency, h, q, s, load)

    def forget_exact(self) -> None:
        """Drop the :meth:`solve_exact` state (a level that solved only some classes,
        ``SlabGround.solve_only``, adopted for the series: its internal grid solves the
        check frequencies again)."""
        self._exact_state = None

    def _exact_at(self, frequency: np.ndarray, x_load: float) -> tuple | None:
        """The :meth:`solve_exact` state if it holds ``frequency`` [Hz] and ``x_load`` [m]."""
        state = self._exact_state
        if state is None or float(x_load) != self.reference_position:
            return None
        if state[0].shape != frequency.shape or np.any(state[0] != frequency):
            return None
        return state

    def _spread(self, frequency: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Modal line loads of unit rail forces at ``x`` [m], (nf, nx_modes, npos).

        With viscous pad damping the rail's ``beta`` varies (slowly) with frequency; on
        long grids the projection is then evaluated at ``SPREAD_NODES`` frequencies and
        cubic-spline interpolated (more nodes when ``w c / k`` is large; error < 1e-6
        for ``w c / k <= 2``, tests/test_slab_ground.py).
        """
        k_n = self.base.n_values * np.pi / self.base.slab.length
        if self.rail is None:
            shape = mode_shape_1d(self.base.n_values, self.base.slab.length, x)  # a point force
            return np.broadcast_to(shape, (frequency.size,) + shape.shape)
        length = self.base.slab.length
        pad = self.rail.pad
        # beta changes on the scale |k_f| / c: more nodes when w c / k is large
        ratio = 2.0 * np.pi * float(np.max(frequency)) * pad.damping / pad.stiffness
        n_nodes = int(np.ceil(SPREAD_NODES * max(1.0, 0.5 * (1.0 + ratio))))
        smooth = isinstance(self.rail, SimplifiedRail)  # the beam's c follows the rail's waves
        if smooth and pad.damping != 0.0 and frequency.size > 2 * n_nodes:
            from scipy.interpolate import CubicSpline

            nodes = np.linspace(frequency.min(), frequency.max(), n_nodes)
            coarse = self.rail.spread_modal(nodes, x, k_n, length)
            spread = CubicSpline(nodes, coarse, axis=0)(frequency)
        else:
            spread = self.rail.spread_modal(frequency, x, k_n, length)
        return np.swapaxes(spread, 1, 2)

    def slab_receptance(
        self,
        frequency: np.ndarray,
        x_load: np.ndarray,
        x_response: np.ndarray,
        *,
        exact: bool = False,
    ) -> np.ndarray:
        """``G_s``: slab/ground displacement under the rail per unit rail force, (nf, nl, nr).

        Load spread by the rail at each ``x_load``, response seen by the rail at each
        ``x_response`` [m]. By default from the internal grid (computed once per model):
        cubic-spline interpolation in frequency up to the design frequency, exact at the
        grid's nodes, and above it continued as ``G_s(f_d) f_d / f``, the trend of a plate's
        point receptance ``1 / (8 i w sqrt(D rho h))`` (Cremer, Heckl & Petersson 2005,
        Structure-Borne Sound, eq. 4.68), where the rail pad dominates anyway.
        ``exact=True`` solves the modal system at every requested frequency instead.
        Cost after the internal grid exists: O((nf_int + nf) nx (nl + nr)) per call.
        """
        frequency = np.atleast_1d(np.asarray(frequency, dtype=float))
        x_load = np.atleast_1d(np.asarray(x_load, dtype=float))
        x_response = np.atleast_1d(np.asarray(x_response, dtype=float))
        if exact:
            h = self.line_modal_receptance(frequency)
            load = self._couple(frequency, self._spread(frequency, x_load), h)
            resp = self._spread(frequency, x_response)
            return _seen_by(load, h, resp)
        f_int = self._internal_frequency
        h = self._internal_line()
        load = self._couple(f_int, self._spread(f_int, x_load), h)
        return _interpolate(f_int, _seen_by(load, h, self._spread(f_int, x_response)), frequency)

    def rail_line_point_receptance(
        self, frequency: np.ndarray, x: float, *, exact: bool = False
    ) -> np.ndarray:
        """Slab displacement at ``(x, y_rail)`` per unit vertical point force there [m/N], (nf,).

        A point force on the rail line is the line load whose x-mode projections are
        ``X_n(x)``, so this is ``X(x)^T H X(x)`` (``H`` the line modal receptance): free
        once ``H`` exists. Default: from the internal grid, interpolated like
        :meth:`slab_receptance`; ``exact=True`` solves at every frequency.
        """
        frequency = np.atleast_1d(np.asarray(frequency, dtype=float))
        b = self.base
        shape = mode_shape_1d(b.n_values, b.slab.length, np.array([float(x)]))[:, 0]
        y_rail = b.slab.rail_lateral_position
        if exact:
            values = np.einsum("n,fnm,m->f", shape, self.line_modal_receptance(frequency), shape)
            if b.residual is not None:  # the omitted x-modes above those H holds
                values = values + b.residual.point(frequency, x, y_rail, beyond_line=True)
            return values
        f_int = self._internal_frequency
        values = np.einsum("n,fnm,m->f", shape, self._internal_line(), shape)
        if b.residual is not None:
            values = values + b.residual.point(f_int, x, y_rail, beyond_line=True)
        return _interpolate(f_int, values, frequency)

    def receptance_matrix(
        self, frequency: np.ndarray, x_load: np.ndarray, x_response: np.ndarray
    ) -> np.ndarray:
        """Rail-head receptance ``1/k_RP + G_s`` [m/N] for many loads at once, (nf, nl, nr).

        ``frequency`` [Hz] (0 allowed), ``x_load`` (nl,), ``x_response`` (nr,) [m] from the
        slab centre; entry ``[f, l, r]`` is the rail displacement at ``x_response[r]`` per
        unit force at ``x_load[l]``. Cost: the first call of a model builds the angular
        overlaps and solves the modal system once per internal frequency (tram slab, 405
        modes, 501 frequencies: ~0.5 s + ~2-4 s on one core); every call after that,
        on any grid, costs O(nf_int nx (nl + nr) + nf nl nr) (nx ~ 46 x-mode numbers),
        e.g. ~50 ms for 2000 frequencies, 1 load and 200 responses.
        """
        frequency = np.atleast_1d(np.asarray(frequency, dtype=float))
        x_load = np.atleast_1d(np.asarray(x_load, dtype=float))
        x_response = np.atleast_1d(np.asarray(x_response, dtype=float))
        out = self.slab_receptance(frequency, x_load, x_response)
        if self.rail is not None:
            for j, xl in enumerate(x_load):
                out[:, j, :] += self.rail.receptance(frequency, x_response - xl)
        return out

    def transfer_receptance(
        self, frequency: np.ndarray, x_load: float, x_response: np.ndarray
    ) -> np.ndarray:
        """Rail displacement at ``x_response`` per unit force at ``x_load`` [m/N], (nf, nx)."""
        return self.receptance_matrix(frequency, np.array([float(x_load)]), x_response)[:, 0, :]

    def offset_receptances(
        self, frequency: np.ndarray, x_load: np.ndarray, offsets: np.ndarray
    ) -> np.ndarray:
        """Rail receptances from each load at ``x_load`` (nload,) [m] to ``x_load + offsets``.

        ``offsets`` (noff,) [m], the same for every load. Returns [m/N], (nf, nload, noff):
        entry ``[f, l, j]`` is :meth:`transfer_receptance` ``(frequency, x_load[l],
        x_load[l] + offsets)[f, j]``, ``1/k_RP + G_s`` as in :meth:`receptance_matrix`,
        with the work shared by the loads: the rail's line loads of all of them coupled to
        the slab in one solve (several right-hand sides), one product with ``H`` and one
        frequency interpolation of ``G_s`` for all (its columns are independent); equal to
        the loads one by one to round-off (``H b`` of several loads is one matrix product,
        not a matrix-vector product per load: ~2e-16 relative on the tram slabs). Cost:
        O(nf_int nx nload (nx + noff) + nf nload noff) after the internal grid exists.
        """
        frequency = np.atleast_1d(np.asarray(frequency, dtype=float))
        xl = np.atleast_1d(np.asarray(x_load, dtype=float))
        d = np.atleast_1d(np.asarray(offsets, dtype=float))
        x_resp = xl[:, None] + d[None, :]  # (nload, noff), as the callers' x_load + offsets
        f_int = self._internal_frequency
        h = self._internal_line()
        hb = h @ self._couple(f_int, self._spread(f_int, xl), h)  # (nf_int, nx, nload)
        resp = self._spread(f_int, x_resp.ravel()).reshape(f_int.size, -1, xl.size, d.size)
        values = np.empty((f_int.size, xl.size, d.size), dtype=complex)
        for i in range(xl.size):  # each load against its own responses, as _seen_by
            # its column contiguous, laid out as one load's H b
            one = np.ascontiguousarray(hb[:, :, i : i + 1])
            values[:, i] = _seen_through(one, resp[:, :, i])[:, 0]
        out = _interpolate(f_int, values, frequency)
        if self.rail is not None:
            for i in range(xl.size):
                out[:, i, :] += self.rail.receptance(frequency, x_resp[i] - xl[i])
        return out

    # -- surface response --------------------------------------------------------------

    def surface_response(
        self,
        frequency: np.ndarray,
        points: np.ndarray,
        x_load: float | None = None,
        *,
        exact: bool = False,
    ) -> np.ndarray:
        """Vertical ground displacement at ``points`` per unit rail force [m/N].

        ``points`` (npts, 2 or 3): x, y [m] and the depth z [m] below the surface (0 or
        absent: the surface; at z > 0 the ground field of the modal traction, on the
        slab's footprint too: :meth:`SlabGround.surface_from_modal`).

        The rail force acts at ``x_load`` [m] (default: the model's reference position,
        ``analysis.track_position``, whose modal solution the internal grid holds; it is
        then interpolated in frequency like :meth:`slab_receptance`; any other position is
        solved exactly at each frequency). On the slab: the plate's modal sum. Off the
        slab: the ground field of the modal traction, ``w = sum_l c_l(f) sum_i B_li s_i``
        (``mobility.receiver_transforms``) on radial panels fine enough for the distance.
        ``exact=True`` solves at every frequency for any position. Returns complex
        (nf, npts).
        """
        frequency = np.atleast_1d(np.asarray(frequency, dtype=float))
        points = np.atleast_2d(np.asarray(points, dtype=float))
        if x_load is None:
            x_load = self.reference_position
        if not exact and float(x_load) == self.reference_position:
            f_int = self._internal_frequency
            _, q, s, line_load = self._internal()
            w = self.base.surface_from_modal(f_int, q, s, points)
            w += self.base.residual_on_slab(f_int, points, line_load)
            return _interpolate(f_int, w, frequency)
        base = self.base
        state = self._exact_at(frequency, float(x_load))
        if state is not None:  # solved exactly at this grid for this load: solve_exact
            _, _, q, s, line_load = state
            w = base.surface_from_modal(frequency, q, s, points)
            return w + base.residual_on_slab(frequency, points, line_load)
        spread = self._spread(frequency, np.array([float(x_load)]))  # (nf, nx, 1)
        q = np.empty((frequency.size, base.modes.count), dtype=complex)
        s = np.empty_like(q)
        line_load = np.empty((frequency.size, base.n_values.size), dtype=complex)
        unit = base.unit_line_solution(frequency)
        chunks = (
            [(slice(0, frequency.size), unit[0], unit[1])]
            if unit is not None
            else base.solve_chunks(frequency, base.line_rhs)
        )  # the convergence check has just solved this short grid
        for sl, q_unit, s_unit in chunks:
            load = spread[sl]
            if getattr(self.rail, "coupling", None) is not None:
                h = base.add_line_residual(frequency[sl], base.line_rhs.T[None] @ q_unit)
                load = self._couple(frequency[sl], load, h)
            q[sl] = (q_unit @ load)[:, :, 0]
            s[sl] = (s_unit @ load)[:, :, 0]
            line_load[sl] = load[:, :, 0]
        w = base.surface_from_modal(frequency, q, s, points)
        return w + base.residual_on_slab(frequency, points, line_load)


def _seen_by(load: np.ndarray, h: np.ndarray, resp: np.ndarray) -> np.ndarray:
    """``G_s[f, l, r] = sum_nn' b[f, n, l] H[f, n', n] c[f, n', r]`` [m/N], (nf, nl, nr): the
    slab's displacement seen through the response projections ``resp`` (nf, nx, nr) for
    the modal line loads ``load`` (nf, nx, nl) of ``H`` (nf, nx, nx). Contracted on the
    load side first, ``(b^T H^T) c``: O(nf nx (nx nl + nl nr)) instead of O(nf nx^2 nr)
    for the many responses of a transfer receptance; the frequency-independent projections
    of a rail without viscous pad damping (a broadcast ``resp``) enter as one product."""
    return _seen_through(h @ load, resp)


def _seen_through(hb: np.ndarray, resp: np.ndarray) -> np.ndarray:
    """:func:`_seen_by` from its ``H b`` (nf, nx, nl): ``(H b)^T c`` [m/N], (nf, nl, nr)."""
    bh = np.swapaxes(hb, 1, 2)  # (nf, nl, nx)
    if resp.ndim == 3 and resp.strides[0] == 0:  # the same projections at every frequency
        return bh @ resp[0]
    return bh @ resp


def _interpolate(f_int: np.ndarray, values: np.ndarray, frequency: np.ndarray) -> np.ndarray:
    """Cubic spline of ``values`` (nf_int, ...) on ``f_int`` [Hz] at ``frequency``; above
    the grid ``values[-1] f_top / f``."""
    from scipy.interpolate import CubicSpline

    out = np.empty((frequency.size,) + values.shape[1:], dtype=complex)
    f_top = f_int[-1]
    inside = frequency <= f_top * (1 + 1e-12)
    if np.any(inside):
        idx = np.searchsorted(f_int, frequency[inside])
        idx = np.clip(idx, 0, f_int.size - 1)
        on_node = np.isclose(f_int[idx], frequency[inside], rtol=0.0, atol=1e-9 * f_top)
        vals = np.empty((int(inside.sum()),) + values.shape[1:], dtype=complex)
        vals[on_node] = values[idx[on_node]]
        if np.any(~on_node):
            spline = CubicSpline(f_int, values, axis=0)
            vals[~on_node] = spline(frequency[inside][~on_node])
        out[inside] = vals
    if np.any(~inside):
        scale = f_top / frequency[~inside]
        out[~inside] = values[-1][None] * scale.reshape((-1,) + (1,) * (values.ndim - 1))
    return out


def slab_summary(track_model: SlabOnGround) -> dict[str, Any]:
    """Truncation and quadrature choices of the slab/ground model, for the run summary."""
    m = track_model
    d = m.discretisation
    rail = getattr(m, "rail", None)
    return dict(getattr(m, "convergence", {})) | {
        "slab.rail_model": "none" if rail is None else rail.name,
        "slab.modes": int(m.modes.count),
        "slab.mode_wavenumber_limit_rad_per_m": float(m.modes.wavenumber_limit),
        "slab.mode_numbers_max": f"n <= {int(m.modes.n.max())}, m <= {int(m.modes.m.max())}",
        "slab.bending_wavenumber_at_design_rad_per_m": float(m.k_bending),
        "slab.static_wavenumber_rad_per_m": float(m.k_static),
        "slab.ground_rayleigh_wavenumber_at_design_rad_per_m": float(m.k_rayleigh),
        "slab.design_frequency_Hz": float(m.design_frequency),
        "slab.radial_quadrature_k_max_rad_per_m": float(m.quadrature.k_max),
        "slab.radial_nodes": int(m.quadrature.k.size),
        "slab.radial_panel_width_rad_per_m": float(m.quadrature.width),
        "slab.internal_grid_points": int(m.internal_frequency.size),
        "slab.residual_flexibility": (
            "omitted modes K_m < k <= 16 K_m added quasi-statically (plate stiffness and "
            "static ground stiffness, exact mass term to 2 K_m), the rest by the last "
            "shell's sum: slab and rail-line outputs and on-slab receivers; off-slab "
            "receivers are the retained tractions' field (solver.slab_ground.residual)"
            if m.base.residual is not None
            else "off"
        ),
        "slab.truncation_rule": (
            f"modes with k_nm <= K_m = {d.mode_factor} max(k_bending(f_design), k_static), "
            f"raised to {d.rayleigh_factor} k_R when (k_R/k_static)^3 < "
            f"{d.rayleigh_stiffness_ratio}, at least "
            f"{d.min_modes_across} half-waves across; radial k_max = max({d.quadrature_factor} "
            f"K_m, 1.5 k_s(f_design), {d.min_quadrature_periods} x 2pi/L_short)"
        ),
        "slab.stated_accuracy": (
            "tram slab at the defaults against twice the modes and a finer radial and "
            "angular quadrature: point receptance within 0.1 % below 10 Hz and 1.6 % "
            "(complex) to 250 Hz, transfers within 1.1 % of the point value; a 10 x 4 m slab "
            "under the Rayleigh tie within 3 % of 8 k_b modes at its design frequency; mobility "
            "matrix within 2e-7 of a plain Cartesian quadrature of eq. (1) "
            "(benchmarks/bench_slab_ground.py). Between internal grid nodes: cubic spline; "
            "above the design frequency the slab part is extrapolated as f_design / f"
        ),
    }


def rail_for(track: Track) -> SimplifiedRail | BeamRail:
    """The rail of ``track.rail_model``: ``simplified_springs`` (default; the tram study's
    static rail springs, ``rail_springs``) or ``beam`` (the rail with mass on the pads over
    the slab, ``rail_beam``)."""
    rail_model = track.rail_model or "simplified_springs"
    if rail_model == "simplified_springs":
        return SimplifiedRail(track)
    if rail_model == "beam":
        return BeamRail(track)
    raise UnsupportedModel(f"track.rail_model {rail_model!r}: 'simplified_springs' or 'beam'")


def build_slab_on_ground(
    scenario: Scenario,
    discretisation: Discretisation | None = None,
    *,
    check_convergence: bool = True,
) -> SlabOnGround:
    """The slab/ground track model of ``scenario`` (``track.model == "slab_on_ground"``).

    The truncation is chosen for ``analysis.frequency_max``; the internal grid is the
    scenario's own grid from 0 Hz (at most ``MAX_INTERNAL`` points); the reference load
    position for the receivers is ``analysis.track_position``. With
    ``check_convergence`` (default) the truncation ``discretisation`` (default
    :class:`Discretisation`) is checked against one refinement step at the scenario's
    outputs and refined while its estimated error exceeds 0.5 dB, within a bounded cost
    (``solver.slab_ground.convergence``); the model's ``convergence`` (summary) and
    ``warnings`` say what was found.

    Example (tram study scenario, 405 modes): the slab/ground part at the wheel is
    ``G_s = 2.43e-9 - 5.8e-11j`` m/N at 0 Hz and ``1.9e-11 - 5.40e-10j`` m/N at 50 Hz;
    with the rail pads, ``transfer_receptance([0, 50], 0, [0])`` gives
    ``9.08e-9 - 1.31e-9j`` and ``6.67e-9 - 1.79e-9j`` m/N (pad-dominated).
    """
    track = scenario.track
    if track.model != "slab_on_ground":
        raise ModelInputError(f"track.model {track.model!r} is not 'slab_on_ground'")
    if track.slab_plate is None:
        raise ModelInputError("track.model 'slab_on_ground' needs track.slab (a plate)")
    if scenario.ground is None:
        raise ModelInputError("track.model 'slab_on_ground' needs a ground")
    rail = rail_for(track)
    analysis = scenario.analysis
    grid = analysis.frequencies
    # the scenario's own grid is solved exactly unless it is finer than MAX_INTERNAL points
    exact_grid = grid.size <= MAX_INTERNAL

    def make(d: Discretisation | None, base: SlabGround | None) -> SlabOnGround:
        return SlabOnGround(
            track.slab_plate,
            scenario.ground,
            rail,
            analysis.frequency_max,
            d,
            internal_step=analysis.frequency_step
            if exact_grid
            else analysis.frequency_max / MAX_INTERNAL,
            internal_grid=grid if exact_grid else None,
            reference_position=analysis.track_position,
            base=base,
        )

    if not check_convergence:
        return make(discretisation, None)
    from solver.slab_ground.convergence import converge

    # every receiver is checked, those at depth (x, y, z) included
    receivers = list(scenario.receivers or ())
    model = converge(
        make,
        discretisation or Discretisation(),
        grid,
        analysis.track_position,
        np.array([[r.x, r.y, r.z or 0.0] for r in receivers], dtype=float).reshape(-1, 3),
        [r.name for r in receivers],
    )
    deep = [r for r in receivers if r.z]
    k_max = float(model.quadrature.k_max)
    for r in deep:
        under = bool(model.on_slab(np.array([[r.x, r.y]]))[0])
        if under and k_max * r.z < SHALLOW_DECAY:
            # the traction's wavenumbers above k_max reach depth z as exp(-k z)
            model.warnings = list(getattr(model, "warnings", [])) + [
                f"receiver {r.name} at {r.z:g} m depth under the slab: the ground field of "
                f"the slab's modal traction is truncated at k_max = {k_max:.3g} rad/m, and "
                f"exp(-k_max z) = {np.exp(-k_max * r.z):.2g} > {np.exp(-SHALLOW_DECAY):.1g}: "
                "the shallow field under the slab is smoothed (deeper receivers, or the "
                "surface z = 0, where the plate's displacement is used, are not)"
            ]
    return model
