//! Second-order sections interpreted at run time.
//!
//! The generated filters are specialised difference equations with literal
//! coefficients. This module runs the *same* equations from coefficient
//! arrays: for model files that were not compiled into the runtime (the CLI
//! on a user's file), as the reference the generated code is tested against
//! (bit-identical on finite inputs: same Direct Form II transposed, same
//! operation order), and as the "generic interpreter" baseline of the
//! benchmarks.
//!
//! Direct Form II transposed was chosen over Direct Form I for its two states
//! per section and its good behaviour in floating point (CMSIS-DSP's
//! `arm_biquad_cascade_df2T_f32` makes the same choice).

use crate::filters::EstimatorFilters;
use crate::real::Real;

/// One section's coefficients `[b0, b1, b2, a1, a2]` (a0 = 1).
pub type Coefficients<T> = [T; 5];

/// One step of a Direct Form II transposed section:
/// y = b0·x + s0; s0 ← b1·x − a1·y + s1; s1 ← b2·x − a2·y.
#[inline(always)]
pub fn df2t<T: Real>(c: &Coefficients<T>, s: &mut [T; 2], x: T) -> T {
    let y = c[0] * x + s[0];
    s[0] = c[1] * x - c[3] * y + s[1];
    s[1] = c[2] * x - c[4] * y;
    y
}

/// A cascade of sections over borrowed coefficients and state.
#[derive(Debug)]
pub struct Cascade<'a, T> {
    coefficients: &'a [Coefficients<T>],
    state: &'a mut [[T; 2]],
}

impl<'a, T: Real> Cascade<'a, T> {
    /// Pairs coefficients with state storage; `None` if the lengths differ.
    pub fn new(coefficients: &'a [Coefficients<T>], state: &'a mut [[T; 2]]) -> Option<Self> {
        if coefficients.len() != state.len() {
            return None;
        }
        Some(Self {
            coefficients,
            state,
        })
    }
    /// One sample through every section; an empty cascade is identically zero.
    #[inline]
    pub fn update(&mut self, x: T) -> T {
        if self.coefficients.is_empty() {
            return T::ZERO;
        }
        let mut y = x;
        for (c, s) in self.coefficients.iter().zip(self.state.iter_mut()) {
            y = df2t(c, s, y);
        }
        y
    }
    /// States to zero.
    pub fn reset(&mut self) {
        for s in self.state.iter_mut() {
            *s = [T::ZERO; 2];
        }
    }
    /// All states finite.
    pub fn is_finite(&self) -> bool {
        self.state
            .iter()
            .all(|s| s[0].is_finite() && s[1].is_finite())
    }
}

/// The four estimator paths, interpreted.
#[derive(Debug)]
pub struct InterpretedFilters<'a, T> {
    paths: [Cascade<'a, T>; 4],
}

impl<'a, T: Real> InterpretedFilters<'a, T> {
    /// From the four cascades n_θ, n_Γ, d_θ, d_Γ.
    pub fn new(paths: [Cascade<'a, T>; 4]) -> Self {
        Self { paths }
    }
}

impl<T: Real> EstimatorFilters<T> for InterpretedFilters<'_, T> {
    #[inline]
    fn update(&mut self, theta_m: T, gamma_c: T) -> (T, T) {
        let [a, b, c, d] = &mut self.paths;
        let n_theta = a.update(theta_m);
        let n_gamma = b.update(gamma_c);
        let d_theta = c.update(theta_m);
        let d_gamma = d.update(gamma_c);
        (n_theta + n_gamma, d_theta + d_gamma)
    }
    fn update_paths(&mut self, theta_m: T, gamma_c: T) -> [T; 4] {
        let [a, b, c, d] = &mut self.paths;
        [
            a.update(theta_m),
            b.update(gamma_c),
            c.update(theta_m),
            d.update(gamma_c),
        ]
    }
    fn reset(&mut self) {
        for p in self.paths.iter_mut() {
            p.reset();
        }
    }
    fn is_finite(&self) -> bool {
        self.paths.iter().all(|p| p.is_finite())
    }
}
