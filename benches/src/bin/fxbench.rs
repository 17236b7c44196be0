//! flexid benchmark driver (BENCHMARKS.md).
//!
//! ```text
//! fxbench icount VARIANT MODEL f32|f64 ITERS   one workload (run under callgrind); VARIANT:
//!     empty generated interpreted hand hand-fixed filters-generated filters-interpreted
//!     generated-oe (the model's default output-error bank) paper (the paper's algorithm, interpreted)
//! fxbench callgrind [--quick]                  instruction counts per update, via valgrind
//! fxbench sizes                                size_of table
//! fxbench throughput [--runs N] [--threads N]  closed/open-loop simulations per second
//! fxbench scaling [--quick]                    derivation time and g_ij accuracy vs n
//! ```

use benches::hand::{Hand, HandFixed};
use benches::{discretized, inputs, interp, scaling, with_models};
use runtime::filters::EstimatorFilters;
use runtime::real::Real;
use std::hint::black_box;
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Samples in the cyclic input buffer of the instruction-count workloads.
const INPUT_LEN: usize = 4096;

fn usage() -> ! {
    eprintln!(
        "usage: fxbench icount VARIANT MODEL f32|f64 ITERS | callgrind [--quick] | sizes | throughput [--runs N] [--threads N] [--quick] | scaling [--quick]"
    );
    std::process::exit(2)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.iter().any(|a| a == "--quick");
    let opt = |name: &str| -> Option<usize> {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .map(|v| v.parse().unwrap_or_else(|_| usage()))
    };
    match args.first().map(String::as_str) {
        Some("icount") => {
            if args.len() != 5 {
                usage()
            }
            let iters = args[4].parse().unwrap_or_else(|_| usage());
            match args[3].as_str() {
                "f32" => icount::<f32>(&args[1], &args[2], iters),
                "f64" => icount::<f64>(&args[1], &args[2], iters),
                _ => usage(),
            }
        }
        Some("callgrind") => callgrind(quick),
        Some("sizes") => sizes(),
        Some("throughput") => throughput(
            opt("--runs").unwrap_or(if quick { 20 } else { 10_000 }),
            opt("--threads")
                .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
            quick,
        ),
        Some("scaling") => scaling_table(quick),
        _ => usage(),
    }
}

// ---------------------------------------------------------------- icount

/// One sample through `e`, as a firmware's sampling interrupt would call it:
/// not inlined into the loop (no state kept in registers across samples),
/// the whole `Step` materialised.
#[inline(never)]
fn step_est<
    T,
    F: EstimatorFilters<T>,
    B: AsRef<[T]> + AsMut<[T]>,
    C: runtime::estimator::Settings<T>,
>(
    e: &mut runtime::Estimator<T, F, B, C>,
    a: T,
    b: T,
) where
    T: Real,
{
    black_box(e.update(a, b));
}

#[inline(never)]
fn step_filters<T, F: EstimatorFilters<T>>(f: &mut F, a: T, b: T) {
    black_box(f.update(a, b));
}

#[inline(never)]
fn step_hand<T: benches::hand::SingleMass, S: benches::hand::WindowStats<T>>(
    e: &mut benches::hand::HandSingle<T, S>,
    a: T,
    b: T,
) {
    black_box(e.update(a, b));
}

#[inline(never)]
fn step_empty<T: Real>(acc: &mut T, a: T, b: T) {
    *acc = black_box(*acc + a - b);
}

fn drive<T: Copy>(input: &[(T, T)], iters: usize, mut f: impl FnMut(T, T)) {
    let mut i = 0;
    for _ in 0..iters {
        let (a, b) = input[i];
        f(black_box(a), black_box(b));
        i += 1;
        if i == input.len() {
            i = 0;
        }
    }
}

trait Generated: Real {
    fn run_generated(
        model: &str,
        input: &[(Self, Self)],
        iters: usize,
        filters_only: bool,
        runtime_config: bool,
    );
    fn run_generated_oe(model: &str, input: &[(Self, Self)], iters: usize);
    fn run_generated_oe_detect(model: &str, input: &[(Self, Self)], iters: usize);
}

