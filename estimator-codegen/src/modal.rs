//! The outer loop designed on the arm's own modal model: the motor loop,
//! the first bending modes of the beam the file describes (E, I, l, its
//! mass and the row's payload) and the Γc low-pass, with full-state
//! feedback that keeps the paper rule's step and damps the second mode.
//!
//! # Why
//!
//! The observer structure's design model is the massless beam: one mode.
//! On an arm whose second bending mode sits inside the motor loop's band
//! (ω₂ α ≲ 2, common for long or light arms) the loop's Γc path moves that
//! mode, and with the phase of M(jω) = 1/(1 + jαω)² it takes damping from
//! it: no observer bandwidth of a one-mode model fixes that, because the
//! model does not have the mode. A model that has it can place it.
//!
//! # The design
//!
//! State `[θm, θ̇m, δ₁, δ̇₁, g1, g2, δ₂, δ̇₂, …]`, δ_j = τ_j q_j the mode's
//! share of the tip angle (θt = θm + Σ δ_j), `g` the Γc low-pass at ω_p
//! inside the model (as in the one-mode design model, whose state this
//! extends: its first six states mean the same thing). Sampled at T with
//! θm_ref held.
//!
//! - **State feedback** on the motor and the modes (not on g, which the
//!   plant does not feel): the closed loop's poles are [`target_poles`]
//!   (a near-double real dominant pair set by t_s, a fast pair, each
//!   higher mode at its own frequency with damping ζ_a). Single input, so Ackermann's
//!   formula, in the delta-operator form that stays conditioned at a short
//!   period ([`place`]); the placed poles are checked afterwards (a design
//!   whose poles miss is dropped, never used).
//! - **Observer**: the steady-state Kalman gain of the whole model (the
//!   recovery form of [`crate::controller::observer_ltr`], any size).
//! - The row's law is `θm_ref = (1 + K₀) θt_ref − K x̂`: at rest θm = θt =
//!   θt_ref. Written as the runtime's PD on the estimated tip plus a
//!   correction, `kp = K₀`, `kv = K₁`, `extra = K − [kp, kv, kp, kv, 0, …]`.

use model_derive::Model;
use model_derive::gains::Gains;
use nalgebra::{Complex, DMatrix, DVector};
use simulator::{PlantConfig, PlantKind};

use crate::controller::{OBSERVER_STATES, ObserverDesign};

/// The sampled modal design model of one row.
#[derive(Clone, Debug)]
pub struct ModalModel {
    /// Transition over T.
    pub phi: DMatrix<f64>,
    /// Input column of θm_ref.
    pub gamma: DVector<f64>,
    /// Modes `(ω_j, τ_j γ_j, κ_j/τ_j)` in the model.
    pub modes: Vec<[f64; 3]>,
}

impl ModalModel {
    /// Number of states.
    pub fn order(&self) -> usize {
        self.phi.nrows()
    }
}

/// Index of mode `j`'s δ (0-based) in the state.
pub fn mode_index(j: usize) -> usize {
    if j == 0 { 2 } else { 6 + 2 * (j - 1) }
}

