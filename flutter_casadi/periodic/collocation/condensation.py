"""LU of the bordered collocation Jacobian by condensation of the intervals (as AUTO-07p solves it).

The matrix ``[G_u; row^T]`` of the engine has, for interval ``i``, ``n m`` collocation rows in its
``n (m - 1)`` interior node values, its two mesh points, ``T`` and ``lambda``; then ``n`` periodicity
rows, the phase row and the bordering row (both dense). The interior values of an interval appear
nowhere else but in the two dense rows. So each interval's rows are reduced on their own: Gaussian
elimination with partial pivoting (among the interval's rows) of the interior columns leaves
``n (m - 1)`` pivot rows, which give the interior values from the rest, and ``n`` condensed rows in the
mesh points, ``T`` and ``lambda`` alone; the pivot rows also eliminate the interior entries of the
dense rows. What is left is the reduced system in the ``n (N + 1) + 2`` mesh-point values, ``T`` and
``lambda`` (block bidiagonal with the periodicity and the two dense rows), a quarter of the
unknowns. It is factorised block by block as AUTO-07p does (:class:`BlockLU`): the mesh points
``x_1 .. x_(N-1)`` eliminated in turn, each by partial pivoting among the ``2 n`` rows that hold it,
the dense rows updated alongside, then the ``(2 n + 2)``-square system left in ``x_0, x_N, T,
lambda``: ``O(N n^3)`` operations, where SuperLU spent most of its time on the fill the periodicity's
corner makes (tor at NTST 200: 0.6 ms a factorisation against 5.6 ms with SuperLU on the reduced
matrix and 10.5 ms on the whole; ``python -m benchmarks`` times the Newton step). At a zero pivot of the
block elimination the reduced matrix goes to SuperLU with the problem's options. A solve reduces the
right-hand side the same way, solves the reduced system and recovers the interior values interval by
interval.

``sign det`` (and ``log |det|``) is the product of the signs (the sum of the logs of the moduli) of
the intervals' pivots and row interchanges, of the reduced factorisation, and of the fixed row and
column permutations that bring the matrix to the block form (computed once per mesh size).

The interval work is C (compiled once per machine); without a compiler (or with
``FLUTTER_CASADI_CODEGEN=0``) :class:`Condensation` is not used and SuperLU factorises the whole
matrix, as it does should an interval's interior block be singular.
"""

from __future__ import annotations

import ctypes
from functools import cache

import numpy as np

from ...core import codegen
from ...core.sparse import csc_template, lu_log_abs, lu_sign, permutation_parity, sparse_lu, with_pattern

