//! Table "8+": every estimator against the Cramér–Rao bound.
//!
//! For the Table 8 setup (closed loop, adaptive PD, 1 rad step, noise
//! variance 1e-5 (N m)² per Γc sample) and for the §4.1 open-loop ramp
//! (1 rad/s) with the same noise, per payload and per estimator, over
//! `seeds` noise realisations:
//!
//! - `rms_error_pct`, `bias_pct`: RMS and mean of the converged estimates'
//!   error, % of the payload (converged runs only);
//! - `time_s`: mean time to converge;
//! - `crlb_std_pct`: the Cramér–Rao bound on the payload's standard
//!   deviation from the data each run used (samples up to its stopping
//!   time; [`crate::scenario::crlb_std_kg`]), RMS over the converged runs, %
//!   of the payload;
//! - `rms_over_crlb` = `rms_error_pct` / `crlb_std_pct`: 1 is the best any
//!   unbiased estimator can do with that data.
//!
//! `method` is `"flexid"` for the model's default estimator (the
//! output-error bank, `oe`), `"paper"` for the paper's algorithm (its
//! discretisation, form, ratio and absolute rule), or the estimator's name
//! for the others (`lsq`, `iv`: flexid's equation-error estimators; `ratio`:
//! the pointwise ratio in flexid's stable form).

use crate::reproduce::{flexid_variant, load, open_loop, paper_variant};
use crate::scenario::{Loop, Outcome, crlb_std_kg, run};
use estimator_codegen::Discretized;
use serde::Serialize;
use simulator::{PlantKind, Reference, TABLE1_PAYLOADS};

/// The noise of Table 8, (N m)² per Γc sample.
pub const NOISE_VARIANCE: f64 = 1e-5;

/// One row of table 8+ (the JSON field names are a contract: scripts read
/// them).
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// g
    pub payload_g: f64,
    /// "closed" | "open"
    pub scenario: &'static str,
    /// "flexid", "paper" or an estimator's name
    pub method: String,
    /// runs (seeds)
    pub runs: usize,
    /// runs whose stopping rule fired within the run
    pub converged_runs: usize,
    /// converged more than 10 % off
    pub wrong_runs: usize,
    /// RMS error of the converged estimates, %
    pub rms_error_pct: Option<f64>,
    /// mean error of the converged estimates, %
    pub bias_pct: Option<f64>,
    /// mean time to converge, s
    pub time_s: Option<f64>,
    /// 95th percentile of the time to converge, s (flexid's extension)
    pub time_p95_s: Option<f64>,
    /// the longest time to converge, s (flexid's extension)
    pub time_max_s: Option<f64>,
    /// RMS over the converged runs of the Cramér–Rao bound at their stopping time, %
    pub crlb_std_pct: Option<f64>,
    /// rms_error_pct / crlb_std_pct
    pub rms_over_crlb: Option<f64>,
}

/// The estimators compared: (method label, discretised model, runtime method override).
fn variants() -> Result<Vec<(String, Discretized, Option<runtime::Method>)>, String> {
    let m = load("lab_arm")?;
    let flexid = flexid_variant(&m, 0.0)?;
    Ok(vec![
        ("flexid".to_string(), flexid.clone(), None),
        ("paper".to_string(), paper_variant(&m, 0.0)?, None),
        (
            "lsq".to_string(),
            flexid.clone(),
            Some(runtime::Method::Lsq),
        ),
        ("iv".to_string(), flexid.clone(), Some(runtime::Method::Iv)),
        ("ratio".to_string(), flexid, Some(runtime::Method::Ratio)),
    ])
}

