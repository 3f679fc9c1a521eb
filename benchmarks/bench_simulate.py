"""Benchmark of the closed-loop simulation: vdva vs a plain C loop, python-control, SciPy.

A script, not a test: it prints times and ratios measured side by side in one run,
on the same closed loop — the paper's design (one absorber per axis, command filter,
28 states) on ``paper-1-disturbed`` (40 s, RK4 at 1 ms, 40 001 points):

* ``vdva``: :func:`vdva_design.sim.simulate.simulate` through the public API, trajectory
  as NumPy arrays (warm: the compiled loop memoised in the process; cold: a fresh
  build with the library reused from the disk cache; compile: an empty cache);
* ``vdva-vm``: the same through CasADi's virtual machine (the no-compiler fallback);
* ``plain C``: a C RK4 loop of Eq. 3 + Eqs. 13–16 with the same references and
  disturbances, typed by hand in this script (checked against vdva's trajectory
  before it is timed);
* ``python-control``: ``control.input_output_response`` on a ``NonlinearIOSystem``
  whose update function is vdva's CasADi right-hand side, RK45 with max_step 1 ms;
* ``solve_ivp``: ``scipy.integrate.solve_ivp`` with the same right-hand side and settings.

The plain C loop is a **deliberate baseline of the same structure**, not an anchor:
it retypes vdva's own closed loop (same equations, same RK4, same design numbers) to
measure what the generated and compiled CasADi loop costs over a plain loop of the
same work. It is not independent of vdva — an error in the model would be in both.
The independent reference is the anchor: a controller step written outside the project,
with its own measurement scripts, whose folder ``benchmarks/bench_codegen.py`` takes from
``VDVA_ANCHOR_DIR``.

Run: ``python benchmarks/bench_simulate.py [--quick]`` (``--quick`` skips the two
slow Python integrators).
"""

from __future__ import annotations

import argparse
import ctypes
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import control as ct
import numpy as np
from scipy.integrate import solve_ivp

from vdva_design.scenarios.parse import get_scenario
from vdva_design.sim import closed_loop as closedloop
from vdva_design.sim.compiler import find_compiler
from vdva_design.sim.loop_functions import numpy_rhs
from vdva_design.sim.simulate import scenario_design, simulate

