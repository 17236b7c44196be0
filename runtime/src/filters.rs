//! The interface between the generated filters and the estimator.

/// The four filtered estimator paths (Eqs. 34–35): one sample (θm, Γc) in,
/// (Ñ, D̃) out. Implemented by every generated `models::<name>::f32|f64::Filters`
/// and by the run-time interpreter [`crate::sos::InterpretedFilters`].
pub trait EstimatorFilters<T> {
    /// One sample.
    fn update(&mut self, theta_m: T, gamma_c: T) -> (T, T);
    /// One sample, the four paths separately: [n_θ·θm, n_Γ·Γc, d_θ·θm, d_Γ·Γc]
    /// (Ñ and D̃ are the sums of the first and last two). The θm-only part
    /// d_θ·θm carries no strain-gauge noise: the instrumental-variables
    /// estimator uses it as its instrument.
    fn update_paths(&mut self, theta_m: T, gamma_c: T) -> [T; 4];
    /// All states to zero.
    fn reset(&mut self);
    /// True when every state is finite.
    fn is_finite(&self) -> bool;
}

impl<T, F: EstimatorFilters<T> + ?Sized> EstimatorFilters<T> for &mut F {
    fn update(&mut self, theta_m: T, gamma_c: T) -> (T, T) {
        (**self).update(theta_m, gamma_c)
    }
    fn update_paths(&mut self, theta_m: T, gamma_c: T) -> [T; 4] {
        (**self).update_paths(theta_m, gamma_c)
    }
    fn reset(&mut self) {
        (**self).reset()
    }
    fn is_finite(&self) -> bool {
        (**self).is_finite()
    }
}
