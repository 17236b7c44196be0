//! `flexid estimate MODEL.toml --trace FILE.csv`: the model's estimator —
//! exactly the runtime's, generated code where the model is built in — run
//! over a recorded experiment (the paper's §5).
//!
//! The trace format and its checks are in [`crate::trace`]; this module
//! turns the outcome into the report (text, JSON, CSV, plot).

use crate::plot::{Figure, render};
use crate::trace::{PeriodCheck, Trace, TraceOutcome, check_period, read_trace_with, run_trace};
use model_derive::model::Model;
use serde_json::json;
use std::path::{Path, PathBuf};

/// `flexid estimate` arguments.
#[derive(Clone, Debug)]
pub struct EstimateArgs {
    /// The recorded CSV.
    pub trace: PathBuf,
    /// Its layout and units.
    pub format: crate::trace::TraceFormat,
    /// ratio | lsq | iv | oe (default: the model file's).
    pub estimator: Option<String>,
    /// Run in f32 instead of f64.
    pub f32: bool,
    /// Relative tolerance on the mean sampling period.
    pub period_tolerance: f64,
    /// Per-sample CSV out.
    pub csv: Option<PathBuf>,
    /// Plot path (.svg / .png).
    pub plot: Option<PathBuf>,
    /// JSON summary on stdout.
    pub json: bool,
    /// Known payload, kg, if the experimenter weighed it: adds the error.
    pub reference_payload: Option<f64>,
}

/// Parses `--estimator`.
pub fn parse_method(s: Option<&str>) -> Result<Option<runtime::Method>, String> {
    match s {
        None => Ok(None),
        Some("ratio") => Ok(Some(runtime::Method::Ratio)),
        Some("lsq") => Ok(Some(runtime::Method::Lsq)),
        Some("iv") => Ok(Some(runtime::Method::Iv)),
        Some("oe") => Ok(Some(runtime::Method::Oe)),
        Some(o) => Err(format!("--estimator `{o}`: expected ratio, lsq, iv or oe")),
    }
}

/// The window std at about `points` evenly spaced samples (and the last one):
/// the "std over time" of the text report.
fn std_over_time(o: &TraceOutcome, points: usize) -> Vec<(f64, f64, f64)> {
    let n = o.rows.len();
    if n == 0 {
        return vec![];
    }
    let step = n.div_ceil(points.max(1)).max(1);
    let mut v: Vec<_> = o
        .rows
        .iter()
        .enumerate()
        .filter(|(k, _)| (k + 1) % step == 0)
        .map(|(_, r)| (r.t, r.estimate, r.std))
        .collect();
    let last = &o.rows[n - 1];
    if v.last().map(|x| x.0) != Some(last.t) {
        v.push((last.t, last.estimate, last.std));
    }
    v
}

