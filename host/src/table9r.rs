//! Table "9r": the paper's Table 9 — the payload identified on
//! the real arm, in the adaptive loop — simulated as a real rig, per
//! estimator configuration.
//!
//! The rig: the distributed Euler–Bernoulli beam ([`MODES`] modes, modal
//! damping [`DAMPING`]), the lab arm's I, l and beam mass but an E
//! [`E_RIG`]× the file's (the file is 3 % off), white noise of variance
//! [`NOISE_VARIANCE`] (N m)² on Γc and the encoder in steps of
//! [`ENCODER_STEP`] rad; the adaptive closed loop of §4.4 (a 1 rad step),
//! each run stopped when the estimator converges (at most
//! [`MAX_DURATION`] s).
//!
//! The configurations ([`CONFIGS`]): the shipped single-mass file, the
//! shipped eight-mass file, the single-mass file with the distributed bank
//! (`beam_model = "distributed"`), the same with `damping = "estimate"`
//! over [0, 0.05], and the distributed bank after `flexid calibrate`
//! (stiffness, damping, gauge gain) on one open-loop §4.1 ramp of the rig at
//! [`CALIBRATION_PAYLOAD`] kg.
//!
//! Per configuration and payload: the converged runs, the wrong ones (more
//! than 10 % off), the mean error and the RMS error of the converged
//! estimates, the mean time to converge, the Cramér–Rao bound of the rig at
//! the stopping sample (averaged over the first [`CRLB_RUNS`] runs: the
//! bound with only the payload unknown, the rig's own sensitivities) and
//! the RMS error over it; `paper_error_pct` is Table 9's.

use crate::reproduce::load;
use crate::scenario::{Loop, Outcome, Scenario, crlb_std_kg, run};
use model_derive::Model;
use serde::Serialize;
use simulator::{Beam, Measurement, PlantConfig, PlantKind, Reference, TABLE1_PAYLOADS};

/// Modes of the rig's distributed beam.
pub const MODES: usize = 5;
/// The rig's modal damping ratio.
pub const DAMPING: f64 = 0.01;
/// Noise on Γc, (N m)² per sample.
pub const NOISE_VARIANCE: f64 = 1e-5;
/// Encoder resolution, rad.
pub const ENCODER_STEP: f64 = 7e-5;
/// The rig's E over the file's.
pub const E_RIG: f64 = 1.03;
/// Longest run, s.
pub const MAX_DURATION: f64 = 3.0;
/// The payload `calibrate` is run on, kg.
pub const CALIBRATION_PAYLOAD: f64 = 0.09982;
/// Runs per row whose Cramér–Rao bound is computed.
pub const CRLB_RUNS: usize = 10;

/// The configurations, in order.
pub const CONFIGS: [&str; 5] = [
    "single-mass as shipped",
    "eight-mass lumped",
    "distributed bank",
    "distributed bank, damping estimated",
    "distributed bank, calibrated",
];

/// Table 9 (§5.2, experiments, single-mass estimator): payload (g), the
/// estimated value (g), the printed relative error (%). The first row is
/// inconsistent as printed (19.60 g is −8.15 %, the table says 10.50 %; the
/// second row's absolute error 2.92 g should be 5.72 g); the relative
/// column is what we compare with, signed like the estimates (all below).
pub const PAPER: [(f64, f64, f64); 5] = [
    (21.34, 19.60, 10.50),
    (60.82, 55.10, 9.40),
    (99.82, 92.22, 7.61),
    (150.23, 149.02, 0.81),
    (199.92, 196.29, 1.82),
];

/// One row of table 9r (the JSON field names are a contract: scripts read
/// them).
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// "9r"
    pub table: &'static str,
    /// one of [`CONFIGS`]
    pub config: String,
    /// g
    pub payload_g: f64,
    /// runs (seeds)
    pub runs: usize,
    /// runs whose stopping rule fired
    pub converged_runs: usize,
    /// converged more than 10 % off
    pub wrong_runs: usize,
    /// mean error of the converged estimates, %
    pub error_pct: Option<f64>,
    /// their RMS error, %
    pub rms_error_pct: Option<f64>,
    /// mean time to converge, s
    pub time_s: Option<f64>,
    /// the rig's Cramér–Rao bound at the stopping sample, % (RMS over the
    /// first [`CRLB_RUNS`] converged runs)
    pub crlb_std_pct: Option<f64>,
    /// rms_error_pct / crlb_std_pct
    pub rms_over_crlb: Option<f64>,
    /// Table 9's relative error, signed, %
    pub paper_error_pct: f64,
}

