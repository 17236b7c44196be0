//! The output-error estimator (`oe`, flexid's default, beyond the paper's
//! Eq. 5): a bank of predictors of Γc from θm over K payload hypotheses, and
//! the maximum-likelihood payload from their costs.
//!
//! For each hypothesis m_j the loaded arm's modal form (built at build time by
//! `model_derive::output_error`) predicts Γ̂c_j = s² Σ_k a_k/(s² + ω_k²) θm as
//! a parallel sum of biquads, and its derivative ŝ_j = ∂Γ̂c/∂m as each mode's
//! output scaled minus the same output through one more resonator. Per
//! hypothesis the bank keeps (with forgetting λ)
//!
//! J_j = Σ r², G_j = Σ r ŝ, H_j = Σ ŝ², r = Γc − Γ̂c_j,
//!
//! so that J(m_j) and J'(m_j) = −2 G_j are known *exactly* at every
//! hypothesis. The estimate is the minimum of the cubic Hermite interpolant
//! of J (in u = 1/√m, see [`estimate`]) on the interval where J' changes
//! sign from − to + with the lowest interpolated cost: O(Δ⁴) in the spacing
//! where a Gauss–Newton step from the nearest hypothesis is O(Δ²) (prototype
//! on the Table 8 setups, K = 20 over [10, 400] g, 0.5 s of data: RMS error
//! 0.93–1.30 × the Cramér–Rao bound; a Gauss–Newton step from the best
//! hypothesis: up to 23 ×).
//!
//! Why this structure: the residual r at the true payload is the gauge
//! noise itself — white, and, θm being the encoder's reading, independent of
//! the past inputs even in closed loop — so minimising Σ r² is the
//! maximum-likelihood estimate. Each term is a fixed, build-time-discretised
//! section (no on-line redesign, no root finding), the work per sample is
//! fixed (K·n·2 sections, K Hermite checks), nothing allocates.
//!
//! **Bounded on every input.** A non-finite state or sum resets the bank
//! (the caller restarts its window).

use crate::real::Real;

/// One mode of one hypothesis.
///
/// The predictor of s²a/(s² + 2ζωs + ω²) is g(z − 1)²/A(z) with
/// A(z) = z² + a1 z + a2 (Tustin, the pole pre-warped; a2 = 1 for an
/// undamped mode, whose pole Tustin puts on the unit circle). Its double
/// zero at z = 1 is applied once for every mode and hypothesis: the
/// sections run on the second difference Δ²θm = θm,k − 2θm,k−1 + θm,k−2,
/// as the all-pole g z²/A(z).
///
/// **Delta form.** A(z) is written (z − 1)² + c1 (z − 1) + c0, c1 = a1 + 2,
/// c0 = 1 + a1 + a2, and the states are sums of increments (see
/// [`update`]). Why: a mode far below the sampling rate has a1 ≈ −2 and
/// a2 ≈ 1, and the direct forms then lose the pole to rounding: c0 ≈ (ωT)²
/// is 1.7e-6 at ω = 1.3 rad/s, T = 1 ms, under f32's resolution of a2
/// (BENCHMARKS.md, "The bank in f32"). The coefficients c1 and c0 come
/// from their own closed forms at build time
/// (`model_derive::output_error::ModeSection`).
///
/// The derivative of the predictor's output in the payload is that of the
/// section actually run: ∂ŷ/∂m = (g'/g)·ŷ − ŷ·(a1' z + a2')/A(z), one more
/// section with the same poles on the predictor's output (a1' = c1',
/// a2' = c0' − c1').
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BankMode<T> {
    /// Predictor gain g.
    pub gain: T,
    /// c1 = A'(1) = a1 + 2.
    pub c1: T,
    /// c0 = A(1) = 1 + a1 + a2.
    pub c0: T,
    /// g'/g = ∂g/∂m / g, 1/kg.
    pub gain_ratio: T,
    /// ∂c1/∂m, 1/kg.
    pub d_c1: T,
    /// ∂c0/∂m, 1/kg.
    pub d_c0: T,
}

impl<T: Real> BankMode<T> {
    /// a1 = c1 − 2.
    fn a1(&self) -> T {
        self.c1 - (T::ONE + T::ONE)
    }
    /// a2 = 1 − c1 + c0 (> 0 for a stable section).
    fn a2(&self) -> T {
        (T::ONE - self.c1) + self.c0
    }
}

/// The delta-form states of one mode: predictor, derivative section.
pub type ModeState<T> = [[T; 2]; 2];

/// The number of sums per hypothesis ([`BankSums`]).
pub const SUMS: usize = 5;

/// Per hypothesis: [J, G, H, R, S] = [Σr², Σrŝ, Σŝ², Σr, Σŝ] (with
/// forgetting). R and S serve the gauge offset ([`profiled`]).
pub type BankSums<T> = [T; SUMS];

/// The sums [J, G, H] of one hypothesis with the gauge offset b profiled
/// out, `inv_weight` = 1/W, W = Σλᵏ (the forgetting's weight of the
/// readings); `inv_weight` = 0: the offset is not estimated, the sums as
/// they are.
///
/// With Γc = Γ̂c(m) + b + noise, the cost min_b Σ(r − b)² is reached at
/// b̂ = R/W and is J̃ = J − R²/W; by the envelope theorem its derivative in
/// m is −2G̃ with G̃ = G − RS/W = Σ(r − r̄)(ŝ − s̄), and the Gauss–Newton
/// curvature H̃ = H − S²/W = Σ(ŝ − s̄)². These are the sums of the
/// residual and the sensitivity with their (forgetting-weighted) means
/// removed: the maximum-likelihood payload with the offset unknown, at the
/// price of the information the sensitivity's own mean carried.
///
/// Why a nuisance and not a tare: a strain-gauge bridge drifts between the
/// tare and the move, and a tare on a beam that still rings after a move
/// books the ringing as offset; the bank sees the offset in the same data
/// it identifies the payload from. Rounding: J̃ loses the digits of
/// (b/σ)² — an offset ten times the noise costs f32 two of its seven.
#[inline(always)]
pub fn profiled<T: Real>(s: &BankSums<T>, inv_weight: T) -> [T; 3] {
    if inv_weight == T::ZERO {
        return [s[0], s[1], s[2]];
    }
    let (r, sv) = (s[3] * inv_weight, s[4] * inv_weight);
    [s[0] - s[3] * r, s[1] - s[3] * sv, s[2] - s[4] * sv]
}

