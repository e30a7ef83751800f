/* A guided run's cycles in C: the exported controller, the person's arm, the plant, the log (fast_loop.py).
 *
 * gac_loop_run does, cycle after cycle, what GuidedRun.step (run.py) does in the configuration it is built
 * for (the controller is a task's exported library, the operator's cycle is operator_cycle.c, the plant's
 * step is plant_step.c, the world is the controller's model, no sensor faults, no disturbances, the built-in
 * log only): the same calls on the same doubles in the same order, so that the log equals the Python loop's
 * bit for bit. It returns to Python at every event the cycle cannot decide on its own:
 *
 *   GAC_LOOP_CONTROLLER_PHASE  the library's phase is not the one the run expects (CController._check_switch)
 *   GAC_LOOP_OPERATOR          the person's cycle asks for a decision (NativeCompliantOperator.decide)
 *   GAC_LOOP_SWITCH            the phase's switch holds: the next phase begins (GuidedRun._begin_phase)
 *   GAC_LOOP_PROGRESS          a progress report is due
 *   GAC_LOOP_LOG_FULL          the log's arrays are full
 *   GAC_LOOP_END_*             the run has ended (completed, declared done, time limit, abandoned, diverged)
 *
 * and continues from where it stopped when it is called again (the stage of the cycle is in the struct).
 * The parts are reached through function pointers and field addresses set by fast_loop.py, so this file
 * knows none of their structs. Time is measured per part with CLOCK_MONOTONIC (the run's timing).
 */
#include <math.h>
#include <string.h>
#include <time.h>

#define GAC_LOOP_MAX_NQ 32
#define GAC_LOOP_MAX_M 16
#define GAC_LOOP_MAX_DELAY 64
#define GAC_LOOP_MAX_ENV 8
#define GAC_LOOP_MAX_WINDOW 4096

/* return codes */
#define GAC_LOOP_CONTROLLER_PHASE 1
#define GAC_LOOP_OPERATOR 2
#define GAC_LOOP_SWITCH 3
#define GAC_LOOP_PROGRESS 4
#define GAC_LOOP_LOG_FULL 5
#define GAC_LOOP_END_COMPLETED 10
#define GAC_LOOP_END_DECLARED 11
#define GAC_LOOP_END_TIME 12
#define GAC_LOOP_END_ABANDONED 13
#define GAC_LOOP_END_TORQUE 14 /* diverged: a non-finite commanded torque reached the plant */
#define GAC_LOOP_END_STATE 15  /* diverged: the plant's state is no longer finite */

/* the stages of a cycle a call resumes at */
#define STAGE_CONTROLLER 0
#define STAGE_AFTER_CONTROLLER 1
#define STAGE_OPERATOR 2
#define STAGE_AFTER_OPERATOR 3
#define STAGE_END_OF_CYCLE 4

/* plant_step.c's return bits */
#define PLANT_SATURATED 1
#define PLANT_OVER_SPEED 2
#define PLANT_PAST_LIMIT 4
#define PLANT_TORQUE_NOT_FINITE 8
#define PLANT_STATE_NOT_FINITE 16

/* operator_cycle.c's information bits the loop handles itself */
#define OP_PLAN_ENDED 128
#define OP_ABANDONED 256


#define ENV_SPHERE 1
#define ENV_PLANE 2

typedef int (*gac_ctrl_step_fn)(void* ctx, void* in, void* out);
typedef int (*gac_kin_fn)(const double* q, double* kin);
typedef int (*gac_plant_step_fn)(void* plant);
typedef void (*gac_plant_lowpass_fn)(void* plant);
typedef int (*gac_op_cycle_fn)(void* op, double t, const double* p, const double* Q, const double* v, double* w);
typedef int (*gac_track_fn)(void* tracker); /* newton.c's gac_track: one NearestPoseTracker.update */

typedef struct {
  int kind;          /* ENV_SPHERE, ENV_PLANE */
  double a[3];       /* sphere: centre; plane: a point on it */
  double n[3];       /* plane: the unit normal (out of the wall) */
  double radius;     /* sphere */
  double stiffness;  /* N/m */
  double damping;    /* plane: Ns/m */
} gac_env;

