//! # flexid-host
//!
//! The std side of flexid as a library: model files in; simulated
//! experiments with the runtime's estimator and controller in the loop
//! ([`scenario`]); recorded traces through the same code ([`trace`]);
//! calibration from a recorded maneuver ([`calibrate`]); the controller
//! process's line protocol ([`control`]); and the paper's reproduced tables
//! ([`reproduce`], [`table8plus`], [`table8d`], [`table9r`]). Results are
//! typed `Serialize` structs; the `flexid` binary (package `flexid-cli`)
//! only parses arguments and prints them.
//!
//! Figures are built as data ([`figure`]); drawing them to SVG/PNG
//! ([`plot`]) is the cargo feature `plot` (default), so a library user needs
//! neither clap nor plotters.
//!
//! The shipped model files are embedded at build time ([`models`]), so an
//! installed binary reproduces the paper from any directory.

pub mod armident;
pub mod calibrate;
pub mod control;
pub mod csvout;
pub mod derive_report;
pub mod engine;
pub mod estimate;
pub mod export;
pub mod family;
pub mod figure;
pub mod load;
pub mod models;
pub mod pickplace;
#[cfg(feature = "plot")]
pub mod plot;
pub mod reproduce;
pub mod scenario;
pub mod simulate;
pub mod table8d;
pub mod table8plus;
pub mod table9r;
pub mod tablearms;
pub mod tablepp;
#[cfg(test)]
mod testutil;
pub mod trace;
