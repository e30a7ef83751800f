/* The simulated person's per-cycle arm in C: the C twin of what the Python operator models of
 * gac_cli/sim/human/ do at every call of wrench(), for both models (compliant.py, corrective.py).
 *
 * Split (docs/operator.md, "The operator's cycle in C"): what a person DECIDES -- re-plans, cue
 * updates, the done/give-up judgement, the perceived path of a new segment, the tremor's random
 * blocks -- stays in Python (the reference models themselves run it); what their ARM does every
 * cycle is here: the delayed lag verdict, the minimum-jerk progress, the interpolation of the
 * perceived path's table, the aim's and the motor noise's sub-movements (sampled every 10 calls),
 * the visual correction's delayed integrator and its anti-windup, the tremor's look-up, the hand's
 * saturated spring-damper on the tool's present state, the record of what the hand felt, and the
 * screen's display delay.
 *
 * gac_operator_cycle() does the same operations, in the same order, on the same doubles as the
 * Python floats code (libm's sqrt, sin, cos, atan2 are what Python's math module calls; built
 * with -ffp-contract=off by gac_cli/codegen.py: no fused multiply-adds), so the wrenches agree
 * bit for bit (tests/test_operator_native.py). It returns event bits: PRE events (nothing was
 * done: run the decision, then call again with the same inputs) and POST events (the wrench is
 * valid: run the decision before the next cycle). The struct's inputs of the last call (t_in,
 * p_in, q_in, v_in, seen_p, seen_q) are what a decision reads.
 *
 * Conventions as in gac_cli/sim/human: SI, world frame, quaternions w, x, y, z, velocity [v; omega].
 */
#include <math.h>
#include <stddef.h>
#include <string.h>

#define GAC_OP_COMPLIANT 0
#define GAC_OP_CORRECTIVE 1
#define GAC_OP_SLOW_CALLS 10 /* corrective.SLOW_CALLS = correction.UPDATE_CALLS */
#define GAC_OP_ROW 30        /* one row of the interval: wrench, error seen, error, c + n, velocity */
#define GAC_OP_TREMOR_ROW 7  /* one tremor step: position offset (3), exp(rotation offset) (4) */
#define GAC_OP_CELL 20       /* one path cell: p, dp, q, dq (14, perception.py), travel p, r (6) */

/* PRE events: nothing was done, the wrench is not set; run the decision, then call again */
#define GAC_OP_REPLAN 1          /* corrective: a re-plan is due (t >= next_replan) */
#define GAC_OP_TREMOR_STARVED 2  /* the clock jumped past the tremor blocks held: advance the tremor in Python */
#define GAC_OP_NO_SEGMENT 4      /* error: no segment started */
#define GAC_OP_BAD_TIME 8        /* error: the time is not finite */
#define GAC_OP_INTERVAL_OVERFLOW 512 /* corrective: the interval's record is still full: take its rows first */
/* POST events: the wrench is valid; run the decision before the next cycle */
#define GAC_OP_JUDGE 16          /* corrective: the progress judgement (done / give up) is due */
#define GAC_OP_TREMOR 32         /* the next tremor block became the current one: hand over a new next block */
#define GAC_OP_INTERVAL_FULL 64  /* corrective: the interval's record is full: take its rows */
#define GAC_OP_PLAN_ENDED 128    /* information: the plan reached u = 1 at this cycle */
#define GAC_OP_ABANDONED 256     /* corrective: the person has given up; the wrench is zero */
#define GAC_OP_PRE \
  (GAC_OP_REPLAN | GAC_OP_TREMOR_STARVED | GAC_OP_NO_SEGMENT | GAC_OP_BAD_TIME | GAC_OP_INTERVAL_OVERFLOW)

