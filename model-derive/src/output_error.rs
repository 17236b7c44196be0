//! The output-error estimator's model (`oe`, the default): the loaded arm's
//! modal form θm → Γc at a bank of payload hypotheses, with its derivative
//! in the payload.
//!
//! # Why output error
//! The equation-error estimators (Eq. 5 filtered: ratio, lsq, iv) see the
//! strain-gauge noise v through F·(1 + m l s² g12): coloured and amplified,
//! and in closed loop correlated with θm through the controller. The
//! residual Γc − Γ̂c(m) of a predictor driven by the (noise-free) encoder
//! signal is v itself — white, and independent of the past θm even in
//! closed loop — so least squares on it is the maximum-likelihood estimate,
//! whose variance approaches the Cramér–Rao bound.
//!
//! # The loaded lumped model
//! Masses m_b/(n−1) at x_i = i·l/n, i < n, and the payload m at the tip
//! x_n = l (the paper's lumped model, `crate::lumped`: the tip node of G is
//! massless). In the angles θ_i of the masses seen from the hub,
//!
//! M θ̈ + K_θ (θ − θm·1) = 0,  Γc = 1ᵀ M θ̈,
//!
//! M = diag(m_i x_i²), K_θ = diag(x) K diag(x) = (EI/l³)·diag(x²)·A_n
//! (symmetric; K the clamped beam's stiffness). With the M-orthonormal modes
//! φ_k of the symmetric-definite pencil (K_θ, M), γ_k = φ_kᵀ M 1 and
//! Σ γ_k² = 1ᵀ M 1:
//!
//! Γc/θm = s² Σ_k a_k/(s² + ω_k²),  a_k = γ_k² ω_k²
//!
//! (n = 1: c s²/(s² + c/(m l²)), Eqs. 25–26). Each term is one biquad, so the
//! predictor is a parallel bank: no zeros to find, no high-order polynomial.
//! The derivative in m: ∂(Γc/θm)/∂m = s² Σ_k [a_k'/(s² + ω_k²) −
//! a_k (ω_k²)'/(s² + ω_k²)²]: each mode's predictor output y_k, scaled, minus
//! y_k through one more resonator 1/(s² + ω_k²). a_k' and (ω_k²)' by a central
//! difference of two eigen-solves (relative step 1e-6; the modes are smooth
//! and simple in m).

use crate::lumped::Lumped;
use crate::model::{BeamModel, Model};
use crate::roots::C64;
use nalgebra::{ComplexField, DMatrix};

/// One loaded mode at one payload.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct LoadedMode {
    /// ω_k², rad²/s².
    pub omega2: f64,
    /// a_k = γ_k² ω_k², N m/rad.
    pub weight: f64,
    /// ∂ω_k²/∂m, rad²/(s² kg).
    pub d_omega2: f64,
    /// ∂a_k/∂m, N m/(rad kg).
    pub d_weight: f64,
    /// The mode's damping ratio ζ_k (independent of the payload).
    pub zeta: f64,
}

/// The loaded modes (ω_k², a_k), ascending, of the model's lumped beam with
/// tip mass `payload` (kg, > 0).
pub fn modal_form(model: &Model, lumped: &Lumped, payload: f64) -> Result<Vec<(f64, f64)>, String> {
    let n = lumped.n;
    let l = model.beam.length;
    let ei = model.beam.ei;
    check_payload(payload)?;
    let a = lumped.a_n.to_f64();
    let x = |i: usize| (i + 1) as f64 * l / n as f64;
    let mass = |i: usize| {
        if i + 1 == n {
            payload
        } else {
            model.beam.mass / (n as f64 - 1.0)
        }
    };
    // K_θ = (EI/l³) diag(x²) A_n, symmetrised against rounding.
    let kt = DMatrix::from_fn(n, n, |i, j| ei / l.powi(3) * x(i) * x(i) * a[i * n + j]);
    let kt = (&kt + kt.transpose()) * 0.5;
    // M^{-1/2} K_θ M^{-1/2}.
    let msq: Vec<f64> = (0..n).map(|i| (mass(i) * x(i) * x(i)).sqrt()).collect();
    let b = DMatrix::from_fn(n, n, |i, j| kt[(i, j)] / (msq[i] * msq[j]));
    if b.iter().any(|v| !v.is_finite()) {
        return Err(format!(
            "the loaded beam's matrices are not finite at payload {payload} kg"
        ));
    }
    let eig = b.symmetric_eigen();
    let mut modes: Vec<(f64, f64)> = (0..n)
        .map(|k| {
            let psi = eig.eigenvectors.column(k);
            // γ_k = φ_kᵀ M 1 = ψ_kᵀ M^{1/2} 1.
            let gamma: f64 = (0..n).map(|i| psi[i] * msq[i]).sum();
            let w2 = eig.eigenvalues[k];
            (w2, gamma * gamma * w2)
        })
        .collect();
    modes.sort_by(|p, q| p.0.total_cmp(&q.0));
    check_modes(&modes, payload)?;
    Ok(modes)
}

