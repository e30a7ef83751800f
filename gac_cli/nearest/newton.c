/* Projected Newton on a phase's packed function [psi, g (m), H (m*m), ...] of z = [sigma (m); x; anchor].
 *
 * This is the C twin of gac_cli/nearest/newton.py, line for line (same constants, same decisions);
 * the Python loop is the fallback when no C compiler works and the reference the tests compare with.
 *
 * It is not compiled on its own: gac_cli/nearest/evaluators.py appends it to the C source that
 * CasADi generates for the phase's packed function (which defines casadi_real, casadi_int,
 * CASADI_SYMBOL_EXPORT and the entry point gac_eval), after these definitions:
 *   GAC_M        number of task parameters m
 *   GAC_XTOL     relative step below which the solve has converged   (newton.XTOL)
 *   GAC_ARMIJO   Armijo constant                                     (newton.ARMIJO)
 *   GAC_ALLOW    round-off allowance of the descent test             (newton.ALLOWANCE)
 *   GAC_MAXBT    largest number of backtracking halvings             (newton.MAX_BACKTRACK)
 *   GAC_NEGCURV  relative negative curvature that marks a saddle     (newton.NEGATIVE_CURVATURE)
 * Algorithm and stopping rules: the docstring of gac_cli/nearest/newton.py.
 */
#if !defined(GAC_M) || !defined(GAC_XTOL) || !defined(GAC_ARMIJO) || !defined(GAC_ALLOW) || !defined(GAC_MAXBT) || !defined(GAC_NEGCURV)
#error "define GAC_M, GAC_XTOL, GAC_ARMIJO, GAC_ALLOW, GAC_MAXBT and GAC_NEGCURV before this file"
#endif
static double gac_clamp(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }

static int gac_free_set(const double* s, const double* g, const double* lo, const double* hi, int* free_) {
  int i, n = 0;
  for (i = 0; i < GAC_M; ++i) if (!((s[i] <= lo[i] && g[i] > 0.0) || (s[i] >= hi[i] && g[i] < 0.0))) free_[n++] = i;
  return n;
}

static int gac_small_step(const double* step, const double* s) {
  int i;
  for (i = 0; i < GAC_M; ++i) if (!(fabs(step[i]) <= GAC_XTOL * (1.0 + fabs(s[i])))) return 0;
  return 1;
}

static int gac_chol_solve(int n, double a[GAC_M][GAC_M], const double* b, double* x) {
  double ell[GAC_M][GAC_M], y[GAC_M], scale = 0.0, floor_, v, acc;
  int i, j, k;
  if (n < 1 || n > GAC_M) return 0; /* never (1 <= n <= m); tells compilers the bounds */
  for (i = 0; i < n; ++i) if (fabs(a[i][i]) > scale) scale = fabs(a[i][i]);
  floor_ = scale > 0 ? 1e-12 * scale : 1e-300;
  for (j = 0; j < n; ++j) {
    acc = 0.0;
    for (k = 0; k < j; ++k) acc += ell[j][k] * ell[j][k];
    v = a[j][j] - acc;
    if (!(v > floor_)) return 0;
    ell[j][j] = sqrt(v);
    for (i = j + 1; i < n; ++i) {
      acc = 0.0;
      for (k = 0; k < j; ++k) acc += ell[i][k] * ell[j][k];
      ell[i][j] = (a[i][j] - acc) / ell[j][j];
    }
  }
  for (i = 0; i < n; ++i) {
    acc = 0.0;
    for (k = 0; k < i; ++k) acc += ell[i][k] * y[k];
    y[i] = (b[i] - acc) / ell[i][i];
  }
  for (i = n - 1; i >= 0; --i) {
    acc = 0.0;
    for (k = i + 1; k < n; ++k) acc += ell[k][i] * x[k];
    x[i] = (y[i] - acc) / ell[i][i];
  }
  return 1;
}

