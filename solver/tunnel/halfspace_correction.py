"""The free surface and the layers above the tunnel: the PiP field carried to the surface.

An equivalent of the correction of Hussein, François, Schevenels, Hunt, Talbot &
Degrande (2014), J. Sound Vib. 333, 6996-7018, who apply the PiP model's full-space
response to a layered half-space through its Green's functions and neglect the
cavity in that second step. Here the same step is taken with the full-space field
itself rather than with the interface forces:

1. The PiP soil field (:mod:`solver.tunnel.cavity`) above the tunnel is a sum of
   up-going plane waves. Each cylindrical wave has the plane-wave expansion
   ``K_n(alpha r) e^{+-i n phi} = 1/2 int dk_y e^{i k_y Y + gamma Z} / gamma
   (-i (k_y +- gamma) / alpha)^n`` for ``Z < 0`` (``K_0`` by Gradshteyn & Ryzhik 3.961.2,
   the orders by the raising operator ``-(d_Y +- i d_Z) / alpha``, Abramowitz & Stegun
   9.6.26), ``gamma = sqrt(k_y^2 + alpha^2)``, ``(Y, Z)`` from the tunnel axis, Z down.
2. At the plane ``z_h`` (top of the medium that holds the tunnel: the free surface of
   a homogeneous half-space, or the base of the layers) that incident field ``u_i``
   meets the stack above; with the stack's stiffness ``K_L`` (layers, free top:
   Kausel & Roesset 1981, :mod:`solver.ground.layered`) and the half-space stiffness
   ``K_H`` for the down-going scattered field, the interface moves by
   ``(K_L + K_H) u = s_i + K_H u_i`` with ``s_i = M K_H M u_i`` the traction of the
   up-going field (``M`` the mirror z -> -z). Homogeneous half-space, vertical
   incidence: ``u = 2 u_i`` (the free-surface doubling).
3. The cavity's re-scattering of the reflected field is neglected (the approximation
   of Hussein et al. 2014); it vanishes as the tunnel gets deeper, which the tests
   check.
4. At depth (receivers with ``z`` > 0): in the layers, the stack's field at an interface
   put at that depth (:func:`layer_response`); in the tunnel's medium, the scattered
   (down-going) part at its top, ``u - u_i`` (:func:`scattered_at_top`), carried down by
   the half-space's own waves (:func:`downgoing_vertical`), to which the PiP field at
   the point itself is added (:meth:`solver.tunnel.model.TunnelModel.point_kernel`).

Wavenumbers: x along the tunnel (``xi``), y across (``k_y``), fields
``exp(i w t + i xi x + i k_y y)``; P-SV in the radial direction of ``(xi, k_y)`` and SH
across it.
"""

from __future__ import annotations

import numba
import numpy as np
from scipy.interpolate import CubicSpline

from solver import compile_lock
from solver.ground import small_solve
from solver.ground.layered import halfspace_stiffness, layer_stiffness, split_at_depth
from solver.ground.media import ComplexMedium
from solver.ground.small_solve import _solve_one
from solver.tunnel.cavity import kve_orders, radial_wavenumbers
from solver.tunnel.wavenumber import Quadrature, panel_quadrature


@compile_lock.locked
@numba.njit(cache=True, nogil=True)
def _plane_wave_sums(amp, u_minus, u_plus, inv_ratio):  # pragma: no cover - compiled
    """``sum_n a_n u^n / kve_n`` for ``u_minus`` and ``u_plus``, each (k, nxi, nky).

    ``amp`` (k, nxi, nn) amplitudes of k potentials sharing one wavenumber,
    ``inv_ratio`` (nxi, nn) ``kve_{n-1} / kve_n`` (n >= 1; ``kve_0`` folded in by the
    caller). The products ``u^n / kve_n`` are built upwards and stay bounded; the
    reciprocal ratios make the inner loop multiplications only (no complex division).
    """
    nk, nxi, nn = amp.shape
    nky = u_minus.shape[1]
    sm = np.zeros((nk, nxi, nky), dtype=np.complex128)
    sp = np.zeros((nk, nxi, nky), dtype=np.complex128)
    for i in range(nxi):
        for j in range(nky):
            um = u_minus[i, j]
            up = u_plus[i, j]
            pm = 1.0 + 0.0j
            pp = 1.0 + 0.0j
            for q in range(nk):
                sm[q, i, j] += amp[q, i, 0]
                sp[q, i, j] += amp[q, i, 0]
            for n in range(1, nn):
                r = inv_ratio[i, n]
                pm = pm * (um * r)
                pp = pp * (up * r)
                for q in range(nk):
                    a = amp[q, i, n]
                    sm[q, i, j] += a * pm
                    sp[q, i, j] += a * pp
    return sm, sp


