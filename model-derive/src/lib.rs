//! # model-derive
//!
//! Beam model files in, the exact derivation of the paper's G(s) and of the
//! payload estimator m = N(s)/D(s) out (Eqs. 5–35 of
//! *New online payload identification for flexible robots*).
//!
//! - [`model`]: the TOML model file format and its validation;
//! - [`exact`]: rational polynomials and matrices;
//! - [`lumped`]: A_n, A_{n−1}, P_{n−1}, Λ and G(σ) as an exact state-space system;
//! - [`roots`]: poles and zeros from eigenproblems (never from expanded polynomials);
//! - [`estimator`]: the four filtered estimator paths Ñ = n_θ·θm + n_Γ·Γc,
//!   D̃ = d_θ·θm + d_Γ·Γc in the stable or the paper's form;
//! - [`report`]: the `flexid derive` summary (text and JSON).

pub mod error;
pub mod estimator;
pub mod exact;
pub mod gains;
pub mod lumped;
pub mod model;
pub mod output_error;
pub mod report;
pub mod roots;

pub use error::{DeriveError, ModelError};
pub use estimator::{Derivation, Path, derive};

pub use model::{BeamModel, Damping, Discretization, Form, Method, Model, Structure};