SOURCE = r"""
/* Condensation of the bordered collocation Jacobian by intervals (see condensation.py).
 * Interval i's working block W_i (nm rows x K columns, row-major) has its columns ordered
 * [interior (ni) | left mesh point (n) | right mesh point (n) | T | lambda], K = ni + 2 n + 2. */
#include <math.h>
#include <string.h>

/* blocks: the interval Jacobians side by side, column-major (nm x N n(m+1), as the mapped kernel
 * returns them), each with node-major columns: left mesh point, interior, right mesh point;
 * rT, rL: N x nm; dense: nd x S (the dense rows of the whole matrix); on return W (N x nm x K, L and
 * U of the interior columns in place, the other columns transformed), piv (N x ni), wd (nd x N x ni:
 * the multipliers that eliminated the dense rows' interior entries), red (N x n x (2 n + 2): the
 * condensed rows), red_dense (nd x R: the dense rows in the reduced unknowns), det: the sign of the
 * pivots' product and the log of its modulus.
 * Returns 0, or 1 + i when interval i's interior block is singular. */
int condense(int N, int n, int m, const double *blocks, const double *rT, const double *rL,
             int nd, const double *dense, double *W, int *piv, double *wd, double *red, double *red_dense,
             double *det) {
  int nm = n * m, ni = n * (m - 1), K = ni + 2 * n + 2, cols = n * (m + 1);
  long S = (long)n * (N * m + 1) + 2, R = (long)n * (N + 1) + 2, P = (long)n * (N * m + 1);
  double s = 1.0, log_abs = 0.0;
  for (int d = 0; d < nd; ++d) { /* the dense rows' entries in the reduced unknowns */
    for (int k = 0; k <= N; ++k)
      for (int a = 0; a < n; ++a) red_dense[d * R + (long)k * n + a] = dense[d * S + (long)k * m * n + a];
    red_dense[d * R + R - 2] = dense[d * S + P];
    red_dense[d * R + R - 1] = dense[d * S + P + 1];
  }
  for (int i = 0; i < N; ++i) {
    double *w = W + (long)i * nm * K;
    const double *b = blocks + (long)i * cols * nm; /* column c of interval i: b[c nm .. c nm + nm) */
    for (int r = 0; r < nm; ++r) {
      for (int c = 0; c < ni; ++c) w[r * K + c] = b[(n + c) * nm + r];
      for (int c = 0; c < n; ++c) {
        w[r * K + ni + c] = b[c * nm + r];
        w[r * K + ni + n + c] = b[(n + ni + c) * nm + r];
      }
      w[r * K + ni + 2 * n] = rT[(long)i * nm + r];
      w[r * K + ni + 2 * n + 1] = rL[(long)i * nm + r];
    }
    int *p = piv + (long)i * ni;
    for (int k = 0; k < ni; ++k) {
      int best = k;
      for (int r = k + 1; r < nm; ++r)
        if (fabs(w[r * K + k]) > fabs(w[best * K + k])) best = r;
      p[k] = best;
      if (w[best * K + k] == 0.0) return 1 + i;
      if (best != k) {
        s = -s;
        for (int c = 0; c < K; ++c) {
          double t = w[k * K + c];
          w[k * K + c] = w[best * K + c];
          w[best * K + c] = t;
        }
      }
      double pivot = w[k * K + k];
      if (pivot < 0) s = -s;
      log_abs += log(fabs(pivot));
      for (int r = k + 1; r < nm; ++r) {
        double l = w[r * K + k] / pivot;
        w[r * K + k] = l;
        if (l != 0.0)
          for (int c = k + 1; c < K; ++c) w[r * K + c] -= l * w[k * K + c];
      }
    }
    double *out = red + (long)i * n * (2 * n + 2);
    for (int r = 0; r < n; ++r)
      for (int c = 0; c < 2 * n + 2; ++c) out[r * (2 * n + 2) + c] = w[(ni + r) * K + ni + c];
    for (int d = 0; d < nd; ++d) { /* x U = interior entries; the dense row -= x (pivot rows) */
      double *x = wd + ((long)d * N + i) * ni, *rd = red_dense + d * R;
      const double *row = dense + d * S + (long)(i * m + 1) * n;
      for (int k = 0; k < ni; ++k) {
        double t = row[k];
        for (int j = 0; j < k; ++j) t -= x[j] * w[j * K + k];
        x[k] = t / w[k * K + k];
      }
      long left = (long)i * n, right = (long)(i + 1) * n;
      for (int c = 0; c < 2 * n + 2; ++c) {
        double t = 0.0;
        for (int j = 0; j < ni; ++j) t += x[j] * w[j * K + ni + c];
        long at = c < n ? left + c : c < 2 * n ? right + c - n : R - 2 + (c - 2 * n);
        rd[at] -= t;
      }
    }
  }
  det[0] = s;
  det[1] = log_abs;
  return 0;
}

/* The right-hand side b (S) reduced: b_red (R, the reduced system's rows: condensed, periodicity,
 * dense) and the pivot rows' values bp (N x ni). dense_rows: the indices of the nd dense rows in b. */
void condense_rhs(int N, int n, int m, const double *W, const int *piv, int nd, const double *wd,
                  const double *b, double *b_red, double *bp) {
  int nm = n * m, ni = n * (m - 1), K = ni + 2 * n + 2;
  double t[4096];
  for (int i = 0; i < N; ++i) {
    const double *w = W + (long)i * nm * K;
    const int *p = piv + (long)i * ni;
    memcpy(t, b + (long)i * nm, sizeof(double) * nm);
    for (int k = 0; k < ni; ++k) /* P b (the stored L is that of the rows in their final order) */
      if (p[k] != k) {
        double x = t[k];
        t[k] = t[p[k]];
        t[p[k]] = x;
      }
    for (int k = 0; k < ni; ++k) /* L^-1 P b */
      for (int r = k + 1; r < nm; ++r) t[r] -= w[r * K + k] * t[k];
    memcpy(bp + (long)i * ni, t, sizeof(double) * ni);
    memcpy(b_red + (long)i * n, t + ni, sizeof(double) * n);
  }
  long base = (long)N * nm;
  for (int a = 0; a < n; ++a) b_red[(long)N * n + a] = b[base + a];
  for (int d = 0; d < nd; ++d) {
    double s = b[base + n + d];
    for (int i = 0; i < N; ++i)
      for (int k = 0; k < ni; ++k) s -= wd[((long)d * N + i) * ni + k] * bp[(long)i * ni + k];
    b_red[(long)N * n + n + d] = s;
  }
}

/* x (S) from the reduced solution x_red (R) and the pivot rows' values bp: the interior values by
 * back substitution in each interval's U. */
void condense_back(int N, int n, int m, const double *W, const double *bp, const double *x_red, double *x) {
  int nm = n * m, ni = n * (m - 1), K = ni + 2 * n + 2;
  long R = (long)n * (N + 1) + 2, P = (long)n * (N * m + 1);
  for (int k = 0; k <= N; ++k)
    for (int a = 0; a < n; ++a) x[(long)k * m * n + a] = x_red[(long)k * n + a];
  x[P] = x_red[R - 2];
  x[P + 1] = x_red[R - 1];
  for (int i = 0; i < N; ++i) {
    const double *w = W + (long)i * nm * K;
    const double *left = x_red + (long)i * n, *right = x_red + (long)(i + 1) * n;
    double *xi = x + (long)(i * m + 1) * n;
    for (int k = ni - 1; k >= 0; --k) {
      double t = bp[(long)i * ni + k];
      for (int c = 0; c < n; ++c) t -= w[k * K + ni + c] * left[c] + w[k * K + ni + n + c] * right[c];
      t -= w[k * K + ni + 2 * n] * x_red[R - 2] + w[k * K + ni + 2 * n + 1] * x_red[R - 1];
      for (int j = k + 1; j < ni; ++j) t -= w[k * K + j] * xi[j];
      xi[k] = t / w[k * K + k];
    }
  }
}

/* The reduced system, block by block (as AUTO-07p's reduction does): block row i (red, n rows) is
 * A_i x_i + B_i x_{i+1} + c_i [T, lambda]; then the periodicity x_0 - x_N and nd dense rows (red_dense,
 * R columns). Step k = 1 .. N-1 stacks the n rows carried from step k - 1 (in x_0, x_k, [T, lambda])
 * on block row k and eliminates x_k by partial pivoting among those 2 n rows: its window E_k
 * (2 n x C, C = 3 n + 2, row-major, columns [x_k | x_0 | x_{k+1} | T, lambda]) keeps L and U, its
 * lower n rows the rows carried on. The dense rows' x_k entries are eliminated with the pivot rows
 * (their multipliers y, nd x (N-1) x n). What is left is the (2 n + 2)-square system F in [x_0, x_N,
 * T, lambda] (the carried rows, the periodicity, the dense rows), factorised with partial pivoting
 * (pivots fp). det: the sign of the pivots' product with the row interchanges, and log of its modulus.
 * Returns 0, or 1 + k at a zero pivot of step k (N for F). */
int reduce(int N, int n, int nd, const double *red, const double *red_dense, double *E, int *piv,
           double *y, double *F, int *fp, double *det) {
  int C = 3 * n + 2, q = 2 * n + 2, nr = 2 * n + 2;
  long R = (long)n * (N + 1) + 2;
  double s = 1.0, log_abs = 0.0;
  double cur[4096], dx0[64], dxk[64], dtl[2 * 64];
  if (n > 64 || nd > 2 || (long)n * C > 4096) return -1;
  for (int r = 0; r < n; ++r) /* the carried rows: block row 0, as [x_0 | x_1 | T, lambda] */
    for (int c = 0; c < nr; ++c) cur[r * nr + c] = red[(long)r * nr + c];
  for (int d = 0; d < nd; ++d) { /* the dense rows' running entries in x_0, x_k, [T, lambda] */
    for (int a = 0; a < n; ++a) {
      dx0[d * n + a] = red_dense[d * R + a];
      dxk[d * n + a] = red_dense[d * R + n + a];
    }
    dtl[d * 2] = red_dense[d * R + R - 2];
    dtl[d * 2 + 1] = red_dense[d * R + R - 1];
  }
  for (int k = 1; k < N; ++k) {
    double *w = E + (long)(k - 1) * 2 * n * C;
    int *p = piv + (long)(k - 1) * n;
    const double *blk = red + (long)k * n * nr;
    for (int r = 0; r < n; ++r) {
      double *top = w + (long)r * C, *bot = w + (long)(n + r) * C;
      for (int a = 0; a < n; ++a) {
        top[a] = cur[r * nr + n + a];          /* x_k */
        top[n + a] = cur[r * nr + a];          /* x_0 */
        top[2 * n + a] = 0.0;                  /* x_{k+1} */
        bot[a] = blk[r * nr + a];
        bot[n + a] = 0.0;
        bot[2 * n + a] = blk[r * nr + n + a];
      }
      top[3 * n] = cur[r * nr + 2 * n];
      top[3 * n + 1] = cur[r * nr + 2 * n + 1];
      bot[3 * n] = blk[r * nr + 2 * n];
      bot[3 * n + 1] = blk[r * nr + 2 * n + 1];
    }
    for (int j = 0; j < n; ++j) {
      int best = j;
      for (int r = j + 1; r < 2 * n; ++r)
        if (fabs(w[(long)r * C + j]) > fabs(w[(long)best * C + j])) best = r;
      p[j] = best;
      if (w[(long)best * C + j] == 0.0) return 1 + k;
      if (best != j) {
        s = -s;
        for (int c = 0; c < C; ++c) {
          double t = w[(long)j * C + c];
          w[(long)j * C + c] = w[(long)best * C + c];
          w[(long)best * C + c] = t;
        }
      }
      double pivot = w[(long)j * C + j];
      if (pivot < 0) s = -s;
      log_abs += log(fabs(pivot));
      for (int r = j + 1; r < 2 * n; ++r) {
        double l = w[(long)r * C + j] / pivot;
        w[(long)r * C + j] = l;
        if (l != 0.0)
          for (int c = j + 1; c < C; ++c) w[(long)r * C + c] -= l * w[(long)j * C + c];
      }
    }
    for (int r = 0; r < n; ++r) { /* carried on: the lower rows, as [x_0 | x_{k+1} | T, lambda] */
      const double *low = w + (long)(n + r) * C;
      for (int a = 0; a < n; ++a) {
        cur[r * nr + a] = low[n + a];
        cur[r * nr + n + a] = low[2 * n + a];
      }
      cur[r * nr + 2 * n] = low[3 * n];
      cur[r * nr + 2 * n + 1] = low[3 * n + 1];
    }
    for (int d = 0; d < nd; ++d) { /* yd U = the dense row's x_k entries; the row -= yd (pivot rows) */
      double *yd = y + ((long)d * (N - 1) + (k - 1)) * n;
      for (int j = 0; j < n; ++j) {
        double t = dxk[d * n + j];
        for (int i = 0; i < j; ++i) t -= yd[i] * w[(long)i * C + j];
        yd[j] = t / w[(long)j * C + j];
      }
      for (int a = 0; a < n; ++a) {
        double t0 = 0.0, t1 = 0.0;
        for (int i = 0; i < n; ++i) {
          t0 += yd[i] * w[(long)i * C + n + a];
          t1 += yd[i] * w[(long)i * C + 2 * n + a];
        }
        dx0[d * n + a] -= t0;
        dxk[d * n + a] = red_dense[d * R + (long)(k + 1) * n + a] - t1;
      }
      for (int c = 0; c < 2; ++c) {
        double t = 0.0;
        for (int i = 0; i < n; ++i) t += yd[i] * w[(long)i * C + 3 * n + c];
        dtl[d * 2 + c] -= t;
      }
    }
  }
  for (int c = 0; c < q * q; ++c) F[c] = 0.0; /* rows: carried, periodicity, dense; [x_0|x_N|T,lambda] */
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < nr; ++c) F[r * q + c] = cur[r * nr + c];
  for (int a = 0; a < n; ++a) {
    F[(n + a) * q + a] = 1.0;
    F[(n + a) * q + n + a] = -1.0;
  }
  for (int d = 0; d < nd; ++d) {
    double *f = F + (2 * n + d) * q;
    for (int a = 0; a < n; ++a) {
      f[a] = dx0[d * n + a];
      f[n + a] = dxk[d * n + a];
    }
    f[2 * n] = dtl[d * 2];
    f[2 * n + 1] = dtl[d * 2 + 1];
  }
  int m = 2 * n + nd;
  for (int j = 0; j < m; ++j) {
    int best = j;
    for (int r = j + 1; r < m; ++r)
      if (fabs(F[r * q + j]) > fabs(F[best * q + j])) best = r;
    fp[j] = best;
    if (F[best * q + j] == 0.0) return 1 + N;
    if (best != j) {
      s = -s;
      for (int c = 0; c < m; ++c) {
        double t = F[j * q + c];
        F[j * q + c] = F[best * q + c];
        F[best * q + c] = t;
      }
    }
    double pivot = F[j * q + j];
    if (pivot < 0) s = -s;
    log_abs += log(fabs(pivot));
    for (int r = j + 1; r < m; ++r) {
      double l = F[r * q + j] / pivot;
      F[r * q + j] = l;
      if (l != 0.0)
        for (int c = j + 1; c < m; ++c) F[r * q + c] -= l * F[j * q + c];
    }
  }
  det[0] = s;
  det[1] = log_abs;
  return 0;
}

/* x (R: [x_0 .. x_N, T, lambda]) solving the reduced system factorised by reduce, b its right-hand
 * side (R: block rows, periodicity, dense rows); bp (N-1 x n) work space. */
void reduce_solve(int N, int n, int nd, const double *E, const int *piv, const double *y, const double *F,
                  const int *fp, const double *b, double *bp, double *x) {
  int C = 3 * n + 2, q = 2 * n + 2, m = 2 * n + nd;
  long R = (long)n * (N + 1) + 2;
  double cur[64], t[128], z[130], bd[2];
  for (int a = 0; a < n; ++a) cur[a] = b[a];
  for (int d = 0; d < nd; ++d) bd[d] = b[(long)N * n + n + d];
  for (int k = 1; k < N; ++k) {
    const double *w = E + (long)(k - 1) * 2 * n * C;
    const int *p = piv + (long)(k - 1) * n;
    for (int a = 0; a < n; ++a) {
      t[a] = cur[a];
      t[n + a] = b[(long)k * n + a];
    }
    for (int j = 0; j < n; ++j) /* P t, then L^-1 (L is stored with the rows in their final order) */
      if (p[j] != j) {
        double v = t[j];
        t[j] = t[p[j]];
        t[p[j]] = v;
      }
    for (int j = 0; j < n; ++j)
      for (int r = j + 1; r < 2 * n; ++r) t[r] -= w[(long)r * C + j] * t[j];
    for (int a = 0; a < n; ++a) {
      bp[(long)(k - 1) * n + a] = t[a];
      cur[a] = t[n + a];
    }
    for (int d = 0; d < nd; ++d) {
      const double *yd = y + ((long)d * (N - 1) + (k - 1)) * n;
      for (int j = 0; j < n; ++j) bd[d] -= yd[j] * t[j];
    }
  }
  for (int a = 0; a < n; ++a) {
    z[a] = cur[a];
    z[n + a] = b[(long)N * n + a];
  }
  for (int d = 0; d < nd; ++d) z[2 * n + d] = bd[d];
  for (int j = 0; j < m; ++j)
    if (fp[j] != j) {
      double v = z[j];
      z[j] = z[fp[j]];
      z[fp[j]] = v;
    }
  for (int j = 0; j < m; ++j)
    for (int r = j + 1; r < m; ++r) z[r] -= F[r * q + j] * z[j];
  for (int j = m - 1; j >= 0; --j) {
    double v = z[j];
    for (int c = j + 1; c < m; ++c) v -= F[j * q + c] * z[c];
    z[j] = v / F[j * q + j];
  }
  for (int a = 0; a < n; ++a) {
    x[a] = z[a];
    x[(long)N * n + a] = z[n + a];
  }
  x[R - 2] = z[2 * n];
  x[R - 1] = z[2 * n + 1];
  for (int k = N - 1; k >= 1; --k) { /* x_k from its pivot rows: U x_k = bp - [x_0 | x_{k+1} | T, l] */
    const double *w = E + (long)(k - 1) * 2 * n * C;
    const double *next = x + (long)(k + 1) * n;
    double *xk = x + (long)k * n;
    for (int j = n - 1; j >= 0; --j) {
      const double *row = w + (long)j * C;
      double v = bp[(long)(k - 1) * n + j];
      for (int a = 0; a < n; ++a) v -= row[n + a] * x[a] + row[2 * n + a] * next[a];
      v -= row[3 * n] * x[R - 2] + row[3 * n + 1] * x[R - 1];
      for (int c = j + 1; c < n; ++c) v -= row[c] * xk[c];
      xk[j] = v / row[j];
    }
  }
}
"""

