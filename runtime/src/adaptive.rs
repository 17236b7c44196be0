//! The adaptive PD outer loop of the paper's Fig. 10 (§4.4).
//!
//! It starts on the nominal gains, runs the estimator on every sample and,
//! once the stopping rule has fired, switches to the gains interpolated from
//! the table at the identified payload. The switch is bumpless: the jump the
//! new gains would cause in θm_ref is cancelled by an offset that then decays
//! (time constant from the model's `[controller].bumpless_time`), so θm_ref is
//! continuous. The derivative of θ̂t = θm − Γc/c (Eq. 41) is a backward
//! difference through a first-order low-pass (`[controller].derivative_filter`),
//! because Γc from strain gauges is noisy.

use crate::estimator::{Config, Estimator, Settings, Status, Step};
use crate::filters::EstimatorFilters;
use crate::gains::{GainRow, Gains, interpolate};
use crate::real::Real;

/// Why the gains in use were chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GainSource<T> {
    /// The nominal gains (before identification, or a fixed PD loop).
    Nominal,
    /// Interpolated at the payload identified at `sample`.
    Identified {
        /// kg.
        payload: T,
        /// The sample at which the estimator converged.
        sample: u32,
    },
}

/// One control step's output.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Control<T> {
    /// The motor reference for the next period, rad.
    pub theta_m_ref: T,
    /// The gains in use.
    pub gains: Gains<T>,
    /// Why.
    pub source: GainSource<T>,
    /// θ̂t = θm − Γc/c, rad.
    pub theta_t_hat: T,
    /// The estimator's step.
    pub step: Step<T>,
}

/// Constants of the outer loop (generated from the model file).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopConfig<T> {
    /// c = 3EI/l, N m/rad.
    pub stiffness: T,
    /// 1/T, 1/s.
    pub inv_period: T,
    /// Low-pass coefficient of the derivative, T/(τ + T).
    pub derivative_gain: T,
    /// Per-sample decay of the bumpless offset, e^(−T/τ_b).
    pub offset_decay: T,
}

/// The adaptive controller: estimator + gain table + PD law. `G` stores the
/// table: `[GainRow<T>; N]` in firmware (generated), a `Vec` on a host.
#[derive(Clone, Copy, Debug)]
pub struct AdaptiveController<T, F, B, G, C = Config<T>> {
    estimator: Estimator<T, F, B, C>,
    table: G,
    nominal: Gains<T>,
    config: LoopConfig<T>,
    adapt: bool,
    gains: Gains<T>,
    source: GainSource<T>,
    prev_theta: T,
    dtheta: T,
    started: bool,
    offset: T,
}

impl<
    T: Real,
    F: EstimatorFilters<T>,
    B: AsRef<[T]> + AsMut<[T]>,
    G: AsRef<[GainRow<T>]>,
    C: Settings<T>,
> AdaptiveController<T, F, B, G, C>
{
    /// A controller on the nominal gains. `adapt = false` gives the fixed
    /// nominal PD loop (the paper's Fig. 11) with the estimator still running.
    pub const fn new(
        estimator: Estimator<T, F, B, C>,
        table: G,
        nominal: Gains<T>,
        config: LoopConfig<T>,
        adapt: bool,
    ) -> Self {
        Self {
            estimator,
            table,
            nominal,
            config,
            adapt,
            gains: nominal,
            source: GainSource::Nominal,
            prev_theta: T::ZERO,
            dtheta: T::ZERO,
            started: false,
            offset: T::ZERO,
        }
    }

    /// The estimator.
    pub fn estimator(&self) -> &Estimator<T, F, B, C> {
        &self.estimator
    }

    /// The gains in use and why.
    pub fn gains(&self) -> (Gains<T>, GainSource<T>) {
        (self.gains, self.source)
    }

    /// Back to the nominal gains and a fresh estimator.
    pub fn reset(&mut self) {
        self.estimator.reset();
        self.gains = self.nominal;
        self.source = GainSource::Nominal;
        self.prev_theta = T::ZERO;
        self.dtheta = T::ZERO;
        self.started = false;
        self.offset = T::ZERO;
    }

    fn law(&self, g: Gains<T>, theta_t_ref: T, theta_hat: T) -> T {
        theta_t_ref + g.kp * (theta_t_ref - theta_hat) - g.kv * self.dtheta
    }

    /// One sample: the tip reference θt_ref and the measurements θm, Γc.
    pub fn update(&mut self, theta_t_ref: T, theta_m: T, gamma_c: T) -> Control<T> {
        let step = self.estimator.update(theta_m, gamma_c);
        let c = self.config.stiffness;
        let mut theta_hat = theta_m - gamma_c / c;
        if !theta_hat.is_finite() || !step.accepted {
            // A rejected sample (non-finite, or a Γc spike): hold the last estimate of the tip.
            theta_hat = self.prev_theta;
        }
        if self.started {
            let raw = (theta_hat - self.prev_theta) * self.config.inv_period;
            let d = self.dtheta + self.config.derivative_gain * (raw - self.dtheta);
            self.dtheta = if d.is_finite() { d } else { T::ZERO };
        }
        self.started = true;
        self.prev_theta = theta_hat;
        if self.adapt
            && let (GainSource::Nominal, Status::Converged { sample, estimate }) =
                (self.source, step.status)
            && let Some(g) = interpolate(self.table.as_ref(), estimate)
        {
            let before = self.law(self.gains, theta_t_ref, theta_hat);
            let after = self.law(g, theta_t_ref, theta_hat);
            let jump = before - after;
            if jump.is_finite() {
                self.offset = self.offset + jump;
            }
            self.gains = g;
            self.source = GainSource::Identified {
                payload: estimate,
                sample,
            };
        }
        let mut u = self.law(self.gains, theta_t_ref, theta_hat) + self.offset;
        self.offset = self.offset * self.config.offset_decay;
        if !u.is_finite() {
            u = theta_t_ref;
        }
        Control {
            theta_m_ref: u,
            gains: self.gains,
            source: self.source,
            theta_t_hat: theta_hat,
            step,
        }
    }
}
