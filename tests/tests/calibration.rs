//! `flexid calibrate` (README.md, "Commands", quotes this test's figures) on
//! a simulated rig the model file gets wrong: E 8 % off, modal damping 0.015
//! the file does not give, gauges reading 0.97 Γc; a distributed beam of 5
//! modes with gauge noise and encoder steps. Calibrated on one payload, the
//! file then identifies the others; refusals of what a trace cannot
//! identify.

use std::path::Path;

use flexid::calibrate::{Param, calibrate, edited_model_text};
use flexid::scenario::{Loop, Scenario, run};
use flexid::trace::Trace;
use model_derive::Model;
use simulator::{Beam, Measurement, PlantConfig, PlantKind, Reference};

const E_RIG: f64 = 1.08;
const ZETA_RIG: f64 = 0.015;
const GAUGE_RIG: f64 = 0.97;

fn file_text() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/lab_arm.toml"))
        .unwrap()
        .replace("beam_model = \"lumped\"", "beam_model = \"distributed\"")
}

fn model(text: &str) -> Model {
    Model::from_str_named(text, "arm.toml", "arm").unwrap()
}

/// The rig's measured trace at `payload`: what its gauges and encoder
/// record over the §4.1 ramp (2 s).
fn rig_trace(m: &Model, payload: f64, seed: u64) -> Trace {
    let mut plant = PlantConfig::new(
        Beam {
            length: m.beam.length,
            ei: m.beam.ei * E_RIG,
            beam_mass: m.beam.mass,
        },
        payload,
        PlantKind::Distributed(5),
    );
    plant.modal_damping = ZETA_RIG;
    let sc = Scenario {
        plant,
        reference: Reference::Ramp { rate: 1.0 },
        duration: 2.0,
        measurement: Measurement {
            noise_variance: 1e-5,
            seed,
            encoder_step: Some(7e-5),
        },
        outer: Loop::Open,
        stop_at_convergence: false,
        fault: None,
    };
    let d = estimator_codegen::discretize_default(m).unwrap();
    let o = run::<f64>(&d, &sc, None, true).unwrap();
    Trace {
        t: o.rows.iter().map(|r| r.t).collect(),
        theta_m: o.rows.iter().map(|r| r.theta_m).collect(),
        gamma_c: o.rows.iter().map(|r| GAUGE_RIG * r.gamma_c).collect(),
    }
}

fn estimate(m: &Model, tr: &Trace) -> f64 {
    let d = estimator_codegen::discretize_default(m).unwrap();
    let o = flexid::trace::run_trace::<f64>(&d, tr, None);
    assert!(o.converged);
    o.estimate_kg
}

#[test]
fn calibrated_on_one_payload_the_file_identifies_the_others() {
    let text = file_text();
    let m = model(&text);
    let cal = rig_trace(&m, 0.09982, 101);
    let c = calibrate(
        &m,
        &cal,
        0.09982,
        &[Param::Stiffness, Param::Damping, Param::GaugeGain],
    )
    .unwrap();
    for f in &c.fit {
        println!(
            "{} {}: {:.6e} -> {:.6e} ± {:.2e}",
            f.parameter, f.key, f.initial, f.value, f.std
        );
    }
    let [e, z, g] = [0, 1, 2].map(|i| &c.fit[i]);
    assert_eq!(e.key, "beam.youngs_modulus");
    // Within 3 standard errors of the rig, and the errors are small.
    let e_rig = m.beam.youngs_modulus * E_RIG;
    assert!(
        (e.value - e_rig).abs() < 3.0 * e.std && e.std < 1e-3 * e_rig,
        "{e:?}"
    );
    assert!(
        (z.value - ZETA_RIG).abs() < 3.0 * z.std && z.std < 1e-3,
        "{z:?}"
    );
    assert!(
        (g.value - GAUGE_RIG).abs() < 3.0 * g.std && g.std < 3e-3,
        "{g:?}"
    );
    // The residual is the gauge noise: σ = √1e-5.
    assert!(
        (c.residual_rms / 1e-5f64.sqrt() - 1.0).abs() < 0.05,
        "{}",
        c.residual_rms
    );
    assert!(c.initial_residual_rms > 3.0 * c.residual_rms);

    // The calibrated copy keeps the file's comments and changes only the
    // fitted keys.
    let out = edited_model_text(&text, "calibrated.toml", &c).unwrap();
    for line in text.lines().filter(|l| l.trim_start().starts_with('#')) {
        assert!(out.contains(line), "comment lost: {line}");
    }
    assert!(out.contains("[sensors]") && out.contains("gauge_gain = 0.97"));
    let calibrated = model(&out);
    assert_eq!(calibrated.beam.second_moment, m.beam.second_moment);
    assert_eq!(calibrated.beam.length, m.beam.length);

    // Every other payload: the file as shipped is off by several %, the
    // calibrated one within 0.5 % (mean of 3 seeds).
    for p in [0.02134, 0.06082, 0.15023, 0.19992] {
        let (mut before, mut after) = (0.0, 0.0);
        for seed in 1..=3 {
            let tr = rig_trace(&m, p, seed);
            before += 100.0 * (estimate(&m, &tr) - p) / p / 3.0;
            after += 100.0 * (estimate(&calibrated, &tr) - p) / p / 3.0;
        }
        println!(
            "{:.2} g: file {before:+.3} %, calibrated {after:+.3} %",
            p * 1e3
        );
        assert!(before.abs() > 3.0, "{p}: {before}");
        assert!(after.abs() < 0.5, "{p}: {after}");
    }
}

#[test]
fn what_a_trace_cannot_identify_is_refused() {
    let m = model(&file_text());
    // No motion.
    let n = 500;
    let still = Trace {
        t: (0..n).map(|k| k as f64 * m.period).collect(),
        theta_m: vec![0.3; n],
        gamma_c: (0..n).map(|k| 1e-3 * ((k * 7919) % 13) as f64).collect(),
    };
    let e = calibrate(&m, &still, 0.1, &[Param::Stiffness]).unwrap_err();
    assert!(e.contains("θm spans") && e.contains("stiffness"), "{e}");
    // Beam mass on a model without one.
    let single =
        Model::from_path(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/lab_arm.toml"))
            .unwrap();
    let tr = rig_trace(&m, 0.06082, 3);
    let e = calibrate(&single, &tr, 0.06082, &[Param::BeamMass]).unwrap_err();
    assert!(e.contains("beam.masses") && e.contains("beam_model"), "{e}");
    // A bad --fit list.
    assert!(
        Param::parse_list("stiffness,mass")
            .unwrap_err()
            .contains("`mass`")
    );
    assert!(
        Param::parse_list("damping,damping")
            .unwrap_err()
            .contains("twice")
    );
    assert!(
        calibrate(&m, &tr, -1.0, &[Param::Damping])
            .unwrap_err()
            .contains("--payload")
    );
}
