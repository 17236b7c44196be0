//! The error type of the crate.

use core::fmt;

use crate::config::PlantKind;

/// Why a plant, a simulation or a sensor could not be built.
///
/// Every constructor of this crate validates its input and returns one of
/// these instead of panicking (the only panicking constructor is
/// [`Sensor::new`](crate::Sensor::new), which has a non-panicking twin,
/// [`Sensor::try_new`](crate::Sensor::try_new)).
#[derive(Clone, Debug, PartialEq)]
pub enum SimError {
    /// A physical parameter is NaN, infinite or outside its admissible range.
    InvalidParameter {
        /// Name of the offending field (e.g. `"beam.length"`).
        name: &'static str,
        /// The value that was passed.
        value: f64,
        /// What the value must satisfy (e.g. `"finite and > 0"`).
        requirement: &'static str,
    },
    /// The model order of [`PlantKind::Lumped`] or [`PlantKind::Distributed`]
    /// is 0 or larger than [`MAX_ORDER`](crate::MAX_ORDER).
    InvalidOrder {
        /// The rejected kind.
        kind: PlantKind,
        /// Largest accepted order.
        max: usize,
    },
    /// A numerical step failed (root bracketing of the characteristic
    /// equation, a non-SPD flexibility matrix, a non-finite matrix
    /// exponential). Not expected for valid inputs; reported rather than
    /// panicking.
    Numerical(&'static str),
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::InvalidParameter {
                name,
                value,
                requirement,
            } => write!(
                f,
                "invalid parameter {name} = {value}: must be {requirement}"
            ),
            SimError::InvalidOrder { kind, max } => {
                write!(f, "invalid model order in {kind:?}: must be in 1..={max}")
            }
            SimError::Numerical(what) => write!(f, "numerical failure: {what}"),
        }
    }
}

impl std::error::Error for SimError {}

/// `value` must be finite and strictly positive.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, SimError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(SimError::InvalidParameter {
            name,
            value,
            requirement: "finite and > 0",
        })
    }
}

/// `value` must be finite and non-negative.
pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<f64, SimError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(SimError::InvalidParameter {
            name,
            value,
            requirement: "finite and >= 0",
        })
    }
}
