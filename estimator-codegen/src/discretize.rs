//! Continuous estimator paths → z-plane zeros, poles and gain.
//!
//! Three methods (model key `[filter].discretization`, README.md "A model
//! file"):
//! - `paper`: the paper's Eqs. 36–37. Each filter factor ω/(s+ω) becomes its
//!   impulse-invariant (1−e^{−ωT})z/(z−e^{−ωT}) (Eq. 36 as used in Eqs.
//!   42–43, unity DC gain, no delay); every other `s` becomes the backward
//!   difference (1−z⁻¹)/T. A root r of the model part maps to z = 1/(1−rT).
//! - `tustin`: the bilinear map z = (1 + sT/2)/(1 − sT/2) of every pole and
//!   zero, excess poles matched by zeros at z = −1 (scipy's `bilinear_zpk`).
//!   All four paths see the same frequency warping, so the identity
//!   m·D(s) = N(s) that makes the estimator exact is preserved at every
//!   frequency, only evaluated at the warped one.
//! - `zoh`: step invariance, H(z) = (1 − z⁻¹)·Z{H(s)/s}, computed from a
//!   state-space realisation with the matrix exponential; zeros are the
//!   eigenvalues of the discrete system's zero matrix.

use model_derive::estimator::{Path, Zpk};
use model_derive::model::Discretization;
use model_derive::roots::C64;
use nalgebra::DMatrix;

/// A discrete transfer function in zero–pole–gain form:
/// H(z) = k·Π(z − z_i)/Π(z − p_i).
#[derive(Clone, Debug, PartialEq)]
pub struct DiscreteZpk {
    /// Zeros in z.
    pub zeros: Vec<C64>,
    /// Poles in z.
    pub poles: Vec<C64>,
    /// Gain.
    pub gain: f64,
}

impl DiscreteZpk {
    /// ln H(z) (complex logarithm: ln|H| + i·arg H), overflow-free.
    pub fn ln_eval(&self, z: C64) -> C64 {
        let mut acc = C64::new(
            self.gain.abs().ln(),
            if self.gain < 0.0 {
                std::f64::consts::PI
            } else {
                0.0
            },
        );
        for q in &self.zeros {
            acc += (z - q).ln();
        }
        for p in &self.poles {
            acc -= (z - p).ln();
        }
        acc
    }
    /// H(z).
    pub fn eval(&self, z: C64) -> C64 {
        let mut h = C64::new(self.gain, 0.0);
        for q in &self.zeros {
            h *= z - q;
        }
        for p in &self.poles {
            h /= z - p;
        }
        h
    }
    /// The zero transfer function.
    pub fn zero() -> Self {
        DiscreteZpk {
            zeros: vec![],
            poles: vec![],
            gain: 0.0,
        }
    }
}

/// Discretises one path with `method` at period `t`.
pub fn discretize(path: &Path, method: Discretization, t: f64) -> Result<DiscreteZpk, String> {
    let zpk = path.zpk();
    if zpk.is_zero() {
        return Ok(DiscreteZpk::zero());
    }
    let finite = |c: &C64| c.re.is_finite() && c.im.is_finite();
    if !(zpk.zeros.iter().all(finite) && zpk.poles.iter().all(finite) && zpk.gain.is_finite()) {
        return Err(
            "the continuous path has non-finite zeros, poles or gain (the eigenvalue solvers did not converge on this beam, or its numbers overflow f64): check the beam's values"
                    .to_string());
    }
    let z = match method {
        Discretization::Tustin => tustin(&zpk, t),
        Discretization::Paper => paper(path, &zpk, t),
        Discretization::Zoh => zoh(&zpk, t)?,
    };
    if !(z.zeros.iter().all(finite) && z.poles.iter().all(finite) && z.gain.is_finite()) {
        return Err(format!(
            "the {} discretisation gives non-finite zeros, poles or gain (the eigenvalue solvers did not converge on this beam, or its numbers overflow f64); try discretization = \"tustin\"",
            method.as_str()
        ));
    }
    Ok(z)
}

/// Bilinear transform of a zpk (scipy.signal.bilinear_zpk).
pub fn tustin(zpk: &Zpk, t: f64) -> DiscreteZpk {
    let fs2 = C64::new(2.0 / t, 0.0);
    let map = |s: &C64| (fs2 + s) / (fs2 - s);
    let mut zeros: Vec<C64> = zpk.zeros.iter().map(map).collect();
    let poles: Vec<C64> = zpk.poles.iter().map(map).collect();
    let excess = poles.len().saturating_sub(zeros.len());
    zeros.extend(std::iter::repeat_n(C64::new(-1.0, 0.0), excess));
    // Interleave the factors so that high-order paths (n = 32: 60+ roots
    // far apart in magnitude) neither overflow nor underflow.
    let mut g = C64::new(zpk.gain, 0.0);
    let len = zpk.zeros.len().max(zpk.poles.len());
    for i in 0..len {
        if let Some(z) = zpk.zeros.get(i) {
            g *= fs2 - z;
        }
        if let Some(p) = zpk.poles.get(i) {
            g /= fs2 - p;
        }
    }
    DiscreteZpk {
        zeros,
        poles,
        gain: g.re,
    }
}

