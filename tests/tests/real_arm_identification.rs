//! Identification on a real arm (README.md, "Identification on a real
//! arm"): the output-error bank on plants it was not built from — the
//! distributed Euler–Bernoulli beam truncated to other mode counts than the
//! bank's (whose higher modes are one residual mode), with modal damping,
//! gauge noise and encoder steps — and the shipped single-mass file with its
//! default beam-mass correction.
//!
//! Accuracy is judged against the Cramér–Rao bound of the very run
//! (`flexid::scenario::crlb_std_kg`: the plant's own sensitivities along the
//! motor inputs applied), at a fixed horizon so that every seed sees the
//! same amount of data.

use std::path::Path;

use flexid::scenario::{Loop, Scenario, crlb_std_kg, run};
use model_derive::Model;
use simulator::{DampingProfile, Measurement, PlantConfig, PlantKind, Reference};

const NOISE: f64 = 1e-5;
const ENCODER: f64 = 7e-5;

fn lab_arm_text() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/lab_arm.toml"))
        .unwrap()
}

/// The lab arm's file with `[beam]` and `[estimator]` lines added.
fn variant(beam: &str, estimator: &str) -> Model {
    let text = flexid::models::with_lines(&lab_arm_text(), beam, estimator);
    Model::from_str_named(&text, "variant.toml", "variant").unwrap()
}

fn scenario(m: &Model, payload: f64, kind: PlantKind, zeta: f64, seed: u64) -> Scenario {
    let mut plant = PlantConfig::new(m.plant_beam(), payload, kind);
    plant.modal_damping = zeta;
    Scenario {
        plant,
        reference: Reference::Ramp { rate: 1.0 },
        duration: 1.0,
        measurement: Measurement {
            noise_variance: NOISE,
            encoder_step: Some(ENCODER),
            seed,
        },
        outer: Loop::Open,
        stop_at_convergence: false,
        fault: None,
    }
}

struct Stats {
    mean_pct: f64,
    rms_pct: f64,
    crlb_pct: f64,
    zeta: Vec<f64>,
}

/// Errors at the 1 s horizon over `seeds` seeds, and the bound.
fn measure(m: &Model, payload: f64, sc: impl Fn(u64) -> Scenario, seeds: u64) -> Stats {
    let d = estimator_codegen::discretize_default(m).unwrap();
    let mut e = Vec::new();
    let mut crlb = 0.0;
    let mut zeta = Vec::new();
    for seed in 1..=seeds {
        let s = sc(seed);
        let o = run::<f64>(&d, &s, None, false).unwrap();
        e.push(100.0 * (o.final_estimate_kg - payload) / payload);
        zeta.push(o.damping.0);
        if seed == 1 {
            crlb = 100.0 * crlb_std_kg(&s, m.period, &o, o.samples).unwrap() / payload;
        }
    }
    let n = e.len() as f64;
    Stats {
        mean_pct: e.iter().sum::<f64>() / n,
        rms_pct: (e.iter().map(|x| x * x).sum::<f64>() / n).sqrt(),
        crlb_pct: crlb,
        zeta,
    }
}

/// The distributed bank on distributed beams of 3 and 8 modes (the bank
/// keeps 2 and merges the rest): at the bound, where the single-mass bank
/// without a correction is biased by many bounds.
#[test]
fn the_distributed_bank_is_at_the_bound_on_the_distributed_beam() {
    let dist = variant("", "beam_model = \"distributed\"");
    let single = variant("", "beam_mass_correction = 0.0");
    for (p, kind) in [
        (0.02134, PlantKind::Distributed(8)),
        (0.09982, PlantKind::Distributed(3)),
        (0.19992, PlantKind::Distributed(8)),
    ] {
        let s = measure(&dist, p, |seed| scenario(&dist, p, kind, 0.0, seed), 8);
        println!(
            "distributed bank, {kind:?}, {:.2} g: mean {:+.3} %, rms {:.3} %, bound {:.3} %",
            p * 1e3,
            s.mean_pct,
            s.rms_pct,
            s.crlb_pct
        );
        assert!(
            s.rms_pct <= 2.0 * s.crlb_pct,
            "{p}: rms {} vs bound {}",
            s.rms_pct,
            s.crlb_pct
        );
        let b = measure(&single, p, |seed| scenario(&single, p, kind, 0.0, seed), 2);
        println!(
            "  single-mass bank, no correction: mean {:+.3} %",
            b.mean_pct
        );
        assert!(
            b.mean_pct > 5.0 * b.crlb_pct,
            "{p}: {} vs bound {}",
            b.mean_pct,
            b.crlb_pct
        );
    }
}

