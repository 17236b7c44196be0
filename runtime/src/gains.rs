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

/// One row of the table: the gains designed for `payload` (kg).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GainRow<T> {
    /// kg.
    pub payload: T,
    /// Kp.
    pub kp: T,
    /// Kv, s.
    pub kv: T,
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