/// The lab arm's file text with lines added to `[beam]` and `[estimator]`.
fn lab_arm_variant(beam: &str, estimator: &str) -> Result<String, String> {
    let text = crate::models::shipped("lab_arm")
        .ok_or("the shipped models hold no lab_arm")?
        .text;
    Ok(crate::models::with_lines(text, beam, estimator))
}

fn parse(text: &str, name: &str) -> Result<Model, String> {
    Model::from_str_named(text, &format!("{name}.toml"), name).map_err(|e| e.to_string())
}

/// The rig's plant at `payload`, from the shipped lab arm's beam.
pub fn rig(payload: f64) -> Result<PlantConfig, String> {
    let m = load("lab_arm")?;
    let mut plant = PlantConfig::new(
        Beam {
            length: m.beam.length,
            ei: m.beam.ei * E_RIG,
            beam_mass: m.beam.mass,
        },
        payload,
        PlantKind::Distributed(MODES),
    );
    plant.modal_damping = DAMPING;
    if let Some(c) = &m.controller {
        plant.motor_time_constant = c.motor_time_constant;
    }
    Ok(plant)
}

fn measurement(seed: u64) -> Measurement {
    Measurement {
        noise_variance: NOISE_VARIANCE,
        seed,
        encoder_step: Some(ENCODER_STEP),
    }
}

/// The calibrated distributed-bank file: `calibrate` on the rig's §4.1
/// ramp (2 s, open loop, seed 0) at [`CALIBRATION_PAYLOAD`].
pub fn calibrated() -> Result<(Model, crate::calibrate::Calibration), String> {
    use crate::calibrate::{DEFAULT_FIT, calibrate, edited_model_text};
    let text = lab_arm_variant("", "beam_model = \"distributed\"")?;
    let m = parse(&text, "lab_arm_distributed")?;
    let d = estimator_codegen::discretize_default(&m).map_err(|e| e.to_string())?;
    let sc = Scenario {
        plant: rig(CALIBRATION_PAYLOAD)?,
        reference: Reference::Ramp { rate: 1.0 },
        duration: 2.0,
        measurement: measurement(0),
        outer: Loop::Open,
        stop_at_convergence: false,
        fault: None,
    };
    let o = run::<f64>(&d, &sc, None, true)?;
    let trace = crate::trace::Trace {
        t: o.rows.iter().map(|r| r.t).collect(),
        theta_m: o.rows.iter().map(|r| r.theta_m).collect(),
        gamma_c: o.rows.iter().map(|r| r.gamma_c).collect(),
    };
    let c = calibrate(&m, &trace, CALIBRATION_PAYLOAD, &DEFAULT_FIT)?;
    let out = edited_model_text(&text, "lab_arm_calibrated.toml", &c)?;
    Ok((parse(&out, "lab_arm_calibrated")?, c))
}

/// The configurations' model files.
pub fn configs() -> Result<Vec<(String, Model)>, String> {
    let dist = lab_arm_variant("", "beam_model = \"distributed\"")?;
    let est = lab_arm_variant(
        "damping = \"estimate\"\ndamping_range = [0.0, 0.05]",
        "beam_model = \"distributed\"",
    )?;
    Ok(vec![
        (CONFIGS[0].into(), load("lab_arm")?),
        (CONFIGS[1].into(), load("lab_arm_eight_mass")?),
        (CONFIGS[2].into(), parse(&dist, "lab_arm_distributed")?),
        (CONFIGS[3].into(), parse(&est, "lab_arm_damping_estimated")?),
        (CONFIGS[4].into(), calibrated()?.0),
    ])
}

/// One run of configuration `m` on the rig.
fn one(
    d: &estimator_codegen::Discretized,
    payload: f64,
    seed: u64,
) -> Result<(Scenario, Outcome), String> {
    let sc = Scenario {
        plant: rig(payload)?,
        reference: Reference::Step { angle: 1.0 },
        duration: MAX_DURATION,
        measurement: measurement(seed),
        outer: Loop::Adaptive,
        stop_at_convergence: true,
        fault: None,
    };
    let o = run::<f64>(d, &sc, None, false)?;
    Ok((sc, o))
}

/// Table 9r, `seeds` runs per configuration and payload, in parallel.
pub fn table9r(seeds: usize, progress: &(dyn Fn(usize, usize) + Sync)) -> Result<Vec<Row>, String> {
    table9r_configs(&configs()?, seeds, progress)
}