/// Runs table 8+ with `seeds` noise realisations per payload, scenario and
/// method; `progress(done, total)` is called now and then.
pub fn table8plus(
    seeds: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<Row>, String> {
    table8plus_methods(seeds, None, progress)
}

/// [`table8plus`] for the named methods only (`None`: all).
pub fn table8plus_methods(
    seeds: usize,
    methods: Option<&[&str]>,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<Row>, String> {
    use rayon::prelude::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    let m = load("lab_arm")?;
    let mut variants = variants()?;
    if let Some(keep) = methods {
        variants.retain(|(name, _, _)| keep.contains(&name.as_str()));
    }
    if variants.is_empty() {
        return Err("table 8+: no such method".into());
    }
    let scenarios = ["closed", "open"];
    let total = seeds * TABLE1_PAYLOADS.len() * variants.len() * scenarios.len();
    let done = AtomicUsize::new(0);
    let mut out = Vec::new();
    for &payload in &TABLE1_PAYLOADS {
        for &scenario in &scenarios {
            let mut base = open_loop(&m, payload, PlantKind::Single, 2.0);
            base.measurement.noise_variance = NOISE_VARIANCE;
            base.stop_at_convergence = true;
            if scenario == "closed" {
                base.reference = Reference::Step { angle: 1.0 };
                base.outer = Loop::Adaptive;
            }
            // Open loop: θm does not depend on the noise, so the bound
            // depends only on the stopping sample: one sensitivity run.
            let open_fisher = if scenario == "open" {
                let mut sc = base.clone();
                sc.measurement.noise_variance = 0.0;
                sc.stop_at_convergence = false;
                let o = run::<f64>(&variants[0].1, &sc, None, false)?;
                let s =
                    simulator::payload_sensitivity_delayed(&sc.plant, m.period, o.delay, &o.inputs)
                        .map_err(|e| e.to_string())?;
                Some(simulator::cumulative_fisher(&s, NOISE_VARIANCE))
            } else {
                None
            };
            for (method, d, over) in &variants {
                let results: Vec<Result<(Outcome, Option<f64>), String>> = (0..seeds)
                    .into_par_iter()
                    .map(|seed| {
                        let mut sc = base.clone();
                        sc.measurement.seed = seed as u64 + 1;
                        let o = run::<f64>(d, &sc, *over, false)?;
                        let crlb = match (o.sample, &open_fisher) {
                            (Some(k), Some(fi)) => fi.get(k).map(|&i| simulator::crlb_std(i)),
                            (Some(k), None) => Some(crlb_std_kg(&sc, m.period, &o, k)?),
                            (None, _) => None,
                        };
                        let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                        if k.is_multiple_of((total / 20).max(1)) || k == total {
                            progress(k, total);
                        }
                        Ok((o, crlb))
                    })
                    .collect();
                let results: Vec<(Outcome, Option<f64>)> =
                    results.into_iter().collect::<Result<_, _>>()?;
                out.push(summarise(payload, scenario, method, seeds, &results));
            }
        }
    }
    Ok(out)
}

fn summarise(
    payload: f64,
    scenario: &'static str,
    method: &str,
    runs: usize,
    results: &[(Outcome, Option<f64>)],
) -> Row {
    let conv: Vec<&(Outcome, Option<f64>)> = results
        .iter()
        .filter(|(o, _)| o.converged && o.estimate_kg.is_finite())
        .collect();
    let errs: Vec<f64> = conv
        .iter()
        .map(|(o, _)| 100.0 * (o.estimate_kg - payload) / payload)
        .collect();
    let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    let rms = mean(&errs.iter().map(|e| e * e).collect::<Vec<_>>()).map(f64::sqrt);
    let bounds: Vec<f64> = conv
        .iter()
        .filter_map(|(_, c)| *c)
        .map(|c| 100.0 * c / payload)
        .collect();
    let crlb = mean(&bounds.iter().map(|b| b * b).collect::<Vec<_>>()).map(f64::sqrt);
    let mut times: Vec<f64> = conv.iter().filter_map(|(o, _)| o.time_s).collect();
    times.sort_by(f64::total_cmp);
    let p95 =
        (!times.is_empty()).then(|| times[((times.len() - 1) as f64 * 0.95).round() as usize]);
    let tmax = times.last().copied();
    Row {
        payload_g: payload * 1e3,
        scenario,
        method: method.to_string(),
        runs,
        converged_runs: conv.len(),
        wrong_runs: errs.iter().filter(|e| e.abs() > 10.0).count(),
        rms_error_pct: rms,
        bias_pct: mean(&errs),
        time_s: mean(&times),
        time_p95_s: p95,
        time_max_s: tmax,
        crlb_std_pct: crlb,
        rms_over_crlb: match (rms, crlb) {
            (Some(r), Some(c)) if c > 0.0 => Some(r / c),
            _ => None,
        },
    }
}

/// Table 8+ as a figure: per scenario, each estimator's RMS error against
/// the payload, with the Cramér–Rao bound at flexid's stopping times (log
/// scale: the bound and the paper's estimator are a factor 5–10 apart).
pub fn figure(rows: &[Row]) -> crate::figure::Figure {
    use crate::figure::{Panel, Series};
    let mut panels = Vec::new();
    for scenario in ["closed", "open"] {
        let mut methods: Vec<&str> = Vec::new();
        for r in rows.iter().filter(|r| r.scenario == scenario) {
            if !methods.contains(&r.method.as_str()) {
                methods.push(&r.method);
            }
        }
        let mut series: Vec<Series> = methods
            .iter()
            .filter_map(|m| {
                let (x, y): (Vec<f64>, Vec<f64>) = rows
                    .iter()
                    .filter(|r| r.scenario == scenario && r.method == *m)
                    .filter_map(|r| r.rms_error_pct.map(|e| (r.payload_g, e)))
                    .unzip();
                (!x.is_empty()).then(|| Series {
                    label: format!("{m} RMS error"),
                    x,
                    y,
                })
            })
            .collect();
        let (x, y): (Vec<f64>, Vec<f64>) = rows
            .iter()
            .filter(|r| r.scenario == scenario && r.method == "flexid")
            .filter_map(|r| r.crlb_std_pct.map(|c| (r.payload_g, c)))
            .unzip();
        if !x.is_empty() {
            series.push(Series {
                label: "Cramér–Rao bound (flexid's data)".into(),
                x,
                y,
            });
        }
        panels.push(Panel {
            title: if scenario == "closed" {
                "closed loop (Table 8 setup)".into()
            } else {
                "open loop (§4.1 ramp)".into()
            },
            x_label: "payload (g)".into(),
            y_label: "% of the payload".into(),
            series,
            hlines: vec![],
            y_range: None,
            log_y: true,
        });
    }
    crate::figure::Figure {
        title: format!(
            "Table 8+: RMS error vs the Cramér–Rao bound (noise {NOISE_VARIANCE:e} (N m)² on Γc)"
        ),
        panels,
        columns: 1,
    }
}

/// Table 8+ as text.
pub fn format(rows: &[Row]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    if rows.is_empty() {
        return s;
    }
    let _ = writeln!(
        s,
        "\nTable 8+: estimators against the Cramér–Rao bound (noise variance {NOISE_VARIANCE:e} on Γc; closed = Table 8's loop, open = §4.1 ramp)"
    );
    let _ = writeln!(
        s,
        "  payload g | scenario | method |  runs | converged | wrong | RMS err % | bias % | time s (mean / 95 % / max) | CRLB % | RMS/CRLB"
    );
    let f = |v: Option<f64>, p: usize| v.map_or("—".to_string(), |x| format!("{x:.p$}"));
    for r in rows {
        let _ = writeln!(
            s,
            "  {:9.2} | {:8} | {:6} | {:5} | {:9} | {:5} | {:>9} | {:>6} | {:>6} / {:>5} / {:>5} | {:>6} | {:>8}",
            r.payload_g,
            r.scenario,
            r.method,
            r.runs,
            r.converged_runs,
            r.wrong_runs,
            f(r.rms_error_pct, 3),
            r.bias_pct.map_or("—".to_string(), |x| format!("{x:+.3}")),
            f(r.time_s, 3),
            f(r.time_p95_s, 3),
            f(r.time_max_s, 3),
            f(r.crlb_std_pct, 3),
            f(r.rms_over_crlb, 2),
        );
    }
    s
}
