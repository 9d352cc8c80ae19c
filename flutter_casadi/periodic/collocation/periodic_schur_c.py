"""The periodic Schur iteration of :mod:`.floquet` in C: the same algorithm, step for step, compiled
once per machine (:func:`flutter_casadi.core.codegen.loaded_library`) and called through ctypes.

The Python implementation spends milliseconds per orbit in interpreter overhead on products of
twenty-odd 2 x 2 or 4 x 4 factors; in C the same arithmetic takes microseconds. The results agree
with the Python code's to rounding (BLAS and LAPACK order their sums differently; the QR factors of
the small blocks follow LAPACK's ``dgeqr2``/``dorg2r`` sign convention). :func:`library` returns
``None`` without a C compiler or with ``FLUTTER_CASADI_CODEGEN=0``; :mod:`.floquet` then runs the
Python code.
"""

from __future__ import annotations

import ctypes
from functools import cache

from ...core import codegen

SOURCE = r"""
/* Periodic Schur form of a product of K real n x n factors: see floquet.py (the same steps).
 * Arrays are row-major: factor k, row i, column j at A[(k n + i) n + j]. */
#include <math.h>
#include <string.h>
#include <float.h>

#define EPS DBL_EPSILON
#define MAXN 32
#define MAXW 8192 /* entries of an interval Jacobian */
#define AT(A, n, k, i, j) (A)[((long)(k) * (n) + (i)) * (n) + (j)]

static double dot(const double *x, const double *y, int m) {
  double s = 0.0;
  for (int i = 0; i < m; ++i) s += x[i] * y[i];
  return s;
}

/* G (m x m) = I - 2 v v^T / (v^T v), v = x + sign(x_0) |x| e_1: G x = -sign(x_0) |x| e_1. */
static void householder(const double *x, int m, double *G) {
  double v[MAXN];
  memcpy(v, x, sizeof(double) * m);
  double norm = sqrt(dot(v, v, m));
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) G[i * m + j] = i == j ? 1.0 : 0.0;
  if (norm == 0.0) return;
  v[0] += copysign(norm, v[0]);
  double vv = dot(v, v, m);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) G[i * m + j] -= 2.0 * (v[i] * v[j]) / vv;
}

/* Rows r0..r0+m-1, columns c0..c1-1 of factor k <- G^T (or G) times them. */
static void left(double *A, int n, int k, int r0, int m, int c0, int c1, const double *G, int transpose) {
  double t[MAXN];
  for (int c = c0; c < c1; ++c) {
    for (int i = 0; i < m; ++i) {
      double s = 0.0;
      for (int j = 0; j < m; ++j) s += (transpose ? G[j * m + i] : G[i * m + j]) * AT(A, n, k, r0 + j, c);
      t[i] = s;
    }
    for (int i = 0; i < m; ++i) AT(A, n, k, r0 + i, c) = t[i];
  }
}

/* Rows r0..r1-1, columns c0..c0+m-1 of factor k <- them times G. */
static void right(double *A, int n, int k, int r0, int r1, int c0, int m, const double *G) {
  double t[MAXN];
  for (int r = r0; r < r1; ++r) {
    for (int j = 0; j < m; ++j) {
      double s = 0.0;
      for (int i = 0; i < m; ++i) s += AT(A, n, k, r, c0 + i) * G[i * m + j];
      t[j] = s;
    }
    for (int j = 0; j < m; ++j) AT(A, n, k, r, c0 + j) = t[j];
  }
}

/* Q (m x m) of the QR factorisation of the m x m block at (r0, r0) of factor k, as LAPACK's
 * dgeqr2 + dorg2r form it (Householder reflectors H_i = I - tau v v^T, v_0 = 1). */
static void block_qr(const double *A, int n, int k, int r0, int m, double *Q) {
  double R[MAXN * MAXN], tau[MAXN];
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) R[i * m + j] = AT(A, n, k, r0 + i, r0 + j);
  for (int i = 0; i < m; ++i) {
    double alpha = R[i * m + i], xnorm = 0.0;
    for (int r = i + 1; r < m; ++r) xnorm += R[r * m + i] * R[r * m + i];
    xnorm = sqrt(xnorm);
    tau[i] = 0.0;
    if (i == m - 1 || xnorm == 0.0) continue;
    double beta = -copysign(hypot(alpha, xnorm), alpha);
    tau[i] = (beta - alpha) / beta;
    double scale = 1.0 / (alpha - beta);
    for (int r = i + 1; r < m; ++r) R[r * m + i] *= scale;
    R[i * m + i] = beta;
    for (int c = i + 1; c < m; ++c) { /* apply H_i to the remaining columns */
      double s = R[i * m + c];
      for (int r = i + 1; r < m; ++r) s += R[r * m + i] * R[r * m + c];
      s *= tau[i];
      R[i * m + c] -= s;
      for (int r = i + 1; r < m; ++r) R[r * m + c] -= s * R[r * m + i];
    }
  }
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) Q[i * m + j] = i == j ? 1.0 : 0.0;
  for (int i = m - 1; i >= 0; --i) { /* Q <- H_i Q, from the last reflector */
    if (tau[i] == 0.0) continue;
    for (int c = i; c < m; ++c) {
      double s = Q[i * m + c];
      for (int r = i + 1; r < m; ++r) s += R[r * m + i] * Q[r * m + c];
      s *= tau[i];
      Q[i * m + c] -= s;
      for (int r = i + 1; r < m; ++r) Q[r * m + c] -= s * R[r * m + i];
    }
  }
}

static void hessenberg_triangular(double *A, int K, int n) {
  double x[MAXN], G[MAXN * MAXN];
  for (int j = 0; j < n - 1; ++j) {
    for (int k = 0; k < K - 1; ++k) {
      int m = n - j;
      for (int i = 0; i < m; ++i) x[i] = AT(A, n, k, j + i, j);
      householder(x, m, G);
      left(A, n, k, j, m, 0, n, G, 0);
      right(A, n, k + 1, 0, n, j, m, G);
      for (int i = j + 1; i < n; ++i) AT(A, n, k, i, j) = 0.0;
    }
    int m = n - j - 1;
    for (int i = 0; i < m; ++i) x[i] = AT(A, n, K - 1, j + 1 + i, j);
    householder(x, m, G);
    left(A, n, K - 1, j + 1, m, 0, n, G, 0);
    right(A, n, 0, 0, n, j + 1, m, G);
    for (int i = j + 2; i < n; ++i) AT(A, n, K - 1, i, j) = 0.0;
  }
  for (int k = 0; k < K - 1; ++k)
    for (int i = 1; i < n; ++i)
      for (int j = 0; j < i; ++j) AT(A, n, k, i, j) = 0.0;
}

static int window_start(double *H, int n, int hi) {
  for (int q = hi - 1; q > 0; --q) {
    double s = fabs(H[(q - 1) * n + q - 1]) + fabs(H[q * n + q]);
    if (s == 0.0) {
      for (int i = 0; i < hi; ++i)
        for (int j = 0; j < hi; ++j) s += H[i * n + j] * H[i * n + j];
      s = sqrt(s);
    }
    if (fabs(H[q * n + q - 1]) <= EPS * s) {
      H[q * n + q - 1] = 0.0;
      return q;
    }
  }
  return 0;
}

static double diagonal_product(const double *A, int K, int n, int q) {
  double sign = 1.0, logs = 0.0;
  for (int k = 0; k < K; ++k) {
    double d = AT(A, n, k, q, q);
    if (d == 0.0) return 0.0;
    if (d < 0.0) sign = -sign;
    logs += log(fabs(d));
  }
  return sign * exp(logs);
}

/* P (w x w, unit Frobenius norm) and s with prod_{k < kend} A_k[o:o+w, o:o+w] = exp(s) P. */
static double scaled_product(const double *A, int n, int kend, int o, int w, double *P) {
  double T[9], s = 0.0;
  for (int k = 0; k < kend; ++k) {
    if (k == 0) {
      for (int i = 0; i < w; ++i)
        for (int j = 0; j < w; ++j) P[i * w + j] = AT(A, n, k, o + i, o + j);
    } else {
      for (int i = 0; i < w; ++i)
        for (int j = 0; j < w; ++j) {
          double t = 0.0;
          for (int l = 0; l < w; ++l) t += AT(A, n, k, o + i, o + l) * P[l * w + j];
          T[i * w + j] = t;
        }
      memcpy(P, T, sizeof(double) * w * w);
    }
    double c = sqrt(dot(P, P, w * w));
    if (c == 0.0) return -INFINITY;
    for (int i = 0; i < w * w; ++i) P[i] /= c;
    s += log(c);
  }
  return s;
}

/* det of a 2 x 2 as LAPACK's LU with partial pivoting forms it (numpy.linalg.det). */
static double det2(const double *P) {
  if (fabs(P[2]) > fabs(P[0])) {
    double l = P[0] / P[2];
    return -(P[2] * (P[1] - l * P[3]));
  }
  if (P[0] == 0.0) return 0.0;
  double l = P[2] / P[0];
  return P[0] * (P[3] - l * P[1]);
}

/* A 2 x 2 window at lo: its complex pair (returns 1) or the first column x of a single shift. */
static int two_by_two(const double *A, int K, int n, int lo, double *re, double *im, double *x) {
  double P[4];
  double s = scaled_product(A, n, K, lo, 2, P);
  double tr = P[0] + P[3], det = det2(P);
  double disc = tr * tr / 4 - det;
  if (disc < 0) {
    double scale = exp(s), root = sqrt(-disc);
    re[0] = scale * (tr / 2), im[0] = scale * root;
    re[1] = scale * (tr / 2), im[1] = -(scale * root);
    return 1;
  }
  double root = sqrt(disc), r1 = tr / 2 + root, r2 = tr / 2 - root;
  double shift = fabs(r2 - P[3]) < fabs(r1 - P[3]) ? r2 : r1;
  x[0] = P[0] - shift;
  x[1] = P[2];
  return 0;
}

static void double_shift_column(const double *A, int K, int n, int lo, int hi, int exceptional, double *x) {
  const double *Hk = A + (long)(K - 1) * n * n;
  double norm = 0.0;
  for (int i = lo; i < hi; ++i)
    for (int j = lo; j < hi; ++j) norm += Hk[i * n + j] * Hk[i * n + j];
  norm = sqrt(norm);
#define H(i, j) (Hk[(i) * n + (j)] / norm)
  double L[4] = {1, 0, 0, 1}, Tt[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, s_lead = 0.0, s_trail = 0.0;
  if (K > 1) {
    s_lead = scaled_product(A, n, K - 1, lo, 2, L);
    s_trail = scaled_product(A, n, K - 1, hi - 3, 3, Tt);
  }
  double Pt[4];
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) {
      double t = 0.0;
      for (int l = 0; l < 3; ++l) t += H(hi - 2 + i, hi - 3 + l) * Tt[l * 3 + 1 + j];
      Pt[i * 2 + j] = t;
    }
  double trace, det;
  if (exceptional) {
    double gap = fabs(Pt[2]) + fabs(H(hi - 2, hi - 3) * Tt[0]);
    double h = 0.75 * gap + Pt[3];
    trace = 2.0 * h;
    det = h * h + 0.4375 * gap * gap;
  } else {
    trace = Pt[0] + Pt[3];
    det = det2(Pt);
  }
  double p1[2] = {H(lo, lo) * L[0], H(lo + 1, lo) * L[0]};
  double Lp[2] = {L[0] * p1[0] + L[1] * p1[1], L[2] * p1[0] + L[3] * p1[1]};
  double p2[3];
  for (int i = 0; i < 3; ++i) p2[i] = H(lo + i, lo) * Lp[0] + H(lo + i, lo + 1) * Lp[1];
#undef H
  double g = exp(-fabs(s_lead - s_trail));
  if (s_lead >= s_trail) {
    x[0] = p2[0] - trace * g * p1[0] + det * g * g;
    x[1] = p2[1] - trace * g * p1[1];
    x[2] = p2[2];
  } else {
    x[0] = p2[0] * g * g - trace * g * p1[0] + det;
    x[1] = p2[1] * g * g - trace * g * p1[1];
    x[2] = p2[2] * g * g;
  }
}

/* Apply G at position 0 on rows r0..r0+m-1 and restore the triangular factors around the cycle,
 * on the window [lo, hi) only (floquet._transform). */
static void transform(double *A, int K, int n, int r0, int m, const double *G0, int lo, int hi) {
  double G[MAXN * MAXN];
  memcpy(G, G0, sizeof(double) * m * m);
  left(A, n, K - 1, r0, m, lo, hi, G, 1);
  for (int k = 0; k < K - 1; ++k) {
    right(A, n, k, lo, hi, r0, m, G);
    block_qr(A, n, k, r0, m, G);
    left(A, n, k, r0, m, lo, hi, G, 1);
    for (int i = 1; i < m; ++i)
      for (int j = 0; j < i; ++j) AT(A, n, k, r0 + i, r0 + j) = 0.0;
  }
  right(A, n, K - 1, lo, hi, r0, m, G);
}

static void francis_sweep(double *A, int K, int n, int lo, int hi, const double *x, int size) {
  double G[MAXN * MAXN], y[MAXN];
  int r = size - 1;
  householder(x, size, G);
  transform(A, K, n, lo, r + 1, G, lo, hi);
  for (int i = lo; i < hi - 2; ++i) {
    int start = i + 1, stop = i + r + 2 < hi ? i + r + 2 : hi;
    for (int q = start; q < stop; ++q) y[q - start] = AT(A, n, K - 1, q, i);
    householder(y, stop - start, G);
    transform(A, K, n, start, stop - start, G, lo, hi);
    for (int q = start + 1; q < stop; ++q) AT(A, n, K - 1, q, i) = 0.0;
  }
}

/* The eigenvalues of A[K-1] ... A[0] (A is overwritten), in the order of floquet.product_eigenvalues.
 * Returns 0, 1 when the iteration does not converge, 2 when n is too large. */
int periodic_schur_eigenvalues(double *A, int K, int n, int max_sweeps, double *re, double *im) {
  if (n > MAXN) return 2;
  hessenberg_triangular(A, K, n);
  double *H = A + (long)(K - 1) * n * n;
  double fr[MAXN], fi[MAXN], x[3];
  int found = 0, hi = n, sweeps = 0;
  while (hi > 0) {
    int lo = window_start(H, n, hi);
    if (hi - lo == 1) {
      fr[found] = diagonal_product(A, K, n, hi - 1), fi[found++] = 0.0;
      hi -= 1, sweeps = 0;
      continue;
    }
    if (++sweeps > max_sweeps) return 1;
    int size;
    if (hi - lo == 2) {
      if (two_by_two(A, K, n, lo, fr + found, fi + found, x)) {
        found += 2, hi -= 2, sweeps = 0;
        continue;
      }
      size = 2;
    } else {
      double_shift_column(A, K, n, lo, hi, sweeps % 10 == 0, x);
      size = 3;
    }
    francis_sweep(A, K, n, lo, hi, x, size);
  }
  for (int i = 0; i < found; ++i) re[i] = fr[found - 1 - i], im[i] = fi[found - 1 - i];
  return 0;
}

/* The condensed transfer matrices M_i = -(Q''^T C_i)^-1 (Q''^T A_i) of interval Jacobians
 * [A_i B_i C_i] (N x rows x cols, rows = n m, cols = n (m + 1)), Q'' the last n columns of B_i's full
 * QR factor (floquet.transfer_matrices); Householder reflectors as LAPACK's dgeqr2 forms them, the
 * n x n solve by LU with partial pivoting (dgesv). Returns 0, or 1 + i when E_i is singular. */
int transfer_matrices(const double *blocks, int N, int rows, int cols, int n, double *out) {
  int k = cols - 2 * n;
  if (rows != k + n || n > MAXN || rows * cols > MAXW) return -1;
  double W[MAXW];
  for (int b = 0; b < N; ++b) {
    memcpy(W, blocks + (long)b * rows * cols, sizeof(double) * rows * cols);
    for (int j = 0; j < k; ++j) { /* reflector of column n + j, rows j.., applied to every other column */
      int c0 = n + j;
      double alpha = W[j * cols + c0], xnorm = 0.0;
      for (int r = j + 1; r < rows; ++r) xnorm += W[r * cols + c0] * W[r * cols + c0];
      xnorm = sqrt(xnorm);
      if (xnorm == 0.0) continue;
      double beta = -copysign(hypot(alpha, xnorm), alpha), tau = (beta - alpha) / beta;
      double scale = 1.0 / (alpha - beta);
      for (int r = j + 1; r < rows; ++r) W[r * cols + c0] *= scale;
      W[j * cols + c0] = beta;
      for (int c = 0; c < cols; ++c) {
        if (c >= n && c <= c0) continue;
        double s = W[j * cols + c];
        for (int r = j + 1; r < rows; ++r) s += W[r * cols + c0] * W[r * cols + c];
        s *= tau;
        W[j * cols + c] -= s;
        for (int r = j + 1; r < rows; ++r) W[r * cols + c] -= s * W[r * cols + c0];
      }
    }
    /* E X = F, E = W[k:, n + k:], F = W[k:, :n] (n x n each), by LU with partial pivoting */
    double E[MAXN * MAXN], X[MAXN * MAXN];
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        E[i * n + j] = W[(k + i) * cols + n + k + j];
        X[i * n + j] = W[(k + i) * cols + j];
      }
    for (int j = 0; j < n; ++j) {
      int p = j;
      for (int i = j + 1; i < n; ++i)
        if (fabs(E[i * n + j]) > fabs(E[p * n + j])) p = i;
      if (E[p * n + j] == 0.0) return 1 + b;
      if (p != j)
        for (int c = 0; c < n; ++c) {
          double t = E[j * n + c]; E[j * n + c] = E[p * n + c]; E[p * n + c] = t;
          t = X[j * n + c]; X[j * n + c] = X[p * n + c]; X[p * n + c] = t;
        }
      for (int i = j + 1; i < n; ++i) {
        double l = E[i * n + j] / E[j * n + j];
        E[i * n + j] = l;
        for (int c = j + 1; c < n; ++c) E[i * n + c] -= l * E[j * n + c];
        for (int c = 0; c < n; ++c) X[i * n + c] -= l * X[j * n + c];
      }
    }
    for (int j = n - 1; j >= 0; --j)
      for (int c = 0; c < n; ++c) {
        double s = X[j * n + c];
        for (int l = j + 1; l < n; ++l) s -= E[j * n + l] * X[l * n + c];
        X[j * n + c] = s / E[j * n + j];
      }
    double *M = out + (long)b * n * n;
    for (int i = 0; i < n * n; ++i) M[i] = -X[i];
  }
  return 0;
}

/* 2-norm condition numbers of the K factors F (K x n x n), from their singular values by one-sided
 * (Hestenes) Jacobi rotations, which keep each singular value to high relative accuracy: what
 * numpy.linalg.cond computes by LAPACK's SVD, to rounding (infinite for a singular factor). */
void condition_numbers(const double *F, int K, int n, double *cond) {
  double U[MAXN * MAXN];
  for (int k = 0; k < K; ++k) {
    memcpy(U, F + (long)k * n * n, sizeof(double) * n * n);
    for (int sweep = 0; sweep < 60; ++sweep) {
      int rotated = 0;
      for (int p = 0; p < n - 1; ++p)
        for (int q = p + 1; q < n; ++q) {
          double alpha = 0.0, beta = 0.0, gamma = 0.0;
          for (int i = 0; i < n; ++i) {
            alpha += U[i * n + p] * U[i * n + p];
            beta += U[i * n + q] * U[i * n + q];
            gamma += U[i * n + p] * U[i * n + q];
          }
          if (gamma == 0.0 || fabs(gamma) <= EPS * sqrt(alpha) * sqrt(beta)) continue;
          rotated = 1;
          double zeta = (beta - alpha) / (2.0 * gamma);
          double t = copysign(1.0, zeta) / (fabs(zeta) + sqrt(1.0 + zeta * zeta));
          double c = 1.0 / sqrt(1.0 + t * t), s = c * t;
          for (int i = 0; i < n; ++i) {
            double up = U[i * n + p], uq = U[i * n + q];
            U[i * n + p] = c * up - s * uq;
            U[i * n + q] = s * up + c * uq;
          }
        }
      if (!rotated) break;
    }
    double hi = 0.0, lo = INFINITY;
    for (int j = 0; j < n; ++j) {
      double norm = 0.0;
      for (int i = 0; i < n; ++i) norm += U[i * n + j] * U[i * n + j];
      norm = sqrt(norm);
      hi = norm > hi ? norm : hi;
      lo = norm < lo ? norm : lo;
    }
    cond[k] = lo > 0.0 ? hi / lo : INFINITY;
  }
}

/* X = M X for n x n matrices (row-major), through the n x n scratch T. */
static void multiply_into(const double *M, double *X, int n, double *T) {
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      double t = 0.0;
      for (int l = 0; l < n; ++l) t += M[i * n + l] * X[l * n + j];
      T[i * n + j] = t;
    }
  memcpy(X, T, sizeof(double) * n * n);
}

/* Consecutive factors F (K x n x n) multiplied while the product of their condition numbers stays
 * within bound (floquet.group_factors): the groups into G, their number returned; P = their product. */
int group_factors(const double *F, const double *cond, int K, int n, double bound, double *G, double *P) {
  int nn = n * n, groups = 0;
  double c = cond[0], T[MAXN * MAXN];
  double *current = G;
  memcpy(current, F, sizeof(double) * nn);
  for (int k = 1; k < K; ++k) {
    const double *M = F + (long)k * nn;
    if (c * cond[k] <= bound) {
      multiply_into(M, current, n, T);
      c *= cond[k];
    } else {
      current = G + (long)(++groups) * nn;
      memcpy(current, M, sizeof(double) * nn);
      c = cond[k];
    }
  }
  groups += 1;
  memcpy(P, G, sizeof(double) * nn);
  for (int g = 1; g < groups; ++g) multiply_into(G + (long)g * nn, P, n, T);
  return groups;
}
"""

MAX_STATES = 32  # MAXN above
MAX_BLOCK = 8192  # MAXW above: entries of an interval Jacobian


@cache
def library() -> ctypes.CDLL | None:
    """The compiled library (built once per machine, cached), or ``None`` (no compiler, C disabled)."""
    i, doubles = ctypes.c_int, codegen.C_DOUBLES
    signatures = {
        "periodic_schur_eigenvalues": ([doubles, i, i, i, doubles, doubles], i),
        "group_factors": ([doubles, doubles, i, i, ctypes.c_double, doubles, doubles], i),
        "condition_numbers": ([doubles, i, i, doubles], None),
        "transfer_matrices": ([doubles, i, i, i, i, doubles], i),
    }
    return codegen.loaded_library(SOURCE, "periodic_schur", signatures)
