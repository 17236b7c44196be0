//! Property tests.
//!
//! 1. **A model identifies its own plant.** For random beams and payloads,
//!    the estimator derived from a model file written with those values, run
//!    on the noise-free lumped plant of the same beam (`PlantKind::Lumped(n)`,
//!    exact matrix-exponential discretisation, 1 rad/s ramp, 4 s), recovers
//!    the payload.
//! 2. **The model parser never panics**, on arbitrary text and on mutated
//!    valid files, and every error message starts with the file label.
//!
//! ## Ranges
//!
//! E 50–200 GPa, solid rod of radius 0.5–3 mm, l 0.3–1.5 m, density
//! 1500–3000 kg/m³ (m_b = ρπr²l: 0.35 g to 127 g), n = 1–6, payload 2–30 ×
//! m_b, T = 1–2 ms. The loaded first mode then spans ≈ 0.1–250 rad/s and the
//! unloaded beam's first mode (n ≥ 2) ≈ 2–2000 rad/s.
//!
//! ## The cutoff: 10 rad/s, not a fraction of the first mode
//!
//! Noise-free, m·D̃ = Ñ holds at every frequency, so the filter does not have
//! to pass the payload's mode; it only has to keep the start-up transient and
//! the higher modes out of the estimate and to let it settle within the run.
//! A fraction of the loaded first mode (tried: 0.5 ω₁) puts the cutoff as
//! low as 0.05 rad/s: 186 of 2000 arms were then refused by the f32 pole
//! check (poles within 5 % of the unit circle at T = 1–2 ms, correctly) and
//! the filter lag 2/ω_f exceeds any run. 10 rad/s is the paper's and the
//! shipped models' value, is accepted for every arm, and lets every accepted
//! run converge within 1.3 s.
//!
//! ## Measured (2000 arms, `measure_identification_error`, deterministic seed)
//!
//! The model's own estimator: `method` is the default (`oe`, the
//! output-error bank; the filter is irrelevant to it), or `iv` / `lsq`
//! (`FLEXID_PROP_METHOD=iv|lsq`). |error| of the converged estimate and of
//! the running estimate at the end of the 4 s run, relative to the payload.
//! ω₁: the loaded arm's first mode; ω_u1: the unloaded beam's first mode.
//!
//! | filter, method | arms | converged | converged: max over ω₁ < 0.5 / 0.5–1 / 1–2 / ≥ 2 rad/s | end of run: max |
//! |---|---|---|---|---|
//! | oe (default; K = 20 over [m_b/2, 50 m_b]) | 2000 | 2000, all by 0.20 s | max 1.6e-3 over all ω₁ (median 6.7e-5, 99.9 % 6.9e-4) | unreliable: see failure 4 |
//! | default filter, iv | 2000 | 2000 | 3.0e-2 / 1.2e-2 / 3.3e-3 / 1.0e-3 | 5.3e-3 |
//! | default filter, lsq | 2000 | 2000 | 3.7e-2 / 1.5e-2 / 7.3e-3 / 2.8e-3 | 5.8e-3 (2.5e-3 without an aliased mode) |
//! | `extra_cutoff` = ω_f, iv | 2000 | 2000 | max 4.1e-2 | 5.3e-3 |
//! | `extra_cutoff` = ω_f, lsq | 2000 | 2000 | max 4.0e-2 | 2.6e-3 |
//!
//! **Fixed: failure 1 (the default filter on very flexible arms).** The
//! first measurement (before the fix) had the extra 2n − 2 filter poles all at
//! 0.6/T (≈ 300–600 rad/s): the stable form's factor d(σ)/d(0), whose roots
//! are the unloaded beam's modes, then amplified everything between ω_u1 and
//! 0.6/T by up to (ω/ω_u1)^(2n−2), and on arms with ω_u1 ≲ ω_f (n ≥ 2) Ñ and
//! D̃ were dominated by the start-up transient and the ringing higher modes:
//! with iv 24 of 2000 arms converged more than 10 % off (up to +1300 %), with
//! lsq 67 did not converge and 3 converged falsely at ≈ 0 kg. The default
//! now puts pole pair k at min(ω_uk, 0.6/T)
//! (`model_derive::estimator::default_extra_poles`): every factor
//! (1 + s²/ω_uk²)(p_k/(s + p_k))² has magnitude ≤ 1, so nothing is amplified,
//! and every arm is identified (table above; the old reproducers are
//! [`default_filter_on_a_very_flexible_arm`]). The Tables 2–6 results of the
//! shipped models moved by ≤ 0.02 points (Table 6, 21.34 g: +3.40 → +3.38 %).
//!
//! **Failure 2 (iv's running estimate after the excitation).** The
//! instrument z = d_θ·θm vanishes once the ramp runs at constant speed, the
//! forgetting sums ΣÑz and ΣD̃z decay to nothing, and the running estimate
//! can drift (end-of-run errors up to 5.3e-3 where lsq ends within 2.5e-3).
//! The converged value is frozen before that, so only the running estimate
//! after convergence is affected; it is not asserted.
//!
//! **Failure 3 (the stopping rule fires early on slow arms).** Converged
//! errors above 1 % occur only for ω₁ < 1 rad/s (a loaded first mode with a
//! period of 6–18 s, payloads up to 30 × m_b): the rule (window std below
//! 1e-3 of the estimate over 40 samples, 40–80 ms) fires while the estimate
//! still drifts slowly, though it ends within 1e-4 of the payload.
//!
//! **Failure 4 (oe's running estimate long after the excitation).** The
//! bank's predictors are undamped and run from rest: far from the start,
//! a hypothesis's phase error grows with t and the cost J(m) becomes
//! multimodal between hypotheses, so the interpolated minimum is no longer
//! the payload (end-of-run errors up to 98 %, no estimate at all on 181 of
//! 2000 arms, n = 1 included). The stopping rule fires within 0.2 s on every
//! arm, on a converged value within 0.16 %, which is then frozen; only the
//! running estimate (plots, `--horizon` far beyond the maneuver) is affected.
//!
//! ## Tolerances asserted
//!
//! - The default estimator (oe), every arm: converged within the run, with
//!   |converged error| < 1 % (6 × the measured maximum 1.6e-3).
//! - iv with the default filter, every arm: converged within the run, with
//!   |converged error| < 5 % (1.7 × the measured maximum 3.0 %, failure 3
//!   sets it), and < 1 % where ω₁ ≥ 1 rad/s (3 × the measured 3.3e-3; lsq's
//!   7.3e-3 fits too).
//! - Every arm with every pole at ω_f: converged within the run with
//!   |converged error| < 10 % (2.4 × the measured 4.1e-2; failure 3 sets
//!   this one), and, when no plant mode lies above the Nyquist frequency
//!   π/T, lsq's end-of-run estimate within 1 % (3.8 × the measured 2.6e-3):
//!   the filters identify the arm. iv's end-of-run estimate is not asserted
//!   (failure 2). Found with 20 × the cases and another seed: a short stiff
//!   arm (l = 0.34 m, n = 5, T = 1.02 ms) whose top mode, 6149 rad/s, is
//!   above π/T = 3074 rad/s rings undamped and aliased: the converged value
//!   is within 0.16 %, the end-of-run estimate −9 % (iv) / −14 % (lsq);
//!   at T = 0.5 ms lsq ends within 1.1e-4. An undamped aliased mode is
//!   outside what a sampled estimator can be asked to handle.
//!
//! The seed is fixed (override with `PROPTEST_RNG_SEED=<n>` or `random`,
//! scale the case counts with `FLEXID_PROP_SCALE`) so that CI checks the
//! same arms every run; the margins above are for other seeds.

