//! The hand-written single-mass estimator: reference (b) of the benchmarks.
//!
//! "The least code that computes the same thing" as
//! `runtime::models::lab_arm::{f32,f64}::estimator()` for the `lab_arm`
//! model file (n = 1, stable form, Tustin, instrumental variables, window
//! 40): what an engineer would write by hand for that one arm, knowing its
//! structure.
//!
//! - The three non-empty paths are the generated ones, Direct Form II
//!   transposed (sharing the common denominator A(z) between paths would
//!   need Direct Form II, whose internal state has a DC gain of
//!   1/A(1) ≈ 2550 and loses ~3 decimal digits in f32 before the second
//!   difference: not the same thing). For n = 1 their numerators are
//!   k_n(1 + z⁻¹)² (n_Γ) and k(1 − z⁻¹)² (d_θ, d_Γ), so b1 = ±2·b0 is one
//!   addition and b2 = b0 is reused: 2 products per section instead of 5.
//! - The settings are compile-time constants (IV, the file's beam-mass
//!   correction, no
//!   excitation guard: `min_excitation = 0` makes it vacuous; the
//!   correlation guard `min_correlation = 0.9` is not, and is kept); window
//!   indices are bytes.
//! - θm is taken relative to its first reading, as the runtime does.
//! - Everything else is the runtime's: the same fault handling (Γc spike
//!   rejection, held missing readings, blanking), the same state finiteness
//!   guards, the same forgetting sums ΣÑz/ΣD̃z with z = d_θ·θm, the same
//!   window of 40 with the same two-pass mean/std ([`TwoPass`]), the same
//!   stopping rule, the same [`runtime::Step`] out.
//!
//! The results agree with the generated estimator to rounding (b1 = 2·b0 is
//! not bit-identical to the rounded b1); `tests` in this crate check it, and
//! that the coefficient structure assumed here still holds for
//! `models/lab_arm.toml`.
//!
//! [`Fixed`] is the proposed O(1) window statistic (see BENCHMARKS.md):
//! exact fixed-point running sums, no drift, constant cost.

use runtime::models::lab_arm;
use runtime::real::Real;
use runtime::{Status, Step};

/// Window length of `lab_arm` (the paper's 40).
pub const W: usize = lab_arm::WINDOW;

/// The lab arm's constants in one float type.
pub trait SingleMass: Real {
    /// b0 of n_Γ (its numerator is k_n (1 + z⁻¹)²).
    const KN: Self;
    /// b0 of d_θ (numerator k_d (1 − z⁻¹)²).
    const KD: Self;
    /// b0 of d_Γ (numerator k_g (1 − z⁻¹)², k_g = −k_d/c).
    const KG: Self;
    /// a1 of the common denominator.
    const A1: Self;
    /// a2 of the common denominator.
    const A2: Self;
    /// Forgetting factor.
    const LAMBDA: Self;
    /// σ_m, kg.
    const SIGMA: Self;
    /// Relative limit.
    const REL: Self;
    /// Initial window content, kg.
    const INIT: Self;
    /// Largest plausible Γc step, N m (spike rejection).
    const GAMMA_STEP: Self;
    /// Samples of blanking after a fault.
    const BLANKING: u32;
    /// The correlation guard's threshold on ρ² of Ñ and D̃.
    const MIN_CORR: Self;
    /// The beam-mass correction subtracted from the estimate, kg.
    const CORR: Self;
}

macro_rules! single_mass {
    ($t:ident) => {
        impl SingleMass for $t {
            const KN: $t = lab_arm::$t::N_GAMMA[0][0];
            const KD: $t = lab_arm::$t::D_THETA[0][0];
            const KG: $t = lab_arm::$t::D_GAMMA[0][0];
            const A1: $t = lab_arm::$t::N_GAMMA[0][3];
            const A2: $t = lab_arm::$t::N_GAMMA[0][4];
            const LAMBDA: $t = lab_arm::$t::CONFIG.forgetting;
            const SIGMA: $t = lab_arm::$t::CONFIG.sigma_limit;
            const REL: $t = lab_arm::$t::CONFIG.relative_limit;
            const INIT: $t = lab_arm::$t::CONFIG.initial;
            const GAMMA_STEP: $t = lab_arm::$t::CONFIG.gamma_step_limit;
            const BLANKING: u32 = lab_arm::$t::CONFIG.fault_blanking;
            const MIN_CORR: $t = lab_arm::$t::CONFIG.min_correlation;
            const CORR: $t = lab_arm::$t::CONFIG.correction;
        }
    };
}
single_mass!(f32);
single_mass!(f64);

