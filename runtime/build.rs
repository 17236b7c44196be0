//! Thin caller of `estimator-codegen`: every `models/*.toml` becomes a module
//! of `runtime::models` (the prost-build pattern). `FLEXID_MODELS_DIR` points
//! the build at another models folder (used by the add-a-model test).

use std::path::{Path, PathBuf};

fn main() {
    let manifest =
        PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    println!("cargo:rerun-if-env-changed=FLEXID_MODELS_DIR");
    let dir = match std::env::var_os("FLEXID_MODELS_DIR") {
        Some(d) => PathBuf::from(d),
        None => manifest.join("..").join("models"),
    };
    println!("cargo:rerun-if-changed={}", dir.display());
    let label = |p: &Path| -> String {
        match p.file_name() {
            Some(f) => format!("models/{}", f.to_string_lossy()),
            None => p.display().to_string(),
        }
    };
    let result = estimator_codegen::model_files(&dir).and_then(|files| {
        for f in &files {
            println!("cargo:rerun-if-changed={}", f.display());
        }
        let ds = estimator_codegen::discretize_files(&files, label)?;
        let source = estimator_codegen::generate(&ds)?;
        Ok((ds, source))
    });
    let (ds, source) = match result {
        Ok(x) => x,
        Err(e) => {
            eprintln!("error: {e}");
            println!("cargo:warning=flexid model error: {e}");
            std::process::exit(1);
        }
    };
    // A `[controller]` that cannot be met costs that model its controller
    // only (its module says why in `CONTROLLER_ERROR`); every estimator and
    // every other model's controller is built.
    for d in &ds {
        if let Err(e) = d.controller() {
            println!(
                "cargo:warning=flexid: {}: no controller built: {e}",
                d.model.name
            );
        }
    }
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    if let Err(e) = estimator_codegen::write_if_changed(&out.join("models.rs"), &source) {
        eprintln!("error: cannot write the generated models: {e}");
        std::process::exit(1);
    }
    for d in &ds {
        let review = estimator_codegen::review::review(d);
        let _ = estimator_codegen::write_if_changed(
            &out.join("review").join(format!("{}.txt", d.model.name)),
            &review,
        );
    }
}
