//! What the CLI tests share: the binary, the repository root, the JSON of a
//! successful run.
#![allow(dead_code)] // each test binary uses its own subset

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `flexid` binary under test.
pub fn flexid() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flexid"))
}

/// The repository's root (its `models/` are the shipped files).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The JSON document a run printed; fails the test (with its stderr and
/// `context`) if the run failed.
pub fn json_labelled(out: &Output, context: &str) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{context}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// [`json_labelled`] without a label.
pub fn json_of(out: &Output) -> serde_json::Value {
    json_labelled(out, "flexid failed")
}
