//! Table "8d": Table 8 on the arm rather than on the design model.
//!
//! The adaptive closed loop of §4.4 (a step of 1 rad, T = 2 ms) with the
//! model's generated controller, run on a plant it was not derived from:
//! the distributed Euler–Bernoulli beam (the model's E, I, l and beam mass,
//! [`MODES`] modes, modal damping [`DAMPING`]), with white noise of variance
//! [`NOISE_VARIANCE`] (N m)² on Γc and the encoder quantised in steps of
//! [`ENCODER_STEP`] rad (the rig's resolution, §5.1). Each run lasts
//! [`DURATION_FACTOR`]·t_s so that the step's settling is measured.
//!
//! Per model and payload, over `seeds` runs:
//! - `converged_runs`, `wrong_runs` (converged more than 10 % off), `faults`
//!   (runs whose controller entered its fault state);
//! - `estimate_g_mean`, `estimate_g_std`, `error_pct`: the converged
//!   estimates and the error of their mean;
//! - `time_s`, `time_p95_s`: mean and 95th percentile of the time to converge;
//! - `overshoot_pct_max`, `settling_s_max`: the worst overshoot and 2 %
//!   settling (`None`: some run never settled) of the true tip angle.

use crate::figure::{Figure, Panel, Series};
use crate::reproduce::load;
use crate::scenario::{Loop, Outcome, Scenario, run};
use serde::Serialize;
use simulator::{Measurement, PlantConfig, PlantKind, Reference, TABLE1_PAYLOADS};

/// The models of the table.
pub const MODELS: [&str; 2] = ["lab_arm", "lab_arm_eight_mass"];
/// Modes of the distributed plant.
pub const MODES: usize = 5;
/// Its modal damping ratio.
pub const DAMPING: f64 = 0.01;
/// Noise on Γc, (N m)² per sample.
pub const NOISE_VARIANCE: f64 = 1e-5;
/// Encoder resolution, rad.
pub const ENCODER_STEP: f64 = 7e-5;
/// Run length in settling times.
pub const DURATION_FACTOR: f64 = 4.0;

/// One row of table 8d (the JSON field names are a contract: scripts read
/// them).
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// "8d"
    pub table: &'static str,
    /// the model file's stem
    pub model: String,
    /// g
    pub payload_g: f64,
    /// runs (seeds)
    pub runs: usize,
    /// runs whose stopping rule fired
    pub converged_runs: usize,
    /// converged more than 10 % off
    pub wrong_runs: usize,
    /// runs whose controller entered its fault state
    pub faults: usize,
    /// mean of the converged estimates, g
    pub estimate_g_mean: Option<f64>,
    /// their standard deviation, g
    pub estimate_g_std: Option<f64>,
    /// error of their mean, %
    pub error_pct: Option<f64>,
    /// mean time to converge, s
    pub time_s: Option<f64>,
    /// 95th percentile of the time to converge, s
    pub time_p95_s: Option<f64>,
    /// the largest overshoot of θt over all runs, %
    pub overshoot_pct_max: f64,
    /// the latest 2 % settling of θt over all runs, s (`None`: some run
    /// never settled within the run)
    pub settling_s_max: Option<f64>,
    /// the longest time to converge, s (flexid's extension)
    pub time_max_s: Option<f64>,
    /// runs whose overshoot exceeds 1 % (the goal)
    pub overshoot_runs: usize,
    /// runs not settled by 1.6 t_s (the goal)
    pub late_settling_runs: usize,
    /// the seed of the run with the largest overshoot (replay it with
    /// `flexid simulate … --seed N`)
    pub worst_overshoot_seed: Option<u64>,
    /// the seed of the run that settled last (or never)
    pub worst_settling_seed: Option<u64>,
    /// the model's settling time t_s, s (the goal is 1.6 t_s)
    pub settling_time_s: f64,
    /// the latest settling after the gain switch, s after the switch
    /// (flexid's extension: the part of the settling the controller owns)
    pub settling_after_switch_s_max: Option<f64>,
}

/// The scenario of one run.
pub fn scenario(m: &model_derive::Model, payload: f64, seed: u64) -> Result<Scenario, String> {
    let ctl = m.controller.as_ref().ok_or_else(|| {
        format!(
            "{}: table 8d needs the model's [controller] section",
            m.file
        )
    })?;
    let mut plant = PlantConfig::new(m.plant_beam(), payload, PlantKind::Distributed(MODES));
    plant.modal_damping = DAMPING;
    plant.motor_time_constant = ctl.motor_time_constant;
    Ok(Scenario {
        plant,
        reference: Reference::Step { angle: 1.0 },
        duration: DURATION_FACTOR * ctl.settling_time,
        measurement: Measurement {
            noise_variance: NOISE_VARIANCE,
            seed,
            encoder_step: Some(ENCODER_STEP),
        },
        outer: Loop::Adaptive,
        stop_at_convergence: false,
        fault: None,
    })
}