#: below this modulus the scaled coefficients ``a_n kve_0 / kve_n`` of a wavenumber are
#: summed in product form instead of by Horner's rule (no underflow of small coefficients)
HORNER_FLOOR = 1e-280


@numba.njit(cache=True, nogil=True, inline="always")
def _series_pair(c, nn, um, up):  # pragma: no cover - compiled
    """``sum_n c_n um^n`` and ``sum_n c_n up^n`` by Horner's rule (``c`` (nn,))."""
    sm = c[nn - 1]
    sp = c[nn - 1]
    for n in range(nn - 2, -1, -1):
        sm = sm * um + c[n]
        sp = sp * up + c[n]
    return sm, sp


@compile_lock.locked
@numba.njit(cache=True, nogil=True)
def _incident_grid(
    xi, ky, alpha, beta, ratio_p, ratio_s, amp, kve0_p, kve0_s, r_o, z_h, k_s2
):  # pragma: no cover - compiled
    """The incident field (nxi, nky, 3) of :func:`incident_field`, fused per grid point:
    the plane-wave factors, the ring-mode sums and the displacement of the potentials,
    without grid-sized temporaries. The sums ``sum_n a_n u^n / kve_n`` (times kve_0) are
    polynomials in ``u`` with coefficients ``a_n prod_{m <= n} kve_{m-1} / kve_m``, summed
    by Horner's rule; a wavenumber whose coefficients fall below HORNER_FLOOR is summed
    in the product form of :func:`_plane_wave_sums` (bounded partial products)."""
    nxi, nn = ratio_p.shape
    nky = ky.shape[0]
    out = np.empty((nxi, nky, 3), dtype=np.complex128)
    cp = np.empty(nn, dtype=np.complex128)
    c1 = np.empty(nn, dtype=np.complex128)
    c2 = np.empty(nn, dtype=np.complex128)
    for i in range(nxi):
        a = alpha[i]
        b = beta[i]
        inv_a = 1.0 / a
        inv_b = 1.0 / b
        x = xi[i]
        ix = 1j * x
        cx = k_s2 - x * x
        # scaled coefficients for Horner's rule, and whether they are all representable
        horner = True
        rp = 1.0 + 0.0j
        rs = 1.0 + 0.0j
        for n in range(nn):
            if n > 0:
                rp = rp * ratio_p[i, n]
                rs = rs * ratio_s[i, n]
            if not (abs(rp) > HORNER_FLOOR and abs(rs) > HORNER_FLOOR):
                horner = False
            if not (np.isfinite(rp.real) and np.isfinite(rs.real)):
                horner = False
            cp[n] = amp[i, n, 0] * rp
            c1[n] = amp[i, n, 1] * rs
            c2[n] = amp[i, n, 2] * rs
        for j in range(nky):
            y = ky[j]
            g_a = np.sqrt(y * y + a * a)
            g_b = np.sqrt(y * y + b * b)
            um_a = (y - g_a) * inv_a
            up_a = -(y + g_a) * inv_a
            um_b = (y - g_b) * inv_b
            up_b = -(y + g_b) * inv_b
            if horner:
                sm0, sp0 = _series_pair(cp, nn, um_a, up_a)
                sm1, sp1 = _series_pair(c1, nn, um_b, up_b)
                sm2, sp2 = _series_pair(c2, nn, um_b, up_b)
            else:
                pm = 1.0 + 0.0j
                pp = 1.0 + 0.0j
                sm0 = amp[i, 0, 0]
                sp0 = sm0
                for n in range(1, nn):
                    r = ratio_p[i, n]
                    pm = pm * (um_a * r)
                    pp = pp * (up_a * r)
                    c = amp[i, n, 0]
                    sm0 += c * pm
                    sp0 += c * pp
                pm = 1.0 + 0.0j
                pp = 1.0 + 0.0j
                sm1 = amp[i, 0, 1]
                sp1 = sm1
                sm2 = amp[i, 0, 2]
                sp2 = sm2
                for n in range(1, nn):
                    r = ratio_s[i, n]
                    pm = pm * (um_b * r)
                    pp = pp * (up_b * r)
                    d1 = amp[i, n, 1]
                    d2 = amp[i, n, 2]
                    sm1 += d1 * pm
                    sp1 += d1 * pp
                    sm2 += d2 * pm
                    sp2 += d2 * pp
            sc = np.pi / g_a * np.exp(a * r_o + g_a * z_h) / kve0_p[i]
            phi = sc * 0.5 * (sm0 + sp0)
            sc = np.pi / g_b * np.exp(b * r_o + g_b * z_h) / kve0_s[i]
            psi = sc * (sm1 - sp1) * (-0.5j)
            chi = sc * 0.5 * (sm2 + sp2)
            iy = 1j * y
            out[i, j, 0] = ix * phi + cx * chi
            out[i, j, 1] = iy * phi - g_b * psi + ix * iy * chi
            out[i, j, 2] = g_a * phi + iy * psi + ix * g_b * chi
    return out


