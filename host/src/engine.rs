//! Which filters run a model: the generated code when the model is built into
//! the runtime with exactly these coefficients, the interpreter otherwise.
//!
//! Both run the same Direct Form II transposed equations in the same order
//! (`runtime::sos::df2t`; the interpreter is `runtime::sos::InterpretedFilters`), so the choice changes speed, never the numbers;
//! reports say which one ran (`"engine"`).

use estimator_codegen::Discretized;
use runtime::filters::EstimatorFilters;
use runtime::real::Real;
use runtime::sos::{Cascade, InterpretedFilters};
use runtime::{Config, Estimator, Method};

/// f32 or f64 and the generated registry for that type.
pub trait Sample: Real {
    /// The generated registry enum.
    type Any: EstimatorFilters<Self> + Copy + std::fmt::Debug;
    /// The built-in model `name`'s filters.
    fn generated(name: &str) -> Option<Self::Any>;
    /// Its coefficients.
    fn generated_sections(any: &Self::Any) -> &'static [&'static [[Self; 5]]; 4];
    /// Its output-error bank's hypotheses (empty: no bank).
    fn generated_hypotheses(any: &Self::Any) -> &'static [Self];
    /// The generated bank's sections and damping hypotheses.
    fn generated_bank(
        any: &Self::Any,
    ) -> (&'static [runtime::bank::BankMode<Self>], &'static [Self]);
    /// The generated bank's interpolation coordinates.
    fn generated_coordinates(any: &Self::Any) -> &'static [runtime::bank::Coordinate<Self>];
    /// The generated `CONFIG`.
    fn generated_config(any: &Self::Any) -> Config<Self>;
    /// The generated `GAINS`, `NOMINAL` and `LOOP` (`None`: no controller).
    fn generated_controller(any: &Self::Any) -> Option<GeneratedLoop<Self>>;
}

/// A generated gain table, its nominal row and the loop's constants.
pub type GeneratedLoop<T> = runtime::adaptive::ControllerTables<T>;

/// The two float types' registries (the generated `AnyF64`, `AnyF32`).
macro_rules! sample_impl {
    ($t:ty, $any:ty) => {
        impl Sample for $t {
            type Any = $any;
            fn generated(name: &str) -> Option<Self::Any> {
                <$any>::by_name(name)
            }
            fn generated_sections(any: &Self::Any) -> &'static [&'static [[$t; 5]]; 4] {
                any.sections()
            }
            fn generated_hypotheses(any: &Self::Any) -> &'static [$t] {
                any.bank_hypotheses()
            }
            fn generated_bank(
                any: &Self::Any,
            ) -> (&'static [runtime::bank::BankMode<$t>], &'static [$t]) {
                (any.bank_sections(), any.bank_damping_hypotheses())
            }
            fn generated_coordinates(any: &Self::Any) -> &'static [runtime::bank::Coordinate<$t>] {
                any.bank_coordinates()
            }
            fn generated_config(any: &Self::Any) -> Config<$t> {
                any.config()
            }
            fn generated_controller(any: &Self::Any) -> Option<GeneratedLoop<$t>> {
                any.controller()
            }
        }
    };
}
sample_impl!(f64, runtime::models::AnyF64);
sample_impl!(f32, runtime::models::AnyF32);

/// A path interpreter over owned storage: the runtime's own
/// [`runtime::sos::InterpretedFilters`] (the one interpreter), on `Vec`s.
pub type Paths<T> = InterpretedFilters<Vec<[T; 5]>, Vec<[T; 2]>>;

/// The four paths of sections `[b0, b1, b2, a0, a1, a2]` (f64), rounded to
/// `T` exactly as the generated code rounds its literals.
pub fn paths_from_sections<T: Real>(secs: &[Vec<[f64; 6]>; 4]) -> Paths<T> {
    InterpretedFilters::new(secs.clone().map(|p| {
        let c: Vec<[T; 5]> = p
            .iter()
            .map(|s| [s[0], s[1], s[2], s[4], s[5]].map(T::from_f64))
            .collect();
        let state = vec![[T::ZERO; 2]; c.len()];
        Cascade::new(c, state).expect("one state per section")
    }))
}

