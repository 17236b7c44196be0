//! Reference trajectories for the motor loop.

/// A motor-angle reference θm_ref(t) (the §4.1 manoeuvre is a 1 rad/s ramp).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reference {
    /// θref = rate·t for t ≥ 0, 0 before \[rad/s\].
    Ramp {
        /// Slope \[rad/s\].
        rate: f64,
    },
    /// θref = angle for t ≥ 0, 0 before \[rad\].
    Step {
        /// Height \[rad\].
        angle: f64,
    },
}

impl Reference {
    /// θref(t) \[rad\].
    pub fn at(&self, t: f64) -> f64 {
        if t < 0.0 {
            return 0.0;
        }
        match *self {
            Reference::Ramp { rate } => rate * t,
            Reference::Step { angle } => angle,
        }
    }
}