typedef struct {
  /* ---- configuration (set once) */
  int model;            /* GAC_OP_COMPLIANT or GAC_OP_CORRECTIVE */
  int n_cells;          /* cells of the perceived path's table (perception.GRID_N - 1) */
  double dt;            /* call period [s] */
  double kt, bt, kr, br, f_lim, t_lim; /* hand.HandImpedance */
  double wait_p, wait_r;               /* the along-track lag at which progress pauses [m, rad] */
  int has_viewing;      /* a screen (viewing.ScreenViewing): the display delay and the mapping */
  int has_mapping;      /* the screen's hand-picture rotation (viewing.ScreenViewing.mapping is not None) */
  double mapping[9];    /* its matrix, row by row */
  int disp_latency, disp_period, disp_size; /* viewing.DisplayDelay, in calls; size = latency + period */
  long long disp_i;     /* its call counter (-1 before the first) */
  double* disp_buf;     /* disp_size x 7: the poses of the last calls, a ring */
  /* ---- the segment (set by start_segment) */
  int has_segment;
  int seg;              /* index of the segment (the verdicts' segment tags) */
  double* cells;        /* n_cells x GAC_OP_CELL */
  double duration, tau, u, t_prev; /* plan.VoluntaryProgress */
  int waiting;
  /* ---- the delayed verdict (plan.DelayedVerdict) */
  int v_n, v_i, v_filled;
  int* v_verdict;       /* v_n */
  int* v_seg;           /* v_n */
  int lagging;          /* corrective: the verdict formed at the last call */
  /* ---- the target: compliant, the hand target (no tremor) at u; corrective, the reference */
  double ref_p[3], ref_q[4], ref_travel[6];
  double intended_p[3], intended_q[4]; /* compliant: the target of the last call (before the mapping) */
  double hand_p[3], hand_q[4];         /* the hand with tremor at the last call (the spring's anchor) */
  long long calls;      /* cycles done (wrenches computed) */
  /* ---- tremor (tremor.ResonantTremor's look-up; Python computes the blocks) */
  int tremor_started;   /* ResonantTremor._t is not None */
  double tremor_t;      /* time of the current step */
  long long tremor_i;   /* index of the current step in the current block */
  long long max_steps;  /* tremor.MAX_STEPS_PER_CALL */
  int tremor_n_cur, tremor_n_next; /* steps in the current block, in the next (0: not handed over yet) */
  int tremor_skip;      /* Python advanced the tremor to t_in already (after GAC_OP_TREMOR_STARVED) */
  double* tremor_cur;   /* tremor_n_cur x GAC_OP_TREMOR_ROW */
  double* tremor_next;
  /* ---- corrective: the visual correction (correction.VisualCorrection) */
  double c_p[3], c_r[3];
  double gain_p[9], gain_r[9];
  double reach_p, reach_r;
  int ring_n, ring_i;
  double* ring;         /* ring_n x 6: the errors seen, one every 10 calls */
  /* ---- corrective: the slow signals (aim, motor noise: replan.SubMovement, sampled every 10 calls) */
  int slow_left;
  long long tick;
  double aim_start[6], aim_end[6], aim_t0, aim_dur;
  double noise_start[6], noise_end[6], noise_t0, noise_dur;
  double aim_p[3], aim_q[4], noise_now[6];
  int eq_dirty;         /* the equilibrium's rotation must be rebuilt (c or the noise changed) */
  double eq_q[4], cn[6];
  double e[6], e_seen[6];
  /* ---- corrective: what the hand felt since the last re-plan (cues.Interval), one row every 10 calls */
  int int_n, int_cap;
  double* int_rows;     /* int_cap x GAC_OP_ROW */
  /* ---- corrective: the decisions' state the cycle reads (written by Python) */
  double next_replan, next_judge;
  int done, abandoned, touching, touched;
  double last_t;
  int has_done_since;   /* ProgressWatch.done_since is not None */
  double done_since;    /* when the current done state began [s] */
  double look_s;        /* replan_interval_s: how long a person believes they are done before saying so */
  /* ---- the inputs of the last call, and what the person saw */
  double t_in, p_in[3], q_in[4], v_in[6], seen_p[3], seen_q[4];
  double w_out[6];
} gac_operator;

int gac_operator_size(void) { return (int)sizeof(gac_operator); }