/// How the window's mean and standard deviation are kept.
pub trait WindowStats<T>: Copy {
    /// For a window full of `init`.
    fn new(init: T) -> Self;
    /// `old` leaves slot `slot`, `new` enters it (the window already holds `new`).
    fn replace(&mut self, old: T, new: T);
    /// (mean, sample std) of `window`.
    fn stats(&self, window: &[T; W]) -> (T, T);
}

/// The runtime's rule: two passes over the window every sample.
#[derive(Clone, Copy, Debug)]
pub struct TwoPass;

impl<T: Real> WindowStats<T> for TwoPass {
    #[inline(always)]
    fn new(_: T) -> Self {
        TwoPass
    }
    #[inline(always)]
    fn replace(&mut self, _: T, _: T) {}
    #[inline(always)]
    fn stats(&self, w: &[T; W]) -> (T, T) {
        let mut sum = T::ZERO;
        for v in w {
            sum = sum + *v;
        }
        let mean = sum / T::from_u32(W as u32);
        let mut ss = T::ZERO;
        for v in w {
            let d = *v - mean;
            ss = ss + d * d;
        }
        (mean, (ss / T::from_u32(W as u32 - 1)).sqrt())
    }
}

/// Exact running sums in fixed point: each estimate is rounded to a multiple
/// of 2⁻²⁴ kg (6e−8 kg, far below any σ_m) and clamped to ±2²⁷ kg; Σq and
/// Σq² are integers, so adding the new value and removing the old one is
/// exact and never drifts, and the variance (W Σq² − (Σq)²)/(W(W−1)) is
/// computed exactly before one rounding. A value that had to be clamped
/// blocks convergence while it is in the window. O(1) and the same work on
/// every sample; 2 × (1 conversion, 1 square) + a few integer additions.
#[derive(Clone, Copy, Debug)]
pub struct Fixed {
    s1: i64,
    s2: i128,
    clamped: u32,
}

const FRAC: i32 = 24;
const LIMIT: f64 = (1u64 << 27) as f64;

#[inline(always)]
fn quantize<T: Real>(v: T) -> (i64, bool) {
    let x = v.to_f64();
    let c = x.abs() >= LIMIT;
    let x = if c { LIMIT.copysign(x) } else { x };
    // Round half away from zero: one add and one truncating conversion. The
    // window never holds a non-finite value; the rounding only has to be
    // the same function of the stored value at entry and at exit.
    let y = x * (1u64 << FRAC) as f64;
    ((y + 0.5f64.copysign(y)) as i64, c)
}

/// i128 → f64 without the runtime's `__floattidf` (the value is ≥ 0 and < 2⁹⁶).
#[inline(always)]
fn wide_to_f64(v: i128) -> f64 {
    let hi = (v >> 48) as i64;
    let lo = (v & ((1i128 << 48) - 1)) as i64;
    hi as f64 * (1u64 << 48) as f64 + lo as f64
}

