//! The adaptive PD outer loop of §4.4 (Fig. 10, Table 7): gain design per
//! payload, exact closed-loop verification and gain scheduling.
//!
//! # The loop (Fig. 10)
//!
//! The outer loop commands the motor-angle reference
//!
//! ```text
//! θm_ref = θt_ref + Kp·(θt_ref − θ̂t) − Kv·dθ̂t/dt,     θ̂t = θm − Γc/c   (Eq. 41)
//! ```
//!
//! around the plant of §4.4:
//!
//! - the motor under its inner PD loop, `M(s) = θm/θm_ref = 1/(1 + αs)²`
//!   (Eq. 39), i.e. `α²θ̈m + 2αθ̇m + θm = θm_ref`, with `α` the motor time
//!   constant (0.02 s in the paper);
//! - a massless beam of stiffness `c = 3EI/l` carrying a point payload `m` at
//!   its tip, `θ̈t = ω²(θm − θt)` with `ω² = c/(m l²)`, whose coupling torque
//!   is `Γc = c(θm − θt)` (Eqs. 25–26). For this plant Eq. (41) is exact:
//!   `θ̂t = θt` and `dθ̂t/dt = θ̇t`.
//!
//! # Design rule ([`design`])
//!
//! Approximating `(1 + αs)²` by `(1 + 2αs)`, the closed loop has the
//! characteristic polynomial
//!
//! ```text
//! 2α s³ + s² + ω²(2α + Kv) s + ω²(1 + Kp).
//! ```
//!
//! A double real pole at `−p`, `p = 4/ts` (ζ = 1: no overshoot) and, because
//! the `s²` coefficient is fixed at `1/(2α)` once normalised, a third pole at
//! `−q`, `q = 1/(2α) − 2p = 1/(2α) − 8/ts`. Matching
//! `(s + p)²(s + q) = s³ + (2p + q)s² + (p² + 2pq)s + p²q` gives, in closed
//! form,
//!
//! ```text
//! Kv = 2α(p² + 2pq)/ω² − 2α,        Kp = 2α p² q/ω² − 1.
//! ```
//!
//! At 60.82 g (`l = 0.7` m, `α = 0.02` s, `ts = 1` s) this gives
//! `Kp = −0.79633`, `Kv = 0.07382` with `c = 3EI/l = 1.59197` N·m
//! (E = 123 GPa, I = 3.02e−12 m⁴) and `Kp = −0.79616`, `Kv = 0.07391` with
//! Table 1's `c = 1.5907` N·m; Table 7 lists `−0.7963`, `0.07447`. `3EI/l`
//! reproduces Table 7's Kp to all four digits; neither reproduces its Kv
//! (−0.9 % / −0.8 %). No stiffness or mass can: the rule fixes
//! `(2α + Kv)/(1 + Kp) = (p² + 2pq)/(p²q) = 0.5588` for any `c` and `m`,
//! while Table 7's nominal row has 0.5620.
//!
//! # Exact verification ([`simulate_step`], [`closed_loop_poles`])
//!
//! The verification does not use the approximation: it closes the PD loop in
//! continuous time around the full 4th-order plant, state
//! `x = [θm, θ̇m, θt, θ̇t]`. Because `dθ̂t/dt = θ̇t` is a state, the command
//! `θm_ref = (1 + Kp)·r − Kp·θt − Kv·θ̇t` is a static function of the state
//! and the reference `r = θt_ref`, and substituting it into the motor
//! equation gives
//!
//! ```text
//! θ̈m = [(1 + Kp) r − θm − 2α θ̇m − Kp θt − Kv θ̇t] / α²,
//! θ̈t = ω² (θm − θt).
//! ```
//!
//! The closed-loop characteristic polynomial is
//! `(1 + αs)²(s² + ω²) + ω²(Kp + Kv s)`. A step in `r` is propagated exactly
//! (zero-order hold on a constant input is exact) with the matrix exponential
//! of the augmented matrix `[[A, B r], [0, 0]]·T`.
//!
//! # Measured (c = 1.5920, l = 0.7, α = 0.02, ts = 1, T = 1 ms)
//!
//! Each payload of the paper with its own gains: overshoot ≤ 0.01 % (9e−3 %
//! at 21.34 g, whose slow pair is −3.51 ± 1.19j; < 1e−4 % for the others),
//! 2 % settling 1.46–1.52 s, 5 % settling 1.22–1.25 s. The ts = 1 s
//! of the specification is met only in the sense of the `4/σ` rule of thumb,
//! which is for ζ < 1: a critically damped double pole at `−4/ts` by itself
//! needs `5.83/4·ts = 1.46·ts` to enter a 2 % band (`(1 + pt)e^{−pt} = 0.02`).
//! [`gain_table`] therefore checks the design against what its own pole
//! placement promises — 2 % settling within 1.6·ts (the ideal 1.46·ts plus
//! ≈ 10 % for the third pole and the motor-loop approximation) and overshoot
//! ≤ 0.5 % — not against ts itself, which no row meets.
//!
//! With the nominal (60.82 g) gains the overshoot is 0 / 0 / 4.0 / 11.4 /
//! 17.4 % for 21.34 / 60.82 / 99.82 / 150.23 / 199.92 g (paper, Fig. 11:
//! 14 % at 200 g), and 21.34 g settles later than nominal (2 % at 2.00 s vs
//! 1.50 s), as the paper says; 199.92 g is not inside 2 % by 4 s.