/* the offsets of the fields, in the order of the struct (the binding checks its own against them) */
#define GAC_OFF(f) offsetof(gac_operator, f)
static const size_t gac_operator_offsets[] = {
    GAC_OFF(model), GAC_OFF(n_cells), GAC_OFF(dt), GAC_OFF(kt), GAC_OFF(bt), GAC_OFF(kr), GAC_OFF(br),
    GAC_OFF(f_lim), GAC_OFF(t_lim), GAC_OFF(wait_p), GAC_OFF(wait_r), GAC_OFF(has_viewing),
    GAC_OFF(has_mapping), GAC_OFF(mapping), GAC_OFF(disp_latency), GAC_OFF(disp_period), GAC_OFF(disp_size),
    GAC_OFF(disp_i), GAC_OFF(disp_buf), GAC_OFF(has_segment), GAC_OFF(seg), GAC_OFF(cells), GAC_OFF(duration),
    GAC_OFF(tau), GAC_OFF(u), GAC_OFF(t_prev), GAC_OFF(waiting), GAC_OFF(v_n), GAC_OFF(v_i),
    GAC_OFF(v_filled), GAC_OFF(v_verdict), GAC_OFF(v_seg), GAC_OFF(lagging), GAC_OFF(ref_p), GAC_OFF(ref_q),
    GAC_OFF(ref_travel), GAC_OFF(intended_p), GAC_OFF(intended_q), GAC_OFF(hand_p), GAC_OFF(hand_q),
    GAC_OFF(calls), GAC_OFF(tremor_started), GAC_OFF(tremor_t), GAC_OFF(tremor_i), GAC_OFF(max_steps),
    GAC_OFF(tremor_n_cur), GAC_OFF(tremor_n_next), GAC_OFF(tremor_skip), GAC_OFF(tremor_cur),
    GAC_OFF(tremor_next), GAC_OFF(c_p), GAC_OFF(c_r), GAC_OFF(gain_p), GAC_OFF(gain_r), GAC_OFF(reach_p),
    GAC_OFF(reach_r), GAC_OFF(ring_n), GAC_OFF(ring_i), GAC_OFF(ring), GAC_OFF(slow_left), GAC_OFF(tick),
    GAC_OFF(aim_start), GAC_OFF(aim_end), GAC_OFF(aim_t0), GAC_OFF(aim_dur), GAC_OFF(noise_start),
    GAC_OFF(noise_end), GAC_OFF(noise_t0), GAC_OFF(noise_dur), GAC_OFF(aim_p), GAC_OFF(aim_q),
    GAC_OFF(noise_now), GAC_OFF(eq_dirty), GAC_OFF(eq_q), GAC_OFF(cn), GAC_OFF(e), GAC_OFF(e_seen),
    GAC_OFF(int_n), GAC_OFF(int_cap), GAC_OFF(int_rows), GAC_OFF(next_replan), GAC_OFF(next_judge),
    GAC_OFF(done), GAC_OFF(abandoned), GAC_OFF(touching), GAC_OFF(touched), GAC_OFF(last_t),
    GAC_OFF(has_done_since), GAC_OFF(done_since), GAC_OFF(look_s), GAC_OFF(t_in), GAC_OFF(p_in),
    GAC_OFF(q_in), GAC_OFF(v_in), GAC_OFF(seen_p), GAC_OFF(seen_q), GAC_OFF(w_out),
};

int gac_operator_fields(void) { return (int)(sizeof(gac_operator_offsets) / sizeof(gac_operator_offsets[0])); }

long long gac_operator_offset(int i) { return (long long)gac_operator_offsets[i]; }

/* ------------------------------------------------------------------ rotations.py, on doubles */

static void qmul(const double* a, const double* b, double* out) {
  double aw = a[0], ax = a[1], ay = a[2], az = a[3];
  double bw = b[0], bx = b[1], by = b[2], bz = b[3];
  out[0] = aw * bw - ax * bx - ay * by - az * bz;
  out[1] = aw * bx + ax * bw + ay * bz - az * by;
  out[2] = aw * by + ay * bw + az * bx - ax * bz;
  out[3] = aw * bz + az * bw + ax * by - ay * bx;
}

static void rotvec_between(const double* a, const double* b, double* out) {
  double aw = a[0], ax = a[1], ay = a[2], az = a[3];
  double bw = b[0], bx = b[1], by = b[2], bz = b[3];
  double w = aw * bw + ax * bx + ay * by + az * bz;
  double x = -aw * bx + bw * ax - (ay * bz - az * by);
  double y = -aw * by + bw * ay - (az * bx - ax * bz);
  double z = -aw * bz + bw * az - (ax * by - ay * bx);
  double s, k;
  if (w < 0) {
    w = -w;
    x = -x;
    y = -y;
    z = -z;
  }
  s = sqrt(x * x + y * y + z * z);
  k = s < 1e-12 ? 2.0 : 2.0 * atan2(s, w) / s;
  out[0] = k * x;
  out[1] = k * y;
  out[2] = k * z;
}

static void exp_rotvec(const double* r, double* out) {
  double x = r[0], y = r[1], z = r[2];
  double a = sqrt(x * x + y * y + z * z), k;
  if (a < 1e-12) {
    out[0] = 1.0;
    out[1] = 0.5 * x;
    out[2] = 0.5 * y;
    out[3] = 0.5 * z;
    return;
  }
  k = sin(0.5 * a) / a;
  out[0] = cos(0.5 * a);
  out[1] = k * x;
  out[2] = k * y;
  out[3] = k * z;
}