/// Builds the modal design model of `model` at `payload` with `count`
/// modes of the distributed beam (the massless beam's one mode when the
/// file's beam has no mass) and the Γc low-pass at `omega_p`.
pub fn modal_model(
    model: &Model,
    payload: f64,
    alpha: f64,
    count: usize,
    omega_p: f64,
) -> Option<ModalModel> {
    let beam = model.plant_beam();
    let kind = if model.beam.mass > 0.0 && count > 1 {
        PlantKind::Distributed(count)
    } else {
        PlantKind::Single
    };
    let cfg = PlantConfig::new(beam, payload, kind);
    let md = simulator::modes(&cfg).ok()?;
    let mut modes = Vec::new();
    for m in &md {
        if m.tip == 0.0 || !m.tip.is_finite() {
            return None;
        }
        modes.push([m.omega, m.tip * m.gamma, m.root_moment / m.tip]);
    }
    let n = 4 + 2 * modes.len();
    let ia2 = 1.0 / (alpha * alpha);
    // Continuous system augmented with the held input: [[A, B], [0, 0]].
    let mut a = DMatrix::<f64>::zeros(n + 1, n + 1);
    a[(0, 1)] = 1.0;
    a[(1, 0)] = -ia2;
    a[(1, 1)] = -2.0 * alpha * ia2;
    a[(1, n)] = ia2;
    for (j, &[w, tg, k]) in modes.iter().enumerate() {
        let i = mode_index(j);
        a[(i, i + 1)] = 1.0;
        // δ̈_j = −ω_j² δ_j − τ_j γ_j θ̈m
        for col in 0..=n {
            a[(i + 1, col)] = -tg * a[(1, col)];
        }
        a[(i + 1, i)] -= w * w;
        // g1' = ω_p(Γc − g1), Γc = −Σ κ_j/τ_j δ_j
        a[(4, i)] = -k * omega_p;
    }
    a[(4, 4)] = -omega_p;
    a[(5, 4)] = omega_p;
    a[(5, 5)] = -omega_p;
    // Balance before the exponential: rates by their frequency, g by c.
    let c = modes[0][2].abs().max(1e-300);
    let mut scale = vec![1.0; n + 1];
    scale[1] = alpha;
    for (j, &[w, _, _]) in modes.iter().enumerate() {
        scale[mode_index(j) + 1] = 1.0 / w;
    }
    scale[4] = 1.0 / c;
    scale[5] = 1.0 / c;
    let t = model.period;
    let m = DMatrix::from_fn(n + 1, n + 1, |i, j| a[(i, j)] * scale[i] / scale[j] * t);
    let e = m.exp();
    let e = DMatrix::from_fn(n + 1, n + 1, |i, j| e[(i, j)] * scale[j] / scale[i]);
    if e.iter().any(|v| !v.is_finite()) {
        return None;
    }
    Some(ModalModel {
        phi: e.view((0, 0), (n, n)).into_owned(),
        gamma: e.view((0, n), (n, 1)).column(0).into_owned(),
        modes,
    })
}

/// The indices of the plant's states (all but the low-pass's).
fn plant_indices(n: usize) -> Vec<usize> {
    (0..n).filter(|&i| i != 4 && i != 5).collect()
}

