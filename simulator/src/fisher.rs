//! The Cramér–Rao bound on the payload (the yardstick of table 8+): how well
//! *any* unbiased estimator can identify the tip mass from the samples it saw.
//!
//! # Model of the data
//! The estimator sees θm\[k\] (encoder) and Γc\[k\] = Γc⁰\[k; m\] + e\[k\],
//! e white Gaussian with variance σ² per sample (§4.4). θm is the motor's
//! response to θm_ref through M(s) and does not depend on the payload (the
//! motor loop is a stiff position loop, Eq. 39), so θm is a known input
//! even in closed loop: conditioned on the motor inputs actually applied
//! (which may depend on past noise through the controller), the likelihood
//! of the Γc samples is Gaussian with mean Γc⁰\[k; m\], and the Fisher
//! information of m from the samples 0..=K is
//!
//! I_K(m) = Σ_{k ≤ K} (∂Γc⁰\[k\]/∂m)² / σ²,
//!
//! the bound std(m̂) ≥ 1/√I_K. Encoder quantisation is not noise in this
//! sense (it is deterministic given θm) and is not counted; no Gaussian θm
//! noise is modelled.
//!
//! # Sensitivities
//! ∂Γc⁰/∂m by a central difference of two exact simulations (payload
//! m ± h, h = 10⁻⁴·m) driven by the same motor inputs; the truncation error
//! is O(h²) ≈ 10⁻⁸ relative (checked in the tests against h/10), round-off
//! ≈ 10⁻¹² relative.

use crate::config::PlantConfig;
use crate::error::SimError;
use crate::sim::Simulation;

/// Relative finite-difference step of the payload.
pub const FD_STEP: f64 = 1e-4;

/// ∂Γc⁰\[k\]/∂m at every sample k = 0..=inputs.len() \[N m/kg\] for the plant
/// `cfg` at `period`, driven from rest by the motor inputs `inputs[k]` =
/// (θm_ref(t_k), θm_ref(t_{k+1})) of each interval (first-order hold, as
/// [`Simulation::advance`]).
///
/// A payload of 0 (a bare distributed beam) uses a one-sided difference.
pub fn payload_sensitivity(
    cfg: &PlantConfig,
    period: f64,
    inputs: &[(f64, f64)],
) -> Result<Vec<f64>, SimError> {
    payload_sensitivity_delayed(cfg, period, None, inputs)
}

/// [`payload_sensitivity`] on the plant of [`Simulation::with_delay`]
/// (`delay` = `Some(τ)`: `inputs[k]` = (u(k−1), u(k)), the output held
/// over [kT, kT + τ) and the new one after), or of [`Simulation::new`].
pub fn payload_sensitivity_delayed(
    cfg: &PlantConfig,
    period: f64,
    delay: Option<f64>,
    inputs: &[(f64, f64)],
) -> Result<Vec<f64>, SimError> {
    let m = cfg.payload;
    let h = FD_STEP * if m > 0.0 { m } else { 1e-3 };
    let (lo, hi) = if m > h { (m - h, m + h) } else { (m, m + h) };
    let run = |payload: f64| -> Result<Vec<f64>, SimError> {
        let mut c = *cfg;
        c.payload = payload;
        let mut sim = match delay {
            Some(d) => Simulation::with_delay(&c, period, d)?,
            None => Simulation::new(&c, period)?,
        };
        let mut out = Vec::with_capacity(inputs.len() + 1);
        out.push(sim.sample().gamma_c);
        for &(u0, u1) in inputs {
            sim.advance(u0, u1);
            out.push(sim.sample().gamma_c);
        }
        Ok(out)
    };
    let a = run(lo)?;
    let b = run(hi)?;
    let dm = hi - lo;
    Ok(a.iter().zip(&b).map(|(x, y)| (y - x) / dm).collect())
}

/// The cumulative Fisher information I_k(m) = Σ_{j ≤ k} s_j²/σ² \[1/kg²\] for
/// every k, from the sensitivities of [`payload_sensitivity`] and the noise
/// variance σ² \[(N m)²\] per Γc sample. σ² = 0 gives +∞ (noise-free data
/// carry unbounded information: the bound is 0).
pub fn cumulative_fisher(sensitivity: &[f64], noise_variance: f64) -> Vec<f64> {
    let mut acc = 0.0;
    sensitivity
        .iter()
        .map(|s| {
            acc += s * s;
            if noise_variance > 0.0 {
                acc / noise_variance
            } else if acc > 0.0 {
                f64::INFINITY
            } else {
                0.0
            }
        })
        .collect()
}

