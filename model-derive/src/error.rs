//! Errors that name the file, the key and what is wrong.
//!
//! Every way a model file can be wrong ends here, as one message of the form
//! `models/arm.toml:7:12: key `beam.radius`: must be positive, got -1`. The
//! build script, the CLI and the library all report through this type; none
//! of them panics on bad input.

use std::fmt;

/// Where in a model file an error was found.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
}

/// A model file that cannot be used, with the reason.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelError {
    /// The file, as given by the caller (path or a label such as `<memory>`).
    pub file: String,
    /// The dotted key, e.g. `beam.radius`, when the error belongs to one.
    pub key: Option<String>,
    /// Line and column, where known.
    pub location: Option<Location>,
    /// What is wrong, in a sentence.
    pub reason: String,
    /// The offending line of the file, shown under the message with a caret
    /// at the column (TOML syntax errors), as rustc shows source.
    pub source_line: Option<String>,
}

impl ModelError {
    /// An error for `key` with no known location.
    pub fn new(file: &str, key: Option<&str>, reason: impl Into<String>) -> Self {
        Self {
            file: file.to_string(),
            key: key.map(str::to_string),
            location: None,
            reason: reason.into(),
            source_line: None,
        }
    }
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(loc) = &self.location {
            write!(f, ":{}:{}", loc.line, loc.column)?;
        }
        write!(f, ": ")?;
        if let Some(key) = &self.key {
            write!(f, "key `{key}`: ")?;
        }
        write!(f, "{}", self.reason)?;
        if let (Some(src), Some(loc)) = (&self.source_line, &self.location) {
            let num = loc.line.to_string();
            let pad = " ".repeat(num.len());
            // The caret under the column (in characters; tabs kept as tabs
            // so the caret lines up in a terminal).
            let lead: String = src
                .chars()
                .take(loc.column.saturating_sub(1))
                .map(|c| if c == '\t' { '\t' } else { ' ' })
                .collect();
            write!(f, "\n{pad} |\n{num} | {src}\n{pad} | {lead}^")?;
        }
        Ok(())
    }
}

impl std::error::Error for ModelError {}

/// An error of the derivation itself (not of the file): a model that is valid
/// but numerically out of reach, or an internal consistency check that failed.
#[derive(Clone, Debug, PartialEq)]
pub struct DeriveError {
    /// The model's name.
    pub model: String,
    /// What went wrong.
    pub reason: String,
}

impl fmt::Display for DeriveError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "model `{}`: {}", self.model, self.reason)
    }
}

impl std::error::Error for DeriveError {}