use std::fmt;

use nalgebra::{Complex, SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// Outer-loop PD gains of Fig. 10: `θm_ref = θt_ref + Kp·e − Kv·dθ̂t/dt`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    /// Proportional gain on `e = θt_ref − θ̂t` (dimensionless).
    pub kp: f64,
    /// Derivative gain on `dθ̂t/dt` (s).
    pub kv: f64,
}

/// Why a gain design or a gain table could not be produced.
#[derive(Clone, Debug, PartialEq)]
pub enum GainError {
    /// An input that must be finite and positive is not.
    InvalidInput {
        /// The parameter, e.g. `payload`.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// `1/(2α) ≤ 8/ts`: the third pole `−(1/(2α) − 8/ts)` of the design rule
    /// is not in the open left half plane; the settling time is too short for
    /// the motor loop.
    ThirdPoleNotStable {
        /// Motor time constant α (s).
        alpha: f64,
        /// Requested settling time ts (s).
        settling_time: f64,
        /// The third pole, `−(1/(2α) − 8/ts)` (1/s), ≥ 0.
        pole: f64,
    },
    /// The exact closed loop of a designed row fails the spec check of
    /// [`gain_table`].
    RowFailsSpec {
        /// Payload of the row (kg).
        payload: f64,
        /// The gains designed for it.
        gains: Gains,
        /// Measured overshoot (%).
        overshoot_pct: f64,
        /// Measured 2 % settling time (s), `None` if it never settled.
        settling_s: Option<f64>,
        /// Allowed overshoot (%).
        max_overshoot_pct: f64,
        /// Allowed 2 % settling time (s).
        max_settling_s: f64,
    },
}

impl fmt::Display for GainError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GainError::InvalidInput { name, value } => {
                write!(f, "`{name}` must be finite and positive, got {value}")
            }
            GainError::ThirdPoleNotStable {
                alpha,
                settling_time,
                pole,
            } => write!(
                f,
                "settling time ts = {settling_time} s is too short for the motor time constant \
                 α = {alpha} s: the design's third pole −(1/(2α) − 8/ts) = {pole:.6} is not in the \
                 left half plane (need ts > 16α = {} s)",
                16.0 * alpha
            ),
            GainError::RowFailsSpec {
                payload,
                gains,
                overshoot_pct,
                settling_s,
                max_overshoot_pct,
                max_settling_s,
            } => {
                write!(
                    f,
                    "payload {payload} kg (Kp = {}, Kv = {}): overshoot {overshoot_pct:.3} % \
                     (allowed {max_overshoot_pct} %), 2 % settling ",
                    gains.kp, gains.kv
                )?;
                match settling_s {
                    Some(ts) => write!(f, "{ts:.3} s")?,
                    None => write!(f, "never reached")?,
                }
                write!(f, " (allowed {max_settling_s:.3} s)")
            }
        }
    }
}

impl std::error::Error for GainError {}

fn check_positive(name: &'static str, value: f64) -> Result<(), GainError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(GainError::InvalidInput { name, value })
    }
}