/* viewing.apply: m x, m given row by row */
static void apply3(const double* m, const double* x, double* out) {
  double x0 = x[0], x1 = x[1], x2 = x[2];
  out[0] = m[0] * x0 + m[1] * x1 + m[2] * x2;
  out[1] = m[3] * x0 + m[4] * x1 + m[5] * x2;
  out[2] = m[6] * x0 + m[7] * x1 + m[8] * x2;
}

/* ------------------------------------------------------------------ plan.py, perception.py */

static double minimum_jerk(double s) {
  if (s <= 0.0) return 0.0;
  if (s >= 1.0) return 1.0;
  return s * s * s * (10.0 + s * (-15.0 + 6.0 * s));
}

/* PerceivedPath.at: the pose at u, linear in the cell (Q renormalised), and the cell's directions of travel */
static void path_at(const gac_operator* op, double u, double* p, double* q, const double** travel) {
  double s = u * (double)op->n_cells;
  int i = s < (double)op->n_cells ? (int)s : op->n_cells - 1;
  double f = s - (double)i;
  const double* c = op->cells + (size_t)i * GAC_OP_CELL;
  double w = c[6] + f * c[10], x = c[7] + f * c[11], y = c[8] + f * c[12], z = c[9] + f * c[13];
  double n = 1.0 / sqrt(w * w + x * x + y * y + z * z);
  p[0] = c[0] + f * c[3];
  p[1] = c[1] + f * c[4];
  p[2] = c[2] + f * c[5];
  q[0] = w * n;
  q[1] = x * n;
  q[2] = y * n;
  q[3] = z * n;
  *travel = c + 14;
}

/* DelayedVerdict.deliver */
static int deliver(gac_operator* op, int verdict) {
  int oldest, i, n = op->v_n;
  if (!op->v_filled) {
    for (i = 0; i < n; ++i) {
      op->v_verdict[i] = verdict;
      op->v_seg[i] = op->seg;
    }
    op->v_filled = 1;
  }
  op->v_i = (op->v_i + 1) % n;
  op->v_verdict[op->v_i] = verdict;
  op->v_seg[op->v_i] = op->seg;
  oldest = (op->v_i + 1) % n;
  return op->v_seg[oldest] == op->seg ? op->v_verdict[oldest] : verdict;
}

/* VoluntaryProgress.step */
static double plan_step(gac_operator* op, double t, int lagging) {
  op->waiting = op->u < 1.0 && lagging;
  if (!op->waiting) op->tau += t - op->t_prev;
  op->t_prev = t;
  op->u = minimum_jerk(op->tau / op->duration);
  return op->u;
}

/* ------------------------------------------------------------------ tremor.py: the look-up */

/* whether ResonantTremor.at(t) can be served from the blocks held; *steps: the steps it advances */
static int tremor_ready(const gac_operator* op, double t, long long* steps) {
  double r;
  long long i;
  *steps = 0;
  if (!op->tremor_started || op->tremor_skip) return 1;
  r = nearbyint((t - op->tremor_t) / op->dt); /* Python's round(): to nearest, ties to even */
  if (!(r > 0.0)) return 1;
  if (r > 9.0e18) return 0;
  *steps = (long long)r;
  i = op->tremor_i + (*steps < op->max_steps ? *steps : op->max_steps);
  if (i < op->tremor_n_cur) return 1;
  i -= op->tremor_n_cur;
  return op->tremor_n_next > 0 && i < op->tremor_n_next;
}

/* ResonantTremor.at(t), once tremor_ready() said yes: the step's row; *events |= GAC_OP_TREMOR on a block change */
static const double* tremor_at(gac_operator* op, double t, long long steps, int* events) {
  if (!op->tremor_started) {
    op->tremor_started = 1;
    op->tremor_t = t;
  } else if (steps > 0) {
    op->tremor_t += (double)steps * op->dt;
    op->tremor_i += steps < op->max_steps ? steps : op->max_steps;
    if (op->tremor_i >= op->tremor_n_cur) {
      double* done = op->tremor_cur;
      op->tremor_i -= op->tremor_n_cur;
      op->tremor_cur = op->tremor_next;
      op->tremor_n_cur = op->tremor_n_next;
      op->tremor_next = done;
      op->tremor_n_next = 0;
      *events |= GAC_OP_TREMOR;
    }
  }
  return op->tremor_cur + (size_t)op->tremor_i * GAC_OP_TREMOR_ROW;
}

