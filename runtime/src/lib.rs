//! # runtime
//!
//! The embeddable half of flexid: `#![no_std]`, no `alloc`, no panics on any
//! input. It holds
//! - [`models`]: one module per beam model file of `models/`, generated at
//!   build time by `estimator-codegen` (`const` coefficients and specialised
//!   difference equations, f32 and f64);
//! - [`estimator`]: the on-line estimate and the stopping rule of §4.1 around
//!   the generated filters;
//! - [`bank`]: the output-error bank's kernel; [`adaptive`] and [`gains`]:
//!   the outer loop and its table; [`change`]: payload change detection of
//!   the equation-error methods;
//! - [`sos`]: the same second-order sections interpreted from arrays (for
//!   model files not compiled in, and as the reference the generated code is
//!   tested against);
//! - [`real`]: f32/f64 behind one trait.
//!
//! ```
//! use flexid_runtime::models::lab_arm;
//! let mut est = lab_arm::f32::estimator();
//! let step = est.update(0.01, 0.002);
//! assert!(step.accepted);
//! ```
#![no_std]
// Unsafe code is denied everywhere but in one audited place: the
// Cortex-M4F's hardware square root (`real`, inline assembly).
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod adaptive;
pub mod bank;
pub mod change;
pub mod estimator;
pub mod filters;
pub mod gains;
pub mod real;
pub mod sos;

/// The generated model modules (`runtime::models::<name>`), one per file of
/// `models/*.toml`, plus the registry [`models::NAMES`].
#[allow(clippy::excessive_precision, clippy::unreadable_literal)]
pub mod models {
    include!(concat!(env!("OUT_DIR"), "/models.rs"));
}

pub use adaptive::{AdaptiveController, Control, GainSource, LoopConfig, Structure};
pub use estimator::{
    Config, Estimator, Identification, Method, Settings, Statistics, Status, Step,
};
pub use filters::EstimatorFilters;
pub use gains::{GainRow, Gains, OBSERVER_STATES, Observer};
