//! The PD gain table (paper §4.4, Table 7): generated at build time from the
//! model's `[controller]` section, each row verified on the exact closed loop
//! (`model_derive::gains`), interpolated here at run time.

use crate::real::Real;

/// Outer-loop gains of θm_ref = θt_ref + Kp(θt_ref − θ̂t) − Kv·dθ̂t/dt.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains<T> {
    /// Kp.
    pub kp: T,
    /// Kv, s.
    pub kv: T,
}

/// Observer states: `[θm, θ̇m, δ₁, δ̇₁, g1, g2, δ₂, δ̇₂]`: the motor, the
/// first mode's share δ₁ of θt − θm, the Γc low-pass's states and the
/// second mode's share δ₂ (`estimator_codegen::modal`). A row designed on
/// the one-mode model (`estimator_codegen::controller`) leaves δ₂ at zero
/// (its Φ, Γ and gains are zero there), so it computes exactly what a
/// six-state observer would.
pub const OBSERVER_STATES: usize = 8;

/// Rows whose observers the adaptive loop runs side by side when its
/// table asks for the exact handover (`LoopConfig::exact_handover`, the
/// modal structure): a table of the modal structure has at most this many
/// rows (checked at build time).
pub const HANDOVER_ROWS: usize = 8;

/// The tip angle and its rate estimated from an observer state:
/// θ̂t = θm + Σ δ_j (δ₁ = x₂, δ₂ = x₆).
pub fn tip_estimate<T: Real>(x: &[T; OBSERVER_STATES]) -> (T, T) {
    (x[0] + x[2] + x[6], x[1] + x[3] + x[7])
}

/// The discrete current-estimator observer of one gain row (structure
/// `observer`): the design model (motor loop + massless beam at the row's
/// payload + the Γc low-pass) sampled at T, and its gains on the
/// innovations of θm and of the low-passed Γc. All zero for the paper's
/// structure, which does not use it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observer<T> {
    /// Transition over T.
    pub phi: [[T; OBSERVER_STATES]; OBSERVER_STATES],
    /// Input column of θm_ref.
    pub gamma: [T; OBSERVER_STATES],
    /// Gains on the innovations `[θm − x̂0, g − x̂5]`.
    pub gain: [[T; 2]; OBSERVER_STATES],
    /// State feedback beside the PD law on the tip estimate: the row
    /// commands θm_ref = θt_ref + Kp(θt_ref − θ̂t) − Kv·dθ̂t/dt − Σ fⱼ x̂ⱼ
    /// (zero for a row of the one-mode design; the modal design's rows
    /// damp the second mode through it).
    pub feedback: [T; OBSERVER_STATES],
}

impl<T: Real> Observer<T> {
    /// The unused observer of the paper's structure.
    pub const ZERO: Observer<T> = Observer {
        phi: [[T::ZERO; OBSERVER_STATES]; OBSERVER_STATES],
        gamma: [T::ZERO; OBSERVER_STATES],
        gain: [[T::ZERO; 2]; OBSERVER_STATES],
        feedback: [T::ZERO; OBSERVER_STATES],
    };

    /// Σ fⱼ x̂ⱼ: the feedback beside the PD law.
    pub fn correction(&self, x: &[T; OBSERVER_STATES]) -> T {
        let mut acc = T::ZERO;
        for (f, v) in self.feedback.iter().zip(x) {
            acc = acc + *f * *v;
        }
        acc
    }
}

/// One row of the table: the gains designed for `payload` (kg), and the
/// observer verified with them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GainRow<T> {
    /// kg.
    pub payload: T,
    /// Kp.
    pub kp: T,
    /// Kv, s.
    pub kv: T,
    /// The row's observer (structure `observer`).
    pub observer: Observer<T>,
}

