"""The exported C library (``gac export``): the cost of one step, its bound, and whole runs against Python.

Prints, in one run on this machine:

1. **the C step**: median, p99 and maximum over 10^6 calls of ``NAME_step_q``
   (kinematics, nearest pose, law, safety layer in C) and of ``NAME_step``
   (the arm's kinematics given), timed call by call with ``clock_gettime``
   inside a C harness that ``#include``s the exported ``NAME.c``; the calls
   replay the states of a recorded Python run of the task (restarted at the
   phase's start every time the recording ends), for gac (the safe law),
   gac-paper, gc and dc. Also the time of one evaluation of the task's
   packed function;
   And, as the machine's own tail, the same number of timed pieces of
   fixed work (30 evaluations of the task function, about one step's time):
   where their p99.99 and maximum match the steps', the tail is the
   machine's (interrupts, other processes), not the code's;
2. **the Python binding**: the same per call through ctypes (writing
   ``[q; qdot; wrench_ext; wrench_contact]`` into the input struct through
   one view, ``ctx.measured``; one call; copying the torque out);
3. **the iteration bound**: the evaluations of the task function one step
   may make (``NAME_MAX_EVALUATIONS``), that many times the evaluation's
   time (the worst case), and the most Newton iterations seen;
4. **whole runs**: the real-time factor (simulated s per wall s) of a full run
   (``simulate``, what ``gac simulate`` runs) with ``--backend c`` and with the
   Python controller, best of ``--repeats`` alternating runs, and their ratio,
   for GAC, GC and DC on cutting and GAC on folding.

    python bench/export.py [--calls 1000000] [--repeats 3] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "@NAME@.c"

static double now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static int cmp(const void* a, const void* b) {
  double x = *(const double*)a, y = *(const double*)b;
  return x < y ? -1 : (x > y ? 1 : 0);
}

/* argv: states.bin rows calls controller safety use_q [fixed: also time fixed work, printed first] */
int main(int argc, char** argv) {
  FILE* f;
  long rows, calls, k, r, i;
  int controller, safety, use_q, max_it = 0;
  double *data, *dt_ns, t0, t1, first_max = 0.0, first_sum = 0.0;
  long n_first = 0;
  const int W = 2 * @UP@_NQ + 12 + 7 + 6 * @UP@_NQ + @UP@_NQ * @UP@_NQ + @UP@_NQ; /* q qdot wext wcon p Q J M g */
  @NAME@_params prm;
  @NAME@_ctx* ctx = malloc(sizeof(@NAME@_ctx));
  @NAME@_input in;
  @NAME@_output out;
  double anchor[7];
  if (argc < 7) return 2;
  rows = atol(argv[2]); calls = atol(argv[3]); controller = atoi(argv[4]); safety = atoi(argv[5]); use_q = atoi(argv[6]);
  data = malloc(sizeof(double) * (size_t)(rows * W + 7));
  dt_ns = malloc(sizeof(double) * (size_t)calls);
  f = fopen(argv[1], "rb");
  if (!f || fread(data, sizeof(double), (size_t)(rows * W + 7), f) != (size_t)(rows * W + 7)) return 3;
  fclose(f);
  memcpy(anchor, data + rows * W, sizeof anchor);
  @NAME@_default_params(&prm);
  prm.controller = controller;
  prm.safety = safety;
  memset(&in, 0, sizeof in);
  for (k = 0, r = rows; k < calls; ++k, ++r) {
    const double* row;
    if (r == rows) { /* the recording starts again: a fresh controller at the task's start (not timed) */
      @NAME@_init(ctx, &prm);
      @NAME@_start_phase(ctx, 0, anchor);
      r = 0;
    }
    row = data + r * W;
    memcpy(in.q, row, sizeof in.q); row += @UP@_NQ;
    memcpy(in.qdot, row, sizeof in.qdot); row += @UP@_NQ;
    memcpy(in.wrench_ext, row, sizeof in.wrench_ext); row += 6;
    memcpy(in.wrench_contact, row, sizeof in.wrench_contact); row += 6;
    memcpy(in.p, row, sizeof in.p); row += 3;
    memcpy(in.Q, row, sizeof in.Q); row += 4;
    memcpy(in.J, row, sizeof in.J); row += 6 * @UP@_NQ;
    memcpy(in.M, row, sizeof in.M); row += @UP@_NQ * @UP@_NQ;
    memcpy(in.g, row, sizeof in.g);
    t0 = now_ns();
    if (use_q) @NAME@_step_q(ctx, &in, &out);
    else @NAME@_step(ctx, &in, &out);
    t1 = now_ns();
    dt_ns[k] = t1 - t0;
    if (r == 0) { /* the first step of a phase (its start-up search): also reported on its own */
      first_sum += t1 - t0;
      ++n_first;
      if (t1 - t0 > first_max) first_max = t1 - t0;
    }
    if (out.iterations > max_it) max_it = out.iterations;
  }
  qsort(dt_ns, (size_t)calls, sizeof(double), cmp);
  if (argc > 7 && atoi(argv[7])) {
    /* the machine's own tail: the same number of timed pieces of FIXED work (30 evaluations of the task
       function, about a step's time, no branches that depend on the data) */
    double z[@UP@_Z_SIZE], o[@UP@_OUT_SIZE], w[@UP@_SZ_W], s = 0.0, *fx = malloc(sizeof(double) * (size_t)calls);
    long long iw[@UP@_SZ_IW];
    long over = 0;
    int j;
    for (i = 0; i < @UP@_Z_SIZE; ++i) z[i] = 0.01 * (double)i;
    for (i = 0; i < 7; ++i) z[@NAME@_phases[0].m + 7 + i] = anchor[i];
    for (k = 0; k < calls; ++k) {
      t0 = now_ns();
      for (j = 0; j < 30; ++j) { @NAME@_phases[0].eval(z, o, iw, w); s += o[0]; }
      t1 = now_ns();
      fx[k] = t1 - t0;
    }
    qsort(fx, (size_t)calls, sizeof(double), cmp);
    for (k = 0; k < calls; ++k) over += fx[k] > 25000.0;
    printf("{\"median_ns\": %.1f, \"p99_ns\": %.1f, \"p9999_ns\": %.1f, \"max_ns\": %.1f, \"over_25us\": %ld, "
           "\"check\": %g}\n", fx[calls / 2], fx[(long)(0.99 * (double)calls)], fx[(long)(0.9999 * (double)calls)],
           fx[calls - 1], over, s);
    free(fx);
  }
  {
    double z[@UP@_Z_SIZE], o[@UP@_OUT_SIZE], w[@UP@_SZ_W], s = 0.0;
    long long iw[@UP@_SZ_IW];
    const long n = 200000;
    for (i = 0; i < @UP@_Z_SIZE; ++i) z[i] = 0.01 * (double)i;
    for (i = 0; i < 7; ++i) z[@NAME@_phases[0].m + 7 + i] = anchor[i];
    t0 = now_ns();
    for (i = 0; i < n; ++i) { z[0] += 1e-9; @NAME@_phases[0].eval(z, o, iw, w); s += o[0]; }
    t1 = now_ns();
    long over = 0;
    for (i = 0; i < calls; ++i) over += dt_ns[i] > 25000.0;
    printf("{\"median_ns\": %.1f, \"p99_ns\": %.1f, \"p9999_ns\": %.1f, \"max_ns\": %.1f, \"over_25us\": %ld, "
           "\"max_iterations\": %d, \"eval_ns\": %.2f, \"first_steps\": %ld, \"first_mean_ns\": %.1f, "
           "\"first_max_ns\": %.1f, \"check\": %g}\n",
           dt_ns[calls / 2], dt_ns[(long)(0.99 * (double)calls)], dt_ns[(long)(0.9999 * (double)calls)],
           dt_ns[calls - 1], over, max_it, (t1 - t0) / (double)n, n_first, first_sum / (double)n_first, first_max, s);
  }
  free(data); free(dt_ns); free(ctx);
  return 0;
}
"""


