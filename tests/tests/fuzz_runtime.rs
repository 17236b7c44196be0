//! Fuzzing the runtime's `update` (README.md, "What the estimator does with
//! bad data"): arbitrary f32 and f64 sample sequences — NaN, ±inf,
//! subnormals, ±1e38 and ±f64::MAX, alternating huge/tiny values, every bit
//! pattern, stretches of a real maneuver, the same maneuver scaled by 1e30 —
//! fed to every built-in model's generated estimator, f32 and f64, both
//! methods.
//!
//! Asserted after every sample: no panic; a converged estimate is finite;
//! `accepted == false` for a non-finite input; the step's status is the
//! estimator's; once converged, the status never changes; the rule does not
//! fire before the window has been refilled after a rejected sample j (k ≥
//! j + W − 1) and, after a missing (non-finite) reading, before the
//! `fault_blanking` period and a refill have passed (k ≥ j + blanking + W − 2). After each sequence, `reset()` gives back a
//! fresh estimator: a real maneuver then produces bit-identical steps. The
//! finite part of each sequence is also fed again with NaN/±inf spikes
//! (and 1e39, a spike in f32 only) inserted.
//!
//! cargo-fuzz is not used: it needs a nightly toolchain (`-Zsanitizer`),
//! which the project's machines and CI do not have; proptest runs under the
//! stable `cargo test --workspace`.

use flexid::engine::{HostEstimator, Sample, estimator_for};
use model_derive::model::Model;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use runtime::estimator::{Estimator, Settings};
use runtime::filters::EstimatorFilters;
use runtime::real::Real;
use runtime::{Method, Status, Step};
use std::path::Path;
use std::sync::OnceLock;

/// θm, Γc of a real maneuver (lab arm, 60.82 g, 1 rad/s ramp, 1.6 s, T = 2 ms).
fn maneuver() -> &'static [(f64, f64)] {
    static M: OnceLock<Vec<(f64, f64)>> = OnceLock::new();
    M.get_or_init(|| {
        let cfg = simulator::PlantConfig::new(
            simulator::Beam::TABLE1,
            0.06082,
            simulator::PlantKind::Single,
        );
        simulator::simulate(&cfg, 0.002, &simulator::Reference::Ramp { rate: 1.0 }, 800)
            .unwrap()
            .iter()
            .map(|s| (s.theta_m, s.gamma_c))
            .collect()
    })
}

const SPECIAL_F64: [f64; 24] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    0.0,
    -0.0,
    5e-324,
    -5e-324,
    1e-310,
    f64::MIN_POSITIVE,
    1e-38,
    1e-45,
    f32::MIN_POSITIVE as f64,
    1e38,
    -1e38,
    3.4e38,
    -3.4e38,
    1e300,
    -1e300,
    f64::MAX,
    f64::MIN,
    f64::EPSILON,
    1.0,
    -1.0,
    1e-7,
];

/// One input value, biased towards the values that break arithmetic.
fn value() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => prop::sample::select(SPECIAL_F64.to_vec()),
        3 => -1.0..1.0f64,
        2 => any::<f64>(),
        1 => any::<u64>().prop_map(f64::from_bits),
        1 => any::<u32>().prop_map(|b| f32::from_bits(b) as f64),
        1 => (any::<bool>(), -400i32..400).prop_map(|(neg, e)| {
            let x = 10f64.powi(e);
            if neg { -x } else { x }
        }),
    ]
}

/// A stretch of samples.
#[derive(Clone, Debug)]
enum Segment {
    /// Independent random values.
    Random(Vec<(f64, f64)>),
    /// `len` samples alternating (huge, huge) and (tiny, tiny).
    Alternating { huge: f64, tiny: f64, len: usize },
    /// A stretch of the real maneuver, scaled.
    Real {
        start: usize,
        len: usize,
        scale: f64,
    },
    /// One value held.
    Constant { theta: f64, gamma: f64, len: usize },
}