fn check_payload(payload: f64) -> Result<(), String> {
    if !(payload.is_finite() && payload > 0.0) {
        return Err(format!(
            "payload hypothesis {payload} kg is not a positive number"
        ));
    }
    Ok(())
}

fn check_modes(modes: &[(f64, f64)], payload: f64) -> Result<(), String> {
    if modes
        .iter()
        .any(|&(w2, a)| !(w2.is_finite() && w2 > 0.0 && a.is_finite()))
    {
        return Err(format!(
            "the loaded beam at payload {payload} kg has a non-positive or non-finite mode"
        ));
    }
    Ok(())
}

/// The first `count` loaded modes (ω_k², a_k) of the distributed
/// Euler–Bernoulli beam (`[estimator] beam_model = "distributed"`): uniform
/// mass m_b over l, clamped at the hub, point payload at the tip, with the
/// rigid-body inertia J = m_b l²/3 + m l² about the hub.
///
/// The modes are the simulator's (`simulator::modes`: the clamped–mass
/// frequency equation of §4.3 solved to the last bit, participations
/// γ_k = ∫ρA x φ_k dx + m l φ_k(l) by Gauss–Legendre quadrature of the mode
/// shapes), and a_k = κ_k γ_k = ω_k² γ_k² (κ_k = EI φ_k''(0), the root
/// moment of mode k): Γc/θm = s² Σ_k a_k/(s² + ω_k²) over all k, with
/// Σ_k γ_k² = J.
pub fn distributed_modal_form(
    model: &Model,
    payload: f64,
    count: usize,
) -> Result<(Vec<(f64, f64)>, f64), String> {
    check_payload(payload)?;
    let l = model.beam.length;
    let cfg = simulator::PlantConfig::new(
        simulator::Beam {
            length: l,
            ei: model.beam.ei,
            beam_mass: model.beam.mass,
        },
        payload,
        simulator::PlantKind::Distributed(count.clamp(1, simulator::MAX_ORDER)),
    );
    let modes = simulator::modes(&cfg)
        .map_err(|e| format!("the distributed beam's modes at payload {payload} kg: {e}"))?;
    let out: Vec<(f64, f64)> = modes
        .iter()
        .map(|m| (m.omega * m.omega, m.omega * m.omega * m.gamma * m.gamma))
        .collect();
    check_modes(&out, payload)?;
    let inertia = model.beam.mass * l * l / 3.0 + payload * l * l;
    Ok((out, inertia))
}

/// How many modes past the kept ones the distributed form computes for its
/// residual mode (their Σ γ²/ω² falls as k⁻⁸: 12 more are exact to rounding).
const DISTRIBUTED_TAIL: usize = 12;

/// The reduced modal form of the model's bank beam (`estimator.beam_model`):
/// the first `keep` loaded modes as they are, the others merged into one
/// residual mode ([`reduced_modal_form`] for the lumped beam; for the
/// distributed beam the residual keeps the inertia J − Σ_{k≤keep} γ_k² of
/// *all* the higher modes, to infinity, and their Σ γ_k²/ω_k²).
pub fn bank_modal_form(
    model: &Model,
    payload: f64,
    keep: usize,
) -> Result<Vec<(f64, f64)>, String> {
    match model.estimator.beam_model {
        BeamModel::Lumped => {
            reduced_modal_form(model, &Lumped::new(model.beam.masses), payload, keep)
        }
        BeamModel::Distributed => {
            let (modes, inertia) = distributed_modal_form(model, payload, keep + DISTRIBUTED_TAIL)?;
            let (low, high) = modes.split_at(keep.min(modes.len()));
            let kept: f64 = low.iter().map(|(w2, a)| a / w2).sum();
            let j = inertia - kept;
            let j2: f64 = high.iter().map(|(w2, a)| a / (w2 * w2)).sum();
            let mut out = low.to_vec();
            if j > 0.0 && j2 > 0.0 {
                let omega2 = j / j2;
                out.push((omega2, j * omega2));
            }
            check_modes(&out, payload)?;
            Ok(out)
        }
    }
}

