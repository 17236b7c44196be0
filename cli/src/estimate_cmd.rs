//! `flexid estimate MODEL.toml --trace FILE.csv`: the model's estimator —
//! exactly the runtime's, generated code where the model is built in — run
//! over a recorded experiment (the paper's §5).
//!
//! The trace format and its checks are in [`flexid::trace`]; this module
//! turns the outcome into the report (text, JSON, CSV, plot).

use flexid::estimate::Request;
use flexid::plot::{Figure, render};
use flexid::trace::{PeriodCheck, Trace, TraceOutcome, read_trace_with};
use model_derive::model::Model;
use std::path::{Path, PathBuf};

/// `flexid estimate` arguments.
#[derive(Clone, Debug)]
pub struct EstimateArgs {
    /// The recorded CSV.
    pub trace: PathBuf,
    /// Its layout and units.
    pub format: flexid::trace::TraceFormat,
    /// The estimator and its checks.
    pub request: Request,
    /// CSV, plot, JSON.
    pub outputs: crate::Outputs,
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

/// Runs `flexid estimate`: reads the trace, [`flexid::estimate::run`],
/// then the CSV, the plot and the report.
pub fn estimate(m: &Model, a: &EstimateArgs) -> Result<(), String> {
    let trace = read_trace_with(&a.trace, &a.format)?;
    let label = a.trace.display().to_string();
    let (rep, o, period) = flexid::estimate::run(m, &trace, &label, &a.request)?;
    if let Some(p) = &a.outputs.csv {
        write_estimate_csv(p, &trace, &o, rep.method == "oe")?;
    }
    if let Some(p) = &a.outputs.plot {
        render(&figure(m, &label, &o, a.request.reference_payload), p)?;
    }
    if a.outputs.json {
        crate::commands::print_json(&rep)?;
    } else {
        print!(
            "{}",
            text_report(m, &label, &trace, &period, &o, rep.error_pct)
        );
        if let Some(sd) = rep.estimated_std_kg {
            println!(
                "  the estimator's own standard deviation at that time (residual and sensitivities of its model): {sd:.3e} kg ({:.3} %)",
                100.0 * sd / o.estimate_kg
            );
        }
        if let Some(b) = rep.gauge_offset_n_m {
            println!(
                "  the gauges' offset identified with it (`[sensors] gauge_offset = \"estimate\"`): {b:.4e} N m"
            );
        }
    }
    Ok(())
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

/// The columns of `estimate --csv`: Ñ and D̃ (Eqs. 36–37) for ratio, lsq
/// and iv; for oe the two slots hold the bank's cost J and its information
/// Σŝ², and are named so.
fn header(oe: bool) -> [&'static str; 7] {
    let (n, d) = if oe {
        ("cost", "information")
    } else {
        ("n_tilde", "d_tilde")
    };
    ["t", "theta_m", "gamma_c", n, d, "estimate", "window_std"]
}

fn write_estimate_csv(
    path: &Path,
    trace: &Trace,
    o: &TraceOutcome,
    oe: bool,
) -> Result<(), String> {
    flexid::csvout::write_csv(
        path,
        &header(oe),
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