@numba.njit(cache=True, nogil=True, inline="always")
def _wave_face(s, ax, az, zeta, mu, lam, k):  # pragma: no cover - compiled
    """(u_x, u_z, sigma_xz, sigma_zz) of one wave ``(A_x, A_z) e^{s zeta}`` at ``zeta``
    (:func:`solver.ground.layered._field` for omega > 0, where the B terms vanish)."""
    e = np.exp(s * zeta) if zeta != 0.0 else 1.0 + 0.0j
    ux = ax * e
    uz = az * e
    sxz = mu * (s * ux - 1j * k * uz)
    szz = lam * (-1j * k * ux + s * uz) + 2.0 * mu * s * uz
    return ux, uz, sxz, szz


@numba.njit(cache=True, nogil=True, inline="always")
def _stiffness_from_waves(d, t, n):  # pragma: no cover - compiled
    """``K = T D^-1`` for one (n, n) pair (``K^T = D^-T T^T``, partial pivoting)."""
    dt = np.empty((n, n), dtype=np.complex128)
    tt = np.empty((n, n), dtype=np.complex128)
    for i in range(n):
        for j in range(n):
            dt[i, j] = d[j, i]
            tt[i, j] = t[j, i]
    _solve_one(dt, tt)
    k = np.empty((n, n), dtype=np.complex128)
    for i in range(n):
        for j in range(n):
            k[i, j] = tt[j, i]
    return k


@compile_lock.locked
@numba.njit(cache=True, nogil=True)
def _stack_kernel(k_nodes, mu, lam, kp, ks, h):  # pragma: no cover - compiled
    """:func:`_stack_solution` for omega > 0, compiled per wavenumber: the media
    ``mu, lam, kp, ks`` (nm,) top first, the last the host half-space, ``h`` (nm - 1,)
    the layers' thicknesses; the layer and half-space matrices of
    :mod:`solver.ground.layered` (Kausel & Roesset 1981) built from the same waves."""
    nk = k_nodes.shape[0]
    nl = h.shape[0]
    n = 2 * (nl + 1)
    out = np.empty((nk, n, 2), dtype=np.complex128)
    d = np.empty((4, 4), dtype=np.complex128)
    t = np.empty((4, 4), dtype=np.complex128)
    for q in range(nk):
        k = k_nodes[q]
        ik = 1j * k
        big = np.zeros((n, n), dtype=np.complex128)
        for m in range(nl + 1):
            a = np.sqrt(k * k - kp[m] * kp[m])
            b = np.sqrt(k * k - ks[m] * ks[m])
            mu_m = mu[m]
            lam_m = lam[m]
            # columns: down P, down SV, up P, up SV (solver.ground.layered._columns)
            for j in range(4):
                sign = -1.0 if j < 2 else 1.0
                if j % 2 == 0:
                    sv, ax, az = sign * a, -ik, sign * a
                else:
                    sv, ax, az = sign * b, -sign * b, -ik + 0.0j
                if m < nl:
                    hm = h[m]
                    up = j >= 2
                    ux0, uz0, sxz0, szz0 = _wave_face(
                        sv, ax, az, -hm if up else 0.0, mu_m, lam_m, k
                    )
                    uxh, uzh, sxzh, szzh = _wave_face(sv, ax, az, 0.0 if up else hm, mu_m, lam_m, k)
                    d[0, j], d[1, j], d[2, j], d[3, j] = ux0, uz0, uxh, uzh
                    t[0, j], t[1, j], t[2, j], t[3, j] = -sxz0, -szz0, sxzh, szzh
                elif j < 2:
                    ux0, uz0, sxz0, szz0 = _wave_face(sv, ax, az, 0.0, mu_m, lam_m, k)
                    d[0, j], d[1, j] = ux0, uz0
                    t[0, j], t[1, j] = -sxz0, -szz0
            if m < nl:
                kl = _stiffness_from_waves(d, t, 4)
                for i in range(4):
                    for j in range(4):
                        big[2 * m + i, 2 * m + j] += kl[i, j]
            else:
                kh = _stiffness_from_waves(d[:2, :2].copy(), t[:2, :2].copy(), 2)
                for i in range(2):
                    for j in range(2):
                        big[n - 2 + i, n - 2 + j] += kh[i, j]
                rhs = np.zeros((n, 2), dtype=np.complex128)
                # force per unit incident displacement (M K_H M + K_H), M = diag(1, -1)
                for i in range(2):
                    for j in range(2):
                        mi = 1.0 if i == 0 else -1.0
                        mj = 1.0 if j == 0 else -1.0
                        rhs[n - 2 + i, j] = mi * kh[i, j] * mj + kh[i, j]
        _solve_one(big, rhs)
        for i in range(n):
            out[q, i, 0] = rhs[i, 0]
            out[q, i, 1] = rhs[i, 1]
    return out