macro_rules! generated_impl {
    ($t:ident) => {
        impl Generated for $t {
            fn run_generated(
                model: &str,
                input: &[($t, $t)],
                iters: usize,
                filters_only: bool,
                runtime_config: bool,
            ) {
                macro_rules! arm {
                    ($name:ident) => {
                        if model == stringify!($name) {
                            if filters_only {
                                let mut f = runtime::models::$name::$t::Filters::new();
                                drive(input, iters, |a, b| step_filters(&mut f, a, b));
                                black_box(&f);
                            } else if runtime_config {
                                let mut e =
                                    runtime::models::$name::$t::estimator_with(runtime::Method::Iv);
                                drive(input, iters, |a, b| step_est(&mut e, a, b));
                                black_box(&e);
                            } else {
                                // What the generated module of the same file with
                                // `method = "iv"` is: the settings as constants.
                                use runtime::models::$name::$t as m;
                                const IV: runtime::Config<$t> = runtime::Config {
                                    method: runtime::Method::Iv,
                                    ..m::CONFIG
                                };
                                #[derive(Clone, Copy)]
                                struct IvSettings;
                                impl runtime::estimator::Settings<$t> for IvSettings {
                                    #[inline(always)]
                                    fn config(&self) -> &runtime::Config<$t> {
                                        &IV
                                    }
                                }
                                let mut e = runtime::Estimator::new(
                                    m::Filters::new(),
                                    [IV.initial; runtime::models::$name::WINDOW],
                                    IvSettings,
                                );
                                drive(input, iters, |a, b| step_est(&mut e, a, b));
                                black_box(&e);
                            }
                            return;
                        }
                    };
                }
                with_models!(arm);
                panic!("unknown model {model}");
            }
            fn run_generated_oe(model: &str, input: &[($t, $t)], iters: usize) {
                macro_rules! arm {
                    ($name:ident) => {
                        if model == stringify!($name) {
                            let mut e = runtime::models::$name::$t::estimator();
                            assert_eq!(
                                e.config().method,
                                runtime::Method::Oe,
                                "{model} is not an oe model"
                            );
                            drive(input, iters, |a, b| step_est(&mut e, a, b));
                            black_box(&e);
                            return;
                        }
                    };
                }
                with_models!(arm);
                panic!("unknown model {model}");
            }
            fn run_generated_oe_detect(model: &str, input: &[($t, $t)], iters: usize) {
                macro_rules! arm {
                    ($name:ident) => {
                        if model == stringify!($name) {
                            // The file's settings with `change_detection = true`
                            // (its defaults), as constants: what the generated
                            // module of such a file is. The open-loop ramp
                            // never starts a new move, so after convergence
                            // every sample runs the shadow's estimate too (the
                            // detection's worst case).
                            use runtime::models::$name::$t as m;
                            const DET: runtime::Config<$t> = runtime::Config {
                                change_threshold: 20.0,
                                ..m::CONFIG
                            };
                            #[derive(Clone, Copy)]
                            struct DetSettings;
                            impl runtime::estimator::Settings<$t> for DetSettings {
                                #[inline(always)]
                                fn config(&self) -> &runtime::Config<$t> {
                                    &DET
                                }
                            }
                            let mut e = runtime::Estimator::new(
                                m::Filters::new(),
                                [DET.initial; runtime::models::$name::WINDOW],
                                DetSettings,
                            );
                            drive(input, iters, |a, b| step_est(&mut e, a, b));
                            black_box(&e);
                            return;
                        }
                    };
                }
                with_models!(arm);
                panic!("unknown model {model}");
            }
        }
    };
}
generated_impl!(f32);
generated_impl!(f64);

