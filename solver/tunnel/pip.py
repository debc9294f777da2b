"""The pipe-in-pipe (PiP) tunnel: a Flügge shell lining in a full space with a cavity.

Forrest & Hunt (2006), J. Sound Vib. 294, 678-705; Hussein & Hunt (2007), J. Sound Vib.
305, 401-431. Per frequency, axial wavenumber ``xi`` and ring mode n the lining
(:mod:`solver.tunnel.shell`, mid-surface radius ``a``) and the soil outside its outer
surface (:mod:`solver.tunnel.cavity`, radius ``r_o = a + h/2``) share the displacement
of the lining's mid-surface, and the soil's traction acts on the lining per unit
mid-surface area scaled by ``r_o / a`` (Forrest & Hunt 2006, eq. 21):

    [K_shell(n, xi) - w^2 rho h I + (r_o / a) K_cavity(n, xi)] q_n = f_n.

A vertical point force F at the invert (theta = 0, downwards = radially outwards) is
``F delta(x) delta(a theta)`` per unit mid-surface area, whose ring-mode amplitudes are
``f_n = F eps_n / (2 pi a) e_r`` (``eps_0 = 1``, ``eps_n = 2``). The wall moves by
``u_r = sum W_n cos(n theta)``, ``u_theta = sum V_n sin(n theta)``; downwards
``u_z = u_r cos(theta) - u_theta sin(theta)``. The inverse Fourier transform over
``xi`` is done by the caller (:mod:`solver.tunnel.wavenumber`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from solver import compile_lock
from solver.damping import modulus_factor
from solver.ground.media import ComplexMedium
from solver.tunnel.cavity import (
    cavity_stiffness,
    displacement_traction_matrices,
    inv3,
    kve_orders,
    radial_wavenumbers,
)
from solver.tunnel.shell import shell_polynomial


@numba.njit(cache=True, nogil=True, inline="always")
def _inv3(m):  # pragma: no cover - compiled
    """Inverse of one 3 x 3 complex matrix by the adjugate (as :func:`cavity.inv3`)."""
    a, b, c = m[0, 0], m[0, 1], m[0, 2]
    d, e, f = m[1, 0], m[1, 1], m[1, 2]
    g, h, i = m[2, 0], m[2, 1], m[2, 2]
    co00, co01, co02 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * co00 + b * co01 + c * co02
    out = np.empty((3, 3), dtype=np.complex128)
    out[0, 0], out[1, 0], out[2, 0] = co00 / det, co01 / det, co02 / det
    out[0, 1] = (c * h - b * i) / det
    out[0, 2] = (b * f - c * e) / det
    out[1, 1] = (a * i - c * g) / det
    out[1, 2] = (c * d - a * f) / det
    out[2, 1] = (b * g - a * h) / det
    out[2, 2] = (a * e - b * d) / det
    return out


@numba.njit(cache=True, nogil=True, inline="always")
def _cavity_matrices(
    u, t, dur, dut, dux, n, al, be, ix, row_a, row_b, r, mu, lam, k_p2
):  # pragma: no cover - compiled
    """Fill ``u`` and ``t`` (3, 3): the soil's displacement and traction per unit wave
    potential amplitude at the cavity wall ``a = r`` for ring mode ``n``
    (:func:`cavity.displacement_traction_matrices`; every ``K_n`` ratio is 1 there),
    ``row_a``, ``row_b`` the scaled ``K_n`` of ``alpha r``, ``beta r``; ``dur``, ``dut``,
    ``dux`` (3,) scratch for the displacement derivatives."""
    fn = float(n)
    za = al * r
    zb = be * r
    nm = n - 1 if n >= 1 else 1
    ka = 1.0 + 0.0j
    kb = 1.0 + 0.0j
    dka = -0.5 * (row_a[nm] + row_a[n + 1]) / row_a[n]
    dkb = -0.5 * (row_b[nm] + row_b[n + 1]) / row_b[n]
    ddka = (1.0 + fn * fn / (za * za)) * ka - dka / za
    ddkb = (1.0 + fn * fn / (zb * zb)) * kb - dkb / zb
    nr = fn / r
    u[0, 0] = al * dka
    u[0, 1] = nr * kb
    u[0, 2] = ix * be * dkb
    u[1, 0] = -nr * ka
    u[1, 1] = -be * dkb
    u[1, 2] = -ix * nr * kb
    u[2, 0] = ix * ka
    u[2, 1] = 0.0
    u[2, 2] = -(be * be) * kb
    dur[0] = al * al * ddka
    dur[1] = -fn / (r * r) * kb + nr * be * dkb
    dur[2] = ix * be * be * ddkb
    dut[0] = fn / (r * r) * ka - nr * al * dka
    dut[1] = -(be * be) * ddkb
    dut[2] = ix * fn / (r * r) * kb - ix * nr * be * dkb
    dux[0] = ix * al * dka
    dux[1] = 0.0
    dux[2] = -(be * be * be) * dkb
    for j in range(3):
        phi = ka if j == 0 else 0.0
        t[0, j] = -lam * k_p2 * phi + 2.0 * mu * dur[j]
        t[1, j] = mu * (-nr * u[0, j] + dut[j] - u[1, j] / r)
        t[2, j] = mu * (ix * u[0, j] + dux[j])


@compile_lock.locked
@numba.njit(cache=True, nogil=True)
def _modes_kernel(
    xi, alpha, beta, tab_a, tab_b, mu, lam, k_p2, r, ratio, coeff, mass, shell, load
):  # pragma: no cover - compiled
    """Wall modes and soil amplitudes (nxi, nn, 3) per wavenumber and ring mode, fused:
    the soil's ``U`` and ``T`` at the cavity (:func:`cavity.displacement_traction_matrices`
    with ``a = r``: every ``K_n`` ratio is 1 there), ``K = K_shell - m I + ratio (-T U^-1)``
    and ``q = K^-1 f``, ``A = U^-1 q`` (:meth:`PipeInPipe.invert_modes`,
    :meth:`PipeInPipe.soil_amplitudes`). ``tab_a``, ``tab_b`` (nxi, nn + 1) the scaled
    ``K_n`` of ``alpha r``, ``beta r`` (:func:`cavity.kve_orders`)."""
    nxi = xi.shape[0]
    nn = load.shape[0]
    modes = np.empty((nxi, nn, 3), dtype=np.complex128)
    amps = np.empty((nxi, nn, 3), dtype=np.complex128)
    u = np.empty((3, 3), dtype=np.complex128)
    t = np.empty((3, 3), dtype=np.complex128)
    k = np.empty((3, 3), dtype=np.complex128)
    dur = np.empty(3, dtype=np.complex128)
    dut = np.empty(3, dtype=np.complex128)
    dux = np.empty(3, dtype=np.complex128)
    for i in range(nxi):
        x = xi[i]
        al = alpha[i]
        be = beta[i]
        ix = 1j * x
        x2 = x * x
        x3 = x2 * x
        x4 = x2 * x2
        for n in range(nn):
            _cavity_matrices(
                u, t, dur, dut, dux, n, al, be, ix, tab_a[i], tab_b[i], r, mu, lam, k_p2
            )
            ui = _inv3(u)
            for p in range(3):
                for q in range(3):
                    acc = t[p, 0] * ui[0, q] + t[p, 1] * ui[1, q] + t[p, 2] * ui[2, q]
                    soil = -acc
                    if shell:
                        ks = (
                            coeff[0, n, p, q]
                            + x * coeff[1, n, p, q]
                            + x2 * coeff[2, n, p, q]
                            + x3 * coeff[3, n, p, q]
                            + x4 * coeff[4, n, p, q]
                        )
                        if p == q:
                            ks = ks - mass
                        k[p, q] = ks + ratio * soil
                    else:
                        k[p, q] = soil
            ki = _inv3(k)
            for p in range(3):
                modes[i, n, p] = (
                    ki[p, 0] * load[n, 0] + ki[p, 1] * load[n, 1] + ki[p, 2] * load[n, 2]
                )
            for p in range(3):
                amps[i, n, p] = (
                    ui[p, 0] * modes[i, n, 0]
                    + ui[p, 1] * modes[i, n, 1]
                    + ui[p, 2] * modes[i, n, 2]
                )
    return modes, amps


@dataclass(frozen=True)
class Lining:
    """A circular tunnel lining: radii [m], E [Pa], Poisson's ratio, rho [kg/m^3], eta."""

    inner_radius: float
    thickness: float
    youngs_modulus: float
    poisson_ratio: float
    density: float
    loss_factor: float = 0.0

    @property
    def mid_radius(self) -> float:
        """Mid-surface radius ``a`` [m] of the Flügge shell."""
        return self.inner_radius + 0.5 * self.thickness

    @property
    def outer_radius(self) -> float:
        """Outer radius ``r_o`` [m]: the cavity in the soil."""
        return self.inner_radius + self.thickness


