//! Frequency-domain views of the beam: natural frequencies and Γc/θm.

use nalgebra::Complex;

use crate::config::PlantConfig;
use crate::error::{SimError, non_negative};
use crate::modes::{Mode, modes};

/// Natural frequencies ω_j \[rad/s\] of the beam with its payload and the
/// hub clamped (θm held), ascending: one for `Single`
/// (ω² = c/(m l²) = 3EI/(m l³)), n for `Lumped(n)` (eigenvalues of
/// (EI/l³)·M⁻¹A_n, Eq. 9 with θm = 0), the first k roots of the
/// clamped–mass characteristic equation for `Distributed(k)`
/// (ω_j = (λ_j/l)²·√(EI/ρA), §4.3).
pub fn natural_frequencies(cfg: &PlantConfig) -> Result<Vec<f64>, SimError> {
    Ok(modes(cfg)?.iter().map(|m| m.omega).collect())
}

/// Γc(jω)/θm(jω) of the beam alone (no motor loop), as
/// [`try_gamma_c_response`]; returns NaN + NaN·i for an invalid `cfg` or a
/// negative/NaN `omega`.
///
/// For the single plant this is c s²/(s² + ω₁²) (from Eqs. 25–26 with
/// F_t = −m l s² θt, Eq. 2); for n = 2 it equals g21 − g22·m l s² g11 /
/// (1 + m l s² g12) with the corrected Eq. 32 (`shared/notes/derivation.md`).
pub fn gamma_c_response(cfg: &PlantConfig, omega: f64) -> Complex<f64> {
    try_gamma_c_response(cfg, omega).unwrap_or(Complex::new(f64::NAN, f64::NAN))
}

/// Γc(jω)/θm(jω) of the beam alone (no motor loop), s = jω, ω ≥ 0 \[rad/s\]:
///
/// Γc/θm = s² Σ_j γ_j² ω_j²/(s² + 2ζ_j ω_j s + ω_j²)
///
/// (the modal form of Eqs. 1–2 and 23 with the payload's force fed back;
/// written with κ_j = EI φ_j''(0) = ω_j²γ_j it reads
/// s² Σ κ_j γ_j/(s² + 2ζ_j ω_j s + ω_j²): the elastic moment the gauges
/// read, see [`PlantConfig::modal_damping`]).
/// At low frequency it tends to J s² with J = Σγ_j² the inertia about the hub.
pub fn try_gamma_c_response(cfg: &PlantConfig, omega: f64) -> Result<Complex<f64>, SimError> {
    non_negative("omega", omega)?;
    Ok(BeamResponse::new(cfg)?.at(omega))
}

/// [`gamma_c_response`] with the modes computed once, for evaluating
/// Γc(jω)/θm(jω) on many frequencies (each `gamma_c_response` call solves
/// the beam's eigenproblem again).
#[derive(Clone, Debug)]
pub struct BeamResponse {
    modes: Vec<Mode>,
    zeta: Vec<f64>,
}

impl BeamResponse {
    /// Precomputes the modes of `cfg` (errors as [`modes`]).
    pub fn new(cfg: &PlantConfig) -> Result<BeamResponse, SimError> {
        let modes = modes(cfg)?;
        Ok(BeamResponse {
            zeta: (0..modes.len()).map(|j| cfg.zeta(j)).collect(),
            modes,
        })
    }

    /// Γc(jω)/θm(jω) at ω \[rad/s\] (a negative ω gives the value at s = jω,
    /// the complex conjugate of that at −ω).
    pub fn at(&self, omega: f64) -> Complex<f64> {
        let s = Complex::new(0.0, omega);
        let s2 = s * s;
        let mut sum = Complex::new(0.0, 0.0);
        for (m, &zeta) in self.modes.iter().zip(&self.zeta) {
            // The elastic moment only (what the gauges read).
            let num = Complex::new(m.root_moment * m.gamma, 0.0);
            let den = s2 + s * (2.0 * zeta * m.omega) + m.omega * m.omega;
            sum += num / den;
        }
        s2 * sum
    }
}