/// 1/W for [`profiled`] and [`estimate`]: 0 (the offset not estimated)
/// unless W > 0.
#[inline(always)]
pub fn inverse_weight<T: Real>(weight: T) -> T {
    if weight > T::ZERO {
        T::ONE / weight
    } else {
        T::ZERO
    }
}

/// The bank's reading after one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BankEstimate<T> {
    /// The payload, kg (minimum of the interpolated cost).
    pub estimate: T,
    /// The interpolated cost there, (N m)² (Σ of squared residuals).
    pub cost: T,
    /// Σŝ² at the hypothesis nearest the estimate, (N m/kg)²: the Fisher
    /// information times σ².
    pub information: T,
    /// Σ Γc² (the same forgetting): 1 − cost/energy is the fit's R².
    pub energy: T,
    /// The identified damping ratio ζ of a bank over damping hypotheses
    /// ([`estimate_grid`]); NaN when the bank's damping is given.
    pub damping: T,
    /// Half the profile cost's curvature in ζ, (N m)²: σ²/this is ζ's
    /// variance (0 when ζ is not estimated).
    pub damping_information: T,
    /// The gauge offset b̂ = R/W at the hypothesis nearest the estimate,
    /// N m in Γc's units ([`profiled`]); NaN when it is not estimated.
    pub offset: T,
}

/// One sample through every hypothesis: `modes` holds K·n entries
/// (hypothesis-major), `state` as many, `sums` K; `theta_dd` is Δ²θm
/// ([`second_difference`]). A non-finite Γc (a rejected reading) runs the
/// predictors on θm but leaves the sums alone.
///
/// `shadow` (K entries, or empty: off) gets the same sums as `sums`: the
/// change detection keeps them from the arm's last rest on (restarted
/// there), so that a payload that changed during the rest is identified
/// from the move's start, its data compared with the payload in use
/// (`Estimator`, change detection).
///
/// Returns whether the bank is still finite, in O(1): Σ_j (J_j + H_j) is
/// finite exactly when every J and H is, and then every G, R and S too
/// (|G| ≤ √(JH), |R| ≤ √(WJ), |S| ≤ √(WH)); a non-finite state reaches J
/// through the prediction on the next sample with a reading.
#[inline(always)]
// The storage arrays stay separate (the generated code keeps them as
// separate `const`-sized fields); a struct of slices would only rename them.
#[allow(clippy::too_many_arguments)]
pub fn update<T: Real>(
    modes: &[BankMode<T>],
    n: usize,
    state: &mut [ModeState<T>],
    sums: &mut [BankSums<T>],
    shadow: &mut [BankSums<T>],
    theta_dd: T,
    gamma_c: T,
    lambda: T,
) -> bool {
    if n == 0 {
        return true;
    }
    let mut total = T::ZERO;
    for (j, ((hyp, st), sum)) in modes
        .chunks_exact(n)
        .zip(state.chunks_exact_mut(n))
        .zip(sums.iter_mut())
        .enumerate()
    {
        let mut pred = T::ZERO;
        let mut sens = T::ZERO;
        for (m, s) in hyp.iter().zip(st.iter_mut()) {
            let y = predict(m, &mut s[0], theta_dd);
            // Derivative section on y, (a1' z + a2')/A(z) in delta form:
            // w = t0, t0' = t0 + c1' y − c1 w + t1, t1' = t1 + c0' y − c0 w.
            let w = s[1][0];
            s[1][0] = w + m.d_c1 * y - m.c1 * w + s[1][1];
            s[1][1] = s[1][1] + m.d_c0 * y - m.c0 * w;
            pred = pred + y;
            sens = sens + m.gain_ratio * y - w;
        }
        if !gamma_c.is_finite() {
            continue;
        }
        let r = gamma_c - pred;
        let (rr, rs, ss) = (r * r, r * sens, sens * sens);
        sum[0] = lambda * sum[0] + rr;
        sum[1] = lambda * sum[1] + rs;
        sum[2] = lambda * sum[2] + ss;
        sum[3] = lambda * sum[3] + r;
        sum[4] = lambda * sum[4] + sens;
        total = total + sum[0] + sum[2];
        if let Some(sh) = shadow.get_mut(j) {
            sh[0] = lambda * sh[0] + rr;
            sh[1] = lambda * sh[1] + rs;
            sh[2] = lambda * sh[2] + ss;
            sh[3] = lambda * sh[3] + r;
            sh[4] = lambda * sh[4] + sens;
            total = total + sh[0] + sh[2];
        }
    }
    total.is_finite()
}

/// Δ²θm = (θm,k − θm,k−1) − (θm,k−1 − θm,k−2), the input of every
/// section ([`BankMode`]); `history` = [θm,k−1, θm,k−2] (NaN before the
/// first sample: the arm at rest there).
#[inline(always)]
pub fn second_difference<T: Real>(theta_m: T, history: [T; 2]) -> T {
    let x1 = if history[0].is_finite() {
        history[0]
    } else {
        theta_m
    };
    let x2 = if history[1].is_finite() {
        history[1]
    } else {
        x1
    };
    (theta_m - x1) - (x1 - x2)
}

/// One sample of a mode's predictor g z²/A(z) on Δ²θm, delta form: y =
/// g u + s0, s0' = s0 + 2g u − c1 y + s1, s1' = s1 + g u − c0 y. The states
/// are of the size of the output and its change per sample, and the poles
/// enter only through c1 and c0, never through 2 − c1 or 1 − c1 + c0.
/// (`pub`: the host's calibration predicts Γc with the same section.)
#[inline(always)]
pub fn predict<T: Real>(m: &BankMode<T>, s: &mut [T; 2], theta_dd: T) -> T {
    let gu = m.gain * theta_dd;
    let y = gu + s[0];
    s[0] = s[0] + (gu + gu) - m.c1 * y + s[1];
    s[1] = s[1] + gu - m.c0 * y;
    y
}