/// The row whose payload is nearest to `payload` in ratio (the structure
/// `observer` switches to verified rows only: an observer is not
/// interpolated). `None` for an empty table or a non-finite or
/// non-positive payload.
pub fn nearest<T: Real>(rows: &[GainRow<T>], payload: T) -> Option<usize> {
    if !payload.is_finite() || payload <= T::ZERO {
        return None;
    }
    let mut best: Option<(usize, T)> = None;
    for (i, r) in rows.iter().enumerate() {
        if !r.payload.is_finite() || r.payload <= T::ZERO {
            continue;
        }
        let ratio = if r.payload > payload {
            r.payload / payload
        } else {
            payload / r.payload
        };
        if best.is_none_or(|(_, b)| ratio < b) {
            best = Some((i, ratio));
        }
    }
    best.map(|(i, _)| i)
}

/// Linear interpolation between the rows bracketing `payload` (rows in
/// increasing payload, as the build guarantees), clamped outside the grid.
/// `None` for an empty table or a non-finite payload.
pub fn interpolate<T: Real>(rows: &[GainRow<T>], payload: T) -> Option<Gains<T>> {
    if !payload.is_finite() {
        return None;
    }
    let first = rows.first()?;
    let last = rows.last()?;
    if payload <= first.payload {
        return Some(Gains {
            kp: first.kp,
            kv: first.kv,
        });
    }
    if payload >= last.payload {
        return Some(Gains {
            kp: last.kp,
            kv: last.kv,
        });
    }
    for w in rows.windows(2) {
        let (a, b) = (w[0], w[1]);
        if payload >= a.payload && payload <= b.payload {
            let span = b.payload - a.payload;
            let f = if span > T::ZERO {
                (payload - a.payload) / span
            } else {
                T::ZERO
            };
            return Some(Gains {
                kp: a.kp + f * (b.kp - a.kp),
                kv: a.kv + f * (b.kv - a.kv),
            });
        }
    }
    Some(Gains {
        kp: last.kp,
        kv: last.kv,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(payload: f64, kp: f64, kv: f64) -> GainRow<f64> {
        GainRow {
            payload,
            kp,
            kv,
            observer: Observer::ZERO,
        }
    }

    /// The `paper` structure's schedule: each row's own gains at its
    /// payload, linear between rows, clamped outside, nothing for a
    /// non-finite payload or an empty table.
    #[test]
    fn interpolation_between_rows() {
        let t = [
            row(0.02, -0.8, 0.07),
            row(0.06, -0.7, 0.09),
            row(0.1, -0.5, 0.12),
        ];
        for r in &t {
            let g = interpolate(&t, r.payload).unwrap();
            assert_eq!((g.kp, g.kv), (r.kp, r.kv));
        }
        let g = interpolate(&t, 0.04).unwrap();
        assert!(
            (g.kp + 0.75).abs() < 1e-15 && (g.kv - 0.08).abs() < 1e-15,
            "{g:?}"
        );
        let g = interpolate(&t, 0.09).unwrap();
        assert!(
            (g.kp + 0.55).abs() < 1e-15 && (g.kv - 0.1125).abs() < 1e-15,
            "{g:?}"
        );
        assert_eq!(interpolate(&t, 0.0).map(|g| g.kp), Some(-0.8));
        assert_eq!(interpolate(&t, 5.0).map(|g| g.kp), Some(-0.5));
        assert!(interpolate(&t, f64::NAN).is_none());
        assert!(interpolate(&t, f64::INFINITY).is_none());
        assert!(interpolate::<f64>(&[], 0.05).is_none());
    }

    /// The `observer` structure switches to the nearest row in ratio.
    #[test]
    fn nearest_row_in_ratio() {
        let t = [row(0.02, 0.0, 0.0), row(0.06, 0.0, 0.0), row(0.2, 0.0, 0.0)];
        assert_eq!(nearest(&t, 0.03), Some(0)); // 1.5 vs 2
        assert_eq!(nearest(&t, 0.11), Some(2)); // 0.2/0.11 = 1.82 < 0.11/0.06 = 1.83
        assert_eq!(nearest(&t, 0.1), Some(1)); // 1.67 < 2
        assert_eq!(nearest(&t, 0.5), Some(2));
        assert_eq!(nearest(&t, 0.0), None);
        assert_eq!(nearest(&t, f64::NAN), None);
        assert_eq!(nearest::<f64>(&[], 0.1), None);
    }
}
