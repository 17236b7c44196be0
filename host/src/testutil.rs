//! Helpers of the unit tests.

use std::path::PathBuf;

/// A fresh, not yet existing scratch directory `flexid-<prefix>-<pid>-<ns>-<name>`
/// under the system's temp dir.
pub(crate) fn temp_dir(prefix: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "flexid-{prefix}-{}-{}-{name}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0)
    ));
    let _ = std::fs::remove_dir_all(&d);
    d
}