/// No observer row ([`observe`]).
pub const NO_ROW: u32 = u32::MAX;

/// The delta-form state of one mode of the observer ([`observe`]).
pub type ObserverState<T> = [T; 2];

/// The outputs y₋₁, y₋₂ (most recent first) a mode's predictor state `s`
/// stands for: the inverse of [`predictor_state`], y₋₁ = (s0 − s1)/a2,
/// y₋₂ = −(s0 + a1 y₋₁)/a2 (a2 > 0 for a stable section; 0 where that
/// fails).
fn outputs<T: Real>(m: &BankMode<T>, s: ObserverState<T>) -> [T; 2] {
    let (a1, a2) = (m.a1(), m.a2());
    let y1 = (s[0] - s[1]) / a2;
    let y2 = -(s[0] + a1 * y1) / a2;
    if y1.is_finite() && y2.is_finite() {
        [y1, y2]
    } else {
        [T::ZERO; 2]
    }
}

/// The delta-form predictor state that has produced the outputs `y` (most
/// recent first). The all-pole section on Δ²θm has y = g u − a1 y₋₁ −
/// a2 y₋₂, so s0 = y − g u = −a1 y₋₁ − a2 y₋₂ and, from the update,
/// s1 = −(a1 + a2) y₋₁ − a2 y₋₂: the state depends on the past outputs
/// alone, not on θm.
fn predictor_state<T: Real>(m: &BankMode<T>, y: [T; 2]) -> ObserverState<T> {
    let two = T::ONE + T::ONE;
    let a2 = m.a2();
    [
        (two - m.c1) * y[0] - a2 * y[1],
        (T::ONE - m.c0) * y[0] - a2 * y[1],
    ]
}

/// One sample through the observer: the predictor of row `row` (of the
/// bank's K·Z rows; [`NO_ROW`]: off) on Δ²θm, every mode corrected by the
/// residual r = Γc − Γ̂c as a Luenberger observer whose poles are the
/// mode's own scaled by `decay` (z² + a1 z + a2 → z² + ρa1 z + ρ²a2;
/// exact for one mode, and for several to first order in 1 − ρ, the modes
/// being far apart). In the direct form the gains on (s0, s1) would be
/// (ρ − 1)a1 and (ρ² − 1)a2; in the delta form they are
/// l0 = (ρ − 1)a1 and l0 + (ρ² − 1)a2 = (ρ − 1)(2c0 − c1 + (ρ − 1)a2), the
/// latter written so that nothing cancels. A
/// non-finite Γc (a rejected reading) skips the correction; a non-finite
/// state switches the observer off.
///
/// Every mode, not the first alone: modes left to run as predictors keep
/// the ringing of their own mismatch with the arm, the residual puts it
/// into the corrected mode, and [`rest`] hands it to every hypothesis
/// (BENCHMARKS §17 has the comparison on a multi-mode bank). The time
/// constant should stay well under the bank's horizon: the observer runs
/// the nearest hypothesis's model, up to half a grid step off the payload.
///
/// Why: after a move the loop's tail still deflects the beam when the
/// next identification starts (Γc ≈ 5e-3 N m after a 1 s dwell on
/// `lab_arm`). The bank's predictors must start from that state
/// ([`rest`]), and the observer, on the identified payload's model, is
/// where it is known: its estimate uses θm (no lag) and averages the
/// gauge's noise over its time constant.
pub fn observe<T: Real>(
    modes: &[BankMode<T>],
    n: usize,
    row: &mut u32,
    state: &mut [ObserverState<T>],
    theta_dd: T,
    gamma_c: T,
    decay: T,
) {
    let r0 = *row as usize;
    let Some(sections) = modes.get(r0.saturating_mul(n)..r0.saturating_mul(n).saturating_add(n))
    else {
        return;
    };
    let mut pred = T::ZERO;
    for (m, s) in sections.iter().zip(state.iter_mut()) {
        pred = pred + predict(m, s, theta_dd);
    }
    if gamma_c.is_finite() {
        let r = gamma_c - pred;
        let e = decay - T::ONE;
        for (m, s) in sections.iter().zip(state.iter_mut()) {
            let l0 = e * m.a1();
            let l1 = e * ((m.c0 + m.c0) - m.c1 + e * m.a2());
            s[0] = s[0] + l0 * r;
            s[1] = s[1] + l1 * r;
        }
    }
    if !state.iter().all(|s| s[0].is_finite() && s[1].is_finite()) {
        *row = NO_ROW;
    }
}

/// The observer moves to row `new` (a new identification converged):
/// each mode keeps the outputs it stands for (`outputs`), expressed in
/// the new row's sections. With no observer running yet, it starts from
/// the bank's own predictor of that row (which started with the arm at
/// rest or from [`rest`]).
pub fn observer_select<T: Real>(
    modes: &[BankMode<T>],
    n: usize,
    bank: &[ModeState<T>],
    row: &mut u32,
    state: &mut [ObserverState<T>],
    new: u32,
) {
    let (old, newi) = (*row as usize, new as usize);
    let Some(to) = modes.get(newi.saturating_mul(n)..newi.saturating_mul(n).saturating_add(n))
    else {
        return;
    };
    match modes.get(old.saturating_mul(n)..old.saturating_mul(n).saturating_add(n)) {
        Some(from) => {
            for ((mf, mt), s) in from.iter().zip(to).zip(state.iter_mut()) {
                *s = predictor_state(mt, outputs(mf, *s));
            }
        }
        None => {
            let Some(b) =
                bank.get(newi.saturating_mul(n)..newi.saturating_mul(n).saturating_add(n))
            else {
                return;
            };
            for (s, b) in state.iter_mut().zip(b) {
                *s = b[0];
            }
        }
    }
    *row = new;
}

