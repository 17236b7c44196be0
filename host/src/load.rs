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
}

/// Reads, validates and applies the overrides (the order is re-checked for the form).
pub fn load(path: &Path, o: &Overrides) -> Result<Model, String> {
    let mut m = Model::from_path(path).map_err(|e| e.to_string())?;
    if let Some(f) = o.form {
        m.estimator.form = f;
    }
    if let Some(d) = o.discretization {
        m.filter.discretization = d;
    }
    m.check_order(m.estimator.form).map_err(|e| e.to_string())?;
    Ok(m)
}