/// [`modal_form`] with the derivatives in the payload (every mode, undamped).
pub fn loaded_modes(
    model: &Model,
    lumped: &Lumped,
    payload: f64,
) -> Result<Vec<LoadedMode>, String> {
    let h = 1e-6 * payload;
    let mid = modal_form(model, lumped, payload)?;
    let lo = modal_form(model, lumped, payload - h)?;
    let hi = modal_form(model, lumped, payload + h)?;
    Ok(with_derivatives(&mid, &lo, &hi, h, |_| 0.0))
}

fn with_derivatives(
    mid: &[(f64, f64)],
    lo: &[(f64, f64)],
    hi: &[(f64, f64)],
    h: f64,
    zeta: impl Fn(usize) -> f64,
) -> Vec<LoadedMode> {
    (0..mid.len())
        .map(|k| LoadedMode {
            omega2: mid[k].0,
            weight: mid[k].1,
            d_omega2: (hi[k].0 - lo[k].0) / (2.0 * h),
            d_weight: (hi[k].1 - lo[k].1) / (2.0 * h),
            zeta: zeta(k),
        })
        .collect()
}

/// The modal form reduced for the bank: the first `keep` loaded modes as
/// they are, the others (modes above the band the sampled data can carry)
/// merged into one residual mode (Ω², A) that keeps their inertia
/// Σ a_k/ω_k² and their next low-frequency term Σ a_k/ω_k⁴ exactly (the
/// first two terms of s²a/(s² + ω²) = (a/ω²)s² − (a/ω⁴)s⁴ + …), so the
/// prediction for a smooth θm is unchanged to O(s⁶) while the bank's work
/// drops from n to keep + 1 sections per hypothesis.
pub fn reduced_modal_form(
    model: &Model,
    lumped: &Lumped,
    payload: f64,
    keep: usize,
) -> Result<Vec<(f64, f64)>, String> {
    let modes = modal_form(model, lumped, payload)?;
    if keep >= modes.len() {
        return Ok(modes);
    }
    let (low, high) = modes.split_at(keep);
    let j: f64 = high.iter().map(|(w2, a)| a / w2).sum();
    let j2: f64 = high.iter().map(|(w2, a)| a / (w2 * w2)).sum();
    let omega2 = j / j2;
    let mut out = low.to_vec();
    out.push((omega2, j * omega2));
    Ok(out)
}

/// [`bank_modal_form`] with the derivatives in the payload and each mode's
/// damping: `zeta` for every mode (a row of an estimating bank), or `None`
/// for the file's `beam.damping` (mode k its entry k; the residual mode the
/// entry after the kept modes).
pub fn bank_modes(
    model: &Model,
    payload: f64,
    keep: usize,
    zeta: Option<f64>,
) -> Result<Vec<LoadedMode>, String> {
    let h = 1e-6 * payload;
    let mid = bank_modal_form(model, payload, keep)?;
    let lo = bank_modal_form(model, payload - h, keep)?;
    let hi = bank_modal_form(model, payload + h, keep)?;
    if lo.len() != mid.len() || hi.len() != mid.len() {
        return Err(format!(
            "the bank's modal form changes size near payload {payload} kg"
        ));
    }
    Ok(with_derivatives(&mid, &lo, &hi, h, |k| {
        zeta.unwrap_or_else(|| model.beam.damping.zeta(k))
    }))
}

