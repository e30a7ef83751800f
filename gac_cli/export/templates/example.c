/* example.c -- drive the gacx controller with a CSV of recorded states and write its torques.
 *
 *     ./example states.csv [torques.csv] [gac|gac-paper|gc|dc]
 *
 * states.csv is what `gac simulate TASK --out DIR --states-csv` writes (DIR/states.csv): a header
 * line, then one row per 1 ms cycle with the columns
 *     t, phase, q0.., qdot0.., wext0..5 (measured external wrench), wcon0..5 (the contact wrench the
 *     phase switch watches), p0..2, Q0..3 (tool pose), J0_0..J5_<n-1> (Jacobian, row_col),
 *     M0_0.. (inertia), g0.. (gravity torque), tau0.. (the simulated controller's torque, gravity excluded)
 * Columns are found by name; p/Q/J/M/g are needed only without kinematics (GACX_WITH_KINEMATICS 0).
 * The example starts phase 0 at the first row's tool pose, steps the controller once per row (the phase
 * switches happen inside), writes t, status, flags, phase, psi and tau0.. to torques.csv (default:
 * standard output) and prints to standard error how far its torques are from the tau columns.
 * It allocates nothing: fixed buffers, one gacx_ctx on the stack.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gacx.h"

#define LINE_MAX_CHARS 65536
#define MAX_COLUMNS 512

static char line[LINE_MAX_CHARS];
static char names[MAX_COLUMNS][32];

static int split(char* text, char* fields[], int max_fields) {
  int n = 0;
  char* s = text;
  while (n < max_fields) {
    char* end = strpbrk(s, ",\r\n");
    fields[n++] = s;
    if (!end) break;
    if (*end != ',') { *end = '\0'; break; }
    *end = '\0';
    s = end + 1;
  }
  return n;
}

static int column(int ncol, const char* name) {
  int i;
  for (i = 0; i < ncol; ++i)
    if (strcmp(names[i], name) == 0) return i;
  return -1;
}

/* the columns of a vector "base0".."base<n-1>" (or matrix "base<r>_<c>", row-major); 0 if any is missing */
static int columns(int ncol, const char* base, int rows, int cols, int* idx) {
  char name[32];
  int r, c;
  for (r = 0; r < rows; ++r)
    for (c = 0; c < cols; ++c) {
      if (cols == 1) sprintf(name, "%s%d", base, r);
      else sprintf(name, "%s%d_%d", base, r, c);
      if ((idx[r * cols + c] = column(ncol, name)) < 0) return 0;
    }
  return 1;
}

static void take(char* fields[], const int* idx, int n, double* out) {
  int i;
  for (i = 0; i < n; ++i) out[i] = strtod(fields[idx[i]], NULL);
}