/// The interpreter with owned storage (host side): the runtime's path
/// interpreter and, for oe, the bank on the runtime's bank kernel.
#[derive(Clone, Debug)]
pub struct OwnedFilters<T> {
    paths: Paths<T>,
    bank: Option<OwnedBank<T>>,
}

/// The output-error bank with owned storage: the same kernel
/// (`runtime::bank`) the generated code calls.
#[derive(Clone, Debug)]
pub struct OwnedBank<T> {
    coords: Vec<runtime::bank::Coordinate<T>>,
    n: usize,
    modes: Vec<runtime::bank::BankMode<T>>,
    state: Vec<runtime::bank::ModeState<T>>,
    sums: Vec<runtime::bank::BankSums<T>>,
    shadow: Vec<runtime::bank::BankSums<T>>,
    dampings: Vec<T>,
    finite: bool,
    observer: Vec<runtime::bank::ObserverState<T>>,
    observer_row: u32,
}

impl<T: Real> OwnedBank<T> {
    /// The sections of every hypothesis's modes, row by row.
    pub fn modes(&self) -> &[runtime::bank::BankMode<T>] {
        &self.modes
    }
    /// The damping hypotheses (one row each).
    pub fn dampings(&self) -> &[T] {
        &self.dampings
    }
    /// The hypotheses' interpolation coordinates.
    pub fn coordinates(&self) -> &[runtime::bank::Coordinate<T>] {
        &self.coords
    }
    /// From a discretised model's bank, rounded to `T` exactly as the
    /// generated code rounds its literals.
    pub fn from_bank(b: &estimator_codegen::Bank) -> Self {
        let modes: Vec<runtime::bank::BankMode<T>> = b
            .sections
            .iter()
            .map(|m| runtime::bank::BankMode {
                gain: T::from_f64(m.gain),
                c1: T::from_f64(m.c1),
                c0: T::from_f64(m.c0),
                gain_ratio: T::from_f64(m.gain_ratio),
                d_c1: T::from_f64(m.d_c1),
                d_c0: T::from_f64(m.d_c0),
            })
            .collect();
        Self {
            coords: b
                .hypotheses
                .iter()
                .zip(&b.coordinates)
                .map(|(&h, c)| runtime::bank::Coordinate {
                    u: T::from_f64(c.0),
                    dm_du: T::from_f64(c.1),
                    m: T::from_f64(h),
                })
                .collect(),
            n: b.modes_per_hypothesis,
            state: vec![[[T::ZERO; 2]; 2]; modes.len()],
            sums: vec![[T::ZERO; runtime::bank::SUMS]; b.hypotheses.len() * b.damping_rows()],
            shadow: vec![[T::ZERO; runtime::bank::SUMS]; b.hypotheses.len() * b.damping_rows()],
            dampings: b.dampings.iter().map(|&z| T::from_f64(z)).collect(),
            finite: true,
            observer: vec![[T::ZERO; 2]; b.modes_per_hypothesis],
            observer_row: runtime::bank::NO_ROW,
            modes,
        }
    }
}

impl<T: Real> OwnedFilters<T> {
    /// From sections `[b0, b1, b2, a0, a1, a2]` (f64), rounded to `T`.
    pub fn from_sections(secs: &[Vec<[f64; 6]>; 4]) -> Self {
        Self {
            paths: paths_from_sections(secs),
            bank: None,
        }
    }
    /// With an output-error bank.
    pub fn with_bank(mut self, b: Option<&estimator_codegen::Bank>) -> Self {
        self.bank = b.map(OwnedBank::from_bank);
        self
    }
    /// The rounded coefficients of path `i` (n_θ, n_Γ, d_θ, d_Γ).
    pub fn coefficients(&self, i: usize) -> &[[T; 5]] {
        self.paths.paths()[i].coefficients()
    }
    /// The bank, if any.
    pub fn bank(&self) -> Option<&OwnedBank<T>> {
        self.bank.as_ref()
    }
}