/// The paper's discretisation (Eqs. 36–37).
fn paper(path: &Path, zpk: &Zpk, t: f64) -> DiscreteZpk {
    let filter_poles = path.filter.poles();
    // The model part: every pole of zpk that is not a filter pole.
    let mut model_poles: Vec<C64> = zpk.poles.clone();
    for fp in &filter_poles {
        if let Some(i) = model_poles.iter().position(|p| (p - fp).norm() == 0.0) {
            model_poles.remove(i);
        }
    }
    let mut zeros = Vec::new();
    let mut poles = Vec::new();
    // Complex accumulation: conjugate pairs make the product real.
    let mut gain = C64::new(zpk.gain / path.filter.gain(), 0.0);
    // Backward difference: (s − r) → ((1 − rT) z − 1)/(T z).
    let one = C64::new(1.0, 0.0);
    let mut origin_poles: i64 = 0;
    for r in &zpk.zeros {
        let a = one - r * t;
        zeros.push(one / a);
        gain *= a / t;
        origin_poles += 1;
    }
    for r in &model_poles {
        let a = one - r * t;
        poles.push(one / a);
        gain /= a / t;
        origin_poles -= 1;
    }
    let mut gain = gain.re;
    // Impulse-invariant filter factors: (1 − p) z / (z − p).
    for fp in &filter_poles {
        let p = (fp * t).exp();
        poles.push(p);
        gain *= 1.0 - p.re;
        origin_poles -= 1; // its zero at z = 0 cancels one pole at the origin
    }
    // Net factor z^(−origin_poles): zeros at the origin when negative.
    for _ in 0..(-origin_poles).max(0) {
        zeros.push(C64::new(0.0, 0.0));
    }
    for _ in 0..origin_poles.max(0) {
        poles.push(C64::new(0.0, 0.0));
    }
    DiscreteZpk { zeros, poles, gain }
}

/// A single-input single-output state-space system (A, B, C, D).
pub type StateSpace = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, f64);

/// A real state-space realisation (A, B, C, D) of a proper zpk: a cascade of
/// first- and second-order real sections in controllable canonical form.
pub fn state_space(zpk: &Zpk) -> Result<StateSpace, String> {
    if zpk.zeros.len() > zpk.poles.len() {
        return Err("path is improper: more zeros than poles".into());
    }
    // Pole groups of order two where possible (complex pairs, and real
    // poles two by two), so that a complex zero pair always finds a section
    // (the stable form's imaginary-axis zeros over the filter's real poles).
    let mut pg: Vec<Vec<C64>> = Vec::new();
    let mut single: Option<C64> = None;
    for g in group(&zpk.poles) {
        if g.len() == 2 {
            pg.push(g);
        } else if let Some(r) = single.take() {
            pg.push(vec![r, g[0]]);
        } else {
            single = Some(g[0]);
        }
    }
    if let Some(r) = single {
        pg.push(vec![r]);
    }
    // Zeros: complex pairs first into the order-two sections, then the real
    // zeros wherever there is room.
    let mut zg = group(&zpk.zeros);
    zg.sort_by_key(|g| std::cmp::Reverse(g.len()));
    let mut taken: Vec<Vec<C64>> = vec![Vec::new(); pg.len()];
    for g in zg {
        let slot = (0..pg.len()).find(|&i| taken[i].len() + g.len() <= pg[i].len());
        match slot {
            Some(i) => taken[i].extend(g),
            None => return Err("could not build a proper cascade for the zoh realisation".into()),
        }
    }
    let sections: Vec<(Vec<f64>, Vec<f64>)> = pg
        .iter()
        .zip(&taken)
        .map(|(p, z)| (real_poly(z), real_poly(p)))
        .collect();
    // Series connection.
    let nx: usize = sections.iter().map(|(_, d)| d.len() - 1).sum();
    let mut a = DMatrix::<f64>::zeros(nx, nx);
    let mut b = DMatrix::<f64>::zeros(nx, 1);
    let mut c = DMatrix::<f64>::zeros(1, nx);
    let mut d = zpk.gain;
    // Running output map of the cascade so far: y = c x + d u.
    let mut off = 0;
    for (num, den) in &sections {
        let k = den.len() - 1;
        // Section: monic den (highest first) s^k + a1 s^{k−1} + ...; num padded to k+1.
        let mut nm = vec![0.0; k + 1 - num.len()];
        nm.extend_from_slice(num);
        let d_sec = nm[0];
        // Controllable canonical form.
        let mut asec = DMatrix::<f64>::zeros(k, k);
        for j in 0..k {
            asec[(0, j)] = -den[j + 1];
        }
        for i in 1..k {
            asec[(i, i - 1)] = 1.0;
        }
        let mut csec = DMatrix::<f64>::zeros(1, k);
        for j in 0..k {
            csec[(0, j)] = nm[j + 1] - d_sec * den[j + 1];
        }
        // The section's input is the previous output y = c x + d u.
        for i in 0..k {
            for j in 0..k {
                a[(off + i, off + j)] = asec[(i, j)];
            }
        }
        // x_sec' = asec x_sec + e1 (c_prev x_prev + d_prev u)
        for j in 0..off {
            a[(off, j)] += c[(0, j)];
        }
        b[(off, 0)] = d;
        // New output: csec x_sec + d_sec (c_prev x_prev + d_prev u)
        let mut cnew = DMatrix::<f64>::zeros(1, nx);
        for j in 0..off {
            cnew[(0, j)] = d_sec * c[(0, j)];
        }
        for j in 0..k {
            cnew[(0, off + j)] = csec[(0, j)];
        }
        c = cnew;
        d *= d_sec;
        off += k;
    }
    Ok((a, b, c, d))
}