def epsilon(n: np.ndarray) -> np.ndarray:
    """Neumann factor: 1 for n = 0, 2 otherwise."""
    return np.where(np.asarray(n) == 0, 1.0, 2.0)


@dataclass(frozen=True)
class PipeInPipe:
    """The PiP model of a tunnel ``lining`` in the full-space ``soil``.

    ``shell=False`` replaces the lining by nothing (an unlined cavity loaded at
    radius ``outer_radius``), the limit the thin-lining test compares with.
    """

    lining: Lining
    soil: ComplexMedium
    shell: bool = True

    def coupled_stiffness(self, omega: float, xi: np.ndarray, n: np.ndarray) -> np.ndarray:
        """System matrix per unit mid-surface area [Pa/m], shape (nxi, nn, 3, 3)."""
        lin = self.lining
        xi2 = np.asarray(xi, dtype=float)[:, None]
        n2 = np.asarray(n, dtype=float)[None, :]
        r_o = lin.outer_radius
        if not self.shell:
            return cavity_stiffness(self.soil, omega, xi2, n2, r_o)
        a = lin.mid_radius
        coeff = self._shell_coefficients(int(np.max(n)) + 1)[:, np.asarray(n, dtype=int)]
        powers = np.asarray(xi, dtype=float)[None, :] ** np.arange(5)[:, None]
        k_shell = np.einsum("jx,jnab->xnab", powers, coeff)
        k_shell = k_shell - lin.density * lin.thickness * omega**2 * np.eye(3)
        return k_shell + (r_o / a) * cavity_stiffness(self.soil, omega, xi2, n2, r_o)

    def _shell_coefficients(self, count: int) -> np.ndarray:
        """Cached :func:`shell_polynomial` for modes 0 .. count - 1, (5, count, 3, 3)."""
        cache = self.__dict__.get("_shell_cache")
        if cache is None or cache.shape[1] < count:
            lin = self.lining
            e = lin.youngs_modulus * modulus_factor(lin.loss_factor, 0.0)  # hysteretic only
            cache = shell_polynomial(
                e, lin.poisson_ratio, lin.mid_radius, lin.thickness, np.arange(count)
            )
            object.__setattr__(self, "_shell_cache", cache)
        return cache

    @property
    def load_radius(self) -> float:
        """Radius [m] at which the modal loads are spread per unit area."""
        return self.lining.mid_radius if self.shell else self.lining.outer_radius

    def invert_modes(self, omega: float, xi: np.ndarray, n_modes: int) -> np.ndarray:
        """Wall amplitudes ``(W_n, V_n, U_n)`` per unit invert point force [m/N].

        In the wavenumber domain (per unit force at wavenumber ``xi``): shape
        (nxi, n_modes + 1, 3), modes n = 0 .. ``n_modes``. ``omega`` [rad/s] > 0.
        """
        n = np.arange(n_modes + 1)
        load = np.zeros((n.size, 3))
        load[:, 0] = epsilon(n) / (2.0 * np.pi * self.load_radius)
        return self.solve(omega, xi, load)

    def invert_modes_and_amplitudes(
        self, omega: float, xi: np.ndarray, n_modes: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`invert_modes` and the soil's potential amplitudes for them
        (:meth:`soil_amplitudes`), both (nxi, n_modes + 1, 3), from one evaluation of the
        soil's matrices at the cavity (the inverse of ``U`` serves the cavity stiffness and
        the amplitudes), compiled per wavenumber and mode (:func:`_modes_kernel`; the
        numpy path :meth:`invert_modes` is its plain reference)."""
        n = np.arange(n_modes + 1)
        load = np.zeros((n.size, 3), dtype=complex)
        load[:, 0] = epsilon(n) / (2.0 * np.pi * self.load_radius)
        lin = self.lining
        r_o = lin.outer_radius
        xi = np.ascontiguousarray(xi, dtype=float)
        alpha, beta = radial_wavenumbers(self.soil, omega, xi)
        tab_a = kve_orders(n.size, alpha * r_o)
        tab_b = kve_orders(n.size, beta * r_o)
        k_p2 = complex(self.soil.wavenumbers(omega)[0] ** 2)
        if self.shell:
            coeff = np.ascontiguousarray(self._shell_coefficients(n.size)[:, : n.size])
        else:
            coeff = np.zeros((5, n.size, 3, 3), dtype=complex)
        return _modes_kernel(
            xi,
            np.ascontiguousarray(alpha, dtype=complex),
            np.ascontiguousarray(beta, dtype=complex),
            np.ascontiguousarray(tab_a),
            np.ascontiguousarray(tab_b),
            complex(self.soil.shear_modulus),
            complex(self.soil.lame_lambda),
            k_p2,
            float(r_o),
            float(r_o / lin.mid_radius),
            coeff,
            float(lin.density * lin.thickness * omega**2),
            bool(self.shell),
            load,
        )

    def solve(self, omega: float, xi: np.ndarray, load: np.ndarray) -> np.ndarray:
        """Wall amplitudes (nxi, nn, 3) [m] for load amplitudes ``load`` (nn, 3) [Pa].

        ``load`` per unit mid-surface area (radial cos, tangential sin, axial cos
        amplitudes of modes n = 0 .. nn - 1), the same at every ``xi``.
        """
        load = np.asarray(load, dtype=complex)
        k = self.coupled_stiffness(omega, xi, np.arange(load.shape[0]))
        return np.einsum("...ij,...j->...i", inv3(k), np.broadcast_to(load, k.shape[:-1]))

    def soil_amplitudes(self, omega: float, xi: np.ndarray, modes: np.ndarray) -> np.ndarray:
        """Potential amplitudes (A, B, C) of the soil, normalised at ``r_o``, (nxi, nn, 3).

        ``modes`` from :meth:`invert_modes` (or any wall amplitudes of that shape): the
        soil's wall displacement equals the lining's (Forrest & Hunt 2006, eq. 20).
        """
        n = np.arange(modes.shape[1])
        r_o = self.lining.outer_radius
        u, _ = displacement_traction_matrices(
            self.soil, omega, np.asarray(xi, float)[:, None], n[None, :], r_o
        )
        return np.einsum("...ij,...j->...i", inv3(u), modes)

    def soil_modes_at(
        self, omega: float, xi: np.ndarray, amplitudes: np.ndarray, r: float
    ) -> np.ndarray:
        """Soil displacement amplitudes (U_r, U_t, U_x) at radius ``r`` >= r_o, (nxi, nn, 3)."""
        n = np.arange(amplitudes.shape[1])
        u, _ = displacement_traction_matrices(
            self.soil,
            omega,
            np.asarray(xi, float)[:, None],
            n[None, :],
            r,
            a=self.lining.outer_radius,
        )
        return np.einsum("...ij,...j->...i", u, amplitudes)


def vertical_at(modes: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Downward displacement ``u_z`` at wall angles ``theta`` [rad], (..., ntheta).

    ``modes`` (..., nn, 3) ring-mode amplitudes (radial, tangential, axial); theta from
    the invert: ``u_z = u_r cos(theta) - u_theta sin(theta)``.
    """
    theta = np.atleast_1d(np.asarray(theta, dtype=float))
    n = np.arange(modes.shape[-2])
    c = np.cos(np.outer(n, theta))
    s = np.sin(np.outer(n, theta))
    u_r = np.einsum("...n,nt->...t", modes[..., 0], c)
    u_t = np.einsum("...n,nt->...t", modes[..., 1], s)
    return u_r * np.cos(theta) - u_t * np.sin(theta)


def horizontal_at(modes: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Lateral (+y) displacement ``u_y = u_r sin(theta) + u_theta cos(theta)``, (..., ntheta)."""
    theta = np.atleast_1d(np.asarray(theta, dtype=float))
    n = np.arange(modes.shape[-2])
    u_r = np.einsum("...n,nt->...t", modes[..., 0], np.cos(np.outer(n, theta)))
    u_t = np.einsum("...n,nt->...t", modes[..., 1], np.sin(np.outer(n, theta)))
    return u_r * np.sin(theta) + u_t * np.cos(theta)