fn segment() -> impl Strategy<Value = Segment> {
    prop_oneof![
        3 => prop::collection::vec((value(), value()), 0..120).prop_map(Segment::Random),
        1 => (value(), value(), 0usize..200)
            .prop_map(|(huge, tiny, len)| Segment::Alternating { huge, tiny, len }),
        3 => (0usize..800, 0usize..800, prop_oneof![
                4 => Just(1.0),
                1 => Just(1e30),
                1 => Just(1e-30),
                1 => Just(-1.0),
                1 => value(),
            ])
            .prop_map(|(start, len, scale)| Segment::Real { start, len, scale }),
        1 => (value(), value(), 0usize..200)
            .prop_map(|(theta, gamma, len)| Segment::Constant { theta, gamma, len }),
    ]
}

fn expand(segments: &[Segment]) -> Vec<(f64, f64)> {
    let real = maneuver();
    let mut out = Vec::new();
    for s in segments {
        match s {
            Segment::Random(v) => out.extend_from_slice(v),
            Segment::Alternating { huge, tiny, len } => out.extend((0..*len).map(|k| {
                if k % 2 == 0 {
                    (*huge, *huge)
                } else {
                    (*tiny, *tiny)
                }
            })),
            Segment::Real { start, len, scale } => out.extend(
                real.iter()
                    .skip(*start)
                    .take(*len)
                    .map(|(t, g)| (t * scale, g * scale)),
            ),
            Segment::Constant { theta, gamma, len } => {
                out.extend(std::iter::repeat_n((*theta, *gamma), *len))
            }
        }
    }
    out
}

/// Feeds `inputs` and checks every step; returns a description of the first violation.
fn drive<T: Real, F: EstimatorFilters<T>, B: AsRef<[T]> + AsMut<[T]>, C: Settings<T>>(
    est: &mut Estimator<T, F, B, C>,
    inputs: &[(f64, f64)],
) -> Result<(), String> {
    let mut converged: Option<Status<T>> = None;
    let len = est.window_len();
    let blanking = est.config().fault_blanking as usize;
    let mut last_rejected: Option<usize> = None;
    let mut last_missing: Option<usize> = None;
    for (k, &(t, g)) in inputs.iter().enumerate() {
        let (t, g) = (T::from_f64(t), T::from_f64(g));
        let before = est.samples();
        let s = est.update(t, g);
        let at = || format!("sample {k}: update({t:?}, {g:?}) = {s:?}");
        if (!t.is_finite() || !g.is_finite()) && s.accepted {
            return Err(format!("{}: a non-finite input was accepted", at()));
        }
        if let Status::Converged { estimate, .. } = s.status
            && !estimate.is_finite()
        {
            return Err(format!("{}: converged to a non-finite estimate", at()));
        }
        if s.status != est.status() {
            return Err(format!(
                "{}: step status differs from {:?}",
                at(),
                est.status()
            ));
        }
        if let Some(c) = converged
            && s.status != c
        {
            return Err(format!(
                "{}: status changed after convergence ({c:?})",
                at()
            ));
        }
        if converged.is_none() && matches!(s.status, Status::Converged { .. }) {
            // After a missing reading the window restarts for `blanking`
            // samples and then needs W − 1 more; after any other rejection
            // (a Γc spike, a filter reset) it restarts once.
            if let Some(j) = last_missing
                && blanking > 0
                && k < j + blanking + len - 2
            {
                return Err(format!(
                    "{}: converged {} samples after the missing reading {j} (window {len}, blanking {blanking})",
                    at(),
                    k - j
                ));
            }
            if let Some(j) = last_rejected
                && k + 1 < j + len
            {
                return Err(format!(
                    "{}: converged {} samples after the rejected sample {j} (window {len})",
                    at(),
                    k - j
                ));
            }
        }
        if matches!(s.status, Status::Converged { .. }) {
            converged = Some(s.status);
        }
        if !s.accepted {
            last_rejected = Some(k);
        }
        if !t.is_finite() || !g.is_finite() {
            last_missing = Some(k);
        }
        if est.samples() != before.saturating_add(1) {
            return Err(format!(
                "{}: sample count {} after {before}",
                at(),
                est.samples()
            ));
        }
    }
    Ok(())
}

