//! Reference (a): the generic implementation. The same `runtime::Estimator`
//! (lsq/ratio, stopping rule) around `runtime::sos::InterpretedFilters`,
//! which runs the same Direct Form II transposed sections from coefficient
//! arrays; the arrays are built at run time from the model file's
//! discretisation (as `flexid::engine::OwnedFilters::from_sections` rounds
//! them), the window is a `Vec` of the file's length. Nothing is known at
//! compile time, as for a model file that was not compiled in.

use estimator_codegen::Discretized;
use runtime::Estimator;
use runtime::real::Real;
use runtime::sos::{Cascade, InterpretedFilters};

/// The interpreted estimator (storage leaked: benchmark use only).
pub type Interpreted<T> = Estimator<T, InterpretedFilters<'static, T>, Vec<T>>;

/// The interpreted filters of `d` in `T`.
pub fn filters<T: Real>(d: &Discretized) -> InterpretedFilters<'static, T> {
    let paths = d.sections.clone().map(|p| {
        let coefficients: &'static [[T; 5]] = Vec::leak(
            p.iter()
                .map(|s| [s[0], s[1], s[2], s[4], s[5]].map(T::from_f64))
                .collect(),
        );
        let state: &'static mut [[T; 2]] = Vec::leak(vec![[T::ZERO; 2]; coefficients.len()]);
        Cascade::new(coefficients, state).expect("same lengths")
    });
    InterpretedFilters::new(paths)
}

/// The interpreted estimator of `d` in `T`, configured from the model file
/// with the `iv` method (the equation-error estimator the hand-written
/// reference computes).
pub fn estimator<T: Real>(d: &Discretized) -> Interpreted<T> {
    estimator_method(d, Some(runtime::Method::Iv))
}

/// [`estimator`] with the model's own method (`None`) or another one
/// (not `Oe`: these filters carry no bank).
pub fn estimator_method<T: Real>(
    d: &Discretized,
    method: Option<runtime::Method>,
) -> Interpreted<T> {
    let cfg = flexid::engine::config_for::<T>(d, method);
    Estimator::new(filters(d), vec![cfg.initial; d.model.estimator.window], cfg)
}
