//! The on-line payload estimator around the generated filters (paper §3.3, §4.1).
//!
//! Per sample: the filters give (Ñ, D̃); an instantaneous estimate is formed
//! — the paper's pointwise ratio Ñ/D̃, or least squares ΣÑD̃/ΣD̃² over an
//! exponentially forgetting window, which stays bounded where D̃ crosses
//! zero (Figs. 6–7) — and pushed into a fixed ring buffer of `W` estimates.
//! The stopping rule of §4.1: the mean and standard deviation of the last `W`
//! estimates; converged when the std falls below σ_m; the payload is that
//! mean minus the beam-mass correction (§4.2.1).
//!
//! **Defined on every input.** A sample with a NaN or infinite θm or Γc is
//! rejected (the filters are not touched, the sample is counted as a fault).
//! If the filters' outputs or states stop being finite (huge inputs), they are
//! reset and the window restarts. A non-finite instantaneous estimate is not
//! pushed. A converged estimate is always finite. No operation panics:
//! indices are reduced modulo the window length, and an empty window never converges.
//!
//! **Deterministic cost.** Every update does the same work: the filters, one
//! division, and two passes over the `W`-sample window (the two-pass mean and
//! variance is exact where running sums would drift in f32).

use crate::change::ChangeDetector;
use crate::filters::EstimatorFilters;
use crate::real::Real;

/// Why the identification in progress (or the last one) was started.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Identification {
    /// The first one since start or [`Estimator::reset`].
    Initial,
    /// The application called [`Estimator::rearm`] (a grasp or a release).
    Rearmed,
    /// The change detection ([`crate::change`]) found the identified
    /// payload no longer fits the data.
    ChangeDetected,
}

impl Identification {
    /// `initial`, `caller`, `detected` (the CLI's and JSON's spelling).
    pub const fn as_str(self) -> &'static str {
        match self {
            Identification::Initial => "initial",
            Identification::Rearmed => "caller",
            Identification::ChangeDetected => "detected",
        }
    }
}

/// How the instantaneous estimate is formed from (Ñ, D̃).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// m = Ñ/D̃ (Eq. 5, filtered).
    Ratio,
    /// m = ΣλᵏÑD̃ / ΣλᵏD̃².
    Lsq,
    /// m = ΣλᵏÑz / ΣλᵏD̃z, z = d_θ·θm (instrumental variables).
    Iv,
    /// Output error: the minimum of the cost of a bank of predictors over
    /// payload hypotheses ([`crate::bank`]); needs filters with a bank.
    Oe,
}

/// The spike test's limit in units of the innovation's spread (its running
/// mean absolute deviation from Γc's trend, 0.80 σ for a Gaussian
/// innovation): 10 spreads are 8 σ. The spread measured over about 64
/// samples varies by some 7 %, so the limit falls to about 7.4 σ at times,
/// which plain noise exceeds less than once in 10¹² samples.
pub const SPIKE_SPREADS: f64 = 10.0;

/// The weight of each new sample in the innovation's spread (a memory of
/// about 64 samples): short enough to follow the noise's level within a
/// fraction of any arm's first-mode period; a rejected spike moves the
/// limit by at most 1/64.
pub const SPIKE_RATE: f64 = 1.0 / 64.0;

/// Innovations the spike test sees before it is armed. Until then no
/// reading is rejected and the spread is their plain mean: the noise's
/// level is learned from the data, not from the floor, so noise above the
/// floor is not rejected at the start of a run (a fault count on clean
/// data). The mean stays plain (weight 1/k) up to 1/[`SPIKE_RATE`]
/// innovations, then forgets at that rate.
pub const SPIKE_WARMUP: u32 = 8;

/// Once the spread is learned, the most the spike limit rises per sample
/// (relative; it falls freely): it doubles in no less than 710 samples, so
/// noise that really grows is accepted again after a while (the rejections
/// counted as faults), while a signal growing faster than that, such as the
/// oscillation of an unstable loop, is rejected until the controller's
/// fault state ends it.
pub const SPIKE_GROWTH: f64 = 1.0 / 1024.0;

