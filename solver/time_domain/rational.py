"""Exact discrete-time convolution of a pole/residue receptance (first-order hold).

A causal model ``H(s) = d + sum_k r_k / (s - p_k)`` [m/N] (:mod:`.vector_fit`) has the
impulse response ``g(t) = d delta(t) + sum_k r_k exp(p_k t)``, ``t >= 0``. With the
force linear between samples (first-order hold, as the vehicle's step,
:mod:`.vehicle_step`), the displacement at the samples is exactly
``w_n = sum_m h[m] F_(n-m)``, with ``h[m] = int g(s) Lambda(s/dt - m) ds`` and
``Lambda`` the unit hat function: with ``z = p dt`` and ``E = exp(z)``

    h[0] = d + sum_k r_k dt (E - 1 - z) / z^2                      (= d + sum r_k I0_k)
    h[m] = sum_k r_k E^(m-1) (J1_k + E I0_k),   m >= 1,   J1 = dt (E (z - 1) + 1) / z^2

(Franklin, Powell & Workman, Digital Control, 3rd ed., §6.3.2, for one state per pole).
The same sum runs recursively, one complex state per pole updated by ``E`` each step,
``x_n = E x_(n-1) + r (J1 + E I0) F_(n-1)``, ``w_n = (d + sum r I0) F_n + sum x_n``: no
truncation and O(n_poles) per step (:func:`recursive_convolution`); :func:`foh_taps`
gives the same ``h[m]`` as a finite kernel.

The loop itself takes the force as samples and solves the contact at them; a
first-order-hold kernel then errs by ``~(w dt)^2 / 12`` in band (the hat's spectrum;
-3.2 % on a mass at 10 samples per period). Its kernels are therefore the
:class:`DiscreteModel` with the same poles (``E = exp(p dt)``) whose discrete-time
transform is fitted to the receptance itself (:func:`fit_discrete`): exact in band to
the fit error, causal, and decaying as the continuous model does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.time_domain import least_squares
from solver.time_domain.vector_fit import PoleResidueModel


def _hold_integrals(poles: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``E = exp(p dt)``, ``I0`` and ``J1`` [s] of the module docstring, per pole."""
    z = np.asarray(poles, dtype=complex) * dt
    e = np.exp(z)
    small = np.abs(z) < 1e-3
    zs = np.where(small, 1.0, z)
    i0 = np.where(small, 0.5 + z / 6 + z**2 / 24 + z**3 / 120, (np.expm1(zs) - zs) / zs**2)
    j1 = np.where(small, 0.5 + z / 3 + z**2 / 8 + z**3 / 30, (e * (zs - 1.0) + 1.0) / zs**2)
    return e, dt * i0, dt * j1


def foh_basis(poles: np.ndarray, dt: float, n_taps: int) -> np.ndarray:
    """``b[m, k]`` [s]: tap ``m`` of pole ``k`` per unit residue (no constant), (L, n)."""
    e, i0, j1 = _hold_integrals(poles, dt)
    m = np.arange(n_taps)[:, None]
    out = (j1 + e * i0)[None, :] * np.exp(np.asarray(poles)[None, :] * dt * np.maximum(m - 1, 0))
    out[0] = i0
    return out


def foh_taps(model: PoleResidueModel, dt: float, n_taps: int) -> np.ndarray:
    """The exact FOH kernel ``h[m]`` [m/N] of every response, shape (L, n_resp), real."""
    taps = (foh_basis(model.poles, dt, n_taps) @ model.residues).real
    taps[0] += model.constant
    return taps


def recursive_convolution(model: PoleResidueModel, force: np.ndarray, dt: float) -> np.ndarray:
    """Displacement [m] ``w_n`` of response 0 for the force samples ``force`` [N], exactly
    (FOH, from rest), by the pole-state recursion of the module docstring."""
    e, i0, j1 = _hold_integrals(model.poles, dt)
    r = model.residues[:, 0]
    gain_now = float(model.constant[0] + np.sum(r * i0).real)
    gain_next = r * (j1 + e * i0)
    state = np.zeros(model.n_poles, dtype=complex)
    out = np.empty(len(force))
    previous = 0.0
    for n, f in enumerate(np.asarray(force, dtype=float)):
        state = e * state + gain_next * previous
        out[n] = gain_now * f + state.sum().real
        previous = f
    return out