fn bits<T: Real>(s: &Step<T>) -> [u64; 6] {
    [s.n, s.d, s.instantaneous, s.mean, s.estimate, s.std].map(|x| x.to_f64().to_bits())
}

/// After `reset()`, the estimator behaves exactly as `fresh` on a real maneuver.
fn reset_is_total<T: Real, F, B, C>(
    est: &mut Estimator<T, F, B, C>,
    mut fresh: Estimator<T, F, B, C>,
) -> Result<(), String>
where
    F: EstimatorFilters<T>,
    B: AsRef<[T]> + AsMut<[T]>,
    C: Settings<T>,
{
    est.reset();
    if est.status() != Status::Running || est.samples() != 0 || est.faults() != 0 {
        return Err(format!(
            "after reset: {:?}, {} samples, {} faults",
            est.status(),
            est.samples(),
            est.faults()
        ));
    }
    for (k, &(t, g)) in maneuver().iter().enumerate() {
        let (t, g) = (T::from_f64(t), T::from_f64(g));
        let a = est.update(t, g);
        let b = fresh.update(t, g);
        if bits(&a) != bits(&b) || a.status != b.status || a.accepted != b.accepted {
            return Err(format!(
                "after reset, sample {k}: {a:?} but a fresh estimator gives {b:?}"
            ));
        }
    }
    Ok(())
}

/// Every check on one estimator; `make` builds a fresh one.
fn all_checks<T: Real, F, B, C>(
    what: &str,
    make: &dyn Fn() -> Estimator<T, F, B, C>,
    inputs: &[(f64, f64)],
    spikes: &[(usize, f64)],
) -> Result<(), TestCaseError>
where
    F: EstimatorFilters<T>,
    B: AsRef<[T]> + AsMut<[T]>,
    C: Settings<T>,
{
    let mut est = make();
    drive(&mut est, inputs).map_err(|e| TestCaseError::fail(format!("{what}: {e}")))?;
    reset_is_total(&mut est, make()).map_err(|e| TestCaseError::fail(format!("{what}: {e}")))?;
    let finite: Vec<(f64, f64)> = inputs
        .iter()
        .copied()
        .filter(|(t, g)| T::from_f64(*t).is_finite() && T::from_f64(*g).is_finite())
        .collect();
    let mut spiked = finite.clone();
    for &(at, v) in spikes {
        let at = at.min(spiked.len());
        spiked.insert(at, (v, spiked.get(at).map_or(0.0, |s| s.1)));
    }
    let mut est = make();
    drive(&mut est, &spiked).map_err(|e| TestCaseError::fail(format!("{what} (spiked): {e}")))?;
    Ok(())
}

/// The model files' discretisations (for `estimator_for`).
fn discretized() -> &'static [estimator_codegen::Discretized] {
    static D: OnceLock<Vec<estimator_codegen::Discretized>> = OnceLock::new();
    D.get_or_init(|| {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
        runtime::models::NAMES
            .iter()
            .filter_map(|name| {
                // Built-in models come from models/ unless FLEXID_MODELS_DIR
                // was set at build time; a name without a file is skipped.
                let p = dir.join(format!("{name}.toml"));
                let m = Model::from_path(&p).ok()?;
                Some(estimator_codegen::discretize_default(&m).unwrap())
            })
            .collect()
    })
}