def record(task_name: str, controller: str, duration: float | None) -> tuple[np.ndarray, np.ndarray]:
    """(rows of q, qdot, wext, wcon, p, Q, J, M, g; the first anchor) of a Python run of the task."""
    from gac_cli.export.record import StateRecorder
    from gac_cli.robot.model import RobotModel
    from gac_cli.sim.run import simulate
    from gac_cli.task.model import load_task
    from gac_cli.taskfile.library import resolve_task

    task = load_task(resolve_task(task_name))
    rec = StateRecorder()
    simulate(task, controller, duration=duration, hooks=[rec])
    st = rec.states()
    robot = RobotModel.load(task.spec.robot.model, task.tool)
    rows = []
    for k in range(len(st)):
        pose, J = robot.kinematics(st.q[k])
        rows.append(np.concatenate((st.q[k], st.qdot[k], st.wrench_ext[k], st.wrench_contact[k], pose.p, pose.Q,
                                    J.ravel(), robot.mass_matrix(st.q[k]).ravel(), robot.gravity(st.q[k]))))  # fmt: skip
    return np.array(rows), st.anchors[0]


def c_step_times(
    task_name: str, sources, rows: np.ndarray, anchor: np.ndarray, calls: int, prefix: list[str] | None = None
) -> dict:
    """Per controller and entry point: the harness's timing of ``calls`` steps (``prefix``: e.g. chrt/taskset)."""
    cc = shutil.which(os.environ.get("CC", "cc")) or "cc"
    name = sources.name
    out: dict = {}
    with tempfile.TemporaryDirectory(prefix="gac-bench-export-") as tmp:
        d = Path(tmp)
        for fname, text in sources.files.items():
            (d / fname).write_text(text)
        (d / "harness.c").write_text(HARNESS.replace("@NAME@", name).replace("@UP@", name.upper()))
        exe = d / "harness"
        subprocess.run([cc, "-std=c99", "-O2", "-I", str(d), str(d / "harness.c"), "-o", str(exe), "-lm"], check=True)
        blob = d / "states.bin"
        np.concatenate((rows.ravel(), anchor)).astype("<f8").tofile(blob)
        for label, controller, safety in (("gac", 0, -1), ("gac-paper", 0, 0), ("gc", 1, -1), ("dc", 2, -1)):
            for use_q in (1, 0):
                args = [str(exe), str(blob), str(len(rows)), str(calls), str(controller), str(safety), str(use_q)]
                first = not out
                cmd = [*(prefix or []), *args, "1" if first else "0"]
                res = subprocess.run(cmd, check=True, capture_output=True, text=True)
                lines = res.stdout.splitlines()
                if first:  # the fixed work's line comes first
                    fixed = json.loads(lines.pop(0))
                out[f"{label} {'step_q' if use_q else 'step'}"] = json.loads(lines[0])
        out["fixed work (machine)"] = fixed
    return out


