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
    /// Whether these filters carry an output-error bank ([`crate::bank`]).
    fn has_bank(&self) -> bool {
        false
    }
    /// One sample through the bank (`theta_dd` = Δ²θm,
    /// [`crate::bank::second_difference`]; forgetting λ, `energy` = the
    /// caller's ΣλᵏΓc², `inv_weight` the gauge offset's 1/W or 0,
    /// [`crate::bank::estimate`]) and its estimate; `None` without a bank or
    /// before the cost has a minimum inside the hypotheses. `shadow`: also
    /// accumulate the shadow sums (change detection).
    fn bank_update(
        &mut self,
        _theta_dd: T,
        _gamma_c: T,
        _lambda: T,
        _energy: T,
        _inv_weight: T,
        _shadow: bool,
    ) -> Option<crate::bank::BankEstimate<T>> {
        None
    }
    /// Zeroes the bank's sums (its predictors keep running): after a fault.
    fn bank_restart(&mut self) {}
    /// Whether the bank's states and sums are finite (O(1); the `oe`
    /// method does not run the four paths, so their states need no scan).
    fn bank_is_finite(&self) -> bool {
        self.is_finite()
    }
    /// Zeroes the shadow sums (the change detection, at the arm's rest).
    fn bank_shadow_restart(&mut self) {}
    /// The estimate from the shadow sums (`energy` = their ΣλᵏΓc²,
    /// `inv_weight` as for [`EstimatorFilters::bank_update`]).
    fn bank_shadow_estimate(
        &self,
        _energy: T,
        _inv_weight: T,
    ) -> Option<crate::bank::BankEstimate<T>> {
        None
    }
    /// The shadow sums become the sums (a detected change: the new
    /// identification keeps the data since the last rest).
    fn bank_adopt_shadow(&mut self) {}
    /// Every predictor of the bank started from the arm's state as the
    /// observer sees it ([`crate::bank::rest`]).
    fn bank_rest(&mut self) {}
    /// One sample (Δ²θm, Γc) through the bank's observer
    /// ([`crate::bank::observe`]).
    fn bank_observe(&mut self, _theta_dd: T, _gamma_c: T, _decay: T) {}
    /// The observer moves to the row of an identified payload (and damping,
    /// NaN: not estimated) ([`crate::bank::observer_select`]).
    fn bank_observer_select(&mut self, _payload: T, _damping: T) {}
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
    fn has_bank(&self) -> bool {
        (**self).has_bank()
    }
    fn bank_update(
        &mut self,
        theta_dd: T,
        gamma_c: T,
        lambda: T,
        energy: T,
        inv_weight: T,
        shadow: bool,
    ) -> Option<crate::bank::BankEstimate<T>> {
        (**self).bank_update(theta_dd, gamma_c, lambda, energy, inv_weight, shadow)
    }
    fn bank_restart(&mut self) {
        (**self).bank_restart()
    }
    fn bank_is_finite(&self) -> bool {
        (**self).bank_is_finite()
    }
    fn bank_shadow_restart(&mut self) {
        (**self).bank_shadow_restart()
    }
    fn bank_shadow_estimate(
        &self,
        energy: T,
        inv_weight: T,
    ) -> Option<crate::bank::BankEstimate<T>> {
        (**self).bank_shadow_estimate(energy, inv_weight)
    }
    fn bank_adopt_shadow(&mut self) {
        (**self).bank_adopt_shadow()
    }
    fn bank_rest(&mut self) {
        (**self).bank_rest()
    }
    fn bank_observe(&mut self, theta_dd: T, gamma_c: T, decay: T) {
        (**self).bank_observe(theta_dd, gamma_c, decay)
    }
    fn bank_observer_select(&mut self, payload: T, damping: T) {
        (**self).bank_observer_select(payload, damping)
    }
}
