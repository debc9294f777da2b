"""The compiled normalisation of vector fitting's least-squares blocks
(solver.time_domain.normalise.normalised_rows) against NumPy's own steps, bit for bit:
relocate_poles factors what it writes, and the 60-100-pole fits amplify a 1e-15 change
of that matrix to several per cent of their error (issue 15), so a tolerance would not
do."""

from __future__ import annotations

import numpy as np
import pytest

from solver.time_domain.normalise import normalised_rows


def _numpy_rows(block: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """What relocate_poles computed before: ``w B``'s real and imaginary parts stacked in
    a C-ordered buffer, its column norms (``np.linalg.norm`` over the rows, 0 -> 1) and
    the quotients written in Fortran order. The buffer has a column more: relocate_poles
    normalised whole blocks (12 columns or more), whose norms NumPy sums row by row; a
    lone column's (a contiguous run) it sums pairwise, which ``normalised_rows`` does not
    reproduce (relocate_poles' last column, ``-w h``, was always normalised within its
    block)."""
    nf, k = block.shape
    rows = np.zeros((2 * nf, k + 1))
    z = w[:, None] * block
    rows[:nf, :k], rows[nf:, :k] = z.real, z.imag
    norms = np.linalg.norm(rows, axis=0)[:k]
    norms[norms == 0.0] = 1.0
    out = np.empty((2 * nf, k), order="F")
    np.divide(rows[:, :k], norms, out=out)
    return out, norms


@pytest.mark.parametrize("nf", [7, 852, 1001])
@pytest.mark.parametrize("k", [1, 3, 4, 5, 41, 62])
def test_normalised_rows_are_numpys_bit_for_bit(nf, k):
    """Every column count modulo 4 (the kernel sums four columns' norms side by side),
    values over 18 decades, a zero column (norm 1), a Fortran-ordered block written into
    part of a larger Fortran-ordered matrix (relocate_poles' right block) and a C-ordered
    one."""
    rng = np.random.default_rng(nf * 100 + k)
    scale = 10.0 ** rng.uniform(-9, 9, (nf, k))
    block = (rng.standard_normal((nf, k)) + 1j * rng.standard_normal((nf, k))) * scale
    if k > 2:
        block[:, 2] = 0.0
    w = rng.uniform(0.01, 30.0, nf)
    want, want_norms = _numpy_rows(block, w)
    for layout in (np.asfortranarray(block), np.ascontiguousarray(block)):
        matrix = np.full((2 * nf, k + 3), np.nan, order="F")
        norms = np.empty(k)
        normalised_rows(layout, w, matrix[:, 3:], norms)
        assert np.array_equal(matrix[:, 3:], want)
        assert np.array_equal(norms, want_norms)
        assert np.all(np.isnan(matrix[:, :3]))  # nothing written outside its columns