/// The bank row nearest to `payload` and `damping` (NaN: the first
/// damping row) over `coords` (K, ascending in m) and `dampings` (Z, or
/// empty): the observer's row after a convergence.
pub fn nearest_row<T: Real>(
    coords: &[Coordinate<T>],
    dampings: &[T],
    payload: T,
    damping: T,
) -> u32 {
    let closest = |v: &mut dyn Iterator<Item = T>, x: T| {
        let mut best = 0usize;
        let mut dist = T::NAN;
        for (i, c) in v.enumerate() {
            let d = (c - x).abs();
            if i == 0 || d < dist {
                best = i;
                dist = d;
            }
        }
        best
    };
    let j = closest(&mut coords.iter().map(|c| c.m), payload);
    let z = if damping.is_finite() {
        closest(&mut dampings.iter().copied(), damping)
    } else {
        0
    };
    (z * coords.len() + j) as u32
}

/// Starts every predictor from the arm's state, as the observer (running
/// on row `row` with state `observer`; [`observe`]) sees it: each mode of
/// each hypothesis gets the state that would have produced the
/// observer's outputs of that mode (`predictor_state`), and its
/// derivative section the state where ŝ = ∂Γ̂c/∂m was 0 at both samples
/// (the state is the arm's, not the hypothesis's: it does not depend on
/// m). With no observer ([`NO_ROW`]) the outputs are 0: the predictors at
/// rest (at θm, whatever it is: they run on its second difference).
///
/// The derivative section w = (a1' z + a2')/A(z) y, from w₋ᵢ = (g'/g) y₋ᵢ:
/// t0 = a1' y₋₁ + a2' y₋₂ − a1 w₋₁ − a2 w₋₂,
/// t1 = (a1' + a2') y₋₁ + a2' y₋₂ − (a1 + a2) w₋₁ − a2 w₋₂.
///
/// Why: a predictor of an undamped (or lightly damped) mode never forgets
/// a mismatch with the arm, whose vibration the loop damps. A new
/// identification (a grasp, a move's start) therefore starts its
/// predictors from the arm's state rather than from their own past; and
/// that state is not at rest after a 1 s dwell (see [`observe`]).
pub fn rest<T: Real>(
    modes: &[BankMode<T>],
    n: usize,
    state: &mut [ModeState<T>],
    row: u32,
    observer: &[ObserverState<T>],
) {
    if n == 0 {
        return;
    }
    let r0 = row as usize;
    let from = modes.get(r0.saturating_mul(n)..r0.saturating_mul(n).saturating_add(n));
    for (hyp, st) in modes.chunks_exact(n).zip(state.chunks_exact_mut(n)) {
        for (k, (m, s)) in hyp.iter().zip(st.iter_mut()).enumerate() {
            let y = match (from.and_then(|f| f.get(k)), observer.get(k)) {
                (Some(mf), Some(o)) => outputs(mf, *o),
                _ => [T::ZERO; 2],
            };
            let (w1, w2) = (m.gain_ratio * y[0], m.gain_ratio * y[1]);
            let (two, a2) = (T::ONE + T::ONE, m.a2());
            let d_a2 = m.d_c0 - m.d_c1;
            *s = [
                predictor_state(m, y),
                [
                    m.d_c1 * y[0] + d_a2 * y[1] + (two - m.c1) * w1 - a2 * w2,
                    m.d_c0 * y[0] + d_a2 * y[1] + (T::ONE - m.c0) * w1 - a2 * w2,
                ],
            ];
        }
    }
}

/// The interpolation coordinate of each hypothesis: u = ω₁(m), the loaded
/// first mode's frequency, with dm/du, and the payload m itself.
///
/// For the massless beam ω₁ = √(c/(m l²)) ∝ 1/√m; with the beam's own mass
/// ω₁ is no longer a power of m (ω₁² ≈ c/((m + 0.24 m_b) l²)), and
/// interpolating in 1/√m there cost the distributed bank −0.06 % at 21 g
/// with K = 20 (noise-free, 1 s of the §4.1 ramp; −0.0018 % with K = 40):
/// the coordinate is therefore the frequency itself, from the model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coordinate<T> {
    /// u_j = ω₁(m_j), rad/s (any quantity ∝ it works).
    pub u: T,
    /// dm/du at m_j, kg s/rad.
    pub dm_du: T,
    /// m_j, kg.
    pub m: T,
}