def decay_time(model: PoleResidueModel, tolerance: float) -> float:
    """Time [s] after which every pole's term ``|r| exp(Re p t)`` is below ``tolerance``
    times the largest ``|r| / |Re p|``-weighted term at t = 0 (a kernel-length estimate)."""
    sigma = -model.poles.real
    amp = np.max(np.abs(model.residues), axis=1)
    peak = np.max(amp) if amp.size else 0.0
    if peak == 0.0:
        return 0.0
    need = np.log(np.maximum(amp / (tolerance * peak), 1.0)) / sigma
    return float(np.max(need))


@dataclass(frozen=True)
class DiscreteModel:
    """A discrete-time kernel with the poles of a continuous model, matched in frequency.

    ``H_d(z) = c0 + sum_k c_k / (z - E_k)``, ``E_k = exp(p_k dt)``: the kernel
    ``h[0] = c0``, ``h[m] = sum_k c_k E_k^(m-1)`` (``m >= 1``) [m/N], real (conjugate
    pairs), causal, and decaying as the continuous poles ``p_k`` do. Its residues ``c_k``
    and direct term ``c0`` are fitted (:func:`fit_discrete`) so that the kernel's
    discrete-time Fourier transform ``H_d(exp(i w dt))`` equals the receptance at the
    fit frequencies: the loop, which takes the force as samples and solves the contact
    at them, then has the receptance itself in band, without the ``(w dt)^2 / 12`` error
    of a first-order-hold kernel (:func:`foh_taps`: -3 % on a mass at 10 samples per
    period) or the aliasing of impulse invariance (the same size, the other way).
    ``poles`` (n,) [rad/s], ``residues`` (n, n_resp) complex, ``constant`` (n_resp,).
    """

    poles: np.ndarray
    dt: float
    residues: np.ndarray
    constant: np.ndarray

    @property
    def z_poles(self) -> np.ndarray:
        return np.exp(np.asarray(self.poles, dtype=complex) * self.dt)

    def __call__(self, frequency: np.ndarray) -> np.ndarray:
        """``H_d`` at ``z = exp(i 2 pi f dt)`` for ``frequency`` [Hz], (nf, n_resp)."""
        return self.from_fractions(self.fractions(frequency))

    def fractions(self, frequency: np.ndarray) -> np.ndarray:
        """``1 / (z - E_k)`` at ``z = exp(i 2 pi f dt)`` for ``frequency`` [Hz], (nf, n):
        the partial fractions :meth:`__call__` sums, the same for every model with these
        poles and ``dt`` (:meth:`from_fractions` evaluates one from them)."""
        z = np.exp(2j * np.pi * np.asarray(frequency, dtype=float) * self.dt)
        return 1.0 / (z[:, None] - self.z_poles[None, :])

    def from_fractions(self, fractions: np.ndarray) -> np.ndarray:
        """``H_d`` (nf, n_resp) [m/N] from :meth:`fractions` of a model with the same
        poles and ``dt`` at the frequencies wanted."""
        return self.constant[None, :] + fractions @ self.residues

    def nyquist(self) -> np.ndarray:
        """``H_d(-1)`` [m/N] of every response (real): the kernel's alternating sum."""
        return (self.constant + (1.0 / (-1.0 - self.z_poles)) @ self.residues).real

    def taps(self, n_taps: int) -> np.ndarray:
        """``h[m]``, ``m < n_taps``, of every response [m/N], shape (n_taps, n_resp)."""
        return discrete_taps(self.poles, self.dt, self.residues, self.constant, n_taps)


def discrete_powers(poles: np.ndarray, dt: float, n_taps: int) -> np.ndarray:
    """``E_k^(m-1)`` for ``m = 0 .. n_taps - 1`` (row 0 is zero: the direct term's lag),
    shape (n_taps, n) complex."""
    m = np.arange(n_taps, dtype=float)[:, None]
    out = np.exp(np.asarray(poles, dtype=complex)[None, :] * dt * np.maximum(m - 1.0, 0.0))
    out[0] = 0.0
    return out