fn host_checks<T: Sample>(
    inputs: &[(f64, f64)],
    spikes: &[(usize, f64)],
) -> Result<(), TestCaseError> {
    for d in discretized() {
        for method in [Method::Lsq, Method::Ratio, Method::Iv] {
            let make = || -> HostEstimator<T> { estimator_for::<T>(d, Some(method)) };
            prop_assert_eq!(make().filters().engine(), "generated", "{}", &d.model.name);
            all_checks(
                &format!("{} {method:?} {}", d.model.name, std::any::type_name::<T>()),
                &make,
                inputs,
                spikes,
            )?;
        }
    }
    Ok(())
}

/// 300 cases (times `FLEXID_PROP_SCALE`) from a fixed seed, unless
/// `PROPTEST_RNG_SEED` gives one (a number, or `random`).
fn seeded(cases: u32, default_seed: u64) -> Config {
    let k: f64 = std::env::var("FLEXID_PROP_SCALE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1.0);
    let rng_seed = match std::env::var("PROPTEST_RNG_SEED").ok().as_deref() {
        Some("random") => RngSeed::Random,
        Some(s) => RngSeed::Fixed(s.parse().unwrap_or(default_seed)),
        None => RngSeed::Fixed(default_seed),
    };
    Config {
        cases: ((cases as f64 * k).round() as u32).max(1),
        rng_seed,
        failure_persistence: None,
        ..Config::default()
    }
}

/// The firmware's own types: `runtime::models::<name>::{f32,f64}::estimator()`.
macro_rules! firmware_checks {
    ($inputs:expr, $spikes:expr; $($m:ident),*) => {{
        $(
            all_checks(concat!(stringify!($m), " f64"), &runtime::models::$m::f64::estimator, $inputs, $spikes)?;
            all_checks(concat!(stringify!($m), " f32"), &runtime::models::$m::f32::estimator, $inputs, $spikes)?;
        )*
    }};
}

proptest! {
    #![proptest_config(seeded(300, 0xF022_0001))]

    #[test]
    fn update_is_defined_on_every_input(
        segments in prop::collection::vec(segment(), 1..8),
        spikes in prop::collection::vec((0usize..1500, prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e39])), 0..20),
    ) {
        let inputs = expand(&segments);
        firmware_checks!(&inputs, &spikes; aluminium_strip, lab_arm, lab_arm_eight_mass, lab_arm_pick_place, lab_arm_two_mass);
        host_checks::<f64>(&inputs, &spikes)?;
        host_checks::<f32>(&inputs, &spikes)?;
    }
}

/// Rearms and move starts on any input: after a real maneuver has
/// converged (so the bank's observer runs on an identified row), arbitrary
/// readings with a rearm every 97 samples and a move start every 53 never
/// panic, and a converged estimate is always finite (`bank::rest` and
/// `bank::observe` on NaN, infinities and extremes).
fn rearm_checks<T: Real, F, B, C>(
    what: &str,
    make: &dyn Fn() -> Estimator<T, F, B, C>,
    inputs: &[(f64, f64)],
) -> Result<(), TestCaseError>
where
    F: EstimatorFilters<T>,
    B: AsRef<[T]> + AsMut<[T]>,
    C: Settings<T>,
{
    let mut est = make();
    for &(t, g) in maneuver().iter().chain(inputs) {
        est.update(T::from_f64(t), T::from_f64(g));
    }
    for (k, &(t, g)) in inputs.iter().chain(maneuver()).enumerate() {
        if k % 97 == 0 {
            est.rearm();
        }
        if k % 53 == 0 {
            est.move_started();
        }
        let s = est.update(T::from_f64(t), T::from_f64(g));
        if let Status::Converged { estimate, .. } = s.status {
            prop_assert!(estimate.is_finite(), "{what}: sample {k}: {s:?}");
        }
    }
    Ok(())
}

macro_rules! rearm_models {
    ($inputs:expr; $($m:ident),*) => {{
        $(
            rearm_checks(concat!(stringify!($m), " f64"), &runtime::models::$m::f64::estimator, $inputs)?;
            rearm_checks(concat!(stringify!($m), " f32"), &runtime::models::$m::f32::estimator, $inputs)?;
        )*
    }};
}

