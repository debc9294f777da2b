"""Periodically supported rail: exact solution of the infinite sleeper lattice.

The rail is an infinite free beam with Green's function ``G(x) = sum_j A_j e^{-mu_j|x|}``
(:func:`solver.track.beam.free_rail`) loaded by a unit force at ``zeta`` in the bay
``[0, L)`` and by the support reactions ``R_n`` at the rail seats ``x_n = n L``
(Grassie et al. 1982; Heckl 1995). Written for the reactions, the seat conditions are a
bi-infinite Toeplitz system

    R_n + sum_m K(n - m) R_m = s g_n,    K(d) = sum_j kappa_j rho_j^|d|,          (1)

with ``g_n = G(nL - zeta)``, ``rho_j = exp(-mu_j L)`` and, for a local seat stiffness
``k`` (rigid base, ballasted), ``s = k`` and ``kappa_j = k A_j``. A slab beam under the
pads adds its own exponentials to ``K`` (:func:`slab_exponentials`).

Because ``K`` is a sum of exponentials its symbol is rational in ``w = z + 1/z``,

    sigma(w) = 1 + sum_j kappa_j (1 - rho_j^2) / (1 + rho_j^2 - rho_j w),          (2)

and the zeros ``w_l`` (J of them) give the Floquet multipliers ``lambda_l`` (the roots
of ``z^2 - w_l z + 1`` inside the unit circle): the propagation constants of the
periodic track (Mead 1970's free waves). Away from the load the reactions are free
Floquet waves, ``R_n = sum_l r+_l lambda_l^(n-1)`` for ``n >= 1`` and
``sum_l r-_l lambda_l^(-n)`` for ``n <= 0``. Inserting this into (1), the terms in
``lambda^n`` cancel by (2) and those in ``rho_j^n`` leave 2 J linear equations, with
``U_jl = rho_j / (lambda_l - rho_j)`` and ``V_jl = rho_j / (1 - rho_j lambda_l)``:

    -U r+ + V r- = e+,   V r+ - U r- = e-,                                        (3)

``e+_j = exp(-mu_j (L - zeta))``, ``e-_j = exp(-mu_j zeta)`` for the rail's terms and 0
for the slab's. The rail displacement anywhere is then
``w(x) = G(x - zeta) - sum_n G(x - n L) R_n``, summed in closed form (geometric series),
so the lattice is infinite and exact: no truncation at N sleepers, and the cost per
frequency and response point is a few exponentials.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.track.kernel import ExponentialKernel, polyadd, polymul, polyroots


def symbol_zeros(kappa: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """Zeros ``w_l`` of the symbol (2) of ``1 + K``, shape (nf, J).

    ``kappa`` (nf, J) dimensionless kernel amplitudes, ``rho`` (nf, J) ratios per bay.
    Multiplying (2) by ``prod_j (1 + rho_j^2 - rho_j w)`` gives a polynomial of degree J.
    """
    nf, nj = rho.shape
    q = np.stack([1.0 + rho**2, -rho], axis=-1)  # (nf, J, 2): 1 + rho^2 - rho w
    poly = np.ones((nf, 1), complex)
    for j in range(nj):
        poly = polymul(poly, q[:, j])
    for j in range(nj):
        term = (kappa[:, j] * (1.0 - rho[:, j] ** 2))[:, None] * np.ones((nf, 1))
        for i in range(nj):
            if i != j:
                term = polymul(term, q[:, i])
        poly = polyadd(poly, term)  # (2) times its denominator
    return polyroots(poly)


def secular_zeros(kappa: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """The zeros ``w_l`` of the symbol (2), as eigenvalues, shape (nf, J).

    Written as ``sigma(w) = 1 + sum_j u_j / (p_j - w)`` with ``p_j = rho_j + 1/rho_j``
    and ``u_j = kappa_j (1 - rho_j^2) / rho_j``, the zeros are the eigenvalues of the
    diagonal-plus-rank-one matrix ``diag(p) + u 1^T`` (``det(diag(p) - w + u 1^T) =
    prod_j (p_j - w) sigma(w)``), refined as offsets from their nearest poles
    (:func:`secular_offsets`). Unlike the expanded polynomial of :func:`symbol_zeros`
    this stays well conditioned with many kernel terms (the continuum layers' waves,
    :mod:`solver.track.continuum`).
    """
    near, delta = secular_offsets(kappa, rho)
    return np.take_along_axis(rho + 1.0 / rho, near, 1) + delta


#: Newton steps at most per zero of the secular equation (each zero stops at round-off:
#: most after 2-3 steps from the eigenvalues or first-order offsets, the slowest of
#: 30000 after 9; halvings of rejected steps included)
SECULAR_STEPS = 60
#: a kernel term is deflated from the eigenvalue problem (its zero started at the
#: first-order offset ``u_j / psi_j(p_j)`` instead) where that offset is below this
#: share of the distance from ``p_j`` to the nearest other pole
DEFLATE = 1e-3


def secular_offsets(kappa: np.ndarray, rho: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The zeros of (2) as offsets from their nearest poles: ``w_l = p_n(l) + delta_l``.

    ``kappa``, ``rho`` (nf, J) as in :func:`symbol_zeros`. A kernel term whose weight
    ``u_j`` is small beside the rest of ``sigma`` at its pole ``p_j``, ``psi_j(p_j)``
    (a long wave of the continuum layers near 0 Hz: ``|u_j|`` 3e-12 of the largest at
    0.05 Hz; the waves a frequency does not need in the kernel's rectangular (nf, J)
    layout), has a zero next to that pole, ``delta ~ u_j / psi_j(p_j)``. Eigenvalues of
    ``diag(p) + u 1^T`` (:func:`secular_zeros`) give the zeros only to
    ``eps max(|p|, |u|)`` absolute (1e-3 with a term of ``|rho|`` 1e-13), so such an
    offset and the multiplier's ``lambda - rho_j`` not at all. As in the secular
    equation of Dongarra & Sorensen (SIAM J. Sci. Stat. Comput. 8, 1987, s139; LAPACK
    ``zlaed4``):

    1. deflation: a term whose first-order offset is below :data:`DEFLATE` of the
       distance to the nearest other pole starts its zero there and leaves the
       eigenvalue problem (per frequency; frequencies grouped by the terms kept), whose
       other zeros it moves by about as little;
    2. each zero is solved for relative to its nearest pole with the poles' differences
       formed directly, ``p_i - p_n = (rho_i - rho_n)(1 - 1 / (rho_i rho_n))``: Newton
       steps on ``g(delta) = delta psi(delta) - u_n``, ``psi = 1 + sum_{i != n} u_i /
       (p_i - p_n - delta)`` (``sigma`` times ``-delta``, without the pole at
       ``delta = 0``) on the whole equation until the step is round-off
       (:data:`SECULAR_STEPS` at most), a step kept only where it lowers ``|g|``
       (else halved); then once more from the pole nearest the converged zero where
       that is another.

    Returns ``near`` (nf, J) the index ``n(l)`` and ``delta`` (nf, J).
    """
    nf, nj = rho.shape
    p = rho + 1.0 / rho
    u = kappa * (1.0 - rho**2) / rho
    rr = rho[:, None, :] * rho[:, :, None]
    diffs = (rho[:, None, :] - rho[:, :, None]) * (1.0 - 1.0 / rr)  # [f, n, i]: p_i - p_n
    own = np.eye(nj, dtype=bool)
    diffs[:, own] = 1.0  # placeholders, never used as differences
    psi = 1.0 + np.where(own, 0.0, u[:, None, :] / diffs).sum(axis=2)  # psi_j(p_j)
    dmin = np.where(own, np.inf, np.abs(diffs)).min(axis=2)
    deflated = np.abs(u) <= DEFLATE * np.abs(psi) * dmin
    first = u / np.where(psi != 0, psi, 1.0)
    order = np.argsort(deflated, axis=1, kind="stable")  # the kept terms first
    kept = nj - deflated.sum(axis=1)
    near = np.empty((nf, nj), int)
    delta = np.empty((nf, nj), complex)
    for k in np.unique(kept):
        fs = np.flatnonzero(kept == k)
        if k:
            terms = order[fs, :k]
            mat = np.zeros((fs.size, k, k), complex)
            mat[:, np.arange(k), np.arange(k)] = np.take_along_axis(p[fs], terms, 1)
            mat += np.take_along_axis(u[fs], terms, 1)[:, :, None]
            w = np.linalg.eigvals(mat)
            at = np.argmin(np.abs(w[:, :, None] - p[fs][:, None, :]), axis=2)  # all poles
            near[fs, :k] = at
            delta[fs, :k] = w - np.take_along_axis(p[fs], at, 1)
        rest = order[fs, k:]
        near[fs, k:] = rest
        delta[fs, k:] = np.take_along_axis(first[fs], rest, 1)
    zero_f = np.repeat(np.arange(nf), nj)  # each zero's frequency, zeros flattened
    near, delta = near.ravel(), delta.ravel()
    delta, gaps = _polish_offsets(u, diffs, zero_f, near, delta)
    # the pole nearest the converged zero, from the accurate differences
    dist = np.abs(delta[:, None] - gaps)
    dist[np.arange(near.size), near] = np.abs(delta)  # the pole n itself
    moved = np.flatnonzero(np.argmin(dist, axis=1) != near)
    if moved.size:
        other = np.argmin(dist[moved], axis=1)
        start = delta[moved] - gaps[moved, other]
        near[moved] = other
        delta[moved], _ = _polish_offsets(u, diffs, zero_f[moved], other, start)
    return near.reshape(nf, nj), delta.reshape(nf, nj)