/// Estimator settings (from the model file's `[estimator]` section).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config<T> {
    /// How the estimate is formed: ratio, lsq, iv or oe.
    pub method: Method,
    /// σ_m, kg: the window std must fall below it (§4.1).
    pub sigma_limit: T,
    /// When positive, the window std must also fall below this fraction of
    /// the estimate's magnitude (flexid's scale-free addition to §4.1).
    pub relative_limit: T,
    /// Initial content of the window, kg (−2 in §4.1).
    pub initial: T,
    /// Subtracted from the window mean, kg (`beam_mass_correction`·m_b).
    pub correction: T,
    /// Forgetting factor of the least-squares sums.
    pub forgetting: T,
    /// Forgetting factor of the output-error bank's sums.
    pub bank_forgetting: T,
    /// The rule is armed only when the running mean of D̃² exceeds this.
    pub min_excitation: T,
    /// The rule is armed only while ρ² = (ΣλᵏÑD̃)²/(ΣλᵏÑ²·ΣλᵏD̃²) is at
    /// least this (0 = off): Ñ = m·D̃ on data that carry the payload.
    pub min_correlation: T,
    /// The spike test's floor, N m: a jump of Γc from its trend larger than
    /// this and than [`SPIKE_SPREADS`] times the innovation's measured
    /// spread is a sensor fault (a spike) and the sample is rejected. 0 = off.
    pub gamma_step_limit: T,
    /// Samples after a fault during which the window and sums keep
    /// restarting (the filters' transient from the fault dies out first):
    /// 4/(ω_f T), about four time constants of the dominant filter pole.
    pub fault_blanking: u32,
    /// T, s (for reporting times).
    pub period: f64,
    /// 1/k, k the gauges' calibration (`[sensors] gauge_gain`): every Γc
    /// reading is multiplied by this first (1: readings are Γc).
    pub gamma_c_scale: T,
    /// Change detection after convergence ([`crate::change`]): the GLR
    /// level T a change must reach; 0 = off (`[estimator]
    /// change_detection = false`).
    pub change_threshold: T,
    /// Forgetting factor of the detector's sums, e^(−T/τ_c)
    /// (`change_window` = τ_c).
    pub change_forgetting: T,
    /// The smallest relative change |Δ̂|/|m̂| declared (`change_min`).
    pub change_min: T,
    /// oe: the data a decision needs, in samples since the move's start
    /// (`change_window` / T).
    pub change_samples: T,
    /// oe: ρ = e^(−T/τ_o) of the bank's observer (`observer_time` = τ_o;
    /// [`crate::bank::observe`]); 0: off, new identifications start the
    /// predictors at rest.
    pub bank_observer: T,
    /// oe: the strain gauges' offset is a nuisance of the bank's fit
    /// (`[sensors] gauge_offset = "estimate"`, [`crate::bank::profiled`]).
    pub gauge_offset: bool,
}

/// Where the estimator stands.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Status<T> {
    /// Still identifying.
    Running,
    /// The stopping rule fired at sample `sample` (0-based) with this payload, kg.
    Converged {
        /// The sample index at which it fired.
        sample: u32,
        /// The identified payload, kg (window mean minus the correction).
        estimate: T,
    },
}

/// What one update produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step<T> {
    /// ratio, lsq, iv: Ñ, the filtered numerator of Eq. 36. oe: the bank's
    /// cost J at the estimate (the same slot, so `Step` stays small; read it
    /// by name with [`Step::statistics`]).
    pub n: T,
    /// ratio, lsq, iv: D̃, the filtered denominator of Eq. 37. oe: the
    /// information Σŝ² (the payload sensitivity's energy) at the estimate.
    pub d: T,
    /// The instantaneous estimate (NaN when none could be formed).
    pub instantaneous: T,
    /// Window mean minus the correction, kg.
    pub mean: T,
    /// What the estimator would report now, kg: the window mean (ratio, as
    /// the paper) or the latest least-squares value (lsq), minus the correction.
    pub estimate: T,
    /// Window standard deviation, kg.
    pub std: T,
    /// False when the sample was rejected (non-finite input or filter reset).
    pub accepted: bool,
    /// The status after this sample.
    pub status: Status<T>,
    /// The damping ratio ζ identified with the payload (`oe` with
    /// `beam.damping = "estimate"`, [`crate::bank::estimate_grid`]); NaN
    /// otherwise.
    pub damping: T,
    /// Half the profile cost's curvature in ζ, (N m)²: J/N_eff over this
    /// is ζ's variance (0 when ζ is not estimated).
    pub damping_information: T,
    /// The strain gauges' offset identified with the payload, N m of Γc
    /// (`oe` with `[sensors] gauge_offset = "estimate"`,
    /// [`crate::bank::profiled`]); NaN otherwise.
    pub gauge_offset: T,
    /// The change detection's statistic T after convergence
    /// ([`crate::change`]; 0 while identifying or with detection off).
    pub change: T,
    /// Its estimate Δ̂ of the payload's change, kg (0 likewise).
    pub change_delta: T,
    /// Set on the sample at which a new identification started: the
    /// caller's [`Estimator::rearm`] or a detected change.
    pub rearm: Option<Identification>,
}

/// What [`Step::n`] and [`Step::d`] hold, named by the method that ran.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Statistics<T> {
    /// ratio, lsq, iv: the filtered paths of Eqs. 36–37 (m ≈ Ñ/D̃).
    Filtered {
        /// Ñ.
        n_tilde: T,
        /// D̃.
        d_tilde: T,
    },
    /// oe: the bank's cost and information at the estimate; √(J/N_eff/Σŝ²)
    /// is the estimate's own standard deviation.
    OutputError {
        /// J, (N m)² summed over the forgetting window.
        cost: T,
        /// Σŝ², (N m/kg)² summed over the forgetting window.
        information: T,
    },
}

impl<T: Copy> Step<T> {
    /// [`Step::n`] and [`Step::d`] under the names of what they hold for
    /// `method` (the method this step's estimator ran).
    ///
    /// ```
    /// use flexid_runtime::{Statistics, models::lab_arm};
    /// let mut est = lab_arm::f64::estimator(); // lab_arm runs oe
    /// let method = est.config().method;
    /// let step = est.update(0.01, 0.002);
    /// assert!(matches!(step.statistics(method), Statistics::OutputError { .. }));
    /// ```
    pub fn statistics(&self, method: Method) -> Statistics<T> {
        match method {
            Method::Oe => Statistics::OutputError {
                cost: self.n,
                information: self.d,
            },
            _ => Statistics::Filtered {
                n_tilde: self.n,
                d_tilde: self.d,
            },
        }
    }
}

