//! Benchmarks of flexid (see BENCHMARKS.md at the workspace root).
//!
//! - [`hand`]: the hand-written single-mass estimator (reference b) and the
//!   proposed O(1) window statistic;
//! - [`interp`]: the generic interpreter (reference a): `runtime::Estimator`
//!   around `runtime::sos::InterpretedFilters` with coefficients built at run
//!   time from `estimator_codegen::discretize_default`, window length from
//!   the model file;
//! - [`inputs`]: a realistic (θm, Γc) trajectory to feed every variant;
//! - [`scaling`]: derivation time and g_ij accuracy against exact rationals;
//! - [`with_models!`]: the shipped models, by module.
//!
//! The `fxbench` binary runs the instruction-count workloads (for callgrind),
//! the footprint table, the throughput runs and the scaling table; the
//! `estimator` bench (divan) times one update.

pub mod hand;
pub mod inputs;
pub mod interp;
pub mod scaling;

use std::path::PathBuf;

/// Calls `$m!(module_name)` for every shipped model (the `models/` folder at
/// build time). `tests::every_shipped_model_is_benchmarked` fails when a
/// model is added without being listed here.
#[macro_export]
macro_rules! with_models {
    ($m:ident) => {
        $m!(aluminium_strip);
        $m!(lab_arm);
        $m!(lab_arm_eight_mass);
        $m!(lab_arm_pick_place);
        $m!(lab_arm_two_mass);
    };
}

/// The model names [`with_models!`] lists.
pub const MODELS: [&str; 5] = [
    "aluminium_strip",
    "lab_arm",
    "lab_arm_eight_mass",
    "lab_arm_pick_place",
    "lab_arm_two_mass",
];

/// The workspace's `models/` folder.
pub fn models_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("models")
}

