//! z-plane zeros and poles → a cascade of second-order sections.
//!
//! Like scipy.signal's `zpk2sos` the sections are built from the roots, never
//! from an expanded high-order polynomial. Two choices differ from scipy's
//! "nearest" pairing, both for f32:
//! - real poles are paired largest with smallest, so that repeated filter
//!   poles (ω_f twice, ω_h 2n−2 times) are split across sections; a double
//!   real pole in one biquad is √ε-sensitive to coefficient rounding;
//! - each section is scaled to unit gain at ω_f (the passband edge, where the
//!   signals live) and the overall gain is folded into the first section.
//!
//! Sections are ordered with the poles closest to the unit circle last.
//! Each section is `[b0, b1, b2, a0, a1, a2]` with a0 = 1:
//! H(z) = (b0 + b1 z⁻¹ + b2 z⁻²)/(1 + a1 z⁻¹ + a2 z⁻²).

use crate::discretize::DiscreteZpk;
use model_derive::roots::C64;

/// One second-order section `[b0, b1, b2, a0, a1, a2]`, a0 = 1.
pub type Section = [f64; 6];

fn is_real(r: &C64) -> bool {
    r.im.abs() <= 1e-12 * r.norm().max(1e-300) || r.im == 0.0
}

/// Splits roots into real values and conjugate-pair representatives (im > 0).
fn split(roots: &[C64]) -> (Vec<f64>, Vec<C64>) {
    let mut reals = Vec::new();
    let mut pairs = Vec::new();
    let mut used = vec![false; roots.len()];
    for i in 0..roots.len() {
        if used[i] {
            continue;
        }
        used[i] = true;
        let r = roots[i];
        if is_real(&r) {
            reals.push(r.re);
            continue;
        }
        let partner = (0..roots.len()).filter(|&j| !used[j]).min_by(|&a, &b| {
            (roots[a] - r.conj())
                .norm()
                .total_cmp(&(roots[b] - r.conj()).norm())
        });
        if let Some(j) = partner {
            used[j] = true;
        }
        pairs.push(if r.im > 0.0 { r } else { r.conj() });
    }
    (reals, pairs)
}

/// A group of zeros or poles for one section: up to two roots.
#[derive(Clone, Debug)]
enum Group {
    Pair(C64),
    Reals(Vec<f64>),
}

impl Group {
    fn roots(&self) -> Vec<C64> {
        match self {
            Group::Pair(c) => vec![*c, c.conj()],
            Group::Reals(r) => r.iter().map(|x| C64::new(*x, 0.0)).collect(),
        }
    }
    /// [1, c1, c2] with the group's roots (padded with roots at the origin).
    fn poly(&self) -> [f64; 3] {
        match self {
            Group::Pair(c) => [1.0, -2.0 * c.re, c.norm_sqr()],
            Group::Reals(r) => match r.as_slice() {
                [] => [1.0, 0.0, 0.0],
                [a] => [1.0, -a, 0.0],
                [a, b, ..] => [1.0, -(a + b), a * b],
            },
        }
    }
    fn radius(&self) -> f64 {
        self.roots().iter().map(|r| r.norm()).fold(0.0, f64::max)
    }
}