use flexid::scenario::{Loop, Scenario, run};
use model_derive::model::Model;
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::{Config, RngSeed, TestRunner};
use simulator::{Measurement, PlantConfig, PlantKind, Reference, natural_frequencies};
use std::path::Path;

// ------------------------------------------------------------ identification

/// One random arm.
#[derive(Clone, Debug)]
struct Arm {
    /// E, Pa.
    youngs: f64,
    /// r, m (solid rod).
    radius: f64,
    /// l, m.
    length: f64,
    /// ρ, kg/m³ (gives m_b = ρ π r² l).
    density: f64,
    /// n lumped masses.
    n: usize,
    /// payload / m_b.
    ratio: f64,
    /// T, s.
    period: f64,
}

impl Arm {
    fn beam_mass(&self) -> f64 {
        self.density * std::f64::consts::PI * self.radius * self.radius * self.length
    }
    fn payload(&self) -> f64 {
        self.ratio * self.beam_mass()
    }
    /// The model file (`{:e}` prints the shortest text that parses back to
    /// the same f64, so file and plant agree to the last bit): the n-mass
    /// beam's own bank, ζ known (the plant is that beam, undamped).
    fn toml(&self, cutoff: f64, poles: Poles) -> String {
        let mut text = format!(
            "[beam]\nlength = {:e}\nyoungs_modulus = {:e}\nradius = {:e}\nmasses = {}\nmass = {:e}\n\
             damping = 0.0\n[sampling]\nperiod = {:e}\n[estimator]\nbeam_model = \"lumped\"\n\
             [filter]\ncutoff = {:e}\n",
            self.length,
            self.youngs,
            self.radius,
            self.n,
            self.beam_mass(),
            self.period,
            cutoff
        );
        if let Poles::Extra(k) = poles {
            text.push_str(&format!("extra_cutoff = {:e}\n", k * cutoff));
        }
        text
    }
}