def incident_field(
    soil: ComplexMedium,
    omega: float,
    xi: np.ndarray,
    amplitudes: np.ndarray,
    r_o: float,
    depth_below: float,
    ky: np.ndarray,
) -> np.ndarray:
    """Full-space displacement spectrum at a plane ``depth_below`` [m] above the axis.

    ``amplitudes`` (nxi, nn, 3) soil potentials normalised at ``r_o``
    (:meth:`solver.tunnel.pip.PipeInPipe.soil_amplitudes`), ``ky`` (nky,) [rad/m].
    Returns ``(u_x, u_y, u_z)`` spectra (nxi, nky, 3) [m per unit of the modal load],
    such that ``u(x, y) = (1/2pi)^2 int int u e^{i xi x + i k_y y}`` at that plane.
    Compiled (:func:`_incident_grid`); :func:`incident_field_plain` is the same in numpy.
    """
    xi = np.asarray(xi, dtype=float)
    ky = np.asarray(ky, dtype=float)
    alpha, beta = radial_wavenumbers(soil, omega, xi)  # (nxi,)
    k_s2 = complex(soil.wavenumbers(omega)[1] ** 2)
    nn = amplitudes.shape[1]
    ratios, kve0 = [], []
    for kappa in (alpha, beta):
        table = kve_orders(nn, kappa * r_o)  # (nxi, nn + 1)
        ratio = np.ones((xi.shape[0], nn), dtype=complex)
        ratio[:, 1:] = table[:, : nn - 1] / table[:, 1:nn]  # kve_{n-1} / kve_n
        ratios.append(ratio)
        kve0.append(np.ascontiguousarray(table[:, 0]))
    return _incident_grid(
        xi,
        ky,
        np.ascontiguousarray(alpha, dtype=complex),
        np.ascontiguousarray(beta, dtype=complex),
        ratios[0],
        ratios[1],
        np.ascontiguousarray(amplitudes, dtype=complex),
        kve0[0],
        kve0[1],
        float(r_o),
        -float(depth_below),
        k_s2,
    )


def incident_field_plain(
    soil: ComplexMedium,
    omega: float,
    xi: np.ndarray,
    amplitudes: np.ndarray,
    r_o: float,
    depth_below: float,
    ky: np.ndarray,
) -> np.ndarray:
    """:func:`incident_field` in numpy with the plane-wave sums compiled apart (the plain
    reference of the fused kernel; the same formulas).

    ``amplitudes`` (nxi, nn, 3) soil potentials normalised at ``r_o``
    (:meth:`solver.tunnel.pip.PipeInPipe.soil_amplitudes`), ``ky`` (nky,) [rad/m].
    Returns ``(u_x, u_y, u_z)`` spectra (nxi, nky, 3) [m per unit of the modal load],
    such that ``u(x, y) = (1/2pi)^2 int int u e^{i xi x + i k_y y}`` at that plane.
    """
    xi = np.asarray(xi, dtype=float)[:, None]
    ky = np.asarray(ky, dtype=float)[None, :]
    alpha, beta = radial_wavenumbers(soil, omega, xi)  # (nxi, 1)
    k_s2 = soil.wavenumbers(omega)[1] ** 2
    z_h = -float(depth_below)
    nn = amplitudes.shape[1]
    out = np.zeros((xi.shape[0], ky.shape[1], 3), dtype=complex)
    fields = {}
    for name, kappa in (("p", alpha), ("s", beta)):
        gamma = np.sqrt(ky**2 + kappa**2)
        table = kve_orders(nn, kappa[:, 0] * r_o)  # (nxi, nn + 1)
        ratio = np.ones((xi.shape[0], nn), dtype=complex)
        ratio[:, 1:] = table[:, : nn - 1] / table[:, 1:nn]  # kve_{n-1} / kve_n
        u_minus = (ky - gamma) / kappa
        u_plus = -(ky + gamma) / kappa
        scale = np.pi / gamma * np.exp(kappa * r_o + gamma * z_h) / table[:, :1]
        fields[name] = (gamma, ratio, u_minus, u_plus, scale)
    # cos(n theta) <-> (u_-^n + u_+^n)/2 ; sin(n theta) <-> (u_-^n - u_+^n)/(2i)
    g_a, ratio, um, up, sc = fields["p"]
    sm, sp = _plane_wave_sums(np.ascontiguousarray(amplitudes[None, ..., 0]), um, up, ratio)
    phi = sc * 0.5 * (sm[0] + sp[0])
    g_b, ratio, um, up, sc = fields["s"]
    amp_s = np.ascontiguousarray(np.moveaxis(amplitudes[..., 1:], -1, 0))
    sm, sp = _plane_wave_sums(amp_s, um, up, ratio)
    psi = sc * (sm[0] - sp[0]) / 2j
    chi = sc * 0.5 * (sm[1] + sp[1])
    ix, iy = 1j * xi, 1j * ky
    # u = grad(phi) - curl(psi e_x) + curl curl(chi e_x) (the cylindrical frame of
    # solver.tunnel.cavity is left-handed, so its psi enters with a minus)
    out[..., 0] = ix * phi + (k_s2 - xi**2) * chi
    out[..., 1] = iy * phi - g_b * psi + ix * iy * chi
    out[..., 2] = g_a * phi + iy * psi + ix * g_b * chi
    return out