/// The minimum of the cubic Hermite interpolant of J over the hypotheses
/// (ascending in m; `coords` their [`Coordinate`]s) from `sums`; `None` when
/// J' has no − to + sign change (the minimum is outside the range, or
/// nothing has been seen yet) or a sum is not finite.
///
/// The interpolation runs in u = ω₁(m) ([`Coordinate`]), not in m: the
/// cost depends on the payload mostly through the phase ω₁t of the first
/// mode, and is far closer to a cubic in u (noise-free, K = 20 over
/// [10, 400] g on the §4.1 ramp: converged error ≤ 0.01 % in u, ≤ 0.3 % in
/// m). The payload at the minimum u* is the cubic Hermite interpolant of m
/// in u between the two hypotheses (their m and dm/du).
///
/// `inv_weight` ([`inverse_weight`]): with the gauge offset estimated,
/// 1/W, and every sum is read [`profiled`]; 0: as it is. `energy` is then
/// the caller's Σ(Γc − Γ̄c)² (the fit's R² against a constant).
pub fn estimate<T: Real>(
    coords: &[Coordinate<T>],
    sums: &[BankSums<T>],
    energy: T,
    inv_weight: T,
) -> Option<BankEstimate<T>> {
    let two = T::ONE + T::ONE;
    let three = two + T::ONE;
    let six = three + three;
    let four = two + two;
    let mut best: Option<BankEstimate<T>> = None;
    let len = coords.len().min(sums.len());
    if len < 2 {
        return None;
    }
    // Both cut to `len`, and `near` below picks a row rather than an index:
    // every index is then provably in range, and no bounds-check panic path
    // is linked into firmware (BENCHMARKS §2.2).
    let (coords, sums) = (&coords[..len], &sums[..len]);
    // The minimum lies next to the hypothesis with the lowest cost: only
    // the two intervals around it are interpolated (two Hermite solves per
    // sample whatever K).
    let cost_of = |s: &BankSums<T>| {
        if inv_weight == T::ZERO {
            s[0]
        } else {
            s[0] - s[3] * (s[3] * inv_weight)
        }
    };
    let mut low = 0;
    let mut low_cost = cost_of(&sums[0]);
    for (j, s) in sums.iter().enumerate().skip(1) {
        let c = cost_of(s);
        if c < low_cost {
            low = j;
            low_cost = c;
        }
    }
    let first = low.saturating_sub(1);
    let last = (low + 1).min(len - 1);
    for j in first..last {
        let (pa, pb) = (
            profiled(&sums[j], inv_weight),
            profiled(&sums[j + 1], inv_weight),
        );
        let (ja, jb) = (pa[0], pb[0]);
        // J' = −2G, in the coordinate u = 1/√m (∝ the first mode's
        // frequency): dJ/du = dJ/dm · dm/du, dm/du = −2 m^{3/2}.
        let (ua, ub) = (coords[j].u, coords[j + 1].u);
        let da = -two * pa[1] * coords[j].dm_du;
        let db = -two * pb[1] * coords[j + 1].dm_du;
        // u decreases with m: walk the interval from u_b (heavier) to u_a.
        let (ja, jb, da, db) = (jb, ja, db, da);
        if !(da <= T::ZERO && db >= T::ZERO) || (da == T::ZERO && db == T::ZERO) {
            continue;
        }
        let h = ua - ub;
        // p(t) on t ∈ [0, 1]; p'(t) = qa t² + qb t + qc.
        let qa = six * ja + three * h * da - six * jb + three * h * db;
        let qb = -six * ja - four * h * da + six * jb - two * h * db;
        let qc = h * da;
        // The root of p' in [0, 1] where p' goes from − to +.
        let t = hermite_root(qa, qb, qc);
        if !t.is_finite() {
            continue;
        }

        let t2 = t * t;
        let t3 = t2 * t;
        let cost = (two * t3 - three * t2 + T::ONE) * ja
            + (t3 - two * t2 + t) * h * da
            + (three * t2 - two * t3) * jb
            + (t3 - t2) * h * db;
        let (near, near_sums) = if t < T::ONE / two {
            (pb, &sums[j + 1])
        } else {
            (pa, &sums[j])
        };
        // m(u) on the interval, Hermite from the heavier end (t = 0).
        let (mb, ma) = (coords[j + 1].m, coords[j].m);
        let (sb, sa) = (coords[j + 1].dm_du * h, coords[j].dm_du * h);
        let m = (two * t3 - three * t2 + T::ONE) * mb
            + (t3 - two * t2 + t) * sb
            + (three * t2 - two * t3) * ma
            + (t3 - t2) * sa;
        let cand = BankEstimate {
            estimate: m,
            cost,
            information: near[2],
            energy,
            damping: T::NAN,
            damping_information: T::ZERO,
            offset: offset_of(near_sums, inv_weight),
        };
        if cand.estimate.is_finite() && cost.is_finite() && best.is_none_or(|b| cost < b.cost) {
            best = Some(cand);
        }
    }
    if best.is_none()
        && low > 0
        && let (Some(low_sums), Some(&c_lo), Some(&c), Some(&c_hi)) = (
            sums.get(low),
            coords.get(low - 1),
            coords.get(low),
            coords.get(low + 1),
        )
    {
        let [j, g, h] = profiled(low_sums, inv_weight);
        // The lowest cost is inside the range but J' shows no clean − to +
        // change next to it: a cost so flat that rounding decides the signs
        // (noise-free data after the excitation). A Gauss–Newton step from
        // the lowest hypothesis, kept between its neighbours.
        if h > T::ZERO && j.is_finite() && g.is_finite() {
            let m = c.m + g / h;
            let (lo, hi) = (c_lo.m, c_hi.m);
            let m = if m < lo {
                lo
            } else if m > hi {
                hi
            } else {
                m
            };
            if m.is_finite() {
                best = Some(BankEstimate {
                    estimate: m,
                    cost: j - g * g / h,
                    information: h,
                    energy,
                    damping: T::NAN,
                    damping_information: T::ZERO,
                    offset: offset_of(low_sums, inv_weight),
                });
            }
        }
    }
    best
}

/// b̂ = R/W of one hypothesis's sums, NaN when the offset is not estimated.
fn offset_of<T: Real>(s: &BankSums<T>, inv_weight: T) -> T {
    if inv_weight == T::ZERO {
        T::NAN
    } else {
        s[3] * inv_weight
    }
}

