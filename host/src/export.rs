//! `flexid export-c`: a model's estimator and controller as a C99 library
//! ([`estimator_codegen::export_c`]), written atomically into a directory.

use estimator_codegen::export_c::{CFloat, export_c};
use model_derive::model::Model;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// What `flexid export-c --json` prints. The field names are a contract.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// The model's name (the C prefix is `flexid_<model>_`).
    pub model: String,
    /// The directory written.
    pub dir: String,
    /// `f32` or `f64`.
    pub float: &'static str,
    /// The files written, relative to `dir`.
    pub files: Vec<String>,
    /// The file's method (the default of `flexid_<model>_init`).
    pub method: &'static str,
    /// Methods in the export.
    pub methods: Vec<&'static str>,
    /// Whether the adaptive controller is in the export.
    pub controller: bool,
    /// Whether the CMSIS-DSP layout was written.
    pub cmsis: bool,
    /// `sizeof(flexid_<model>_estimator)`, bytes (1-byte bool, natural alignment).
    pub estimator_bytes: usize,
    /// `sizeof(flexid_<model>_controller)`, bytes (0: no controller).
    pub controller_bytes: usize,
    /// Why the file's `[controller]` was left out: it cannot be met (the
    /// estimator is exported all the same). Absent when it was exported or
    /// the file has none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub controller_warning: Option<String>,
}

/// The first line of an export's README: how an export directory is told
/// from any other (only an empty directory or an earlier export is replaced).
const MARK: &str = "# flexid export of model";

fn is_replaceable(dir: &Path) -> Result<bool, String> {
    let mut entries = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: cannot read the directory: {e}", dir.display()))?;
    if entries.next().is_none() {
        return Ok(true);
    }
    Ok(std::fs::read_to_string(dir.join("README.md")).is_ok_and(|s| s.starts_with(MARK)))
}

/// Exports `m` into `out`. The directory is written whole or not at all:
/// the files go to a temporary sibling that is renamed into place; an
/// existing `out` is replaced only if it is empty or an earlier export.
pub fn run(m: &Model, out: &Path, float: CFloat, cmsis: bool) -> Result<Report, String> {
    let d = estimator_codegen::discretize_default(m).map_err(|e| e.to_string())?;
    crate::engine::check_method(&d, None)?;
    let x = export_c(&d, float, cmsis).map_err(|e| e.to_string())?;
    if out.exists() {
        if !out.is_dir() {
            return Err(format!("{}: exists and is not a directory", out.display()));
        }
        if !is_replaceable(out)? {
            return Err(format!(
                "{}: exists and is not an earlier flexid export (no README.md starting `{MARK}`); choose an empty or new directory",
                out.display()
            ));
        }
    }
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent)
        .map_err(|e| format!("{}: cannot create: {e}", parent.display()))?;
    let base = out
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "export".into());
    let tmp = parent.join(format!(".{base}.flexid-tmp-{}", std::process::id()));
    let old = parent.join(format!(".{base}.flexid-old-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let write_all = || -> Result<(), String> {
        for f in &x.files {
            let p = tmp.join(&f.path);
            if let Some(dir) = p.parent() {
                std::fs::create_dir_all(dir)
                    .map_err(|e| format!("{}: cannot create: {e}", dir.display()))?;
            }
            std::fs::write(&p, &f.contents)
                .map_err(|e| format!("{}: cannot write: {e}", p.display()))?;
        }
        Ok(())
    };
    if let Err(e) = write_all() {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    if out.exists() {
        std::fs::rename(out, &old).map_err(|e| {
            let _ = std::fs::remove_dir_all(&tmp);
            format!("{}: cannot replace: {e}", out.display())
        })?;
    }
    if let Err(e) = std::fs::rename(&tmp, out) {
        if old.exists() {
            let _ = std::fs::rename(&old, out);
        }
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(format!("{}: cannot write: {e}", out.display()));
    }
    let _ = std::fs::remove_dir_all(&old);
    let mut methods = vec!["ratio", "lsq", "iv"];
    if x.has_bank {
        methods.push("oe");
    }
    Ok(Report {
        model: x.name,
        dir: out.display().to_string(),
        float: float.as_str(),
        files: x.files.iter().map(|f| f.path.clone()).collect(),
        method: m.estimator.method.as_str(),
        methods,
        controller: x.has_controller,
        cmsis,
        estimator_bytes: x.sizes.estimator,
        controller_bytes: x.sizes.controller,
        controller_warning: x.controller_warning,
    })
}