/* ------------------------------------------------------------------ viewing.DisplayDelay.seen */

static void display_seen(gac_operator* op, const double* p, const double* q) {
  long long i, j, n = op->disp_size;
  double* slot;
  const double* shown;
  op->disp_i += 1;
  i = op->disp_i;
  slot = op->disp_buf + (size_t)(i % n) * 7;
  memcpy(slot, p, 3 * sizeof(double));
  memcpy(slot + 3, q, 4 * sizeof(double));
  /* Python's floor division: i - latency >= 0 here */
  j = i >= op->disp_latency ? ((i - op->disp_latency) / op->disp_period) * op->disp_period : 0;
  shown = op->disp_buf + (size_t)(j % n) * 7;
  memcpy(op->seen_p, shown, 3 * sizeof(double));
  memcpy(op->seen_q, shown + 3, 4 * sizeof(double));
}

/* ------------------------------------------------------------------ hand.py */

static void saturate(double x, double y, double z, double limit, double* out) {
  double n = sqrt(x * x + y * y + z * z);
  if (n > limit) {
    double k = limit / n;
    out[0] = x * k;
    out[1] = y * k;
    out[2] = z * k;
    return;
  }
  out[0] = x;
  out[1] = y;
  out[2] = z;
}

static void hand_wrench(const gac_operator* op, const double* hand_p, const double* hand_q, const double* p,
                        const double* q, const double* v, double* w) {
  double kt = op->kt, bt = op->bt, kr = op->kr, br = op->br, r[3];
  rotvec_between(hand_q, q, r);
  saturate(kt * (hand_p[0] - p[0]) - bt * v[0], kt * (hand_p[1] - p[1]) - bt * v[1],
           kt * (hand_p[2] - p[2]) - bt * v[2], op->f_lim, w);
  saturate(kr * r[0] - br * v[3], kr * r[1] - br * v[4], kr * r[2] - br * v[5], op->t_lim, w + 3);
}

/* ------------------------------------------------------------------ the compliant model's call */

static int compliant_cycle(gac_operator* op, double t, const double* p, const double* q, const double* v, double* w,
                           long long steps) {
  int events = 0, lag;
  const double *sp = p, *sq = q, *travel, *tr;
  double u, tp[3], tq[4], r[3], d[3], dq[4];
  /* 1. delayed perception: the tool now (as the display shows it) against the hand target of now */
  if (op->has_viewing) {
    display_seen(op, p, q);
    sp = op->seen_p;
    sq = op->seen_q;
  } else {
    memcpy(op->seen_p, p, 3 * sizeof(double));
    memcpy(op->seen_q, q, 4 * sizeof(double));
  }
  {
    const double* h = op->ref_p;
    const double* a = op->ref_travel;
    if ((h[0] - sp[0]) * a[0] + (h[1] - sp[1]) * a[1] + (h[2] - sp[2]) * a[2] > op->wait_p) {
      lag = 1;
    } else {
      rotvec_between(op->ref_q, sq, r);
      lag = r[0] * a[3] + r[1] * a[4] + r[2] * a[5] > op->wait_r;
    }
  }
  lag = deliver(op, lag);
  /* 2. voluntary progress */
  {
    int before = op->u >= 1.0;
    u = plan_step(op, t, lag);
    if (!before && u >= 1.0) events |= GAC_OP_PLAN_ENDED;
  }
  /* 3. hand target: the perceived path at u */
  path_at(op, u, op->ref_p, op->ref_q, &travel);
  memcpy(op->ref_travel, travel, 6 * sizeof(double));
  memcpy(op->intended_p, op->ref_p, 3 * sizeof(double));
  memcpy(op->intended_q, op->ref_q, 4 * sizeof(double));
  memcpy(tp, op->ref_p, 3 * sizeof(double));
  memcpy(tq, op->ref_q, 4 * sizeof(double));
  if (op->has_viewing && op->has_mapping) { /* ScreenViewing.map_motion */
    double m[3] = {tp[0] - p[0], tp[1] - p[1], tp[2] - p[2]}, e[4];
    apply3(op->mapping, m, d);
    rotvec_between(tq, q, r);
    apply3(op->mapping, r, m);
    tp[0] = p[0] + d[0];
    tp[1] = p[1] + d[1];
    tp[2] = p[2] + d[2];
    exp_rotvec(m, e);
    qmul(e, q, dq);
    memcpy(tq, dq, 4 * sizeof(double));
  }
  /* 4. tremor */
  tr = tremor_at(op, t, steps, &events);
  op->hand_p[0] = tp[0] + tr[0];
  op->hand_p[1] = tp[1] + tr[1];
  op->hand_p[2] = tp[2] + tr[2];
  qmul(tr + 3, tq, op->hand_q);
  /* 5. impedance on the tool's present state, saturated */
  hand_wrench(op, op->hand_p, op->hand_q, p, q, v, w);
  return events;
}

