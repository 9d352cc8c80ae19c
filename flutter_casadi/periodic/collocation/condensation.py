"""LU of collocation matrices by condensation of the intervals (as AUTO-07p solves its systems).

A collocation matrix (the engine's bordered ``[G_u; row^T]``, the Jacobian of an LPC, PD or NS
defining system) has its unknowns in one or more node-major profiles on the mesh (the orbit, an
eigenfunction) and a few scalars (``T``, the free parameters, ``w_T``, ``theta``). Interval ``i``'s
``ni`` interior node values (all profiles) appear only in its own ``nl = ni + nb`` local rows (the
collocation rows of every profile there) and in the ``nd`` dense rows (phase, normalisations, the
bordering row), where ``nb`` is a mesh point's share (``n`` per profile). :class:`IntervalStructure`
reads this from the pattern itself: the local rows of interval ``i`` are those in its interior and its
two mesh points (and scalars) alone, the boundary rows those in the first and last mesh points alone
(``nb`` of them: periodicity, ``v(0) + v(1) = 0``, ...), the rest dense (as many as the scalars). A
matrix of another shape is not condensed (SuperLU on the whole).

Each interval's local rows are reduced on their own: Gaussian elimination with partial pivoting
(among them) of the interior columns leaves ``ni`` pivot rows, which give the interior values from
the rest, and ``nb`` condensed rows in the two mesh points and the scalars alone; the pivot rows also
eliminate the interior entries of the dense rows. What is left is the reduced system in the mesh
points and scalars: block bidiagonal, with the boundary and dense rows. :class:`BlockLU` factorises it
block by block as AUTO-07p does: the mesh points ``x_1 .. x_(N-1)`` eliminated in turn, each by
partial pivoting among the ``2 nb`` rows that hold it, the dense rows updated alongside, then the
``(2 nb + ns)``-square system left in ``x_0, x_N`` and the scalars: ``O(N nb^3)`` operations, where
SuperLU spends most of its time on the fill of the boundary rows' corner. At a zero pivot of the
block elimination SuperLU factorises the reduced matrix (an interval's singular interior block:
SuperLU on the whole). A solve reduces the right-hand side the same way, solves the reduced system
and recovers the interior values interval by interval.

``sign det`` (and ``log |det|``) is the product of the signs (the sum of the logs of the moduli) of
the pivots and row interchanges of the intervals and of the reduced factorisation, and of the fixed
row and column permutations that bring the matrix to the condensed order.

The work is C (compiled once per machine); without a compiler (or with ``FLUTTER_CASADI_CODEGEN=0``)
nothing is condensed and SuperLU factorises the whole matrix.
"""

from __future__ import annotations

import ctypes
from collections.abc import Sequence
from functools import cache

import numpy as np
import scipy.sparse as sp

from ...core import codegen
from ...core.sparse import lu_log_abs, lu_sign, permutation_parity, sparse_lu