fn percentile(v: &mut [f64], p: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let i = ((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    Some(v[i])
}

/// Summarises the runs of one model and payload.
pub fn summarise(model: &str, payload: f64, settling_time: f64, runs: &[(u64, Outcome)]) -> Row {
    let worst_overshoot_seed = runs
        .iter()
        .max_by(|a, b| {
            let o = |x: &Outcome| x.overshoot_pct.unwrap_or(f64::INFINITY);
            o(&a.1).total_cmp(&o(&b.1))
        })
        .map(|(s, _)| *s);
    let worst_settling_seed = runs
        .iter()
        .max_by(|a, b| {
            let t = |x: &Outcome| x.settling_s.unwrap_or(f64::INFINITY);
            t(&a.1).total_cmp(&t(&b.1))
        })
        .map(|(s, _)| *s);
    let runs: Vec<Outcome> = runs.iter().map(|(_, o)| o.clone()).collect();
    let runs = &runs[..];
    let conv: Vec<&Outcome> = runs.iter().filter(|o| o.converged).collect();
    let est: Vec<f64> = conv
        .iter()
        .map(|o| o.estimate_kg)
        .filter(|v| v.is_finite())
        .collect();
    let n = est.len() as f64;
    let mean = (!est.is_empty()).then(|| est.iter().sum::<f64>() / n);
    let std = mean
        .map(|m| (est.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt());
    let mut times: Vec<f64> = conv.iter().filter_map(|o| o.time_s).collect();
    let time_s = (!times.is_empty()).then(|| times.iter().sum::<f64>() / times.len() as f64);
    let settle = |o: &Outcome| o.settling_s;
    let settling_s_max = runs
        .iter()
        .map(settle)
        .try_fold(0.0_f64, |acc, s| s.map(|s| acc.max(s)));
    let after = runs.iter().try_fold(0.0_f64, |acc, o| {
        let s = o.settling_s?;
        Some(acc.max(s - o.switch_s.unwrap_or(0.0)))
    });
    Row {
        table: "8d",
        model: model.to_string(),
        payload_g: payload * 1e3,
        runs: runs.len(),
        converged_runs: conv.len(),
        wrong_runs: conv
            .iter()
            .filter(|o| {
                let e = ((o.estimate_kg - payload) / payload).abs();
                e.is_nan() || e > 0.10
            })
            .count(),
        faults: runs.iter().filter(|o| o.fault_s.is_some()).count(),
        estimate_g_mean: mean.map(|m| m * 1e3),
        estimate_g_std: std.map(|s| s * 1e3),
        error_pct: mean.map(|m| 100.0 * (m - payload) / payload),
        time_s,
        time_p95_s: percentile(&mut times, 0.95),
        time_max_s: times.iter().copied().reduce(f64::max),
        overshoot_runs: runs
            .iter()
            .filter(|o| !o.overshoot_pct.is_some_and(|v| v <= 1.0))
            .count(),
        late_settling_runs: runs
            .iter()
            .filter(|o| !o.settling_s.is_some_and(|v| v <= 1.6 * settling_time))
            .count(),
        worst_overshoot_seed,
        worst_settling_seed,
        overshoot_pct_max: runs
            .iter()
            .map(|o| o.overshoot_pct.unwrap_or(f64::INFINITY))
            .fold(0.0, f64::max),
        settling_s_max,
        settling_time_s: settling_time,
        settling_after_switch_s_max: after,
    }
}

/// Table 8d over `models` (stems in `models/`), `seeds` runs per payload, in
/// parallel.
pub fn table8d_models(
    models: &[&str],
    seeds: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<Row>, String> {
    use rayon::prelude::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    let total = seeds * TABLE1_PAYLOADS.len() * models.len();
    let done = AtomicUsize::new(0);
    let mut out = Vec::new();
    for name in models {
        let m = load(name)?;
        let d = estimator_codegen::discretize_default(&m).map_err(|e| e.to_string())?;
        let ts = m
            .controller
            .as_ref()
            .map(|c| c.settling_time)
            .unwrap_or(f64::NAN);
        for &payload in TABLE1_PAYLOADS.iter() {
            let runs: Vec<Result<(u64, Outcome), String>> = (0..seeds)
                .into_par_iter()
                .map(|i| {
                    let seed = i as u64 + 1;
                    let sc = scenario(&m, payload, seed)?;
                    let r = run::<f64>(&d, &sc, None, false).map(|o| (seed, o));
                    let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                    if k.is_multiple_of((total / 20).max(1)) || k == total {
                        progress(k, total);
                    }
                    r
                })
                .collect();
            let runs: Vec<(u64, Outcome)> = runs.into_iter().collect::<Result<_, _>>()?;
            out.push(summarise(name, payload, ts, &runs));
        }
    }
    Ok(out)
}

/// Table 8d for the shipped models.
pub fn table8d(seeds: usize, progress: &(dyn Fn(usize, usize) + Sync)) -> Result<Vec<Row>, String> {
    table8d_models(&MODELS, seeds, progress)
}

/// The figure: tip angle and estimate of one run (seed 1) per payload, a
/// column per model.
pub fn figure() -> Result<Figure, String> {
    let mut panels = Vec::new();
    let mut ident = Vec::new();
    for name in MODELS {
        let m = load(name)?;
        let d = estimator_codegen::discretize_default(&m).map_err(|e| e.to_string())?;
        let mut tip = Vec::new();
        let mut est = Vec::new();
        let mut truth = Vec::new();
        for &payload in TABLE1_PAYLOADS.iter() {
            let sc = scenario(&m, payload, 1)?;
            let o = run::<f64>(&d, &sc, None, true)?;
            let t: Vec<f64> = o.rows.iter().map(|r| r.t).collect();
            let label = format!("{:.2} g", payload * 1e3);
            tip.push(Series::new(
                label.clone(),
                t.clone(),
                o.rows.iter().map(|r| r.theta_t).collect(),
            ));
            est.push(Series::new(
                label.clone(),
                t,
                o.rows.iter().map(|r| r.estimate).collect(),
            ));
            truth.push((label, payload));
        }
        panels.push(Panel {
            title: format!("{name}: tip angle θt"),
            x_label: "t (s)".into(),
            y_label: "θt (rad)".into(),
            series: tip,
            hlines: vec![("1 rad".into(), 1.0)],
            y_range: None,
            log_y: false,
        });
        ident.push(Panel {
            title: format!("{name}: payload estimate"),
            x_label: "t (s)".into(),
            y_label: "kg".into(),
            series: est,
            hlines: truth,
            y_range: Some((0.0, 0.3)),
            log_y: false,
        });
    }
    panels.extend(ident);
    Ok(Figure {
        title: format!(
            "Table 8d: the adaptive loop on the arm (distributed:{MODES}, ζ = {DAMPING}, noise {NOISE_VARIANCE:e}, encoder {ENCODER_STEP:e} rad), seed 1"
        ),
        panels,
        columns: MODELS.len(),
    })
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("—".into(), |x| format!("{x:.digits$}"))
}

/// Table 8d as text.
pub fn format(rows: &[Row]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    if rows.is_empty() {
        return s;
    }
    let _ = writeln!(
        s,
        "\nTable 8d: the adaptive loop on the arm (distributed:{MODES}, ζ = {DAMPING}, noise {NOISE_VARIANCE:e} on Γc, encoder steps {ENCODER_STEP:e} rad, step of 1 rad)"
    );
    let _ = writeln!(
        s,
        "  model              | payload g | runs | converged | wrong | faults | mean g | std g | error % | time s | p95 s | overshoot % max | > 1 % | settling s max | > 1.6 t_s | after switch s max | time s max"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "  {:18} | {:9.2} | {:4} | {:9} | {:5} | {:6} | {:>6} | {:>5} | {:>7} | {:>6} | {:>5} | {:15.3} | {:5} | {:>14} | {:9} | {:>18} | {:>10}",
            r.model,
            r.payload_g,
            r.runs,
            r.converged_runs,
            r.wrong_runs,
            r.faults,
            opt(r.estimate_g_mean, 2),
            opt(r.estimate_g_std, 2),
            r.error_pct.map_or("—".into(), |v| format!("{v:+.2}")),
            opt(r.time_s, 3),
            opt(r.time_p95_s, 3),
            r.overshoot_pct_max,
            r.overshoot_runs,
            r.settling_s_max
                .map_or("never".into(), |v| format!("{v:.3}")),
            r.late_settling_runs,
            r.settling_after_switch_s_max
                .map_or("never".into(), |v| format!("{v:.3}")),
            opt(r.time_max_s, 3),
        );
    }
    s
}
