/* One control period of gac's simulated plant in one call: the C twin of the
 * Python steps of gac_cli.sim.plant.Plant.step (substeps = 1).
 *
 * Structural speed-up, not different physics: the Python plant spends about
 * two thirds of a step in the glue around MuJoCo (clipping, applying the
 * wrench at the tool, reading the tool state, the limit counts). This file
 * does the same operations, in the same order, on the same doubles, with the
 * same MuJoCo calls (mj_step2, mj_step1, mju_mat2Quat); tests compare both
 * plants bit for bit (tests/test_plant.py). Built by gac_cli/sim/native.py
 * against the headers and library of the installed MuJoCo wheel, with
 * -ffp-contract=off (no fused multiply-adds, as in Python).
 *
 * Conventions as in plant.py: wrenches [f; m] in world coordinates acting ON
 * the robot, the moment about the tool point; the quaternion w, x, y, z.
 *
 * gac_plant_lowpass is the plant's torque low-pass (the torque-filter fault:
 * libfranka's franka::lowpassFilter), which acts on each command before the
 * delay queue (plant.py), so it is a call of its own.
 */
#include <math.h>
#include <mujoco/mujoco.h>

#define GAC_PLANT_MAX_NQ 32 /* joints the fixed-size buffers hold (the LWR4+ has 7) */

/* return bits of gac_plant_step */
#define GAC_PLANT_SATURATED 1         /* a torque was clipped to tau_max */
#define GAC_PLANT_OVER_SPEED 2        /* after the step a joint speed is above qdot_max */
#define GAC_PLANT_PAST_LIMIT 4        /* after the step a joint is past a position limit (excess > 0) */
#define GAC_PLANT_TORQUE_NOT_FINITE 8 /* nothing was done: a torque is NaN or inf */
#define GAC_PLANT_STATE_NOT_FINITE 16 /* after the step a joint speed is NaN or inf */

typedef struct {
  const mjModel* m;                 /* the plant's model and data (owned by the Python Plant) */
  mjData* d;
  int nq, site, body, sensor;       /* joints; tool site; its body; first of the 12 sensor numbers */
  double tau_max[GAC_PLANT_MAX_NQ]; /* torque limits, Nm */
  double qdot_max[GAC_PLANT_MAX_NQ];/* speed limits, rad/s */
  double q_lo[GAC_PLANT_MAX_NQ];    /* position ranges, rad */
  double q_hi[GAC_PLANT_MAX_NQ];
  double tau[GAC_PLANT_MAX_NQ];     /* in: the torque acting in this period; out: clipped */
  double w_op[6];                   /* in: the hand's wrench at the tool */
  double w_env[6];                  /* in: the environment's wrench at the tool (of the state before the step) */
  double out[2 * GAC_PLANT_MAX_NQ + 13]; /* out: q, qdot (nq each), tool p (3), Q (4), [v; omega] (6) */
  double excess;                    /* out: the largest distance past a position limit, rad (<= 0: none) */
  double lp_a, lp_b;                /* the torque low-pass: y = lp_a x + lp_b y_prev (lp_b = 1 - lp_a) */
  double lp_y[GAC_PLANT_MAX_NQ];    /* its state: the last filtered command, Nm */
} gac_plant;

int gac_plant_version(void) { return mjVERSION_HEADER; }

int gac_plant_size(void) { return (int)sizeof(gac_plant); }

/* libfranka's low-pass on the commanded torque, in place on s->tau (Plant._low_pass):
 * y_k = a x_k + (1 - a) y_(k-1), as franka::lowpassFilter computes it (gain * y + (1 - gain) * y_last) */
void gac_plant_lowpass(gac_plant* s) {
  int i;
  for (i = 0; i < s->nq; ++i) {
    s->lp_y[i] = s->lp_a * s->tau[i] + s->lp_b * s->lp_y[i];
    s->tau[i] = s->lp_y[i];
  }
}

int gac_plant_step(gac_plant* s) {
  const mjModel* m = s->m;
  mjData* d = s->d;
  const double* sd = d->sensordata + s->sensor;
  double* xfrc = d->xfrc_applied + 6 * s->body;
  double* out = s->out;
  int i, n = s->nq, flags = 0;

  /* the torque: clipped to the limits (Plant._clip_torque) */
  for (i = 0; i < n; ++i)
    if (!isfinite(s->tau[i])) return GAC_PLANT_TORQUE_NOT_FINITE;
  for (i = 0; i < n; ++i) {
    if (fabs(s->tau[i]) > s->tau_max[i]) {
      s->tau[i] = s->tau[i] > 0.0 ? s->tau_max[i] : -s->tau_max[i];
      flags |= GAC_PLANT_SATURATED;
    }
    d->ctrl[i] = s->tau[i];
  }

  /* the hand's and the environment's wrench at the tool point, moved to the last link's CoM where
   * xfrc_applied acts: m_com = m + (p_tool - p_com) x f (Plant._apply_at_tool) */
  {
    double fx = s->w_op[0] + s->w_env[0], fy = s->w_op[1] + s->w_env[1], fz = s->w_op[2] + s->w_env[2];
    double mx = s->w_op[3] + s->w_env[3], my = s->w_op[4] + s->w_env[4], mz = s->w_op[5] + s->w_env[5];
    double rx = sd[0] - sd[3], ry = sd[1] - sd[4], rz = sd[2] - sd[5];
    xfrc[0] = fx;
    xfrc[1] = fy;
    xfrc[2] = fz;
    xfrc[3] = mx + ry * fz - rz * fy;
    xfrc[4] = my + rz * fx - rx * fz;
    xfrc[5] = mz + rx * fy - ry * fx;
  }

  /* one period (d held mj_step1 of the current state; afterwards it holds that of the new one) */
  mj_step2(m, d);
  mj_step1(m, d);

  /* the new state (Plant._tool_state) and the limit counts (Plant._count_limits) */
  for (i = 0; i < n; ++i) {
    double q = d->qpos[i], v = d->qvel[i];
    double e = s->q_lo[i] - q;             /* max(lo - q, q - hi), as Python's max() */
    if (q - s->q_hi[i] > e) e = q - s->q_hi[i];
    if (!isfinite(v)) return flags | GAC_PLANT_STATE_NOT_FINITE;
    if (!(fabs(v) <= s->qdot_max[i])) flags |= GAC_PLANT_OVER_SPEED;
    if (i == 0 || e > s->excess) s->excess = e;
    out[i] = q;
    out[n + i] = v;
  }
  if (s->excess > 0.0) flags |= GAC_PLANT_PAST_LIMIT;
  for (i = 0; i < 3; ++i) out[2 * n + i] = sd[i];
  mju_mat2Quat(out + 2 * n + 3, d->site_xmat + 9 * s->site);
  for (i = 0; i < 6; ++i) out[2 * n + 7 + i] = sd[6 + i];
  return flags;
}