def _polish_offsets(u, diffs, zero_f, near, delta):
    """Newton steps of :func:`secular_offsets` on the zeros ``delta`` (m,) next to the
    poles ``near`` (m,) of the frequencies ``zero_f`` (m,); ``u`` (nf, J), ``diffs``
    (nf, J, J) the poles' differences ``p_i - p_n`` as ``[f, n, i]``. Returns the
    offsets and the differences from each zero's pole (m, J) (1 at ``n``)."""
    m = near.size
    rows = np.arange(m)
    gaps = diffs[zero_f, near]  # (m, J) copies; 1 at the pole n itself
    others = u[zero_f]
    u_n = others[rows, near]
    others[rows, near] = 0.0  # the pole n's term taken out of psi

    def newton(sel, at):
        """|g| at ``at`` and the Newton step there, for the zeros ``sel`` (None: all)."""
        gap, weight = (gaps, others) if sel is None else (gaps[sel], others[sel])
        inv = 1.0 / (gap - at[:, None])
        q = weight * inv
        psi = 1.0 + q.sum(axis=1)
        g = at * psi - u_n if sel is None else at * psi - u_n[sel]
        dg = psi + at * np.einsum("mj,mj->m", q, inv)
        return np.abs(g), np.where(dg != 0, g / np.where(dg != 0, dg, 1.0), 0.0)

    delta = np.array(delta, complex)
    idx = rows
    size, step = newton(None, delta)
    eps = np.finfo(float).eps
    for _ in range(SECULAR_STEPS):
        going = np.abs(step) > 4.0 * eps * np.abs(delta[idx])  # else converged
        if not going.all():
            idx, size, step = idx[going], size[going], step[going]
        if idx.size == 0:
            break
        trial = delta[idx] - step
        new_size, new_step = newton(None if idx.size == m else idx, trial)
        better = new_size < size
        delta[idx] = np.where(better, trial, delta[idx])
        size = np.where(better, new_size, size)
        step = np.where(better, new_step, 0.5 * step)
    return delta, gaps