fn arm() -> impl Strategy<Value = Arm> {
    (
        50e9..200e9f64,
        0.5e-3..3e-3f64,
        0.3..1.5f64,
        1500.0..3000.0f64,
        1usize..=6,
        2.0..30.0f64,
        1e-3..2e-3f64,
    )
        .prop_map(|(youngs, radius, length, density, n, ratio, period)| Arm {
            youngs,
            radius,
            length,
            density,
            n,
            ratio,
            period,
        })
}

/// The filter of the model file.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Poles {
    /// `extra_cutoff` left to its default (0.6/T).
    Default,
    /// `extra_cutoff = k · cutoff`.
    Extra(f64),
}

const CUTOFF: f64 = 10.0;
const DURATION: f64 = 4.0;

/// What one identification gave.
#[derive(Clone, Debug)]
#[allow(dead_code)] // read through Debug in failure messages
struct Identified {
    /// The loaded first mode, rad/s.
    omega1: f64,
    /// The highest plant mode, rad/s.
    omega_max: f64,
    /// The unloaded beam's lowest mode, rad/s (n ≥ 2).
    unloaded1: Option<f64>,
    /// (converged estimate − payload)/payload, None when it did not converge.
    rel_error: Option<f64>,
    /// (last estimate − payload)/payload at the end of the run.
    final_error: f64,
    /// When it converged, s.
    time_s: Option<f64>,
}

/// `FLEXID_PROP_METHOD` (lsq | ratio | iv), for the measurement.
fn method_from_env() -> Option<runtime::Method> {
    match std::env::var("FLEXID_PROP_METHOD").ok().as_deref() {
        Some("lsq") => Some(runtime::Method::Lsq),
        Some("ratio") => Some(runtime::Method::Ratio),
        Some("iv") => Some(runtime::Method::Iv),
        _ => None,
    }
}

/// Runs the arm's model (`method`: None = the model's own) on its plant.
fn identify(
    a: &Arm,
    cutoff: f64,
    poles: Poles,
    duration: f64,
    method: Option<runtime::Method>,
) -> Result<Identified, String> {
    let text = a.toml(cutoff, poles);
    let mut m =
        Model::from_str_named(&text, "<property>", "prop_arm").map_err(|e| e.to_string())?;
    // Its own plant: for n = 1 the massless beam, which has no beam mass
    // for the default m_b/4 correction to remove.
    if m.beam.masses == 1 {
        m.estimator.beam_mass_correction = 0.0;
    }
    let d = estimator_codegen::discretize_default(&m).map_err(|e| e.to_string())?;
    let plant = PlantConfig::new(m.plant_beam(), a.payload(), PlantKind::Lumped(a.n));
    let w = natural_frequencies(&plant).map_err(|e| e.to_string())?;
    let sc = Scenario {
        plant,
        reference: Reference::Ramp { rate: 1.0 },
        duration,
        measurement: Measurement {
            noise_variance: 0.0,
            seed: 0,
            encoder_step: None,
        },
        outer: Loop::Open,
        stop_at_convergence: false,
        fault: None,
    };
    let o = run::<f64>(&d, &sc, method, true)?;
    let p = a.payload();
    let last = o.rows.last().map_or(f64::NAN, |r| r.estimate);
    Ok(Identified {
        omega1: w[0],
        omega_max: w.last().copied().unwrap_or(f64::NAN),
        unloaded1: d.modes.first().copied(),
        rel_error: o.converged.then(|| (o.estimate_kg - p) / p),
        final_error: (last - p) / p,
        time_s: o.time_s,
    })
}