impl<T: Real> WindowStats<T> for Fixed {
    fn new(init: T) -> Self {
        let (q, c) = quantize(init);
        Fixed {
            s1: q * W as i64,
            s2: (q as i128 * q as i128) * W as i128,
            clamped: if c { W as u32 } else { 0 },
        }
    }
    #[inline(always)]
    fn replace(&mut self, old: T, new: T) {
        let (qo, co) = quantize(old);
        let (qn, cn) = quantize(new);
        self.s1 += qn - qo;
        self.s2 += qn as i128 * qn as i128 - qo as i128 * qo as i128;
        self.clamped = self.clamped + cn as u32 - co as u32;
    }
    #[inline(always)]
    fn stats(&self, _: &[T; W]) -> (T, T) {
        let scale = (1u64 << FRAC) as f64;
        let w = W as i128;
        let mean = self.s1 as f64 * (1.0 / (W as f64 * scale));
        let num = w * self.s2 - self.s1 as i128 * self.s1 as i128;
        let var = wide_to_f64(num) * (1.0 / ((w * (w - 1)) as f64 * scale * scale));
        let std = if self.clamped > 0 {
            f64::INFINITY
        } else {
            var.sqrt()
        };
        (T::from_f64(mean), T::from_f64(std))
    }
}

/// The hand-written single-mass estimator, window statistic `S`.
#[derive(Clone, Copy, Debug)]
pub struct HandSingle<T, S> {
    sn: [T; 2],
    sz: [T; 2],
    sd: [T; 2],
    s_nd: T,
    s_dd: T,
    c_nn: T,
    c_dd: T,
    c_nd: T,
    theta_zero: Option<T>,
    window: [T; W],
    head: u8,
    filled: u8,
    samples: u32,
    faults: u32,
    blank: u32,
    last_good: Option<(T, T)>,
    candidate: Option<T>,
    status: Status<T>,
    stats: S,
}

/// With the runtime's two-pass statistic.
pub type Hand<T> = HandSingle<T, TwoPass>;
/// With the proposed O(1) fixed-point statistic.
pub type HandFixed<T> = HandSingle<T, Fixed>;

impl<T: SingleMass, S: WindowStats<T>> Default for HandSingle<T, S> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: SingleMass, S: WindowStats<T>> HandSingle<T, S> {
    /// A fresh estimator.
    pub fn new() -> Self {
        Self {
            sn: [T::ZERO; 2],
            sz: [T::ZERO; 2],
            sd: [T::ZERO; 2],
            s_nd: T::ZERO,
            s_dd: T::ZERO,
            c_nn: T::ZERO,
            c_dd: T::ZERO,
            c_nd: T::ZERO,
            theta_zero: None,
            window: [T::INIT; W],
            head: 0,
            filled: 0,
            samples: 0,
            faults: 0,
            blank: 0,
            last_good: None,
            candidate: None,
            status: Status::Running,
            stats: S::new(T::INIT),
        }
    }

    fn restart(&mut self) {
        self.sn = [T::ZERO; 2];
        self.sz = [T::ZERO; 2];
        self.sd = [T::ZERO; 2];
        self.restart_window();
    }

    fn restart_window(&mut self) {
        self.s_nd = T::ZERO;
        self.s_dd = T::ZERO;
        self.c_nn = T::ZERO;
        self.c_dd = T::ZERO;
        self.c_nd = T::ZERO;
        self.window = [T::INIT; W];
        self.head = 0;
        self.filled = 0;
        self.stats = S::new(T::INIT);
    }

    #[cold]
    fn rejected(&self, n: T, d: T) -> Step<T> {
        let (mean, std) = self.stats.stats(&self.window);
        let mean = mean - T::CORR;
        Step {
            n,
            d,
            instantaneous: T::NAN,
            mean,
            estimate: match self.status {
                Status::Converged { estimate, .. } => estimate,
                Status::Running => mean,
            },
            std,
            accepted: false,
            status: self.status,
            damping: T::NAN,
            damping_information: T::ZERO,
            gauge_offset: T::NAN,
            change: T::ZERO,
            change_delta: T::ZERO,
            rearm: None,
        }
    }