def stack_response(
    layers: list[ComplexMedium], host: ComplexMedium, omega: float, k: np.ndarray
) -> np.ndarray:
    """Vertical surface displacement per incident up-going displacement at the top of
    ``host``, (nk, 2) [-] for the P-SV components ``(u_rho, u_z)`` at radial wavenumbers
    ``k`` [rad/m] (module docstring, step 2). SH moves the surface horizontally only."""
    u = _stack_solution(layers, host, omega, k)
    # solver.ground.layered's convention exp(-i k x): its u_x is -u_rho
    return np.stack([-u[:, 1, 0], u[:, 1, 1]], axis=-1)


def _stack_solution(
    layers: list[ComplexMedium],
    host: ComplexMedium,
    omega: float,
    k: np.ndarray,
    plain: bool = False,
) -> np.ndarray:
    """Displacements (u_x', u_z) of every interface of the stack, surface first, per
    incident up-going displacement at the top of ``host``: (nk, n, 2) in the convention
    of :mod:`solver.ground.layered` (``exp(-i k x)``, ``u_x' = -u_rho``), columns the
    incident ``(u_x', u_z)`` (module docstring, step 2). Compiled per wavenumber
    (:func:`_stack_kernel`) for omega > 0; ``plain`` (or omega 0): the numpy assembly
    of :mod:`solver.ground.layered`'s matrices, the reference."""
    kk = np.maximum(np.asarray(k, dtype=float), 1e-9)
    if omega > 0.0 and not plain:
        media = [*layers, host]
        kp, ks = zip(*(m.wavenumbers(omega) for m in media), strict=True)
        return _stack_kernel(
            np.ascontiguousarray(kk.ravel()),
            np.array([m.shear_modulus for m in media], dtype=complex),
            np.array([m.lame_lambda for m in media], dtype=complex),
            np.array(kp, dtype=complex),
            np.array(ks, dtype=complex),
            np.array([float(m.thickness) for m in layers], dtype=float),
        )
    k_h = halfspace_stiffness(host, omega, kk)
    mirror = np.array([1.0, -1.0])
    # force on the stack per unit incident displacement: (M K_H M + K_H)
    f_eq = mirror[:, None] * k_h * mirror[None, :] + k_h
    n = 2 * (len(layers) + 1)
    big = np.zeros((kk.size, n, n), dtype=complex)
    for i, layer in enumerate(layers):
        big[:, 2 * i : 2 * i + 4, 2 * i : 2 * i + 4] += layer_stiffness(layer, omega, kk)
    big[:, n - 2 :, n - 2 :] += k_h
    rhs = np.zeros((kk.size, n, 2), dtype=complex)
    rhs[:, n - 2 :, :] = f_eq
    # (nk, n, 2): columns per incident (u_x', u_z); compiled small solves (partial pivoting)
    return small_solve.solve(big, rhs)


def layer_response(
    layers: list[ComplexMedium], host: ComplexMedium, omega: float, k: np.ndarray, depth: float
) -> np.ndarray:
    """Vertical displacement at ``depth`` [m] below the surface, within the layers
    (``0 < depth <=`` their base), per incident up-going displacement ``(u_rho, u_z)``
    at the top of ``host``: (nk, 2) [-], the whole field there (incident and scattered
    are one wave field in the layers). The layer holding ``depth`` is cut in two of its
    own medium (:func:`solver.ground.layered.split_at_depth`; Kausel & Roesset 1981,
    sec. 3) and the stack solved as :func:`stack_response`."""
    if float(depth) > sum(float(m.thickness) for m in layers) + 1e-9:
        raise ValueError("layer_response: depth below the layers (use scattered_at_top)")
    stack, index = split_at_depth(layers, host, float(depth))
    u = _stack_solution(stack, host, omega, k)
    row = 2 * index + 1
    return np.stack([-u[:, row, 0], u[:, row, 1]], axis=-1)