/// `cases` times `FLEXID_PROP_SCALE` (default 1), for longer local runs.
fn scaled(cases: u32) -> u32 {
    let k: f64 = std::env::var("FLEXID_PROP_SCALE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1.0);
    ((cases as f64 * k).round() as u32).max(1)
}

/// A fixed seed, so that CI checks the same cases every run, unless
/// `PROPTEST_RNG_SEED` gives one (a number, or `random`).
fn seeded(cases: u32, default_seed: u64) -> Config {
    let seed = match std::env::var("PROPTEST_RNG_SEED").ok().as_deref() {
        Some("random") => RngSeed::Random,
        Some(s) => RngSeed::Fixed(s.parse().unwrap_or(default_seed)),
        None => RngSeed::Fixed(default_seed),
    };
    Config {
        cases: scaled(cases),
        rng_seed: seed,
        failure_persistence: None,
        ..Config::default()
    }
}

proptest! {
    #![proptest_config(seeded(192, 0x00F1_E71D))]

    /// The default estimator (the output-error bank) on every arm.
    #[test]
    fn default_estimator_identifies_its_own_plant(a in arm()) {
        let r = identify(&a, CUTOFF, Poles::Default, DURATION, None);
        prop_assert!(r.is_ok(), "{a:?}: {r:?}");
        let r = r.unwrap();
        let e = r.rel_error;
        prop_assert!(e.is_some(), "did not converge: {a:?} {r:?}");
        prop_assert!(e.unwrap().abs() < 0.01, "converged error: {a:?} {r:?}");
    }

    /// The equation-error estimator (iv) with the default filter on every
    /// arm (module docs).
    #[test]
    fn default_filter_identifies_its_own_plant(a in arm()) {
        let r = identify(&a, CUTOFF, Poles::Default, DURATION, Some(runtime::Method::Iv));
        prop_assert!(r.is_ok(), "{a:?}: {r:?}");
        let r = r.unwrap();
        let e = r.rel_error;
        prop_assert!(e.is_some(), "did not converge: {a:?} {r:?}");
        let e = e.unwrap().abs();
        prop_assert!(e < 0.05, "converged error: {a:?} {r:?}");
        if r.omega1 >= 1.0 {
            prop_assert!(e < 0.01, "converged error (ω₁ ≥ 1 rad/s): {a:?} {r:?}");
        }
    }

    /// Every arm, with all 2n filter poles at the cutoff.
    #[test]
    fn every_arm_identified_with_all_poles_at_the_cutoff(a in arm()) {
        let r = identify(&a, CUTOFF, Poles::Extra(1.0), DURATION, Some(runtime::Method::Iv));
        prop_assert!(r.is_ok(), "{a:?}: {r:?}");
        let r = r.unwrap();
        let e = r.rel_error;
        prop_assert!(e.is_some(), "did not converge: {a:?} {r:?}");
        prop_assert!(e.unwrap().abs() < 0.10, "converged error: {a:?} {r:?}");
        // The filters themselves: lsq's running estimate at the end (iv's
        // is not reliable once the excitation is over, failure 2), when no
        // undamped plant mode rings above the Nyquist frequency (aliased).
        if r.omega_max < std::f64::consts::PI / a.period {
            let l = identify(&a, CUTOFF, Poles::Extra(1.0), DURATION, Some(runtime::Method::Lsq));
            prop_assert!(l.is_ok(), "{a:?}: {l:?}");
            let l = l.unwrap();
            prop_assert!(l.final_error.abs() < 0.01, "lsq end-of-run error: {a:?} {l:?}");
        }
    }
}

/// Failure 1 of the module docs (fixed), reproduced (10 s runs, default method iv):
/// (1) a 1.42 m, 0.59 mm-radius rod (E = 60.7 GPa, m_b = 4.57 g, ω_u1 =
/// 2.55 rad/s, below the 10 rad/s cutoff), n = 6, payload 71.2 g (15.6 m_b),
/// T = 1.104 ms: converges after 64 ms to 1.3e-6 kg (−100 %), iv and lsq
/// alike; (2) n = 6, E = 155.8 GPa, r = 0.93 mm, l = 1.47 m, ω_u1 = 7.0
/// rad/s: lsq does not converge in 10 s (iv does, within 2 %); (3) n = 5,
/// E = 133.1 GPa, r = 0.575 mm, l = 1.225 m, ω_u1 = 5.4 rad/s, payload
/// 17.3 m_b, T = 1.98 ms: iv converges at 2.54 s to +1300 %, lsq does not
/// converge. With `extra_cutoff = cutoff` all three converge within 5 %.
/// All three are identified within 2 % since the default extra poles track
/// the unloaded modes.
#[test]
fn default_filter_on_a_very_flexible_arm() {
    let arms = [
        Arm {
            youngs: 60650151009.32901,
            radius: 0.0005896926750926406,
            length: 1.4223115741226617,
            density: 2942.435174085946,
            n: 6,
            ratio: 15.569320286548384,
            period: 0.0011044953355362703,
        },
        Arm {
            youngs: 155841777083.7449,
            radius: 0.0009289200186909994,
            length: 1.4718897320456559,
            density: 2170.3719316445704,
            n: 6,
            ratio: 7.303313814380607,
            period: 0.0014435933440249313,
        },
        Arm {
            youngs: 133097630290.00465,
            radius: 0.0005748798022680202,
            length: 1.2252046725555958,
            density: 2600.657976735136,
            n: 5,
            ratio: 17.29538321080864,
            period: 0.0019791006222843726,
        },
    ];
    let mut failures = Vec::new();
    for a in &arms {
        // The same arm is identified once every pole is at the cutoff.
        let good = identify(
            a,
            CUTOFF,
            Poles::Extra(1.0),
            10.0,
            Some(runtime::Method::Iv),
        )
        .unwrap();
        assert!(good.rel_error.is_some_and(|e| e.abs() < 0.05), "{good:?}");
        let r = identify(a, CUTOFF, Poles::Default, 10.0, Some(runtime::Method::Iv)).unwrap();
        if !r.rel_error.is_some_and(|e| e.abs() < 0.02) {
            failures.push(format!("{a:?}: {r:?}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

fn quantiles(v: &mut [f64]) -> String {
    if v.is_empty() {
        return "none".into();
    }
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    format!(
        "median {:.2e}, 90 % {:.2e}, 99 % {:.2e}, 99.9 % {:.2e}, max {:.2e}",
        q(0.5),
        q(0.9),
        q(0.99),
        q(0.999),
        q(1.0)
    )
}

/// The measurement behind the tolerances (run with `--ignored --nocapture`):
/// the error distribution over `FLEXID_PROP_CASES` (default 200) random arms
/// for three filters; `FLEXID_PROP_VERBOSE=1` prints every arm.
#[test]
#[ignore = "measurement, not a check"]
fn measure_identification_error() {
    let env = |k: &str| std::env::var(k).ok().and_then(|s| s.parse::<f64>().ok());
    let cases = env("FLEXID_PROP_CASES").unwrap_or(200.0) as u32;
    let duration = env("FLEXID_PROP_DURATION").unwrap_or(DURATION);
    let verbose = std::env::var_os("FLEXID_PROP_VERBOSE").is_some();
    for poles in [Poles::Default, Poles::Extra(1.0), Poles::Extra(3.0)] {
        let mut runner = TestRunner::deterministic();
        let strat = arm();
        let (mut conv, mut fin, mut times, mut bad) = (vec![], vec![], vec![], vec![]);
        let mut refused = 0;
        for _ in 0..cases {
            let a = strat.new_tree(&mut runner).unwrap().current();
            match identify(&a, CUTOFF, poles, duration, method_from_env()) {
                Ok(r) => {
                    if verbose {
                        println!("CASE {poles:?} {a:?} {r:?}");
                    }
                    fin.push(r.final_error.abs());
                    match (r.rel_error, r.time_s) {
                        (Some(e), Some(t)) => {
                            conv.push(e.abs());
                            times.push(t);
                            if e.abs() > 0.01 {
                                bad.push(format!("wrong {e:+.3e}: {a:?} {r:?}"));
                            }
                        }
                        _ => bad.push(format!("no convergence: {a:?} {r:?}")),
                    }
                }
                Err(e) => {
                    refused += 1;
                    bad.push(format!("refused: {a:?}: {e}"));
                }
            }
        }
        println!(
            "== {poles:?}, {duration} s: {} converged, {} not, {refused} refused",
            conv.len(),
            cases as usize - conv.len() - refused
        );
        println!("   converged |rel error|: {}", quantiles(&mut conv));
        println!("   final     |rel error|: {}", quantiles(&mut fin));
        println!("   convergence time (s):  {}", quantiles(&mut times));
        for b in &bad {
            println!("   {b}");
        }
    }
}

// ------------------------------------------------------------ the parser

const LABEL: &str = "prop/arm model ü.toml";

/// Parses and, when the model is valid and small enough, discretises: none
/// of it may panic, and every error names the label first.
///
/// The derivation is exact (rationals) and its cost grows steeply with n
/// (measured at opt-level 1: n = 8 0.09 s, n = 16 1.9 s, n = 32 133 s and
/// then an error "section gains do not reproduce the path (ratio NaN+NaNi)"),
/// so only models with n ≤ 8 are discretised here.
fn check_parse(text: &str, label: &str, stem: &str) -> Result<(), TestCaseError> {
    match Model::from_str_named(text, label, stem) {
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(
                msg.starts_with(label),
                "{msg:?} does not start with {label:?}"
            );
            prop_assert_eq!(&e.file, label);
            if let Some(loc) = &e.location {
                prop_assert!(loc.line >= 1 && loc.column >= 1, "{msg}");
                prop_assert!(loc.line <= text.lines().count().max(1) + 1, "{msg}");
            }
        }
        Ok(m) => {
            prop_assert_eq!(&m.file, label);
            if m.beam.masses <= 8 {
                match discretize_within(&m, DISCRETIZE_TIMEOUT) {
                    None => prop_assert!(
                        false,
                        "discretize_default did not return within {DISCRETIZE_TIMEOUT:?}:\n{text}"
                    ),
                    Some(Err(msg)) => prop_assert!(
                        msg.starts_with(label),
                        "{msg:?} does not start with {label:?}"
                    ),
                    Some(Ok(())) => {}
                }
            }
        }
    }
    Ok(())
}

const DISCRETIZE_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(20);

/// `discretize_default` on another thread: None when it has not returned
/// within `limit` (the thread is left running; the process ends it).
fn discretize_within(m: &Model, limit: std::time::Duration) -> Option<Result<(), String>> {
    let (tx, rx) = std::sync::mpsc::channel();
    let m = m.clone();
    std::thread::spawn(move || {
        let r = estimator_codegen::discretize_default(&m)
            .map(|_| ())
            .map_err(|e| e.to_string());
        let _ = tx.send(r);
    });
    rx.recv_timeout(limit).ok()
}

/// Found by `parser_never_panics_on_mutated_valid_files`: a valid file with
/// n = 3, `discretization = "zoh"` and an absurd but finite
/// beam (mass ≥ about 1e180 kg, or `stiffness = 6.57e-139`) never returns
/// from `discretize_default`:
/// `estimator_codegen::discretize::eig` calls nalgebra's
/// `complex_eigenvalues`, whose Schur iteration has no iteration limit and
/// does not converge on that matrix. `flexid derive` and the runtime's build
/// script hung the same way. Fixed: `model_derive::roots::general_eigenvalues`
/// bounds nalgebra's iteration (NaN eigenvalues on failure, refused with an
/// error), and such a beam is refused up front (ω outside 1e-6…1e12 rad/s,
/// naming the keys).
#[test]
fn zoh_discretization_terminates_on_a_huge_mass() {
    let text = "[beam]\nlength = 0.7\nyoungs_modulus = 123.0e9\nradius = 1.4e-3\nmasses = 3\n\
                mass = 1e187\n[sampling]\nperiod = 0.002\n[filter]\ncutoff = 10.0\n\
                discretization = \"zoh\"\n";
    let m = Model::from_str_named(text, "zoh_hang.toml", "zoh_hang").unwrap();
    let r = discretize_within(&m, DISCRETIZE_TIMEOUT);
    assert!(
        r.is_some(),
        "discretize_default did not return within {DISCRETIZE_TIMEOUT:?}"
    );
    let e = r.unwrap().unwrap_err();
    assert!(
        e.starts_with("zoh_hang.toml") && e.contains("beam.mass"),
        "{e}"
    );
    // The shipped models, which failed with zoh for n ≥ 2 (a complex zero
    // pair found no second-order pole group), now discretise with it.
    for name in ["lab_arm_two_mass", "lab_arm_eight_mass", "aluminium_strip"] {
        let mut m = Model::from_path(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../models/{name}.toml")),
        )
        .unwrap();
        m.filter.discretization = model_derive::model::Discretization::Zoh;
        estimator_codegen::discretize_default(&m).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

/// Found by `parser_never_panics_on_mutated_valid_files` in CI:
/// `lab_arm.toml` with `youngs_modulus = 3.455443920505741e290` (finite,
/// valid) made the outer loop's design run for minutes: the design model's
/// mode ω₁ = √(c/(m l²)) ≈ 6.5e140 rad/s, and every candidate observer's
/// matrix exponential scaled and squared hundreds of times. Fixed:
/// `estimator_codegen::controller` refuses ω₁ (at every payload) and 1/α
/// outside 1e-6 … 1e12 rad/s, naming the keys, before any design.
#[test]
fn controller_design_refuses_an_absurd_stiffness_at_once() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/lab_arm.toml");
    let original = std::fs::read_to_string(&path).unwrap();
    // The second case was found by `parser_never_panics_on_mutated_valid_files`
    // after a comment in lab_arm.toml changed (the mutations landed
    // elsewhere): I = 3.8e75 m⁴, ω₁ ≈ 1e44 rad/s, which the derivation
    // accepts and the PD gain search then simulated for minutes. The check
    // now runs before the gain table's design.
    for (key, value) in [
        ("youngs_modulus", "3.455443920505741e290"),
        ("second_moment", "3.8227636386875334e75"),
    ] {
        let text = original
            .lines()
            .map(|l| {
                if l.starts_with(key) {
                    format!("{key} = {value}")
                } else {
                    l.to_string()
                }
            })
            .collect::<Vec<_>>()
            .join("\n");
        let m = Model::from_str_named(&text, "huge_e.toml", "huge_e").unwrap();
        let r = discretize_within(&m, DISCRETIZE_TIMEOUT);
        assert!(
            r.is_some(),
            "{key}: discretize_default did not return within {DISCRETIZE_TIMEOUT:?}"
        );
        let e = r.unwrap().unwrap_err();
        assert!(
            e.starts_with("huge_e.toml")
                && e.contains("beam.youngs_modulus")
                && e.contains("beam.second_moment")
                && e.contains("controller.payloads")
                && e.contains("outside 1e-6"),
            "{key}: {e}"
        );
    }
}

fn valid_files() -> Vec<String> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect();
    files.sort();
    // Every optional key at least once, so that mutations reach them.
    files.push(
        "name = \"every_key\"\ndescription = \"all keys\"\n[beam]\nlength = 0.7\n\
         youngs_modulus = 123.0e9\nradius = 1.4e-3\nmasses = 3\nlambda = 0.1\nstiffness = 1.59\n\
         damping = [0.01, 0.02]\n\
         [sampling]\nperiod = 0.002\n[filter]\ncutoff = 10.0\norder = 6\ndiscretization = \"zoh\"\n\
         extra_cutoff = 300.0\n[estimator]\nwindow = 40\nsigma_limit = 1.0e-3\n\
         relative_limit = 1.0e-3\ninitial = -2.0\nbeam_mass_correction = 0.25\nform = \"stable\"\n\
         method = \"ratio\"\nforgetting = 0.99\nbank_forgetting = 0.999\nmodes = 2\n\
         min_excitation = 0.0\n[controller]\n\
         motor_time_constant = 0.02\nsettling_time = 1.0\nnominal_payload = 0.06\n\
         payloads = [0.02, 0.06, 0.1]\n[sensors]\ngauge_gain = 1.0\n"
            .to_string(),
    );
    files
}

/// Values a mutation puts on the right of `=`.
fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(vec![
            "0",
            "-0.0",
            "-1",
            "1",
            "2",
            "64",
            "65",
            "4096",
            "4097",
            "1e-300",
            "1e300",
            "1e400",
            "-1e400",
            "nan",
            "inf",
            "-inf",
            "+inf",
            "9223372036854775807",
            "-9223372036854775808",
            "0x10",
            "1_000",
            "3.14159",
            "\"text\"",
            "\"\"",
            "\"tustin\"",
            "\"paper\"",
            "\"zoh\"",
            "\"lsq\"",
            "\"ratio\"",
            "\"stable\"",
            "true",
            "[]",
            "[1, 2]",
            "[0.3, 0.2]",
            "[1e400]",
            "{}",
            "{ a = 1 }",
            "\"\u{1F600}\"",
            "1979-05-27",
            "'lit'",
            "\"\"\"multi\nline\"\"\"",
            "",
            "=",
            "[",
            "\"unterminated",
        ])
        .prop_map(str::to_string),
        any::<f64>().prop_map(|x| format!("{x:e}")),
        any::<i64>().prop_map(|x| x.to_string()),
        "\\PC{0,12}",
    ]
}

#[derive(Clone, Debug)]
enum Mutation {
    /// Delete line i (mod the number of lines).
    Delete(usize),
    /// Replace the value of line i by v (or the whole line if it has no `=`).
    Replace(usize, String),
    /// Insert `key = v` before line i.
    Insert(usize, String, String),
    /// Duplicate line i.
    Duplicate(usize),
    /// Cut the text at a character position.
    Truncate(usize),
    /// Insert one character at a character position.
    Char(usize, char),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let key = prop::sample::select(vec![
        "name",
        "length",
        "youngs_modulus",
        "second_moment",
        "radius",
        "masses",
        "mass",
        "lambda",
        "stiffness",
        "period",
        "cutoff",
        "order",
        "discretization",
        "extra_cutoff",
        "window",
        "sigma_limit",
        "initial",
        "method",
        "form",
        "payloads",
        "unknown_key",
        "[beam]",
        "[sampling]",
        "[filter]",
        "[estimator]",
        "[controller]",
        "[extra]",
        "beam.length",
        "",
    ]);
    prop_oneof![
        any::<usize>().prop_map(Mutation::Delete),
        (any::<usize>(), value()).prop_map(|(i, v)| Mutation::Replace(i, v)),
        (any::<usize>(), key, value()).prop_map(|(i, k, v)| Mutation::Insert(i, k.into(), v)),
        any::<usize>().prop_map(Mutation::Duplicate),
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), any::<char>()).prop_map(|(i, c)| Mutation::Char(i, c)),
    ]
}

fn mutate(text: &str, muts: &[Mutation]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for m in muts {
        let n = lines.len().max(1);
        match m {
            Mutation::Delete(i) => {
                if !lines.is_empty() {
                    lines.remove(i % n);
                }
            }
            Mutation::Replace(i, v) => {
                if let Some(l) = lines.get_mut(i % n) {
                    *l = match l.split_once('=') {
                        Some((k, _)) => format!("{k}= {v}"),
                        None => v.clone(),
                    };
                }
            }
            Mutation::Insert(i, k, v) => {
                let line = if k.starts_with('[') {
                    k.clone()
                } else {
                    format!("{k} = {v}")
                };
                lines.insert(i % (lines.len() + 1), line);
            }
            Mutation::Duplicate(i) => {
                if let Some(l) = lines.get(i % n).cloned() {
                    lines.insert(i % n, l);
                }
            }
            Mutation::Truncate(i) => {
                let joined = lines.join("\n");
                let count = joined.chars().count();
                let cut: String = joined.chars().take(i % (count + 1)).collect();
                lines = cut.lines().map(str::to_string).collect();
            }
            Mutation::Char(i, c) => {
                let joined = lines.join("\n");
                let mut chars: Vec<char> = joined.chars().collect();
                chars.insert(i % (chars.len() + 1), *c);
                let s: String = chars.into_iter().collect();
                lines = s.split('\n').map(str::to_string).collect();
            }
        }
    }
    lines.join("\n")
}

proptest! {
    #![proptest_config(seeded(2000, 0x7A25_E001))]

    /// Arbitrary Unicode text, with arbitrary labels and stems.
    #[test]
    fn parser_never_panics_on_arbitrary_text(
        text in "\\PC{0,300}",
        label in "[^\u{0}]{1,24}",
        stem in "\\PC{0,16}",
    ) {
        check_parse(&text, &label, &stem)?;
    }

    /// TOML-shaped text: brackets, keys, `=`, numbers, quotes, newlines.
    #[test]
    fn parser_never_panics_on_toml_like_text(
        text in "(\\[[a-z_.]{0,12}\\]\n|[a-z_]{1,16} ?= ?(-?[0-9.e+-]{1,12}|\"[a-z]{0,6}\"|\\[[0-9., ]{0,12}\\]|true)\n|# ?[a-z ]{0,10}\n|\n){0,30}",
    ) {
        check_parse(&text, LABEL, "prop_arm")?;
    }
}

proptest! {
    #![proptest_config(seeded(1500, 0x7A25_E002))]

    /// Valid files with random deletions, value replacements, insertions,
    /// duplications, truncations and stray characters.
    #[test]
    fn parser_never_panics_on_mutated_valid_files(
        which in any::<usize>(),
        muts in prop::collection::vec(mutation(), 1..5),
    ) {
        let files = valid_files();
        let text = mutate(&files[which % files.len()], &muts);
        check_parse(&text, LABEL, "prop_arm")?;
    }
}

/// The mutation machinery itself: the unmutated files are valid, and a
/// value replacement reaches the validator with a located error.
#[test]
fn valid_files_parse_and_a_replaced_value_is_located() {
    for f in valid_files() {
        Model::from_str_named(&f, LABEL, "prop_arm").unwrap();
    }
    let f = &valid_files()[0];
    let i = f.lines().position(|l| l.starts_with("length")).unwrap();
    let e = Model::from_str_named(
        &mutate(f, &[Mutation::Replace(i, "-1".into())]),
        LABEL,
        "prop_arm",
    )
    .unwrap_err();
    let msg = e.to_string();
    assert!(msg.starts_with(&format!("{LABEL}:{}:", i + 1)), "{msg}");
    assert!(
        msg.contains("key `beam.length`: must be positive, got -1"),
        "{msg}"
    );
}