/// The payload and the damping ratio of a bank over Z damping hypotheses
/// `dampings` (ascending) × K payload hypotheses `coords`: `sums` holds Z
/// rows of K (damping-major, as [`update`] runs them). With one row (or
/// none) this is [`estimate`] on it.
///
/// The joint minimum by profiling: each row's minimum over m
/// ([`estimate`]), then the parabola through the lowest row's cost and its
/// neighbours' gives ζ̂ and the profile's curvature, and the rows' minima
/// m_z, interpolated by the same three-point rule, give m̂ at ζ̂. The
/// reported information is the *marginal* one for m: with
/// var(m̂ | ζ) = σ²/H and var(ζ̂) = σ²/(c''/2) (profile likelihood),
/// var(m̂) = σ²·(1/H + (dm/dζ)²·2/c''), so that σ²/information is the
/// payload's variance with ζ unknown. Where the three rows do not all
/// have a minimum, or the profile is not convex, the lowest row's
/// estimate is returned with its ζ (an edge of the range, or a cost too
/// flat to tell the rows apart).
pub fn estimate_grid<T: Real>(
    coords: &[Coordinate<T>],
    dampings: &[T],
    sums: &[BankSums<T>],
    energy: T,
    inv_weight: T,
) -> Option<BankEstimate<T>> {
    let k = coords.len();
    if dampings.len() <= 1 || k == 0 {
        return estimate(coords, sums, energy, inv_weight);
    }
    // At most 16 rows (the model's MAX_DAMPING_HYPOTHESES).
    let mut rows: [Option<BankEstimate<T>>; 16] = [None; 16];
    let z = dampings.len().min(16).min(sums.len() / k);
    let mut best: Option<(usize, T)> = None;
    for (i, (row, sums)) in rows.iter_mut().zip(sums.chunks(k)).take(z).enumerate() {
        *row = estimate(coords, sums, energy, inv_weight);
        if let Some(e) = *row
            && best.is_none_or(|(_, c)| e.cost < c)
        {
            best = Some((i, e.cost));
        }
    }
    let (b, _) = best?;
    let mut fallback = rows[b]?;
    fallback.damping = dampings[b];
    if z < 3 {
        return Some(fallback);
    }
    let first = b.saturating_sub(1).min(z - 3);
    let (Some(e0), Some(e1), Some(e2)) = (rows[first], rows[first + 1], rows[first + 2]) else {
        return Some(fallback);
    };
    let (x0, x1, x2) = (dampings[first], dampings[first + 1], dampings[first + 2]);
    // The three-point (Lagrange) quadratic through (x_i, f_i): its value,
    // slope and curvature at x.
    let two = T::ONE + T::ONE;
    let (d01, d02, d12) = (x0 - x1, x0 - x2, x1 - x2);
    let quad = |f0: T, f1: T, f2: T, x: T| -> (T, T, T) {
        let (c0, c1, c2) = (f0 / (d01 * d02), -f1 / (d01 * d12), f2 / (d02 * d12));
        let value = c0 * (x - x1) * (x - x2) + c1 * (x - x0) * (x - x2) + c2 * (x - x0) * (x - x1);
        let slope = c0 * (two * x - x1 - x2) + c1 * (two * x - x0 - x2) + c2 * (two * x - x0 - x1);
        (value, slope, two * (c0 + c1 + c2))
    };
    // Vertex of the profile cost: slope(x) = slope(x1) + curv (x − x1) = 0.
    let (_, s1, curv) = quad(e0.cost, e1.cost, e2.cost, x1);
    if !curv.is_finite() || curv <= T::ZERO || !s1.is_finite() {
        return Some(fallback);
    }
    let mut x = x1 - s1 / curv;
    // Kept inside the three rows (and so inside the damping range).
    if x < x0 {
        x = x0;
    }
    if x > x2 {
        x = x2;
    }
    let (cost, _, _) = quad(e0.cost, e1.cost, e2.cost, x);
    let (m, dm, _) = quad(e0.estimate, e1.estimate, e2.estimate, x);
    let h = rows[b].map_or(T::NAN, |e| e.information);
    // 1/H_marginal = 1/H + (dm/dζ)² / (c''/2).
    let half = curv / two;
    let information = T::ONE / (T::ONE / h + dm * dm / half);
    let out = BankEstimate {
        estimate: m,
        cost,
        information,
        energy,
        damping: x,
        damping_information: half,
        offset: rows[b].map_or(T::NAN, |e| e.offset),
    };
    if out.estimate.is_finite() && out.cost.is_finite() && out.information.is_finite() {
        Some(out)
    } else {
        Some(fallback)
    }
}

/// The root in [0, 1] of qa t² + qb t + qc with qc ≤ 0 ≤ qa + qb + qc, where
/// the quadratic rises (the interpolant's minimum); NaN if none.
fn hermite_root<T: Real>(qa: T, qb: T, qc: T) -> T {
    let two = T::ONE + T::ONE;
    let four = two + two;
    let eps = T::from_f64(1e-12);
    let scale = qa.abs() + qb.abs() + qc.abs();
    // NaN-aware: a NaN scale or discriminant gives no root.
    if !scale.is_finite() || scale <= T::ZERO {
        return T::NAN;
    }
    if qa.abs() <= eps * scale {
        // Linear: qb t + qc = 0.
        return if qb > T::ZERO {
            clamp01(-qc / qb)
        } else {
            T::NAN
        };
    }
    let disc = qb * qb - four * qa * qc;
    if !disc.is_finite() || disc < T::ZERO {
        return T::NAN;
    }
    let sq = disc.sqrt();
    // The root where the derivative 2 qa t + qb > 0: t = (−qb + sq)/(2 qa),
    // computed without cancellation.
    let t = if qb >= T::ZERO {
        // −qb + sq = (sq² − qb²)/(sq + qb) = −4 qa qc/(sq + qb)
        let den = sq + qb;
        if den > T::ZERO {
            -two * qc / den
        } else {
            T::ZERO
        }
    } else {
        (-qb + sq) / (two * qa)
    };
    clamp01(t)
}