/// Runs `flexid estimate`.
pub fn estimate(m: &Model, a: &EstimateArgs) -> Result<(), String> {
    let method = parse_method(a.estimator.as_deref())?;
    if !(a.period_tolerance.is_finite() && a.period_tolerance >= 0.0) {
        return Err(format!(
            "--period-tolerance must be a non-negative number, got {}",
            a.period_tolerance
        ));
    }
    if let Some(p) = a.reference_payload
        && !(p.is_finite() && p > 0.0)
    {
        return Err(format!(
            "--reference-payload must be a positive number (kg), got {p}"
        ));
    }
    let trace = read_trace_with(&a.trace, &a.format)?;
    let label = a.trace.display().to_string();
    let period =
        check_period(&trace, m.period, a.period_tolerance).map_err(|e| format!("{label}: {e}"))?;
    let d = estimator_codegen::discretize_default(m).map_err(|e| e.to_string())?;
    crate::engine::check_method(&d, method)?;
    let o = if a.f32 {
        run_trace::<f32>(&d, &trace, method)
    } else {
        run_trace::<f64>(&d, &trace, method)
    };
    let method_name = match method {
        None => d.model.estimator.method.as_str(),
        Some(runtime::Method::Ratio) => "ratio",
        Some(runtime::Method::Lsq) => "lsq",
        Some(runtime::Method::Iv) => "iv",
        Some(runtime::Method::Oe) => "oe",
    };
    if let Some(p) = &a.csv {
        write_estimate_csv(p, &trace, &o)?;
    }
    if let Some(p) = &a.plot {
        render(&figure(m, &label, &o, a.reference_payload), p)?;
    }
    let error_pct = a.reference_payload.map(|p| 100.0 * (o.estimate_kg - p) / p);
    // oe's own standard deviation at the stopping sample, from the data
    // alone (√(σ̂²/Σŝ²), `scenario::oe_std_kg`).
    let own_std = match (o.sample, method_name) {
        (Some(k), "oe") => o
            .rows
            .get(k)
            .and_then(|r| crate::scenario::oe_std_kg(r.n, r.d, k, m.estimator.bank_forgetting)),
        _ => None,
    };
    // ζ identified with the payload (`damping = "estimate"`) and its own std.
    let at = o.sample.or(o.rows.len().checked_sub(1));
    let damping = at
        .and_then(|k| o.rows.get(k))
        .map(|r| r.damping)
        .filter(|z| z.is_finite());
    let damping_std = match (o.sample, damping) {
        (Some(k), Some(_)) => o.rows.get(k).and_then(|r| {
            crate::scenario::oe_std_kg(r.n, r.damping_information, k, m.estimator.bank_forgetting)
        }),
        _ => None,
    };
    if a.json {
        let v = json!({
            "model": m.name,
            "trace": label,
            "samples": trace.len(),
            "estimate_kg": o.estimate_kg,
            "converged": o.converged,
            "time_s": o.time_s,
            "sample": o.sample,
            "engine": o.engine,
            "float": if a.f32 { "f32" } else { "f64" },
            "method": method_name,
            "discretization": d.method.as_str(),
            "form": d.form.as_str(),
            "period": period_json(&period, m.period),
            "final_window_std_kg": o.rows.last().map(|r| r.std),
            "reference_payload_kg": a.reference_payload,
            "error_pct": error_pct,
            "estimated_std_kg": own_std,
            "damping": damping,
            "damping_std": damping_std,
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?
        );
    } else {
        print!("{}", text_report(m, &label, &trace, &period, &o, error_pct));
        if let Some(sd) = own_std {
            println!(
                "  the estimator's own standard deviation at that time (residual and sensitivities of its model): {sd:.3e} kg ({:.3} %)",
                100.0 * sd / o.estimate_kg
            );
        }
    }
    Ok(())
}

fn period_json(p: &PeriodCheck, model: f64) -> serde_json::Value {
    json!({
        "model_s": model,
        "mean_s": p.mean,
        "mismatch_pct": 100.0 * (p.mean - model) / model,
        "max_jitter_s": p.max_jitter,
        "jitter_std_s": p.std,
    })
}

fn text_report(
    m: &Model,
    label: &str,
    trace: &Trace,
    p: &PeriodCheck,
    o: &TraceOutcome,
    error_pct: Option<f64>,
) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{label}: {} samples, t = {} … {} s; mean period {:.9} s (model {} s, {:+.4} %), jitter max {:.3e} s, std {:.3e} s",
        trace.len(),
        trace.t[0],
        trace.t[trace.len() - 1],
        p.mean,
        m.period,
        100.0 * (p.mean - m.period) / m.period,
        p.max_jitter,
        p.std
    );
    let _ = writeln!(s, "window std over time ({} engine):", o.engine);
    let _ = writeln!(
        s,
        "  {:>10}  {:>14}  {:>12}",
        "t (s)", "estimate (kg)", "std (kg)"
    );
    for (t, e, sd) in std_over_time(o, 20) {
        let _ = writeln!(s, "  {t:>10.4}  {e:>14.6}  {sd:>12.3e}");
    }
    let err = error_pct.map_or(String::new(), |e| {
        format!(" ({e:+.4} % from the reference)")
    });
    match (o.converged, o.time_s) {
        (true, Some(t)) => {
            let _ = writeln!(
                s,
                "{}: estimate {:.6} kg{err}, converged at t = {t:.4} s (sample {})",
                m.name,
                o.estimate_kg,
                o.sample.unwrap_or(0)
            );
        }
        _ => {
            let _ = writeln!(
                s,
                "{}: did not converge; last running estimate {:.6} kg{err} (not a result: the stopping rule never fired)",
                m.name, o.estimate_kg
            );
        }
    }
    s
}

const HEADER: [&str; 7] = [
    "t",
    "theta_m",
    "gamma_c",
    "n_tilde",
    "d_tilde",
    "estimate",
    "window_std",
];

fn write_estimate_csv(path: &Path, trace: &Trace, o: &TraceOutcome) -> Result<(), String> {
    crate::csvout::write_csv(
        path,
        &HEADER,
        o.rows
            .iter()
            .zip(trace.theta_m.iter().zip(&trace.gamma_c))
            .map(|(r, (&th, &g))| vec![r.t, th, g, r.n, r.d, r.estimate, r.std]),
    )
}

fn figure(m: &Model, label: &str, o: &TraceOutcome, reference: Option<f64>) -> Figure {
    let mut hlines = vec![];
    if let Some(p) = reference {
        hlines.push(("reference payload".to_string(), p));
    }
    if o.converged {
        hlines.push(("converged estimate".to_string(), o.estimate_kg));
    }
    Figure {
        title: format!("{} — {}", m.name, label),
        panels: crate::commands::estimate_std_panels(
            o.rows.iter().map(|r| (r.t, r.estimate, r.std)),
            "mass estimate".into(),
            "estimate",
            hlines,
        ),
        columns: 1,
    }
}
