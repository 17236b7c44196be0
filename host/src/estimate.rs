//! The payload identified from a recorded experiment (the paper's §5): the
//! library side of `flexid estimate`. The model's estimator, exactly the
//! runtime's (generated code where the model is built in), runs over a
//! [`Trace`]; [`run`] returns the typed [`Report`] (what `--json` prints)
//! and the per-sample [`TraceOutcome`].

use crate::trace::{PeriodCheck, Trace, TraceOutcome, check_period, run_trace};
use model_derive::model::Model;
use runtime::Method;
use serde::Serialize;

/// How to run the estimator over a trace (`flexid estimate`'s options).
#[derive(Clone, Copy, Debug)]
pub struct Request {
    /// The estimator; `None`: the model file's.
    pub method: Option<Method>,
    /// Run in f32 (the firmware's precision) instead of f64.
    pub f32: bool,
    /// Relative tolerance on the trace's mean sampling period against the
    /// model's T.
    pub period_tolerance: f64,
    /// The weighed payload, kg, if known: the report adds the error.
    pub reference_payload: Option<f64>,
}

/// The trace's sampling against the model's period.
#[derive(Clone, Debug, Serialize)]
pub struct PeriodReport {
    /// The model's T, s.
    pub model_s: f64,
    /// The trace's mean period, s.
    pub mean_s: f64,
    /// 100 (mean − T)/T.
    pub mismatch_pct: f64,
    /// The largest |Δt − mean|, s.
    pub max_jitter_s: f64,
    /// The standard deviation of Δt, s.
    pub jitter_std_s: f64,
}

/// `flexid estimate --json`. The field names are a contract.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// The model's name.
    pub model: String,
    /// The trace's label (its path).
    pub trace: String,
    /// Samples in the trace.
    pub samples: usize,
    /// The converged estimate, or the last running estimate, kg.
    pub estimate_kg: f64,
    /// Whether the stopping rule fired.
    pub converged: bool,
    /// When, s (trace time).
    pub time_s: Option<f64>,
    /// At which 0-based sample.
    pub sample: Option<usize>,
    /// "generated" or "interpreted".
    pub engine: &'static str,
    /// "f32" or "f64".
    pub float: &'static str,
    /// ratio | lsq | iv | oe.
    pub method: &'static str,
    /// The discretization of the estimator's paths.
    pub discretization: &'static str,
    /// The form of the estimator's paths.
    pub form: &'static str,
    /// The trace's sampling.
    pub period: PeriodReport,
    /// The window std after the last sample, kg.
    pub final_window_std_kg: Option<f64>,
    /// The weighed payload, kg.
    pub reference_payload_kg: Option<f64>,
    /// The estimate's error against it, %.
    pub error_pct: Option<f64>,
    /// oe: its own standard deviation at the stopping sample, from the data
    /// alone (√(σ̂²/Σŝ²)), kg.
    pub estimated_std_kg: Option<f64>,
    /// ζ identified with the payload (`damping = "estimate"`).
    pub damping: Option<f64>,
    /// Its standard deviation.
    pub damping_std: Option<f64>,
    /// The gauges' offset identified with the payload, N m (`[sensors]
    /// gauge_offset = "estimate"`), at the stopping sample or the last.
    pub gauge_offset_n_m: Option<f64>,
}

/// The name of the estimator that runs.
pub fn method_name(m: &Model, method: Option<Method>) -> &'static str {
    match method {
        None => m.estimator.method.as_str(),
        Some(Method::Ratio) => "ratio",
        Some(Method::Lsq) => "lsq",
        Some(Method::Iv) => "iv",
        Some(Method::Oe) => "oe",
    }
}

/// Runs `m`'s estimator over `trace` (labelled `label` in messages): the
/// report, the per-sample outcome and the period check.
pub fn run(
    m: &Model,
    trace: &Trace,
    label: &str,
    r: &Request,
) -> Result<(Report, TraceOutcome, PeriodCheck), String> {
    if !(r.period_tolerance.is_finite() && r.period_tolerance >= 0.0) {
        return Err(format!(
            "--period-tolerance must be a non-negative number, got {}",
            r.period_tolerance
        ));
    }
    if let Some(p) = r.reference_payload
        && !(p.is_finite() && p > 0.0)
    {
        return Err(format!(
            "--reference-payload must be a positive number (kg), got {p}"
        ));
    }
    let period =
        check_period(trace, m.period, r.period_tolerance).map_err(|e| format!("{label}: {e}"))?;
    let d = estimator_codegen::discretize_default(m).map_err(|e| e.to_string())?;
    crate::engine::check_method(&d, r.method)?;
    let o = if r.f32 {
        run_trace::<f32>(&d, trace, r.method)
    } else {
        run_trace::<f64>(&d, trace, r.method)
    };
    let method = method_name(m, r.method);
    let forgetting = m.estimator.bank_forgetting;
    // oe's own standard deviation at the stopping sample (the row's N and D
    // slots hold the cost and the information there).
    let own_std = match (o.sample, method) {
        (Some(k), "oe") => o
            .rows
            .get(k)
            .and_then(|row| crate::scenario::oe_std_kg(row.n, row.d, k, forgetting)),
        _ => None,
    };
    // ζ identified with the payload (`damping = "estimate"`) and its own std.
    let at = o.sample.or(o.rows.len().checked_sub(1));
    let damping = at
        .and_then(|k| o.rows.get(k))
        .map(|row| row.damping)
        .filter(|z| z.is_finite());
    let gauge_offset_n_m = at
        .and_then(|k| o.rows.get(k))
        .map(|row| row.gauge_offset)
        .filter(|b| b.is_finite());
    let damping_std = match (o.sample, damping) {
        (Some(k), Some(_)) => o.rows.get(k).and_then(|row| {
            crate::scenario::oe_std_kg(row.n, row.damping_information, k, forgetting)
        }),
        _ => None,
    };
    let report = Report {
        model: m.name.clone(),
        trace: label.to_string(),
        samples: trace.len(),
        estimate_kg: o.estimate_kg,
        converged: o.converged,
        time_s: o.time_s,
        sample: o.sample,
        engine: o.engine,
        float: if r.f32 { "f32" } else { "f64" },
        method,
        discretization: d.method.as_str(),
        form: d.form.as_str(),
        period: PeriodReport {
            model_s: m.period,
            mean_s: period.mean,
            mismatch_pct: 100.0 * (period.mean - m.period) / m.period,
            max_jitter_s: period.max_jitter,
            jitter_std_s: period.std,
        },
        final_window_std_kg: o.rows.last().map(|row| row.std),
        reference_payload_kg: r.reference_payload,
        error_pct: r.reference_payload.map(|p| 100.0 * (o.estimate_kg - p) / p),
        estimated_std_kg: own_std,
        damping,
        damping_std,
        gauge_offset_n_m,
    };
    Ok((report, o, period))
}