def scattered_at_top(
    layers: list[ComplexMedium], host: ComplexMedium, omega: float, k: np.ndarray
) -> np.ndarray:
    """The scattered (down-going) displacement ``(u_rho, u_z)`` at the top of ``host``
    per incident up-going ``(u_rho, u_z)`` there: (nk, 2, 2) [-], the interface's
    displacement minus the incident field's (module docstring, step 2; homogeneous
    half-space at vertical incidence: the identity, the reflection that doubles the
    surface motion)."""
    u = _stack_solution(layers, host, omega, k)[:, -2:, :] - np.eye(2)
    m = np.array([-1.0, 1.0])  # exp(-i k x) <-> exp(+i k rho): u_x' = -u_rho
    return m[None, :, None] * u * m[None, None, :]


def downgoing_vertical(medium: ComplexMedium, omega: float, k: np.ndarray, depth: float):
    """Vertical displacement at ``depth`` [m] below the top of a half-space of
    ``medium`` per displacement ``(u_rho, u_z)`` of a down-going P-SV field at its top:
    ``(p_rho, p_z)``, each of the shape of ``k`` [rad/m] (radial wavenumber, > 0).

    The field is the two down-going waves of :mod:`solver.ground.layered` (P:
    ``(u_x', u_z) = (-i k, -a) e^{-a z}``, SV: ``(b, -i k) e^{-b z}``, ``a, b =
    sqrt(k^2 - k_p,s^2)``), matched to the top displacement: ``u(z) = D(z) D(0)^-1
    u(0)``, whose vertical row is ``[i a k (E_a - E_b), a b E_a - k^2 E_b] / (a b - k^2)``
    (``E = e^{-a z}, e^{-b z}``), written without cancellation:
    ``a b - k^2 = (k_p^2 k_s^2 - k^2 (k_p^2 + k_s^2)) / (a b + k^2)`` and
    ``E_a - E_b = E_b expm1(-(a - b) z)``, ``a - b = (k_s^2 - k_p^2) / (a + b)``.
    ``depth`` 0 gives ``(0, 1)``.
    """
    k = np.asarray(k, dtype=float)
    k_p, k_s = medium.wavenumbers(omega)
    kp2, ks2, k2 = k_p * k_p, k_s * k_s, k * k
    a = np.sqrt(k2 - kp2 + 0j)
    b = np.sqrt(k2 - ks2 + 0j)
    det = (kp2 * ks2 - k2 * (kp2 + ks2)) / (a * b + k2)
    e_b = np.exp(-b * depth)
    e_a = np.exp(-a * depth)
    diff = e_b * np.expm1(-(ks2 - kp2) / (a + b) * depth)
    # the + convention (u_rho = -u_x'): the u_rho column changes sign
    p_rho = -1j * a * k * diff / det
    p_z = (a * b * e_a - k2 * e_b) / det
    return p_rho, p_z


def surface_spectrum(
    layers: list[ComplexMedium],
    host: ComplexMedium,
    omega: float,
    xi: np.ndarray,
    ky: np.ndarray,
    incident: np.ndarray,
    nodes: np.ndarray | None = None,
    exact: bool = False,
) -> np.ndarray:
    """Vertical surface displacement spectrum (nxi, nky) for the up-going ``incident``
    field (nxi, nky, 3) met at the top of ``host`` (the base of ``layers``).

    The stack's response depends on ``k = |(xi, k_y)|`` only: it is solved on the 1D
    rule ``nodes`` [rad/m] (:func:`stack_nodes`; default: twice as fine as the 2D grid's
    mean k_y spacing throughout, the plain reference) and splined (real and imaginary
    parts) onto the grid; ``exact``: solved at every grid point instead (few points,
    or where the incident field's P and S parts nearly cancel: a slow moving load,
    whose potentials grow like ``(c_s / v)^2`` while their sum does not, so the spline's
    error would be amplified by as much).
    """
    xi2, ky2 = np.meshgrid(np.asarray(xi, float), np.asarray(ky, float), indexing="ij")
    k = np.hypot(xi2, ky2)
    kq = np.where(k > 0, k, 1e-9)
    c, s = xi2 / kq, ky2 / kq
    u_rho = c * incident[..., 0] + s * incident[..., 1]
    if exact:
        r = stack_response(layers, host, omega, k.ravel()).reshape(k.shape + (2,))
        return r[..., 0] * u_rho + r[..., 1] * incident[..., 2]
    if nodes is None:
        ky = np.asarray(ky, float)
        step = (ky.max() - ky.min()) / max(ky.size, 1) / 2.0
        nodes = np.linspace(0.0, float(k.max()) * (1 + 1e-9) + step, int(k.max() / step) + 3)
    resp = stack_response(layers, host, omega, nodes)
    spline = CubicSpline(nodes, np.concatenate([resp.real, resp.imag], axis=-1), axis=0)
    vals = spline(k)
    r = vals[..., :2] + 1j * vals[..., 2:]
    return r[..., 0] * u_rho + r[..., 1] * incident[..., 2]