SOURCE = r"""
/* Condensation of collocation matrices by intervals, and the block elimination of the reduced
 * system (see condensation.py). Matrices are dense and row-major. */
#include <math.h>
#include <string.h>

/* Gaussian elimination with partial pivoting of the first k columns of the rows x C matrix w (L and U
 * in place, pivot rows p); sign and log |.| of the pivots' product with the interchanges accumulated
 * in det. Returns 0, or 1 at a zero pivot. */
static int eliminate(double *w, int rows, int C, int k, int *p, double *det) {
  for (int j = 0; j < k; ++j) {
    int best = j;
    for (int r = j + 1; r < rows; ++r)
      if (fabs(w[(long)r * C + j]) > fabs(w[(long)best * C + j])) best = r;
    p[j] = best;
    if (w[(long)best * C + j] == 0.0) return 1;
    if (best != j) {
      det[0] = -det[0];
      for (int c = 0; c < C; ++c) {
        double t = w[(long)j * C + c];
        w[(long)j * C + c] = w[(long)best * C + c];
        w[(long)best * C + c] = t;
      }
    }
    double pivot = w[(long)j * C + j];
    if (pivot < 0) det[0] = -det[0];
    det[1] += log(fabs(pivot));
    for (int r = j + 1; r < rows; ++r) {
      double l = w[(long)r * C + j] / pivot;
      w[(long)r * C + j] = l;
      if (l != 0.0)
        for (int c = j + 1; c < C; ++c) w[(long)r * C + c] -= l * w[(long)j * C + c];
    }
  }
  return 0;
}

/* t <- L^-1 P t for the first k columns eliminated in w (rows x C) with pivots p. */
static void forward(const double *w, int rows, int C, int k, const int *p, double *t) {
  for (int j = 0; j < k; ++j)
    if (p[j] != j) {
      double v = t[j];
      t[j] = t[p[j]];
      t[p[j]] = v;
    }
  for (int j = 0; j < k; ++j)
    for (int r = j + 1; r < rows; ++r) t[r] -= w[(long)r * C + j] * t[j];
}

/* y U = row (U: the first k rows and columns of w, row-major with C columns). */
static void left_solve(const double *w, int C, int k, const double *row, double *y) {
  for (int j = 0; j < k; ++j) {
    double t = row[j];
    for (int i = 0; i < j; ++i) t -= y[i] * w[(long)i * C + j];
    y[j] = t / w[(long)j * C + j];
  }
}

/* The reduced unknown of column c (past the interior) of interval i: [left point | right point |
 * scalars] -> [points 0 .. N (nb each), scalars]. */
static long reduced_column(int i, int c, int nb, int N) {
  if (c < nb) return (long)i * nb + c;
  return c < 2 * nb ? (long)(i + 1) * nb + c - nb : (long)(N + 1) * nb + c - 2 * nb;
}

/* W (N x nl x K, K = ni + 2 nb + ns, columns [interior | left point | right point | scalars]): the
 * interior columns of each interval eliminated (pivots piv, N x ni), its nb rows left copied to red
 * (N x nb x (2 nb + ns)). dint (nd x N x ni): the dense rows' interior entries, eliminated with the
 * pivot rows (multipliers wd, nd x N x ni) from dred (nd x R, the reduced unknowns). Returns 0, or
 * 1 + i at a zero pivot of interval i. */
int condense(int N, int nl, int ni, int ns, int nd, double *W, int *piv, const double *dint, double *wd,
             double *red, double *dred, double *det) {
  int nb = nl - ni, K = ni + 2 * nb + ns, Kr = K - ni;
  long R = (long)(N + 1) * nb + ns;
  for (int i = 0; i < N; ++i) {
    double *w = W + (long)i * nl * K;
    if (eliminate(w, nl, K, ni, piv + (long)i * ni, det)) return 1 + i;
    for (int r = 0; r < nb; ++r)
      memcpy(red + ((long)i * nb + r) * Kr, w + (long)(ni + r) * K + ni, sizeof(double) * Kr);
    for (int d = 0; d < nd; ++d) {
      double *x = wd + ((long)d * N + i) * ni;
      left_solve(w, K, ni, dint + ((long)d * N + i) * ni, x);
      for (int c = 0; c < Kr; ++c) {
        double t = 0.0;
        for (int j = 0; j < ni; ++j) t += x[j] * w[(long)j * K + ni + c];
        dred[d * R + reduced_column(i, c, nb, N)] -= t;
      }
    }
  }
  return 0;
}

/* The local right-hand sides bl (N x nl) reduced: the pivot rows' values bp (N x ni), the condensed
 * rows' bred (N x nb); the dense rows' bd (nd) less the multipliers' share, in place. */
void condense_rhs(int N, int nl, int ni, int ns, int nd, const double *W, const int *piv, const double *wd,
                  double *bl, double *bd, double *bp, double *bred) {
  int nb = nl - ni, K = ni + 2 * nb + ns;
  for (int i = 0; i < N; ++i) {
    double *t = bl + (long)i * nl;
    forward(W + (long)i * nl * K, nl, K, ni, piv + (long)i * ni, t);
    memcpy(bp + (long)i * ni, t, sizeof(double) * ni);
    memcpy(bred + (long)i * nb, t + ni, sizeof(double) * nb);
  }
  for (int d = 0; d < nd; ++d)
    for (long q = 0; q < (long)N * ni; ++q) bd[d] -= wd[(long)d * N * ni + q] * bp[q];
}

/* The interior values x_int (N x ni) from the reduced solution x_red (R) by back substitution in each
 * interval's U. */
void condense_back(int N, int nl, int ni, int ns, const double *W, const double *bp, const double *x_red,
                   double *x_int) {
  int nb = nl - ni, K = ni + 2 * nb + ns, Kr = K - ni;
  for (int i = 0; i < N; ++i) {
    const double *w = W + (long)i * nl * K;
    double *x = x_int + (long)i * ni;
    for (int k = ni - 1; k >= 0; --k) {
      double t = bp[(long)i * ni + k];
      for (int c = 0; c < Kr; ++c) t -= w[(long)k * K + ni + c] * x_red[reduced_column(i, c, nb, N)];
      for (int j = k + 1; j < ni; ++j) t -= w[(long)k * K + j] * x[j];
      x[k] = t / w[(long)k * K + k];
    }
  }
}

/* The reduced system, block by block: block row i (red, nb rows) is A_i x_i + B_i x_{i+1} + C_i s
 * (s: the ns scalars); the boundary rows B (nb x (2 nb + ns)) in [x_0 | x_N | s]; nd = ns dense rows
 * dred (nd x R). Step k = 1 .. N-1 stacks the nb rows carried from step k - 1 (in x_0, x_k, s) on
 * block row k and eliminates x_k among those 2 nb rows: its window E_k (2 nb x (3 nb + ns), columns
 * [x_k | x_0 | x_{k+1} | s]) keeps L and U (pivots piv, (N-1) x nb), its lower rows the rows carried
 * on; the dense rows' x_k entries are eliminated with the pivot rows (multipliers y, nd x (N-1) x nb).
 * What is left is the (2 nb + ns)-square F in [x_0 | x_N | s] (rows: carried, boundary, dense),
 * factorised with partial pivoting (fp). work: nb (2 nb + ns) + nd (2 nb + ns) doubles. Returns 0, or
 * 1 + k at a zero pivot of step k (N for F). */
int reduce(int N, int nb, int ns, int nd, const double *red, const double *B, const double *dred,
           double *E, int *piv, double *y, double *F, int *fp, double *det, double *work) {
  int C = 3 * nb + ns, nr = 2 * nb + ns, q = 2 * nb + ns;
  long R = (long)(N + 1) * nb + ns;
  double *cur = work, *drow = work + (long)nb * nr; /* drow: the dense rows in [x_0 | x_k | s] */
  memcpy(cur, red, sizeof(double) * nb * nr);
  for (int d = 0; d < nd; ++d) {
    memcpy(drow + (long)d * nr, dred + d * R, sizeof(double) * 2 * nb);
    memcpy(drow + (long)d * nr + 2 * nb, dred + d * R + (N + 1) * nb, sizeof(double) * ns);
  }
  for (int k = 1; k < N; ++k) {
    double *w = E + (long)(k - 1) * 2 * nb * C;
    const double *blk = red + (long)k * nb * nr;
    for (int r = 0; r < nb; ++r) {
      double *top = w + (long)r * C, *bot = w + (long)(nb + r) * C;
      memcpy(top, cur + r * nr + nb, sizeof(double) * nb);
      memcpy(top + nb, cur + r * nr, sizeof(double) * nb);
      memset(top + 2 * nb, 0, sizeof(double) * nb);
      memcpy(top + 3 * nb, cur + r * nr + 2 * nb, sizeof(double) * ns);
      memcpy(bot, blk + r * nr, sizeof(double) * nb);
      memset(bot + nb, 0, sizeof(double) * nb);
      memcpy(bot + 2 * nb, blk + r * nr + nb, sizeof(double) * nb);
      memcpy(bot + 3 * nb, blk + r * nr + 2 * nb, sizeof(double) * ns);
    }
    if (eliminate(w, 2 * nb, C, nb, piv + (long)(k - 1) * nb, det)) return 1 + k;
    for (int r = 0; r < nb; ++r) memcpy(cur + r * nr, w + (long)(nb + r) * C + nb, sizeof(double) * nr);
    for (int d = 0; d < nd; ++d) {
      double *yd = y + ((long)d * (N - 1) + (k - 1)) * nb, *f = drow + (long)d * nr;
      left_solve(w, C, nb, f + nb, yd);
      memcpy(f + nb, dred + d * R + (long)(k + 1) * nb, sizeof(double) * nb); /* its x_{k+1} entries */
      for (int c = 0; c < nr; ++c) {
        double t = 0.0;
        for (int i = 0; i < nb; ++i) t += yd[i] * w[(long)i * C + nb + c];
        f[c] -= t;
      }
    }
  }
  for (int r = 0; r < nb; ++r) {
    memcpy(F + (long)r * q, cur + r * nr, sizeof(double) * nr);
    memcpy(F + (long)(nb + r) * q, B + (long)r * nr, sizeof(double) * nr);
  }
  for (int d = 0; d < nd; ++d) memcpy(F + (long)(2 * nb + d) * q, drow + (long)d * nr, sizeof(double) * nr);
  if (eliminate(F, q, q, q, fp, det)) return 1 + N;
  return 0;
}

/* x (R: [x_0 .. x_N, s]) solving the reduced system factorised by reduce; b its right-hand side (R:
 * block rows, boundary rows, dense rows); work: (N - 1) nb + 3 nb + 2 (2 nb + ns) doubles. */
void reduce_solve(int N, int nb, int ns, int nd, const double *E, const int *piv, const double *y,
                  const double *F, const int *fp, const double *b, double *x, double *work) {
  int C = 3 * nb + ns, q = 2 * nb + ns;
  long R = (long)(N + 1) * nb + ns;
  double *bp = work, *t = work + (long)(N - 1) * nb, *z = t + 2 * nb;
  double *cur = z + q;
  memcpy(cur, b, sizeof(double) * nb);
  for (int d = 0; d < nd; ++d) z[2 * nb + d] = b[(long)N * nb + nb + d];
  for (int k = 1; k < N; ++k) {
    const double *w = E + (long)(k - 1) * 2 * nb * C;
    memcpy(t, cur, sizeof(double) * nb);
    memcpy(t + nb, b + (long)k * nb, sizeof(double) * nb);
    forward(w, 2 * nb, C, nb, piv + (long)(k - 1) * nb, t);
    memcpy(bp + (long)(k - 1) * nb, t, sizeof(double) * nb);
    memcpy(cur, t + nb, sizeof(double) * nb);
    for (int d = 0; d < nd; ++d) {
      const double *yd = y + ((long)d * (N - 1) + (k - 1)) * nb;
      for (int j = 0; j < nb; ++j) z[2 * nb + d] -= yd[j] * t[j];
    }
  }
  memcpy(z, cur, sizeof(double) * nb);
  memcpy(z + nb, b + (long)N * nb, sizeof(double) * nb);
  forward(F, q, q, q, fp, z);
  for (int j = q - 1; j >= 0; --j) {
    double v = z[j];
    for (int c = j + 1; c < q; ++c) v -= F[(long)j * q + c] * z[c];
    z[j] = v / F[(long)j * q + j];
  }
  memcpy(x, z, sizeof(double) * nb);
  memcpy(x + (long)N * nb, z + nb, sizeof(double) * nb);
  memcpy(x + (N + 1) * nb, z + 2 * nb, sizeof(double) * ns);
  for (int k = N - 1; k >= 1; --k) { /* x_k from its pivot rows: U x_k = bp - [x_0 | x_{k+1} | s] */
    const double *w = E + (long)(k - 1) * 2 * nb * C;
    const double *next = x + (long)(k + 1) * nb, *s = x + (long)(N + 1) * nb;
    double *xk = x + (long)k * nb;
    for (int j = nb - 1; j >= 0; --j) {
      const double *row = w + (long)j * C;
      double v = bp[(long)(k - 1) * nb + j];
      for (int a = 0; a < nb; ++a) v -= row[nb + a] * x[a] + row[2 * nb + a] * next[a];
      for (int c = 0; c < ns; ++c) v -= row[3 * nb + c] * s[c];
      for (int c = j + 1; c < nb; ++c) v -= row[c] * xk[c];
      xk[j] = v / row[j];
    }
  }
}
"""


