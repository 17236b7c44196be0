"""Per-sample cost of the Python package's estimator (BENCHMARKS.md §9).

The lab_arm trace of `fxbench throughput`'s per-sample line (the Table 8
setup's single-mass plant, 1 rad/s ramp, noise 1e-5 (N m)^2, 2 s),
tiled to 200,000 samples, through `Estimator.update_many` (one call,
the GIL released) and through `Estimator.update` (one Python call per
sample), in f64 and f32. Run with the release wheel installed:

    maturin build --release -m python/Cargo.toml --out dist && pip install dist/flexid-*.whl
    python python/benches/bench_update_many.py
"""

import time

import numpy as np

import flexid

N = 200_000


def best_of(fn, reps=5):
    best = float("inf")
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main():
    m = flexid.Model.from_file("lab_arm")
    sim = flexid.simulate(m, 0.0569, noise_var=1e-5, seed=7)
    reps = N // len(sim.t) + 1
    th = np.tile(sim.theta_m, reps)[:N].copy()
    gc = np.tile(sim.gamma_c, reps)[:N].copy()
    print(f"flexid {flexid.__version__}, {N} samples of lab_arm (oe, 20 hypotheses)")
    print("| float | update_many, ns/sample | update (one call per sample), ns/sample |")
    print("|---|---:|---:|")
    for fl in ("f64", "f32"):
        e = m.estimator(float=fl)

        def many():
            e.reset()
            e.update_many(th, gc)

        t_many = best_of(many) / N
        k = 20_000
        th_l, gc_l = th[:k].tolist(), gc[:k].tolist()

        def one():
            e.reset()
            for a, b in zip(th_l, gc_l):
                e.update(a, b)

        t_one = best_of(one, reps=3) / k
        print(f"| {fl} | {t_many * 1e9:.0f} | {t_one * 1e9:.0f} |")


if __name__ == "__main__":
    main()