fn icount<T: Generated + benches::hand::SingleMass>(variant: &str, model: &str, iters: usize) {
    // Run under valgrind: no gain-table design in the set-up (see
    // `discretized_estimator`), it would take minutes there.
    let d = benches::discretized_estimator(model);
    let input: Vec<(T, T)> = inputs::trajectory(&d, INPUT_LEN)
        .into_iter()
        .map(|(a, b)| (T::from_f64(a), T::from_f64(b)))
        .collect();
    match variant {
        "empty" => {
            let mut acc = T::ZERO;
            drive(&input, iters, |a, b| step_empty(&mut acc, a, b));
            black_box(acc);
        }
        "generated" => T::run_generated(model, &input, iters, false, false),
        "generated-ram" => T::run_generated(model, &input, iters, false, true),
        "generated-oe" => T::run_generated_oe(model, &input, iters),
        "generated-oe-detect" => T::run_generated_oe_detect(model, &input, iters),
        "paper" => {
            let mut m = flexid::reproduce::load(model).expect("shipped model");
            m.controller = None;
            let p = flexid::reproduce::paper_variant(&m, 0.0).expect("paper variant");
            let mut e = interp::estimator_method::<T>(&p, None);
            drive(&input, iters, |a, b| step_est(&mut e, a, b));
            black_box(&e);
        }
        "filters-generated" => T::run_generated(model, &input, iters, true, false),
        "interpreted" => {
            let mut e = interp::estimator::<T>(&d);
            drive(&input, iters, |a, b| step_est(&mut e, a, b));
            black_box(&e);
        }
        "filters-interpreted" => {
            let mut f = interp::filters::<T>(&d);
            drive(&input, iters, |a, b| step_filters(&mut f, a, b));
            black_box(&f);
        }
        "hand" | "hand-fixed" => {
            assert_eq!(model, "lab_arm", "the hand-written estimator is lab_arm's");
            if variant == "hand" {
                let mut e = Hand::<T>::new();
                drive(&input, iters, |a, b| step_hand(&mut e, a, b));
                black_box(&e);
            } else {
                let mut e = HandFixed::<T>::new();
                drive(&input, iters, |a, b| step_hand(&mut e, a, b));
                black_box(&e);
            }
        }
        _ => usage(),
    }
}

// ---------------------------------------------------------------- callgrind

fn collected(exe: &std::path::Path, args: &[&str]) -> u64 {
    let out = Command::new("valgrind")
        .args(["--tool=callgrind", "--callgrind-out-file=/dev/null"])
        .arg(exe)
        .args(args)
        .output()
        .expect("valgrind runs (apt-get install valgrind)");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "valgrind {args:?} failed:\n{err}");
    err.lines()
        .find_map(|l| l.split("Collected :").nth(1))
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or_else(|| panic!("no `Collected` line from callgrind:\n{err}"))
}

/// Instructions per update: (I(n2) − I(n1)) / (n2 − n1), which cancels the
/// set-up (model loading, trajectory simulation), minus nothing else.
fn per_sample(exe: &std::path::Path, variant: &str, model: &str, ty: &str) -> f64 {
    let (n1, n2) = (2_000u64, 12_000u64);
    let a = collected(exe, &["icount", variant, model, ty, &n1.to_string()]);
    let b = collected(exe, &["icount", variant, model, ty, &n2.to_string()]);
    (b as f64 - a as f64) / (n2 - n1) as f64
}