impl<T: Real> EstimatorFilters<T> for OwnedFilters<T> {
    fn update(&mut self, theta_m: T, gamma_c: T) -> (T, T) {
        self.paths.update(theta_m, gamma_c)
    }
    fn update_paths(&mut self, theta_m: T, gamma_c: T) -> [T; 4] {
        self.paths.update_paths(theta_m, gamma_c)
    }
    fn reset(&mut self) {
        self.paths.reset();
        if let Some(b) = &mut self.bank {
            for s in b.state.iter_mut() {
                *s = [[T::ZERO; 2]; 2];
            }
            for s in b.sums.iter_mut() {
                *s = [T::ZERO; runtime::bank::SUMS];
            }
            for s in b.shadow.iter_mut() {
                *s = [T::ZERO; runtime::bank::SUMS];
            }
            b.finite = true;
            b.observer_row = runtime::bank::NO_ROW;
            for s in b.observer.iter_mut() {
                *s = [T::ZERO; 2];
            }
        }
    }
    fn is_finite(&self) -> bool {
        self.paths.is_finite() && self.bank.as_ref().is_none_or(|b| b.finite)
    }
    fn has_bank(&self) -> bool {
        self.bank.is_some()
    }
    fn bank_update(
        &mut self,
        theta_dd: T,
        gamma_c: T,
        lambda: T,
        energy: T,
        inv_weight: T,
        shadow: bool,
    ) -> Option<runtime::bank::BankEstimate<T>> {
        let b = self.bank.as_mut()?;
        b.finite = runtime::bank::update(
            &b.modes,
            b.n,
            &mut b.state,
            &mut b.sums,
            if shadow { &mut b.shadow } else { &mut [] },
            theta_dd,
            gamma_c,
            lambda,
        );
        runtime::bank::estimate_grid(&b.coords, &b.dampings, &b.sums, energy, inv_weight)
    }
    fn bank_restart(&mut self) {
        if let Some(b) = &mut self.bank {
            for s in b.sums.iter_mut() {
                *s = [T::ZERO; runtime::bank::SUMS];
            }
        }
    }
    fn bank_is_finite(&self) -> bool {
        self.bank.as_ref().is_none_or(|b| b.finite)
    }
    fn bank_rest(&mut self) {
        if let Some(b) = &mut self.bank {
            runtime::bank::rest(&b.modes, b.n, &mut b.state, b.observer_row, &b.observer);
        }
    }
    fn bank_observe(&mut self, theta_dd: T, gamma_c: T, decay: T) {
        if let Some(b) = &mut self.bank {
            runtime::bank::observe(
                &b.modes,
                b.n,
                &mut b.observer_row,
                &mut b.observer,
                theta_dd,
                gamma_c,
                decay,
            );
        }
    }
    fn bank_observer_select(&mut self, payload: T, damping: T) {
        if let Some(b) = &mut self.bank {
            let row = runtime::bank::nearest_row(&b.coords, &b.dampings, payload, damping);
            runtime::bank::observer_select(
                &b.modes,
                b.n,
                &b.state,
                &mut b.observer_row,
                &mut b.observer,
                row,
            );
        }
    }
    fn bank_shadow_restart(&mut self) {
        if let Some(b) = &mut self.bank {
            for s in b.shadow.iter_mut() {
                *s = [T::ZERO; runtime::bank::SUMS];
            }
        }
    }
    fn bank_shadow_estimate(
        &self,
        energy: T,
        inv_weight: T,
    ) -> Option<runtime::bank::BankEstimate<T>> {
        let b = self.bank.as_ref()?;
        runtime::bank::estimate_grid(&b.coords, &b.dampings, &b.shadow, energy, inv_weight)
    }
    fn bank_adopt_shadow(&mut self) {
        if let Some(b) = &mut self.bank {
            b.sums.clone_from(&b.shadow);
        }
    }
}

/// `$body` on whichever filters `$self` holds (the same call on both).
macro_rules! both {
    ($self:ident, $f:ident => $body:expr) => {
        match $self {
            Filters::Generated($f) => $body,
            Filters::Interpreted($f) => $body,
        }
    };
}