/// Designs the outer-loop PD gains for one payload by the rule of the module
/// documentation: the 3rd-order approximation (`(1 + αs)² ≈ 1 + 2αs` in
/// Eq. 39) with a double pole at `−4/ts` and the third pole at
/// `−(1/(2α) − 8/ts)`:
/// `Kv = 2α(p² + 2pq)/ω² − 2α`, `Kp = 2α p² q/ω² − 1`, `p = 4/ts`,
/// `q = 1/(2α) − 8/ts`, `ω² = c/(m l²)`.
///
/// `c` beam stiffness (N·m/rad), `length` beam length (m), `payload` tip mass
/// (kg), `alpha` motor time constant (s), `settling_time` ts (s).
///
/// Kv is negative for payloads lighter than `c/((p² + 2pq) l²)` (21.4 g for
/// the paper's rig, so ≈ −6e−5 at 21.34 g); it is returned as designed.
///
/// # Errors
///
/// [`GainError::InvalidInput`] if any input is non-finite or ≤ 0;
/// [`GainError::ThirdPoleNotStable`] if `1/(2α) ≤ 8/ts`.
pub fn design(
    c: f64,
    length: f64,
    payload: f64,
    alpha: f64,
    settling_time: f64,
) -> Result<Gains, GainError> {
    check_positive("c", c)?;
    check_positive("length", length)?;
    check_positive("payload", payload)?;
    check_positive("alpha", alpha)?;
    check_positive("settling_time", settling_time)?;
    let p = 4.0 / settling_time;
    let q = 1.0 / (2.0 * alpha) - 2.0 * p;
    if q <= 0.0 || q.is_nan() {
        return Err(GainError::ThirdPoleNotStable {
            alpha,
            settling_time,
            pole: -q,
        });
    }
    let w2 = c / (payload * length * length);
    let two_alpha = 2.0 * alpha;
    let kv = two_alpha * (p * p + 2.0 * p * q) / w2 - two_alpha;
    let kp = two_alpha * p * p * q / w2 - 1.0;
    for (name, value) in [("c / (payload·length²)", w2), ("Kp", kp), ("Kv", kv)] {
        if !value.is_finite() {
            return Err(GainError::InvalidInput { name, value });
        }
    }
    Ok(Gains { kp, kv })
}

/// A step response of the exact closed loop, sampled every `period`.
#[derive(Clone, Debug, PartialEq)]
pub struct StepResponse {
    /// Sample times `k·T` (s), from 0.
    pub t: Vec<f64>,
    /// Tip angle θt (= θ̂t for this plant) at each sample (rad).
    pub theta_t: Vec<f64>,
    /// Outer-loop command θm_ref at each sample (rad).
    pub theta_m_ref: Vec<f64>,
    /// `100·max(0, max_k θt[k]/angle − 1)`, sampled (%).
    pub overshoot_pct: f64,
    /// 2 % settling time: the time of the last sample with
    /// `|θt − angle| > 0.02·|angle|` (accurate to one period); `None` if the
    /// last sample is still outside the band (not settled within `duration`).
    pub settling_s: Option<f64>,
    /// As `settling_s` for a 5 % band.
    pub settling5_s: Option<f64>,
}

impl StepResponse {
    fn empty() -> Self {
        Self {
            t: Vec::new(),
            theta_t: Vec::new(),
            theta_m_ref: Vec::new(),
            overshoot_pct: f64::NAN,
            settling_s: None,
            settling5_s: None,
        }
    }
}

/// Exact closed-loop state matrix (state `[θm, θ̇m, θt, θ̇t]`) and the input
/// column for `r = θt_ref`, or `None` for invalid inputs.
fn closed_loop(
    c: f64,
    length: f64,
    payload: f64,
    alpha: f64,
    gains: Gains,
) -> Option<(SMatrix<f64, 4, 4>, SVector<f64, 4>)> {
    let positive = [c, length, payload, alpha]
        .iter()
        .all(|v| v.is_finite() && *v > 0.0);
    if !positive || !gains.kp.is_finite() || !gains.kv.is_finite() {
        return None;
    }
    let w2 = c / (payload * length * length);
    let a2 = alpha * alpha;
    #[rustfmt::skip]
    let a = SMatrix::<f64, 4, 4>::new(
        0.0,       1.0,                0.0,              0.0,
        -1.0 / a2, -2.0 * alpha / a2,  -gains.kp / a2,   -gains.kv / a2,
        0.0,       0.0,                0.0,              1.0,
        w2,        0.0,                -w2,              0.0,
    );
    let b = SVector::<f64, 4>::new(0.0, (1.0 + gains.kp) / a2, 0.0, 0.0);
    if a.iter().chain(b.iter()).all(|v| v.is_finite()) {
        Some((a, b))
    } else {
        None
    }
}