fn callgrind(quick: bool) {
    let exe = std::env::current_exe().expect("own path");
    let models: Vec<&str> = if quick {
        vec!["lab_arm"]
    } else {
        benches::MODELS.to_vec()
    };
    let types: &[&str] = if quick { &["f32"] } else { &["f32", "f64"] };
    println!(
        "callgrind instructions (x86-64 Ir) per update; `empty` is the loop + call overhead, already subtracted from every other column"
    );
    println!();
    println!(
        "| model | type | generated | generated, settings in RAM | filters only (gen.) | interpreter | filters only (interp.) | hand-written | hand-written, O(1) window | gen./hand | interp./gen. |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for ty in types {
        let base = per_sample(&exe, "empty", "lab_arm", ty);
        for m in &models {
            let v = |variant: &str| per_sample(&exe, variant, m, ty) - base;
            let gen_ = v("generated");
            let ram = v("generated-ram");
            let fg = v("filters-generated");
            let it = v("interpreted");
            let fi = v("filters-interpreted");
            let (hand, fixed) = if *m == "lab_arm" {
                (Some(v("hand")), Some(v("hand-fixed")))
            } else {
                (None, None)
            };
            let f = |x: Option<f64>| x.map_or("—".to_string(), |x| format!("{x:.1}"));
            println!(
                "| {m} | {ty} | {gen_:.1} | {ram:.1} | {fg:.1} | {it:.1} | {fi:.1} | {} | {} | {} | {:.2}× |",
                f(hand),
                f(fixed),
                hand.map_or("—".to_string(), |h| format!("{:.3}×", gen_ / h)),
                it / gen_
            );
        }
        println!("\n(`empty` overhead, {ty}: {base:.1} instructions per sample)\n");
    }
    // BENCHMARKS.md §7.1: the output-error bank against the paper's estimator.
    println!(
        "| model | type | oe (generated, default) | oe with change detection | iv (generated) | paper's estimator (interpreted: its form is not generated) | oe / paper | oe / iv |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for ty in types {
        let base = per_sample(&exe, "empty", "lab_arm", ty);
        for m in &models {
            let v = |variant: &str| per_sample(&exe, variant, m, ty) - base;
            let method = flexid::reproduce::load(m)
                .expect("shipped model")
                .estimator
                .method;
            if method != model_derive::Method::Oe {
                println!(
                    "| {m} | {ty} | — (the file's method is {}) | | | | | |",
                    method.as_str()
                );
                continue;
            }
            let oe = v("generated-oe");
            let det = v("generated-oe-detect");
            let iv = v("generated");
            let paper = v("paper");
            println!(
                "| {m} | {ty} | {oe:.1} | {det:.1} | {iv:.1} | {paper:.1} | {:.2}× | {:.2}× |",
                oe / paper,
                oe / iv
            );
        }
    }
}

// ---------------------------------------------------------------- sizes