/// Generated or interpreted filters.
#[derive(Clone, Debug)]
// The generated variant holds the registry enum of every built-in model's
// state (kilobytes with an output-error bank): built once per run and never
// moved in the sample loop, so boxing it would only add an indirection.
#[allow(clippy::large_enum_variant)]
pub enum Filters<T: Sample> {
    /// The runtime's generated code for a built-in model.
    Generated(T::Any),
    /// The interpreter.
    Interpreted(OwnedFilters<T>),
}

impl<T: Sample> EstimatorFilters<T> for Filters<T> {
    #[inline]
    fn update(&mut self, theta_m: T, gamma_c: T) -> (T, T) {
        both!(self, f => f.update(theta_m, gamma_c))
    }
    fn update_paths(&mut self, theta_m: T, gamma_c: T) -> [T; 4] {
        both!(self, f => f.update_paths(theta_m, gamma_c))
    }
    fn reset(&mut self) {
        both!(self, f => f.reset())
    }
    fn is_finite(&self) -> bool {
        both!(self, f => f.is_finite())
    }
    fn has_bank(&self) -> bool {
        both!(self, f => f.has_bank())
    }
    fn bank_update(
        &mut self,
        theta_dd: T,
        gamma_c: T,
        lambda: T,
        energy: T,
        inv_weight: T,
        shadow: bool,
    ) -> Option<runtime::bank::BankEstimate<T>> {
        both!(self, f => f.bank_update(theta_dd, gamma_c, lambda, energy, inv_weight, shadow))
    }
    fn bank_restart(&mut self) {
        both!(self, f => f.bank_restart())
    }
    fn bank_is_finite(&self) -> bool {
        both!(self, f => f.bank_is_finite())
    }
    fn bank_shadow_restart(&mut self) {
        both!(self, f => f.bank_shadow_restart())
    }
    fn bank_shadow_estimate(
        &self,
        energy: T,
        inv_weight: T,
    ) -> Option<runtime::bank::BankEstimate<T>> {
        both!(self, f => f.bank_shadow_estimate(energy, inv_weight))
    }
    fn bank_adopt_shadow(&mut self) {
        both!(self, f => f.bank_adopt_shadow())
    }
    fn bank_rest(&mut self) {
        both!(self, f => f.bank_rest())
    }
    fn bank_observe(&mut self, theta_dd: T, gamma_c: T, decay: T) {
        both!(self, f => f.bank_observe(theta_dd, gamma_c, decay))
    }
    fn bank_observer_select(&mut self, payload: T, damping: T) {
        both!(self, f => f.bank_observer_select(payload, damping))
    }
}

impl<T: Sample> Filters<T> {
    /// "generated" or "interpreted".
    pub fn engine(&self) -> &'static str {
        match self {
            Filters::Generated(_) => "generated",
            Filters::Interpreted(_) => "interpreted",
        }
    }
}

/// The filters for a discretised model: generated when the runtime has a
/// model of that name whose coefficients are identical, else interpreted;
/// with an output-error bank when `bank` (the `oe` method), the generated
/// code only if it carries the same bank.
pub fn filters_for_method<T: Sample>(d: &Discretized, bank: bool) -> Filters<T> {
    let mut owned = OwnedFilters::<T>::from_sections(&d.sections);
    if bank {
        owned = owned.with_bank(d.bank.as_ref());
    }
    if let Some(any) = T::generated(&d.model.name) {
        let gen_h = T::generated_hypotheses(&any);
        let (gen_b, gen_z) = T::generated_bank(&any);
        let gen_c = T::generated_coordinates(&any);
        let bits = |x: T, y: T| x.to_f64().to_bits() == y.to_f64().to_bits();
        // The generated bank only where it is this model's bank, bit for
        // bit: a file that shares a shipped model's name but not its beam
        // (another beam_model, damping, …) runs on the interpreter.
        let bank_ok = !bank
            || d.bank.as_ref().is_some_and(|b| {
                let own = owned.bank.as_ref();
                b.hypotheses.len() == gen_h.len()
                    && b.hypotheses
                        .iter()
                        .zip(gen_h)
                        .all(|(x, y)| bits(T::from_f64(*x), *y))
                    && own.is_some_and(|o| {
                        o.modes.len() == gen_b.len()
                            && o.modes.iter().zip(gen_b).all(|(p, q)| {
                                bits(p.gain, q.gain)
                                    && bits(p.c1, q.c1)
                                    && bits(p.c0, q.c0)
                                    && bits(p.gain_ratio, q.gain_ratio)
                                    && bits(p.d_c1, q.d_c1)
                                    && bits(p.d_c0, q.d_c0)
                            })
                            && o.dampings.len() == gen_z.len()
                            && o.dampings.iter().zip(gen_z).all(|(p, q)| bits(*p, *q))
                            && o.coords.len() == gen_c.len()
                            && o.coords.iter().zip(gen_c).all(|(p, q)| {
                                bits(p.u, q.u) && bits(p.dm_du, q.dm_du) && bits(p.m, q.m)
                            })
                    })
            });
        let gen_secs = T::generated_sections(&any);
        let same = (0..4).all(|i| {
            gen_secs[i].len() == owned.coefficients(i).len()
                && gen_secs[i].iter().zip(owned.coefficients(i)).all(|(a, b)| {
                    a.iter()
                        .zip(b)
                        .all(|(x, y)| x.to_f64().to_bits() == y.to_f64().to_bits())
                })
        });
        if same && bank_ok {
            return Filters::Generated(any);
        }
    }
    Filters::Interpreted(owned)
}