def binding_times(lib, states_rows: np.ndarray, anchor: np.ndarray, calls: int, nq: int) -> dict:
    """Per call through ctypes: write [q; qdot; wrenches] (``ctx.measured``, one write), call step_q, copy tau_total."""
    ctx = lib.context(lib.params("gac"))
    measured, step, tau = ctx.measured, ctx.step_q, ctx.tau_total
    rows = [r[: 2 * nq + 12].copy() for r in states_rows]  # [q; qdot; wrench_ext; wrench_contact]
    times = np.empty(calls)
    clock = time.perf_counter_ns
    n = len(rows)
    for k in range(calls):
        if k % n == 0:
            ctx = lib.context(lib.params("gac"))
            ctx.start_phase(0, anchor)
            measured, step, tau = ctx.measured, ctx.step_q, ctx.tau_total
        row = rows[k % n]
        t0 = clock()
        measured[:] = row
        step()
        tau.copy()
        times[k] = clock() - t0
    times.sort()
    return {
        "median_ns": float(times[calls // 2]),
        "p99_ns": float(times[int(0.99 * calls)]),
        "max_ns": float(times[-1]),
    }


def whole_runs(repeats: int) -> list[dict]:
    """RTF of full runs (subject 0), C backend against Python, best of ``repeats`` alternating runs."""
    from gac_cli.export.controller import make_backend_controller
    from gac_cli.sim.run import simulate
    from gac_cli.task.model import load_task
    from gac_cli.taskfile.library import resolve_task

    results = []
    for task_name, controller in (("cutting", "gac"), ("cutting", "gc"), ("cutting", "dc"), ("folding", "gac")):
        task = load_task(resolve_task(task_name))
        make_backend_controller(task, controller, "c")  # generate and compile before timing
        simulate(task, controller, duration=0.2)  # compile the Python evaluators
        best: dict = {"python": None, "c": None}
        ctrl_us: dict = {}
        sim_s = {}
        for _ in range(repeats):
            for backend in ("python", "c"):
                ctrl = make_backend_controller(task, controller, backend)
                t0 = time.perf_counter()
                res = simulate(task, ctrl)
                wall = time.perf_counter() - t0
                sim_s[backend] = len(res.log) * res.log.dt
                if best[backend] is None or wall < best[backend]:
                    best[backend] = wall
                    ctrl_us[backend] = res.timing["controller"] / len(res.log) * 1e6
        rtf = {b: sim_s[b] / best[b] for b in best}
        results.append({
            "task": task_name, "controller": controller, "simulated_s": sim_s,
            "wall_s": best, "rtf": rtf, "ratio_c_over_python": rtf["c"] / rtf["python"],
            "controller_us_per_cycle": ctrl_us,
            "rest_us_per_cycle": {b: best[b] / (sim_s[b] * 1000) * 1e6 - ctrl_us[b] for b in best},
        })  # fmt: skip
    return results


def dc_closeness() -> list[dict]:
    """DC in the closed loop, C against Python, every library task (subject 0): how far apart the runs end.

    Not a timing: DC's stick/slip law is round-off sensitive (docs/export.md, section 4), so
    this states how close the two runs are: status, duration, the largest relative metric
    difference (1e-12 absolute for metrics that are zero up to round-off), the first cycle
    where a joint differs by more than 1e-9 rad, and the largest joint difference.
    """
    from gac_cli.analysis.metrics import compute_metrics
    from gac_cli.export.controller import make_backend_controller
    from gac_cli.sim.run import simulate
    from gac_cli.task.model import load_task
    from gac_cli.taskfile.library import list_tasks, resolve_task

    rows = []
    for entry in list_tasks():
        name = entry.name
        task = load_task(resolve_task(name))
        rc = simulate(task, make_backend_controller(task, "dc", "c"))
        rp = simulate(task, "dc")
        mc, mp = compute_metrics(rc).as_dict(), compute_metrics(rp).as_dict()
        n = min(len(rc.log), len(rp.log))
        dq = np.max(np.abs(rc.log.q[:n] - rp.log.q[:n]), axis=1)
        worst, which = 0.0, "-"
        for k, v in mp.items():
            if isinstance(v, (int, float)) and np.isfinite(v) and v != 0:
                rel = max(0.0, abs(mc[k] - v) - 1e-12) / abs(v)
                if rel > worst:
                    worst, which = rel, k
        rows.append({
            "task": name, "status": [rc.status, rp.status], "duration_s": [mc["duration_s"], mp["duration_s"]],
            "worst_relative": worst, "worst_metric": which,
            "first_cycle_q_differs": int(np.argmax(dq > 1e-9)) if np.any(dq > 1e-9) else None,
            "max_dq_rad": float(dq.max()), "cycles": n,
        })  # fmt: skip
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--task", default="cutting", help="task of the step timings (default cutting)")
    ap.add_argument("--calls", type=int, default=1_000_000)
    ap.add_argument("--binding-calls", type=int, default=1_000_000)
    ap.add_argument("--repeats", type=int, default=3, help="alternating repeats of each whole run")
    ap.add_argument("--dc-closeness", action="store_true", help="only: DC runs C vs Python on every library task")
    ap.add_argument(
        "--realtime",
        action="store_true",
        help="run the C harness as a real-time process on the last core (chrt -f 80, taskset; needs the privilege)",
    )
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if args.dc_closeness:
        rows = dc_closeness()
        if args.json:
            print(json.dumps(rows, indent=2))
            return
        print(
            "| task | status C / Python | T_f C / Python (s) | largest relative metric difference | first cycle q differs > 1e-9 rad | max |dq| (rad) |"
        )
        print("|---|---|---|---|---:|---:|")
        for r in rows:
            st = r["status"][0] if r["status"][0] == r["status"][1] else " / ".join(r["status"])
            first = r["first_cycle_q_differs"]
            when = "never" if first is None else f"{first} of {r['cycles']}"
            print(f"| {r['task']} | {st} | {r['duration_s'][0]:.3f} / {r['duration_s'][1]:.3f} | "
                  f"{r['worst_relative']:.2g} ({r['worst_metric']}) | {when} | {r['max_dq_rad']:.2g} |")  # fmt: skip
        return
    from gac_cli.export import binding
    from gac_cli.export.generate import generate
    from gac_cli.task.model import load_task
    from gac_cli.taskfile.library import resolve_task

    task = load_task(resolve_task(args.task))
    sources = generate(task, with_kinematics=True)
    lib = binding.load(sources)
    rows, anchor = record(args.task, "gac", None)
    report: dict = {"task": args.task, "recorded_cycles": len(rows), "calls": args.calls}
    prefix = None
    if args.realtime:
        if shutil.which("chrt") is None or shutil.which("taskset") is None:
            sys.exit("--realtime needs chrt and taskset (util-linux)")
        prefix = ["chrt", "-f", "80", "taskset", "-c", str(max(os.sched_getaffinity(0)))]
    report["realtime"] = bool(prefix)
    report["c_step"] = c_step_times(args.task, sources, rows, anchor, args.calls, prefix)
    report["binding"] = binding_times(lib, rows, anchor, args.binding_calls, sources.nq)
    ev = report["c_step"]["gac step_q"]["eval_ns"]
    report["bound"] = {
        "max_evaluations_per_step": sources.max_evaluations,
        "max_newton_iterations": sources.max_iterations,
        "eval_ns": ev,
        "worst_case_us": sources.max_evaluations * ev / 1000.0,
        "max_iterations_seen": max(v.get("max_iterations", 0) for v in report["c_step"].values()),
    }
    report["whole_runs"] = whole_runs(args.repeats)
    if args.json:
        print(json.dumps(report, indent=2))
        return
    how = ", SCHED_FIFO 80 on one core" if report["realtime"] else ""
    print(f"C step ({args.task}, {args.calls} calls replaying a recorded {len(rows)}-cycle GAC run{how}), us:")
    print(f"  {'':20s} {'median':>8s} {'p99':>8s} {'p99.99':>8s} {'max':>9s} {'> 25 us':>8s}  first step of a phase")
    for k, v in report["c_step"].items():
        first = (
            f"  mean {v['first_mean_ns'] / 1e3:.2f}, max {v['first_max_ns'] / 1e3:.1f} ({v['first_steps']})"
            if "first_steps" in v
            else ""
        )
        print(f"  {k:20s} {v['median_ns'] / 1e3:8.3f} {v['p99_ns'] / 1e3:8.3f} {v['p9999_ns'] / 1e3:8.2f} "
              f"{v['max_ns'] / 1e3:9.1f} {v['over_25us']:8d}{first}")  # fmt: skip
    b = report["binding"]
    print(f"Python binding (gac step_q: write [q; qdot; wrenches] in one view + call + copy tau), us: median {b['median_ns'] / 1e3:.3f}, "
          f"p99 {b['p99_ns'] / 1e3:.3f}, max {b['max_ns'] / 1e3:.1f}")  # fmt: skip
    bd = report["bound"]
    print(f"iteration bound: {bd['max_evaluations_per_step']} evaluations of the task function per step "
          f"({bd['max_newton_iterations']} Newton iterations x (4 x 40 backtracks + 1) + 2); one evaluation "
          f"{bd['eval_ns']:.0f} ns -> worst case {bd['worst_case_us']:.0f} us; most iterations seen "
          f"{bd['max_iterations_seen']}")  # fmt: skip
    print("whole runs (subject 0, full task), real-time factor, best of", args.repeats)
    for r in report["whole_runs"]:
        cu, ru = r["controller_us_per_cycle"], r["rest_us_per_cycle"]
        print(f"  {r['task']:8s} {r['controller']:4s} python {r['rtf']['python']:6.1f}x  c {r['rtf']['c']:6.1f}x  "
              f"ratio {r['ratio_c_over_python']:.2f}  (simulated {r['simulated_s']['c']:.2f} s; per cycle: controller "
              f"{cu['python']:.1f} -> {cu['c']:.1f} us, the rest of the loop {ru['python']:.1f} / {ru['c']:.1f} us)")  # fmt: skip
    sys.stdout.flush()


if __name__ == "__main__":
    main()