/// Full-state feedback `K` (u = −K x + …) placing the plant part's poles
/// at `poles` (discrete, conjugates adjacent); zero on g. `None` when the
/// placement is singular or misses a pole.
///
/// Ackermann's formula on the sampled system itself is hopeless at a short
/// period: Φ ≈ I + A T and the columns Φᵏ Γ of its controllability matrix
/// differ by O(T). It is applied instead to the delta-operator form
/// (Φ − I)/T, Γ/T, whose eigenvalues (z − 1)/T are near the continuous
/// poles, in coordinates scaled by each state's own frequency (rates by
/// 1/ω), and every placed pole is checked afterwards.
pub fn place(mm: &ModalModel, poles: &[Complex<f64>], period: f64) -> Option<DVector<f64>> {
    let n = mm.order();
    let idx = plant_indices(n);
    let np = idx.len();
    if poles.len() != np {
        return None;
    }
    // Scaled coordinates x = S ξ: θ̇m by 1/α-ish, each δ̇_j by ω_j.
    let mut scale = vec![1.0; np];
    let w_motor = mm.modes.iter().map(|m| m[0]).fold(1.0 / period, f64::min);
    scale[1] = w_motor;
    for (j, m) in mm.modes.iter().enumerate() {
        let i = mode_index(j);
        let pos = idx.iter().position(|&v| v == i + 1)?;
        scale[pos] = m[0];
    }
    let a = DMatrix::from_fn(np, np, |i, j| {
        let v = mm.phi[(idx[i], idx[j])] - if i == j { 1.0 } else { 0.0 };
        v / period / scale[i] * scale[j]
    });
    let b = DVector::from_fn(np, |i, _| mm.gamma[idx[i]] / period / scale[i]);
    let targets: Vec<Complex<f64>> = poles.iter().map(|z| (z - 1.0) / period).collect();
    // Controllability matrix with each column normalised: column j is
    // aʲ b / P_j, P_j = Π_{k≤j} ν_k, so eₙᵀ C⁻¹ = (1/P_{n−1}) eₙᵀ C_n⁻¹.
    let mut ctrb = DMatrix::<f64>::zeros(np, np);
    let mut col = b.clone();
    let mut log_prod = 0.0;
    for j in 0..np {
        let norm = col.norm();
        if !(norm > 0.0 && norm.is_finite()) {
            return None;
        }
        log_prod += norm.ln();
        let unit = &col / norm;
        ctrb.set_column(j, &unit);
        col = &a * unit;
    }
    let id = DMatrix::<f64>::identity(np, np);
    // The targets' characteristic polynomial of a, divided by P_{n−1}
    // factor by factor so that it stays O(1).
    let per = (log_prod / np as f64).exp();
    let an = &a / per;
    let mut p = id.clone();
    let mut i = 0;
    while i < targets.len() {
        let s = targets[i] / per;
        if s.im.abs() > 0.0 && i + 1 < targets.len() {
            p *= &an * &an - &an * (2.0 * s.re) + &id * s.norm_sqr();
            i += 2;
        } else {
            p *= &an - &id * s.re;
            i += 1;
        }
    }
    let inv = ctrb.lu().try_inverse()?;
    let last = inv.row(np - 1).into_owned();
    let kx = last * p;
    // Back to physical coordinates: u = −K_ξ ξ = −K_ξ S⁻¹ x.
    let kp = DMatrix::from_fn(1, np, |_, j| kx[(0, j)] / scale[j]);
    if kp.iter().any(|v| !v.is_finite()) {
        return None;
    }
    // Check: the placed poles, each near its target in s.
    let phi = DMatrix::from_fn(np, np, |i, j| mm.phi[(idx[i], idx[j])]);
    let gam = DVector::from_fn(np, |i, _| mm.gamma[idx[i]]);
    let cl = &phi - &gam * &kp;
    let got: Vec<Complex<f64>> = simulator::eigenvalues(&cl)
        .iter()
        .map(|z| (z - 1.0) / period)
        .collect();
    for s in &targets {
        let best = got
            .iter()
            .map(|g| (g - s).norm())
            .fold(f64::INFINITY, f64::min);
        if best > 1e-4 * s.norm().max(1e-6) {
            return None;
        }
    }
    let mut k = DVector::<f64>::zeros(n);
    for (i, &j) in idx.iter().enumerate() {
        k[j] = kp[(0, i)];
    }
    Some(k)
}

/// The poles the state feedback places, continuous: the motor and the
/// first mode as a dominant pair near −`p` (ζ = 1, the paper rule's
/// choice: no overshoot) and a fast pair near −`f`, each pair split by
/// ±5 % (a repeated pole is the placement's ill-conditioned case); each
/// higher mode at its own ω with damping `zeta_a`; sampled at T.
///
/// Measured on the seeded family against two real poles an octave apart
/// (−p, −2p, which a plant a few per cent off cannot split into a complex
/// pair): the near-double pair verified as many tables or more.
pub fn target_poles(
    model: &Model,
    mm: &ModalModel,
    p: f64,
    f: f64,
    zeta_a: f64,
) -> Vec<Complex<f64>> {
    let t = model.period;
    let re = |s: f64| Complex::new((s * t).exp(), 0.0);
    let mut out = vec![re(-f * 1.05), re(-f / 1.05), re(-p * 1.05), re(-p / 1.05)];
    for &[w, _, _] in mm.modes.iter().skip(1) {
        let s = Complex::new(-zeta_a * w, w * (1.0 - zeta_a * zeta_a).sqrt());
        let z = (s * t).exp();
        out.push(z);
        out.push(z.conj());
    }
    out
}