/// How many loaded modes the bank keeps as they are: the file's
/// `estimator.modes`, or those below half the Nyquist frequency π/(2T) at
/// the lightest hypothesis (where they are highest), at least one; the rest
/// are merged ([`bank_modal_form`]).
pub fn modes_to_keep(model: &Model, lightest: f64) -> Result<usize, String> {
    if let Some(k) = model.estimator.modes {
        return Ok(k);
    }
    let limit = std::f64::consts::PI / (2.0 * model.period);
    let modes = match model.estimator.beam_model {
        BeamModel::Lumped => modal_form(model, &Lumped::new(model.beam.masses), lightest)?,
        BeamModel::Distributed => {
            distributed_modal_form(model, lightest, crate::model::MAX_BANK_MODES)?.0
        }
    };
    Ok(modes
        .iter()
        .filter(|(w2, _)| w2.sqrt() < limit)
        .count()
        .clamp(1, crate::model::MAX_BANK_MODES))
}

/// One mode's discrete predictor and the exact derivative of its
/// coefficients in the payload.
///
/// The predictor of s² a/(s² + 2ζωs + ω²) is g(z − 1)²/(z² + a1 z + a2):
/// Tustin with the pole pre-warped to the mode (the sampled resonance rings
/// at exactly ω_k; modes above π/(2T) keep the plain bilinear map, which
/// sends any ω below π/T and keeps its quasi-static part a·s²/ω² right,
/// where tan(ωT/2) would blow up or change sign) and the numerator rescaled
/// so that the low-frequency behaviour a s²/ω² (the rigid-body inertia) is
/// kept exactly.
///
/// The bank needs ∂ŷ/∂m of the predictor it actually runs, so the
/// derivative is that of the *discrete* section: with A(z) = z² + a1 z + a2,
/// ∂/∂m [g(z−1)²/A] = (g'/g)·ŷ − ŷ·(a1' z + a2')/A — the predictor's output
/// scaled, minus that output through one strictly proper section with the
/// same poles. g', a1', a2' by the chain rule through ω² and a, with
/// ∂/∂ω² by a complex step (exact to rounding, no difference quotient).
///
/// The run-time sections are in delta form (`runtime::bank`): A(z) =
/// (z − 1)² + c1 (z − 1) + c0 with c1 = A'(1) = a1 + 2 and c0 = A(1) =
/// 1 + a1 + a2, each computed from its own closed form, c1 =
/// 4ω_p(ω_p + ζK)/den and c0 = 4ω_p²/den, not from a1 and a2: for a mode
/// far below the sampling rate a1 ≈ −2 and a2 ≈ 1, and c0 ≈ (ω_pT)² would be
/// lost to cancellation in f32.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ModeSection {
    /// g.
    pub gain: f64,
    /// a1.
    pub a1: f64,
    /// a2 (1 for an undamped mode: the pole on the unit circle).
    pub a2: f64,
    /// g'/g, 1/kg.
    pub gain_ratio: f64,
    /// ∂a1/∂m, 1/kg.
    pub d_a1: f64,
    /// ∂a2/∂m, 1/kg.
    pub d_a2: f64,
    /// c1 = a1 + 2 (delta form).
    pub c1: f64,
    /// c0 = 1 + a1 + a2 (delta form).
    pub c0: f64,
    /// ∂c1/∂m = ∂a1/∂m, 1/kg.
    pub d_c1: f64,
    /// ∂c0/∂m = ∂a1/∂m + ∂a2/∂m, 1/kg.
    pub d_c0: f64,
}

/// The coefficients of one mode's section at ω² = `w2`: real, or complex
/// for the complex step.
struct SectionOf<T> {
    g_per_a: T,
    a1: T,
    a2: T,
    c1: T,
    c0: T,
}