/// Builds the cascade. An identically zero transfer function gives no sections.
pub fn zpk_to_sos(zpk: &DiscreteZpk, gain_freq: f64, period: f64) -> Result<Vec<Section>, String> {
    if zpk.gain == 0.0 {
        return Ok(Vec::new());
    }
    let (mut preal, ppairs) = split(&zpk.poles);
    let (zreal, zpairs) = split(&zpk.zeros);
    let nsec = zpk.poles.len().max(zpk.zeros.len()).div_ceil(2).max(1);

    // Pole groups: conjugate pairs, then reals paired largest with smallest.
    let mut pgroups: Vec<Group> = ppairs.into_iter().map(Group::Pair).collect();
    preal.sort_by(|a, b| b.total_cmp(a));
    let mut lo = 0usize;
    let mut hi = preal.len();
    while lo < hi {
        if hi - lo >= 2 {
            pgroups.push(Group::Reals(vec![preal[lo], preal[hi - 1]]));
            lo += 1;
            hi -= 1;
        } else {
            pgroups.push(Group::Reals(vec![preal[lo]]));
            lo += 1;
        }
    }
    while pgroups.len() < nsec {
        pgroups.push(Group::Reals(vec![]));
    }
    // Poles closest to the unit circle get their zeros first.
    pgroups.sort_by(|a, b| b.radius().total_cmp(&a.radius()));

    // Zero candidates: pairs (two slots) and reals (one slot).
    let mut zpairs_left: Vec<C64> = zpairs;
    let mut zreal_left: Vec<f64> = zreal;
    let mut sections: Vec<(Group, Group)> = Vec::new();
    for pg in pgroups {
        let anchor = pg.roots().first().copied().unwrap_or(C64::new(0.0, 0.0));
        let mut chosen: Vec<f64> = Vec::new();
        let mut pair: Option<C64> = None;
        // nearest pair vs nearest real
        let np = zpairs_left
            .iter()
            .enumerate()
            .min_by(|a, b| (a.1 - anchor).norm().total_cmp(&(b.1 - anchor).norm()))
            .map(|(i, z)| (i, (z - anchor).norm()));
        let nr = zreal_left
            .iter()
            .enumerate()
            .min_by(|a, b| {
                (C64::new(*a.1, 0.0) - anchor)
                    .norm()
                    .total_cmp(&(C64::new(*b.1, 0.0) - anchor).norm())
            })
            .map(|(i, z)| (i, (C64::new(*z, 0.0) - anchor).norm()));
        match (np, nr) {
            (Some((i, dp)), Some((_, dr))) if dp < dr => pair = Some(zpairs_left.remove(i)),
            (Some((i, _)), None) => pair = Some(zpairs_left.remove(i)),
            (_, Some((i, _))) => {
                chosen.push(zreal_left.remove(i));
                // a second real, nearest to the anchor
                if let Some((j, _)) = zreal_left.iter().enumerate().min_by(|a, b| {
                    (C64::new(*a.1, 0.0) - anchor)
                        .norm()
                        .total_cmp(&(C64::new(*b.1, 0.0) - anchor).norm())
                }) {
                    chosen.push(zreal_left.remove(j));
                }
            }
            (None, None) => {}
        }
        let zg = match pair {
            Some(c) => Group::Pair(c),
            None => Group::Reals(chosen),
        };
        sections.push((zg, pg));
    }
    // A proper zpk never leaves zeros unassigned (each section takes two
    // while two remain); refuse rather than build a non-causal section.
    if !zpairs_left.is_empty() || !zreal_left.is_empty() {
        return Err("more zeros than the sections can hold (improper path)".into());
    }
    // Order: poles closest to the unit circle last.
    sections.sort_by(|a, b| a.1.radius().total_cmp(&b.1.radius()));

    // Sections built from monic root polynomials in z⁻¹ realise
    // z^(#p − #z)·H(z); the relative degree r = #p − #z is put back as a
    // delay in sections whose numerator has free slots.
    let mut delay = zpk.poles.len() as i64 - zpk.zeros.len() as i64;
    if delay < 0 {
        return Err("improper discrete path (more zeros than poles)".into());
    }
    let zf = C64::from_polar(1.0, gain_freq * period);
    let mut out: Vec<Section> = Vec::with_capacity(sections.len());
    for (zg, pg) in &sections {
        let q = zg.roots().len();
        let full = zg.poly();
        let shift = (delay as usize).min(2 - q);
        delay -= shift as i64;
        let mut b = [0.0; 3];
        b[shift..(q + 1 + shift)].copy_from_slice(&full[..=q]);
        let a = pg.poly();
        let mut sec = [b[0], b[1], b[2], 1.0, a[1], a[2]];
        // Unit gain at ω_f for each section.
        let h = section_response(&sec, zf).norm();
        if h.is_finite() && h > 1e-300 {
            for c in sec.iter_mut().take(3) {
                *c /= h;
            }
        }
        out.push(sec);
    }
    // Overall gain: the ratio of H(zf) to the product of the scaled sections
    // is the real gain left to fold into the first section.
    let ln_product: C64 = out.iter().map(|s| section_response(s, zf).ln()).sum();
    let ratio = (zpk.ln_eval(zf) - ln_product).exp();
    if !(ratio.re.is_finite()) || ratio.im.abs() > 1e-6 * ratio.re.abs() {
        return Err(format!(
            "section gains do not reproduce the path (ratio {ratio})"
        ));
    }
    for c in out[0].iter_mut().take(3) {
        *c *= ratio.re;
    }
    // No negative zeros in the emitted coefficients.
    for sec in out.iter_mut() {
        for c in sec.iter_mut() {
            if *c == 0.0 {
                *c = 0.0;
            }
        }
    }
    Ok(out)
}

