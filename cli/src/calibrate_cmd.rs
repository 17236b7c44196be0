//! `flexid calibrate`: reads the trace, fits (`flexid::calibrate`), writes the
//! calibrated copy of the model file and prints the report.

use flexid::calibrate::{CalibrationReport, Param, calibrate, edited_model_text, write_atomically};
use model_derive::model::Model;
use std::path::PathBuf;

/// `flexid calibrate`'s inputs.
#[derive(Clone, Debug)]
pub struct CalibrateArgs {
    /// The model file's path (its text is edited for `--out`).
    pub model_path: PathBuf,
    /// The recorded maneuver.
    pub trace: PathBuf,
    /// Its layout and units.
    pub format: flexid::trace::TraceFormat,
    /// The payload during the maneuver, kg.
    pub payload: f64,
    /// What to fit.
    pub fit: Vec<Param>,
    /// Where to write the calibrated model file.
    pub out: Option<PathBuf>,
    /// JSON on stdout.
    pub json: bool,
    /// Relative tolerance on the trace's mean sampling period.
    pub period_tolerance: f64,
}

/// Runs `flexid calibrate`.
pub fn run(m: &Model, a: &CalibrateArgs) -> Result<(), String> {
    let label = a.trace.display().to_string();
    let trace = flexid::trace::read_trace_with(&a.trace, &a.format)?;
    flexid::trace::check_period(&trace, m.period, a.period_tolerance)
        .map_err(|e| format!("{label}: {e}"))?;
    let c = calibrate(m, &trace, a.payload, &a.fit).map_err(|e| format!("{label}: {e}"))?;
    if let Some(out) = &a.out {
        let text = std::fs::read_to_string(&a.model_path)
            .map_err(|e| format!("{}: cannot read the file: {e}", a.model_path.display()))?;
        let edited = edited_model_text(&text, &out.display().to_string(), &c)?;
        write_atomically(out, &edited)?;
    }
    if a.json {
        let v = CalibrationReport::new(m, &label, a.payload, &c, a.out.as_deref());
        crate::commands::print_json(&v)?;
    } else {
        println!(
            "{}: {} samples of {label}, payload {} kg",
            m.name, c.samples, a.payload
        );
        for f in &c.fit {
            println!(
                "  {:<10} {:<20} {:>14.6e} -> {:>14.6e} ± {:.3e}",
                f.parameter, f.key, f.initial, f.value, f.std
            );
        }
        println!(
            "  residual RMS {:.4e} N m (file's values: {:.4e}; Γc RMS {:.4e}), {} iterations",
            c.residual_rms, c.initial_residual_rms, c.gamma_c_rms, c.iterations
        );
        if let Some(out) = &a.out {
            println!("  wrote {}", out.display());
        }
    }
    Ok(())
}
