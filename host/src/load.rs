//! Loading a model file with command-line overrides.

use model_derive::model::{Discretization, Form, Model};
use std::path::Path;

/// Overrides common to every command.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    /// `--form`.
    pub form: Option<Form>,
    /// `--discretization`.
    pub discretization: Option<Discretization>,
    /// `--change-detection`: `[estimator] change_detection = true`.
    pub change_detection: bool,
}

/// Reads, validates and applies the overrides (the order is re-checked for
/// the form). A `path` that is no file but the bare name of a shipped model
/// (`lab_arm`) loads the embedded copy ([`crate::models`]), so an installed
/// binary can run the shipped arms from any directory.
pub fn load(path: &Path, o: &Overrides) -> Result<Model, String> {
    let name = path.to_str().filter(|s| !s.contains(['/', '\\', '.']));
    let mut m = match name.and_then(crate::models::shipped) {
        Some(s) if !path.exists() => crate::models::load(s.name)?,
        _ => Model::from_path(path).map_err(|e| e.to_string())?,
    };
    if let Some(f) = o.form {
        m.estimator.form = f;
    }
    if let Some(d) = o.discretization {
        m.filter.discretization = d;
    }
    if o.change_detection {
        m.estimator.change_detection = true;
    }
    m.check_order(m.estimator.form).map_err(|e| e.to_string())?;
    // `settling_time = "fastest"`: the design's fastest verified settling
    // time, so that every command sees the one the table is designed for.
    // Where none is verified the file keeps its request, and the controller
    // its error (the estimator is unaffected).
    if let Ok(Some(r)) = estimator_codegen::resolve_fastest(&m) {
        m = r;
    }
    Ok(m)
}
