//! Wall time of loading a model and of designing its outer loop: what a
//! command pays before its first sample.
//!
//! `cargo bench -p benches --bench design` (timed; see BENCHMARKS.md);
//! `cargo bench -p benches --bench design -- --test` runs each once.

use divan::Bencher;
use std::hint::black_box;

fn main() {
    divan::main();
}

fn lab_arm() -> model_derive::Model {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/lab_arm.toml");
    model_derive::Model::from_path(&path).expect("lab_arm")
}

/// Parse, validate, derive and discretise: no controller design (lazy).
#[divan::bench(sample_count = 20)]
fn load_lab_arm(b: Bencher) {
    b.bench(|| {
        let d = estimator_codegen::discretize_default(&lab_arm()).expect("discretises");
        black_box(d.f32_check.max_radius)
    });
}

/// The gain table designed and verified on the arm (every row, the nominal
/// gains, every plant at both ends of the delay range).
#[divan::bench(sample_count = 5)]
fn design_lab_arm(b: Bencher) {
    let m = lab_arm();
    b.bench(|| {
        let d = estimator_codegen::controller::design_controller(&m).expect("verifies");
        black_box(d.map(|d| d.rows.len()))
    });
}

/// What `flexid gains` adds: the fastest verified settling time.
#[divan::bench(sample_count = 3)]
fn fastest_settling_time_lab_arm(b: Bencher) {
    let m = lab_arm();
    b.bench(|| black_box(estimator_codegen::controller::fastest_settling_time(&m)));
}