/// The runtime's method for the model file's.
pub fn runtime_method(m: model_derive::Method) -> Method {
    match m {
        model_derive::Method::Ratio => Method::Ratio,
        model_derive::Method::Lsq => Method::Lsq,
        model_derive::Method::Iv => Method::Iv,
        model_derive::Method::Oe => Method::Oe,
    }
}

/// Estimator settings in `T` from a model (with an optional method
/// override): `estimator_codegen::constants::config_values`, the values
/// the generated `CONFIG` holds, rounded to `T` as its literals are.
pub fn config_for<T: Real>(d: &Discretized, method: Option<Method>) -> Config<T> {
    let v = estimator_codegen::constants::config_values(d);
    Config {
        method: method.unwrap_or(runtime_method(v.method)),
        sigma_limit: T::from_f64(v.sigma_limit),
        relative_limit: T::from_f64(v.relative_limit),
        initial: T::from_f64(v.initial),
        correction: T::from_f64(v.correction),
        forgetting: T::from_f64(v.forgetting),
        bank_forgetting: T::from_f64(v.bank_forgetting),
        min_excitation: T::from_f64(v.min_excitation),
        min_correlation: T::from_f64(v.min_correlation),
        gamma_step_limit: T::from_f64(v.gamma_step_limit),
        fault_blanking: v.fault_blanking,
        period: v.period,
        gamma_c_scale: T::from_f64(v.gamma_c_scale),
        change_threshold: T::from_f64(v.change_threshold),
        change_forgetting: T::from_f64(v.change_forgetting),
        change_min: T::from_f64(v.change_min),
        change_samples: T::from_f64(v.change_samples),
        bank_observer: T::from_f64(v.bank_observer),
        gauge_offset: v.gauge_offset,
    }
}

/// Refuses the `oe` method (the override or the file's) on a model without
/// a payload range, naming the key.
pub fn check_method(d: &Discretized, method: Option<Method>) -> Result<(), String> {
    let oe = match method {
        Some(m) => m == Method::Oe,
        None => d.model.estimator.method == model_derive::Method::Oe,
    };
    if oe && d.bank.is_none() {
        return Err(format!(
            "{}: key `estimator.payload_range`: missing: the oe estimator needs the payload range [lo, hi] (kg) of its hypotheses (or [controller].payloads, or beam.mass)",
            d.model.file
        ));
    }
    Ok(())
}

/// A host-side estimator with the window length from the model file.
pub type HostEstimator<T> = Estimator<T, Filters<T>, Vec<T>>;

/// Builds the estimator of a discretised model.
pub fn estimator_for<T: Sample>(d: &Discretized, method: Option<Method>) -> HostEstimator<T> {
    let cfg = config_for::<T>(d, method);
    Estimator::new(
        filters_for_method::<T>(d, cfg.method == Method::Oe),
        vec![cfg.initial; d.model.estimator.window],
        cfg,
    )
}