/// Groups roots into real singles and conjugate pairs (im > 0 representative).
fn group(roots: &[C64]) -> Vec<Vec<C64>> {
    let mut out = Vec::new();
    let mut used = vec![false; roots.len()];
    for i in 0..roots.len() {
        if used[i] {
            continue;
        }
        used[i] = true;
        let r = roots[i];
        if r.im.abs() <= 1e-12 * r.norm().max(1.0) {
            out.push(vec![C64::new(r.re, 0.0)]);
            continue;
        }
        // find conjugate
        let j = (0..roots.len()).filter(|&j| !used[j]).min_by(|&a, &b| {
            (roots[a] - r.conj())
                .norm()
                .total_cmp(&(roots[b] - r.conj()).norm())
        });
        match j {
            Some(j) => {
                used[j] = true;
                out.push(vec![r, r.conj()]);
            }
            None => out.push(vec![C64::new(r.re, 0.0)]),
        }
    }
    out
}

/// Monic real polynomial (highest first) with the given roots.
fn real_poly(roots: &[C64]) -> Vec<f64> {
    let mut p = vec![C64::new(1.0, 0.0)];
    for r in roots {
        let mut q = vec![C64::new(0.0, 0.0); p.len() + 1];
        for (i, c) in p.iter().enumerate() {
            q[i] += c;
            q[i + 1] -= c * r;
        }
        p = q;
    }
    p.into_iter().map(|c| c.re).collect()
}

/// Step-invariant discretisation via the matrix exponential.
fn zoh(zpk: &Zpk, t: f64) -> Result<DiscreteZpk, String> {
    let (a, b, c, d) = state_space(zpk)?;
    let nx = a.nrows();
    let mut aug = DMatrix::<f64>::zeros(nx + 1, nx + 1);
    for i in 0..nx {
        for j in 0..nx {
            aug[(i, j)] = a[(i, j)] * t;
        }
        aug[(i, nx)] = b[(i, 0)] * t;
    }
    let e = aug.exp();
    let ad = e.view((0, 0), (nx, nx)).into_owned();
    let bd = e.view((0, nx), (nx, 1)).into_owned();
    let poles: Vec<C64> = zpk.poles.iter().map(|p| (p * t).exp()).collect();
    // Zeros of (Ad, Bd, C, D).
    let zeros: Vec<C64> = if d.abs() > 1e-300 && d.abs() > 1e-12 * (c.norm() * bd.norm()) {
        let m = &ad - &bd * &c / d;
        eig(&m)
    } else {
        let cb = (&c * &bd)[(0, 0)];
        if cb == 0.0 {
            return Err("zoh: relative degree above one; cannot find the zeros".into());
        }
        let m = &ad - &bd * (&c * &ad) / cb;
        let mut z = eig(&m);
        // One eigenvalue is exactly zero (null vector Ad⁻¹Bd): drop it.
        z.sort_by(|x, y| x.norm().total_cmp(&y.norm()));
        if !z.is_empty() {
            z.remove(0);
        }
        z
    };
    // Gain: match H at a point away from poles and zeros (z0 = 2, outside the unit circle).
    let z0 = 2.0;
    let mut ident = DMatrix::<f64>::identity(nx, nx) * z0;
    ident -= &ad;
    let h0 = match ident.lu().solve(&bd) {
        Some(x) => (&c * x)[(0, 0)] + d,
        None => return Err("zoh: singular resolvent".into()),
    };
    let mut shape = DiscreteZpk {
        zeros,
        poles,
        gain: 1.0,
    };
    let s0 = shape.eval(C64::new(z0, 0.0)).re;
    shape.gain = h0 / s0;
    // Clean imaginary dust on real roots.
    for r in shape.zeros.iter_mut() {
        if r.im.abs() < 1e-13 {
            r.im = 0.0;
        }
    }
    Ok(shape)
}

fn eig(m: &DMatrix<f64>) -> Vec<C64> {
    model_derive::roots::general_eigenvalues(m)
}