def offset_multipliers(rho_n: np.ndarray, delta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Multipliers ``lambda`` (``|lambda| <= 1``) of the zeros ``w = p_n + delta`` and
    their offsets ``lambda - rho_n`` from the pole's ratio, both accurate to round-off
    relative to themselves (:func:`inner_root` of ``w`` loses ``lambda - rho_n``, and
    near ``w = 2`` much of ``lambda``).

    ``lambda = rho_n + d`` with ``lambda + 1/lambda = rho_n + 1/rho_n + delta``:
    ``rho d^2 + (rho^2 - 1 - delta rho) d - delta rho^2 = 0``, whose root of the
    smaller modulus is ``d = -delta rho^2 / q`` (``q`` the stable half-sum); where
    ``rho + d`` lies outside the unit circle the multiplier is its inverse.
    ``rho_n``, ``delta`` (nf, J). Returns ``lambda`` and ``lambda - rho_n`` (nf, J).
    """
    b = rho_n**2 - 1.0 - delta * rho_n
    root = np.sqrt(b * b + 4.0 * delta * rho_n**3)
    root = np.where((np.conj(b) * root).real >= 0, root, -root)
    small = -delta * rho_n**2 / (-0.5 * (b + root))
    t = rho_n + small
    inside = np.abs(t) <= 1.0
    lam = np.where(inside, t, 1.0 / t)
    return lam, np.where(inside, small, lam - rho_n)


def inner_root(w: np.ndarray) -> np.ndarray:
    """The root of ``z^2 - w z + 1 = 0`` with ``|z| <= 1`` (``z + 1/z = w``)."""
    half = 0.5 * w
    sq = np.sqrt(half * half - 1.0 + 0j)
    big = np.where((np.conj(half) * sq).real >= 0, half + sq, half - sq)
    return 1.0 / big


def slab_exponentials(slab: ExponentialKernel, mass: float, omega: np.ndarray, spacing: float):
    """Seat-to-seat slab receptance with rigid blocks of ``mass`` [kg] at every seat.

    ``slab`` is the slab beam's Green's function on its foundation, ``omega`` [rad/s].
    The blocks move with the slab, so the seat receptance sequence is
    ``H~ = (I - m w^2 H)^-1 H``, whose symbol ``H(w) / (1 - m w^2 H(w))`` has simple
    poles at the zeros of ``1 - m w^2 H(w)``: again a sum of exponentials,
    ``H~(d) = sum_l c_l eta_l^|d|`` with ``c_l = E_l eta_l / (1 - eta_l^2)`` and
    residues ``E_l = 1 / (eps^2 H'(w_l))``, ``eps = m w^2``.
    Returns ``(c, eta)``, both (nf, 2): ``c`` [m/N], ``eta`` the ratio per bay.
    """
    amp = slab.amplitude
    eta = np.exp(-slab.decay * spacing)
    eps = mass * np.asarray(omega, dtype=float) ** 2
    c, eta_out = amp.copy(), eta.copy()
    live = eps > 0  # at 0 Hz the blocks exert no force: the bare slab
    if mass == 0.0 or not np.any(live):
        return c, eta_out
    amp_l, eta_i, eps_l = amp[live], eta[live], eps[live]
    w_l = symbol_zeros(-eps_l[:, None] * amp_l, eta_i)  # zeros of 1 - eps H, as (2)
    den = 1.0 + eta_i[:, None, :] ** 2 - eta_i[:, None, :] * w_l[:, :, None]  # (nf, l, i)
    dh = np.sum(amp_l[:, None, :] * (1.0 - eta_i[:, None, :] ** 2) * eta_i[:, None, :] / den**2, -1)
    resid = 1.0 / (eps_l[:, None] ** 2 * dh)  # E_l
    eta_l = inner_root(w_l)
    c[live] = resid * eta_l / (1.0 - eta_l**2)
    eta_out[live] = eta_l
    return c, eta_out


@dataclass(frozen=True)
class Lattice:
    """The solved lattice at a set of frequencies (all arrays leading dim nf).

    ``rail``: free-rail kernel (J_r terms); ``rho`` (nf, J) ratios per bay of all kernel
    terms (the rail's first); ``lam`` (nf, J) Floquet multipliers; ``spacing`` L [m].
    ``near`` (nf, J) and ``gap`` (nf, J), where the multipliers were solved as offsets
    from the poles (:func:`secular_offsets`): the kernel term ``n(l)`` whose pole each
    zero is nearest and ``lambda_l - rho_n(l)`` to round-off relative to itself; then
    (3) is solved with those differences and its rows scaled (:meth:`_system`).
    """

    rail: ExponentialKernel
    rho: np.ndarray
    lam: np.ndarray
    spacing: float
    near: np.ndarray | None = None
    gap: np.ndarray | None = None

    @property
    def n_rail(self) -> int:
        return self.rail.amplitude.shape[1]

    def amplitudes(self, zeta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Floquet amplitudes ``r+``, ``r-`` of the reactions for loads at ``zeta`` [m].

        ``zeta`` (nl,) in ``[0, L)``. Solves (3) as two J x J systems (sum and
        difference), batched over frequency. Returns two (nf, J, nl) arrays [-].
        """
        mu = self.rail.decay[:, :, None]
        return self._amplitudes(
            np.exp(-mu * (self.spacing - zeta[None, None, :])), np.exp(-mu * zeta[None, None, :])
        )

    def bay_amplitudes(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`amplitudes` for loads at ``zeta_q = q L / n``, ``q = 0 .. n - 1`` (a bay's
        load grid, :mod:`solver.track.seat_forces`), for many loads at once: the rail's
        ``e^(-mu zeta_q)`` and ``e^(-mu (L - zeta_q)) = e^(-mu zeta_(n - q))`` read from
        one table of ``e^(-mu k L / n)``, ``k = 0 .. n`` (half the complex exponentials),
        and (3) solved by the inverses of its two J x J matrices ``A = V - U`` (sum) and
        ``B = U + V`` (difference), of which only the rail's columns meet ``e+-``:
        ``r+ = P e+ + Q e-``, ``r- = Q e+ + P e-`` with ``P = (A^-1 - B^-1) / 2`` and
        ``Q = (A^-1 + B^-1) / 2`` (instead of a batched LU solve per matrix with ``n``
        right-hand sides). Round-off apart (``L - zeta_q`` is not ``(n - q) L / n`` to the
        last bit; the inverses' products), the values of :meth:`amplitudes`.
        Returns two (nf, J, n) arrays [-].
        """
        k = (self.spacing / n) * np.arange(n + 1)
        table = np.exp(-self.rail.decay[:, :, None] * k[None, None, :])  # (nf, Jr, n + 1)
        e_plus, e_minus = table[:, :, n:0:-1], table[:, :, :n]
        p, q = self._bay_operators()
        return p @ e_plus + q @ e_minus, q @ e_plus + p @ e_minus

    def bay_amplitudes_by_phase(
        self, n: int, chunk: int = 256, rail_table: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`bay_amplitudes` as two C-contiguous (n, J, nf) arrays (phase, wave,
        frequency: the layout :func:`solver.track.seat_forces.seat_force_blocks` sums
        over the phases in), bit for bit its values (the same operations on each
        frequency), ``chunk`` frequencies at a time: the table of exponentials, the
        products and their transposes of a chunk stay in cache, instead of five
        (nf, J, n) temporaries and the copy of each transposed result (32 phases on a
        2^15-sample block: 16 MB each). ``rail_table``: an optional (n, Jr, nf) complex
        array into which the table's ``e^(-mu zeta_q)`` (``zeta_q = (L / n) q``, ``q = 0
        .. n - 1``) are written (the seat forces' rail terms use them too)."""
        k = (self.spacing / n) * np.arange(n + 1)
        p, q = self._bay_operators()
        nf, nj = p.shape[:2]
        out_plus = np.empty((n, nj, nf), complex)
        out_minus = np.empty((n, nj, nf), complex)
        decay = self.rail.decay
        for f0 in range(0, nf, chunk):
            rows = slice(f0, f0 + chunk)
            table = np.exp(-decay[rows, :, None] * k[None, None, :])  # (chunk, Jr, n + 1)
            e_plus, e_minus = table[:, :, n:0:-1], table[:, :, :n]
            if rail_table is not None:
                rail_table[:, :, rows] = e_minus.transpose(2, 1, 0)
            out_plus[:, :, rows] = (p[rows] @ e_plus + q[rows] @ e_minus).transpose(2, 1, 0)
            out_minus[:, :, rows] = (q[rows] @ e_plus + p[rows] @ e_minus).transpose(2, 1, 0)
        return out_plus, out_minus

    def _bay_operators(self) -> tuple[np.ndarray, np.ndarray]:
        """``P = (A^-1 - B^-1) / 2`` and ``Q = (A^-1 + B^-1) / 2``, the rail's columns
        (nf, J, Jr) of :meth:`bay_amplitudes`."""
        nr = self.n_rail
        sum_matrix, diff_matrix, scale = self._system()
        inv_sum = np.linalg.inv(sum_matrix)[:, :, :nr]  # (nf, J, Jr)
        inv_diff = np.linalg.inv(diff_matrix)[:, :, :nr]
        if scale is not None:  # (S A)^-1 S = A^-1, S the rows' scales
            inv_sum = inv_sum * scale[:, None, :nr]
            inv_diff = inv_diff * scale[:, None, :nr]
        return 0.5 * (inv_sum - inv_diff), 0.5 * (inv_sum + inv_diff)

    def _amplitudes(self, rail_plus: np.ndarray, rail_minus: np.ndarray):
        """(3) solved for the loads whose rail terms of ``e+``, ``e-`` are ``rail_plus``,
        ``rail_minus`` (nf, J_r, nl) (the slab's are 0): ``r+``, ``r-`` (nf, J, nl)."""
        nr, nj = self.n_rail, self.rho.shape[1]
        e_plus = np.zeros((self.rho.shape[0], nj, rail_plus.shape[-1]), complex)
        e_minus = np.zeros_like(e_plus)
        sum_matrix, diff_matrix, scale = self._system()
        if scale is not None:  # the rows of (3) as scaled in the matrices
            rail_plus = rail_plus * scale[:, :nr, None]
            rail_minus = rail_minus * scale[:, :nr, None]
        e_plus[:, :nr] = rail_plus
        e_minus[:, :nr] = rail_minus
        total = np.linalg.solve(sum_matrix, e_plus + e_minus)  # (3), sum of the two rows
        diff = np.linalg.solve(diff_matrix, e_minus - e_plus)  # (3), second minus first
        return 0.5 * (total + diff), 0.5 * (total - diff)

    def gaps(self, rows: int | None = None) -> np.ndarray:
        """``lambda_l - rho_j`` for the first ``rows`` kernel terms (all by default),
        (nf, rows, J): with :attr:`gap`, ``gap_l + (rho_n(l) - rho_j)`` (exactly
        ``gap_l`` at ``j = n(l)``), else the plain difference."""
        rho = self.rho[:, :rows, None]
        if self.gap is None or self.near is None:
            return self.lam[:, None, :] - rho
        rho_n = np.take_along_axis(self.rho, self.near, 1)
        return self.gap[:, None, :] + (rho_n[:, None, :] - rho)

    def _system(self) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """The two J x J matrices of (3), (nf, J, J) [-]: ``A = V - U`` (the sum of its
        two rows) and ``B = U + V`` (second minus first), ``U = rho / (lambda - rho)``,
        ``V = rho / (1 - rho lambda)``, and the scales of their rows (nf, J) or None.

        With :attr:`gap` (:func:`secular_offsets`) each row ``j`` is multiplied by
        ``s_j / rho_j``, ``s_j = lambda_l* - rho_j`` the smallest of its differences
        (:meth:`gaps`): its largest entry ``U_jl*`` becomes exactly 1, the others
        ``s_j / (lambda_l - rho_j)`` and ``s_j / (1 - rho_j lambda_l)``. A kernel term
        of negligible weight has a zero at its pole (``s_j`` 4e-15 at 0.01 Hz, 0 when
        ``kappa_j = 0``), where ``U`` is ~1/s_j and the unscaled system has condition
        numbers of 1e15-1e17; scaled, the row fixes the wave ``l*``'s amplitude
        (``O(s_j)``) and the system stays well conditioned down to ``s_j = 0``, where
        the wave drops out (the term's deflation). The right-hand sides' rows take the
        same scales (returned).
        """
        rho = self.rho[:, :, None]
        lam = self.lam[:, None, :]
        if self.gap is None:
            u = rho / (lam - rho)
            v = rho / (1.0 - rho * lam)
            return v - u, u + v, None
        diff = self.gaps()
        size = diff.real**2 + diff.imag**2
        pick = np.argmin(size, axis=2)[:, :, None]  # (nf, J, 1): l* of each row
        least = np.take_along_axis(diff, pick, 2)
        u = least / np.where(diff == 0, 1.0, diff)  # U s / rho; 0 where diff = 0 = s
        np.put_along_axis(u, pick, 1.0, 2)
        v = least / (1.0 - rho * lam)
        return v - u, u + v, (least / rho)[:, :, 0]

    def rail_responses(
        self,
        zeta: np.ndarray,
        x: np.ndarray,
        r_plus: np.ndarray,
        r_minus: np.ndarray,
        compiled: bool | None = None,
        out: np.ndarray | None = None,
    ) -> np.ndarray:
        """Rail displacements [m/N] for unit loads at ``zeta`` (nl,) in ``[0, L)``.

        ``x`` (nl, nx) [m] response positions measured from the sleeper left of each
        load; ``r_plus``, ``r_minus`` (nf, J, nl) from :meth:`amplitudes`.
        Returns (nf, nl, nx). ``compiled`` forces the numba loop (True) or numpy
        (False); by default the size decides (:data:`COMPILED_ABOVE`). The compiled
        loop reuses powers per bay, visiting the points in ascending ``x``. ``out``:
        an optional C-contiguous (nf, nl, nx) complex array to write into.
        """
        nr = self.n_rail
        rho_r = self.rho[:, None, :nr, None]  # (nf, 1, Jr, 1)
        lam = self.lam[:, None, None, :]  # (nf, 1, 1, J)
        rp = np.moveaxis(r_plus, 2, 1)[:, :, None, :]  # (nf, nl, 1, J)
        rm = np.moveaxis(r_minus, 2, 1)[:, :, None, :]
        to_lam = 1.0 / self.gaps(nr)[:, None]  # 1 / (lambda - rho_r)
        to_one = 1.0 / (1.0 - rho_r * lam)
        a1, b1, a2, b2 = rp * to_lam, rp * to_one, rm * to_lam, rm * to_one
        # a writable C-contiguous copy whatever ``x`` was (one numba specialisation)
        x = np.array(np.broadcast_to(x, (zeta.size, np.shape(x)[-1])), float, order="C")
        if out is None:
            out = np.empty((self.rho.shape[0], zeta.size, x.shape[1]), complex)
        args = (
            self.rail.amplitude,
            self.rail.decay,
            np.log(self.lam),
            a1,
            b1,
            a2,
            b2,
            a1.sum(-1) - b2.sum(-1),
            a2.sum(-1) - b1.sum(-1),
            float(self.spacing),
            np.ascontiguousarray(zeta, float),
            x,
        )
        compiled = COMPILED_ABOVE if compiled is None else (0 if compiled else np.inf)
        if out.size > compiled:
            # C-contiguous arrays, as the products above are for one load but not for
            # several (moveaxis): one compiled specialisation, not a C and an A one
            # (~1.5 s of CPU each to compile); the same values
            dense = [np.ascontiguousarray(a) if isinstance(a, np.ndarray) else a for a in args]
            _compiled_sums()(*dense, np.argsort(x[0], kind="stable"), out)
        else:
            _vectorised_sums(*args, out)
        return out


#: lattice sums with more values than this use the compiled loop (numba, loaded on
#: first use: ~0.2 s with a warm cache, ~1.5 s to compile); below, vectorised numpy
COMPILED_ABOVE = 150_000
_COMPILED = None


def _compiled_sums():
    """:func:`_lattice_sums` compiled by numba (cached on disk), built on first use."""
    global _COMPILED
    if _COMPILED is None:
        import numba

        from solver import compile_lock

        _COMPILED = compile_lock.locked(numba.njit(cache=True, nogil=True)(_lattice_sums))
    return _COMPILED


def _vectorised_sums(amp, mu, log_lam, a1, b1, a2, b2, c_right, c_left, spacing, zeta, x, out):
    """The sums of :func:`_lattice_sums`, vectorised with numpy in blocks of points."""
    block = 64
    for q in range(x.shape[0]):
        for start in range(0, x.shape[1], block):
            xs = x[q, start : start + block]
            p = np.floor(xs / spacing)
            xi = xs - p * spacing
            big_p = np.abs(p)
            m = mu[:, :, None]
            # the bay's powers once per distinct |p| in the block (points of one bay
            # share them; the same exponentials, gathered)
            bays, at = np.unique(big_p, return_inverse=True)
            if bays.size < big_p.size:
                lam_p = np.exp(log_lam[:, :, None] * bays)[:, :, at]  # (nf, J, nb)
                rho_p = np.exp(-m * (spacing * bays))[:, :, at]  # (nf, Jr, nb)
            else:
                lam_p = np.exp(log_lam[:, :, None] * big_p)
                rho_p = np.exp(-m * (spacing * big_p))
            u = np.exp(-m * xi)
            v = np.exp(-m * (spacing - xi))
            near_r = a1[:, q] @ lam_p - rho_p * c_right[:, q, :, None]
            t_right = u * near_r + v * (b1[:, q] @ lam_p)
            near_l = a2[:, q] @ lam_p - rho_p * c_left[:, q, :, None]
            t_left = v * near_l + u * (b2[:, q] @ lam_p)
            t = np.where(p >= 0, t_right, t_left)
            direct = np.exp(-m * np.abs(xs - zeta[q]))
            out[:, q, start : start + block] = np.einsum("fj,fjx->fx", amp, direct - t)


def _lattice_sums(amp, mu, log_lam, a1, b1, a2, b2, c_right, c_left, spacing, zeta, x, order, out):
    """``w(x) = G(x - zeta) - sum_n G(x - nL) R_n`` summed in closed form (geometric
    series of the Floquet reactions over the seats): the loop numba compiles.

    For ``x = pL + xi`` with ``u = e^{-mu xi}``, ``v = e^{-mu (L - xi)} = rho / u``,
    ``P = |p|``: bays ``p >= 0`` give ``u (a1 . lam^P - rho^P c_right) + v b1 . lam^P``;
    bays ``p < 0`` the mirror image ``v (a2 . lam^P - rho^P c_left) + u b2 . lam^P``, with
    ``a = r / (lambda - rho)``, ``b = r / (1 - rho lambda)`` (module docstring). The free
    rail term ``e^{-mu |x - zeta|}`` is a product of the same factors. Everything but
    ``u`` depends on the bay only, so it is recomputed when the bay changes (sorted
    ``x``: once per bay).
    """
    nf, nr = amp.shape
    nj = log_lam.shape[1]
    nl, nx = x.shape
    for i in range(nf):
        rho = np.empty(nr, np.complex128)
        near = np.empty(nr, np.complex128)  # multiplies u (p >= 0) or v (p < 0)
        far = np.empty(nr, np.complex128)  # multiplies v (p >= 0) or u (p < 0)
        rho_p = np.empty(nr, np.complex128)
        ez_plus = np.empty(nr, np.complex128)
        ez_minus = np.empty(nr, np.complex128)
        for j in range(nr):
            rho[j] = np.exp(-mu[i, j] * spacing)
        for q in range(nl):
            for j in range(nr):
                ez_plus[j] = np.exp(mu[i, j] * zeta[q])
                ez_minus[j] = np.exp(-mu[i, j] * zeta[q])
            last = np.nan
            for kk in range(nx):
                k = order[kk]
                xk = x[q, k]
                p = np.floor(xk / spacing)
                xi = xk - p * spacing
                if p != last:
                    big_p = abs(p)
                    for j in range(nr):
                        rho_p[j] = np.exp(-mu[i, j] * (spacing * big_p))
                        s_a = 0j
                        s_b = 0j
                        for m in range(nj):
                            lam_p = np.exp(log_lam[i, m] * big_p)
                            if p >= 0:
                                s_a += a1[i, q, j, m] * lam_p
                                s_b += b1[i, q, j, m] * lam_p
                            else:
                                s_a += a2[i, q, j, m] * lam_p
                                s_b += b2[i, q, j, m] * lam_p
                        c = c_right[i, q, j] if p >= 0 else c_left[i, q, j]
                        near[j] = s_a - rho_p[j] * c
                        far[j] = s_b
                    last = p
                acc = 0j
                for j in range(nr):
                    u = np.exp(-mu[i, j] * xi)
                    v = rho[j] / u
                    if xk >= zeta[q]:  # then p >= 0
                        direct = u * rho_p[j] * ez_plus[j]
                    elif p >= 0:
                        direct = ez_minus[j] / u
                    else:
                        direct = ez_minus[j] * (rho_p[j] / rho[j]) * v
                    if p >= 0:
                        t = u * near[j] + v * far[j]
                    else:
                        t = v * near[j] + u * far[j]
                    acc += amp[i, j] * (direct - t)
                out[i, q, k] = acc


def solve_lattice(
    rail: ExponentialKernel,
    kappa: np.ndarray,
    rho: np.ndarray,
    spacing: float,
    secular: bool = False,
) -> Lattice:
    """Floquet multipliers of the lattice (1) with kernel terms ``kappa``, ``rho`` (nf, J).

    The first ``J_r`` terms are the rail's (``kappa_j = s A_j``); ``rail`` its free
    Green's function; ``spacing`` L [m]. ``secular`` finds the zeros of (2) as offsets
    from their poles (:func:`secular_offsets`; for many terms, some of them of
    negligible weight) instead of polynomial roots.
    """
    if secular:
        near, delta = secular_offsets(kappa, rho)
        lam, gap = offset_multipliers(np.take_along_axis(rho, near, 1), delta)
        return Lattice(rail=rail, rho=rho, lam=lam, spacing=spacing, near=near, gap=gap)
    lam = inner_root(symbol_zeros(kappa, rho))  # Floquet multipliers from (2)
    return Lattice(rail=rail, rho=rho, lam=lam, spacing=spacing)
