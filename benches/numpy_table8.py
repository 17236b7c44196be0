#!/usr/bin/env python3
"""Table 8's closed loop written in NumPy, vectorised over seeds, beside
`flexid reproduce --tables 8` in one sitting (BENCHMARKS.md §3).

The NumPy loop is the paper's (§4.1, §4.4), written here from the paper,
not from flexid's code: the single-mass arm (a motor position loop
1/(1 + alpha s) carrying a massless beam of stiffness c = 3EI/l with the
payload at the tip, integrated exactly over each sample with the command
held), white noise of variance 1e-5 (N m)^2 on Gamma_c, the estimator
m = N/D of Eq. 5 for one mass through the low-pass F(s) =
omega_f^2/(s + omega_f)^2 (Tustin), its window mean and sample std with
the stopping rule std < sigma_limit, and the PD law on
theta_t_hat = theta_m - Gamma_c/c with a filtered derivative, on the
nominal gains until the payload is identified and then on Table 7's
gains interpolated at the estimate. The model's numbers (l, E I, T,
omega_f, alpha, the window, sigma_limit, the initial value and Table 7's
gains) come from `flexid derive lab_arm --json`, the model file and
`flexid reproduce --tables 7 --json`.

It is a workload of the same kind, not flexid's Table 8: flexid's paper
rows run its ratio estimator inside flexid's default (observer)
controller, and every Table 8 row runs three methods. The script prints
both results so the two can be read side by side, and the time per run
of each with their ratio.

Usage: benches/numpy_table8.py [--seeds N] [--flexid PATH]
  (needs numpy; benches/run.sh runs it in a virtual environment of its own)
"""
import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

PAYLOADS = [0.02134, 0.06082, 0.09982, 0.15023, 0.19992]  # Table 1, kg


def expm(a):
    """Matrix exponential by scaling and squaring with a Taylor series (the
    matrices here are 3 x 3 and well scaled)."""
    norm = np.abs(a).sum(axis=1).max()
    s = max(0, int(np.ceil(np.log2(max(norm, 1e-300)))) + 1)
    x = a / 2.0**s
    term = np.eye(len(a))
    out = np.eye(len(a))
    for k in range(1, 20):
        term = term @ x / k
        out = out + term
    for _ in range(s):
        out = out @ out
    return out


def plant(payload, c, l, alpha, t):
    """Exact ZOH discretisation of x = [theta_m, theta_t, dtheta_t]:
    alpha theta_m' = u - theta_m, m l^2 theta_t'' = c (theta_m - theta_t)."""
    k = c / (payload * l * l)
    a = np.array([[-1.0 / alpha, 0.0, 0.0], [0.0, 0.0, 1.0], [k, -k, 0.0]])
    b = np.array([1.0 / alpha, 0.0, 0.0])
    m = np.zeros((4, 4))
    m[:3, :3] = a
    m[:3, 3] = b
    e = expm(m * t)
    return e[:3, :3], e[:3, 3]


def tustin(num, den, t):
    """A second-order section from num(s)/den(s) (highest power first)."""
    num = [0.0] * (3 - len(num)) + list(num)
    den = [0.0] * (3 - len(den)) + list(den)
    k = 2.0 / t

    def z(p):
        p0, p1, p2 = p
        return np.array([p0 * k * k + p1 * k + p2, 2.0 * (p2 - p0 * k * k), p0 * k * k - p1 * k + p2])

    b, a = z(num), z(den)
    return b / a[0], a / a[0]


class Section:
    """Direct form II transposed, one state pair per seed."""

    def __init__(self, ba, seeds):
        self.b, self.a = ba
        self.w1 = np.zeros(seeds)
        self.w2 = np.zeros(seeds)

    def __call__(self, x):
        b, a = self.b, self.a
        y = b[0] * x + self.w1
        self.w1 = b[1] * x - a[1] * y + self.w2
        self.w2 = b[2] * x - a[2] * y
        return y


def run_payload(payload, seeds, p, rng):
    """One payload, all seeds at once; returns (converged mask, estimate at
    convergence, convergence time)."""
    t, c, l, wf = p["t"], p["c"], p["l"], p["wf"]
    phi, gam = plant(payload, c, l, p["alpha"], t)
    f = [wf * wf]
    den = [1.0, 2.0 * wf, wf * wf]
    n_gamma = Section(tustin(f, den, t), seeds)
    # D = F l^2 s^2 (theta_m - Gamma_c / c)
    d_theta = Section(tustin([l * l * wf * wf, 0.0, 0.0], den, t), seeds)
    d_gamma = Section(tustin([-l * l * wf * wf / c, 0.0, 0.0], den, t), seeds)
    win = np.full((p["window"], seeds), p["initial"])
    x = np.zeros((3, seeds))
    kp = np.full(seeds, p["nominal"][0])
    kv = np.full(seeds, p["nominal"][1])
    dtheta = np.zeros(seeds)
    prev = np.zeros(seeds)
    g = t / (t + p["alpha"])
    active = np.ones(seeds, dtype=bool)
    est = np.full(seeds, np.nan)
    when = np.full(seeds, np.nan)
    steps = int(round(p["duration"] / t))
    rows = p["table7"]
    for k in range(steps + 1):
        theta_m = x[0]
        gamma_c = c * (x[0] - x[1]) + rng.normal(0.0, np.sqrt(1e-5), seeds)
        n = n_gamma(gamma_c)
        d = d_theta(theta_m) + d_gamma(gamma_c)
        inst = np.divide(n, d, out=np.full(seeds, np.nan), where=d != 0.0)
        win[k % p["window"]] = np.where(np.isfinite(inst), inst, win[k % p["window"]])
        mean = win.mean(axis=0)
        std = win.std(axis=0, ddof=1)
        fire = active & (k + 1 >= p["window"]) & (std < p["sigma_limit"])
        if fire.any():
            est[fire] = mean[fire]
            when[fire] = k * t
            active &= ~fire
            kp[fire] = np.interp(mean[fire], rows[:, 0], rows[:, 1])
            kv[fire] = np.interp(mean[fire], rows[:, 0], rows[:, 2])
            if not active.any():
                break
        theta_hat = theta_m - gamma_c / c
        raw = (theta_hat - prev) / t if k > 0 else np.zeros(seeds)
        dtheta = dtheta + g * (raw - dtheta)
        prev = theta_hat
        r = 1.0
        u = r + kp * (r - theta_hat) - kv * dtheta
        x = phi @ x + np.outer(gam, u)
    return np.isfinite(est), est, when