typedef struct {
  /* ---- sizes and constants (set once) */
  int nq, m_max, delay, n_env, window;
  int flag_torque; /* controllers/safety.py Flag.TORQUE: the controller limited the torque (the cycle saturated) */
  double dt, settle_time, settle_speed, settle_rate;
  long long n_max, progress_every;
  gac_env env[GAC_LOOP_MAX_ENV];
  /* ---- the controller: NAME_step_q and the fields of its input and output structs */
  gac_ctrl_step_fn ctrl_step;
  void *ctrl_ctx, *ctrl_in, *ctrl_out;
  gac_kin_fn kinematics;
  double *in_t, *in_q, *in_qdot, *in_wext, *in_wcon;
  int *out_ints; /* status, flags, phase, switched, have_pose, have_nearest, have_energy, iterations */
  double *out_tau_total, *out_sigma, *out_psi5; /* psi, position_error, angle_error, torque_demand, energy */
  double kin[7 + 6 * GAC_LOOP_MAX_NQ + GAC_LOOP_MAX_NQ * GAC_LOOP_MAX_NQ + GAC_LOOP_MAX_NQ];
  /* ---- the operator: gac_operator_cycle on its struct, and the struct's fields the run reads */
  gac_op_cycle_fn op_cycle;
  void* op;
  double* op_wrench; /* its w_out: where the cycle writes the hand's wrench */
  int *op_abandoned, *op_touching, *op_touched, *op_has_segment; /* op_touching 0: no sense_contact */
  double* op_u;
  int op_events;   /* out: the bits of the last cycle that returned GAC_LOOP_OPERATOR */
  /* the person's word (gac_operator_declared_done): they believe they are done (op_done) since op_done_since
   * (op_has_done_since) and say so once they have believed it for one look, op_look_s, at their last call */
  int *op_done, *op_has_done_since;
  double *op_done_since, *op_look_s, *op_last_t;
  /* ---- the world's nearest pose, when the controller's model is not the world's task (GuidedRun: the world
   * tracker, NearestPoseTracker._update_native on newton.c's gac_track) */
  int separate_world, m_world;
  gac_track_fn world_track;
  void* world_state;
  double *world_z, *world_out, *world_pe, *world_ang;
  double world_last_sigma[GAC_LOOP_MAX_M]; /* the last sigma* solved (what a failed update reports) */
  double w_sigma[GAC_LOOP_MAX_M], w_psi, w_pe, w_ang; /* this cycle's */
  long long world_calls, world_failures;
  /* ---- the plant: gac_plant_step on its struct, and the struct's fields */
  gac_plant_step_fn plant_step;
  gac_plant_lowpass_fn plant_lowpass; /* 0: no torque filter */
  void* plant;
  double *p_tau, *p_wop, *p_wenv, *p_out, *p_excess, *energy; /* energy: mjData.energy (kinetic = [1]) */
  double* sim_time; /* mjData.time */
  /* ---- the phase (set by Python at each phase's start) */
  int c_phase, expected, ctrl_cycles; /* the library's phase, the one it must enter (-1: none), its cycles */
  int ctrl_watch;                     /* 1: the library's phase has a contact switch, sensed on ctrl_obj */
  gac_env ctrl_obj;                   /* the object that contact sensor watches (the controller's own copy) */
  int phase, m, last_phase;
  int switch_kind, switch_index, switch_above, switch_object; /* 0 none, 1 sigma, 2 contact */
  double switch_threshold;
  double goal_p[3], goal_Q[4], tol_p, tol_a;
  /* ---- the loop's state */
  long long k;
  int stage, done, completed, has_settle, saturated_in;
  double settle_since;
  double q[GAC_LOOP_MAX_NQ], qdot[GAC_LOOP_MAX_NQ], p[3], Q[4], v[6], w_env[6], w_ext[6];
  double queue[GAC_LOOP_MAX_DELAY][GAC_LOOP_MAX_NQ];
  int queue_head;
  double ring_p[GAC_LOOP_MAX_WINDOW][3], ring_Q[GAC_LOOP_MAX_WINDOW][4];
  int ring_n, ring_head;
  /* ---- this cycle's values between stages */
  double tau_cmd[GAC_LOOP_MAX_NQ], tau_act[GAC_LOOP_MAX_NQ], w_op[6], storage;
  /* ---- the plant's counters (synced back to Plant) */
  long long steps, saturated_steps, velocity_limit_steps, position_limit_steps;
  double max_position_excess;
  /* ---- the log: arrays of the LogRecorder, rows [0, cap) */
  long long n, cap;
  double *log_t, *log_q, *log_qdot, *log_tau, *log_x, *log_v, *log_sigma, *log_psi, *log_pe, *log_ang;
  double *log_wop, *log_wenv, *log_storage, *log_demand, *log_work;
  signed char* log_phase;
  unsigned char* log_saturated;
  int* log_flags;
  double *log_msigma, *log_mpsi, *log_mpe, *log_mang; /* the controller's own (model_*), with a separate world */
  /* ---- seconds per part */
  double t_controller, t_operator, t_plant, t_world;
} gac_loop;

