"""Vector fitting's pole relocation (issues 11 and 15): a faster QR (R22 from one QR of
each weight's left block, ``Q^T`` applied to each response's right block by dormqr, then
the QR of the rows left: :func:`fast_relocation`) against the solver's own
``vector_fit.relocate_poles`` (each response's whole column-normalised matrix factored by
dgeqrf), the reference; and how far rounding moves either. The faster one is not in the
solver: on the 60-100-pole fits its different rounding gives other poles (the
relocation from the starting poles is ill-conditioned, cond 1e12-1e15), and the errors of
the fits the time domain then reports move either way (up to +16 % in the tests).

Run: ``.venv/bin/python benchmarks/bench_vector_fit.py [SCENARIO]`` (default
``ballasted_two_layer_continuous``, its 12-60-pole fits; ~1 min).

The scenario is run in-process (``railvib run``) with every ``vector_fit_poles`` call of
``causal_fit.fit_track`` captured; each is then run with both (CPU, one BLAS thread,
least of three). Printed per call: poles, responses, CPU of both, the weighted
relative rms error ``|w (H - H_fit)| / |w H|`` of the residue fit with each result's
poles and its last relative change (relocation 9 to 10), and how far rounding moves
each: the largest relative move of a pole (matched) when the response is perturbed by
1e-15 (relative, random), one relocation from the returned poles, the first from the
starting poles, and the whole fit (then also its error). Report ``uptime`` beside the
figures.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(HERE))

from app.blas_threads import default_to_one  # noqa: E402

default_to_one()  # before numpy loads OpenBLAS: one thread, as railvib run has

import numpy as np  # noqa: E402

import solver.time_domain.causal_fit as causal_fit  # noqa: E402
import solver.time_domain.vector_fit as vf  # noqa: E402
from app.cli import main as railvib  # noqa: E402

SCENARIOS = HERE.parent / "shared" / "scenarios"


def fast_relocation(frequency, response, weight, poles, constant):
    """:func:`vector_fit.relocate_poles` with R22 from the left block's QR, once per
    weight column: ``Q^T`` of each response's right block (dormqr), then the QR of its
    rows below the left block (dgeqrf); the same sigma solve (:func:`sigma_zeros`)."""
    from scipy.linalg import lapack

    s = 2j * np.pi * np.asarray(frequency, dtype=float)
    real, cplx = vf._split(poles)
    phi = vf._basis(s, real, cplx)
    nf, n = phi.shape
    offs = n + 1 if constant else n
    rows, scale, w_left = [], 0.0, None
    left, right = np.empty((2 * nf, offs)), np.empty((2 * nf, n + 1))
    for m in range(response.shape[1]):
        w, h = weight[:, m][:, None], response[:, m][:, None]
        if w_left is None or not np.array_equal(w, w_left):
            w_left = w
            vf._put(left, 0, w * phi)
            if constant:
                left[:nf, n], left[nf:, n] = w[:, 0], 0.0
            norms = np.linalg.norm(left, axis=0)
            norms[norms == 0.0] = 1.0
            reflectors, tau = lapack.dgeqrf(np.asfortranarray(left / norms))[:2]
        vf._put(right, 0, -w * h * phi)
        vf._put(right, n, -w * h)
        norms = np.linalg.norm(right, axis=0)
        norms[norms == 0.0] = 1.0
        rn = np.asfortranarray(right / norms)
        qtb = lapack.dormqr("L", "T", reflectors, tau, rn, 128 * (n + 1), overwrite_c=1)[0]
        rows.append(np.triu(lapack.dgeqrf(qtb[offs:])[0][: n + 1]) * norms)
        scale += float(np.sum((w[:, 0] * np.abs(h[:, 0])) ** 2))
    return sigma_zeros(phi, real, cplx, rows, np.sqrt(scale) / nf)


def sigma_zeros(
    phi: np.ndarray, real: np.ndarray, cplx: np.ndarray, rows: list[np.ndarray], scale: float
) -> np.ndarray:
    """The zeros of ``sigma(s) = d + sum_k c_k phi_k(s)``, stable (flipped): ``c``, ``d``
    minimise ``|R22_m [c; d]|`` over the responses ``m`` (``rows``, each (n + 1, n + 1))
    with the relaxed non-triviality row ``scale Re sum_s sigma(s) = scale nf``
    (Gustavsen 2006; ``scale`` the weighted response's rms [m/N]), columns
    normalised; the zeros the eigenvalues of ``A - b c^T / d`` (Gustavsen & Semlyen
    1999)."""
    nf, n = phi.shape
    constraint = scale * np.concatenate([np.sum(phi.real, axis=0), [float(nf)]])
    big = np.concatenate(rows + [constraint[None, :]], axis=0)
    rhs = np.zeros(big.shape[0])
    rhs[-1] = scale * nf
    col = np.linalg.norm(big, axis=0)
    col[col == 0.0] = 1.0
    x = np.linalg.lstsq(big / col, rhs, rcond=None)[0] / col
    c_sigma, d_sigma = x[:n], x[n]
    if abs(d_sigma) < 1e-8:
        d_sigma = 1e-8 if d_sigma >= 0 else -1e-8
    # state space of sigma: real poles diag, pairs [[re, im], [-im, re]], b = 1 / (2, 0)
    a_mat = np.zeros((n, n))
    b_vec = np.zeros(n)
    nr = real.size
    a_mat[np.arange(nr), np.arange(nr)] = real
    b_vec[:nr] = 1.0
    for i, p in enumerate(cplx):
        k = nr + 2 * i
        a_mat[k : k + 2, k : k + 2] = [[p.real, p.imag], [-p.imag, p.real]]
        b_vec[k] = 2.0
    zeros = np.linalg.eigvals(a_mat - np.outer(b_vec, c_sigma) / d_sigma)
    zeros = np.where(zeros.real > 0.0, -np.conj(zeros), zeros)  # flip unstable poles
    zeros = np.where(zeros.real == 0.0, zeros - 1e-6 * np.abs(zeros) - 1e-9, zeros)
    r2, c2 = vf._split(zeros)
    return vf._all_poles(np.sort(r2), c2[np.argsort(c2.imag)])


def fast_poles(frequency, response, n_poles, weight, iterations, f_start, constant,
               real_fraction):  # fmt: skip
    """``vector_fit.vector_fit_poles`` with :func:`fast_relocation`."""
    f_lo, f_hi = f_start
    n_real = int(round(real_fraction * n_poles))
    poles = vf.starting_poles(f_lo, f_hi, max(1, (n_poles - n_real) // 2), n_real=n_real)
    for _ in range(iterations):
        poles = fast_relocation(frequency, response, weight, poles, constant)
    return poles


def weighted_error(frequency, response, weight, poles, constant) -> float:
    """``|w (H - H_fit)| / |w H|`` over every response, residues fitted per response."""
    model = vf.fit_residues(frequency, response, poles, weight, constant)
    diff = weight * (model(frequency) - response)
    return float(np.linalg.norm(diff) / np.linalg.norm(weight * response))


def moved(p: np.ndarray, q: np.ndarray) -> float:
    """Largest ``|p_i - q_j| / |p_i|`` over the poles, matched one to one."""
    from scipy.optimize import linear_sum_assignment

    if p.size != q.size:
        return float("inf")
    cost = np.abs(p[:, None] - q[None, :]) / np.abs(p)[:, None]
    i, j = linear_sum_assignment(cost)
    return float(cost[i, j].max())


def cpu(fn, repeat=3):
    best, out = np.inf, None
    for _ in range(repeat):
        t = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t)
    return best, out


def capture(scenario: str) -> list[tuple]:
    calls = []
    real = causal_fit.vector_fit_poles

    def recording(frequency, response, n_poles, weight, iterations, f_start, constant=True,
                  real_fraction=0.0):  # fmt: skip
        calls.append((frequency, response, n_poles, np.array(weight), iterations, f_start,
                      constant, real_fraction))  # fmt: skip
        return real(frequency, response, n_poles, weight, iterations, f_start, constant,
                    real_fraction)  # fmt: skip

    causal_fit.vector_fit_poles = recording
    with tempfile.TemporaryDirectory() as tmp:
        railvib(["run", str(SCENARIOS / f"{scenario}.json"), "-o", f"{tmp}/out.json"])
    causal_fit.vector_fit_poles = real
    return calls


def main() -> None:
    scenario = sys.argv[1] if len(sys.argv) > 1 else "ballasted_two_layer_continuous"
    calls = capture(scenario)
    rng = np.random.default_rng(1)
    print(f"{scenario}: {len(calls)} vector fits")
    print("poles resp  cpu fast/ref [s]  rms error fast/ref  fast: last change  1-step move "
          "fast/ref  first-step move  whole fit: move, error (1e-15) fast/ref")  # fmt: skip
    totals = np.zeros(2)
    for f, h, n, w, it, f_start, const, rf in calls:
        args = (n, w, it, f_start, const, rf)
        t_ref, p_ref = cpu(lambda: vf.vector_fit_poles(f, h, *args))  # noqa: B023
        t_new, p_new = cpu(lambda: fast_poles(f, h, *args))  # noqa: B023
        totals += (t_new, t_ref)
        p_9 = fast_poles(f, h, n, w, it - 1, f_start, const, rf)
        e = [weighted_error(f, h, w, p, const) for p in (p_new, p_ref, p_9)]
        hp = h * (1 + 1e-15 * (rng.standard_normal(h.shape) + 1j * rng.standard_normal(h.shape)))
        pairs = ((fast_relocation, p_new), (vf.relocate_poles, p_ref))
        step = [moved(r(f, h, w, p, const), r(f, hp, w, p, const)) for r, p in pairs]
        p_0 = vf.starting_poles(*f_start, n // 2)
        first = moved(
            vf.relocate_poles(f, h, w, p_0, const), vf.relocate_poles(f, hp, w, p_0, const)
        )
        q_new, q_ref = fast_poles(f, hp, *args), vf.vector_fit_poles(f, hp, *args)
        ep = [weighted_error(f, h, w, q, const) for q in (q_new, q_ref)]
        print(f"{n:5d} {h.shape[1]:4d} {t_new:7.3f}/{t_ref:<7.3f} {e[0]:.4e}/{e[1]:.4e}  "
              f"{e[0] / e[2] - 1:+.1e}     {step[0]:.1e}/{step[1]:.1e}      {first:.1e}         "
              f"{moved(p_new, q_new):.1e}, {ep[0]:.4e} / "
              f"{moved(p_ref, q_ref):.1e}, {ep[1]:.4e}")  # fmt: skip
    print(f"total CPU fast {totals[0]:.3f} s, reference {totals[1]:.3f} s")


if __name__ == "__main__":
    main()
