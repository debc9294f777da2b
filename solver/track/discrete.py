"""Rail on discrete supports (sleepers or rail seats at a constant spacing).

Dynamic receptances come from the exact infinite-lattice solution of
:mod:`solver.track.periodic` (the free rail loaded by the seat reactions, solved with
Floquet waves rather than by truncating to N sleepers). Rail seats are

- ``rigid_base``: the pad on a rigid base;
- ``ballasted``: pad, sleeper mass, ballast (and subgrade in series), reduced to one
  seat stiffness (:func:`solver.track.support.two_layer_stiffness`);
- ``slab_beam``: the pad on a continuous slab beam on its resilient layer, with the
  embedded sleeper blocks as rigid masses on the slab at each seat: the slab's
  seat-to-seat receptance enters the lattice kernel
  (:func:`solver.track.periodic.slab_exponentials`);
- ``ballasted`` on continuum layers (a ``continuum`` substructure): the pad on the
  sleeper block resting on plane-stress layers on a Winkler foundation; the layers'
  seat-to-seat kernel ``H(d) = h0 delta_d0 + sum_l c_l lambda_l^|d|``
  (:mod:`solver.track.continuum`) enters the lattice kernel like the slab's, its local
  part ``h0`` in series with the pad (seat stiffness ``k_p / (1 + k_p h0)``).

At zero frequency the free rail has no decaying Green's function; the static receptance
is solved directly (:meth:`DiscreteTrack.static_receptance`) with the static free-beam influence
``|x|^3 / (12 EI) - |x| / (2 kGA)`` plus a rigid-body motion fixed by equilibrium, on
the ``N`` sleepers either side within which the static deflection decays by ``e^-40``.
"""

from __future__ import annotations

import functools
from dataclasses import replace
from typing import Any

import numpy as np

from solver.damping import modulus_factor
from solver.errors import ModelInputError
from solver.scenario import ContinuumSubstructure, Track
from solver.track import beam
from solver.track.periodic import Lattice, slab_exponentials, solve_lattice
from solver.track.support import layers, two_layer_stiffness

#: static solution: deflection decay (in units of e-folding lengths) covered by the seats
STATIC_DECAY_LENGTHS = 40.0
#: static solution: most seats either side of the load
STATIC_MAX_SEATS = 400
#: rail loss factor used when none is given: selects the outgoing Floquet waves
#: (limiting absorption; a lossless lattice has no unique steady state in its pass bands)
LIMITING_LOSS_FACTOR = 1e-9


def static_free_rail(rail, x: np.ndarray) -> np.ndarray:
    """Static influence of the free rail [m/N] up to a rigid-body motion.

    Euler ``|x|^3 / (12 EI)``; Timoshenko adds the shear term ``-|x| / (2 kGA)``
    (``EI w'''' = p`` and ``kGA w_s'' = -p``); loss factors on the moduli.
    """
    ax = np.abs(x)
    factor = modulus_factor(rail.loss_factor, 0.0, rail.damping_model)  # static: F(0)
    out = ax**3 / (12.0 * rail.bending_stiffness * factor)
    if rail.theory == "timoshenko":
        out = out - ax / (2.0 * rail.shear_stiffness * factor)
    return out


def continuum_of(track: Track) -> ContinuumSubstructure | None:
    """The track's continuum substructure (CONTRACT §2 ``track.substructure``), if any."""
    for layer in track.substructure:
        if isinstance(layer, ContinuumSubstructure):
            return layer
    return None