def depth_spectrum(
    layers: list[ComplexMedium],
    host: ComplexMedium,
    omega: float,
    xi: np.ndarray,
    ky: np.ndarray,
    incident: np.ndarray,
    depth: float,
    nodes: np.ndarray | None = None,
    exact: bool = False,
) -> np.ndarray:
    """:func:`surface_spectrum` at ``depth`` [m] > 0 below the surface: vertical
    displacement spectrum (nxi, nky) for the up-going ``incident`` field met at the top
    of ``host``.

    In the layers (``depth`` up to their base) the whole field
    (:func:`layer_response`); below them, in ``host``, the scattered field only
    (:func:`scattered_at_top` carried down by :func:`downgoing_vertical` over
    ``depth`` minus the layers' thickness), to which the caller adds the PiP
    full-space field at the point itself (the incident field, whose plane-wave
    expansion holds above the tunnel only). The stack's operator is splined over
    ``nodes`` as in :func:`surface_spectrum` (or solved at every grid point, ``exact``);
    the half-space's propagator, whose phase ``e^{-a z}`` turns faster with depth, is
    evaluated exactly at every grid point.
    """
    xi2, ky2 = np.meshgrid(np.asarray(xi, float), np.asarray(ky, float), indexing="ij")
    k = np.hypot(xi2, ky2)
    kq = np.where(k > 0, k, 1e-9)
    c, s = xi2 / kq, ky2 / kq
    u_rho = c * incident[..., 0] + s * incident[..., 1]
    base = sum(float(m.thickness) for m in layers)
    in_layers = float(depth) <= base + 1e-9

    def operator(kv: np.ndarray) -> np.ndarray:
        if in_layers:
            return layer_response(layers, host, omega, kv, depth)  # (nk, 2)
        return scattered_at_top(layers, host, omega, kv).reshape(kv.size, 4)

    if exact:
        r = operator(k.ravel()).reshape(k.shape + (-1,))
    else:
        if nodes is None:
            kyv = np.asarray(ky, float)
            step = (kyv.max() - kyv.min()) / max(kyv.size, 1) / 2.0
            nodes = np.linspace(0.0, float(k.max()) * (1 + 1e-9) + step, int(k.max() / step) + 3)
        resp = operator(nodes)
        spline = CubicSpline(nodes, np.concatenate([resp.real, resp.imag], axis=-1), axis=0)
        vals = spline(k)
        half = resp.shape[-1]
        r = vals[..., :half] + 1j * vals[..., half:]
    if in_layers:
        return r[..., 0] * u_rho + r[..., 1] * incident[..., 2]
    # scattered (u_rho, u_z) at the top of host, then down to the receiver
    sc_rho = r[..., 0] * u_rho + r[..., 1] * incident[..., 2]
    sc_z = r[..., 2] * u_rho + r[..., 3] * incident[..., 2]
    p_rho, p_z = downgoing_vertical(host, omega, kq, float(depth) - base)
    return p_rho * sc_rho + p_z * sc_z


#: the surface field of a wavenumber k is dropped where the evanescent decay from the
#: tunnel's outer surface to the ground surface exceeds exp(-DECAY_LIMIT) (~1e-11)
DECAY_LIMIT = 25.0
#: the fine rules (k_y panels, stack nodes) cover the propagating waves up to this
#: multiple of the largest shear wavenumber (Rayleigh and Love waves lie below 1.15)
FINE_FACTOR = 1.4


def evanescent_cutoff(
    layers: list[ComplexMedium], host: ComplexMedium, omega: float, gap: float
) -> float:
    """Wavenumber [rad/m] beyond which no wave reaches the surface (DECAY_LIMIT).

    A plane wave of horizontal wavenumber ``k`` decays at least as
    ``exp(-sum_i h_i Re sqrt(k^2 - k_s,i^2))`` through the layers (thickness ``h_i``,
    shear wavenumber ``k_s,i``, the slowest wave of each) and over ``gap`` [m] of the
    host medium (from the tunnel's outer surface, where the cylindrical field's ring
    modes are carried: ``sum_n (gamma r_o)^n / n! <= exp(gamma r_o)``, so the plane
    above the axis at ``depth_below`` sees ``gap = depth_below - r_o``).
    """
    media = [(float(np.real(m.wavenumbers(omega)[1])), float(m.thickness)) for m in layers]
    media.append((float(np.real(host.wavenumbers(omega)[1])), max(float(gap), 0.0)))
    thick = sum(h for _, h in media)
    if thick <= 0:
        return np.inf

    def decay(k: float) -> float:
        return sum(h * np.sqrt(max(k * k - ks * ks, 0.0)) for ks, h in media)

    lo = max(ks for ks, _ in media)
    hi = lo + DECAY_LIMIT / thick + 1e-9
    while decay(hi) < DECAY_LIMIT:
        hi *= 2.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if decay(mid) < DECAY_LIMIT else (lo, mid)
    return hi