int gac_loop_size(void) { return (int)sizeof(gac_loop); }

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* One environment object's wrench on the tool at (p, v) (environment.py Sphere.wrench, Plane.wrench). */
static void env_wrench(const gac_env* e, const double p[3], const double v[6], double w[6]) {
  int i;
  for (i = 0; i < 6; ++i) w[i] = 0.0;
  if (e->kind == ENV_SPHERE) {
    double dx = p[0] - e->a[0], dy = p[1] - e->a[1], dz = p[2] - e->a[2];
    double dist = sqrt(dx * dx + dy * dy + dz * dz), k;
    if (!(1e-12 < dist && dist < e->radius)) return;
    k = e->stiffness * (e->radius - dist) / dist;
    w[0] = k * dx, w[1] = k * dy, w[2] = k * dz;
  } else if (e->kind == ENV_PLANE) {
    double depth = (e->a[0] - p[0]) * e->n[0] + (e->a[1] - p[1]) * e->n[1] + (e->a[2] - p[2]) * e->n[2];
    if (depth > 0.0) {
      double vn = v[0] * e->n[0] + v[1] * e->n[1] + v[2] * e->n[2];
      double fn = e->stiffness * depth - e->damping * vn;
      if (fn > 0.0) w[0] = fn * e->n[0], w[1] = fn * e->n[1], w[2] = fn * e->n[2];
    }
  }
}

/* The sum of the environment's wrenches, in the objects' order (Plant._environment_wrench). */
static void environment_wrench(const gac_loop* L, const double p[3], const double v[6], double w[6]) {
  double one[6];
  int i, j;
  for (i = 0; i < 6; ++i) w[i] = 0.0;
  for (j = 0; j < L->n_env; ++j) {
    env_wrench(&L->env[j], p, v, one);
    if (j == 0)
      memcpy(w, one, sizeof one);
    else
      for (i = 0; i < 6; ++i) w[i] = w[i] + one[i];
  }
}

/* The contact wrench the library's contact switch reads: the watched object at the library's own tool pose and
 * twist from the measured q, qdot (CController._contact), twist = J qdot summed in joint order. */
static void contact_wrench(gac_loop* L, const gac_env* e, double w[6]) {
  int i, j, nq = L->nq, ok = 1;
  double v[6], *J = L->kin + 7;
  for (i = 0; i < 6; ++i) w[i] = 0.0;
  for (j = 0; j < nq; ++j) ok = ok && isfinite(L->q[j]);
  if (!ok || !L->kinematics(L->q, L->kin)) return;
  ok = 1;
  for (j = 0; j < nq; ++j) ok = ok && isfinite(L->qdot[j]);
  for (i = 0; i < 6; ++i) {
    double s = 0.0;
    if (ok)
      for (j = 0; j < nq; ++j) s += J[i * nq + j] * L->qdot[j];
    v[i] = s;
  }
  env_wrench(e, L->kin, v, w);
}

/* math.dist / math.hypot / 2 acos |Q1.Q2| of run.py's goal and settle tests (on floats: the tests compare them
 * with tolerances, so only a value within round-off of its tolerance could come out otherwise) */
static double dist3(const double a[3], const double b[3]) {
  double x = a[0] - b[0], y = a[1] - b[1], z = a[2] - b[2];
  return sqrt(x * x + y * y + z * z);
}

static double angle_between(const double a[4], const double b[4]) {
  double d = fabs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]);
  return 2.0 * acos(d < 1.0 ? d : 1.0);
}

/* GuidedRun._still_on_average: the mean velocity over the settle window is below the thresholds. */
static int still_on_average(const gac_loop* L) {
  int first, last;
  double window;
  if (L->ring_n < L->window) return 0;
  first = L->ring_head, last = (L->ring_head + L->ring_n - 1) % L->window;
  window = (double)(L->ring_n - 1) * L->dt;
  return dist3(L->ring_p[first], L->ring_p[last]) < L->settle_speed * window &&
         angle_between(L->ring_Q[first], L->ring_Q[last]) < L->settle_rate * window;
}