/// H(z) of one section.
pub fn section_response(s: &Section, z: C64) -> C64 {
    let zi = z.inv();
    let num = C64::new(s[0], 0.0) + zi * s[1] + zi * zi * s[2];
    let den = C64::new(s[3], 0.0) + zi * s[4] + zi * zi * s[5];
    num / den
}

/// H(z) of a cascade.
pub fn cascade_response(secs: &[Section], z: C64) -> C64 {
    secs.iter().map(|s| section_response(s, z)).product()
}

/// Roots of z² + a1 z + a2.
pub fn quad_roots(a1: f64, a2: f64) -> [C64; 2] {
    let disc = C64::new(a1 * a1 - 4.0 * a2, 0.0).sqrt();
    // numerically stable form
    let q = if a1 >= 0.0 {
        -(C64::new(a1, 0.0) + disc) / 2.0
    } else {
        -(C64::new(a1, 0.0) - disc) / 2.0
    };
    if q.norm() == 0.0 {
        return [C64::new(0.0, 0.0), C64::new(0.0, 0.0)];
    }
    [q, C64::new(a2, 0.0) / q]
}

/// The result of checking a cascade's poles after rounding to f32.
#[derive(Clone, Debug)]
pub struct PoleCheck {
    /// Largest pole radius after rounding.
    pub max_radius: f64,
    /// Largest pole movement relative to the pole's distance from the unit circle.
    pub max_relative_shift: f64,
    /// Largest absolute pole movement.
    pub max_shift: f64,
}

/// Pole movement tolerated after rounding the coefficients to f32, relative
/// to the pole's distance 1 − |p| from the unit circle: 5 %. A double pole at
/// 0.98 (ω_f = 10 rad/s, T = 2 ms) moves by ≈ 2.4·10⁻⁴ = 1.2 % of 0.02.
pub const F32_RELATIVE_POLE_TOLERANCE: f64 = 0.05;

/// Rounds a1, a2 of every section to f32 and recomputes the poles.
/// Poles within `on_circle` of the unit circle (the paper's form under
/// Tustin) are judged by absolute movement (≤ 10⁻⁶) instead.
pub fn check_f32_poles(secs: &[Section], on_circle: f64) -> PoleCheck {
    let mut max_radius: f64 = 0.0;
    let mut max_rel: f64 = 0.0;
    let mut max_shift: f64 = 0.0;
    for s in secs {
        let exact = quad_roots(s[4], s[5]);
        let rounded = quad_roots(s[4] as f32 as f64, s[5] as f32 as f64);
        // match each exact root to the nearest rounded root
        let d0 = (exact[0] - rounded[0])
            .norm()
            .max((exact[1] - rounded[1]).norm());
        let d1 = (exact[0] - rounded[1])
            .norm()
            .max((exact[1] - rounded[0]).norm());
        let shift = d0.min(d1);
        let margin = exact
            .iter()
            .map(|r| 1.0 - r.norm())
            .fold(f64::INFINITY, f64::min);
        max_radius = max_radius.max(rounded[0].norm()).max(rounded[1].norm());
        max_shift = max_shift.max(shift);
        if margin > on_circle {
            max_rel = max_rel.max(shift / margin);
        } else if shift > 1e-6 {
            max_rel = f64::INFINITY;
        }
    }
    PoleCheck {
        max_radius,
        max_relative_shift: max_rel,
        max_shift,
    }
}
