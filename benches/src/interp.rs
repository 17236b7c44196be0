//! Reference (a): the generic implementation. The same `runtime::Estimator`
//! (lsq/ratio, stopping rule) around `runtime::sos::InterpretedFilters`,
//! which runs the same Direct Form II transposed sections from coefficient
//! arrays; the arrays are built at run time from the model file's
//! discretisation (`flexid::engine::paths_from_sections`, the host's own
//! interpreter), the window is a `Vec` of the file's length. Nothing is known at
//! compile time, as for a model file that was not compiled in.

use estimator_codegen::Discretized;
use flexid::engine::Paths;
use runtime::Estimator;
use runtime::real::Real;

/// The interpreted estimator.
pub type Interpreted<T> = Estimator<T, Paths<T>, Vec<T>>;

/// The interpreted filters of `d` in `T`.
pub fn filters<T: Real>(d: &Discretized) -> Paths<T> {
    flexid::engine::paths_from_sections(&d.sections)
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
