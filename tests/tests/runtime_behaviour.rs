//! The runtime's promises: the generated filters equal the interpreter bit
//! for bit; every input leaves the estimator in a defined state and a
//! converged estimate is always finite.

use flexid::engine::OwnedFilters;
use model_derive::model::Model;
use runtime::filters::EstimatorFilters;
use runtime::models::{lab_arm, lab_arm_eight_mass};
use runtime::{Status, models::AnyF32, models::AnyF64};
use std::path::Path;

fn discretized(name: &str) -> estimator_codegen::Discretized {
    let m = Model::from_path(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../models/{name}.toml")),
    )
    .unwrap();
    estimator_codegen::discretize_default(&m).unwrap()
}

/// A deterministic pseudo-random sequence (xorshift), no dependency.
fn inputs(n: usize) -> Vec<(f64, f64)> {
    let mut x: u64 = 0x9E3779B97F4A7C15;
    let mut next = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    (0..n)
        .map(|k| (0.001 * k as f64 + 0.01 * next(), 0.05 * next()))
        .collect()
}

#[test]
fn generated_equals_interpreted_bit_for_bit() {
    for name in runtime::models::NAMES {
        let d = discretized(name);
        let mut g64 = AnyF64::by_name(name).unwrap();
        let mut i64 = OwnedFilters::<f64>::from_sections(&d.sections);
        let mut g32 = AnyF32::by_name(name).unwrap();
        let mut i32 = OwnedFilters::<f32>::from_sections(&d.sections);
        for (t, g) in inputs(3000) {
            let a = g64.update(t, g);
            let b = i64.update(t, g);
            assert_eq!(
                (a.0.to_bits(), a.1.to_bits()),
                (b.0.to_bits(), b.1.to_bits()),
                "{name} f64"
            );
            let a = g32.update(t as f32, g as f32);
            let b = i32.update(t as f32, g as f32);
            assert_eq!(
                (a.0.to_bits(), a.1.to_bits()),
                (b.0.to_bits(), b.1.to_bits()),
                "{name} f32"
            );
        }
    }
}

#[test]
fn hostile_inputs_leave_a_defined_state() {
    let specials = [
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        1e30,
        -1e30,
        0.0,
        1e-40,
    ];
    let mut e = lab_arm::f32::estimator();
    let mut e8 = lab_arm_eight_mass::f32::estimator();
    for (k, (t, g)) in inputs(4000).into_iter().enumerate() {
        let (t, g) = if k % 7 == 0 {
            (specials[k % specials.len()], g as f32)
        } else {
            (t as f32, specials[(k / 3) % specials.len()])
        };
        for s in [e.update(t, g), e8.update(t, g)] {
            if let Status::Converged { estimate, .. } = s.status {
                assert!(estimate.is_finite());
            }
            if !t.is_finite() || !g.is_finite() {
                assert!(!s.accepted);
            }
        }
    }
    assert!(e.faults() > 0);
    // After a reset the estimator works normally again.
    e.reset();
    assert_eq!(e.status(), Status::Running);
    assert!(e.update(0.0, 0.0).accepted);
}