#: growth of the panel widths from the fine to the coarse rule (the tails of the surface
#: wave poles decay like 1 / (k - k_R): graded, not a jump)
GROWTH = 1.15


def _fine_coarse_edges(top: float, fine_end: float, fine: float, coarse: float) -> np.ndarray:
    """Panel edges over [0, top]: width ``fine`` up to ``fine_end``, then widths growing
    by GROWTH per panel up to ``coarse``, which they keep to ``top``."""
    fine_end = min(fine_end, top)
    edges = list(np.linspace(0.0, fine_end, max(int(np.ceil(fine_end / fine)), 1) + 1))
    width = fine
    while edges[-1] < top * (1 - 1e-12):
        width = min(width * GROWTH, coarse)
        if width >= coarse:
            n = max(int(np.ceil((top - edges[-1]) / coarse)), 1)
            edges.extend(np.linspace(edges[-1], top, n + 1)[1:])
            break
        edges.append(min(edges[-1] + width, top))
    return np.asarray(edges)


def stack_nodes(
    media: list[ComplexMedium], omega: float, k_max: float, ky: Quadrature
) -> np.ndarray:
    """1D wavenumber nodes [rad/m] for :func:`stack_response` on [0, ``k_max``].

    Spacing a quarter of the k_y rule's fine panels over the propagating waves (up to
    FINE_FACTOR times the largest shear wavenumber), a sixth of its coarse panels and at
    most a tenth of the thickest layer's inverse beyond, where the stack is evanescent
    and smooth (``exp(-k h)`` on the scale of its layers)."""
    ks = max(float(np.real(m.wavenumbers(omega)[1])) for m in media)
    widths = np.diff(ky.edges)
    fine, coarse = float(widths.min()) / 12.0, float(widths.max()) / 12.0
    thick = max([float(m.thickness) for m in media if m.thickness] or [1.0])
    coarse = min(coarse, 0.1 / thick)
    k_max = float(k_max) * (1 + 1e-9) + fine
    return _fine_coarse_edges(k_max, FINE_FACTOR * ks, fine, max(coarse, fine))


def ky_rule(
    media: list[ComplexMedium],
    omega: float,
    depth_below: float,
    y_max: float,
    refine=1.0,
    k_cut: float | None = None,
    distance: float | None = None,
):
    """Panels over ``k_y`` in [0, K] for the surface integral (even in k_y for u_z).

    K covers the slowest medium's shear waves by 40 % and the evanescent tail of the
    host's field to ``exp(-20)`` at ``depth_below``, and ends at ``k_cut`` when given
    (:func:`evanescent_cutoff`). The panels are narrower than half the least damped
    shear wave's width and than one period of ``cos(k_y y_max)``; with ``k_cut`` given
    (the adaptive rule) only up to FINE_FACTOR times the largest shear wavenumber,
    beyond which the integrand is evanescent and smooth: there the panels are one
    period of ``cos(k_y y_max)`` wide and at most ``4 / depth`` (the integrand decays
    as ``exp(-k_y depth)``), ``depth`` the distance from the tunnel to the surface, or
    ``distance`` [m] when given (a receiver at depth: the shortest path of the waves).
    Without ``k_cut``, the fine panels run throughout (the plain reference).
    """
    ks = [float(np.real(m.wavenumbers(omega)[1])) for m in media]
    eta = min(float(np.imag(m.shear_modulus) / np.real(m.shear_modulus)) for m in media)
    top = max(1.4 * max(ks), np.hypot(ks[-1], 20.0 / max(depth_below, 0.1)))
    period = 2.0 * np.pi / max(y_max + 5.0, 5.0)
    width = max(eta, 0.02) * min(ks)
    width = min(width, period, 0.25 * min(ks)) / refine
    if k_cut is None:
        edges = np.linspace(0.0, top, int(np.ceil(top / width)) + 1)
        return panel_quadrature(edges)
    top = min(top, float(k_cut))
    depth = depth_below + sum(float(m.thickness) for m in media[:-1])
    if distance is not None:
        depth = float(distance)
    coarse = max(min(period, 4.0 / max(depth, 0.1)) / refine, width)
    return panel_quadrature(_fine_coarse_edges(top, FINE_FACTOR * max(ks), width, coarse))