/// Eigenvalues of the exact 4×4 closed-loop matrix (see the module
/// documentation), sorted by real part then imaginary part; they are the
/// roots of `(1 + αs)²(s² + ω²) + ω²(Kp + Kv s)`. Empty for non-finite or
/// non-positive `c`, `length`, `payload`, `alpha` or non-finite gains.
pub fn closed_loop_poles(
    c: f64,
    length: f64,
    payload: f64,
    alpha: f64,
    gains: Gains,
) -> Vec<Complex<f64>> {
    let Some((a, _)) = closed_loop(c, length, payload, alpha, gains) else {
        return Vec::new();
    };
    let a = nalgebra::DMatrix::from_fn(4, 4, |i, j| a[(i, j)]);
    let mut poles: Vec<Complex<f64>> = crate::roots::general_eigenvalues(&a);
    poles.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
    poles
}

fn settling(t: &[f64], y: &[f64], target: f64, band: f64) -> Option<f64> {
    let tol = band * target.abs();
    match y.iter().rposition(|v| (v - target).abs() > tol) {
        None => Some(0.0),
        Some(k) if k + 1 == y.len() => None,
        Some(k) => Some(t[k]),
    }
}

/// Step response of the exact continuous 4th-order closed loop (module
/// documentation) to `θt_ref = angle` (rad) applied at t = 0 from rest,
/// sampled exactly every `period` (s) by the matrix exponential for
/// `duration` (s): samples at `k·period`, `k = 0..=⌊duration/period⌋`.
///
/// With `angle = 0` the response is identically zero, overshoot 0 and both
/// settling times `Some(0.0)`. Invalid inputs (non-finite or non-positive
/// `c`, `length`, `payload`, `alpha`, `period`; non-finite gains or `angle`;
/// non-finite or negative `duration`) give an empty response with
/// `overshoot_pct = NaN` and no settling times; this function does not panic.
#[allow(clippy::too_many_arguments)]
pub fn simulate_step(
    c: f64,
    length: f64,
    payload: f64,
    alpha: f64,
    gains: Gains,
    angle: f64,
    duration: f64,
    period: f64,
) -> StepResponse {
    let Some((a, b)) = closed_loop(c, length, payload, alpha, gains) else {
        return StepResponse::empty();
    };
    if !(angle.is_finite()
        && duration.is_finite()
        && duration >= 0.0
        && period.is_finite()
        && period > 0.0)
    {
        return StepResponse::empty();
    }
    let steps = (duration / period * (1.0 + 1e-12)).floor();
    if !steps.is_finite() || steps > (usize::MAX / 2) as f64 {
        return StepResponse::empty();
    }
    let steps = steps as usize;

    // Exact discretisation of ẋ = A x + b r with r constant:
    // exp([[A, b r], [0, 0]]·T) = [[Φ, Γ r], [0, 1]].
    let mut aug = SMatrix::<f64, 5, 5>::zeros();
    aug.fixed_view_mut::<4, 4>(0, 0).copy_from(&a);
    aug.fixed_view_mut::<4, 1>(0, 4).copy_from(&(b * angle));
    let e = (aug * period).exp();
    let phi: SMatrix<f64, 4, 4> = e.fixed_view::<4, 4>(0, 0).into_owned();
    let gamma: SVector<f64, 4> = e.fixed_view::<4, 1>(0, 4).into_owned();

    let command =
        |x: &SVector<f64, 4>| (1.0 + gains.kp) * angle - gains.kp * x[2] - gains.kv * x[3];
    let mut x = SVector::<f64, 4>::zeros();
    let mut t = Vec::with_capacity(steps + 1);
    let mut theta_t = Vec::with_capacity(steps + 1);
    let mut theta_m_ref = Vec::with_capacity(steps + 1);
    for k in 0..=steps {
        t.push(k as f64 * period);
        theta_t.push(x[2]);
        theta_m_ref.push(command(&x));
        x = phi * x + gamma;
    }

    if angle == 0.0 {
        return StepResponse {
            t,
            theta_t,
            theta_m_ref,
            overshoot_pct: 0.0,
            settling_s: Some(0.0),
            settling5_s: Some(0.0),
        };
    }
    let peak = theta_t
        .iter()
        .map(|v| v / angle)
        .fold(f64::NEG_INFINITY, f64::max);
    let overshoot_pct = (100.0 * (peak - 1.0)).max(0.0);
    let settling_s = settling(&t, &theta_t, angle, 0.02);
    let settling5_s = settling(&t, &theta_t, angle, 0.05);
    StepResponse {
        t,
        theta_t,
        theta_m_ref,
        overshoot_pct,
        settling_s,
        settling5_s,
    }
}

