//! `flexid control`: the runtime's adaptive controller behind a line
//! protocol on stdin/stdout, for a rig's software or a co-simulation.
//!
//! Protocol (one sample per line, samples T apart):
//! - first the header `theta_m_ref,theta_t_hat,estimate_kg,status`, flushed;
//! - each input line `theta_t_ref,theta_m,gamma_c[,rearm]` (decimal
//!   numbers; the optional fourth field `1` rearms the controller at that
//!   sample, before its update: a grasp or a release, the payload is about
//!   to change; `0` or no field: nothing); blank
//!   lines and lines starting with `#` are skipped without output; every
//!   other line gives exactly one output line of the four fields, flushed
//!   before the next line is read;
//! - `status` is `identifying`, `converged` or `fault`; `estimate_kg` is the
//!   converged estimate once converged, else the running estimate or `nan`;
//! - a malformed line: an error on stderr naming the line and the field,
//!   exit code 1; end of input: exit 0 with a one-line summary on stderr.
//!
//! The controller is the runtime's `AdaptiveController` with the model's
//! verified table (`estimator_codegen::controller`) and the estimator the
//! engine picks (generated code when the model is built in).

use std::io::{BufRead, Write};

use estimator_codegen::Discretized;
use runtime::real::Real;
use runtime::{GainSource, Method, Status};

use crate::engine::{Sample, estimator_for};
use crate::scenario::host_loop;

/// What the command does at end of input.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// Samples processed.
    pub samples: u64,
    /// The sample at which the estimator converged.
    pub converged_at: Option<u32>,
    /// The converged estimate, kg.
    pub estimate_kg: Option<f64>,
    /// Samples processed in the fault state.
    pub fault_samples: u64,
    /// Rearms asked for by the input's fourth field.
    pub rearms: u64,
    /// The last converged estimate, kg (after the last rearm).
    pub last_estimate_kg: Option<f64>,
}

fn parse_line(line: &str, lineno: usize) -> Result<([f64; 3], bool), String> {
    const NAMES: [&str; 3] = ["theta_t_ref", "theta_m", "gamma_c"];
    let fields: Vec<&str> = line.split(',').map(str::trim).collect();
    if fields.len() != 3 && fields.len() != 4 {
        return Err(format!(
            "line {lineno}: expected 3 fields `theta_t_ref,theta_m,gamma_c` (and an optional fourth, `rearm`), got {}",
            fields.len()
        ));
    }
    let mut out = [0.0; 3];
    for (i, f) in fields.iter().take(3).enumerate() {
        out[i] = f
            .parse::<f64>()
            .map_err(|_| format!("line {lineno}: field `{}`: not a number: `{f}`", NAMES[i]))?;
    }
    let rearm = match fields.get(3) {
        None | Some(&"0") | Some(&"") => false,
        Some(&"1") => true,
        Some(f) => {
            return Err(format!(
                "line {lineno}: field `rearm`: expected 1 (rearm at this sample) or 0, got `{f}`"
            ));
        }
    };
    Ok((out, rearm))
}

/// Runs the protocol from `input` to `output`. `adapt = false` keeps the
/// nominal gains (`--gains nominal`).
pub fn run<T: Sample + Real, R: BufRead, W: Write>(
    d: &Discretized,
    method: Option<Method>,
    adapt: bool,
    input: R,
    mut output: W,
) -> Result<Summary, String> {
    crate::engine::check_method(d, method)?;
    let Some(cd) = d.controller().map_err(|e| e.to_string())? else {
        return Err(format!(
            "{}: `flexid control` needs the model's [controller] section",
            d.model.file
        ));
    };
    let (rows, nominal, cfg) = host_loop::<T>(d, cd);
    let mut ctl = crate::scenario::HostController::new(
        estimator_for::<T>(d, method),
        rows,
        &nominal,
        &cfg,
        adapt,
    );
    let io = |e: std::io::Error| format!("writing the output: {e}");
    writeln!(output, "theta_m_ref,theta_t_hat,estimate_kg,status").map_err(io)?;
    output.flush().map_err(io)?;
    let mut summary = Summary {
        samples: 0,
        converged_at: None,
        estimate_kg: None,
        fault_samples: 0,
        rearms: 0,
        last_estimate_kg: None,
    };
    for (i, line) in input.lines().enumerate() {
        let lineno = i + 1;
        let line = line.map_err(|e| format!("line {lineno}: cannot read: {e}"))?;
        let trimmed = line.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') {
            continue;
        }
        let ([r, th, gc], rearm) = parse_line(trimmed, lineno)?;
        if rearm {
            ctl.rearm();
            summary.rearms += 1;
        }
        let out = ctl.update(T::from_f64(r), T::from_f64(th), T::from_f64(gc));
        summary.samples += 1;
        let (status, est) = match (out.source, out.step.status) {
            (GainSource::Fault { .. }, _) => {
                summary.fault_samples += 1;
                ("fault", out.step.estimate.to_f64())
            }
            (_, Status::Converged { sample, estimate }) => {
                summary.converged_at.get_or_insert(sample);
                summary.estimate_kg.get_or_insert(estimate.to_f64());
                summary.last_estimate_kg = Some(estimate.to_f64());
                ("converged", estimate.to_f64())
            }
            _ => ("identifying", out.step.estimate.to_f64()),
        };
        writeln!(
            output,
            "{:e},{:e},{},{status}",
            out.theta_m_ref.to_f64(),
            out.theta_t_hat.to_f64(),
            if est.is_finite() {
                format!("{est:e}")
            } else {
                "nan".to_string()
            }
        )
        .map_err(io)?;
        output.flush().map_err(io)?;
    }
    Ok(summary)
}