/// [`SectionOf`] a mode with ω² = `w2`.
fn section_of<T: ComplexField<RealField = f64>>(w2: T, zeta: f64, period: f64) -> SectionOf<T> {
    let k = 2.0 / period;
    let w = w2.clone().sqrt();
    let half = w.clone() * T::from_real(period / 2.0);
    let wp = if half.clone().real() < std::f64::consts::FRAC_PI_4 {
        half.tan() * T::from_real(k)
    } else {
        w
    };
    let wp2 = wp.clone() * wp.clone();
    let k2 = T::from_real(k * k);
    let damp = wp.clone() * T::from_real(2.0 * zeta * k);
    let den = k2.clone() + damp.clone() + wp2.clone();
    let a1 = (wp2.clone() - k2.clone()) * T::from_real(2.0) / den.clone();
    let a2 = (k2.clone() - damp + wp2.clone()) / den.clone();
    // A(z)·den = den z² + 2(ω_p² − K²) z + (K² − 2ζω_pK + ω_p²):
    // A(1) = 4ω_p²/den, A'(1) = 4ω_p(ω_p + ζK)/den.
    let c0 = wp2.clone() * T::from_real(4.0) / den.clone();
    let c1 = wp.clone() * (wp + T::from_real(zeta * k)) * T::from_real(4.0) / den.clone();
    // Predictor: a·(wp²/ω²)·s²/(s² + 2ζwp s + wp²) → g = a (wp²/ω²) K²/den.
    let g_per_a = wp2 / w2 * k2 / den;
    SectionOf {
        g_per_a,
        a1,
        a2,
        c1,
        c0,
    }
}

/// [`ModeSection`] of `mode` at period T.
pub fn mode_section(mode: &LoadedMode, period: f64) -> ModeSection {
    let s = section_of(mode.omega2, mode.zeta, period);
    // Complex step in ω²: Im f(x + ih)/h = f'(x) + O(h²), no cancellation.
    let step = 1e-20 * mode.omega2;
    let d = section_of(C64::new(mode.omega2, step), mode.zeta, period);
    let dw = |v: C64| v.im / step * mode.d_omega2 + 0.0;
    // `+ 0.0` writes an exact zero (an undamped a2') as +0 in reports.
    ModeSection {
        gain: mode.weight * s.g_per_a,
        a1: s.a1,
        a2: s.a2,
        gain_ratio: mode.d_weight / mode.weight
            + d.g_per_a.im / step / s.g_per_a * mode.d_omega2
            + 0.0,
        d_a1: dw(d.a1),
        d_a2: dw(d.a2),
        c1: s.c1,
        c0: s.c0,
        d_c1: dw(d.c1),
        d_c0: dw(d.c0),
    }
}

/// [`mode_section`] as full sections `[b0, b1, b2, a1, a2]`: the predictor
/// g(z−1)²/A and the derivative's section (a1' z + a2')/A, for reports and
/// tests.
pub fn mode_sections(mode: &LoadedMode, period: f64) -> ([f64; 5], [f64; 5]) {
    mode_sections_of(&mode_section(mode, period))
}

/// The full sections `[b0, b1, b2, a1, a2]` of a [`ModeSection`].
pub fn mode_sections_of(m: &ModeSection) -> ([f64; 5], [f64; 5]) {
    (
        [m.gain, -2.0 * m.gain, m.gain, m.a1, m.a2],
        [0.0, m.d_a1, m.d_a2, m.a1, m.a2],
    )
}