fn clamp01<T: Real>(t: T) -> T {
    if !t.is_finite() {
        T::NAN
    } else if t < T::ZERO {
        T::ZERO
    } else if t > T::ONE {
        T::ONE
    } else {
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cost that is a cubic in u is recovered exactly, and so is the
    /// payload where m is a cubic in u (here u = ω₁ ∝ 1/√m would not be:
    /// m = 2 − u, decreasing like a frequency).
    #[test]
    fn the_interpolant_finds_a_cubic_minimum() {
        let us = 1.3;
        let ju = |u: f64| (u - us) * (u - us) * (u + 1.0);
        let dju = |u: f64| 2.0 * (u - us) * (u + 1.0) + (u - us) * (u - us);
        let mass = |u: f64| 2.0 - u;
        let us_grid = [1.9, 1.6, 1.45, 1.2, 1.0];
        let coords = us_grid.map(|u| Coordinate {
            u,
            dm_du: -1.0,
            m: mass(u),
        });
        // G = −J'(m)/2 with J'(m) = J'(u)·du/dm = −J'(u).
        let sums = us_grid.map(|u| [ju(u), dju(u) / 2.0, 1.0, 0.0, 0.0]);
        let e = estimate(&coords, &sums, 1.0, 0.0).unwrap();
        assert!((e.estimate - mass(us)).abs() < 1e-12, "{e:?}");
        assert!(e.cost.abs() < 1e-12);
    }

    /// No sign change: no estimate; non-finite sums: none either.
    #[test]
    fn no_minimum_no_estimate() {
        let hyps = [0.1f64, 0.2, 0.3].map(|m| {
            // The massless beam's u = 1/√m (∝ ω₁), dm/du = −2 m^{3/2}.
            Coordinate {
                u: (1.0 / m.sqrt()) as f32,
                dm_du: (-2.0 * m * m.sqrt()) as f32,
                m: m as f32,
            }
        });
        assert!(estimate(&hyps, &[[1.0, 1.0, 1.0, 0.0, 0.0]; 3], 1.0, 0.0).is_none());
        assert!(estimate(&hyps, &[[0.0; SUMS]; 3], 1.0, 0.0).is_none());
        assert!(
            estimate(
                &hyps,
                &[
                    [f32::NAN, -1.0, 1.0, 0.0, 0.0],
                    [f32::NAN, 1.0, 1.0, 0.0, 0.0],
                    [1.0; SUMS]
                ],
                1.0,
                0.0
            )
            .is_none()
        );
        assert!(estimate::<f64>(&[], &[], 1.0, 0.0).is_none());
    }

    /// The profiled sums are those of the residual and the sensitivity with
    /// their weighted means removed, and the offset their residual's mean.
    #[test]
    fn profiling_removes_the_means() {
        let lambda = 0.99f64;
        let mut s = [0.0; SUMS];
        const N: usize = 300;
        let (mut w, mut rs, mut ss) = (0.0, [0.0; N], [0.0; N]);
        for k in 0..N {
            let r = 0.3 + (k as f64 * 0.37).sin();
            let sens = 2.0 + (k as f64 * 0.11).cos();
            s = [
                lambda * s[0] + r * r,
                lambda * s[1] + r * sens,
                lambda * s[2] + sens * sens,
                lambda * s[3] + r,
                lambda * s[4] + sens,
            ];
            w = lambda * w + 1.0;
            rs[k] = r;
            ss[k] = sens;
        }
        let n = N;
        let wt = |k: usize| lambda.powi((n - 1 - k) as i32);
        let rbar = (0..n).map(|k| wt(k) * rs[k]).sum::<f64>() / w;
        let sbar = (0..n).map(|k| wt(k) * ss[k]).sum::<f64>() / w;
        let direct = [
            (0..n).map(|k| wt(k) * (rs[k] - rbar).powi(2)).sum::<f64>(),
            (0..n)
                .map(|k| wt(k) * (rs[k] - rbar) * (ss[k] - sbar))
                .sum::<f64>(),
            (0..n).map(|k| wt(k) * (ss[k] - sbar).powi(2)).sum::<f64>(),
        ];
        let p = profiled(&s, inverse_weight(w));
        for (a, b) in p.iter().zip(&direct) {
            assert!((a - b).abs() < 1e-9 * b.abs().max(1.0), "{p:?} {direct:?}");
        }
        assert!((offset_of(&s, inverse_weight(w)) - rbar).abs() < 1e-12);
        assert_eq!(profiled(&s, 0.0), [s[0], s[1], s[2]]);
        assert!(offset_of(&s, inverse_weight(0.0)).is_nan());
    }

    /// Two hypotheses × two modes of a Tustin-discretised s²a/(s² + ω²)
    /// (undamped, as the bank's), T = 2 ms.
    fn modes() -> [BankMode<f64>; 4] {
        let t = 0.002f64;
        let mode = |w: f64, a: f64| {
            // Tustin with the pole pre-warped: s = (2/T)(z − 1)/(z + 1),
            // the predictor g(z − 1)²/(z² + a1 z + a2), a1 = 2(ω² − K²)/den,
            // a2 = 1: c1 = c0 = 4ω²/den.
            let k = w / (w * t / 2.0).tan();
            let den = k * k + w * w;
            BankMode {
                gain: a * k * k / den,
                c1: 4.0 * w * w / den,
                c0: 4.0 * w * w / den,
                gain_ratio: 1e-3,
                d_c1: -0.1,
                d_c0: -0.1,
            }
        };
        [
            mode(5.0, 1.6),
            mode(60.0, 0.3),
            mode(6.0, 1.6),
            mode(70.0, 0.3),
        ]
    }

    /// Γc of one hypothesis's modes (`ms`) from their states on Δ²θm = `u`.
    fn output<'a>(
        ms: &[BankMode<f64>],
        states: impl Iterator<Item = &'a mut ObserverState<f64>>,
        u: f64,
    ) -> f64 {
        ms.iter().zip(states).map(|(m, s)| predict(m, s, u)).sum()
    }

    /// The delta form is the direct form's transfer function: on the same
    /// θm both give the same Γ̂c (f64), the direct form
    /// y = −a1 y₋₁ − a2 y₋₂ + g(x − 2x₋₁ + x₋₂) written out.
    #[test]
    fn the_delta_form_is_the_direct_form() {
        for m in modes() {
            let (a1, a2) = (m.a1(), m.a2());
            let (mut s, mut hist) = ([0.0; 2], [f64::NAN; 2]);
            let (mut x, mut y) = ([0.0f64; 2], [0.0f64; 2]);
            for k in 0..3000 {
                let th = 0.4 * (k as f64 * 0.003).sin() + if k > 1000 { 0.1 } else { 0.0 };
                let u = second_difference(th, hist);
                hist = [th, hist[0]];
                let delta = predict(&m, &mut s, u);
                let direct = -a1 * y[0] - a2 * y[1] + m.gain * (th - 2.0 * x[0] + x[1]);
                // θm(0) = 0: the direct form's zero history is the delta
                // form's "at rest at the first θm".
                x = [th, x[0]];
                y = [direct, y[0]];
                assert!((delta - direct).abs() < 1e-9, "{k}: {delta} {direct}");
            }
        }
    }

    /// In f32 a mode far below the sampling rate (ω = 1.3 rad/s,
    /// T = 1 ms: c0 = 1.7e-6) keeps its pole: the f32 delta form follows
    /// the f64 one over 10 s of a 1 rad move and the free ringing after it.
    #[test]
    fn a_slow_mode_keeps_its_pole_in_f32() {
        let (w, t, a) = (1.3f64, 1e-3f64, 0.8f64);
        let k = w / (w * t / 2.0).tan();
        let den = k * k + w * w;
        let m64 = BankMode {
            gain: a * k * k / den,
            c1: 4.0 * w * w / den,
            c0: 4.0 * w * w / den,
            gain_ratio: 0.0,
            d_c1: 0.0,
            d_c0: 0.0,
        };
        let m32 = BankMode {
            gain: m64.gain as f32,
            c1: m64.c1 as f32,
            c0: m64.c0 as f32,
            gain_ratio: 0.0,
            d_c1: 0.0,
            d_c0: 0.0,
        };
        let (mut s64, mut s32) = ([0.0f64; 2], [0.0f32; 2]);
        let (mut h64, mut h32) = ([f64::NAN; 2], [f32::NAN; 2]);
        let (mut peak, mut err) = (0.0f64, 0.0f64);
        for i in 0..10_000 {
            let tt = (i as f64 * t).min(1.0);
            let th = 0.5 * (1.0 - (core::f64::consts::PI * tt).cos());
            let y64 = predict(&m64, &mut s64, second_difference(th, h64));
            let y32 = predict(&m32, &mut s32, second_difference(th as f32, h32));
            h64 = [th, h64[0]];
            h32 = [th as f32, h32[0]];
            peak = peak.max(y64.abs());
            err = err.max((y32 as f64 - y64).abs());
        }
        assert!(peak > 0.1, "{peak}");
        assert!(err < 1e-3 * peak, "{err} of {peak}");
    }

    /// With no observer, `rest` puts every predictor at rest whatever its
    /// state: on a ramp of θm (Δ²θm = 0) its output stays 0.
    #[test]
    fn rest_without_an_observer_is_the_ramp_steady_state() {
        let ms = modes();
        let mut state = [[[1.0, -2.0], [3.0, 4.0]]; 4];
        rest(&ms, 2, &mut state, NO_ROW, &[[0.0; 2]; 2]);
        let (x1, v) = (0.3, 1e-3);
        for (m, st) in ms.iter().zip(state.iter_mut()) {
            assert_eq!(st[1], [0.0, 0.0]);
            let mut s = st[0];
            let mut hist = [x1, x1 - v];
            for k in 1..100 {
                let th = x1 + v * k as f64;
                let y = predict(m, &mut s, second_difference(th, hist));
                hist = [th, hist[0]];
                assert!(y.abs() < 1e-12, "{y}");
            }
        }
    }

    /// The observer, started wrong, converges to the arm's state (here the
    /// arm is hypothesis 0's predictor with a state of its own, plus a
    /// second mode it runs open loop), and `rest` then starts hypothesis 0
    /// exactly where the arm is: its predictions match the arm's output.
    #[test]
    fn the_observer_finds_the_arm_and_rest_starts_the_bank_there() {
        let ms = modes();
        let mut arm: [ObserverState<f64>; 2] = [[0.0; 2]; 2];
        let mut obs = arm;
        let mut bank = [[[0.0; 2]; 2]; 4];
        let mut row = NO_ROW;
        let theta = |k: usize| 0.2 * (1.0 - (-(k as f64) * 0.004).exp());
        let mut hist = [f64::NAN; 2];
        // The arm is excited before the observer starts (a disturbance
        // on its first mode the model's input does not explain).
        arm[0] = [0.01, -0.012];
        for k in 0..2000 {
            let th = theta(k);
            let u = second_difference(th, hist);
            hist = [th, hist[0]];
            let g = output(&ms[..2], arm.iter_mut(), u);
            // As the estimator runs them: the observer, then the bank's
            // predictors (from rest: they never see the disturbance), then
            // at a convergence (on row 0, here at k = 100) the observer
            // starts from the bank's predictor of that row.
            observe(&ms, 2, &mut row, &mut obs, u, g, (-0.002f64 / 0.1).exp());
            for (m, s) in ms.iter().zip(bank.iter_mut()) {
                predict(m, &mut s[0], u);
            }
            if k == 100 {
                observer_select(&ms, 2, &bank, &mut row, &mut obs, 0);
            }
        }
        assert_eq!(row, 0);
        for (o, a) in obs.iter().zip(&arm) {
            assert!(
                (o[0] - a[0]).abs() < 1e-9 && (o[1] - a[1]).abs() < 1e-9,
                "{o:?} {a:?}"
            );
        }
        rest(&ms, 2, &mut bank, row, &obs);
        for k in 2000..2500 {
            let th = theta(k);
            let u = second_difference(th, hist);
            hist = [th, hist[0]];
            let g = output(&ms[..2], arm.iter_mut(), u);
            let p = output(&ms[..2], bank.iter_mut().map(|s| &mut s[0]), u);
            assert!((g - p).abs() < 1e-9, "{k}: {g} {p}");
        }
    }

    /// Moving the observer to another row keeps the outputs each mode
    /// stands for; a non-finite state switches it off.
    #[test]
    fn select_keeps_the_outputs_and_a_bad_state_stops_the_observer() {
        let ms = modes();
        let mut obs = [
            predictor_state(&ms[0], [0.02, 0.015]),
            predictor_state(&ms[1], [-0.001, 0.0]),
        ];
        let mut row = 0;
        observer_select(&ms, 2, &[[[0.0; 2]; 2]; 4], &mut row, &mut obs, 1);
        assert_eq!(row, 1);
        let y0 = outputs(&ms[2], obs[0]);
        let y1 = outputs(&ms[3], obs[1]);
        assert!(
            (y0[0] - 0.02).abs() < 1e-12 && (y0[1] - 0.015).abs() < 1e-12,
            "{y0:?}"
        );
        assert!(
            (y1[0] + 0.001).abs() < 1e-12 && y1[1].abs() < 1e-12,
            "{y1:?}"
        );
        observe(&ms, 2, &mut row, &mut obs, f64::NAN, 0.0, 0.98);
        assert_eq!(row, NO_ROW);
        // Off: nothing runs, nothing changes.
        let before = obs;
        observe(&ms, 2, &mut row, &mut obs, 0.1, 0.0, 0.98);
        assert!(
            before
                .iter()
                .flatten()
                .zip(obs.iter().flatten())
                .all(|(a, b)| a.is_nan() == b.is_nan())
        );
        // The nearest row over payload and damping.
        let c = [0.1, 0.2, 0.3].map(|m| Coordinate {
            u: 1.0 / m,
            dm_du: 0.0,
            m,
        });
        assert_eq!(nearest_row(&c, &[], 0.26, f64::NAN), 2);
        assert_eq!(nearest_row(&c, &[0.0, 0.01, 0.02], 0.14, 0.012), 3);
        assert_eq!(nearest_row(&c, &[0.0, 0.01], f64::NAN, f64::NAN), 0);
    }
}
