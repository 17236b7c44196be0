//! Payload change detection after convergence (pick and place: a payload
//! that changes between moves).
//!
//! This module is the detector of the equation-error methods (ratio, lsq,
//! iv); `oe` compares the bank's estimate from the data since the move's
//! start with the payload in use (`Estimator::move_started`), which
//! detects far more of the changes on the distributed beam than this GLR
//! on the oe prediction error does (BENCHMARKS §17). For ratio, lsq and iv
//! it is unmeasured on the arm.
//!
//! Once the stopping rule has fired at m̂, every later sample gives the
//! residual of the identified model and its payload sensitivity: the
//! equation error r = Ñ − m̂·D̃ of Eq. 5 and ŝ = D̃.
//!
//! If the payload has become m̂ + Δ, r ≈ Δ·ŝ + noise. The detector is the
//! generalised likelihood ratio for an unknown Δ in that direction over an
//! exponentially forgetting window (λ_c = `change_forgetting`):
//!
//! G = Σλᵏ r ŝ, H = Σλᵏ ŝ², V = Σλᵏ (r ŝ)², Δ̂ = G/H, T = G²/V.
//!
//! T is *self-normalised*: V estimates the variance of G from the data
//! (for white noise of variance σ², V ≈ σ²H and T is the usual score
//! statistic, χ²₁ without a change), so no noise level is configured or
//! estimated, and a residual whose level varies with the motion (model
//! error on a real arm is largest in the accelerations) does not inflate
//! T. A change is declared when T ≥ `change_threshold` and
//! |Δ̂| ≥ `change_min` · |m̂|: the second condition keeps the model's own
//! error on the arm (which projects onto ŝ as a small apparent Δ) and
//! changes the estimator cannot resolve from rearming it.
//!
//! Why not a CUSUM on the normalised residual r²/σ̂² (not measured): it
//! reacts to every misfit, the model's error on a richer arm included, and
//! needs σ̂; the GLR looks only along the payload's direction and needs no
//! noise model.
//!
//! At rest ŝ ≈ 0 and nothing accumulates: a payload exchanged during a
//! dwell is found once the next move excites the arm.

use crate::real::Real;

/// The detector's sums.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChangeDetector<T> {
    g: T,
    h: T,
    v: T,
}

/// What one sample of the detector gave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChangeStatistic<T> {
    /// T = G²/V (0 before any excitation).
    pub statistic: T,
    /// Δ̂ = G/H, kg (0 before any excitation).
    pub delta: T,
}

impl<T: Real> ChangeDetector<T> {
    /// Empty sums.
    pub const fn new() -> Self {
        Self {
            g: T::ZERO,
            h: T::ZERO,
            v: T::ZERO,
        }
    }

    /// Back to empty sums.
    pub fn reset(&mut self) {
        *self = Self::new();
    }

    /// One residual r and sensitivity ŝ with forgetting `lambda`. A
    /// non-finite input or sum restarts the sums (nothing is declared).
    pub fn update(&mut self, r: T, s: T, lambda: T) -> ChangeStatistic<T> {
        let rs = r * s;
        let g = lambda * self.g + rs;
        let h = lambda * self.h + s * s;
        let v = lambda * self.v + rs * rs;
        if !(g.is_finite() && h.is_finite() && v.is_finite()) {
            self.reset();
            return ChangeStatistic {
                statistic: T::ZERO,
                delta: T::ZERO,
            };
        }
        self.g = g;
        self.h = h;
        self.v = v;
        let statistic = if v > T::ZERO { (g / v) * g } else { T::ZERO };
        let delta = if h > T::ZERO { g / h } else { T::ZERO };
        ChangeStatistic {
            statistic: if statistic.is_finite() {
                statistic
            } else {
                T::ZERO
            },
            delta: if delta.is_finite() { delta } else { T::ZERO },
        }
    }
}

impl<T: Real> Default for ChangeDetector<T> {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// r = Δ·ŝ exactly: Δ̂ = Δ and T grows with the excitation; r = 0: T = 0.
    #[test]
    fn a_change_along_the_sensitivity_is_measured() {
        let mut d = ChangeDetector::<f64>::new();
        let mut last = ChangeStatistic {
            statistic: 0.0,
            delta: 0.0,
        };
        for k in 0..200 {
            let s = (k as f64 * 0.1).sin();
            last = d.update(0.03 * s + 1e-4 * (k as f64 * 1.7).cos(), s, 0.98);
        }
        assert!((last.delta - 0.03).abs() < 1e-3, "{last:?}");
        assert!(last.statistic > 20.0, "{last:?}");
        let mut z = ChangeDetector::<f64>::new();
        for k in 0..200 {
            let s = (k as f64 * 0.1).sin();
            let out = z.update(0.0, s, 0.98);
            assert_eq!(out.statistic, 0.0);
        }
        // Non-finite input: no declaration, sums restarted.
        let out = d.update(f64::NAN, 1.0, 0.98);
        assert_eq!(out.statistic, 0.0);
        assert_eq!(d, ChangeDetector::new());
    }
}