def flexid_json(flexid, *args):
    out = subprocess.run([flexid, *args, "--json"], capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=2000)
    ap.add_argument("--flexid", default=os.environ.get("FLEXID_BIN", "flexid"))
    a = ap.parse_args()
    der = flexid_json(a.flexid, "derive", "lab_arm")
    scratch = tempfile.mkdtemp(prefix="flexid-numpy-")
    t7 = flexid_json(a.flexid, "reproduce", "--tables", "7", "--out", scratch)
    rows = next(t["rows"] for t in t7["tables"] if "rows" in t)
    table7 = np.array([[r["payload_g"] * 1e-3, r["kp"], r["kv"]] for r in rows])
    nominal = min(rows, key=lambda r: abs(r["payload_g"] - 60.82))
    p = {
        "t": der["discrete"]["period"],
        "c": der["stiffness"],
        "l": der["length"],
        "wf": der["estimator"]["cutoff"],
        "alpha": 0.02,  # models/lab_arm.toml [controller] motor_time_constant (Eq. 39)
        "window": 40,  # [estimator] window, samples (§4.1)
        "sigma_limit": 1e-3,  # kg (§4.1)
        "initial": -2.0,  # kg (§4.1)
        "duration": 2.0,  # s, as flexid reproduce's default
        "table7": table7,
        "nominal": (nominal["kp"], nominal["kv"]),
    }
    rng = np.random.default_rng(1)
    cpu0 = time.process_time()
    t0 = time.perf_counter()
    out = [run_payload(m, a.seeds, p, rng) for m in PAYLOADS]
    np_wall = time.perf_counter() - t0
    np_cpu = time.process_time() - cpu0
    np_runs = a.seeds * len(PAYLOADS)

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    t8 = flexid_json(a.flexid, "reproduce", "--tables", "8", "--seeds", str(a.seeds),
                     "--out", scratch)
    fx_wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    fx_cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    t8rows = next(t["rows"] for t in t8["tables"] if "rows" in t)
    fx_runs = sum(r["runs"] for r in t8rows)

    print(f"Table 8 setup, {a.seeds} seeds per payload")
    print("| payload g | NumPy paper loop: converged | mean g | time s | flexid paper rows: converged | mean g | time s |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    for m, (conv, est, when) in zip(PAYLOADS, out):
        fx = next((r for r in t8rows if r["method"] == "paper" and abs(r["payload_g"] - m * 1e3) < 0.01), None)
        mean = np.nanmean(est) * 1e3 if conv.any() else float("nan")
        tm = np.nanmean(when) if conv.any() else float("nan")
        print(f"| {m * 1e3:.2f} | {conv.sum()} | {mean:.2f} | {tm:.3f} | "
              f"{fx['converged_runs'] if fx else '—'} | {fx['estimate_g_mean'] if fx else float('nan'):.2f} | "
              f"{fx['time_s'] if fx and fx['time_s'] is not None else float('nan'):.3f} |")
    print()
    print("| | runs | wall s | CPU s | wall per run ms | CPU per run ms |")
    print("|---|---:|---:|---:|---:|---:|")
    print(f"| NumPy paper loop (one thread, vectorised over seeds) | {np_runs} | {np_wall:.3f} | {np_cpu:.3f} | {1e3 * np_wall / np_runs:.4f} | {1e3 * np_cpu / np_runs:.4f} |")
    print(f"| flexid reproduce --tables 8 (paper, flexid, iv; rayon) | {fx_runs} | {fx_wall:.3f} | {fx_cpu:.3f} | {1e3 * fx_wall / fx_runs:.4f} | {1e3 * fx_cpu / fx_runs:.4f} |")
    print()
    print(f"per run, CPU: NumPy / flexid = {(np_cpu / np_runs) / (fx_cpu / fx_runs):.2f}; "
          f"wall: {(np_wall / np_runs) / (fx_wall / fx_runs):.2f}")
    print(f"Table 8 ({a.seeds} seeds): flexid {fx_wall:.2f} s wall")


if __name__ == "__main__":
    sys.exit(main())