class DiscreteTrack:
    """A rail on rail seats at ``track.sleeper_spacing`` (CONTRACT §2 ``discrete``).

    Positions ``x`` [m] are measured from a sleeper (rail seat); receptances are
    periodic in ``x_load`` with the sleeper spacing.
    """

    def __init__(self, track: Track) -> None:
        if not track.sleeper_spacing or track.sleeper_spacing <= 0:
            raise ModelInputError("a discrete support needs a positive sleeper_spacing")
        self.track = track
        self.spacing = float(track.sleeper_spacing)
        self.layers = layers(track, per_seat=True)
        self.pinned_pinned_frequency = beam.pinned_pinned_frequency(track.rail, self.spacing)
        self.attrs: dict[str, Any] = {
            "model": track.model,
            "support": "discrete",
            "sleeper_spacing_m": self.spacing,
            "pinned_pinned_frequency_Hz": self.pinned_pinned_frequency,
        }
        self._cache: tuple[bytes, Lattice] | None = None
        self._static: dict[float, tuple] = {}
        self.warnings: list[str] = []
        self.continuum = None
        sub = continuum_of(track)
        if sub is not None:
            from solver.track.continuum import ContinuumBay

            self.continuum = ContinuumBay(sub, self.spacing, self.layers.sleeper_mass)
            self.attrs["substructure"] = "continuum"
            self.attrs["continuum_columns_dof"] = int(self.continuum.n_column)

    # -- the lattice ---------------------------------------------------------------

    def lattice(self, frequency: np.ndarray) -> Lattice:
        """Floquet solution at ``frequency`` [Hz] (nf,), all > 0; cached for the last grid."""
        frequency = np.asarray(frequency, dtype=float)
        key = frequency.tobytes()
        if self._cache is not None and self._cache[0] == key:
            return self._cache[1]
        omega = 2.0 * np.pi * frequency
        rail_data = self.track.rail
        if rail_data.loss_factor == 0.0:
            rail_data = replace(rail_data, loss_factor=LIMITING_LOSS_FACTOR)
        rail = beam.free_rail(rail_data, omega)
        rho_r = np.exp(-rail.decay * self.spacing)
        if self.continuum is not None:
            kp = self.layers.pad.complex_stiffness(omega) + 0j * omega
            ker = self.continuum.kernel(omega)
            for w in ker.warnings:
                if w not in self.warnings:
                    self.warnings.append(w)
            seat = kp / (1.0 + kp * ker.h0)  # the pad in series with the local part
            kappa = seat[:, None] * np.concatenate([rail.amplitude, ker.c], axis=1)
            rho = np.concatenate([rho_r, ker.lam], axis=1)
            lat = solve_lattice(rail, kappa, rho, self.spacing, secular=True)
            self._cache = (key, lat)
            return lat
        if self.track.model == "slab_beam":
            kp = self.layers.pad.complex_stiffness(omega) + 0j * omega
            slab = beam.slab_on_foundation(
                self.track.slab_beam, omega, self.layers.slab_support.complex_stiffness(omega)
            )
            c, eta = slab_exponentials(slab, self.layers.sleeper_mass, omega, self.spacing)
            kappa = kp[:, None] * np.concatenate([rail.amplitude, c], axis=1)
            rho = np.concatenate([rho_r, eta], axis=1)
        else:
            k = two_layer_stiffness(self.layers, omega)
            kappa = k[:, None] * rail.amplitude
            rho = rho_r
        lat = solve_lattice(rail, kappa, rho, self.spacing)
        self._cache = (key, lat)
        return lat

    def slab_receptance(self, frequency: np.ndarray) -> np.ndarray | None:
        """Slab point receptance [m/N] (nf,) at a rail seat, for a force on the slab.

        The slab beam on its resilient layer with the sleeper blocks at every seat
        (pads and rail removed): the seat-to-seat sequence ``H~(0)`` of
        :func:`solver.track.periodic.slab_exponentials`. ``None`` without a slab.
        """
        if self.track.model != "slab_beam":
            return None
        omega = 2.0 * np.pi * np.atleast_1d(np.asarray(frequency, dtype=float))
        slab = beam.slab_on_foundation(
            self.track.slab_beam, omega, self.layers.slab_support.complex_stiffness(omega)
        )
        c, _ = slab_exponentials(slab, self.layers.sleeper_mass, omega, self.spacing)
        return c.sum(axis=1)

    def floquet_multipliers(self, frequency: np.ndarray) -> np.ndarray:
        """Decaying Floquet multipliers ``lambda`` per bay (``|lambda| < 1``), (nf, J).

        The propagation constant of each free wave is ``-log(lambda)`` per sleeper bay.
        """
        return self.lattice(frequency).lam

    def decay_rate(self, frequency: np.ndarray) -> np.ndarray:
        """Decay rate of the least attenuated free wave [dB/m], (nf,).

        ``-20 log10 |lambda| / L`` for the Floquet multiplier of largest modulus
        (Thompson 2009, sec. 3.4; Mead 1970). At 0 Hz the limit of the lattice is
        taken at 1e-3 Hz (the free rail has no static waves).
        """
        f = np.maximum(np.atleast_1d(np.asarray(frequency, dtype=float)), 1e-3)
        lam = np.abs(self.lattice(f).lam).max(axis=1)
        return -20.0 * np.log10(lam) / self.spacing

    # -- receptances -----------------------------------------------------------------

    def transfer_receptances(
        self, frequency: np.ndarray, x_load: np.ndarray, x_response: np.ndarray
    ) -> np.ndarray:
        """Rail receptances for several load positions at once [m/N], (nf, nload, nx).

        ``frequency`` [Hz] (nf,), 0 allowed; ``x_load`` (nload,) and ``x_response``
        (nx,) [m] from a sleeper, anywhere along the rail.
        """
        xl = np.atleast_1d(np.asarray(x_load, dtype=float))
        x = np.atleast_1d(np.asarray(x_response, dtype=float))
        return self._receptances(frequency, xl, x[None, :] - xl[:, None])

    def offset_receptances(
        self, frequency: np.ndarray, x_load: np.ndarray, offsets: np.ndarray
    ) -> np.ndarray:
        """Receptances from each load at ``x_load`` (nload,) [m] to ``x_load + offsets``.

        ``offsets`` (noff,) [m], the same for every load (e.g. a moving wheel's lead
        over where a force acted). Returns [m/N], (nf, nload, noff).
        """
        xl = np.atleast_1d(np.asarray(x_load, dtype=float))
        d = np.atleast_1d(np.asarray(offsets, dtype=float))
        return self._receptances(frequency, xl, np.broadcast_to(d, (xl.size, d.size)))

    def _receptances(self, frequency, xl: np.ndarray, offsets: np.ndarray) -> np.ndarray:
        """Receptances (nf, nload, nx) for loads ``xl`` and responses ``xl + offsets``."""
        f = np.atleast_1d(np.asarray(frequency, dtype=float))
        if np.any(f < 0):
            raise ModelInputError("frequencies must be >= 0 Hz")
        bay = np.floor(xl / self.spacing)
        zeta = xl - bay * self.spacing
        x_rel = zeta[:, None] + offsets  # from the sleeper left of each load
        out = np.empty((f.size, *x_rel.shape), complex)
        dyn = np.flatnonzero(f > 0)
        if dyn.size:
            lat = self.lattice(f[dyn])
            r_plus, r_minus = lat.amplitudes(zeta)
            if dyn[-1] - dyn[0] + 1 == dyn.size:  # one block (0 Hz first, if at all)
                lat.rail_responses(zeta, x_rel, r_plus, r_minus, out=out[dyn[0] : dyn[-1] + 1])
            else:
                out[dyn] = lat.rail_responses(zeta, x_rel, r_plus, r_minus)
        static = np.flatnonzero(f == 0)
        for i in range(xl.size if static.size else 0):
            out[static, i] = self.static_receptance(zeta[i], x_rel[i])
        return out

    def transfer_receptance(
        self, frequency: np.ndarray, x_load: float, x_response: np.ndarray
    ) -> np.ndarray:
        """Rail displacement at ``x_response`` [m] per unit force at ``x_load`` [m].

        ``frequency`` [Hz] (nf,), 0 allowed. Returns complex [m/N], (nf, nx).
        """
        return self.transfer_receptances(frequency, [x_load], x_response)[:, 0]

    def receptance_matrix(self, frequency: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Receptances between the points ``x`` [m] (e.g. wheels), (nf, n, n) [m/N]."""
        return self.transfer_receptances(frequency, x, x)

    def point_receptance(self, frequency: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Point receptance [m/N] at each position ``x`` [m], (nf, nx)."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        f = np.atleast_1d(np.asarray(frequency, dtype=float))
        out = np.empty((f.size, x.size), complex)
        for i, xi in enumerate(x):
            out[:, i] = self.transfer_receptance(f, xi, [xi])[:, 0]
        return out

    # -- statics -------------------------------------------------------------------

    def static_seats(self) -> int:
        """Seats either side of the load in the static solution (from the decay)."""
        if self.continuum is not None:  # the rail on the static seat stiffness, smeared
            seat = 1.0 / (1.0 / self.track.pad.per_seat_of(self.spacing).stiffness
                          + abs(self._continuum_static[0]))  # fmt: skip
            beta = (seat / self.spacing / (4.0 * self.track.rail.bending_stiffness)) ** 0.25
            n = int(np.ceil(STATIC_DECAY_LENGTHS / (beta * self.spacing))) + 2
            return min(n, STATIC_MAX_SEATS)
        from solver.track.continuous import ContinuousTrack

        kern = ContinuousTrack(self.track).kernel(np.zeros(1))
        length = 1.0 / np.min(kern.decay.real)
        n = int(np.ceil(STATIC_DECAY_LENGTHS * length / self.spacing)) + 2
        return min(n, STATIC_MAX_SEATS)

    def static_receptance(self, zeta: float, x: np.ndarray) -> np.ndarray:
        """Static rail deflection [m/N] at ``x`` [m] for a unit load at ``zeta`` in [0, L).

        Seats ``n = -N..N`` (:meth:`static_seats`); unknowns the reactions and a
        rigid-body motion ``a + b x`` of the free rail, closed by ``sum R = 1`` and
        ``sum R x_n = zeta`` (equilibrium of forces and moments). The solution is kept
        per load position.
        """
        xs, reac, a, b = self._static_solution(float(zeta))
        rail = self.track.rail
        x = np.asarray(x, dtype=float)
        d = np.abs(x[:, None] - xs[None, :])
        factor = modulus_factor(rail.loss_factor, 0.0, rail.damping_model)  # static: F(0)
        ei = rail.bending_stiffness * factor
        out = static_free_rail(rail, x - zeta) + a + b * x - (d**3 @ reac) / (12.0 * ei)
        if rail.theory == "timoshenko":
            kga = rail.shear_stiffness * factor
            out = out + (d @ reac) / (2.0 * kga)
        return out

    def _static_solution(self, zeta: float):
        if zeta not in self._static:
            if len(self._static) > 256:
                self._static.clear()
            xs, lu = self._static_system
            ns = xs.size
            rhs = np.zeros(ns + 2, complex)
            rhs[:ns] = static_free_rail(self.track.rail, xs - zeta)
            rhs[ns], rhs[ns + 1] = 1.0, zeta
            from scipy.linalg import get_lapack_funcs

            # scipy.linalg.lu_solve's own LAPACK call, without its per-call wrapper
            # (~0.4 ms each, hundreds of load positions for the seat forces)
            (getrs,) = get_lapack_funcs(("getrs",), (lu[0], rhs))
            sol, info = getrs(lu[0], lu[1], rhs)
            if info != 0:
                raise ValueError(f"static lattice: LAPACK getrs info {info}")
            self._static[zeta] = (xs, sol[:ns], sol[ns], sol[ns + 1])
        return self._static[zeta]

    @functools.cached_property
    def _continuum_static(self) -> np.ndarray:
        """Static seat kernel of the continuum layers, ``H(d)``, d = 0, 1, ... [m/N]."""
        return self.continuum.static_kernel()

    @functools.cached_property
    def _static_system(self):
        """Seat positions [m] and the LU factors of the static system (load-independent)."""
        rail = self.track.rail
        n = self.static_seats()
        xs = self.spacing * np.arange(-n, n + 1)
        ns = xs.size
        zero = np.zeros(1)
        if self.continuum is not None:
            k = self.layers.pad.complex_stiffness(zero)[0] + 0j
            below = np.zeros(ns, complex)
            h = self._continuum_static[:ns]
            below[: h.size] = h
        elif self.track.model == "slab_beam":
            k = self.layers.pad.complex_stiffness(zero)[0] + 0j
            slab = beam.slab_on_foundation(
                self.track.slab_beam, zero, self.layers.slab_support.complex_stiffness(zero)
            )
            below = slab(xs - xs[0])[0]
        else:
            k = two_layer_stiffness(self.layers, zero)[0]
            below = np.zeros(ns)
        d = np.abs(np.arange(ns)[:, None] - np.arange(ns)[None, :])
        flex = static_free_rail(rail, xs[:, None] - xs[None, :]) + below[d]
        mat = np.zeros((ns + 2, ns + 2), complex)
        mat[:ns, :ns] = flex + np.eye(ns) / k
        mat[:ns, ns] = -1.0
        mat[:ns, ns + 1] = -xs
        mat[ns, :ns] = 1.0
        mat[ns + 1, :ns] = xs
        from scipy.linalg import lu_factor

        return xs, lu_factor(mat)