fn sizes() {
    use std::mem::{size_of, size_of_val};
    println!(
        "| model | type | Filters B | Estimator B | of which window B | stopping rule + config B (Estimator − Filters) |"
    );
    println!("|---|---|---|---|---|---|");
    macro_rules! row {
        ($name:ident) => {{
            use runtime::models::$name as m;
            macro_rules! ty {
                ($t:ident) => {{
                    let f = size_of::<m::$t::Filters>();
                    let e = size_of::<m::$t::Estimator>();
                    let w = size_of::<[$t; m::WINDOW]>();
                    println!(
                        "| {} | {} | {f} | {e} | {w} ({} × {}) | {} |",
                        stringify!($name),
                        stringify!($t),
                        m::WINDOW,
                        size_of::<$t>(),
                        e - f
                    );
                }};
            }
            ty!(f32);
            ty!(f64);
        }};
    }
    with_models!(row);
    println!();
    println!(
        "| piece | f32 B | f64 B |\n|---|---|---|\n| runtime::Config | {} | {} |\n| runtime::Status | {} | {} |\n| runtime::Step (returned per sample) | {} | {} |\n| hand-written single-mass, two-pass window | {} | {} |\n| hand-written single-mass, O(1) fixed-point window | {} | {} |\n| interpreter: Estimator<InterpretedFilters, Vec> (+ heap: lab_arm window {} / {} B, sections {} / {} B) | {} | {} |",
        size_of::<runtime::Config<f32>>(),
        size_of::<runtime::Config<f64>>(),
        size_of::<runtime::Status<f32>>(),
        size_of::<runtime::Status<f64>>(),
        size_of::<runtime::Step<f32>>(),
        size_of::<runtime::Step<f64>>(),
        size_of::<Hand<f32>>(),
        size_of::<Hand<f64>>(),
        size_of::<HandFixed<f32>>(),
        size_of::<HandFixed<f64>>(),
        40 * 4,
        40 * 8,
        3 * (20 + 8),
        3 * (40 + 16),
        size_of::<interp::Interpreted<f32>>(),
        size_of::<interp::Interpreted<f64>>(),
    );
    println!();
    println!(
        "| adaptive controller (runtime::adaptive) | type | AdaptiveController B | of which Estimator B | references to GAINS, NOMINAL and LOOP B (those in flash) | controller's own state B |"
    );
    println!("|---|---|---|---|---|---|");
    macro_rules! adaptive {
        ($name:ident) => {{
            use runtime::models::$name as m;
            macro_rules! ty {
                ($t:ident) => {{
                    let a = size_of::<m::$t::Adaptive>();
                    let e = size_of::<m::$t::Estimator>();
                    // The controller holds `&'static`s to GAINS, NOMINAL and
                    // LOOP (flash), not copies.
                    let g = size_of::<&'static [runtime::GainRow<$t>; m::$t::GAINS.len()]>()
                        + size_of::<&'static runtime::GainRow<$t>>()
                        + size_of::<&'static runtime::LoopConfig<$t>>();
                    let flash = size_of_val(&m::$t::GAINS)
                        + size_of_val(&m::$t::NOMINAL)
                        + size_of_val(&m::$t::LOOP);
                    println!(
                        "| {} | {} | {a} | {e} | {g} ({} rows; {flash} B) | {} |",
                        stringify!($name),
                        stringify!($t),
                        m::$t::GAINS.len(),
                        a - e - g
                    );
                }};
            }
            ty!(f32);
            ty!(f64);
        }};
    }
    adaptive!(lab_arm);
    adaptive!(aluminium_strip);
}

// ---------------------------------------------------------------- throughput

