//! The model files shipped in `models/`, embedded at build time
//! (`host/build.rs`): the reproductions and `flexid models` need no source
//! tree, so an installed binary works from any directory.

use model_derive::model::Model;

/// One embedded model file.
#[derive(Clone, Copy, Debug)]
pub struct Shipped {
    /// The file stem (`lab_arm`), the name the tables and the CLI use.
    pub name: &'static str,
    /// The path in the source tree (`models/lab_arm.toml`); error messages
    /// name it.
    pub file: &'static str,
    /// The file's text as it was at build time.
    pub text: &'static str,
}

/// Every shipped model, sorted by name.
pub const SHIPPED: &[Shipped] = include!(concat!(env!("OUT_DIR"), "/shipped_models.rs"));

/// The shipped model called `name` (the file stem), if there is one.
pub fn shipped(name: &str) -> Option<&'static Shipped> {
    SHIPPED.iter().find(|s| s.name == name)
}

/// The names of the shipped models, for messages.
pub fn names() -> Vec<&'static str> {
    SHIPPED.iter().map(|s| s.name).collect()
}

/// Parses and validates the shipped model `name`.
pub fn load(name: &str) -> Result<Model, String> {
    let s = shipped(name).ok_or_else(|| {
        format!(
            "no shipped model `{name}` (shipped: {})",
            names().join(", ")
        )
    })?;
    Model::from_str_named(s.text, s.file, s.name).map_err(|e| e.to_string())
}

/// `text` (a model file) with the lines of `beam` added to `[beam]` and
/// those of `estimator` to `[estimator]`, each replacing the file's own line
/// of the same key (the shipped files write some defaults out).
pub fn with_lines(text: &str, beam: &str, estimator: &str) -> String {
    let key = |l: &str| l.split('=').next().map(|k| k.trim().to_string());
    let given: Vec<String> = beam
        .lines()
        .chain(estimator.lines())
        .filter(|l| l.contains('='))
        .filter_map(key)
        .collect();
    let kept: String = text
        .lines()
        .filter(|l| !(l.contains('=') && key(l).is_some_and(|k| given.contains(&k))))
        .map(|l| format!("{l}\n"))
        .collect();
    kept.replace("[sampling]", &format!("{beam}\n[sampling]"))
        .replace("[estimator]", &format!("[estimator]\n{estimator}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_model_loads() {
        assert!(SHIPPED.len() >= 4, "{:?}", names());
        for s in SHIPPED {
            load(s.name).unwrap_or_else(|e| panic!("{}: {e}", s.file));
        }
    }

    #[test]
    fn unknown_name_lists_the_shipped_ones() {
        let e = load("no_such_arm").unwrap_err();
        assert!(e.contains("no_such_arm") && e.contains("lab_arm"), "{e}");
    }
}