/// Loads and discretises a shipped model with its defaults (as `runtime/build.rs`).
pub fn discretized(name: &str) -> estimator_codegen::Discretized {
    let m = model_derive::Model::from_path(&models_dir().join(format!("{name}.toml")))
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    estimator_codegen::discretize_default(&m).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// [`discretized`] for the estimator alone: the outer loop is designed on
/// first use ([`estimator_codegen::Discretized::controller`]), which the
/// instruction-count workloads (`fxbench icount`) never make. The design
/// takes seconds natively and minutes under valgrind.
pub fn discretized_estimator(name: &str) -> estimator_codegen::Discretized {
    discretized(name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use runtime::Status;

    #[test]
    fn every_shipped_model_is_benchmarked() {
        let mut names = runtime::models::NAMES.to_vec();
        names.sort_unstable();
        assert_eq!(names, MODELS.to_vec());
    }

    /// The interpreter is bit-identical to the generated code (the runtime's
    /// own promise; here it makes sure reference (a) computes the same thing).
    #[test]
    fn interpreter_matches_generated_bit_for_bit() {
        macro_rules! check {
            ($name:ident) => {{
                let d = discretized(stringify!($name));
                let input = inputs::trajectory(&d, 600);
                let mut g = runtime::models::$name::f32::estimator_with(runtime::Method::Iv);
                let mut i = interp::estimator::<f32>(&d);
                for &(t, c) in &input {
                    let (t, c) = (t as f32, c as f32);
                    let a = g.update(t, c);
                    let b = i.update(t, c);
                    assert_eq!(a.n.to_bits(), b.n.to_bits(), stringify!($name));
                    assert_eq!(a.d.to_bits(), b.d.to_bits(), stringify!($name));
                    assert_eq!(a.std.to_bits(), b.std.to_bits(), stringify!($name));
                    assert_eq!(a.status, b.status, stringify!($name));
                }
            }};
        }
        with_models!(check);
    }

    /// The hand-written estimator's structural assumptions hold for the
    /// shipped `lab_arm` coefficients, and it computes the same thing.
    #[test]
    fn hand_written_keeps_the_runtimes_guards() {
        // No motion: neither converges.
        let mut generated = runtime::models::lab_arm::f64::estimator_with(runtime::Method::Iv);
        let mut hand = hand::Hand::<f64>::new();
        for _ in 0..1500 {
            let (a, b) = (generated.update(0.3, 0.01), hand.update(0.3, 0.01));
            assert!(matches!(a.status, Status::Running) && matches!(b.status, Status::Running));
        }
        // An encoder offset: both tare θm and converge where they would.
        let d = discretized("lab_arm");
        let input = inputs::trajectory(&d, 1500);
        let mut generated = runtime::models::lab_arm::f64::estimator_with(runtime::Method::Iv);
        let mut hand = hand::Hand::<f64>::new();
        for &(t, c) in &input {
            generated.update(t + 1.25, c);
            hand.update(t + 1.25, c);
        }
        let sample = |s: Status<f64>| match s {
            Status::Converged { sample, .. } => sample as i64,
            Status::Running => -1,
        };
        assert!(sample(generated.status()) > 0);
        assert!((sample(hand.status()) - sample(generated.status())).abs() <= 1);
    }

    #[test]
    fn hand_written_matches_generated() {
        use runtime::models::lab_arm::f64 as g;
        assert!(g::N_THETA.is_empty());
        let same_den = |s: &[f64; 5]| s[3] == g::N_GAMMA[0][3] && s[4] == g::N_GAMMA[0][4];
        assert!(same_den(&g::D_THETA[0]) && same_den(&g::D_GAMMA[0]));
        let rel = |a: f64, b: f64| (a - b).abs() <= 1e-14 * b.abs();
        assert!(
            rel(g::N_GAMMA[0][1], 2.0 * g::N_GAMMA[0][0])
                && rel(g::N_GAMMA[0][2], g::N_GAMMA[0][0])
        );
        for s in [&g::D_THETA[0], &g::D_GAMMA[0]] {
            assert!(rel(s[1], -2.0 * s[0]) && rel(s[2], s[0]));
        }
        assert_eq!(g::CONFIG.method, runtime::Method::Oe);
        assert_eq!(g::CONFIG.min_excitation, 0.0);

        let d = discretized("lab_arm");
        let input = inputs::trajectory(&d, 1500);
        let mut gen64 = runtime::models::lab_arm::f64::estimator_with(runtime::Method::Iv);
        let mut hand64 = hand::Hand::<f64>::new();
        let mut fixed64 = hand::HandFixed::<f64>::new();
        let mut gen32 = runtime::models::lab_arm::f32::estimator_with(runtime::Method::Iv);
        let mut hand32 = hand::Hand::<f32>::new();
        let mut fixed32 = hand::HandFixed::<f32>::new();
        for (k, &(t, c)) in input.iter().enumerate() {
            let a = gen64.update(t, c);
            let gen64_d = a.d;
            let b = hand64.update(t, c);
            let f = fixed64.update(t, c);
            let scale = a.d.abs().max(1e-3);
            assert!(
                (a.d - b.d).abs() <= 1e-9 * scale,
                "d at {k}: {} vs {}",
                a.d,
                b.d
            );
            assert!((a.n - b.n).abs() <= 1e-9 * a.n.abs().max(1e-9), "n at {k}");
            assert!((a.mean - b.mean).abs() <= 1e-6, "mean at {k}");
            assert!((f.mean - b.mean).abs() <= 1e-6, "fixed mean at {k}");
            assert!(
                (f.std - b.std).abs() <= 1e-6 * b.std.max(1.0),
                "fixed std at {k}"
            );
            let a = gen32.update(t as f32, c as f32);
            let b = hand32.update(t as f32, c as f32);
            let _ = fixed32.update(t as f32, c as f32);
            // f32 alone costs ~1e-3 on D̃ here (θm up to 3 rad through a
            // gain-48 second difference), for both forms alike.
            let r = gen64_d;
            assert!(
                (a.d as f64 - r).abs() <= 5e-3 * r.abs().max(1.0),
                "f32 generated d at {k}"
            );
            assert!(
                (b.d as f64 - r).abs() <= 5e-3 * r.abs().max(1.0),
                "f32 hand d at {k}"
            );
        }
        // Same convergence sample (±1) in f64 and f32, for both statistics.
        let sample = |s: Status<f64>| match s {
            Status::Converged { sample, .. } => sample as i64,
            Status::Running => -1,
        };
        let sample32 = |s: Status<f32>| match s {
            Status::Converged { sample, .. } => sample as i64,
            Status::Running => -1,
        };
        let s = sample(gen64.status());
        assert!(
            s > 0,
            "the generated estimator converges on the §4.1 maneuver"
        );
        assert!((sample(hand64.status()) - s).abs() <= 1);
        assert!((sample(fixed64.status()) - s).abs() <= 1);
        let s32 = sample32(gen32.status());
        assert!(s32 > 0);
        assert!((sample32(hand32.status()) - s32).abs() <= 1);
        assert!((sample32(fixed32.status()) - s32).abs() <= 1);
    }
}