fn throughput(runs: usize, threads: usize, quick: bool) {
    use flexid::scenario::{Loop, run};
    use simulator::{PlantKind, Reference, TABLE1_PAYLOADS};
    let m = model_derive::Model::from_path(&benches::models_dir().join("lab_arm.toml"))
        .expect("lab_arm.toml");
    let d = discretized("lab_arm");
    // Exactly the `flexid` variant of `flexid::reproduce::table8`.
    let scenario = |payload: f64, seed: u64, stop: bool| {
        let mut sc = flexid::reproduce::open_loop(&m, payload, PlantKind::Single, 2.0);
        sc.reference = Reference::Step { angle: 1.0 };
        sc.outer = Loop::Adaptive;
        sc.measurement.noise_variance = 1e-5;
        sc.measurement.seed = seed + 1;
        sc.stop_at_convergence = stop;
        sc
    };
    println!(
        "Table 8 setup (flexid variant of flexid::reproduce::table8): lab_arm estimator (f64, generated) in the adaptive PD loop, single-mass plant, 1 rad step, noise variance 1e-5 (N m)² on Γc, 2 s; {runs} runs = the 5 Table 1 payloads × {} seeds, {threads} threads (std::thread::scope)",
        runs.div_ceil(5)
    );
    println!();
    println!("| runs end | runs | threads | wall | runs/s | converged |");
    println!("|---|---|---|---|---|---|");
    for stop in [true, false] {
        let next = AtomicUsize::new(0);
        let converged = AtomicUsize::new(0);
        let samples = AtomicUsize::new(0);
        let t0 = Instant::now();
        std::thread::scope(|s| {
            for _ in 0..threads {
                s.spawn(|| {
                    loop {
                        let k = next.fetch_add(1, Ordering::Relaxed);
                        if k >= runs {
                            break;
                        }
                        let per = runs.div_ceil(5);
                        let payload = TABLE1_PAYLOADS[(k / per).min(4)];
                        let o =
                            run::<f64>(&d, &scenario(payload, (k % per) as u64, stop), None, false)
                                .expect("scenario runs");
                        if o.converged {
                            converged.fetch_add(1, Ordering::Relaxed);
                            samples.fetch_add(
                                (o.time_s.unwrap_or(0.0) / m.period).round() as usize + 1,
                                Ordering::Relaxed,
                            );
                        }
                    }
                });
            }
        });
        let wall = t0.elapsed().as_secs_f64();
        let conv = converged.load(Ordering::Relaxed);
        println!(
            "| {} | {runs} | {threads} | {wall:.3} s | {:.0} | {conv} (mean stop {:.3} s) |",
            if stop {
                "at convergence (as Table 8)"
            } else {
                "after the full 2 s (1001 samples)"
            },
            runs as f64 / wall,
            samples.load(Ordering::Relaxed) as f64 / conv.max(1) as f64 * m.period,
        );
    }
    // The command itself: both variants (paper, flexid), rayon.
    let seeds = runs.div_ceil(5);
    let t0 = Instant::now();
    let rows = flexid::reproduce::table8(seeds, &|_, _| {}).expect("table8");
    println!(
        "\n`flexid::reproduce::table8({seeds})` ({} runs: 5 payloads × 3 methods (paper, flexid, iv) × {seeds} seeds, rayon): {:.3} s wall",
        rows.iter().map(|r| r.runs).sum::<usize>(),
        t0.elapsed().as_secs_f64()
    );
    // Where one run's time goes (single thread).
    let n = if quick { 5 } else { 300 };
    let sc = scenario(TABLE1_PAYLOADS[1], 7, false);
    let t0 = Instant::now();
    for _ in 0..n {
        black_box(simulator::Simulation::new(&sc.plant, m.period).expect("plant"));
    }
    let setup = t0.elapsed().as_secs_f64() / n as f64;
    let mut sim = simulator::Simulation::new(&sc.plant, m.period).expect("plant");
    let mut sensor = simulator::Sensor::new(&sc.measurement);
    let steps = if quick { 1000 } else { 200_000 };
    let mut buf = Vec::with_capacity(steps);
    let r = Reference::Ramp { rate: 1.0 };
    let t0 = Instant::now();
    for k in 0..steps {
        buf.push(sensor.measure(&sim.sample()));
        let t = (k % 1000) as f64 * m.period;
        sim.advance(r.at(t), r.at(t + m.period));
    }
    let plant = t0.elapsed().as_secs_f64() / steps as f64;
    let mut est = flexid::engine::estimator_for::<f64>(&d, None);
    let t0 = Instant::now();
    for &(a, b) in &buf {
        black_box(est.update(black_box(a), black_box(b)));
    }
    let estimator = t0.elapsed().as_secs_f64() / steps as f64;
    let t0 = Instant::now();
    for _ in 0..n {
        black_box(flexid::engine::estimator_for::<f64>(&d, None));
    }
    let est_setup = t0.elapsed().as_secs_f64() / n as f64;
    println!(
        "\none thread: Simulation::new {:.2} µs, estimator_for {:.2} µs per run; per sample: plant advance + sensor {:.1} ns, estimator update (host engine, f64) {:.1} ns",
        setup * 1e6,
        est_setup * 1e6,
        plant * 1e9,
        estimator * 1e9
    );
}

// ---------------------------------------------------------------- scaling

fn scaling_table(quick: bool) {
    let ns: &[usize] = if quick {
        // n = 16 is where the eigenvalue zeros first failed 1e−9 (2.7e−6
        // before the certified roots): kept in the smoke run as a guard.
        &[1, 2, 4, 16]
    } else {
        &[1, 2, 4, 8, 16, 32]
    };
    println!("{}", scaling::header());
    for &n in ns {
        let reps = if quick || n >= 16 { 1 } else { 5 };
        let r = scaling::measure(n, reps, if quick { 60 } else { 400 });
        println!("{}", scaling::line(&r));
    }
}