    /// One sample: θm (rad), Γc (N·m).
    #[inline]
    pub fn update(&mut self, theta_m: T, gamma_c: T) -> Step<T> {
        let k = self.samples;
        self.samples = k.saturating_add(1);
        // θm relative to its first reading (the runtime's encoder tare).
        if self.theta_zero.is_none() && theta_m.is_finite() && gamma_c.is_finite() {
            self.theta_zero = Some(theta_m);
        }
        let theta_m = match self.theta_zero {
            Some(z) => theta_m - z,
            None => theta_m,
        };
        // The runtime's fault handling (spikes, missing readings, blanking).
        let jump = self
            .last_good
            .is_some_and(|(_, g)| (gamma_c - g).abs() > T::GAMMA_STEP);
        let confirmed = jump
            && self
                .candidate
                .is_some_and(|c| (gamma_c - c).abs() <= T::GAMMA_STEP);
        self.candidate = if jump && !confirmed {
            Some(gamma_c)
        } else {
            None
        };
        if confirmed {
            self.faults = self.faults.saturating_add(1);
            self.blank = T::BLANKING;
        }
        let spike = jump && !confirmed;
        let mut accepted = !confirmed;
        let missing = !(theta_m.is_finite() && gamma_c.is_finite());
        if missing {
            self.blank = T::BLANKING;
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
                None => return self.rejected(T::NAN, T::NAN),
            }
        } else {
            self.last_good = Some((theta_m, gamma_c));
            (theta_m, gamma_c)
        };
        // Ñ = k_n (1 + z⁻¹)²/A(z) Γc
        let x = T::KN * gamma_c;
        let n = x + self.sn[0];
        self.sn[0] = (x + x) - T::A1 * n + self.sn[1];
        self.sn[1] = x - T::A2 * n;
        // z = d_θ θm = k_d (1 − z⁻¹)²/A(z) θm, the instrument
        let x = T::KD * theta_m;
        let z = x + self.sz[0];
        self.sz[0] = self.sz[1] - (x + x) - T::A1 * z;
        self.sz[1] = x - T::A2 * z;
        // d_Γ Γc = k_g (1 − z⁻¹)²/A(z) Γc; D̃ = z + d_Γ Γc
        let x = T::KG * gamma_c;
        let g = x + self.sd[0];
        self.sd[0] = self.sd[1] - (x + x) - T::A1 * g;
        self.sd[1] = x - T::A2 * g;
        let d = z + g;
        // As the runtime: the outputs carry any non-finite state within
        // two samples (Direct Form II transposed).
        if !(n.is_finite() && d.is_finite()) {
            self.faults = self.faults.saturating_add(1);
            self.restart();
            return self.rejected(n, d);
        }
        self.s_nd = T::LAMBDA * self.s_nd + n * z;
        self.s_dd = T::LAMBDA * self.s_dd + d * z;
        let inst = if self.s_nd.is_finite() && self.s_dd.is_finite() {
            self.s_nd / self.s_dd
        } else {
            self.s_nd = T::ZERO;
            self.s_dd = T::ZERO;
            T::NAN
        };
        // The correlation guard (the runtime's `min_correlation`).
        self.c_nn = T::LAMBDA * self.c_nn + n * n;
        self.c_dd = T::LAMBDA * self.c_dd + d * d;
        self.c_nd = T::LAMBDA * self.c_nd + n * d;
        if !(self.c_nn.is_finite() && self.c_dd.is_finite() && self.c_nd.is_finite()) {
            self.c_nn = T::ZERO;
            self.c_dd = T::ZERO;
            self.c_nd = T::ZERO;
        }
        let correlated = (self.c_nd / self.c_nn) * (self.c_nd / self.c_dd) >= T::MIN_CORR;
        if inst.is_finite() {
            let h = self.head as usize % W;
            let old = self.window[h];
            self.window[h] = inst;
            self.stats.replace(old, inst);
            self.head = ((h + 1) % W) as u8;
            self.filled = (self.filled + 1).min(W as u8);
        }
        let (mean, std) = self.stats.stats(&self.window);
        let est = inst - T::CORR;
        if let Status::Running = self.status
            && self.filled as usize >= W
            && std < T::SIGMA
            && std < T::REL * est.abs()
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
            mean: mean - T::CORR,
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

    /// The status.
    pub fn status(&self) -> Status<T> {
        self.status
    }
}