def block_powers(poles: np.ndarray, dt: float, n_taps: int) -> np.ndarray:
    """:func:`discrete_powers` (``E_k^(m-1)``, row 0 zero), (n_taps, n), as products
    ``E^(q B) E^r`` of two tables of ``~sqrt(n_taps)`` rows: one complex exponential per
    table entry instead of per tap (a fifth of the CPU on 3e4 taps). Equal to a few
    roundings: each way rounds the exponent ``p dt (m - 1)``, whose imaginary part
    reaches ``~pi m`` (1e-11 relative on the last of 3e4 taps, either way)."""
    z = np.asarray(poles, dtype=complex) * dt
    block = max(1, int(np.ceil(np.sqrt(max(n_taps - 1, 1)))))
    n_block = -(-(n_taps - 1) // block)
    small = np.exp(np.arange(block, dtype=float)[:, None] * z[None, :])
    big = np.exp(block * np.arange(n_block, dtype=float)[:, None] * z[None, :])
    out = np.zeros((n_taps, z.size), dtype=complex)
    out[1:] = (big[:, None, :] * small[None, :, :]).reshape(-1, z.size)[: n_taps - 1]
    return out


def discrete_taps(poles, dt, residues, constant, n_taps: int) -> np.ndarray:
    """The kernel of :class:`DiscreteModel` [m/N], (n_taps, n_resp), real."""
    taps = (discrete_powers(poles, dt, n_taps) @ residues).real
    taps[0] += constant
    return taps


def discrete_basis(
    frequency: np.ndarray, real: np.ndarray, cplx: np.ndarray, dt: float, constant: bool = False
) -> np.ndarray:
    """The basis of :func:`fit_discrete` at ``frequency`` [Hz]: the partial fractions
    ``1 / (z - E)`` in ``z = exp(i w dt)``, ``E = exp(p dt)`` of the real poles ``real``
    and the pairs ``cplx`` [rad/s] (:func:`~solver.time_domain.vector_fit._basis`), and
    with ``constant`` a last column of ones (the direct term). (nf, n [+ 1]) complex."""
    from solver.time_domain.vector_fit import _basis

    z = np.exp(2j * np.pi * np.asarray(frequency, dtype=float) * dt)
    phi = _basis(z, np.exp(real * dt), np.exp(cplx * dt))
    if constant:
        phi = np.concatenate([phi, np.ones((z.size, 1))], axis=1)
    return phi


def zero_imag_rows(
    zero_imag: np.ndarray | None, zero_weight: np.ndarray | None, real: np.ndarray,
    cplx: np.ndarray, dt: float, constant: bool = False,
) -> np.ndarray | None:  # fmt: skip
    """The least-squares rows ``Im H_d = 0`` at ``zero_imag`` [Hz], weighted ``zero_weight``
    [-] (the passivity re-weighting of :func:`~solver.time_domain.causal_fit.fit_track`):
    the imaginary part of :func:`discrete_basis` there; ``None`` for no frequencies."""
    if zero_imag is None or not np.size(zero_imag):
        return None
    wz = np.broadcast_to(np.asarray(zero_weight, dtype=float), np.shape(zero_imag))
    return wz[:, None] * discrete_basis(zero_imag, real, cplx, dt, constant).imag


def fit_discrete(
    frequency: np.ndarray, response: np.ndarray, poles: np.ndarray, dt: float,
    weight: np.ndarray | None = None, constant: np.ndarray | None = None,
    zero_imag: np.ndarray | None = None, zero_weight: np.ndarray | None = None,
) -> DiscreteModel:  # fmt: skip
    """Residues and direct terms of :class:`DiscreteModel` for fixed continuous ``poles``
    [rad/s], by weighted least squares on ``response`` (nf, n_resp) [m/N] at
    ``frequency`` [Hz]. ``weight`` (nf,) is shared by every response (one solve for all);
    (nf, n_resp) gives each response its own (one solve each, on the same basis, which
    is built once; the solves batched, :func:`least_squares.weighted_lstsq_columns`).

    ``constant`` (n_resp,) [m/N] fixes the direct terms (``None``: fitted too);
    ``zero_imag`` [Hz] with ``zero_weight`` adds rows ``Im H_d = 0`` there (the passivity
    re-weighting of :func:`~solver.time_domain.causal_fit.fit_track`).
    The partial fractions ``1 / (z - E)`` in ``z = exp(i w dt)`` have the algebra of
    ``1 / (s - p)`` (:func:`solver.time_domain.vector_fit.fit_residues`): real poles give
    real coefficients, a pair ``E, conj E`` the two real coefficients of its residue.
    """
    from solver.time_domain.vector_fit import _all_poles, _complex_residues, _split

    real, cplx = _split(poles)
    phi = discrete_basis(frequency, real, cplx, dt, constant is None)
    nf = phi.shape[0]
    response = np.asarray(response, dtype=complex).reshape(nf, -1)
    if constant is not None:
        response = response - np.asarray(constant, dtype=float)[None, :]
    zero_rows = zero_imag_rows(zero_imag, zero_weight, real, cplx, dt, constant is None)
    w = np.ones(nf) if weight is None else np.asarray(weight, dtype=float)
    if w.ndim == 1:
        coef = least_squares.weighted_lstsq(phi, response, w, zero_rows)
    else:
        coef = least_squares.weighted_lstsq_columns(phi, response, w, zero_rows)
    n = real.size + 2 * cplx.size
    c0 = coef[n].astype(float) if constant is None else np.asarray(constant, dtype=float)
    return DiscreteModel(_all_poles(real, cplx), dt, _complex_residues(coef[:n], real.size),
                         np.array(c0, dtype=float).reshape(-1))  # fmt: skip


class DiscreteColumnFit:
    """:func:`fit_discrete` of each column of ``response`` (nf, n_resp) [m/N] with its own
    weight column (``weight`` (nf, n_resp)) and a fitted direct term, for fits repeated
    with rows ``Im H_d = 0`` added (the passivity re-weighting of
    :func:`~solver.time_domain.causal_fit.fit_track`) or some direct terms fixed: the
    weighted systems are triangularised once (:func:`least_squares.column_triangles`)
    and each fit solves from the triangles (:func:`least_squares.solve_triangles`),
    the same least-squares solutions as :func:`fit_discrete` with those arguments."""

    def __init__(self, frequency: np.ndarray, response: np.ndarray, poles: np.ndarray,
                 dt: float, weight: np.ndarray) -> None:  # fmt: skip
        from solver.time_domain.vector_fit import _split

        self.dt = dt
        self.real, self.cplx = _split(poles)
        self.phi = discrete_basis(frequency, self.real, self.cplx, dt, constant=True)
        response = np.asarray(response, dtype=complex).reshape(self.phi.shape[0], -1)
        weight = np.asarray(weight, dtype=float)
        self.tri, self.norms = least_squares.column_triangles(self.phi, response, weight)

    def fit(self, zero_imag: np.ndarray | None = None, zero_weight: np.ndarray | None = None,
            columns: np.ndarray | None = None,
            constant: np.ndarray | None = None) -> DiscreteModel:  # fmt: skip
        """The :class:`DiscreteModel` of ``columns`` (default all) with rows ``Im H_d = 0``
        at ``zero_imag`` [Hz] weighted ``zero_weight``, the direct terms fitted or fixed
        at ``constant`` (one per column) [m/N]."""
        from solver.time_domain.vector_fit import _all_poles, _complex_residues

        cols = np.arange(self.norms.shape[0]) if columns is None else np.asarray(columns)
        zero_rows = zero_imag_rows(zero_imag, zero_weight, self.real, self.cplx, self.dt, True)
        rows = 2 * self.phi.shape[0]
        coef = least_squares.solve_triangles(
            self.tri[cols], self.norms[cols], rows, zero_rows, constant
        )
        n = self.real.size + 2 * self.cplx.size
        c0 = coef[n] if constant is None else np.asarray(constant, dtype=float)
        return DiscreteModel(_all_poles(self.real, self.cplx), self.dt,
                             _complex_residues(coef[:n], self.real.size),
                             np.array(c0, dtype=float).reshape(-1))  # fmt: skip
