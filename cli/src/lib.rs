//! # flexid (host library and CLI)
//!
//! The std side of flexid: model files in, derivation reports, simulations
//! with the runtime's estimator in the loop, and the reproduction of the
//! paper's tables.

pub mod calibrate;
pub mod commands;
pub mod control_cmd;
pub mod csvout;
pub mod derive_cmd;
pub mod engine;
pub mod estimate_cmd;
pub mod load;
pub mod plot;
pub mod reproduce;
pub mod scenario;
pub mod table8d;
pub mod table8plus;
pub mod table9r;
pub mod trace;
