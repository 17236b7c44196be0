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

/// One path: a cascade of sections over any storage — borrowed slices
/// (`Cascade<&[Coefficients<T>], &mut [[T; 2]]>`), arrays, or `Vec`s on a
/// host. An empty cascade outputs zero (the path is absent).
#[derive(Clone, Debug)]
pub struct Cascade<C, S> {
    coefficients: C,
    state: S,
}

impl<C, S> Cascade<C, S> {
    /// `None` unless there is one state per section.
    pub fn new<T>(coefficients: C, state: S) -> Option<Self>
    where
        C: AsRef<[Coefficients<T>]>,
        S: AsRef<[[T; 2]]>,
    {
        if coefficients.as_ref().len() != state.as_ref().len() {
            return None;
        }
        Some(Self {
            coefficients,
            state,
        })
    }

    /// The coefficients.
    pub fn coefficients<T>(&self) -> &[Coefficients<T>]
    where
        C: AsRef<[Coefficients<T>]>,
    {
        self.coefficients.as_ref()
    }

    /// Whether the path has no sections (its output is zero and it is left
    /// out of the sum, as the generated code leaves it out).
    pub fn is_empty<T>(&self) -> bool
    where
        C: AsRef<[Coefficients<T>]>,
    {
        self.coefficients.as_ref().is_empty()
    }

    /// One sample through every section in order.
    #[inline]
    pub fn update<T: Real>(&mut self, x: T) -> T
    where
        C: AsRef<[Coefficients<T>]>,
        S: AsMut<[[T; 2]]>,
    {
        let c = self.coefficients.as_ref();
        if c.is_empty() {
            return T::ZERO;
        }
        let mut y = x;
        for (c, s) in c.iter().zip(self.state.as_mut().iter_mut()) {
            y = df2t(c, s, y);
        }
        y
    }

    /// All states zero.
    pub fn reset<T: Real>(&mut self)
    where
        S: AsMut<[[T; 2]]>,
    {
        for s in self.state.as_mut().iter_mut() {
            *s = [T::ZERO; 2];
        }
    }

    /// Whether every state is finite.
    pub fn is_finite<T: Real>(&self) -> bool
    where
        S: AsRef<[[T; 2]]>,
    {
        self.state
            .as_ref()
            .iter()
            .all(|s| s[0].is_finite() && s[1].is_finite())
    }
}

/// The four paths of Eqs. 36–37 (n_θ, n_Γ, d_θ, d_Γ) interpreted from
/// arrays. Ñ = n_θ + n_Γ and D̃ = d_θ + d_Γ, with an empty path left out of
/// the sum exactly as the generated code leaves it out, so the two agree
/// bit for bit (an absent path is not `+ 0.0`, which would turn a −0.0
/// into +0.0).
#[derive(Clone, Debug)]
pub struct InterpretedFilters<C, S> {
    paths: [Cascade<C, S>; 4],
}

impl<C, S> InterpretedFilters<C, S> {
    /// From the four paths in the order n_θ, n_Γ, d_θ, d_Γ.
    pub fn new(paths: [Cascade<C, S>; 4]) -> Self {
        Self { paths }
    }

    /// The paths.
    pub fn paths(&self) -> &[Cascade<C, S>; 4] {
        &self.paths
    }
}

/// `a + b` of two paths, an empty one left out.
#[inline(always)]
fn sum<T: Real>(a: T, a_empty: bool, b: T, b_empty: bool) -> T {
    match (a_empty, b_empty) {
        (true, true) => T::ZERO,
        (true, false) => b,
        (false, true) => a,
        (false, false) => a + b,
    }
}

impl<T: Real, C, S> EstimatorFilters<T> for InterpretedFilters<C, S>
where
    C: AsRef<[Coefficients<T>]>,
    S: AsRef<[[T; 2]]> + AsMut<[[T; 2]]>,
{
    #[inline]
    fn update(&mut self, theta_m: T, gamma_c: T) -> (T, T) {
        let [n_t, n_g, d_t, d_g] = self.update_paths(theta_m, gamma_c);
        let [a, b, c, d] = &self.paths;
        (
            sum(n_t, a.is_empty(), n_g, b.is_empty()),
            sum(d_t, c.is_empty(), d_g, d.is_empty()),
        )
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
            p.reset::<T>();
        }
    }
    fn is_finite(&self) -> bool {
        self.paths.iter().all(|p| p.is_finite::<T>())
    }
}