MAX_ROWS = 4096  # an interval's rows (n m), the bound of condense_rhs's work array


@cache
def library() -> ctypes.CDLL | None:
    """The compiled condensation, or ``None`` (no compiler, generated C disabled)."""
    i, doubles, ints = ctypes.c_int, codegen.C_DOUBLES, codegen.C_INTS
    signatures = {
        "condense": (
            [
                i,
                i,
                i,
                doubles,
                doubles,
                doubles,
                i,
                doubles,
                doubles,
                ints,
                doubles,
                doubles,
                doubles,
                doubles,
            ],
            i,
        ),  # fmt: skip
        "condense_rhs": ([i, i, i, doubles, ints, i, doubles, doubles, doubles, doubles], None),
        "condense_back": ([i, i, i, doubles, doubles, doubles, doubles], None),
        "reduce": ([i, i, i, doubles, doubles, doubles, ints, doubles, doubles, ints, doubles], i),
        "reduce_solve": ([i, i, i, doubles, ints, doubles, doubles, ints, doubles, doubles, doubles], None),
    }
    return codegen.loaded_library(SOURCE, "collocation_condensation", signatures)


class Condensation:
    """The fixed structure of the condensed LU of ``[G_u; row^T]`` for one layout (``N``, ``n``, ``m``).

    :meth:`factorize` takes the values the collocation assembly has (interval Jacobians, the ``T``
    and ``lambda`` columns, the two dense rows) and returns a :class:`CondensedLU`, or ``None`` when
    an interval's interior block is singular (SuperLU on the whole matrix then).
    """

    DENSE = 2  # the phase row and the bordering row

    def __init__(self, n: int, m: int, N: int):
        self.n, self.m, self.N = n, m, N
        self.ni, self.nm = n * (m - 1), n * m
        self.size = n * (N * m + 1) + 2
        self.reduced_size = n * (N + 1) + 2
        self._reduced_pattern()
        self.parity = self._static_parity()

    @staticmethod
    def available(n: int, m: int) -> bool:
        """Whether the compiled condensation is there and applies (interior nodes: ``m > 1``)."""
        return m > 1 and n * m <= MAX_ROWS and library() is not None

    def _reduced_pattern(self) -> None:
        """The reduced matrix's CSC template and the scatter of ``[condensed, periodicity, dense]``."""
        n, N, R = self.n, self.N, self.reduced_size
        i, r, c = np.meshgrid(np.arange(N), np.arange(n), np.arange(2 * n + 2), indexing="ij")
        columns = np.where(c < 2 * n, i * n + c, R - 2 + (c - 2 * n))
        rows = [(i * n + r).ravel(), N * n + np.arange(n), N * n + np.arange(n)]
        cols = [columns.ravel(), np.arange(n), N * n + np.arange(n)]
        for d in range(self.DENSE):
            rows.append(np.full(R, N * n + n + d))
            cols.append(np.arange(R))
        rows, cols = np.concatenate(rows), np.concatenate(cols)
        self._order = np.lexsort((rows, cols))
        indptr = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=R))])
        self._template = csc_template(rows[self._order], indptr, (R, R))
        self._periodicity = np.concatenate([np.ones(n), -np.ones(n)])

    def _static_parity(self) -> int:
        """``parity(columns) * parity(rows)``: the permutations to ``[[U, M], [0, reduced]]`` form."""
        n, m, N, ni, nm = self.n, self.m, self.N, self.ni, self.nm
        P = n * (N * m + 1)
        interior = [np.arange((i * m + 1) * n, (i * m + m) * n) for i in range(N)]
        mesh = [np.arange(k * m * n, k * m * n + n) for k in range(N + 1)]
        columns = np.concatenate([*interior, *mesh, [P, P + 1]])
        pivots = [np.arange(i * nm, i * nm + ni) for i in range(N)]
        condensed = [np.arange(i * nm + ni, (i + 1) * nm) for i in range(N)]
        rows = np.concatenate([*pivots, *condensed, np.arange(N * nm, self.size)])
        return permutation_parity(columns) * permutation_parity(rows)

    def factorize(self, blocks, r_T, r_lam, dense, lu_options) -> CondensedLU | None:
        """``blocks`` the interval Jacobians side by side ``(n m, N n (m + 1))`` in column-major order (as
        the mapped kernel returns them), ``r_T`` and ``r_lam`` ``(N n m,)`` interval by interval,
        ``dense`` ``(2, S)`` the phase and bordering rows."""
        n, m, N, ni, nm = self.n, self.m, self.N, self.ni, self.nm
        K = ni + 2 * n + 2
        W = np.empty((N, nm, K))
        piv = np.empty((N, ni), dtype=np.intc)
        wd = np.empty((self.DENSE, N, ni))
        red = np.empty((N, n, 2 * n + 2))
        red_dense = np.empty((self.DENSE, self.reduced_size))
        det = np.zeros(2)  # the sign and log |.| of the intervals' share of det
        status = library().condense(
            N, n, m, np.ravel(blocks, order="F"), np.ascontiguousarray(r_T, dtype=float),
            np.ascontiguousarray(r_lam, dtype=float), self.DENSE, np.ascontiguousarray(dense, dtype=float),
            W, piv, wd, red, red_dense, det,
        )  # fmt: skip
        if status != 0:
            return None
        reduced = BlockLU.factorize(N, n, self.DENSE, red, red_dense)
        if reduced is None:  # a zero pivot in the block elimination: SuperLU on the reduced matrix
            values = np.concatenate([red.ravel(), self._periodicity, red_dense.ravel()])
            reduced = sparse_lu(with_pattern(self._template, values[self._order]), **lu_options)
        return CondensedLU(self, W, piv, wd, reduced, float(det[0]), float(det[1]))