/// The estimator: filters, on-line estimate, stopping rule.
///
/// `B` is the window's storage: `[T; W]` on a microcontroller (the generated
/// `Estimator` aliases use the model's window), or any other buffer that
/// derefs to a slice (a `Vec<T>` on a host whose window comes from a file).
/// Its length is the window; its initial content is irrelevant (it is filled
/// with `config.initial` by [`Estimator::new`] callers and by resets).
#[derive(Clone, Copy, Debug)]
pub struct Estimator<T, F, B, C = Config<T>> {
    filters: F,
    config: C,
    window: B,
    head: usize,
    filled: usize,
    s_nd: T,
    s_dd: T,
    excitation: T,
    /// ΣλᵏÑ², ΣλᵏD̃², ΣλᵏÑD̃: the correlation guard.
    c_nn: T,
    c_dd: T,
    c_nd: T,
    /// The first finite θm: the encoder's zero (see [`Estimator::update`]).
    theta_zero: Option<T>,
    /// A θm reading was missing: the output-error bank's predictors no longer
    /// track the arm (oe never converges until `reset`).
    bank_broken: bool,
    samples: u32,
    faults: u32,
    status: Status<T>,
    last_good: Option<(T, T)>,
    /// The trend of Γc per sample (smoothed change between accepted
    /// readings): the spike test extrapolates the last good reading by it.
    slope: T,
    /// The innovation's spread: a running mean of |Γc − trend|, each term
    /// clipped at the limit in force ([`SPIKE_SPREADS`], [`SPIKE_RATE`]).
    spread: T,
    /// Innovations seen by the spread (saturating at 1/[`SPIKE_RATE`]).
    innovations: u32,
    /// The spike limit in force at the last sample ([`SPIKE_GROWTH`]).
    limit: T,
    candidate: Option<T>,
    blank: u32,
    /// Why the current identification runs.
    cause: Identification,
    /// A rearm not yet reported in a [`Step`].
    event: Option<Identification>,
    /// The change detection's sums, and whether it watches (converged).
    detector: ChangeDetector<T>,
    watching: bool,
    /// oe: ΣλᵏΓc and Σλᵏ over the bank's sums (the gauge offset's profile,
    /// [`crate::bank::profiled`]; ΣλᵏΓc² is `c_nn`).
    bank_level: [T; 2],
    /// oe with change detection: ΣλᵏΓc², Σλᵏ and ΣλᵏΓc of the bank's shadow
    /// sums (since the current move's start).
    shadow_energy: T,
    shadow_weight: T,
    shadow_level: T,
    /// oe: the last two θm the bank's predictors ran on (NaN: none yet),
    /// for their input Δ²θm ([`crate::bank::second_difference`]).
    bank_theta: [T; 2],
}

/// Where an [`Estimator`] reads its settings from.
///
/// A [`Config`] is settings in RAM, read at run time (the host's
/// interpreter, `estimator_with`, a changed model). A generated model's
/// `Settings` is a zero-sized type whose `config` returns the model's
/// `const CONFIG`: every setting is then a compile-time constant, the
/// branches on `method`, the limits and the guards fold away, and the
/// estimator carries no `Config` in RAM (BENCHMARKS §1.3 item 1, §2).
pub trait Settings<T>: Copy {
    /// The settings.
    fn config(&self) -> &Config<T>;
}

impl<T: Copy> Settings<T> for Config<T> {
    #[inline(always)]
    fn config(&self) -> &Config<T> {
        self
    }
}