static int gac_newton_direction(const double* g, const double* hm, const int* free_, int k, double* d) {
  double a[GAC_M][GAC_M] = {{0.0}}, at[GAC_M][GAC_M], b[GAC_M], x[GAC_M], dmin, dmax = 0.0, beta, tau;
  int i, j, r;
  for (i = 0; i < k; ++i) { /* k >= 1 (the caller checks); a is zeroed for the compiler's flow analysis */
    for (j = 0; j < k; ++j) a[i][j] = hm[free_[i] + GAC_M * free_[j]];
    b[i] = -g[free_[i]];
  }
  dmin = a[0][0];
  for (i = 0; i < k; ++i) { if (a[i][i] < dmin) dmin = a[i][i]; if (fabs(a[i][i]) > dmax) dmax = fabs(a[i][i]); }
  beta = 1e-3 * (dmax > 1e-300 ? dmax : 1e-300);
  tau = dmin > 0 ? 0.0 : beta - dmin;
  for (r = 0; r < 80; ++r) {
    for (i = 0; i < k; ++i) for (j = 0; j < k; ++j) at[i][j] = a[i][j] + (i == j ? tau : 0.0);
    if (gac_chol_solve(k, at, b, x)) {
      for (i = 0; i < GAC_M; ++i) d[i] = 0.0;
      for (i = 0; i < k; ++i) d[free_[i]] = x[i];
      return 1;
    }
    tau = 2.0 * tau > beta ? 2.0 * tau : beta;
  }
  return 0;
}