/* GuidedRun._at_goal on the loop's current state. */
static int at_goal(const gac_loop* L) {
  if (dist3(L->p, L->goal_p) > L->tol_p) return 0;
  if (angle_between(L->Q, L->goal_Q) > L->tol_a) return 0;
  if (sqrt(L->v[0] * L->v[0] + L->v[1] * L->v[1] + L->v[2] * L->v[2]) < L->settle_speed &&
      sqrt(L->v[3] * L->v[3] + L->v[4] * L->v[4] + L->v[5] * L->v[5]) < L->settle_rate)
    return 1;
  return still_on_average(L);
}

/* The world's nearest pose at the cycle's tool pose (NearestPoseTracker._update_native, ._failure). */
static void world_update(gac_loop* L) {
  int i, m = L->m_world, status;
  memcpy(L->world_z + m, L->p, 3 * sizeof(double));
  memcpy(L->world_z + m + 3, L->Q, 4 * sizeof(double));
  status = L->world_track(L->world_state);
  L->world_calls += 1;
  if (status == 0 || status == 3) {
    for (i = 0; i < m; ++i) L->w_sigma[i] = L->world_last_sigma[i] = L->world_z[i];
    L->w_psi = L->world_out[0], L->w_pe = *L->world_pe, L->w_ang = *L->world_ang;
  } else {
    for (i = 0; i < m; ++i) L->w_sigma[i] = L->world_last_sigma[i];
    L->w_psi = L->w_pe = L->w_ang = NAN;
    L->world_failures += 1;
  }
}

/* One log row: the cycle that started at k from the state in L (before the plant step). */
static void log_row(gac_loop* L, int flags, int saturated) {
  long long r = L->n;
  int i, nq = L->nq, mm = L->m_max, have_nearest = L->out_ints[5];
  L->log_t[r] = (double)L->k * L->dt;
  memcpy(L->log_q + r * nq, L->q, nq * sizeof(double));
  memcpy(L->log_qdot + r * nq, L->qdot, nq * sizeof(double));
  memcpy(L->log_tau + r * nq, L->tau_cmd, nq * sizeof(double));
  memcpy(L->log_x + r * 7, L->p, 3 * sizeof(double));
  memcpy(L->log_x + r * 7 + 3, L->Q, 4 * sizeof(double));
  memcpy(L->log_v + r * 6, L->v, 6 * sizeof(double));
  if (L->separate_world) { /* the world's errors under the usual names, the controller's as model_* */
    for (i = 0; i < mm; ++i) L->log_sigma[r * mm + i] = i < L->m_world ? L->w_sigma[i] : NAN;
    L->log_psi[r] = L->w_psi, L->log_pe[r] = L->w_pe, L->log_ang[r] = L->w_ang;
    for (i = 0; i < mm; ++i) L->log_msigma[r * mm + i] = i < L->m ? L->out_sigma[i] : NAN;
    L->log_mpsi[r] = have_nearest ? L->out_psi5[0] : NAN;
    L->log_mpe[r] = have_nearest ? L->out_psi5[1] : NAN;
    L->log_mang[r] = have_nearest ? L->out_psi5[2] : NAN;
  } else {
    for (i = 0; i < mm; ++i) L->log_sigma[r * mm + i] = i < L->m ? L->out_sigma[i] : NAN;
    L->log_psi[r] = have_nearest ? L->out_psi5[0] : NAN;
    L->log_pe[r] = have_nearest ? L->out_psi5[1] : NAN;
    L->log_ang[r] = have_nearest ? L->out_psi5[2] : NAN;
  }
  memcpy(L->log_wop + r * 6, L->w_op, 6 * sizeof(double));
  memcpy(L->log_wenv + r * 6, L->w_env, 6 * sizeof(double));
  L->log_phase[r] = (signed char)L->phase;
  L->log_storage[r] = L->storage;
  L->log_saturated[r] = (unsigned char)(saturated != 0);
  L->log_flags[r] = flags;
  L->log_demand[r] = L->out_psi5[3];
  L->log_work[r] = 0.0;
  L->n = r + 1;
}