impl<T: Real, F: EstimatorFilters<T>, B: AsRef<[T]> + AsMut<[T]>, C: Settings<T>>
    Estimator<T, F, B, C>
{
    /// A fresh estimator. `window` must hold `config.initial` in every slot
    /// (the paper's initial condition, §4.1); [`Estimator::reset`] refills it.
    pub const fn new(filters: F, window: B, config: C) -> Self {
        Self {
            filters,
            window,
            head: 0,
            filled: 0,
            s_nd: T::ZERO,
            s_dd: T::ZERO,
            excitation: T::ZERO,
            c_nn: T::ZERO,
            c_dd: T::ZERO,
            c_nd: T::ZERO,
            theta_zero: None,
            bank_broken: false,
            samples: 0,
            faults: 0,
            status: Status::Running,
            last_good: None,
            slope: T::ZERO,
            spread: T::ZERO,
            innovations: 0,
            limit: T::ZERO,
            candidate: None,
            blank: 0,
            cause: Identification::Initial,
            event: None,
            detector: ChangeDetector::new(),
            watching: false,
            bank_level: [T::ZERO; 2],
            shadow_energy: T::ZERO,
            shadow_weight: T::ZERO,
            shadow_level: T::ZERO,
            bank_theta: [T::NAN; 2],
            config,
        }
    }

    /// The settings.
    pub fn config(&self) -> &Config<T> {
        self.config.config()
    }

    /// The status.
    pub fn status(&self) -> Status<T> {
        self.status
    }

    /// The converged payload, if the rule has fired.
    pub fn estimate(&self) -> Option<T> {
        match self.status {
            Status::Converged { estimate, .. } => Some(estimate),
            Status::Running => None,
        }
    }

    /// Samples processed (accepted or not).
    pub fn samples(&self) -> u32 {
        self.samples
    }

    /// Samples rejected or filter resets.
    pub fn faults(&self) -> u32 {
        self.faults
    }

    /// Back to the initial state (filters, window, sums, status).
    pub fn reset(&mut self) {
        self.filters.reset();
        self.restart_window();
        self.samples = 0;
        self.faults = 0;
        self.status = Status::Running;
        self.last_good = None;
        self.slope = T::ZERO;
        self.spread = T::ZERO;
        self.innovations = 0;
        self.limit = T::ZERO;
        self.candidate = None;
        self.blank = 0;
        self.theta_zero = None;
        self.bank_broken = false;
        self.bank_theta = [T::NAN; 2];
        self.cause = Identification::Initial;
        self.event = None;
        self.watching = false;
        self.shadow_energy = T::ZERO;
        self.shadow_weight = T::ZERO;
        self.shadow_level = T::ZERO;
    }

    /// Starts a new identification now, keeping everything that tracks the
    /// arm: the filters' and the bank's predictor states, the encoder's
    /// zero, the fault history. The window, the sums and the stopping rule
    /// restart; the status is `Running` until the rule fires again. Call it
    /// at a grasp or a release (the payload is about to change); the next
    /// [`Step`] reports it in [`Step::rearm`].
    ///
    /// The output-error bank's predictors (their modes are the model's,
    /// undamped or lightly damped: they never forget a wrong state) start
    /// from the arm's bending state as the bank's observer tracks it on the
    /// last identified payload ([`crate::bank::rest`], [`crate::bank::observe`];
    /// at rest at the last motor angle before the first convergence or with
    /// `observer_time = 0`). The arm need not be at rest: after a 1 s dwell
    /// the loop's tail still deflects the beam, and predictors started at
    /// rest are several times further off than those started from the
    /// observer's state. Continuing every hypothesis from the best-fitting
    /// predictor is worse still: it carries the same undamped ringing
    /// (BENCHMARKS §17).
    pub fn rearm(&mut self) {
        self.bank_rest();
        self.rearm_for(Identification::Rearmed);
    }

    fn rearm_for(&mut self, why: Identification) {
        self.restart_window();
        self.restart_shadow();
        self.status = Status::Running;
        self.cause = why;
        self.event = Some(why);
        self.watching = false;
    }

    /// A detected change (oe): the new identification keeps the bank's
    /// data since the move's start (the shadow sums), so it is as far on as
    /// if the caller had rearmed at the grasp.
    fn rearm_adopting_shadow(&mut self) {
        self.restart_window();
        self.filters.bank_adopt_shadow();
        self.c_nn = self.shadow_energy;
        self.bank_level = [self.shadow_level, self.shadow_weight];
        self.status = Status::Running;
        self.cause = Identification::ChangeDetected;
        self.event = Some(Identification::ChangeDetected);
        self.watching = false;
    }

    fn restart_shadow(&mut self) {
        self.filters.bank_shadow_restart();
        self.shadow_energy = T::ZERO;
        self.shadow_weight = T::ZERO;
        self.shadow_level = T::ZERO;
    }

    /// A new move starts now (the adaptive controller calls this when the
    /// tip reference changes). With change detection on, `oe` watches each
    /// move from its start: the bank's predictors are put at rest at the
    /// last motor angle (as [`Estimator::rearm`] does) and its shadow sums
    /// restart, so that the data of this move alone are compared with the
    /// payload in use. Otherwise nothing.
    pub fn move_started(&mut self) {
        if self.config.config().change_threshold <= T::ZERO
            || self.config.config().method != Method::Oe
        {
            return;
        }
        self.bank_rest();
        self.restart_shadow();
    }

    /// The bank's predictors from the arm's state (the observer's).
    fn bank_rest(&mut self) {
        self.filters.bank_rest();
    }

    /// Why the identification in progress (or the last one) was started.
    pub fn identification(&self) -> Identification {
        self.cause
    }

    /// ρ² of Ñ and D̃ over the forgetting window (NaN before any excitation).
    pub fn correlation(&self) -> T {
        (self.c_nd / self.c_nn) * (self.c_nd / self.c_dd)
    }

    fn restart_window(&mut self) {
        let init = self.config.config().initial;
        for v in self.window.as_mut().iter_mut() {
            *v = init;
        }
        self.head = 0;
        self.filled = 0;
        self.s_nd = T::ZERO;
        self.s_dd = T::ZERO;
        self.excitation = T::ZERO;
        self.c_nn = T::ZERO;
        self.c_dd = T::ZERO;
        self.c_nd = T::ZERO;
        self.bank_level = [T::ZERO; 2];
        self.filters.bank_restart();
        self.detector.reset();
    }

    /// The window length.
    pub fn window_len(&self) -> usize {
        self.window.as_ref().len()
    }

    fn stats(&self) -> (T, T) {
        let w = self.window.as_ref();
        let len = w.len();
        if len == 0 {
            return (T::NAN, T::NAN);
        }
        let mut sum = T::ZERO;
        for v in w.iter() {
            sum = sum + *v;
        }
        let n = T::from_u32(len as u32);
        let mean = sum / n;
        let mut ss = T::ZERO;
        for v in w.iter() {
            let d = *v - mean;
            ss = ss + d * d;
        }
        // Sample standard deviation (N − 1), as MATLAB's `std`.
        let dof = if len > 1 {
            T::from_u32(len as u32 - 1)
        } else {
            T::ONE
        };
        (mean, (ss / dof).sqrt())
    }

    /// One sample: motor angle θm (rad), coupling torque Γc (N·m).
    ///
    /// θm is taken relative to the first finite reading since the start
    /// (or [`Estimator::reset`]): the arm is at rest when identification
    /// starts, and the estimator must not depend on where the encoder's zero
    /// is. (Γc's paths have no zero at s = 0 (n_Γ = F), so an absolute
    /// encoder reading of 1 rad would otherwise enter the filters as a step
    /// at t = 0, whose transient converges to a meaningless payload.) A
    /// simulation that starts at θm = 0 is unchanged to the bit.
    pub fn update(&mut self, theta_m: T, gamma_c: T) -> Step<T> {
        let mut step = self.update_inner(theta_m, gamma_c);
        if let Some(why) = self.event.take() {
            step.rearm = Some(why);
        }
        step
    }

    fn update_inner(&mut self, theta_m: T, gamma_c: T) -> Step<T> {
        let gamma_c = gamma_c * self.config.config().gamma_c_scale;
        let k = self.samples;
        self.samples = self.samples.saturating_add(1);
        if self.theta_zero.is_none() && theta_m.is_finite() && gamma_c.is_finite() {
            self.theta_zero = Some(theta_m);
        }
        let theta_m = match self.theta_zero {
            Some(z) => theta_m - z,
            None => theta_m,
        };
        let raw_theta = theta_m;
        // Sensor faults: a non-finite reading, or a jump of Γc no gauge on a
        // beam can make in one period. The filters keep their time base on
        // the last good sample (a missing reading is held), and the window
        // and sums restart, so no fault-tainted estimate can be accepted.
        //
        // A jump is measured from the trend, not from the last reading: the
        // last good Γc extrapolated by its smoothed per-sample change. A
        // fast move makes Γc slew by more than `gamma_step_limit` per
        // sample for tens of samples (measured on the distributed beam at a
        // 1 rad step: 0.06 N m per sample against the default limit of
        // 0.032), but its change from one sample to the next is smooth; a
        // spike is not.
        //
        // The limit is relative to the innovation's own spread, measured
        // robustly: the larger of `gamma_step_limit` and SPIKE_SPREADS times
        // a running mean of |Γc − trend| whose every term is clipped at the
        // limit in force. Plain gauge noise is then never rejected (see
        // SPIKE_SPREADS). The test is armed after SPIKE_WARMUP
        // innovations, so noise larger than the floor is measured before it
        // is judged; should it grow later, the rejected readings still feed
        // the mean (see below) until the noise passes.
        //
        // Once the spread is learned (the first 1/SPIKE_RATE innovations)
        // the limit rises by at most SPIKE_GROWTH per sample (it falls
        // freely): a signal that grows faster (the oscillation of an
        // unstable loop, a gauge going bad) outruns it and is rejected, and
        // rejection that goes on is the controller's fault state.
        let floor = self.config.config().gamma_step_limit;
        let two = T::ONE + T::ONE;
        let cap = (1.0 / SPIKE_RATE) as u32;
        let scaled = T::from_f64(SPIKE_SPREADS) * self.spread;
        let mut limit = if scaled > floor { scaled } else { floor };
        if self.innovations >= cap {
            let most = self.limit * T::from_f64(1.0 + SPIKE_GROWTH);
            if limit > most {
                limit = most;
            }
        }
        self.limit = limit;
        let innovation = match self.last_good {
            Some((_, g)) => {
                // One sample held (a candidate) puts the trend two periods on.
                let steps = if self.candidate.is_some() {
                    two
                } else {
                    T::ONE
                };
                (gamma_c - (g + self.slope * steps)).abs()
            }
            None => T::NAN,
        };
        let armed = self.innovations >= SPIKE_WARMUP;
        let jump = floor > T::ZERO && armed && innovation > limit;
        if floor > T::ZERO && innovation.is_finite() {
            // Before the test is armed a term is clipped at SPIKE_SPREADS
            // times the limit: one spike among the first readings raises
            // the limit by a bounded amount, which the mean then dilutes.
            // A rejected reading counts as at most twice the spread, so the
            // spread grows by at most SPIKE_RATE per rejected sample: spikes,
            // however many, do not teach the test to accept them (a spike
            // clipped at the limit would add (SPIKE_SPREADS − 1)·SPIKE_RATE,
            // and at one spike in ten the limit would climb until they
            // passed).
            let clip = if !armed {
                T::from_f64(SPIKE_SPREADS) * limit
            } else if jump {
                two * self.spread
            } else {
                limit
            };
            let term = if innovation > clip { clip } else { innovation };
            if self.innovations < cap {
                self.innovations += 1;
            }
            // 1/k while learning, then SPIKE_RATE = 1/64 itself (exact in
            // both types: the same value the division would give, without a
            // division per sample).
            let weight = if self.innovations < cap {
                T::ONE / T::from_u32(self.innovations)
            } else {
                T::from_f64(SPIKE_RATE)
            };
            self.spread = self.spread + weight * (term - self.spread);
        }
        // A jump confirmed by the next sample is real, not a spike: a new
        // level (e.g. the end of a dropout: the next reading stays at the
        // candidate), accepted with the window restarted and blanked; or a
        // slew (it continues the line through the last good reading and the
        // candidate), accepted as it is.
        let (level, slew) = match (jump, self.candidate, self.last_good) {
            (true, Some(c), Some((_, g))) => (
                (gamma_c - c).abs() <= limit,
                (gamma_c - (c + (c - g))).abs() <= limit,
            ),
            _ => (false, false),
        };
        let confirmed = level || slew;
        let previous = self.candidate;
        self.candidate = if jump && !confirmed {
            Some(gamma_c)
        } else {
            None
        };
        // A new level is a fault (counted, the window blanked); a slew is not.
        let new_level = level && !slew;
        if new_level {
            self.faults = self.faults.saturating_add(1);
            self.blank = self.config.config().fault_blanking;
        }
        let spike = jump && !confirmed;
        let mut accepted = !new_level;
        let missing = !theta_m.is_finite() || !gamma_c.is_finite();
        if missing {
            // Held samples make the filters' input inconsistent with the
            // plant: the window restarts after the filters' transient. A
            // single rejected spike is not blanked: the filters see the held
            // previous reading instead, an error of one sample's change of
            // Γc (below the noise), and the window restarts at once.
            self.blank = self.config.config().fault_blanking;
        }
        if self.blank > 0 {
            self.blank -= 1;
            self.restart_window();
        }
        let (theta_m, gamma_c) = if missing || spike {
            self.faults = self.faults.saturating_add(1);
            self.restart_window();
            accepted = false;
            match self.last_good {
                Some(good) => good,
                None => return self.step(T::NAN, T::NAN, T::NAN, false),
            }
        } else {
            // The trend: a confirmed reading continues from the candidate
            // (the last good reading is older by a held sample).
            let from = match (confirmed, previous, self.last_good) {
                (true, Some(c), _) => Some(c),
                (_, _, Some((_, g))) => Some(g),
                _ => None,
            };
            if let Some(f) = from {
                let d = gamma_c - f;
                let s = (self.slope + d) / two;
                self.slope = if s.is_finite() { s } else { T::ZERO };
            }
            self.last_good = Some((theta_m, gamma_c));
            (theta_m, gamma_c)
        };
        if self.config.config().method == Method::Oe {
            // The bank's predictors model the arm from rest and never forget
            // (undamped modes): they must see every real θm. A rejected Γc
            // only skips the residual; a missing θm corrupts them for good
            // (until `reset`).
            if !raw_theta.is_finite() {
                self.bank_broken = true;
            }
            let th = if raw_theta.is_finite() {
                raw_theta
            } else {
                theta_m
            };
            let g = if missing || spike { T::NAN } else { gamma_c };
            let dd = crate::bank::second_difference(th, self.bank_theta);
            self.bank_theta = [th, self.bank_theta[0]];
            let decay = self.config.config().bank_observer;
            if decay > T::ZERO {
                self.filters.bank_observe(dd, g, decay);
            }
            return self.update_bank(k, dd, g, accepted);
        }
        let (n, d, z) = match self.config.config().method {
            Method::Iv => {
                let p = self.filters.update_paths(theta_m, gamma_c);
                (p[0] + p[1], p[2] + p[3], p[2])
            }
            _ => {
                let (n, d) = self.filters.update(theta_m, gamma_c);
                (n, d, d)
            }
        };
        // The outputs are enough: in Direct Form II transposed a non-finite
        // state reaches its section's output within two samples and survives
        // every later section and the sums, and while the outputs are still
        // finite they were computed from finite states (BENCHMARKS §1.3:
        // the full state scan cost 32–175 instructions per sample).
        if !n.is_finite() || !d.is_finite() {
            self.faults = self.faults.saturating_add(1);
            self.filters.reset();
            self.restart_window();
            return self.step(n, d, T::NAN, false);
        }
        let inst = match self.config.config().method {
            Method::Ratio => n / d,
            _ => {
                let lam = self.config.config().forgetting;
                self.s_nd = lam * self.s_nd + n * z;
                self.s_dd = lam * self.s_dd + d * z;
                if !self.s_nd.is_finite() || !self.s_dd.is_finite() {
                    self.s_nd = T::ZERO;
                    self.s_dd = T::ZERO;
                    T::NAN
                } else {
                    self.s_nd / self.s_dd
                }
            }
        };
        // Running mean of D̃² over about W samples: the excitation guard.
        // Only kept where the guard is on: with `min_excitation = 0` (every
        // shipped model) it cannot block (the mean is ≥ 0), and its division
        // and update were pure cost per sample (BENCHMARKS §1.3).
        if self.config.config().min_excitation > T::ZERO {
            let len = self.window.as_ref().len();
            let a = if len > 0 {
                T::ONE / T::from_u32(len as u32)
            } else {
                T::ONE
            };
            let e = self.excitation + a * (d * d - self.excitation);
            self.excitation = if e.is_finite() { e } else { T::ZERO };
        }
        // The correlation guard's sums (same forgetting as the estimate's).
        let lam = self.config.config().forgetting;
        self.c_nn = lam * self.c_nn + n * n;
        self.c_dd = lam * self.c_dd + d * d;
        self.c_nd = lam * self.c_nd + n * d;
        if !(self.c_nn.is_finite() && self.c_dd.is_finite() && self.c_nd.is_finite()) {
            self.c_nn = T::ZERO;
            self.c_dd = T::ZERO;
            self.c_nd = T::ZERO;
        }
        // ρ² as (ΣÑD̃/ΣÑ²)·(ΣÑD̃/ΣD̃²): each factor is bounded by Cauchy–
        // Schwarz, so nothing overflows that the sums did not; NaN (zero
        // sums) compares false.
        let correlated = self.config.config().min_correlation <= T::ZERO
            || (self.c_nd / self.c_nn) * (self.c_nd / self.c_dd)
                >= self.config.config().min_correlation;
        let mut step = self.finish(k, n, d, inst, correlated, accepted);
        if self.config.config().change_threshold <= T::ZERO {
            return step;
        }
        // The equation error of Eq. 5 at the identified payload (before the
        // correction: Ñ = m D̃ holds for the raw value).
        let residual = match self.status {
            Status::Converged { estimate, .. } if accepted => {
                let m = estimate + self.config.config().correction;
                Some((n - m * d, d))
            }
            _ => None,
        };
        self.watch(&mut step, residual);
        step
    }

    /// The change detection ([`crate::change`]) on one sample's residual
    /// and sensitivity at the identified payload; on a change, the
    /// estimator rearms itself.
    fn watch(&mut self, step: &mut Step<T>, residual: Option<(T, T)>) {
        let cfg = *self.config.config();
        if cfg.change_threshold <= T::ZERO {
            return;
        }
        let Status::Converged { estimate, .. } = self.status else {
            return;
        };
        if !self.watching {
            // Converged on this sample: the detector starts from here.
            self.watching = true;
            self.detector.reset();
            return;
        }
        let Some((r, s)) = residual else {
            return;
        };
        let c = self.detector.update(r, s, cfg.change_forgetting);
        step.change = c.statistic;
        step.change_delta = c.delta;
        if c.statistic >= cfg.change_threshold && c.delta.abs() >= cfg.change_min * estimate.abs() {
            self.rearm_for(Identification::ChangeDetected);
            step.status = self.status;
        }
    }

    /// The output-error path ([`Method::Oe`]): the bank's estimate, its
    /// information Σŝ² as the excitation, its R² = 1 − J/ΣΓc² as the
    /// correlation guard. `Step::n` is the cost J at the estimate and
    /// `Step::d` the information Σŝ² there.
    fn update_bank(&mut self, k: u32, theta_dd: T, gamma_c: T, accepted: bool) -> Step<T> {
        let lam = self.config.config().bank_forgetting;
        let detecting = self.config.config().change_threshold > T::ZERO;
        if gamma_c.is_finite() {
            let en = lam * self.c_nn + gamma_c * gamma_c;
            let lv = [
                lam * self.bank_level[0] + gamma_c,
                lam * self.bank_level[1] + T::ONE,
            ];
            // |ΣλᵏΓc| ≤ √(Σλᵏ·ΣλᵏΓc²): finite with the energy.
            (self.c_nn, self.bank_level) = if en.is_finite() {
                (en, lv)
            } else {
                (T::ZERO, [T::ZERO; 2])
            };
            if detecting {
                let se = lam * self.shadow_energy + gamma_c * gamma_c;
                let sw = lam * self.shadow_weight + T::ONE;
                let sl = lam * self.shadow_level + gamma_c;
                (self.shadow_energy, self.shadow_weight, self.shadow_level) =
                    if se.is_finite() && sw.is_finite() {
                        (se, sw, sl)
                    } else {
                        (T::ZERO, T::ZERO, T::ZERO)
                    };
            }
        }
        let offset = self.config.config().gauge_offset;
        let (energy, inv_weight) = centred(self.c_nn, self.bank_level, offset);
        let b = self
            .filters
            .bank_update(theta_dd, gamma_c, lam, energy, inv_weight, detecting);
        if !self.filters.bank_is_finite() {
            self.faults = self.faults.saturating_add(1);
            self.filters.reset();
            self.restart_window();
            return self.step(T::NAN, T::NAN, T::NAN, false);
        }
        let (n, d, inst, fit) = match b {
            Some(b) => (
                b.cost,
                b.information,
                b.estimate,
                T::ONE - b.cost / b.energy,
            ),
            None => (T::NAN, T::NAN, T::NAN, T::NAN),
        };
        self.excitation = if d.is_finite() { d } else { T::ZERO };
        let correlated = !self.bank_broken
            && (self.config.config().min_correlation <= T::ZERO
                || fit >= self.config.config().min_correlation);
        let running = matches!(self.status, Status::Running);
        let mut step = self.finish(k, n, d, inst, correlated, accepted);
        if let Some(b) = b {
            step.damping = b.damping;
            step.damping_information = b.damping_information;
            step.gauge_offset = b.offset;
            if running
                && matches!(self.status, Status::Converged { .. })
                && self.config.config().bank_observer > T::ZERO
            {
                // The observer follows the identified arm.
                self.filters.bank_observer_select(b.estimate, b.damping);
            }
        }
        if detecting {
            self.watch_bank(&mut step);
        }
        step
    }

    /// The change detection of `oe`: the bank's estimate from its shadow
    /// sums (the data since the move's start, [`Estimator::move_started`])
    /// against the payload in use. Both are the same estimator on the same kind of motion, so the
    /// model's own error on the arm (its bias) is common to both and
    /// cancels; the shadow's own variance σ² = (J/N_eff)/Σŝ² makes
    /// T = Δ̂²/σ² a χ²₁ statistic without a change. A change is declared
    /// when T ≥ `change_threshold`, |Δ̂| ≥ `change_min`·m̂ and the shadow's
    /// fit R² passes `min_correlation` (no decision on data without the
    /// payload in them); the new identification then adopts the shadow.
    fn watch_bank(&mut self, step: &mut Step<T>) {
        let cfg = *self.config.config();
        let Status::Converged { estimate, .. } = self.status else {
            return;
        };
        if !self.watching {
            self.watching = true;
            return;
        }
        let (energy, inv_weight) = centred(
            self.shadow_energy,
            [self.shadow_level, self.shadow_weight],
            cfg.gauge_offset,
        );
        let Some(e) = self.filters.bank_shadow_estimate(energy, inv_weight) else {
            return;
        };
        let fit = T::ONE - e.cost / e.energy;
        // No decision on the first `change_window` seconds of a move: the
        // shadow's estimate from a few samples of the reference step is
        // the model's error at its largest, not the payload (measured: every
        // false alarm on the distributed beam fell 40–70 ms into a move).
        // NaN-aware: a NaN fit or weight decides nothing.
        let enough = fit >= cfg.min_correlation && self.shadow_weight >= cfg.change_samples;
        if !enough {
            return;
        }
        let var = (e.cost / self.shadow_weight) / e.information;
        let delta = e.estimate - (estimate + cfg.correction);
        let t = (delta / var) * delta;
        if !(t.is_finite() && delta.is_finite()) {
            return;
        }
        step.change = t;
        step.change_delta = delta;
        if t >= cfg.change_threshold && delta.abs() >= cfg.change_min * estimate.abs() {
            self.rearm_adopting_shadow();
            step.status = self.status;
        }
    }

    /// The window, the stopping rule and the step, common to every method.
    fn finish(&mut self, k: u32, n: T, d: T, inst: T, correlated: bool, accepted: bool) -> Step<T> {
        let len = self.window.as_ref().len();
        if inst.is_finite() && len > 0 {
            let h = self.head % len;
            if let Some(slot) = self.window.as_mut().get_mut(h) {
                *slot = inst;
            }
            self.head = (h + 1) % len;
            self.filled = self.filled.saturating_add(1).min(len);
        }
        let (mean, std) = self.stats();
        // The ratio's estimate is the window mean (§4.1). The least-squares,
        // iv and oe values already average; their window mean would lag them
        // by half a window, so the latest value is reported.
        let est = match self.config.config().method {
            Method::Ratio => mean,
            _ => inst,
        } - self.config.config().correction;
        if let Status::Running = self.status
            && self.filled >= len
            && len > 0
            && std < self.config.config().sigma_limit
            && (self.config.config().relative_limit <= T::ZERO
                || std < self.config.config().relative_limit * est.abs())
            && self.excitation >= self.config.config().min_excitation
            && correlated
            && est.is_finite()
        {
            self.status = Status::Converged {
                sample: k,
                estimate: est,
            };
        }
        Step {
            n,
            d,
            instantaneous: inst,
            mean: mean - self.config.config().correction,
            estimate: est,
            std,
            accepted,
            status: self.status,
            damping: T::NAN,
            damping_information: T::ZERO,
            gauge_offset: T::NAN,
            change: T::ZERO,
            change_delta: T::ZERO,
            rearm: None,
        }
    }

    fn step(&self, n: T, d: T, inst: T, accepted: bool) -> Step<T> {
        let (mean, std) = self.stats();
        let mean = mean - self.config.config().correction;
        Step {
            n,
            d,
            instantaneous: inst,
            mean,
            estimate: match self.status {
                Status::Converged { estimate, .. } => estimate,
                Status::Running => mean,
            },
            std,
            accepted,
            status: self.status,
            damping: T::NAN,
            damping_information: T::ZERO,
            gauge_offset: T::NAN,
            change: T::ZERO,
            change_delta: T::ZERO,
            rearm: None,
        }
    }

    /// The filters (for inspection).
    pub fn filters(&self) -> &F {
        &self.filters
    }
}

/// ΣλᵏΓc² and the gauge offset's 1/W as the bank's estimate takes them
/// ([`crate::bank::estimate`]): with the offset estimated, the energy about
/// the mean, Σλᵏ(Γc − Γ̄c)² = E − M²/W (`level` = [M, W] = [ΣλᵏΓc, Σλᵏ]),
/// so that the fit's R² compares the bank with a constant; else as is.
fn centred<T: Real>(energy: T, level: [T; 2], offset: bool) -> (T, T) {
    if !offset {
        return (energy, T::ZERO);
    }
    let inv = crate::bank::inverse_weight(level[1]);
    (energy - level[0] * (level[0] * inv), inv)
}
