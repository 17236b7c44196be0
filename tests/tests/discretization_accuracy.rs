//! The discretizations' accuracy: the exact, noise-free θm and Γc of a
//! single-mass maneuver (exact matrix-exponential simulation of §4.1: 1 rad/s
//! ramp through the motor loop, T = 2 ms) fed to the estimator recover the
//! payload within 0.1 % in f64 and 1 % in f32 with the default
//! discretization. The other methods are measured and printed (run with
//! --nocapture).

use flexid::scenario::{Loop, Scenario, run};
use model_derive::model::{Discretization, Form, Model};
use simulator::{Measurement, PlantConfig, PlantKind, Reference, TABLE1_PAYLOADS};
use std::path::Path;

/// The Table 1 arm on its own massless-beam plant: the file's beam-mass
/// correction (for the real, massive beam) is off, as the plant has none.
fn lab_arm() -> Model {
    let mut m =
        Model::from_path(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/lab_arm.toml"))
            .unwrap();
    m.estimator.beam_mass_correction = 0.0;
    m
}

fn scenario(payload: f64, m: &Model) -> Scenario {
    Scenario {
        plant: PlantConfig::new(m.plant_beam(), payload, PlantKind::Single),
        reference: Reference::Ramp { rate: 1.0 },
        duration: 2.0,
        measurement: Measurement {
            noise_variance: 0.0,
            seed: 1,
            encoder_step: None,
        },
        outer: Loop::Open,
        stop_at_convergence: false,
        fault: None,
    }
}

fn errors(method: Discretization) -> Vec<(f64, Option<f64>, Option<f64>)> {
    let m = lab_arm();
    let d = estimator_codegen::discretize_model(&m, Form::Stable, method).unwrap();
    TABLE1_PAYLOADS
        .iter()
        .map(|&p| {
            let sc = scenario(p, &m);
            // The equation-error paths are what the discretisation changes
            // (the oe bank has its own pre-warped sections): measured on iv.
            let e64 = run::<f64>(&d, &sc, Some(runtime::Method::Iv), false).unwrap();
            let e32 = run::<f32>(&d, &sc, Some(runtime::Method::Iv), false).unwrap();
            let rel = |o: &flexid::scenario::Outcome| {
                o.converged.then(|| 100.0 * (o.estimate_kg - p) / p)
            };
            (p, rel(&e64), rel(&e32))
        })
        .collect()
}

#[test]
fn default_method_recovers_the_payload() {
    assert_eq!(Discretization::DEFAULT, Discretization::Tustin);
    for (p, e64, e32) in errors(Discretization::DEFAULT) {
        let e64 = e64.unwrap_or_else(|| panic!("f64 did not converge for {p}"));
        let e32 = e32.unwrap_or_else(|| panic!("f32 did not converge for {p}"));
        println!("tustin {:.2} g: f64 {e64:+.5} %  f32 {e32:+.5} %", p * 1e3);
        assert!(e64.abs() < 0.1, "f64 error {e64} % at {p} kg");
        assert!(e32.abs() < 1.0, "f32 error {e32} % at {p} kg");
    }
}

#[test]
fn all_methods_measured() {
    for method in [
        Discretization::Paper,
        Discretization::Tustin,
        Discretization::Zoh,
    ] {
        for (p, e64, e32) in errors(method) {
            println!(
                "{:6} {:.2} g: f64 {:?} %  f32 {:?} %",
                method.as_str(),
                p * 1e3,
                e64,
                e32
            );
        }
    }
    // The paper's discretization is measurably worse than Tustin
    // (shared/notes/derivation.md: one sample out of step): its worst
    // converged error exceeds Tustin's.
    let worst = |m| {
        errors(m)
            .iter()
            .filter_map(|e| e.1)
            .fold(0.0f64, |a, e| a.max(e.abs()))
    };
    assert!(worst(Discretization::Paper) > worst(Discretization::Tustin));
}