/// Table 9r over the given configurations.
pub fn table9r_configs(
    configs: &[(String, Model)],
    seeds: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<Row>, String> {
    use rayon::prelude::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    let total = seeds * TABLE1_PAYLOADS.len() * configs.len();
    let done = AtomicUsize::new(0);
    let mut out = Vec::new();
    for (name, m) in configs {
        let d = estimator_codegen::discretize_default(m).map_err(|e| e.to_string())?;
        for (pi, &payload) in TABLE1_PAYLOADS.iter().enumerate() {
            let runs: Vec<Result<(Outcome, Option<f64>), String>> = (0..seeds)
                .into_par_iter()
                .map(|i| {
                    let seed = i as u64 + 1;
                    let (sc, o) = one(&d, payload, seed)?;
                    let bound = match o.sample {
                        Some(k) if i < CRLB_RUNS => Some(crlb_std_kg(&sc, m.period, &o, k + 1)?),
                        _ => None,
                    };
                    let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                    if k.is_multiple_of((total / 20).max(1)) || k == total {
                        progress(k, total);
                    }
                    Ok((o, bound))
                })
                .collect();
            let runs: Vec<(Outcome, Option<f64>)> = runs.into_iter().collect::<Result<_, _>>()?;
            out.push(summarise(name, payload, PAPER[pi].2, &runs));
        }
    }
    Ok(out)
}

fn summarise(config: &str, payload: f64, paper_rel: f64, runs: &[(Outcome, Option<f64>)]) -> Row {
    let conv: Vec<&Outcome> = runs.iter().map(|r| &r.0).filter(|o| o.converged).collect();
    let err: Vec<f64> = conv
        .iter()
        .map(|o| 100.0 * (o.estimate_kg - payload) / payload)
        .filter(|e| e.is_finite())
        .collect();
    let n = err.len() as f64;
    let mean = (!err.is_empty()).then(|| err.iter().sum::<f64>() / n);
    let rms = (!err.is_empty()).then(|| (err.iter().map(|e| e * e).sum::<f64>() / n).sqrt());
    let times: Vec<f64> = conv.iter().filter_map(|o| o.time_s).collect();
    let bounds: Vec<f64> = runs
        .iter()
        .filter_map(|r| r.1)
        .filter(|b| b.is_finite())
        .map(|b| 100.0 * b / payload)
        .collect();
    let crlb = (!bounds.is_empty())
        .then(|| (bounds.iter().map(|b| b * b).sum::<f64>() / bounds.len() as f64).sqrt());
    Row {
        table: "9r",
        config: config.to_string(),
        payload_g: payload * 1e3,
        runs: runs.len(),
        converged_runs: conv.len(),
        wrong_runs: err.iter().filter(|e| e.abs() > 10.0).count() + (conv.len() - err.len()),
        error_pct: mean,
        rms_error_pct: rms,
        time_s: (!times.is_empty()).then(|| times.iter().sum::<f64>() / times.len() as f64),
        crlb_std_pct: crlb,
        rms_over_crlb: match (rms, crlb) {
            (Some(r), Some(c)) if c > 0.0 => Some(r / c),
            _ => None,
        },
        paper_error_pct: -paper_rel,
    }
}

/// The table as text.
pub fn format(rows: &[Row]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Table 9r: Table 9 on a simulated rig (adaptive loop, distributed:{MODES}, ζ = {DAMPING}, noise {NOISE_VARIANCE:e}, encoder {ENCODER_STEP:e} rad, E {:+.0} % off the files)",
        100.0 * (E_RIG - 1.0)
    );
    let _ = writeln!(
        s,
        "{:<36} {:>8} {:>6} {:>6} {:>6} {:>9} {:>9} {:>7} {:>8} {:>7} {:>9}",
        "config",
        "payload",
        "runs",
        "conv",
        "wrong",
        "error%",
        "rms%",
        "time s",
        "crlb%",
        "rms/cr",
        "paper%"
    );
    let f = |v: Option<f64>, p: usize| v.map_or("-".to_string(), |x| format!("{x:.p$}"));
    for r in rows {
        let _ = writeln!(
            s,
            "{:<36} {:>8.2} {:>6} {:>6} {:>6} {:>9} {:>9} {:>7} {:>8} {:>7} {:>9.2}",
            r.config,
            r.payload_g,
            r.runs,
            r.converged_runs,
            r.wrong_runs,
            f(r.error_pct, 3),
            f(r.rms_error_pct, 3),
            f(r.time_s, 3),
            f(r.crlb_std_pct, 3),
            f(r.rms_over_crlb, 2),
            r.paper_error_pct
        );
    }
    s
}