/// Steady-state current-estimator Kalman gain (N × 2) of `mm` with process
/// noise `q`·ΓΓᵀ, measurement variances 1 on θm and `rho`·c² on g2.
pub fn kalman(mm: &ModalModel, q: f64, rho: f64) -> Option<DMatrix<f64>> {
    let c0 = mm.modes[0][2];
    crate::controller::kalman_gain(&mm.phi, &mm.gamma, q, rho * c0 * c0)
}

/// The parameters of one modal row (reported in `derive_report.json`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ModalDesign {
    /// The dominant double pole −p, rad/s (placed at −p·1.05 and −p/1.05).
    pub settling_pole: f64,
    /// The fast double pole −f, rad/s (likewise split).
    pub fast_pole: f64,
    /// Damping placed on each higher mode.
    pub zeta_a: f64,
    /// The design model's mode frequencies ω_j, rad/s.
    pub modes: Vec<f64>,
    /// `[q, ρ]` of the Kalman observer ([`kalman`]).
    pub kalman: [f64; 2],
}

/// One row of the modal design: the state feedback placing
/// [`target_poles`]`(p, f, zeta_a)` and the Kalman observer `(q, ρ)` on the
/// [`modal_model`] with [`MODAL_MODES`] modes, written as the runtime's
/// row: `(Kp, Kv)` and the observer with its feedback. `None` when the
/// model cannot be built or the placement fails.
#[allow(clippy::too_many_arguments)]
pub fn modal_row(
    model: &Model,
    payload: f64,
    alpha: f64,
    omega_p: f64,
    p: f64,
    f: f64,
    zeta_a: f64,
    q: f64,
    rho: f64,
) -> Option<(Gains, ObserverDesign)> {
    let mm = modal_model(model, payload, alpha, MODAL_MODES, omega_p)?;
    let n = mm.order();
    if n > OBSERVER_STATES {
        return None;
    }
    let poles = target_poles(model, &mm, p, f, zeta_a);
    let k = place(&mm, &poles, model.period)?;
    let l = kalman(&mm, q, rho)?;
    let gains = Gains { kp: k[0], kv: k[1] };
    let pd = [k[0], k[1], k[0], k[1], 0.0, 0.0, k[0], k[1]];
    // The slowest pole of the error dynamics, as ω and ζ (reported).
    let mut c = DMatrix::<f64>::zeros(2, n);
    c[(0, 0)] = 1.0;
    c[(1, 5)] = 1.0;
    let err = (DMatrix::<f64>::identity(n, n) - &l * &c) * &mm.phi;
    let (omega_d, zeta_d) =
        crate::controller::slowest_pole(simulator::eigenvalues(&err), model.period)?;
    let obs = ObserverDesign {
        omega_d,
        zeta_d,
        recovery: None,
        modal: Some(ModalDesign {
            settling_pole: p,
            fast_pole: f,
            zeta_a,
            modes: mm.modes.iter().map(|m| m[0]).collect(),
            kalman: [q, rho],
        }),
        order: n,
        phi: std::array::from_fn(|i| {
            std::array::from_fn(|j| if i < n && j < n { mm.phi[(i, j)] } else { 0.0 })
        }),
        gamma: std::array::from_fn(|i| if i < n { mm.gamma[i] } else { 0.0 }),
        gain: std::array::from_fn(|i| {
            if i < n {
                [l[(i, 0)], l[(i, 1)]]
            } else {
                [0.0; 2]
            }
        }),
        feedback: std::array::from_fn(|i| if i < n { k[i] - pd[i] } else { 0.0 }),
    };
    Some((gains, obs))
}

/// Modes of the modal design model: the runtime's observer has room for two.
pub const MODAL_MODES: usize = 2;