/// Log-spaced hypotheses over [lo, hi] (K ≥ 2).
pub fn hypotheses(lo: f64, hi: f64, k: usize) -> Vec<f64> {
    let k = k.max(2);
    let r = (hi / lo).ln();
    (0..k)
        .map(|i| lo * (r * i as f64 / (k - 1) as f64).exp())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(n: usize) -> Model {
        Model::from_str_named(
            &format!(
                "[beam]\nlength = 0.7\nyoungs_modulus = 123e9\nsecond_moment = 3.02e-12\nmasses = {n}\nmass = 0.0069\n[sampling]\nperiod = 0.002\n[filter]\ncutoff = 10.0\n"
            ),
            "t.toml",
            "t",
        )
        .unwrap()
    }

    /// n = 1: one mode, ω² = c/(m l²), a = c (Eqs. 25–26).
    #[test]
    fn single_mass_is_the_papers_plant() {
        let m = model(1);
        let modes = modal_form(&m, &Lumped::new(1), 0.06).unwrap();
        let c = 3.0 * m.beam.ei / m.beam.length;
        assert_eq!(modes.len(), 1);
        assert!((modes[0].0 - c / (0.06 * 0.49)).abs() < 1e-10 * modes[0].0);
        assert!((modes[0].1 - c).abs() < 1e-12 * c);
        let d = loaded_modes(&m, &Lumped::new(1), 0.06).unwrap();
        // ∂ω²/∂m = −ω²/m; a does not depend on m.
        assert!((d[0].d_omega2 + modes[0].0 / 0.06).abs() < 1e-6 * modes[0].0 / 0.06);
        assert!(d[0].d_weight.abs() < 1e-6 * c / 0.06);
    }

    /// The modal form equals Eq. 5 closed at the tip: Γc/θm = (g21 − m l s²
    /// det G)/(1 + m l s² g12) with the derivation's exact g_ij, at complex s.
    #[test]
    fn the_modal_form_is_eq_5_closed_at_the_tip() {
        use crate::roots::C64;
        for n in 1..=6 {
            let m = model(n);
            let d = crate::estimator::derive(&m, crate::model::Form::Stable).unwrap();
            let lumped = Lumped::new(n);
            for p in [0.02, 0.1, 0.3] {
                let modes = modal_form(&m, &lumped, p).unwrap();
                for s in [
                    C64::new(0.3, 2.0),
                    C64::new(-1.0, 15.0),
                    C64::new(2.0, 70.0),
                ] {
                    let modal: C64 = modes.iter().map(|&(w2, a)| s * s * a / (s * s + w2)).sum();
                    let l = m.beam.length;
                    let g12 = d.g[0][1].eval_exact(s);
                    let g21 = d.g[1][0].eval_exact(s);
                    let det = d.det_g.eval_exact(s);
                    let eq5 = (g21 - det * s * s * (p * l))
                        / (C64::new(1.0, 0.0) + g12 * s * s * (p * l));
                    assert!(
                        (modal - eq5).norm() < 1e-8 * eq5.norm(),
                        "n = {n}, m = {p}, s = {s}: {modal} vs {eq5}"
                    );
                }
            }
        }
    }

    /// The reduced form keeps the inertia and the next term of the merged
    /// modes exactly, and the response below the kept band to 1e-3.
    #[test]
    fn the_residual_mode_keeps_the_low_frequency_response() {
        use crate::roots::C64;
        let m = model(8);
        let lumped = Lumped::new(8);
        let full = modal_form(&m, &lumped, 0.05).unwrap();
        let keep = modes_to_keep(&m, 0.05).unwrap();
        assert!((1..8).contains(&keep), "{keep}");
        let red = reduced_modal_form(&m, &lumped, 0.05, keep).unwrap();
        assert_eq!(red.len(), keep + 1);
        let sum = |v: &[(f64, f64)], p: i32| v.iter().map(|(w2, a)| a / w2.powi(p)).sum::<f64>();
        assert!((sum(&full, 1) - sum(&red, 1)).abs() < 1e-12 * sum(&full, 1));
        assert!((sum(&full, 2) - sum(&red, 2)).abs() < 1e-12 * sum(&full, 2));
        let h = |v: &[(f64, f64)], w: f64| -> C64 {
            let s = C64::new(0.0, w);
            v.iter().map(|&(w2, a)| s * s * a / (s * s + w2)).sum()
        };
        let top = red[keep - 1].0.sqrt();
        for w in [1.0, 10.0, 0.3 * top] {
            let (a, b) = (h(&full, w), h(&red, w));
            assert!((a - b).norm() < 1e-3 * a.norm(), "ω = {w}: {a} vs {b}");
        }
    }

    /// Σ a_k/ω_k² = Σ γ_k² = the inertia about the hub; the lowest loaded
    /// mode lies below the unloaded beam's first mode.
    #[test]
    fn the_modal_form_has_the_inertia_and_the_modes() {
        for n in 2..=6 {
            let m = model(n);
            let lumped = Lumped::new(n);
            let p = 0.1;
            let modes = modal_form(&m, &lumped, p).unwrap();
            let j: f64 = modes.iter().map(|(w2, a)| a / w2).sum();
            let l = m.beam.length;
            let exact: f64 = (1..n)
                .map(|i| m.beam.mass / (n as f64 - 1.0) * (i as f64 * l / n as f64).powi(2))
                .sum::<f64>()
                + p * l * l;
            assert!((j - exact).abs() < 1e-10 * exact, "n = {n}: {j} vs {exact}");
            let d = crate::estimator::derive(&m, crate::model::Form::Stable).unwrap();
            assert!(modes[0].0.sqrt() < d.modes[0], "n = {n}");
        }
    }
}