/// One row of the gain schedule (Table 7), with its verification.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GainRow {
    /// Payload (kg).
    pub payload: f64,
    /// Gains designed for it by [`design`].
    pub gains: Gains,
    /// Overshoot of the exact closed loop for a step (%).
    pub overshoot_pct: f64,
    /// 2 % settling time of the exact closed loop (s).
    pub settling_s: Option<f64>,
}

/// Largest overshoot [`gain_table`] accepts (%).
pub const MAX_OVERSHOOT_PCT: f64 = 0.5;

/// [`gain_table`] accepts a 2 % settling time up to this multiple of ts.
pub const MAX_SETTLING_FACTOR: f64 = 1.6;

/// Designs a gain schedule (Table 7): one [`design`] per payload (kg), in the
/// given order, each verified on the exact 4th-order closed loop by
/// [`simulate_step`] (unit step, duration 4·ts, period T = ts/1000, i.e.
/// 1 ms for ts = 1 s).
///
/// Spec check: a row passes if its overshoot is at most
/// [`MAX_OVERSHOOT_PCT`] = 0.5 % and its 2 % settling time is at most
/// [`MAX_SETTLING_FACTOR`]·ts = 1.6·ts. A critically damped double pole at
/// `−4/ts` alone needs 1.46·ts to enter the 2 % band, so this is the design's
/// own promise with ≈ 10 % allowance for the third pole and the motor-loop
/// approximation, not the nominal ts (which no row meets: measured 2 %
/// settling 1.45–1.51 s for the paper's five payloads at ts = 1 s, no
/// overshoot).
///
/// # Errors
///
/// Any error of [`design`] (naming the bad value), or
/// [`GainError::RowFailsSpec`] naming the first payload that fails the check
/// with its measured numbers.
pub fn gain_table(
    c: f64,
    length: f64,
    alpha: f64,
    settling_time: f64,
    payloads: &[f64],
) -> Result<Vec<GainRow>, GainError> {
    let max_settling_s = MAX_SETTLING_FACTOR * settling_time;
    payloads
        .iter()
        .map(|&payload| {
            let gains = design(c, length, payload, alpha, settling_time)?;
            let step = simulate_step(
                c,
                length,
                payload,
                alpha,
                gains,
                1.0,
                4.0 * settling_time,
                settling_time / 1000.0,
            );
            let settled = step.settling_s.is_some_and(|ts| ts <= max_settling_s);
            let small = step.overshoot_pct <= MAX_OVERSHOOT_PCT;
            if !small || !settled {
                return Err(GainError::RowFailsSpec {
                    payload,
                    gains,
                    overshoot_pct: step.overshoot_pct,
                    settling_s: step.settling_s,
                    max_overshoot_pct: MAX_OVERSHOOT_PCT,
                    max_settling_s,
                });
            }
            Ok(GainRow {
                payload,
                gains,
                overshoot_pct: step.overshoot_pct,
                settling_s: step.settling_s,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const L: f64 = 0.7;
    const ALPHA: f64 = 0.02;
    const TS: f64 = 1.0;
    /// c = 3EI/l with E = 123 GPa, I = 3.02e−12 m⁴ (Table 1's E and I).
    const C_EI: f64 = 3.0 * 123e9 * 3.02e-12 / L;
    /// Table 1's listed stiffness.
    const C_TABLE1: f64 = 1.5907;
    const PAYLOADS: [f64; 5] = [0.02134, 0.06082, 0.09982, 0.15023, 0.19992];
    /// Table 7 (Kp, Kv).
    const TABLE7: [(f64, f64); 5] = [
        (-0.9227, 0.003248),
        (-0.7963, 0.07447),
        (-0.6697, 0.1458),
        (-0.4780, 0.2538),
        (-0.3203, 0.3427),
    ];

    #[test]
    fn gains_nominal_row_matches_table7() {
        let (kp7, kv7) = TABLE7[1];
        for (label, c) in [("3EI/l", C_EI), ("Table 1", C_TABLE1)] {
            let g = design(c, L, 0.06082, ALPHA, TS).unwrap();
            println!(
                "c = {c:.5} ({label}): Kp = {:.5} ({:+.3} %), Kv = {:.5} ({:+.3} %)   [Table 7: {kp7}, {kv7}]",
                g.kp,
                100.0 * (g.kp / kp7 - 1.0),
                g.kv,
                100.0 * (g.kv / kv7 - 1.0),
            );
        }
        let g = design(C_EI, L, 0.06082, ALPHA, TS).unwrap();
        assert!((g.kp / kp7 - 1.0).abs() < 0.01, "Kp = {}", g.kp);
        assert!((g.kv / kv7 - 1.0).abs() < 0.01, "Kv = {}", g.kv);
        // 3EI/l reproduces Table 7's Kp to its four digits.
        assert!((g.kp - kp7).abs() < 5e-5, "Kp = {}", g.kp);
        assert!((g.kv - 0.07382).abs() < 5e-6, "Kv = {}", g.kv);
        // The figures of shared/notes/derivation.md (−0.7962, 0.07391) are
        // those of Table 1's c.
        let g1 = design(C_TABLE1, L, 0.06082, ALPHA, TS).unwrap();
        assert!((g1.kp - -0.7962).abs() < 5e-5, "Kp = {}", g1.kp);
        assert!((g1.kv - 0.07391).abs() < 5e-6, "Kv = {}", g1.kv);
        // No c (or m) gives Table 7's nominal row: the rule fixes the ratio.
        let ratio = (2.0 * ALPHA + g.kv) / (1.0 + g.kp);
        let ratio1 = (2.0 * ALPHA + g1.kv) / (1.0 + g1.kp);
        let ratio7 = (2.0 * ALPHA + kv7) / (1.0 + kp7);
        println!("(2α + Kv)/(1 + Kp): ours {ratio:.5}, Table 7 {ratio7:.5}");
        assert!((ratio - 152.0 / 272.0).abs() < 1e-12 && (ratio1 - ratio).abs() < 1e-12);
        assert!((ratio7 / ratio - 1.0).abs() > 0.004);
    }

    #[test]
    fn gains_own_rows_no_overshoot_and_settle() {
        let table = gain_table(C_EI, L, ALPHA, TS, &PAYLOADS).unwrap();
        assert_eq!(table.len(), PAYLOADS.len());
        println!(
            "payload g |  Kp ours  Kp paper |  Kv ours   Kv paper | overshoot % | ts2% s | ts5% s"
        );
        for (row, (kp7, kv7)) in table.iter().zip(TABLE7) {
            let step = simulate_step(C_EI, L, row.payload, ALPHA, row.gains, 1.0, 4.0, 1e-3);
            println!(
                "{:9.2} | {:8.4} {:8.4} | {:8.5} {:9.6} | {:11.2e} | {:6.3} | {:6.3}",
                row.payload * 1e3,
                row.gains.kp,
                kp7,
                row.gains.kv,
                kv7,
                row.overshoot_pct,
                row.settling_s.unwrap(),
                step.settling5_s.unwrap(),
            );
            assert!(row.overshoot_pct < 0.5, "{row:?}");
            assert!(row.settling_s.unwrap() <= 1.6 * TS, "{row:?}");
            assert_eq!(row.overshoot_pct, step.overshoot_pct);
            // The design does roughly what it promises: slower than ts (ζ = 1
            // double pole: 1.46·ts ideal), but not by more than the check.
            assert!(row.settling_s.unwrap() > 1.3 * TS, "{row:?}");
        }
    }

    #[test]
    fn gains_nominal_gains_overshoot_heavy_payloads() {
        let nominal = design(C_EI, L, 0.06082, ALPHA, TS).unwrap();
        let mut overshoots = Vec::new();
        let mut settlings = Vec::new();
        for m in PAYLOADS {
            let step = simulate_step(C_EI, L, m, ALPHA, nominal, 1.0, 4.0, 1e-3);
            println!(
                "nominal gains, {:6.2} g: overshoot {:5.2} %, 2 % settling {:?} s",
                m * 1e3,
                step.overshoot_pct,
                step.settling_s
            );
            overshoots.push(step.overshoot_pct);
            settlings.push(step.settling_s);
        }
        assert!(overshoots[4] > 10.0, "{overshoots:?}");
        assert!(overshoots[0] < 0.5 && overshoots[1] < 0.5, "{overshoots:?}");
        assert!(
            overshoots.windows(2).all(|w| w[1] >= w[0]),
            "overshoot grows with payload: {overshoots:?}"
        );
        // The lightest payload is slower than the nominal one (§4.4).
        assert!(
            settlings[0].unwrap() > settlings[1].unwrap(),
            "{settlings:?}"
        );
    }

    /// Roots of a cubic `s³ + a2 s² + a1 s + a0` as eigenvalues of its
    /// companion matrix.
    fn cubic_roots(a2: f64, a1: f64, a0: f64) -> Vec<Complex<f64>> {
        #[rustfmt::skip]
        let m = SMatrix::<f64, 3, 3>::new(
            0.0, 1.0, 0.0,
            0.0, 0.0, 1.0,
            -a0, -a1, -a2,
        );
        let mut r: Vec<_> = m.complex_eigenvalues().iter().copied().collect();
        r.sort_by(|x, y| x.re.total_cmp(&y.re));
        r
    }

    #[test]
    fn gains_poles() {
        let p = 4.0 / TS;
        let q = 1.0 / (2.0 * ALPHA) - 8.0 / TS;
        for m in PAYLOADS {
            let g = design(C_EI, L, m, ALPHA, TS).unwrap();
            let w2 = C_EI / (m * L * L);

            // Approximate 3rd-order loop: 2α s³ + s² + ω²(2α + Kv)s + ω²(1 + Kp).
            let k = 2.0 * ALPHA;
            let roots = cubic_roots(1.0 / k, w2 * (k + g.kv) / k, w2 * (1.0 + g.kp) / k);
            assert!(
                (roots[0].re + q).abs() < 1e-9 * q && roots[0].im.abs() < 1e-9,
                "{roots:?}"
            );
            for r in &roots[1..] {
                // A double root is only determined to ≈ sqrt(ε).
                assert!((*r - Complex::new(-p, 0.0)).norm() < 1e-5, "{roots:?}");
            }

            // Exact 4th-order loop: all in the open left half plane, and the
            // eigenvalues of A are the roots of (1 + αs)²(s² + ω²) + ω²(Kp + Kv s).
            let poles = closed_loop_poles(C_EI, L, m, ALPHA, g);
            assert_eq!(poles.len(), 4);
            println!("{:6.2} g: exact poles {poles:?}", m * 1e3);
            for s in &poles {
                assert!(s.re < 0.0, "{m}: {poles:?}");
                let one = Complex::new(1.0, 0.0);
                let char_poly = (one + s * ALPHA).powi(2) * (s * s + w2) + (s * g.kv + g.kp) * w2;
                let scale = (one + s * ALPHA).norm().powi(2) * (s.norm_sqr() + w2);
                assert!(char_poly.norm() < 1e-9 * scale, "{m}: {s}: {char_poly}");
            }
        }
    }

    /// Classical RK4 on the same equations, written independently of `A`.
    fn rk4(m: f64, g: Gains, r: f64, t_end: f64, h: f64) -> [f64; 4] {
        let w2 = C_EI / (m * L * L);
        let f = |x: [f64; 4]| {
            let u = r + g.kp * (r - x[2]) - g.kv * x[3];
            [
                x[1],
                (u - x[0] - 2.0 * ALPHA * x[1]) / (ALPHA * ALPHA),
                x[3],
                w2 * (x[0] - x[2]),
            ]
        };
        let add = |x: [f64; 4], k: [f64; 4], s: f64| std::array::from_fn(|i| x[i] + s * k[i]);
        let mut x = [0.0; 4];
        for _ in 0..(t_end / h).round() as usize {
            let k1 = f(x);
            let k2 = f(add(x, k1, h / 2.0));
            let k3 = f(add(x, k2, h / 2.0));
            let k4 = f(add(x, k3, h));
            x = std::array::from_fn(|i| {
                x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            });
        }
        x
    }

    #[test]
    fn gains_simulation_is_exact() {
        let m = 0.19992;
        let g = design(C_EI, L, 0.06082, ALPHA, TS).unwrap();
        let angle = 0.3;
        let step = simulate_step(C_EI, L, m, ALPHA, g, angle, 2.0, 1e-3);
        assert_eq!(step.t.len(), 2001);
        assert!((step.t[2000] - 2.0).abs() < 1e-12);
        assert_eq!(step.theta_t[0], 0.0);
        // Direct feedthrough of the reference into the command at t = 0.
        assert!((step.theta_m_ref[0] - (1.0 + g.kp) * angle).abs() < 1e-15);
        for (k, t_end) in [(250, 0.25), (700, 0.7), (2000, 2.0)] {
            let x = rk4(m, g, angle, t_end, 1e-5);
            assert!(
                (step.theta_t[k] - x[2]).abs() < 1e-8,
                "t = {t_end}: {} vs {}",
                step.theta_t[k],
                x[2]
            );
        }
        // Settled to the reference (DC gain 1) for a well-damped row.
        let own = design(C_EI, L, m, ALPHA, TS).unwrap();
        let long = simulate_step(C_EI, L, m, ALPHA, own, angle, 10.0, 1e-2);
        assert!((long.theta_t.last().unwrap() - angle).abs() < 1e-9);
        assert!((long.theta_m_ref.last().unwrap() - angle).abs() < 1e-9);
        // A negative step is the mirror image.
        let neg = simulate_step(C_EI, L, m, ALPHA, g, -angle, 2.0, 1e-3);
        assert!((neg.overshoot_pct - step.overshoot_pct).abs() < 1e-9);
        assert_eq!(neg.settling_s, step.settling_s);
        assert!(step.overshoot_pct > 10.0);
    }

    #[test]
    fn gains_errors() {
        let e = design(C_EI, L, 0.06082, ALPHA, 0.3).unwrap_err();
        assert!(matches!(e, GainError::ThirdPoleNotStable { .. }), "{e:?}");
        let msg = e.to_string();
        println!("{msg}");
        assert!(
            msg.contains("0.3") && msg.contains("0.02") && msg.contains("0.32"),
            "{msg}"
        );
        // Exactly on the boundary: 1/(2α) = 8/ts.
        assert!(matches!(
            design(C_EI, L, 0.06082, 0.0625, 1.0),
            Err(GainError::ThirdPoleNotStable { .. })
        ));
        for (args, name) in [
            ((0.0, L, 0.06, ALPHA, TS), "c"),
            ((C_EI, -0.7, 0.06, ALPHA, TS), "length"),
            ((C_EI, L, f64::NAN, ALPHA, TS), "payload"),
            ((C_EI, L, 0.06, f64::INFINITY, TS), "alpha"),
            ((C_EI, L, 0.06, ALPHA, 0.0), "settling_time"),
        ] {
            let e = design(args.0, args.1, args.2, args.3, args.4).unwrap_err();
            assert!(
                matches!(e, GainError::InvalidInput { name: n, .. } if n == name),
                "{e:?}"
            );
            assert!(e.to_string().contains(name), "{e}");
        }
        // A third pole near the origin: designed, but far too slow → the
        // table names the payload.
        let ts = 8.0 / (1.0 / (2.0 * ALPHA) - 0.2);
        let e = gain_table(C_EI, L, ALPHA, ts, &[0.06082, 0.12345]).unwrap_err();
        println!("{e}");
        assert!(
            matches!(e, GainError::RowFailsSpec { payload, .. } if payload == 0.06082),
            "{e:?}"
        );
        assert!(e.to_string().contains("0.06082"), "{e}");
        let e = gain_table(C_EI, L, ALPHA, TS, &[0.06, -1.0]).unwrap_err();
        assert!(e.to_string().contains("-1"), "{e}");
        assert_eq!(gain_table(C_EI, L, ALPHA, TS, &[]).unwrap(), Vec::new());
        // simulate_step and closed_loop_poles do not panic on bad input.
        let g = Gains { kp: 0.0, kv: 0.0 };
        let s = simulate_step(C_EI, L, 0.0, ALPHA, g, 1.0, 1.0, 1e-3);
        assert!(s.t.is_empty() && s.overshoot_pct.is_nan() && s.settling_s.is_none());
        assert!(
            simulate_step(C_EI, L, 0.06, ALPHA, g, 1.0, 1.0, 0.0)
                .t
                .is_empty()
        );
        assert!(
            simulate_step(C_EI, L, 0.06, ALPHA, g, f64::NAN, 1.0, 1e-3)
                .t
                .is_empty()
        );
        assert!(
            closed_loop_poles(
                C_EI,
                L,
                0.06,
                ALPHA,
                Gains {
                    kp: f64::NAN,
                    kv: 0.0
                }
            )
            .is_empty()
        );
        let z = simulate_step(C_EI, L, 0.06, ALPHA, g, 0.0, 1.0, 1e-3);
        assert!(z.theta_t.iter().all(|v| *v == 0.0));
        assert_eq!((z.overshoot_pct, z.settling_s), (0.0, Some(0.0)));
    }
}