class BlockLU:
    """The reduced system ``[x_0 .. x_N, T, lambda]`` factorised block by block (C ``reduce``): the mesh
    points ``x_1 .. x_(N-1)`` eliminated in turn, each by partial pivoting among the ``2 n`` rows that
    hold it, then the ``(2 n + 2)``-square system left in ``x_0, x_N, T, lambda``. ``O(N n^3)``
    operations and ``O(N n^2)`` storage, against SuperLU's fill of the periodicity's corner."""

    def __init__(self, N: int, n: int, nd: int, arrays: tuple, det: np.ndarray):
        self.N, self.n, self.nd, self.arrays = N, n, nd, arrays
        self.shape = (n * (N + 1) + 2,) * 2
        # the elimination order moves x_0's n columns past the n (N - 1) of x_1 .. x_(N-1)
        parity = -1.0 if (n * n * (N - 1)) % 2 else 1.0
        self._sign, self._log_abs = parity * float(det[0]), float(det[1])

    @classmethod
    def factorize(cls, N: int, n: int, nd: int, red: np.ndarray, red_dense: np.ndarray) -> BlockLU | None:
        """``red`` ``(N, n, 2 n + 2)`` the block rows, ``red_dense`` ``(nd, R)`` the dense rows; None at a
        zero pivot (or past the C work arrays' sizes)."""
        q = 2 * n + 2
        E = np.empty((max(N - 1, 1), 2 * n, 3 * n + 2))
        piv = np.empty((max(N - 1, 1), n), dtype=np.intc)
        y = np.empty((nd, max(N - 1, 1), n))
        F, fp, det = np.empty((q, q)), np.empty(q, dtype=np.intc), np.zeros(2)
        status = library().reduce(N, n, nd, red, np.ascontiguousarray(red_dense), E, piv, y, F, fp, det)
        return None if status != 0 else cls(N, n, nd, (E, piv, y, F, fp), det)

    def solve(self, b: np.ndarray) -> np.ndarray:
        x, bp = np.empty(self.shape[0]), np.empty((max(self.N - 1, 1), self.n))
        library().reduce_solve(
            self.N, self.n, self.nd, *self.arrays, np.ascontiguousarray(b, dtype=float), bp, x
        )
        return x

    def sign(self) -> float:
        return self._sign

    def log_abs(self) -> float:
        return self._log_abs