/* The contact force the run's switch reads: |f| of the watched object at the state (GuidedRun._switch_holds). */
static int switch_holds(const gac_loop* L) {
  if (L->switch_kind == 1) {
    double s = L->out_sigma[L->switch_index];
    return L->switch_above ? s >= L->switch_threshold : s <= L->switch_threshold;
  }
  if (L->switch_kind == 2) {
    double w[6], f;
    if (L->switch_object < 0) return 0;
    env_wrench(&L->env[L->switch_object], L->p, L->v, w);
    f = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    return f >= L->switch_threshold;
  }
  return 0;
}

/* Run cycles until an event; the return code says which (see the top of the file). */
int gac_loop_run(gac_loop* L) {
  int nq = L->nq, i;
  double t0, t1;
  for (;;) {
    double t = (double)L->k * L->dt;
    int *ints = L->out_ints, flags, saturated, bits;
    switch (L->stage) {
      case STAGE_CONTROLLER:
        if (L->n >= L->cap) return GAC_LOOP_LOG_FULL;
        t0 = now_s();
        /* 1. the controller reads the state (CController.command) */
        *L->in_t = t;
        memcpy(L->in_q, L->q, nq * sizeof(double));
        memcpy(L->in_qdot, L->qdot, nq * sizeof(double));
        memcpy(L->in_wext, L->w_ext, 6 * sizeof(double));
        if (L->c_phase >= 0 && L->ctrl_watch) contact_wrench(L, &L->ctrl_obj, L->in_wcon);
        L->ctrl_step(L->ctrl_ctx, L->ctrl_in, L->ctrl_out);
        L->t_controller += now_s() - t0;
        L->stage = STAGE_AFTER_CONTROLLER;
        if (ints[2] != L->c_phase || L->expected >= 0) return GAC_LOOP_CONTROLLER_PHASE;
        /* fall through */
      case STAGE_AFTER_CONTROLLER:
        L->ctrl_cycles += 1;
        memcpy(L->tau_cmd, L->out_tau_total, nq * sizeof(double));
        L->stage = STAGE_OPERATOR;
        /* fall through */
      case STAGE_OPERATOR:
        t0 = now_s();
        /* 2. the person sees and feels the tool touch the environment, and moves the hand */
        if (L->n_env > 0 && L->op_touching) { /* an operator that tells a wall from a guide (sense_contact) */
          int touching = 0;
          for (i = 0; i < 6; ++i) touching = touching || L->w_env[i] != 0.0;
          *L->op_touching = touching;
          *L->op_touched = *L->op_touched || touching;
        }
        if (*L->op_abandoned) {
          for (i = 0; i < 6; ++i) L->op_wrench[i] = 0.0;
          bits = 0;
        } else {
          bits = L->op_cycle(L->op, t, L->p, L->Q, L->v, L->op_wrench);
        }
        L->t_operator += now_s() - t0;
        L->stage = STAGE_AFTER_OPERATOR;
        if (bits & ~(OP_PLAN_ENDED | OP_ABANDONED)) {
          L->op_events = bits;
          return GAC_LOOP_OPERATOR; /* Python decides (and reruns the cycle after a PRE bit) */
        }
        /* fall through */
      case STAGE_AFTER_OPERATOR:
        memcpy(L->w_op, L->op_wrench, 6 * sizeof(double));
        if (*L->op_abandoned) {
          L->done = 1;
          return GAC_LOOP_END_ABANDONED; /* the person gave up: the run ends here, this cycle not logged */
        }
        /* 3. the world's nearest pose at the true tool pose (when it is not the controller's model), and the
         *    storage from the true state: kinetic energy + the controller's stored energy */
        if (L->separate_world) {
          t0 = now_s();
          world_update(L);
          L->t_world += now_s() - t0;
        }
        L->storage = L->energy[1] + (ints[6] ? L->out_psi5[4] : NAN);
        flags = ints[1];
        /* 4. the plant (Plant.step: the filter, the delay queue, the compiled step, the environment) */
        t0 = now_s();
        memcpy(L->tau_act, L->tau_cmd, nq * sizeof(double));
        if (L->plant_lowpass) {
          memcpy(L->p_tau, L->tau_act, nq * sizeof(double));
          L->plant_lowpass(L->plant);
          memcpy(L->tau_act, L->p_tau, nq * sizeof(double));
        }
        if (L->delay > 0) {
          double tmp[GAC_LOOP_MAX_NQ];
          memcpy(tmp, L->queue[L->queue_head], nq * sizeof(double));
          memcpy(L->queue[L->queue_head], L->tau_act, nq * sizeof(double));
          L->queue_head = (L->queue_head + 1) % L->delay;
          memcpy(L->tau_act, tmp, nq * sizeof(double));
        }
        memcpy(L->p_tau, L->tau_act, nq * sizeof(double));
        memcpy(L->p_wop, L->w_op, 6 * sizeof(double));
        memcpy(L->p_wenv, L->w_env, 6 * sizeof(double));
        bits = L->plant_step(L->plant);
        if (bits & PLANT_TORQUE_NOT_FINITE) {
          log_row(L, flags, flags & L->flag_torque);
          L->done = 1;
          return GAC_LOOP_END_TORQUE;
        }
        saturated = (bits & PLANT_SATURATED) != 0;
        if (saturated) L->saturated_steps += 1;
        L->steps += 1;
        if (bits & PLANT_STATE_NOT_FINITE) {
          log_row(L, flags, flags & L->flag_torque);
          L->done = 1;
          return GAC_LOOP_END_STATE;
        }
        t1 = now_s();
        L->t_plant += t1 - t0;
        /* the cycle's row, then the new state */
        log_row(L, flags, saturated || (flags & L->flag_torque));
        memcpy(L->q, L->p_out, nq * sizeof(double));
        memcpy(L->qdot, L->p_out + nq, nq * sizeof(double));
        memcpy(L->p, L->p_out + 2 * nq, 3 * sizeof(double));
        memcpy(L->Q, L->p_out + 2 * nq + 3, 4 * sizeof(double));
        memcpy(L->v, L->p_out + 2 * nq + 7, 6 * sizeof(double));
        environment_wrench(L, L->p, L->v, L->w_env);
        for (i = 0; i < 6; ++i) L->w_ext[i] = L->w_op[i] + L->w_env[i];
        if (bits & PLANT_OVER_SPEED) L->velocity_limit_steps += 1;
        if (bits & PLANT_PAST_LIMIT) {
          L->position_limit_steps += 1;
          if (*L->p_excess > L->max_position_excess) L->max_position_excess = *L->p_excess;
        }
        L->t_plant += now_s() - t1;
        L->k += 1;
        if (L->window > 0) { /* the pose of the settle window (a ring of the last `window` poses) */
          int at = (L->ring_head + L->ring_n) % L->window;
          if (L->ring_n == L->window) {
            at = L->ring_head;
            L->ring_head = (L->ring_head + 1) % L->window;
          } else {
            L->ring_n += 1;
          }
          memcpy(L->ring_p[at], L->p, sizeof L->ring_p[at]);
          memcpy(L->ring_Q[at], L->Q, sizeof L->ring_Q[at]);
        }
        L->stage = STAGE_END_OF_CYCLE;
        /* 5. the phase switch, the goal, the person's word, the time limit (GuidedRun.step) */
        if (L->switch_kind && switch_holds(L)) {
          L->has_settle = 0;
          return GAC_LOOP_SWITCH; /* Python begins the next phase, then the checks below run there */
        } else if (L->last_phase && (*L->op_has_segment ? *L->op_u : 0.0) > 0.9 && at_goal(L)) {
          if (!L->has_settle) L->settle_since = t, L->has_settle = 1;
          if (t - L->settle_since >= L->settle_time) {
            L->completed = 1, L->done = 1;
            return GAC_LOOP_END_COMPLETED;
          }
        } else {
          L->has_settle = 0;
        }
        /* fall through */
      case STAGE_END_OF_CYCLE:
        L->stage = STAGE_CONTROLLER;
        if (L->last_phase && *L->op_has_done_since && *L->op_done &&
            *L->op_last_t - *L->op_done_since >= *L->op_look_s) {
          L->completed = at_goal(L), L->done = 1;
          return L->completed ? GAC_LOOP_END_COMPLETED : GAC_LOOP_END_DECLARED;
        }
        if (L->k >= L->n_max) {
          L->done = 1;
          return GAC_LOOP_END_TIME;
        }
        if (L->progress_every > 0 && L->k % L->progress_every == 0) return GAC_LOOP_PROGRESS;
        break;
      default:
        return -1;
    }
  }
}