/* Smallest eigenvalue of the symmetric n x n matrix a and its unit eigenvector v (cyclic Jacobi). */
static double gac_min_eig(int n, double a[GAC_M][GAC_M], double* v) {
  double A[GAC_M][GAC_M], V[GAC_M][GAC_M], off, diag, theta, t, c, sn, x, y;
  int i, j, p, q, k, sweep, imin = 0;
  if (n < 1 || n > GAC_M) return 0.0; /* never (1 <= n <= m); tells compilers the bounds */
  for (i = 0; i < n; ++i) for (j = 0; j < n; ++j) { A[i][j] = a[i][j]; V[i][j] = i == j ? 1.0 : 0.0; }
  for (sweep = 0; sweep < 50; ++sweep) {
    off = 0.0; diag = 0.0;
    for (i = 0; i < n; ++i) { diag += A[i][i] * A[i][i]; for (j = i + 1; j < n; ++j) off += A[i][j] * A[i][j]; }
    if (!(off > 1e-30 * diag)) break;
    for (p = 0; p < n; ++p) for (q = p + 1; q < n; ++q) {
      if (A[p][q] == 0.0) continue;
      theta = (A[q][q] - A[p][p]) / (2.0 * A[p][q]);
      t = (theta >= 0.0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
      c = 1.0 / sqrt(t * t + 1.0);
      sn = t * c;
      for (k = 0; k < n; ++k) { x = A[k][p]; y = A[k][q]; A[k][p] = c * x - sn * y; A[k][q] = sn * x + c * y; }
      for (k = 0; k < n; ++k) { x = A[p][k]; y = A[q][k]; A[p][k] = c * x - sn * y; A[q][k] = sn * x + c * y; }
      for (k = 0; k < n; ++k) { x = V[k][p]; y = V[k][q]; V[k][p] = c * x - sn * y; V[k][q] = sn * x + c * y; }
    }
  }
  for (i = 1; i < n; ++i) if (A[i][i] < A[imin][imin]) imin = i;
  for (i = 0; i < n; ++i) v[i] = V[i][imin];
  return A[imin][imin];
}

/* Leave a saddle along the most negative curvature of the free Hessian.
   1: escaped (s, f, g, hm updated, out = f(s)); 0: nothing tried; -1: tried in vain (out overwritten). */
static int gac_escape(casadi_real* z, casadi_real* out, casadi_int* iw, casadi_real* w, const double* lo, const double* hi,
                      double* s, double* f, double* g, double* hm) {
  const int m = GAC_M;
  double a[GAC_M][GAC_M], v[GAC_M], vv[GAC_M], s_new[GAC_M], step[GAC_M];
  double lam, scale = 0.0, gv = 0.0, tmax = 0.0, t, gs, ss, f_new, allowance, sg, s_best[GAC_M] = {0.0}, f_best = 0.0;
  int free_[GAC_M], n, i, j, k, pass, evaluated = 0, found = 0;
  n = gac_free_set(s, g, lo, hi, free_);
  if (n == 0) return 0;
  for (i = 0; i < m; ++i) if (fabs(hm[i + m * i]) > scale) scale = fabs(hm[i + m * i]);
  for (i = 0; i < n; ++i) for (j = 0; j < n; ++j) a[i][j] = hm[free_[i] + m * free_[j]];
  for (i = 0; i < m; ++i) vv[i] = 0.0; /* (all m: compilers cannot see that only n are read) */
  if (gac_chol_solve(n, a, vv, v)) return 0; /* positive definite: a minimum, nothing to escape (the common case) */
  lam = gac_min_eig(n, a, v);
  if (!(lam < -GAC_NEGCURV * scale)) return 0;
  for (i = 0; i < m; ++i) vv[i] = 0.0;
  for (i = 0; i < n; ++i) {
    j = free_[i];
    vv[j] = v[i];
    gv += g[j] * v[i];
    if (hi[j] - lo[j] > tmax) tmax = hi[j] - lo[j];
  }
  sg = gv > 0.0 ? -1.0 : 1.0;
  allowance = GAC_ALLOW * (1.0 + fabs(*f));
  for (pass = 0; pass < 2; ++pass, sg = -sg) { /* both ways along v: keep the lower point */
    t = tmax;
    for (k = 0; k < GAC_MAXBT; ++k) {
      gs = 0.0; ss = 0.0;
      for (i = 0; i < m; ++i) {
        s_new[i] = gac_clamp(s[i] + t * sg * vv[i], lo[i], hi[i]);
        step[i] = s_new[i] - s[i];
        gs += g[i] * step[i];
        ss += step[i] * step[i];
      }
      if (gac_small_step(step, s)) break;
      for (i = 0; i < m; ++i) z[i] = s_new[i];
      gac_eval(z, out, iw, w);
      evaluated = 1;
      f_new = out[0];
      if (f_new <= *f + GAC_ARMIJO * (gs + 0.5 * lam * ss) && f_new < *f - allowance) {
        if (!found || f_new < f_best) { found = 1; f_best = f_new; for (i = 0; i < m; ++i) s_best[i] = s_new[i]; }
        break;
      }
      t *= 0.5;
    }
  }
  if (found) {
    for (i = 0; i < m; ++i) { s[i] = s_best[i]; z[i] = s_best[i]; }
    gac_eval(z, out, iw, w);
    *f = out[0];
    for (i = 0; i < m; ++i) g[i] = out[1 + i];
    for (i = 0; i < m * m; ++i) hm[i] = out[1 + m + i];
    return 1;
  }
  return evaluated ? -1 : 0;
}

/* The iteration has converged at s: escape a saddle if there is one (return 1, iterate on),
   else make sure out = f(s) and return 0. */
static int gac_settle(casadi_real* z, casadi_real* out, casadi_int* iw, casadi_real* w, const double* lo, const double* hi,
                      double* s, double* f, double* g, double* hm, int out_at_s) {
  int i, r = gac_escape(z, out, iw, w, lo, hi, s, f, g, hm);
  if (r == 1) return 1;
  if (r == -1 || !out_at_s) {
    for (i = 0; i < GAC_M; ++i) z[i] = s[i];
    gac_eval(z, out, iw, w);
  }
  return 0;
}

/* status: 0 converged, 1 not finite, 2 no convergence, 3 iteration limit but nearly converged.
   On entry z[0:m] = s0 (and x, anchor after it); on exit z[0:m] = s and out = f(z). */
CASADI_SYMBOL_EXPORT int gac_newton(casadi_real* z, casadi_real* out, casadi_int* iw, casadi_real* w,
                                    const casadi_real* lo, const casadi_real* hi, double tol, int max_it, int* iters) {
  const int m = GAC_M;
  double s[GAC_M], g[GAC_M], hm[GAC_M * GAC_M], s_new[GAC_M], step[GAC_M], d[GAC_M], dg[GAC_M];
  double f, f_new = 0.0, pg = 0.0, t, v, allowance, gs;
  int free_[GAC_M], nfree, i, it, k, dir, accepted, have_newton;
  for (i = 0; i < m; ++i) { s[i] = gac_clamp(z[i], lo[i], hi[i]); z[i] = s[i]; }
  gac_eval(z, out, iw, w);
  f = out[0];
  for (i = 0; i < m; ++i) g[i] = out[1 + i];
  for (i = 0; i < m * m; ++i) hm[i] = out[1 + m + i];
  if (!isfinite(f)) { *iters = 0; return 1; }
  for (i = 0; i < m; ++i) if (!isfinite(g[i])) { *iters = 0; return 1; }
  for (it = 1; it <= max_it; ++it) {
    pg = 0.0;
    for (i = 0; i < m; ++i) { v = fabs(s[i] - gac_clamp(s[i] - g[i], lo[i], hi[i])); if (v > pg) pg = v; }
    if (pg <= tol * (1.0 + fabs(f))) {
      if (gac_settle(z, out, iw, w, lo, hi, s, &f, g, hm, 1)) goto escaped;
      *iters = it - 1;
      return 0;
    }
    if (m == 1) {
      /* 1-D: Newton, or across a concave stretch toward the downhill end (newton.py _newton_1d) */
      double xtol = GAC_XTOL * (1.0 + fabs(s[0])), st;
      d[0] = hm[0] > 0.0 ? -g[0] / hm[0] : (g[0] < 0.0 ? hi[0] - s[0] : lo[0] - s[0]);
      s_new[0] = gac_clamp(s[0] + d[0], lo[0], hi[0]);
      st = s_new[0] - s[0];
      if (fabs(st) <= xtol) {
        if (gac_settle(z, out, iw, w, lo, hi, s, &f, g, hm, 1)) goto escaped;
        *iters = it - 1;
        return 0;
      }
      allowance = GAC_ALLOW * (1.0 + fabs(f));
      accepted = 0;
      for (k = 0; k < GAC_MAXBT; ++k) {
        z[0] = s_new[0];
        gac_eval(z, out, iw, w);
        f_new = out[0];
        if (f_new <= f + GAC_ARMIJO * g[0] * st + allowance) { accepted = 1; break; }
        st *= 0.5;
        if (fabs(st) <= xtol) break;
        s_new[0] = gac_clamp(s[0] + st, lo[0], hi[0]);
      }
      if (!accepted) {
        if (gac_settle(z, out, iw, w, lo, hi, s, &f, g, hm, 0)) goto escaped;
        *iters = it;
        return 0;
      }
      s[0] = s_new[0]; f = f_new; g[0] = out[1]; hm[0] = out[2];
      if (!isfinite(g[0])) { *iters = it; return 1; }
      if (fabs(st) <= xtol) {
        if (gac_settle(z, out, iw, w, lo, hi, s, &f, g, hm, 1)) goto escaped;
        *iters = it;
        return 0;
      }
      continue;
    }
    nfree = gac_free_set(s, g, lo, hi, free_);
    if (nfree == 0) { *iters = it - 1; return 0; }
    have_newton = gac_newton_direction(g, hm, free_, nfree, d);
    if (have_newton) {
      gs = 0.0;
      for (i = 0; i < m; ++i) { if (!isfinite(d[i])) have_newton = 0; gs += g[i] * d[i]; }
      if (!(gs < 0.0)) have_newton = 0;
    }
    for (i = 0; i < m; ++i) dg[i] = 0.0;
    for (k = 0; k < nfree; ++k) { i = free_[k]; dg[i] = -g[i] / (fabs(hm[i + m * i]) > 1e-300 ? fabs(hm[i + m * i]) : 1e-300); }
    allowance = GAC_ALLOW * (1.0 + fabs(f));
    accepted = 0;
    t = 1.0;
    for (dir = have_newton ? 0 : 1; dir < 2; ++dir) {
      const double* dd = dir == 0 ? d : dg;
      t = 1.0;
      for (k = 0; k < GAC_MAXBT; ++k) {
        gs = 0.0;
        for (i = 0; i < m; ++i) {
          s_new[i] = gac_clamp(s[i] + t * dd[i], lo[i], hi[i]);
          step[i] = s_new[i] - s[i];
          gs += g[i] * step[i];
        }
        if (gac_small_step(step, s)) break;
        for (i = 0; i < m; ++i) z[i] = s_new[i];
        gac_eval(z, out, iw, w);
        f_new = out[0];
        if (f_new <= f + GAC_ARMIJO * gs + allowance) { accepted = 1; break; }
        t *= 0.5;
      }
      if (accepted) break;
      if (t == 1.0) break;
    }
    if (!accepted) {
      if (gac_settle(z, out, iw, w, lo, hi, s, &f, g, hm, 0)) goto escaped;
      *iters = t == 1.0 ? it - 1 : it;
      return 0;
    }
    for (i = 0; i < m; ++i) s[i] = s_new[i];
    f = f_new;
    for (i = 0; i < m; ++i) g[i] = out[1 + i];
    for (i = 0; i < m * m; ++i) hm[i] = out[1 + m + i];
    for (i = 0; i < m; ++i) if (!isfinite(g[i])) { *iters = it; return 1; }
    if (gac_small_step(step, s)) {
      if (gac_settle(z, out, iw, w, lo, hi, s, &f, g, hm, 1)) goto escaped;
      *iters = it;
      return 0;
    }
    continue;
  escaped:
    for (i = 0; i < m; ++i) if (!isfinite(g[i])) { *iters = it; return 1; }
  }
  *iters = max_it;
  pg = 0.0;
  for (i = 0; i < m; ++i) { v = fabs(s[i] - gac_clamp(s[i] - g[i], lo[i], hi[i])); if (v > pg) pg = v; }
  return pg <= 1e-6 * (1.0 + fabs(f)) ? 3 : 2;
}

/* ---- one tracker cycle (gac_cli/nearest/tracker.py, NearestPoseTracker.update for the fast solver) ----
   The caller writes the measured pose x = [p; Q] into z[m:m+7] and calls gac_track(state) with the
   previous sigma* in state->sigma and its Qd in state->qd. Then, as the tracker's Python path does:
   Q is flipped so that Q . Qd_prev >= 0 (double cover); a pose that is not finite is then refused
   (status 4, nothing else changes); the window [max(lo, s - alpha), min(hi, s + alpha)] (11) goes into
   state->lo/hi; the projected Newton runs from sigma_prev. Status: 0 converged, 3 nearly converged
   at the iteration limit (both: out holds eval_fun at sigma* = z[0:m], and sigma and qd are updated
   to sigma* and Qd(sigma*) for the next cycle, and position_error and angle_error are those of (33)
   at sigma*), 1 psi or its gradient not finite, 2 no convergence, 4 the pose is not finite, 5 psi is
   not finite at the solution, 6 sigma* is outside the window (1, 2, 4, 5, 6 keep sigma and qd).
   One argument, so the ctypes call costs no argument conversion. */
typedef struct {
  casadi_real* z;
  casadi_real* out;
  casadi_int* iw;
  casadi_real* w;
  double box_lo[GAC_M], box_hi[GAC_M], alpha[GAC_M]; /* the phase's sigma box and window half-widths */
  double sigma[GAC_M];                                /* sigma_prev (the previous cycle's sigma*) */
  double qd[4];                                       /* Qd(sigma_prev): the sign reference */
  double lo[GAC_M], hi[GAC_M];                        /* out: the window of this cycle */
  double position_error, angle_error;                 /* out: |p - pd(sigma*)| [m], angle(Q, Qd(sigma*)) [rad] */
  double tol;
  int max_it;
  int iters; /* out */
} gac_tracker;

CASADI_SYMBOL_EXPORT int gac_track(gac_tracker* t) {
  const int m = GAC_M;
  casadi_real* x = t->z + m;
  double v;
  int i, status;
  if (x[3] * t->qd[0] + x[4] * t->qd[1] + x[5] * t->qd[2] + x[6] * t->qd[3] < 0.0)
    for (i = 3; i < 7; ++i) x[i] = -x[i];
  if (!isfinite(x[0] + x[1] + x[2] + x[3] + x[4] + x[5] + x[6])) { t->iters = 0; return 4; }
  for (i = 0; i < m; ++i) {
    v = t->sigma[i] - t->alpha[i];
    t->lo[i] = v > t->box_lo[i] ? v : t->box_lo[i];
    v = t->sigma[i] + t->alpha[i];
    t->hi[i] = v < t->box_hi[i] ? v : t->box_hi[i];
    t->z[i] = t->sigma[i];
  }
  status = gac_newton(t->z, t->out, t->iw, t->w, t->lo, t->hi, t->tol, t->max_it, &t->iters);
  if (status != 0 && status != 3) return status;
  for (i = 0; i < m; ++i)
    if (!(t->lo[i] <= t->z[i] && t->z[i] <= t->hi[i])) return 6; /* sigma* outside the window (NaN too) */
  if (!isfinite(t->out[0])) return 5;
  for (i = 0; i < m; ++i) t->sigma[i] = t->z[i];
  for (i = 0; i < 4; ++i) t->qd[i] = t->out[1 + m + m * m + 3 + i]; /* Qd in EvalLayout: after psi, g, H, pd */
  {
    /* the errors of (33) from e* = [p - pd; JQd^T (Q - Qd)] (EvalLayout: after Qd), operation for operation
       as NearestPoseTracker._package computes them in Python */
    const casadi_real* e = t->out + 1 + m + m * m + 7;
    double eta = fabs(x[3] * t->qd[0] + x[4] * t->qd[1] + x[5] * t->qd[2] + x[6] * t->qd[3]);
    t->position_error = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
    t->angle_error = 2.0 * atan2(sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5]), eta);
  }
  return status;
}