class CondensedLU:
    """A factorised ``[G_u; row^T]``: ``solve(b)``, and ``sign()`` and ``log_abs()`` of its determinant
    (``det = sign e^log_abs``)."""

    def __init__(self, structure: Condensation, W, piv, wd, reduced, sign: float, log_abs: float):
        self.structure, self.W, self.piv, self.wd, self.reduced = structure, W, piv, wd, reduced
        self._local_sign, self._local_log_abs = sign, log_abs
        self.shape = (structure.size, structure.size)

    def solve(self, b: np.ndarray) -> np.ndarray:
        b = np.asarray(b, dtype=float)
        if b.ndim == 2:
            return np.column_stack([self.solve(column) for column in b.T])
        s = self.structure
        lib = library()
        b_red, bp = np.empty(s.reduced_size), np.empty((s.N, s.ni))
        lib.condense_rhs(
            s.N, s.n, s.m, self.W, self.piv, s.DENSE, self.wd, np.ascontiguousarray(b), b_red, bp
        )
        x_red = np.ascontiguousarray(self.reduced.solve(b_red))
        x = np.empty(s.size)
        lib.condense_back(s.N, s.n, s.m, self.W, bp, x_red, x)
        return x

    def sign(self) -> float:
        return float(self.structure.parity * self._local_sign * lu_sign(self.reduced))

    def log_abs(self) -> float:
        """``log |det|``: the intervals' pivots' and the reduced factorisation's."""
        return self._local_log_abs + lu_log_abs(self.reduced)
