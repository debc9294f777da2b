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


def secular_zeros(kappa: np.ndarray, rho: np.ndarray, polish: int = 2) -> np.ndarray:
    """The zeros ``w_l`` of the symbol (2), as eigenvalues, shape (nf, J).

    Written as ``sigma(w) = 1 + sum_j u_j / (p_j - w)`` with ``p_j = rho_j + 1/rho_j``
    and ``u_j = kappa_j (1 - rho_j^2) / rho_j``, the zeros are the eigenvalues of the
    diagonal-plus-rank-one matrix ``diag(p) + u 1^T`` (``det(diag(p) - w + u 1^T) =
    prod_j (p_j - w) sigma(w)``), then ``polish`` Newton steps on ``sigma``. Unlike the
    expanded polynomial of :func:`symbol_zeros` this stays well conditioned with many
    kernel terms (the continuum layers' waves, :mod:`solver.track.continuum`).
    """
    p = rho + 1.0 / rho
    u = kappa * (1.0 - rho**2) / rho
    nj = rho.shape[1]
    mat = np.zeros((rho.shape[0], nj, nj), complex)
    mat[:, np.arange(nj), np.arange(nj)] = p
    mat += u[:, :, None]
    w = np.linalg.eigvals(mat)
    for _ in range(polish):
        q = 1.0 / (p[:, None, :] - w[:, :, None])  # (nf, l, j)
        f = 1.0 + np.einsum("fj,flj->fl", u, q)
        df = np.einsum("fj,flj->fl", u, q * q)
        w = w - np.where(df != 0, f / np.where(df != 0, df, 1.0), 0.0)
    return w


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
    """

    rail: ExponentialKernel
    rho: np.ndarray
    lam: np.ndarray
    spacing: float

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
        nr = self.n_rail
        k = (self.spacing / n) * np.arange(n + 1)
        table = np.exp(-self.rail.decay[:, :, None] * k[None, None, :])  # (nf, Jr, n + 1)
        e_plus, e_minus = table[:, :, n:0:-1], table[:, :, :n]
        sum_matrix, diff_matrix = self._system()
        inv_sum = np.linalg.inv(sum_matrix)[:, :, :nr]  # (nf, J, Jr)
        inv_diff = np.linalg.inv(diff_matrix)[:, :, :nr]
        p, q = 0.5 * (inv_sum - inv_diff), 0.5 * (inv_sum + inv_diff)
        return p @ e_plus + q @ e_minus, q @ e_plus + p @ e_minus

    def _amplitudes(self, rail_plus: np.ndarray, rail_minus: np.ndarray):
        """(3) solved for the loads whose rail terms of ``e+``, ``e-`` are ``rail_plus``,
        ``rail_minus`` (nf, J_r, nl) (the slab's are 0): ``r+``, ``r-`` (nf, J, nl)."""
        nr, nj = self.n_rail, self.rho.shape[1]
        e_plus = np.zeros((self.rho.shape[0], nj, rail_plus.shape[-1]), complex)
        e_minus = np.zeros_like(e_plus)
        e_plus[:, :nr] = rail_plus
        e_minus[:, :nr] = rail_minus
        sum_matrix, diff_matrix = self._system()
        total = np.linalg.solve(sum_matrix, e_plus + e_minus)  # (3), sum of the two rows
        diff = np.linalg.solve(diff_matrix, e_minus - e_plus)  # (3), second minus first
        return 0.5 * (total + diff), 0.5 * (total - diff)

    def _system(self) -> tuple[np.ndarray, np.ndarray]:
        """The two J x J matrices of (3), (nf, J, J) [-]: ``A = V - U`` (the sum of its
        two rows) and ``B = U + V`` (second minus first), ``U = rho / (lambda - rho)``,
        ``V = rho / (1 - rho lambda)``."""
        rho = self.rho[:, :, None]
        lam = self.lam[:, None, :]
        u = rho / (lam - rho)
        v = rho / (1.0 - rho * lam)
        return v - u, u + v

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
        to_lam = 1.0 / (lam - rho_r)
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

        _COMPILED = numba.njit(cache=True, nogil=True)(_lattice_sums)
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
            lam_p = np.exp(log_lam[:, :, None] * big_p)  # (nf, J, nb)
            m = mu[:, :, None]
            rho_p = np.exp(-m * (spacing * big_p))  # (nf, Jr, nb)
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
    Green's function; ``spacing`` L [m]. ``secular`` finds the zeros of (2) as
    eigenvalues (:func:`secular_zeros`; for many terms) instead of polynomial roots.
    """
    zeros = secular_zeros(kappa, rho) if secular else symbol_zeros(kappa, rho)
    lam = inner_root(zeros)  # Floquet multipliers from (2)
    return Lattice(rail=rail, rho=rho, lam=lam, spacing=spacing)