/* ------------------------------------------------------------------ the corrective model's call */

/* correction.beyond_tolerance */
static void beyond_tolerance(const double* x, const double* axis, double tolerance, double* out) {
  double a = x[0] * axis[0] + x[1] * axis[1] + x[2] * axis[2];
  double kept = a > tolerance ? a - tolerance : (a < -tolerance ? a + tolerance : 0.0);
  double d = kept - a;
  out[0] = x[0] + d * axis[0];
  out[1] = x[1] + d * axis[1];
  out[2] = x[2] + d * axis[2];
}

/* correction.clamp_reach: returns whether c changed */
static int clamp_reach(const double* e, double* c, double reach) {
  double sx = e[0] + c[0], sy = e[1] + c[1], sz = e[2] + c[2];
  double n2 = sx * sx + sy * sy + sz * sz, k;
  if (n2 <= reach * reach) return 0;
  k = reach / sqrt(n2);
  c[0] = sx * k - e[0];
  c[1] = sy * k - e[1];
  c[2] = sz * k - e[2];
  return 1;
}

/* correction._add_product: c + dt G d */
static void add_product(double* c, const double* g, const double* d, double dt) {
  double x = d[0] * dt, y = d[1] * dt, z = d[2] * dt;
  double c0 = c[0] + g[0] * x + g[1] * y + g[2] * z;
  double c1 = c[1] + g[3] * x + g[4] * y + g[5] * z;
  double c2 = c[2] + g[6] * x + g[7] * y + g[8] * z;
  c[0] = c0;
  c[1] = c1;
  c[2] = c2;
}

/* replan.SubMovement.at */
static void submovement_at(const double* a, const double* b, double t0, double duration, double t, double* out) {
  double s = (t - t0) / duration, m;
  int i;
  if (s >= 1.0) {
    memcpy(out, b, 6 * sizeof(double));
    return;
  }
  m = minimum_jerk(s);
  for (i = 0; i < 6; ++i) out[i] = a[i] + m * (b[i] - a[i]);
}

/* CorrectiveOperator._refresh_slow */
static void refresh_slow(gac_operator* op, double t) {
  double a[6];
  submovement_at(op->aim_start, op->aim_end, op->aim_t0, op->aim_dur, t, a);
  op->aim_p[0] = a[0];
  op->aim_p[1] = a[1];
  op->aim_p[2] = a[2];
  exp_rotvec(a + 3, op->aim_q);
  submovement_at(op->noise_start, op->noise_end, op->noise_t0, op->noise_dur, t, op->noise_now);
  op->eq_dirty = 1;
  op->slow_left = GAC_OP_SLOW_CALLS;
}