int main(int argc, char** argv) {
  static char* fields[MAX_COLUMNS];
  int ncol, i, rows = 0, have_kin, have_tau, switches = 0, status_count[5] = {0, 0, 0, 0, 0};
  int c_t, c_q[GACX_NQ], c_qd[GACX_NQ], c_we[6], c_wc[6], c_p[3], c_Q[4], c_J[6 * GACX_NQ], c_M[GACX_NQ * GACX_NQ];
  int c_g[GACX_NQ], c_tau[GACX_NQ];
  double max_diff = 0.0, max_tau = 0.0;
  FILE *in, *out = stdout;
  gacx_params prm;
  gacx_ctx ctx;
  gacx_input x;
  gacx_output y;
  if (argc < 2) {
    fprintf(stderr, "usage: %s states.csv [torques.csv] [gac|gac-paper|gc|dc]\n", argv[0]);
    return 2;
  }
  gacx_default_params(&prm);
  if (argc > 3) {
    if (strcmp(argv[3], "gac-paper") == 0) prm.safety = 0;
    else if (strcmp(argv[3], "gc") == 0) prm.controller = GACX_GC;
    else if (strcmp(argv[3], "dc") == 0) prm.controller = GACX_DC;
    else if (strcmp(argv[3], "gac") != 0) { fprintf(stderr, "unknown controller %s\n", argv[3]); return 2; }
  }
  if (gacx_init(&ctx, &prm) != GACX_OK) { fprintf(stderr, "gacx_init failed\n"); return 1; }
  in = fopen(argv[1], "r");
  if (!in) { perror(argv[1]); return 1; }
  if (argc > 2 && !(out = fopen(argv[2], "w"))) { perror(argv[2]); return 1; }
  if (!fgets(line, sizeof line, in)) { fprintf(stderr, "%s: empty\n", argv[1]); return 1; }
  ncol = split(line, fields, MAX_COLUMNS);
  for (i = 0; i < ncol; ++i) {
    strncpy(names[i], fields[i], sizeof names[i] - 1);
    names[i][sizeof names[i] - 1] = '\0';
  }
  c_t = column(ncol, "t");
  if (c_t < 0 || !columns(ncol, "q", GACX_NQ, 1, c_q) || !columns(ncol, "qdot", GACX_NQ, 1, c_qd) ||
      !columns(ncol, "wext", 6, 1, c_we) || !columns(ncol, "wcon", 6, 1, c_wc)) {
    fprintf(stderr, "%s: needs the columns t, q0.., qdot0.., wext0..5, wcon0..5\n", argv[1]);
    return 1;
  }
  have_kin = columns(ncol, "p", 3, 1, c_p) && columns(ncol, "Q", 4, 1, c_Q) && columns(ncol, "J", 6, GACX_NQ, c_J) &&
             columns(ncol, "M", GACX_NQ, GACX_NQ, c_M) && columns(ncol, "g", GACX_NQ, 1, c_g);
  have_tau = columns(ncol, "tau", GACX_NQ, 1, c_tau);
#if !GACX_WITH_KINEMATICS
  if (!have_kin) { fprintf(stderr, "%s: this library has no kinematics: needs p, Q, J, M, g columns\n", argv[1]); return 1; }
#endif
  fprintf(out, "t,status,flags,phase,psi");
  for (i = 0; i < GACX_NQ; ++i) fprintf(out, ",tau%d", i);
  fprintf(out, "\n");
  memset(&x, 0, sizeof x);
  while (fgets(line, sizeof line, in)) {
    double tau_ref[GACX_NQ];
    if (split(line, fields, MAX_COLUMNS) < ncol) continue;
    x.t = strtod(fields[c_t], NULL);
    take(fields, c_q, GACX_NQ, x.q);
    take(fields, c_qd, GACX_NQ, x.qdot);
    take(fields, c_we, 6, x.wrench_ext);
    take(fields, c_wc, 6, x.wrench_contact);
    if (have_kin) {
      take(fields, c_p, 3, x.p);
      take(fields, c_Q, 4, x.Q);
      take(fields, c_J, 6 * GACX_NQ, &x.J[0][0]);
      take(fields, c_M, GACX_NQ * GACX_NQ, &x.M[0][0]);
      take(fields, c_g, GACX_NQ, x.g);
    }
    if (rows == 0) { /* phase 0 begins at the first row's tool pose */
      double anchor[7];
#if GACX_WITH_KINEMATICS
      gacx_kin kin;
      if (!have_kin && gacx_kinematics(x.q, &kin)) {
        memcpy(x.p, kin.p, sizeof x.p);
        memcpy(x.Q, kin.Q, sizeof x.Q);
      }
#endif
      memcpy(anchor, x.p, sizeof x.p);
      memcpy(anchor + 3, x.Q, sizeof x.Q);
      if (gacx_start_phase(&ctx, 0, anchor) != GACX_OK) { fprintf(stderr, "gacx_start_phase failed\n"); return 1; }
    }
#if GACX_WITH_KINEMATICS
    if (have_kin) gacx_step(&ctx, &x, &y);
    else gacx_step_q(&ctx, &x, &y);
#else
    gacx_step(&ctx, &x, &y);
#endif
    ++rows;
    switches += y.switched;
    if (y.status >= 0 && y.status < 5) ++status_count[y.status];
    fprintf(out, "%.17g,%d,%d,%d,%.17g", y.t, y.status, y.flags, y.phase, y.have_nearest ? y.psi : -1.0);
    for (i = 0; i < GACX_NQ; ++i) fprintf(out, ",%.17g", y.tau[i]);
    fprintf(out, "\n");
    if (have_tau) {
      take(fields, c_tau, GACX_NQ, tau_ref);
      for (i = 0; i < GACX_NQ; ++i) {
        double d = fabs(y.tau[i] - tau_ref[i]);
        if (!(d <= max_diff)) max_diff = d;
        if (fabs(tau_ref[i]) > max_tau) max_tau = fabs(tau_ref[i]);
      }
    }
  }
  fclose(in);
  if (out != stdout) fclose(out);
  fprintf(stderr, "%d rows, %d phase switches, statuses ok %d / stopped %d / bad input %d\n", rows, switches,
          status_count[0], status_count[1], status_count[2]);
  if (have_tau) fprintf(stderr, "max |tau - tau(csv)| = %.3g Nm (largest |tau(csv)| %.3g Nm)\n", max_diff, max_tau);
  return 0;
}