PLAIN_C = r"""
#include <math.h>
/* Deliberate baseline of the same structure, not the anchor: vdva's closed loop retyped
   by hand (Eq. 3 plant, Eqs. 13-16 controller, one absorber per axis, second-order
   command filter on phi*, theta*), paper-1-disturbed references and disturbances,
   classical RK4. p[] holds the design's numbers. The independent anchor is
   the hand-written step in $VDVA_ANCHOR_DIR. */
enum { NX = 28 };
static double P[64];
#define M P[0]
#define G P[1]
#define JX P[2]
#define JY P[3]
#define JZ P[4]
#define WF P[5]
#define ZF P[6]
/* per axis a (0..5): beta0 = P[8+4a], beta1 = P[9+4a], ka = P[10+4a], ma = P[11+4a] */
#define B0(a) P[8 + 4 * (a)]
#define B1(a) P[9 + 4 * (a)]
#define KA(a) P[10 + 4 * (a)]
#define MA(a) P[11 + 4 * (a)]

static void bezier(double t, double g0, double gf, double t1, double t2, double* r) {
  if (t < t1) { r[0] = g0; r[1] = 0; r[2] = 0; return; }
  if (t > t2) { r[0] = gf; r[1] = 0; r[2] = 0; return; }
  double T = t2 - t1, s = (t - t1) / T, c = 1 - s, d = gf - g0;
  double s2 = s * s, s3 = s2 * s, s4 = s3 * s, s5 = s4 * s;
  double c4 = c * c * c * c;
  r[0] = g0 + d * s5 * (252 + s * (-1050 + s * (1800 + s * (-1575 + s * (700 - 126 * s)))));
  r[1] = d * 1260 * s4 * c4 * c / T;
  r[2] = d * 1260 * s3 * c4 * (4 - 9 * s) / (T * T);
}

static void refs(double t, double* r) {
  bezier(t, 0, 5, 7, 10, r);
  bezier(t, 0, 6, 7, 15, r + 3);
  bezier(t, 0, 10, 1, 7, r + 6);
  const double ts = 6 * M_PI;
  if (t < ts) bezier(t, 0.5, 0, 7, ts, r + 9);
  else { r[9] = 0.5 * cos(0.25 * t); r[10] = -0.125 * sin(0.25 * t);
         r[11] = -0.03125 * cos(0.25 * t); }
}

static void dist(double t, double* d) {
  d[0] = t > 20 ? sin(5 * t) : 0;        d[1] = t > 20 ? sin(5 * t) : 0;
  d[2] = t > 20 ? sin(20 * t) : 0;       d[3] = t > 5 ? 0.3 * sin(100 * t) : 0;
  d[4] = t > 20 ? 0.3 * sin(80 * t) : 0; d[5] = t > 16 ? sin(30 * t) : 0;
}

/* v of Eq. 14 and eta'' for axis a; eta at x[12 + 2a] */
static double law(int a, double e, double de, const double* x, double* dd_eta) {
  double eta = x[12 + 2 * a];
  *dd_eta = -(KA(a) / MA(a)) * (eta - e);
  return -B0(a) * e - B1(a) * de + KA(a) * (eta - e);
}

static void rhs(double t, const double* x, double* f, double* out) {
  double r[12], d[6], dd[6];
  refs(t, r);
  dist(t, d);
  double phi = x[3], theta = x[4];
  double dphi = x[9], dtheta = x[10], dpsi = x[11];
  double vx = law(0, x[0] - r[0], x[6] - r[1], x, dd);
  double vy = law(1, x[1] - r[3], x[7] - r[4], x, dd + 1);
  double vz = law(2, x[2] - r[6], x[8] - r[7], x, dd + 2);
  double den = M * r[8] + vz + M * G;
  double theta_s = atan(-(M * r[2] + vx) * cos(phi) / den);
  double phi_s = atan((M * r[5] + vy) / den);
  double pc = x[24], dpc = x[25], tc = x[26], dtc = x[27];
  double ddpc = WF * WF * (phi_s - pc) - 2 * ZF * WF * dpc;
  double ddtc = WF * WF * (theta_s - tc) - 2 * ZF * WF * dtc;
  double vphi = law(3, phi - pc, dphi - dpc, x, dd + 3);
  double vtheta = law(4, theta - tc, dtheta - dtc, x, dd + 4);
  double vpsi = law(5, x[5] - r[9], dpsi - r[10], x, dd + 5);
  double u = den / (cos(phi) * cos(theta));
  double tphi = JX * ddpc + vphi - (JY - JZ) * dtheta * dpsi;
  double ttheta = JY * ddtc + vtheta - (JZ - JX) * dphi * dpsi;
  double tpsi = JZ * r[11] + vpsi - (JX - JY) * dphi * dtheta;
  int i;
  for (i = 0; i < 6; ++i) f[i] = x[6 + i];
  f[6] = (-u * sin(theta) + d[0]) / M;
  f[7] = (u * cos(theta) * sin(phi) + d[1]) / M;
  f[8] = (u * cos(theta) * cos(phi) - M * G + d[2]) / M;
  f[9] = ((JY - JZ) * dtheta * dpsi + tphi + d[3]) / JX;
  f[10] = ((JZ - JX) * dphi * dpsi + ttheta + d[4]) / JY;
  f[11] = ((JX - JY) * dphi * dtheta + tpsi + d[5]) / JZ;
  for (i = 0; i < 6; ++i) { f[12 + 2 * i] = x[13 + 2 * i]; f[13 + 2 * i] = dd[i]; }
  f[24] = dpc; f[25] = ddpc; f[26] = dtc; f[27] = ddtc;
  if (out) { out[0] = u; out[1] = tphi; out[2] = ttheta; out[3] = tpsi; }
}

int plain_run(long n, double h, const double* p, double* X, double* U) {
  double k1[NX], k2[NX], k3[NX], k4[NX], tmp[NX];
  long k;
  int i;
  for (i = 0; i < 64; ++i) P[i] = p[i];
  for (k = 0; k < n; ++k) {
    const double* x = X + k * NX;
    double* xn = X + (k + 1) * NX;
    double t = k * h;
    rhs(t, x, k1, U + 4 * k);
    for (i = 0; i < NX; ++i) tmp[i] = x[i] + 0.5 * h * k1[i];
    rhs(t + 0.5 * h, tmp, k2, 0);
    for (i = 0; i < NX; ++i) tmp[i] = x[i] + 0.5 * h * k2[i];
    rhs(t + 0.5 * h, tmp, k3, 0);
    for (i = 0; i < NX; ++i) tmp[i] = x[i] + h * k3[i];
    rhs(t + h, tmp, k4, 0);
    for (i = 0; i < NX; ++i) xn[i] = x[i] + h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    if (!isfinite(xn[0])) return (int)(k + 1);
  }
  return 0;
}
"""