proptest! {
    #![proptest_config(seeded(100, 0xF022_0002))]

    #[test]
    fn rearm_is_defined_on_every_input(segments in prop::collection::vec(segment(), 1..8)) {
        let inputs = expand(&segments);
        rearm_models!(&inputs; lab_arm, lab_arm_eight_mass, lab_arm_pick_place);
    }
}

/// The maneuver converges (so the fuzz reaches the converged branch), and
/// every built-in model is covered by the model files.
#[test]
fn the_fuzz_reaches_convergence_and_every_model() {
    assert_eq!(discretized().len(), runtime::models::NAMES.len());
    let mut e = runtime::models::lab_arm::f64::estimator();
    let mut conv = false;
    for &(t, g) in maneuver() {
        conv |= matches!(e.update(t, g).status, Status::Converged { .. });
    }
    assert!(conv);
}

/// Found by this fuzz: with no motion at all — θm held at a constant (a
/// non-zero encoder reading when the estimator starts, which
/// the filters saw as a step) and Γc constant (a strain-gauge offset) — the
/// stopping rule fired on a meaningless payload: `aluminium_strip` (lsq)
/// converged at sample 57 to 2.26e-5 kg on (θm, Γc) = (0.1, 0) and (1,
/// 0.01), at sample 157 on (0, 0.01); `lab_arm` (iv) at sample 757 to
/// −1.15e-3 kg on (1, 0.01). Fixed by taking θm relative to its first
/// reading (the encoder's zero must not matter) and by the correlation guard
/// (`[estimator].min_correlation`, default 0.9: a constant Γc offset gives a
/// constant Ñ against a decaying D̃, ρ² → 0). Every built-in model, f64 and
/// f32, on a grid of constants including the three above.
#[test]
fn no_convergence_without_motion() {
    macro_rules! run_models {
        ($theta:expr, $gamma:expr, $failures:expr; $($m:ident),*) => {$(
            {
                let mut e64 = runtime::models::$m::f64::estimator();
                let mut e32 = runtime::models::$m::f32::estimator();
                for _ in 0..3000 {
                    e64.update($theta, $gamma);
                    e32.update($theta as f32, $gamma as f32);
                }
                if e64.status() != Status::Running {
                    $failures.push(format!("{} f64 on constant ({}, {}): {:?}", stringify!($m), $theta, $gamma, e64.status()));
                }
                if e32.status() != Status::Running {
                    $failures.push(format!("{} f32 on constant ({}, {}): {:?}", stringify!($m), $theta, $gamma, e32.status()));
                }
            }
        )*};
    }
    let mut failures: Vec<String> = Vec::new();
    for theta in [0.0f64, 0.1, 1.0, -3.0, 100.0] {
        for gamma in [0.0f64, 0.01, -0.01, 1.0, 1e-6] {
            run_models!(theta, gamma, failures; aluminium_strip, lab_arm, lab_arm_eight_mass, lab_arm_pick_place, lab_arm_two_mass);
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The encoder's zero does not matter: the §4.1 maneuver with θm offset by
/// a constant gives the same converged estimate (to rounding of the offset
/// subtraction) as without it.
#[test]
fn an_encoder_offset_changes_nothing() {
    let base = {
        let mut e = runtime::models::lab_arm::f64::estimator();
        for &(t, g) in maneuver() {
            e.update(t, g);
        }
        e.estimate().expect("the maneuver converges")
    };
    for offset in [0.5f64, -2.0, 31.4] {
        let mut e = runtime::models::lab_arm::f64::estimator();
        for &(t, g) in maneuver() {
            e.update(t + offset, g);
        }
        let m = e.estimate().expect("converges with an offset");
        assert!(
            ((m - base) / base).abs() < 1e-6,
            "offset {offset}: {m} vs {base}"
        );
    }
}