@cache
def library() -> ctypes.CDLL | None:
    """The compiled condensation, or ``None`` (no compiler, generated C disabled)."""
    i, doubles, ints = ctypes.c_int, codegen.C_DOUBLES, codegen.C_INTS
    signatures = {
        "condense": ([i, i, i, i, i, doubles, ints, doubles, doubles, doubles, doubles, doubles], i),
        "condense_rhs": ([i, i, i, i, i, doubles, ints, doubles, doubles, doubles, doubles, doubles], None),
        "condense_back": ([i, i, i, i, doubles, doubles, doubles, doubles], None),
        "reduce": ([i, i, i, i, doubles, doubles, doubles, doubles, ints, doubles, doubles, ints, doubles,
                    doubles], i),
        "reduce_solve": ([i, i, i, i, doubles, ints, doubles, doubles, ints, doubles, doubles, doubles],
                         None),
    }  # fmt: skip
    return codegen.loaded_library(SOURCE, "collocation_condensation", signatures)


class IntervalStructure:
    """Where a square collocation matrix's unknowns and equations sit, interval by interval, and the
    gathers that put its values in the condensed order (see the module docstring).

    ``profiles`` are the first columns of its node-major profiles (``n (N m + 1)`` columns each, ``n``
    states, ``m`` = NCOL, ``N`` = NTST); every other column is a scalar. :meth:`of` returns None for a
    matrix of another shape (or without the compiled library), which is then not condensed.
    """

    def __init__(self, cols: tuple, rows: tuple, nb: int, ns: int, parity: float):
        self.cols = cols  # (interior (N, ni), reduced (R,))
        self.rows = rows  # (local (N, nl), boundary, dense)
        self.N, self.ni = cols[0].shape
        self.nb, self.ns, self.nd = nb, ns, ns
        self.nl = self.ni + nb
        self.size = self.N * self.ni + cols[1].size
        self.parity = parity

    @classmethod
    def of(
        cls, A: sp.csc_matrix, profiles: Sequence[int], n: int, m: int, N: int
    ) -> IntervalStructure | None:
        """The structure of ``A``'s pattern, or None where it is not one (or nothing is compiled)."""
        S = A.shape[0]
        if m < 2 or A.shape[1] != S or library() is None:
            return None
        nodes = np.arange(N * m + 1)
        interval = np.minimum(nodes // m, N - 1)
        inner = nodes - interval * m > 0  # interior nodes (the last node is mesh point N)
        inner[-1] = False
        # every profile's columns by (profile, node, state)
        column = np.asarray(profiles)[:, None, None] + nodes[None, :, None] * n + np.arange(n)
        kind = np.full(S, 2)  # 0 interior, 1 mesh point, 2 scalar
        group = np.full(S, -1)  # the interval of an interior column, the mesh point of a point column
        kind[column[:, inner]], group[column[:, inner]] = 0, interval[inner][None, :, None]
        kind[column[:, ~inner]], group[column[:, ~inner]] = 1, (nodes[~inner] // m)[None, :, None]
        ends = np.arange(N + 1) * m
        interior = column[:, (ends[:-1, None] + np.arange(1, m))].transpose(1, 0, 2, 3).reshape(N, -1)
        points = column[:, ends].transpose(1, 0, 2).reshape(-1)
        scalars = np.flatnonzero(kind == 2)
        ni, nb, ns = len(profiles) * n * (m - 1), len(profiles) * n, scalars.size
        by_rows = A.tocsr()
        starts = by_rows.indptr[:-1]
        if np.any(np.diff(by_rows.indptr) == 0):
            return None  # an empty row: singular
        k_of, g_of = kind[by_rows.indices], group[by_rows.indices]
        big = N + 2  # each row's lowest and highest interval (interior) and mesh point it holds
        lo_int = np.minimum.reduceat(np.where(k_of == 0, g_of, big), starts)
        hi_int = np.maximum.reduceat(np.where(k_of == 0, g_of, -1), starts)
        lo_pt = np.minimum.reduceat(np.where(k_of == 1, g_of, big), starts)
        hi_pt = np.maximum.reduceat(np.where(k_of == 1, g_of, -1), starts)
        has_int, has_pt = hi_int >= 0, hi_pt >= 0
        local = has_int & (lo_int == hi_int) & (~has_pt | ((lo_pt >= lo_int) & (hi_pt <= lo_int + 1)))
        boundary = ~has_int & has_pt & np.isin(lo_pt, [0, N]) & np.isin(hi_pt, [0, N])
        dense = ~local & ~boundary
        local_rows = np.flatnonzero(local)
        local_rows = local_rows[np.argsort(lo_int[local_rows], kind="stable")]  # by interval, in order
        counts = np.bincount(lo_int[local_rows], minlength=N)
        if np.any(counts != ni + nb) or boundary.sum() != nb or dense.sum() != ns:
            return None
        cols = (interior, np.concatenate([points, scalars]))
        rows = (local_rows.reshape(N, ni + nb), np.flatnonzero(boundary), np.flatnonzero(dense))
        row_perm = np.concatenate([rows[0][:, :ni].ravel(), rows[0][:, ni:].ravel(), rows[1], rows[2]])
        col_perm = np.concatenate([cols[0].ravel(), cols[1]])
        parity = permutation_parity(row_perm) * permutation_parity(col_perm)
        structure = cls(cols, rows, nb, ns, parity)
        structure._gathers(A)
        return structure

    def _gathers(self, A: sp.csc_matrix) -> None:
        """Each entry of ``A``'s pattern: where it goes in W (local rows), in the boundary block or in the
        dense rows (interior and reduced parts)."""
        N, ni, nb, nl = self.N, self.ni, self.nb, self.nl
        S, K, R = A.shape[0], ni + 2 * nb + self.ns, self.cols[1].size
        row_of, col_of = A.indices, np.repeat(np.arange(S), np.diff(A.indptr))
        where_row = np.full((S, 2), -1)  # (interval or -1 boundary or -2 dense, position)
        local, boundary, dense = self.rows
        where_row[local.ravel()] = np.column_stack([np.repeat(np.arange(N), nl), np.tile(np.arange(nl), N)])
        where_row[boundary] = np.column_stack([np.full(nb, -1), np.arange(nb)])
        where_row[dense] = np.column_stack([np.full(self.nd, -2), np.arange(self.nd)])
        interior_pos = np.full(S, -1)
        interior_pos[self.cols[0].ravel()] = np.tile(np.arange(ni), N)
        reduced_pos = np.full(S, -1)
        reduced_pos[self.cols[1]] = np.arange(R)
        i, r = where_row[row_of, 0], where_row[row_of, 1]
        entries = np.arange(A.nnz)
        # local entries: interior columns first, then left point, right point, scalars
        is_local = i >= 0
        red = reduced_pos[col_of]
        column = np.where(
            interior_pos[col_of] >= 0,
            interior_pos[col_of],
            np.where(red < (N + 1) * nb, ni + red - i * nb, ni + 2 * nb + red - (N + 1) * nb),
        )
        on_boundary, on_dense = i == -1, i == -2
        bcol = np.where(red < nb, red, red - (N - 1) * nb)  # [x_0 | x_N | scalars]
        dense_interior = on_dense & (interior_pos[col_of] >= 0)
        dense_reduced = on_dense & (red >= 0)
        interval_of = np.full(S, 0)
        interval_of[self.cols[0].ravel()] = np.repeat(np.arange(N), ni)
        # one gather fills W, the boundary block and the dense rows' two parts, back to back: the
        # entry each slot takes, or the zero appended to the values (nnz)
        sizes = [N * nl * K, nb * (2 * nb + self.ns), self.nd * N * ni, self.nd * R]
        self._splits = np.cumsum(sizes)[:-1]
        offsets = np.concatenate([[0], self._splits])
        targets = [
            (is_local, i * nl * K + r * K + column),
            (on_boundary, r * (2 * nb + self.ns) + bcol),
            (dense_interior, r * N * ni + interval_of[col_of] * ni + interior_pos[col_of]),
            (dense_reduced, r * R + red),
        ]
        self._gather = np.full(sum(sizes), A.nnz)
        for offset, (mask, target) in zip(offsets, targets, strict=True):
            self._gather[offset + target[mask]] = entries[mask]

    def factorize(self, data: np.ndarray, lu_options) -> CondensedLU | None:
        """The condensed LU of the matrix with entries ``data`` (on the pattern given to :meth:`of`), or
        None where an interval's interior block is singular."""
        N, ni, nb, nl, ns, nd = self.N, self.ni, self.nb, self.nl, self.ns, self.nd
        W, boundary, dint, dred = np.split(np.append(data, 0.0)[self._gather], self._splits)
        piv, wd = np.empty(N * ni, dtype=np.intc), np.empty(nd * N * ni)
        red, det = np.empty(N * nb * (2 * nb + ns)), np.array([1.0, 0.0])
        if library().condense(N, nl, ni, ns, nd, W, piv, dint, wd, red, dred, det) != 0:
            return None
        reduced = BlockLU.factorize(N, nb, ns, red, boundary, dred) or _superlu(
            N, nb, ns, red, boundary, dred, lu_options
        )
        return CondensedLU(self, (W, piv, wd), reduced, self.parity * det[0], det[1])


class CondensedLU:
    """A factorised collocation matrix: ``solve(b)``, and ``sign()`` and ``log_abs()`` of its determinant
    (``det = sign e^log_abs``)."""

    def __init__(self, structure: IntervalStructure, arrays: tuple, reduced, sign: float, log_abs: float):
        self.structure, self.arrays, self.reduced = structure, arrays, reduced
        self._sign, self._log_abs = sign, log_abs
        self.shape = (structure.size, structure.size)

    def solve(self, b: np.ndarray) -> np.ndarray:
        b = np.asarray(b, dtype=float)
        if b.ndim == 2:
            return np.column_stack([self.solve(column) for column in b.T])
        s = self.structure
        local, boundary, dense = s.rows
        bl, bd = b[local], b[dense]  # copies, reduced in place
        bp, bred = np.empty((s.N, s.ni)), np.empty((s.N, s.nb))
        W, piv, wd = self.arrays
        library().condense_rhs(s.N, s.nl, s.ni, s.ns, s.nd, W, piv, wd, bl, bd, bp, bred)
        x_red = np.ascontiguousarray(self.reduced.solve(np.concatenate([bred.ravel(), b[boundary], bd])))
        x_int = np.empty((s.N, s.ni))
        library().condense_back(s.N, s.nl, s.ni, s.ns, W, bp, x_red, x_int)
        x = np.empty(s.size)
        x[s.cols[0]] = x_int
        x[s.cols[1]] = x_red
        return x

    def sign(self) -> float:
        return float(self._sign * lu_sign(self.reduced))

    def log_abs(self) -> float:
        """``log |det|``: the intervals' pivots' and the reduced factorisation's."""
        return float(self._log_abs + lu_log_abs(self.reduced))


class BlockLU:
    """The reduced system ``[x_0 .. x_N, s]`` (``nb`` unknowns a mesh point, ``ns`` scalars) factorised
    block by block (C ``reduce``): ``O(N nb^3)`` operations and ``O(N nb^2)`` storage."""

    def __init__(self, N: int, nb: int, ns: int, arrays: tuple, det: np.ndarray):
        self.N, self.nb, self.ns, self.arrays = N, nb, ns, arrays
        self.shape = ((N + 1) * nb + ns,) * 2
        # the elimination order moves x_0's nb columns past the nb (N - 1) of x_1 .. x_(N-1)
        parity = -1.0 if (nb * nb * (N - 1)) % 2 else 1.0
        self._sign, self._log_abs = parity * float(det[0]), float(det[1])

    @classmethod
    def factorize(
        cls, N: int, nb: int, ns: int, red: np.ndarray, boundary: np.ndarray, dense: np.ndarray
    ) -> BlockLU | None:
        """``red`` the block rows ``(N, nb, 2 nb + ns)``, ``boundary`` ``(nb, 2 nb + ns)`` in ``[x_0, x_N,
        s]``, ``dense`` the ``ns`` dense rows ``(ns, R)``; None at a zero pivot."""
        q, steps = 2 * nb + ns, max(N - 1, 1)
        E, piv = np.empty(steps * 2 * nb * (3 * nb + ns)), np.empty(steps * nb, dtype=np.intc)
        y, F, fp = np.empty(ns * steps * nb), np.empty(q * q), np.empty(q, dtype=np.intc)
        det, work = np.array([1.0, 0.0]), np.empty((nb + ns) * q)
        red, boundary, dense = (np.ascontiguousarray(a, dtype=float).ravel() for a in (red, boundary, dense))
        status = library().reduce(N, nb, ns, ns, red, boundary, dense, E, piv, y, F, fp, det, work)
        return None if status != 0 else cls(N, nb, ns, (E, piv, y, F, fp), det)

    def solve(self, b: np.ndarray) -> np.ndarray:
        N, nb, ns = self.N, self.nb, self.ns
        x, work = np.empty(self.shape[0]), np.empty(max(N - 1, 1) * nb + 3 * nb + 2 * (2 * nb + ns))
        library().reduce_solve(N, nb, ns, ns, *self.arrays, np.ascontiguousarray(b, dtype=float), x, work)
        return x

    def sign(self) -> float:
        return self._sign

    def log_abs(self) -> float:
        return self._log_abs


def reduced_matrix(N: int, nb: int, ns: int, red, boundary, dense) -> sp.csc_matrix:
    """The reduced system as a sparse matrix: block rows ``A_i x_i + B_i x_(i+1) + C_i s``, the boundary
    rows in ``[x_0, x_N, s]``, the dense rows."""
    R = (N + 1) * nb + ns
    red = np.asarray(red, dtype=float).reshape(N, nb, 2 * nb + ns)
    i, r, c = np.meshgrid(np.arange(N), np.arange(nb), np.arange(2 * nb + ns), indexing="ij")
    rows = [(i * nb + r).ravel()]
    cols = [np.where(c < 2 * nb, i * nb + c, (N + 1) * nb + c - 2 * nb).ravel()]
    values = [red.ravel()]
    r, c = np.meshgrid(np.arange(nb), np.arange(2 * nb + ns), indexing="ij")
    rows.append((N * nb + r).ravel())
    cols.append(
        np.where(c < nb, c, np.where(c < 2 * nb, (N - 1) * nb + c, (N + 1) * nb + c - 2 * nb)).ravel()
    )
    values.append(np.asarray(boundary, dtype=float).ravel())
    rows.append(np.repeat(N * nb + nb + np.arange(ns), R))
    cols.append(np.tile(np.arange(R), ns))
    values.append(np.asarray(dense, dtype=float).ravel())
    return sp.csc_matrix((np.concatenate(values), (np.concatenate(rows), np.concatenate(cols))), shape=(R, R))


def _superlu(N: int, nb: int, ns: int, red, boundary, dense, lu_options):
    """SuperLU on the reduced matrix (where the block elimination met a zero pivot)."""
    return sparse_lu(reduced_matrix(N, nb, ns, red, boundary, dense), **lu_options)
