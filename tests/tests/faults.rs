//! Sensor faults on Γc (README.md, "What the estimator does with bad data"):
//! whatever the fault, the estimator never reports a converged payload more
//! than 10 % off because of it. Spikes are rejected (|ΔΓc| above
//! `gamma_step_limit`), missing readings are held, a confirmed new level
//! restarts the window, and a stuck gauge never converges.

use flexid::scenario::{Fault, Loop, Scenario, run};
use model_derive::model::Model;
use simulator::{Measurement, PlantConfig, PlantKind, Reference, TABLE1_PAYLOADS};
use std::path::Path;

#[test]
fn faults_never_give_a_wrong_converged_estimate() {
    let m = Model::from_path(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/lab_arm.toml"))
        .unwrap();
    let d = estimator_codegen::discretize_default(&m).unwrap();
    let faults = [
        "spike:0.1,5",
        "spike:0.3,50",
        "spike:0.3,-0.2",
        "dropout:0.05,0.2",
        "dropout:0.3,0.6",
        "stuck:0.05",
        "stuck:0.3",
    ];
    let mut converged = 0;
    for f in faults {
        for &p in &TABLE1_PAYLOADS {
            for seed in 1..=3 {
                let sc = Scenario {
                    plant: PlantConfig::new(m.plant_beam(), p, PlantKind::Single),
                    reference: Reference::Step { angle: 1.0 },
                    duration: 2.0,
                    measurement: Measurement {
                        noise_variance: 1e-5,
                        seed,
                        encoder_step: None,
                    },
                    outer: Loop::Adaptive,
                    stop_at_convergence: true,
                    fault: Some(Fault::parse(f).unwrap()),
                };
                let o = run::<f32>(&d, &sc, None, false).unwrap();
                if o.converged {
                    converged += 1;
                    let err = (o.estimate_kg - p) / p;
                    assert!(
                        err.abs() <= 0.10,
                        "{f} at {p} kg, seed {seed}: converged {:.3} % off",
                        100.0 * err
                    );
                    assert!(o.estimate_kg.is_finite());
                }
            }
        }
    }
    // Not a vacuous test: most faulted runs still identify the payload
    // within 2 s (measured with the default oe estimator: 83 of 105 — every
    // spike and dropout run, errors ≤ 0.44 %; a gauge stuck from 0.05 s
    // never converges, one stuck from 0.3 s only where the rule fired
    // before it; with iv before it: 34 of 105).
    assert!(
        converged >= 75,
        "only {converged} of 105 faulted runs converged"
    );
}

#[test]
fn bad_fault_specs_are_refused() {
    assert!(Fault::parse("spike:1").is_err());
    assert!(
        Fault::parse("dropout:0.5,0.2")
            .unwrap_err()
            .contains("`dropout:0.5,0.2`: expected spike:T,AMPLITUDE")
    );
    assert!(Fault::parse("melt:1").is_err());
}

/// A Gaussian sample stream (SplitMix64 through Box–Muller), seeded.
struct Gauss(u64);

impl Gauss {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn next(&mut self) -> f64 {
        let u = 1.0 - self.unit();
        let v = self.unit();
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// The spike test's limit follows the innovation's measured spread, so
/// plain gauge noise is never rejected: white Γc noise from a hundredth of
/// the floor (`gamma_step_limit`) to a hundred times it, on an arm at rest
/// and on a slow sine, in f64 and f32. Before the limit followed the noise
/// (it was the floor alone), noise at a third of the floor lost samples and
/// noise at the floor never converged.
#[test]
fn plain_gauge_noise_is_never_rejected() {
    let floor = runtime::models::lab_arm::f64::CONFIG.gamma_step_limit;
    assert!(floor > 0.0);
    let mut g = Gauss(7);
    for share in [0.01, 0.1, 0.3, 1.0, 3.0, 10.0, 100.0] {
        let sigma = share * floor;
        for moving in [false, true] {
            let mut e64 = runtime::models::lab_arm::f64::estimator();
            let mut e32 = runtime::models::lab_arm::f32::estimator();
            for k in 0..50_000 {
                let t = k as f64 * 2e-3;
                let signal = if moving {
                    0.2 * (2.0 * std::f64::consts::PI * 0.5 * t).sin()
                } else {
                    0.0
                };
                let theta = if moving { 0.5 * signal } else { 0.0 };
                let gamma = signal + sigma * g.next();
                let a = e64.update(theta, gamma);
                let b = e32.update(theta as f32, gamma as f32);
                assert!(
                    a.accepted && b.accepted,
                    "noise σ = {share} × the floor ({}): sample {k} rejected (f64 {}, f32 {})",
                    if moving { "moving" } else { "at rest" },
                    a.accepted,
                    b.accepted
                );
            }
            assert_eq!(
                (e64.faults(), e32.faults()),
                (0, 0),
                "σ = {share} × the floor"
            );
        }
    }
}

/// Rejection that goes on is counted as faults, and the spikes do not
/// teach the test to accept them: a spike of 50 σ every tenth sample on
/// noise above the floor is rejected to the last.
#[test]
fn persistent_spikes_stay_rejected_and_are_counted() {
    let floor = runtime::models::lab_arm::f64::CONFIG.gamma_step_limit;
    let sigma = 3.0 * floor;
    let mut g = Gauss(11);
    let mut e = runtime::models::lab_arm::f64::estimator();
    let mut rejected = 0;
    let spikes = 2_000;
    for k in 0..10 * spikes {
        let spike = k % 10 == 9;
        let gamma = sigma * g.next() + if spike { 50.0 * sigma } else { 0.0 };
        let s = e.update(0.0, gamma);
        if spike {
            rejected += usize::from(!s.accepted);
        } else {
            assert!(s.accepted, "noise sample {k} rejected");
        }
    }
    assert_eq!(rejected, spikes, "every spike rejected");
    assert_eq!(e.faults() as usize, spikes);
}

/// Noise that really grows (the gauge's noise ×20 from one sample on, far
/// above the limit it had learned) is rejected at first, counted as faults,
/// and accepted again once the limit has caught up, which it may do by
/// SPIKE_GROWTH = 1/1024 per sample at most (measured: the last rejection
/// 2,056 samples on): rejection is never permanent on a working sensor,
/// never silent, and never over within a few samples.
#[test]
fn grown_noise_is_rejected_for_a_while_then_accepted() {
    let floor = runtime::models::lab_arm::f64::CONFIG.gamma_step_limit;
    let mut g = Gauss(13);
    let mut e = runtime::models::lab_arm::f64::estimator();
    for _ in 0..5_000 {
        assert!(e.update(0.0, 3.0 * floor * g.next()).accepted);
    }
    let mut last_rejected = None;
    for k in 0..20_000 {
        if !e.update(0.0, 60.0 * floor * g.next()).accepted {
            last_rejected = Some(k);
        }
    }
    let last = last_rejected.expect("a 20-fold rise of the noise is first rejected");
    assert!(e.faults() > 0);
    assert!(
        (1_000..10_000).contains(&last),
        "the last rejection {last} samples after the noise grew"
    );
}
