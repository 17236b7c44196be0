//! The outer loop of every shipped model with a `[controller]`, verified on
//! the arm: its own n-mass plant and the distributed beam (5 modes) with
//! damping 0 and 0.01 (`flexid_estimator_codegen::controller`).

use flexid_estimator_codegen::controller::{describe, design_controller};
use model_derive::Model;

fn shipped() -> Vec<Model> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    let mut out = Vec::new();
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            out.push(Model::from_path(&p).unwrap());
        }
    }
    out.sort_by(|a, b| a.name.cmp(&b.name));
    out
}

#[test]
fn shipped_controllers_pass_on_the_arm() {
    let mut seen = 0;
    let mut failures = Vec::new();
    for m in shipped() {
        let d = match design_controller(&m) {
            Ok(Some(d)) => d,
            Ok(None) => continue,
            Err(e) => {
                println!("FAILED {e}");
                failures.push(e.to_string());
                continue;
            }
        };
        seen += 1;
        println!(
            "{}: prefilter {:?}",
            m.name,
            d.prefilter.as_ref().map(|p| p.omega)
        );
        for row in std::iter::once(&d.nominal).chain(&d.rows) {
            let o = row.observer.as_ref().map(|o| (o.omega_d, o.zeta_d));
            println!("  {} kg {:?} observer {:?}", row.payload, row.gains, o);
            for c in &row.checks {
                println!("    {}", describe(c));
                assert!(c.ok, "{}: {}", m.name, describe(c));
                // Every check is on a plant the gains were not derived from
                // or on the design model; the distributed ones exist.
            }
            assert!(
                row.checks
                    .iter()
                    .any(|c| c.plant.starts_with("distributed"))
            );
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
    assert!(seen >= 1);
}