static int corrective_cycle(gac_operator* op, double t, const double* p, const double* q, const double* v, double* w,
                            long long steps) {
  int events = 0, lag, moving, i;
  const double *sp = p, *sq = q, *travel, *tr, *n;
  static const double no_travel[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
  const double* used;
  double u, path_p[3], path_q[4], er[3], meant[6];
  double *ref_p = op->ref_p, *ref_q = op->ref_q, *e = op->e, *es = op->e_seen;
  op->last_t = t;
  if (op->has_viewing) { /* what the person sees of the tool: the display's picture of it */
    display_seen(op, p, q);
    sp = op->seen_p;
    sq = op->seen_q;
  } else {
    memcpy(op->seen_p, p, 3 * sizeof(double));
    memcpy(op->seen_q, q, 4 * sizeof(double));
  }
  /* (1. the re-plan ran in Python when due: GAC_OP_REPLAN) */
  if (op->slow_left <= 0) refresh_slow(op, t);
  op->slow_left -= 1;
  /* 2. delayed perception: the verdict made reaction_delay_s ago */
  lag = deliver(op, op->lagging);
  /* 3. voluntary progress */
  {
    int before = op->u >= 1.0;
    u = plan_step(op, t, lag);
    if (!before && u >= 1.0) events |= GAC_OP_PLAN_ENDED;
  }
  /* 4. reference: the perceived path at u, moved by the aim */
  path_at(op, u, path_p, path_q, &travel);
  ref_p[0] = path_p[0] + op->aim_p[0];
  ref_p[1] = path_p[1] + op->aim_p[1];
  ref_p[2] = path_p[2] + op->aim_p[2];
  qmul(op->aim_q, path_q, ref_q);
  memcpy(op->ref_travel, travel, 6 * sizeof(double));
  moving = u < 1.0 && !op->waiting;
  used = moving ? travel : no_travel;
  /* 5. the visible error, to the tool and to where it is seen */
  rotvec_between(ref_q, q, er);
  e[0] = ref_p[0] - p[0];
  e[1] = ref_p[1] - p[1];
  e[2] = ref_p[2] - p[2];
  e[3] = er[0];
  e[4] = er[1];
  e[5] = er[2];
  if (op->has_viewing) {
    rotvec_between(ref_q, sq, er);
    es[0] = ref_p[0] - sp[0];
    es[1] = ref_p[1] - sp[1];
    es[2] = ref_p[2] - sp[2];
    es[3] = er[0];
    es[4] = er[1];
    es[5] = er[2];
  } else {
    memcpy(es, e, 6 * sizeof(double));
  }
  /* 6. the correction: the delayed error sampled every 10 calls; anti-windup at every call */
  if (op->tick % GAC_OP_SLOW_CALLS == 0) {
    const double* d;
    double h;
    if (op->done) {
      for (i = 0; i < 6; ++i) meant[i] = 0.0;
    } else if (!(used[0] != 0.0 || used[1] != 0.0 || used[2] != 0.0 || used[3] != 0.0 || used[4] != 0.0 ||
                 used[5] != 0.0)) {
      memcpy(meant, es, 6 * sizeof(double));
    } else {
      beyond_tolerance(es, used, op->wait_p, meant);
      beyond_tolerance(es + 3, used + 3, op->wait_r, meant + 3);
    }
    if (op->has_viewing && op->has_mapping) { /* ScreenViewing.map_error */
      double m[6];
      apply3(op->mapping, meant, m);
      apply3(op->mapping, meant + 3, m + 3);
      memcpy(meant, m, sizeof m);
    }
    /* VisualCorrection.sample */
    op->ring_i = (op->ring_i + 1) % op->ring_n;
    memcpy(op->ring + (size_t)op->ring_i * 6, meant, 6 * sizeof(double));
    d = op->ring + (size_t)((op->ring_i + 1) % op->ring_n) * 6;
    h = op->dt * GAC_OP_SLOW_CALLS;
    add_product(op->c_p, op->gain_p, d, h);
    add_product(op->c_r, op->gain_r, d + 3, h);
    op->eq_dirty = 1;
  }
  if (clamp_reach(e, op->c_p, op->reach_p)) op->eq_dirty = 1;
  if (clamp_reach(e + 3, op->c_r, op->reach_r)) op->eq_dirty = 1;
  /* 7. motor noise and tremor displace the equilibrium point */
  n = op->noise_now;
  op->tick += 1;
  tr = tremor_at(op, t, steps, &events);
  op->hand_p[0] = ref_p[0] + op->c_p[0] + n[0] + tr[0];
  op->hand_p[1] = ref_p[1] + op->c_p[1] + n[1] + tr[1];
  op->hand_p[2] = ref_p[2] + op->c_p[2] + n[2] + tr[2];
  if (op->eq_dirty) {
    double cr[3] = {op->c_r[0] + n[3], op->c_r[1] + n[4], op->c_r[2] + n[5]};
    exp_rotvec(cr, op->eq_q);
    op->cn[0] = op->c_p[0] + n[0];
    op->cn[1] = op->c_p[1] + n[1];
    op->cn[2] = op->c_p[2] + n[2];
    op->cn[3] = cr[0];
    op->cn[4] = cr[1];
    op->cn[5] = cr[2];
    op->eq_dirty = 0;
  }
  {
    double eq_ref[4];
    qmul(op->eq_q, ref_q, eq_ref);
    qmul(tr + 3, eq_ref, op->hand_q);
  }
  /* 8. the arm's spring-damper on the tool's present state, saturated at the maximal force and torque */
  hand_wrench(op, op->hand_p, op->hand_q, p, q, v, w);
  if (op->tick % GAC_OP_SLOW_CALLS == 1) { /* what was felt and seen, every 10 calls */
    double* row = op->int_rows + (size_t)op->int_n * GAC_OP_ROW;
    memcpy(row, w, 6 * sizeof(double));
    memcpy(row + 6, es, 6 * sizeof(double));
    memcpy(row + 12, e, 6 * sizeof(double));
    memcpy(row + 18, op->cn, 6 * sizeof(double));
    memcpy(row + 24, v, 6 * sizeof(double));
    op->int_n += 1;
    if (op->int_n >= op->int_cap) events |= GAC_OP_INTERVAL_FULL;
  }
  /* the lag verdict of this call, delivered reaction_delay_s later */
  op->lagging = es[0] * travel[0] + es[1] * travel[1] + es[2] * travel[2] > op->wait_p ||
                es[3] * travel[3] + es[4] * travel[4] + es[5] * travel[5] > op->wait_r;
  /* 9. progress toward the goal, judged every 10 ms (in Python) */
  if (t >= op->next_judge) events |= GAC_OP_JUDGE;
  return events;
}

/* ------------------------------------------------------------------ the entry point */

/* One call of the person's wrench() at time t, the tool at (p, Q) moving at v = [v; omega]: the hand's
 * wrench [f; m] in wrench (6). Returns the event bits above; with a PRE bit nothing was done. */
int gac_operator_cycle(gac_operator* op, double t, const double p[3], const double Q[4], const double v[6],
                       double wrench[6]) {
  int i, events;
  long long steps;
  op->t_in = t;
  if (op->p_in != p) memcpy(op->p_in, p, 3 * sizeof(double));
  if (op->q_in != Q) memcpy(op->q_in, Q, 4 * sizeof(double));
  if (op->v_in != v) memcpy(op->v_in, v, 6 * sizeof(double));
  if (!op->has_segment) return GAC_OP_NO_SEGMENT;
  if (!isfinite(t)) return GAC_OP_BAD_TIME;
  if (op->model == GAC_OP_CORRECTIVE) {
    if (op->abandoned) { /* the person has let go */
      for (i = 0; i < 6; ++i) wrench[i] = 0.0;
      return GAC_OP_ABANDONED;
    }
    if (t >= op->next_replan) return GAC_OP_REPLAN;
    if (op->int_n >= op->int_cap) return GAC_OP_INTERVAL_OVERFLOW;
  }
  if (!tremor_ready(op, t, &steps)) return GAC_OP_TREMOR_STARVED;
  if (op->model == GAC_OP_CORRECTIVE)
    events = corrective_cycle(op, t, p, Q, v, wrench, steps);
  else
    events = compliant_cycle(op, t, p, Q, v, wrench, steps);
  op->tremor_skip = 0;
  op->calls += 1;
  return events;
}

/* CorrectiveOperator.declared_done: the person says they are done (believed so for one of their looks) */
int gac_operator_declared_done(const gac_operator* op) {
  return op->has_done_since && op->done && op->last_t - op->done_since >= op->look_s;
}

/* The same on the struct's own inputs (p_in, q_in, v_in) and output (w_out): what the ctypes binding calls. */
int gac_operator_step(gac_operator* op, double t) {
  return gac_operator_cycle(op, t, op->p_in, op->q_in, op->v_in, op->w_out);
}

/* tremor.ResonantTremor._next_block's recursion: x_k = a1 x_{k-1} + a2 x_{k-2} + e_k for the six axes over n
 * steps of drive (n x 6, row by row: the normals times sigma); x1, x2 (6 each): (x_k, x_{k-1}) before and after;
 * cols (6 x n): x_k per axis (the Python lists' columns). The random draws and exp(rotation) stay in numpy. */
void gac_tremor_block(double a1, double a2, double* x1, double* x2, const double* drive, int n, double* cols) {
  int j, k;
  for (j = 0; j < 6; ++j) {
    double y1 = x1[j], y2 = x2[j];
    double* col = cols + (size_t)j * n;
    for (k = 0; k < n; ++k) {
      double y = a1 * y1 + a2 * y2 + drive[(size_t)k * 6 + j];
      y2 = y1;
      y1 = y;
      col[k] = y;
    }
    x1[j] = y1;
    x2[j] = y2;
  }
}