def _best(func, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        func()
        times.append(time.perf_counter() - t0)
    return min(times)


def _plain_c(design, workdir: Path):
    cc = find_compiler()
    if cc is None:
        return None
    src = workdir / "plain.c"
    lib = workdir / "plain.so"
    src.write_text(PLAIN_C)
    subprocess.run([cc, "-O2", "-fPIC", "-shared", "-o", str(lib), str(src), "-lm"], check=True)
    dll = ctypes.CDLL(str(lib))
    dp = ctypes.POINTER(ctypes.c_double)
    dll.plain_run.argtypes = [ctypes.c_long, ctypes.c_double, dp, dp, dp]
    p = np.zeros(64)
    v, c = design.vehicle, design.controller
    p[:7] = [v.mass, v.g, *v.inertia, c.filter_omega, c.filter_zeta]
    for a, axis in enumerate(("x", "y", "z", "phi", "theta", "psi")):
        loop = design.axes[axis]
        ab = loop.absorbers[0]
        p[8 + 4 * a: 12 + 4 * a] = [loop.beta0, loop.beta1, ab.stiffness, ab.mass]

    def run(x0, n, h):
        x = np.zeros((n + 1, 28))
        x[0] = x0
        u = np.zeros((n, 4))
        code = dll.plain_run(n, h, p.ctypes.data_as(dp), x.ctypes.data_as(dp),
                             u.ctypes.data_as(dp))
        if code:
            raise RuntimeError(f"plain C loop diverged at step {code}")
        return x, u

    run.dll = dll
    return run


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip python-control and solve_ivp")
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args(argv)

    scenario = get_scenario("paper-1-disturbed")
    design = scenario_design(scenario)
    n = round(scenario.duration / scenario.step)
    h = scenario.step
    print("plain C = a deliberate baseline of the same structure (vdva's loop retyped in C), "
          "not the anchor; the independent anchor is the hand-written step in $VDVA_ANCHOR_DIR")
    print(f"closed loop: {design.name} on {scenario.name}, {scenario.duration:g} s, RK4 at "
          f"{h * 1e3:g} ms, {n + 1} points, CasADi {closedloop.ca.__version__}, "
          f"compiler {find_compiler()}")
    times: dict[str, float] = {}

    # --- vdva: compile into an empty cache, then reuse it from a fresh process state
    with tempfile.TemporaryDirectory() as tmp:
        old = os.environ.get("XDG_CACHE_HOME")
        os.environ["XDG_CACHE_HOME"] = tmp
        try:
            closedloop._MEMO.clear()
            t0 = time.perf_counter()
            first = simulate(design, scenario)
            times["vdva cold, compile"] = time.perf_counter() - t0
            closedloop._MEMO.clear()
            t0 = time.perf_counter()
            second = simulate(design, scenario)
            times["vdva cold, cache hit"] = time.perf_counter() - t0
            print(f"cache: first run compiled ({not first.cache_hit}), second run reused "
                  f"the library ({second.cache_hit}): {second.library.name}")
        finally:
            if old is None:
                os.environ.pop("XDG_CACHE_HOME", None)
            else:
                os.environ["XDG_CACHE_HOME"] = old
            closedloop._MEMO.clear()
    res = simulate(design, scenario)      # warm the user cache / memo
    x_ref = np.hstack([res.state, res.controller_state])
    with tempfile.TemporaryDirectory() as tmp:
        plain = _plain_c(design, Path(tmp))
        if plain is not None:
            xp, up = plain(x_ref[0], n, h)
            gap = np.abs(xp[:n + 1] - x_ref).max()
            gap_u = np.abs(up - res.inputs[:n]).max()
            print(f"plain C vs vdva: max state difference {gap:.2e}, input difference "
                  f"{gap_u:.2e} (the same closed loop)")
            if gap > 1e-8:
                print("warning: the plain C loop does not reproduce vdva's trajectory")
            # interleaved, best of each: fair on a loaded machine
            best = {"vdva": math.inf, "plain C": math.inf}
            for _ in range(args.repeat):
                best["vdva"] = min(best["vdva"], _best(lambda: simulate(design, scenario), 1))
                best["plain C"] = min(best["plain C"], _best(lambda: plain(x_ref[0], n, h), 1))
            times.update(best)
        else:
            print("no C compiler: plain C loop skipped")
            times["vdva"] = _best(lambda: simulate(design, scenario), args.repeat)
    simulate(design, scenario, backend="vm")
    times["vdva-vm"] = _best(lambda: simulate(design, scenario, backend="vm"), 2)

    if not args.quick:
        rhs = numpy_rhs(design, scenario)
        t_eval = res.t
        t0 = time.perf_counter()
        sol = solve_ivp(rhs, (0.0, scenario.duration), x_ref[0], method="RK45", max_step=h,
                        t_eval=t_eval)
        times["solve_ivp"] = time.perf_counter() - t0
        print(f"solve_ivp (RK45, max_step {h:g}) vs vdva: max pose difference "
              f"{np.abs(sol.y[:6].T - res.pose).max():.2e}, {sol.nfev} RHS evaluations")

        sys_io = ct.nlsys(lambda t, x, u, params: rhs(t, x), None, inputs=0,
                          states=x_ref.shape[1], outputs=x_ref.shape[1], name="vdva")
        t0 = time.perf_counter()
        resp = ct.input_output_response(sys_io, t_eval, 0.0, x_ref[0],
                                        solve_ivp_method="RK45",
                                        solve_ivp_kwargs={"max_step": h})
        times["python-control"] = time.perf_counter() - t0
        print(f"python-control vs vdva: max pose difference "
              f"{np.abs(resp.states[:6].T - res.pose).max():.2e}")

    print()
    width = max(map(len, times))
    for name, sec in times.items():
        print(f"  {name:{width}s} {sec * 1e3:10.1f} ms")
    print()
    v = times["vdva"]
    if "plain C" in times:
        ratio = v / times["plain C"]
        print(f"  vdva / plain C          = {ratio:6.2f}   (target ≤ 2)   "
              f"{'ok' if ratio <= 2 else 'MISSED'}   (plain C: same-structure baseline)")
    print(f"  vdva-vm / vdva          = {times['vdva-vm'] / v:6.1f}")
    for name in ("solve_ivp", "python-control"):
        if name in times:
            ratio = times[name] / v
            target = "   (target ≥ 100)  " + ("ok" if ratio >= 100 else "MISSED") \
                if name == "python-control" else ""
            print(f"  {name + ' / vdva':23s} = {ratio:6.0f}{target}")
    print(f"  cold start (cache hit)  = {times['vdva cold, cache hit'] * 1e3:.0f} ms, "
          f"with compile {times['vdva cold, compile'] * 1e3:.0f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
