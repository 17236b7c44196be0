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