/// The Cramér–Rao bound 1/√I \[kg\] (+∞ with no information, 0 noise-free).
pub fn crlb_std(fisher: f64) -> f64 {
    if fisher > 0.0 {
        1.0 / fisher.sqrt()
    } else {
        f64::INFINITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Beam, PlantKind};
    use crate::reference::Reference;

    fn ramp_inputs(steps: usize, t: f64) -> Vec<(f64, f64)> {
        let r = Reference::Ramp { rate: 1.0 };
        (0..steps)
            .map(|k| (r.at(k as f64 * t), r.at((k + 1) as f64 * t)))
            .collect()
    }

    /// The finite difference has converged: a ten times smaller step
    /// changes the bound by less than 1e-5 relative.
    #[test]
    fn the_sensitivity_is_converged_in_the_step() {
        let t = 0.002;
        let u = ramp_inputs(250, t);
        for kind in [
            PlantKind::Single,
            PlantKind::Lumped(2),
            PlantKind::Distributed(3),
        ] {
            let cfg = PlantConfig::new(Beam::TABLE1, 0.09982, kind);
            let s = payload_sensitivity(&cfg, t, &u).unwrap();
            let i1 = *cumulative_fisher(&s, 1e-5).last().unwrap();
            // Reference with h/10 by hand.
            let h = FD_STEP * 0.1 * cfg.payload;
            let g = |m: f64| {
                let mut c = cfg;
                c.payload = m;
                let mut sim = Simulation::new(&c, t).unwrap();
                let mut out = vec![sim.sample().gamma_c];
                for &(a, b) in &u {
                    sim.advance(a, b);
                    out.push(sim.sample().gamma_c);
                }
                out
            };
            let (a, b) = (g(cfg.payload - h), g(cfg.payload + h));
            let s2: Vec<f64> = a.iter().zip(&b).map(|(x, y)| (y - x) / (2.0 * h)).collect();
            let i2 = *cumulative_fisher(&s2, 1e-5).last().unwrap();
            assert!(((i1 - i2) / i2).abs() < 1e-5, "{kind:?}: {i1} vs {i2}");
        }
    }

    /// The independent computation of `shared/notes/derivation.md`: for the
    /// §4.1 ramp through M(s) with σ² = 1e-5, the bound is ≈ 0.7–2 % of the
    /// payload from the first 0.25 s and ≈ 0.1–0.2 % from the first 0.5 s
    /// (21–200 g).
    #[test]
    fn the_notes_bounds_for_the_ramp() {
        let t = 0.002;
        let u = ramp_inputs(250, t);
        for &m in &crate::TABLE1_PAYLOADS {
            let cfg = PlantConfig::new(Beam::TABLE1, m, PlantKind::Single);
            let fi = cumulative_fisher(&payload_sensitivity(&cfg, t, &u).unwrap(), 1e-5);
            let at = |k: usize| 100.0 * crlb_std(fi[k]) / m;
            let (q, h) = (at(125), at(250));
            // Measured: 0.25 s: 0.37 / 0.71 / 1.07 / 1.54 / 2.00 %; 0.5 s:
            // 0.150 / 0.106 / 0.115 / 0.141 / 0.171 % (derivation.md's 0.25 s
            // range starts at 60.82 g; 21.34 g is already at 0.37 %).
            if m > 0.05 {
                assert!((0.6..=2.2).contains(&q), "{m} kg, 0.25 s: {q} %");
            }
            assert!((0.09..=0.2).contains(&h), "{m} kg, 0.5 s: {h} %");
        }
    }

    #[test]
    fn bounds_behave() {
        assert_eq!(crlb_std(0.0), f64::INFINITY);
        assert_eq!(crlb_std(f64::INFINITY), 0.0);
        assert_eq!(
            cumulative_fisher(&[0.0, 1.0, 2.0], 0.0),
            vec![0.0, f64::INFINITY, f64::INFINITY]
        );
        assert_eq!(cumulative_fisher(&[1.0, 2.0], 0.5), vec![2.0, 10.0]);
    }
}