/// Known per-mode damping in the file reaches the bank and, through
/// `apply_model_damping`, the plant; with it the bank is at the bound.
#[test]
fn known_damping_per_mode_is_used_by_bank_and_plant() {
    let m = variant("damping = [0.01, 0.02]", "beam_model = \"distributed\"");
    assert_eq!(
        m.beam.damping,
        model_derive::Damping::Known(vec![0.01, 0.02])
    );
    let p = 0.06082;
    let s = measure(
        &m,
        p,
        |seed| {
            let mut sc = scenario(&m, p, PlantKind::Distributed(5), 0.0, seed);
            flexid::simulate::apply_model_damping(&mut sc.plant, &m);
            assert_eq!(
                sc.plant.damping_profile,
                DampingProfile::per_mode(&[0.01, 0.02]).unwrap()
            );
            assert_eq!(
                (sc.plant.zeta(0), sc.plant.zeta(1), sc.plant.zeta(4)),
                (0.01, 0.02, 0.02)
            );
            sc
        },
        8,
    );
    println!(
        "known damping: mean {:+.3} %, rms {:.3} %, bound {:.3} %",
        s.mean_pct, s.rms_pct, s.crlb_pct
    );
    assert!(
        s.rms_pct <= 2.0 * s.crlb_pct,
        "rms {} vs bound {}",
        s.rms_pct,
        s.crlb_pct
    );
    // The same plant with the damping left out of the file: biased.
    let undamped = variant("", "beam_model = \"distributed\"");
    let b = measure(
        &undamped,
        p,
        |seed| {
            let mut sc = scenario(&m, p, PlantKind::Distributed(5), 0.0, seed);
            flexid::simulate::apply_model_damping(&mut sc.plant, &m);
            sc
        },
        8,
    );
    println!(
        "damping left out: mean {:+.3} %, rms {:.3} %",
        b.mean_pct, b.rms_pct
    );
    assert!(b.rms_pct > s.rms_pct, "{} vs {}", b.rms_pct, s.rms_pct);
}

/// `damping = "estimate"` over [0, 0.05]: ζ anywhere in the range, not
/// given to the estimator: the payload within 2× its bound (the bound with
/// ζ known, the stricter one) and ζ identified.
#[test]
fn estimated_damping_recovers_payload_and_damping() {
    let m = variant(
        "damping = \"estimate\"\ndamping_range = [0.0, 0.05]",
        "beam_model = \"distributed\"",
    );
    for (p, zeta) in [(0.02134, 0.035), (0.09982, 0.012), (0.19992, 0.048)] {
        let s = measure(
            &m,
            p,
            |seed| scenario(&m, p, PlantKind::Distributed(6), zeta, seed),
            6,
        );
        let zm = s.zeta.iter().sum::<f64>() / s.zeta.len() as f64;
        println!(
            "estimated damping, ζ = {zeta}, {:.2} g: mean {:+.3} %, rms {:.3} %, bound {:.3} %, ζ̂ {zm:.4}",
            p * 1e3,
            s.mean_pct,
            s.rms_pct,
            s.crlb_pct
        );
        assert!(
            s.rms_pct <= 2.0 * s.crlb_pct,
            "{p}: rms {} vs bound {}",
            s.rms_pct,
            s.crlb_pct
        );
        assert!(
            s.zeta.iter().all(|z| (z - zeta).abs() < 0.005),
            "{:?}",
            s.zeta
        );
    }
}

/// The shipped single-mass file on the distributed beam it describes: the
/// default m_b/4 correction keeps every Table 1 payload within 1 % at the
/// stopping rule, with noise and encoder steps (README.md, "Identification
/// on a real arm").
#[test]
fn the_shipped_single_mass_file_is_within_one_percent_on_the_distributed_beam() {
    let m = Model::from_path(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/lab_arm.toml"))
        .unwrap();
    assert_eq!(m.estimator.beam_mass_correction, 0.25);
    let d = estimator_codegen::discretize_default(&m).unwrap();
    for p in simulator::TABLE1_PAYLOADS {
        let mut e = Vec::new();
        for seed in 1..=4 {
            let mut sc = scenario(&m, p, PlantKind::Distributed(5), 0.0, seed);
            sc.duration = 2.0;
            sc.stop_at_convergence = true;
            let o = run::<f64>(&d, &sc, None, false).unwrap();
            assert!(o.converged, "{p} seed {seed}");
            e.push(100.0 * (o.estimate_kg - p) / p);
        }
        let mean = e.iter().sum::<f64>() / e.len() as f64;
        println!(
            "lab_arm on distributed:5, {:.2} g: {e:.3?} %, mean {mean:+.3} %",
            p * 1e3
        );
        assert!(mean.abs() < 1.0, "{p}: {mean}");
    }
}
