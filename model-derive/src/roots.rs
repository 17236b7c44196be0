//! Poles and zeros from eigenproblems.
//!
//! Every polynomial in σ that flexid needs is, exactly, a constant times the
//! characteristic polynomial of a small rational matrix (see
//! [`crate::lumped::Lumped::zero_matrix`]). Its roots are therefore taken as
//! that matrix's eigenvalues (faer's real Schur form; nalgebra's symmetric
//! solver where the matrix is symmetric), the way scipy.signal takes zeros
//! from a state-space pencil — never by expanding a high-order polynomial in
//! floating point and re-factoring it. Each root ζ in σ = s²/ω² gives the
//! pair s = ±ω√ζ, i.e. one natural second-order factor s² − ω²ζ.

use crate::exact::{QMat, QPoly, to_f64};
use nalgebra::{Complex, DMatrix};

/// A complex number.
pub type C64 = Complex<f64>;

/// A σ-polynomial known as `factor · det(σI − matrix)`, with its exact form.
#[derive(Clone, Debug)]
pub struct SigmaPoly {
    /// The exact polynomial in σ (lowest power first).
    pub exact: QPoly,
    /// A matrix whose characteristic polynomial is `exact / lead(exact)`,
    /// when one is known.
    pub matrix: Option<QMat>,
    /// True if `matrix` is symmetric (a better-conditioned solver applies).
    pub symmetric: bool,
    /// The roots, once computed (certification costs exact arithmetic).
    pub roots_cache: std::sync::OnceLock<Vec<C64>>,
}

impl SigmaPoly {
    /// The roots in σ. Roots that are exactly zero (known from the exact
    /// coefficients) are returned as exact zeros.
    pub fn roots(&self) -> Vec<C64> {
        self.roots_cache
            .get_or_init(|| self.compute_roots())
            .clone()
    }

    fn compute_roots(&self) -> Vec<C64> {
        let deg = self.exact.degree();
        if self.exact.is_zero() || deg == 0 {
            return Vec::new();
        }
        let zero_mult = self.exact.zero_root_multiplicity();
        let mut r: Vec<C64> = match &self.matrix {
            Some(m) if m.rows == deg => {
                if self.symmetric {
                    sym_eigenvalues(m)
                        .into_iter()
                        .map(|x| C64::new(x, 0.0))
                        .collect()
                } else {
                    eigenvalues(m)
                }
            }
            _ => companion_roots(&self.exact),
        };
        // Replace the numerically-zero eigenvalues by the exact zeros.
        r.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
        for z in r.iter_mut().take(zero_mult) {
            *z = C64::new(0.0, 0.0);
        }
        polish_roots(&self.exact, &mut r);
        r
    }
}

/// Newton's method on the **exact** polynomial, from the eigenvalues.
///
/// The eigenvalues are backward stable for their matrix, but the zero
/// matrices −(A + B_j C_i/D_ij) are non-normal and ill-conditioned for large
/// n, so their eigenvalues lose digits as n grows (BENCHMARKS §4: a relative
/// error of 2.7e−6 in g22 at n = 16). The exact σ-polynomial is known, so
/// each root is refined by Newton steps x ← x − p(x)/p′(x) with p and p′
/// evaluated exactly at the f64 iterate (integer Horner: no rounding until
/// the step itself is rounded to f64), which converges to within an ulp of
/// the true root. A step is taken only while it shrinks, and a refined root
/// is kept only if it stayed closer to its eigenvalue than to any other
/// eigenvalue (so that Newton cannot wander into a neighbour's root, which
/// would drop a root and duplicate another). Exact zero roots stay exact.
pub fn polish_roots(exact: &QPoly, roots: &mut [C64]) {
    let deg = exact.degree();
    if deg == 0 || roots.is_empty() || roots.iter().any(|r| !r.re.is_finite() || !r.im.is_finite())
    {
        return;
    }
    let poly = IntPoly::new(exact);
    if let Some(real) = poly.certified_real_roots(roots) {
        for (r, x) in roots.iter_mut().zip(real) {
            *r = C64::new(x, 0.0);
        }
        roots.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
        return;
    }
    let original: Vec<C64> = roots.to_vec();
    for (k, r) in roots.iter_mut().enumerate() {
        if *r == C64::new(0.0, 0.0) {
            continue;
        }
        let start = *r;
        let polished = if start.im == 0.0 {
            poly.newton_real(start.re).map(|x| C64::new(x, 0.0))
        } else {
            poly.newton_complex(start)
        };
        let Some(p) = polished else { continue };
        let nearest_other = original
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != k)
            .map(|(_, o)| (o - start).norm())
            .fold(f64::INFINITY, f64::min);
        if (p - start).norm() < 0.5 * nearest_other {
            *r = p;
        }
    }
}

/// A polynomial with integer coefficients (the exact one times the lcm of
/// its denominators: same roots), lowest power first, with its derivative.
struct IntPoly {
    c: Vec<num_bigint::BigInt>,
    d: Vec<num_bigint::BigInt>,
}

impl IntPoly {
    fn new(p: &QPoly) -> IntPoly {
        use num_integer::Integer;
        let mut l = num_bigint::BigInt::from(1);
        for v in &p.0 {
            l = l.lcm(v.denom());
        }
        let lq = crate::exact::Q::from_integer(l);
        let c: Vec<num_bigint::BigInt> = p.0.iter().map(|v| (v * &lq).to_integer()).collect();
        let d = c
            .iter()
            .enumerate()
            .skip(1)
            .map(|(k, v)| v * num_bigint::BigInt::from(k))
            .collect();
        IntPoly { c, d }
    }

    /// Σ c_k a^k 2^{f(deg−k)} = 2^{f·deg}·p(a/2^f), exactly.
    fn horner(c: &[num_bigint::BigInt], a: &num_bigint::BigInt, f: usize) -> num_bigint::BigInt {
        let mut acc = num_bigint::BigInt::from(0);
        for (i, ck) in c.iter().rev().enumerate() {
            // The i-th coefficient from the top, c_{deg−i}, weighs 2^{f·i}.
            acc = acc * a + (ck << (f * i));
        }
        acc
    }

    /// Gaussian-integer Horner: 2^{f·deg}·p((a + ib)/2^f), exactly.
    fn horner_c(
        c: &[num_bigint::BigInt],
        a: &num_bigint::BigInt,
        b: &num_bigint::BigInt,
        f: usize,
    ) -> (num_bigint::BigInt, num_bigint::BigInt) {
        let (mut re, mut im) = (num_bigint::BigInt::from(0), num_bigint::BigInt::from(0));
        for (i, ck) in c.iter().rev().enumerate() {
            let nre = &re * a - &im * b + (ck << (f * i));
            let nim = &re * b + &im * a;
            re = nre;
            im = nim;
        }
        (re, im)
    }

    /// The `k` (1 or 2) roots of p that `found` (certified, the other m − k
    /// roots) leaves: from Vieta — the sum of all roots −c_{m−1}/c_m and,
    /// for two, the product (−1)^m c_0/c_m (in logarithms) — refined by
    /// exact Newton steps and certified by sign changes around and between
    /// them; `None` when they are not two distinct real roots.
    fn vieta_rest(&self, found: &[f64], k: usize) -> Option<Vec<f64>> {
        let m = self.c.len().checked_sub(1)?;
        let cm = &self.c[m];
        let sum_all = to_f64(&crate::exact::Q::new(-self.c[m - 1].clone(), cm.clone()));
        let s = sum_all - found.iter().sum::<f64>();
        let polish = |x0: f64| -> f64 {
            let mut x = x0;
            for _ in 0..8 {
                match self.step_real(x) {
                    Some(dx) if dx.is_finite() && x - dx != x => x -= dx,
                    _ => break,
                }
            }
            x
        };
        let certified = |a: f64, b: f64| -> Option<bool> {
            // a < b: sign(p) must flip at a and again at b.
            let eps = |x: f64| x.abs() * 1e-13;
            let (l, mid, r) = (a - eps(a), 0.5 * (a + b), b + eps(b));
            let (sl, sm, sr) = (self.sign_at(l)?, self.sign_at(mid)?, self.sign_at(r)?);
            Some(sl != 0 && sm != 0 && sr != 0 && sl != sm && sm != sr)
        };
        if k == 1 {
            let x = polish(s);
            let e = x.abs() * 1e-13;
            let (sl, sr) = (self.sign_at(x - e)?, self.sign_at(x + e)?);
            return (x.is_finite() && sl != sr).then_some(vec![x]);
        }
        if k != 2 || self.c[0].bits() == 0 {
            return None;
        }
        let sign_all = if (m % 2 == 1) ^ (self.c[0].sign() != cm.sign()) {
            -1.0
        } else {
            1.0
        };
        let ln_all = big_ln(&self.c[0]) - big_ln(cm);
        let sign_found: f64 = found.iter().map(|x| x.signum()).product();
        let ln_found: f64 = found.iter().map(|x| x.abs().ln()).sum();
        let q = sign_all * sign_found * (ln_all - ln_found).exp();
        let disc = s * s - 4.0 * q;
        if !(disc > 0.0 && q.is_finite() && s.is_finite()) {
            return None;
        }
        let t = -0.5 * (s + s.signum() * disc.sqrt());
        let (r1, r2) = (-t, -q / t);
        let (a, b) = (polish(r1.min(r2)), polish(r1.max(r2)));
        (a < b && certified(a, b)?).then_some(vec![a, b])
    }

    /// The sign of p at a real f64 point, exactly, and ln|p| (to f64).
    fn value_at(&self, x: f64) -> Option<(i8, f64)> {
        let (a, f) = dyadic(x)?;
        let v = Self::horner(&self.c, &a, f);
        let deg = self.c.len().saturating_sub(1);
        Some(match v.sign() {
            num_bigint::Sign::Minus => (-1, big_ln(&v) - (f * deg) as f64 * std::f64::consts::LN_2),
            num_bigint::Sign::NoSign => (0, f64::NEG_INFINITY),
            num_bigint::Sign::Plus => (1, big_ln(&v) - (f * deg) as f64 * std::f64::consts::LN_2),
        })
    }

    /// The sign of p at a real f64 point, exactly.
    fn sign_at(&self, x: f64) -> Option<i8> {
        let (a, f) = dyadic(x)?;
        let v = Self::horner(&self.c, &a, f);
        Some(match v.sign() {
            num_bigint::Sign::Minus => -1,
            num_bigint::Sign::NoSign => 0,
            num_bigint::Sign::Plus => 1,
        })
    }

    /// Every root, certified real and simple, to within an ulp — or `None`.
    ///
    /// The eigenvalue estimates only *locate* the roots: the sign of p is
    /// evaluated exactly between consecutive estimates (geometric midpoints,
    /// each sign of the real line apart) and, where that does not show a
    /// sign change per root, on a dense logarithmic grid (200 points per
    /// decade between the Cauchy bounds). When the sign changes equal the
    /// number of nonzero roots, each bracket holds exactly one simple real
    /// root, which is refined by safeguarded Newton (exact steps, bisection
    /// whenever a step would leave the bracket). This is what makes the
    /// zeros of large-n models right even where the non-normal zero
    /// matrices put complex pairs in place of real roots (n = 16: a pair
    /// 1.9e−1 off; BENCHMARKS §4). Estimates must number `deg`, with the
    /// exact zero roots among them.
    fn certified_real_roots(&self, estimates: &[C64]) -> Option<Vec<f64>> {
        let zero_mult = self
            .c
            .iter()
            .take_while(|c| c.sign() == num_bigint::Sign::NoSign)
            .count();
        let deg = self.c.len().checked_sub(1)?;
        if estimates.len() != deg || zero_mult > deg {
            return None;
        }
        let m = deg - zero_mult;
        if m == 0 {
            return Some(vec![0.0; zero_mult]);
        }
        if zero_mult > 0 {
            return self.deflated_real_roots(zero_mult, estimates);
        }
        let (lower, upper) = self.root_bounds()?;
        let in_range = |x: f64| x.abs() > lower && x.abs() < upper;
        // Pass 1: geometric midpoints between consecutive estimates.
        let mut est: Vec<f64> = estimates
            .iter()
            .filter(|e| e.norm() != 0.0)
            .map(|e| if e.re >= 0.0 { e.norm() } else { -e.norm() })
            .filter(|x| in_range(*x))
            .collect();
        est.sort_by(f64::total_cmp);
        let mut points: Vec<f64> = Vec::new();
        for w in est.windows(2) {
            if w[0].signum() == w[1].signum() {
                points.push(w[0].signum() * (w[0] * w[1]).abs().sqrt());
            }
        }
        let mut brackets = self
            .brackets_at(&mut points, lower, upper)
            .unwrap_or_default();
        if brackets.len() != m {
            match self.grid_brackets(m, lower, upper)? {
                Bracketed::All(b) => brackets = b,
                Bracketed::AllButOneOrTwo(b) => {
                    // One or two roots still hidden (the crowded top of the
                    // spectrum, closer than 1 %): every other root is
                    // bracketed, so Vieta's sum and product give the rest.
                    let mut found = Vec::with_capacity(m);
                    for &(lo, hi, s_lo) in &b {
                        found.push(self.refine_in(lo, hi, s_lo, None)?);
                    }
                    let mut rest = self.vieta_rest(&found, m - found.len())?;
                    found.append(&mut rest);
                    return Some(found);
                }
            }
        }
        let mut out = Vec::with_capacity(m);
        for (lo, hi, s_lo) in brackets {
            let start = estimates
                .iter()
                .map(|e| if e.re >= 0.0 { e.norm() } else { -e.norm() })
                .find(|&x| x > lo && x < hi);
            out.push(self.refine_in(lo, hi, s_lo, start)?);
        }
        Some(out)
    }

    /// [`certified_real_roots`](Self::certified_real_roots) of p(σ) = σ^k·q(σ):
    /// the k exact zero roots (σ^k changes sign at 0 itself), then q's roots
    /// from the estimates of largest modulus.
    fn deflated_real_roots(&self, zero_mult: usize, estimates: &[C64]) -> Option<Vec<f64>> {
        let c: Vec<num_bigint::BigInt> = self.c[zero_mult..].to_vec();
        let d = c
            .iter()
            .enumerate()
            .skip(1)
            .map(|(k, v)| v * num_bigint::BigInt::from(k))
            .collect();
        let deflated = IntPoly { c, d };
        let nonzero: Vec<C64> = {
            let mut e = estimates.to_vec();
            e.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
            e.split_off(zero_mult)
        };
        let mut out = vec![0.0; zero_mult];
        out.append(&mut deflated.certified_real_roots(&nonzero)?);
        Some(out)
    }

    /// Bounds lower < |x| < upper on the (nonzero) roots, p(0) ≠ 0: Fujiwara
    /// on p and on its reverse, |x| ≤ 2·max_k |c_k/c_m|^{1/(m−k)}, in log2
    /// from the bit lengths (|c| < 2^bits ≤ 2|c|), so rounded outward.
    fn root_bounds(&self) -> Option<(f64, f64)> {
        let nz = &self.c;
        let m = nz.len() - 1;
        let lg = |x: &num_bigint::BigInt| x.bits() as f64;
        let (lo_c, hi_c) = (lg(&nz[0]) - 1.0, lg(&nz[m]) - 1.0);
        let up_log2 = (0..m)
            .filter(|&k| nz[k].bits() > 0)
            .map(|k| (lg(&nz[k]) - hi_c) / (m - k) as f64)
            .fold(f64::NEG_INFINITY, f64::max);
        let lo_log2 = (1..=m)
            .filter(|&k| nz[k].bits() > 0)
            .map(|k| (lg(&nz[k]) - lo_c) / k as f64)
            .fold(f64::NEG_INFINITY, f64::max);
        let upper = 2f64.powf(up_log2 + 1.0);
        let lower = 2f64.powf(-(lo_log2 + 1.0));
        (upper.is_finite() && lower > 0.0 && lower < upper).then_some((lower, upper))
    }

    /// The sign changes of p over `points` and ±lower, ±upper: (lo, hi,
    /// sign at lo) per change; `None` if a point hits a root exactly (the
    /// caller then tries the grid).
    fn brackets_at(
        &self,
        points: &mut Vec<f64>,
        lower: f64,
        upper: f64,
    ) -> Option<Vec<(f64, f64, i8)>> {
        points.retain(|x| x.is_finite() && *x != 0.0);
        points.extend([upper, -upper, lower, -lower]);
        points.sort_by(f64::total_cmp);
        points.dedup();
        let signs: Vec<i8> = points
            .iter()
            .map(|&x| self.sign_at(x))
            .collect::<Option<_>>()?;
        let mut b = Vec::new();
        for k in 1..points.len() {
            if signs[k] == 0 || signs[k - 1] == 0 {
                return None;
            }
            if signs[k] != signs[k - 1] {
                b.push((points[k - 1], points[k], signs[k - 1]));
            }
        }
        Some(b)
    }

    /// Descartes: whether p(x) (`flip`: p(−x)) has a sign variation, i.e.
    /// may have a positive (negative) root.
    fn may_have_roots(&self, flip: bool) -> bool {
        let signs: Vec<bool> = self
            .c
            .iter()
            .enumerate()
            .filter(|(_, c)| c.bits() > 0)
            .map(|(k, c)| (c.sign() == num_bigint::Sign::Minus) ^ (flip && k % 2 == 1))
            .collect();
        signs.windows(2).any(|w| w[0] != w[1])
    }

    /// Passes 2 and 3 of [`certified_real_roots`](Self::certified_real_roots):
    /// the `m` roots' brackets on a dense logarithmic grid on both half-lines
    /// between the root bounds (the estimates cannot be trusted to say
    /// where: at n = 32 the zero matrices' eigenvalues reach 1e12·i), then
    /// zooms into local minima of |p| without a sign change (roots closer
    /// than the grid's 1.2 %: 64 points across the minimum's two cells, up
    /// to 4 times). `None` if fewer than m − 2 are found.
    fn grid_brackets(&self, m: usize, lower: f64, upper: f64) -> Option<Bracketed> {
        let (l0, l1) = (lower.log10(), upper.log10());
        let steps = ((l1 - l0) * 200.0).ceil().clamp(1.0, 10_000.0) as usize;
        // No sign variation in p(x) (p(−x)): no positive (negative) root,
        // and that half-line needs no grid.
        let (pos, neg) = (self.may_have_roots(false), self.may_have_roots(true));
        let mut grid: Vec<f64> = Vec::with_capacity(2 * steps + 2);
        for k in 0..=steps {
            let x = 10f64.powf(l0 + (l1 - l0) * k as f64 / steps as f64);
            if pos {
                grid.push(x);
            }
            if neg {
                grid.push(-x);
            }
        }
        grid.extend([upper, -upper, lower, -lower]);
        grid.retain(|x| x.is_finite() && *x != 0.0);
        grid.sort_by(f64::total_cmp);
        grid.dedup();
        let mut at: Vec<(f64, i8, f64)> = grid
            .iter()
            .map(|&x| self.value_at(x).map(|(s, l)| (x, s, l)))
            .collect::<Option<_>>()?;
        for _ in 0..4 {
            if brackets_of(&at)?.len() >= m {
                break;
            }
            let mut zoom: Vec<f64> = Vec::new();
            for k in 1..at.len().saturating_sub(1) {
                let (a, b, c) = (at[k - 1], at[k], at[k + 1]);
                if a.1 == b.1 && b.1 == c.1 && b.2 < a.2 && b.2 < c.2 {
                    for i in 1..64 {
                        let x = a.0 + (c.0 - a.0) * i as f64 / 64.0;
                        if x != a.0 && x != b.0 && x != c.0 && x != 0.0 {
                            zoom.push(x);
                        }
                    }
                }
            }
            if zoom.is_empty() {
                break;
            }
            for x in zoom {
                let (sg, l) = self.value_at(x)?;
                at.push((x, sg, l));
            }
            at.sort_by(|p, q| p.0.total_cmp(&q.0));
            at.dedup_by(|p, q| p.0 == q.0);
        }
        let brackets = brackets_of(&at)?;
        if brackets.len() == m {
            Some(Bracketed::All(brackets))
        } else if brackets.len() + 2 == m || brackets.len() + 1 == m {
            Some(Bracketed::AllButOneOrTwo(brackets))
        } else {
            None
        }
    }

    /// The root in (lo, hi), where p changes sign once (p(lo) has sign
    /// `s_lo`): Newton with exact steps from `start` (or the bracket's
    /// middle), bisection — geometric where the bracket spans decades —
    /// whenever a step would leave the bracket or the bracket did not halve
    /// in two steps, until the bracket is two adjacent floats.
    fn refine_in(&self, mut lo: f64, mut hi: f64, s_lo: i8, start: Option<f64>) -> Option<f64> {
        let bisect = |lo: f64, hi: f64| {
            let mid = 0.5 * (lo + hi);
            if (lo > 0.0 || hi < 0.0) && hi / lo > 4.0 {
                let g = lo.signum() * (lo * hi).abs().sqrt();
                if g > lo && g < hi { g } else { mid }
            } else {
                mid
            }
        };
        let mut x = start.unwrap_or_else(|| bisect(lo, hi));
        let mut widths = [f64::INFINITY; 2];
        for _ in 0..2000 {
            let s = self.sign_at(x)?;
            if s == 0 {
                return Some(x);
            }
            if s == s_lo {
                lo = x;
            } else {
                hi = x;
            }
            let mid = 0.5 * (lo + hi);
            if mid == lo || mid == hi {
                break; // adjacent floats
            }
            let width = hi - lo;
            let stalled = width > 0.5 * widths[1];
            widths = [width, widths[0]];
            let newton = self
                .step_real(x)
                .map(|dx| x - dx)
                .filter(|n| n.is_finite() && *n > lo && *n < hi && *n != x);
            x = match newton {
                Some(n) if !stalled => n,
                _ => bisect(lo, hi),
            };
        }
        // The float of the final bracket nearer the root (by |p| is not
        // available exactly without a division; Newton's last step decides).
        let mid = 0.5 * (lo + hi);
        Some(match self.step_real(mid) {
            Some(dx) if dx.is_finite() => (mid - dx).clamp(lo, hi),
            _ => mid,
        })
    }

    /// The Newton step p(x)/p′(x) at a real f64 point, rounded once.
    fn step_real(&self, x: f64) -> Option<f64> {
        let (a, f) = dyadic(x)?;
        let p = Self::horner(&self.c, &a, f);
        let dp = Self::horner(&self.d, &a, f);
        if dp == num_bigint::BigInt::from(0) {
            return None;
        }
        // p(x)/p′(x) = (P/2^{f·deg}) / (D/2^{f(deg−1)}) = P / (D·2^f).
        Some(to_f64(&crate::exact::Q::new(p, dp << f)))
    }

    fn newton_real(&self, x0: f64) -> Option<f64> {
        let mut x = x0;
        let mut last = f64::INFINITY;
        for _ in 0..60 {
            let dx = self.step_real(x)?;
            if !dx.is_finite() || dx.abs() >= last {
                break;
            }
            last = dx.abs();
            let next = x - dx;
            if next == x {
                break;
            }
            x = next;
        }
        x.is_finite().then_some(x)
    }

    fn step_complex(&self, z: C64) -> Option<C64> {
        let (a, fa) = dyadic(z.re)?;
        let (b, fb) = dyadic(z.im)?;
        let f = fa.max(fb);
        let (a, b) = (a << (f - fa), b << (f - fb));
        let (pr, pi) = Self::horner_c(&self.c, &a, &b, f);
        let (dr, di) = Self::horner_c(&self.d, &a, &b, f);
        // P/(D·2^f) = P·conj(D) / (|D|²·2^f)
        let den = (&dr * &dr + &di * &di) << f;
        if den == num_bigint::BigInt::from(0) {
            return None;
        }
        let re = &pr * &dr + &pi * &di;
        let im = &pi * &dr - &pr * &di;
        Some(C64::new(
            to_f64(&crate::exact::Q::new(re, den.clone())),
            to_f64(&crate::exact::Q::new(im, den)),
        ))
    }

    fn newton_complex(&self, z0: C64) -> Option<C64> {
        let mut z = z0;
        let mut last = f64::INFINITY;
        for _ in 0..60 {
            let dz = self.step_complex(z)?;
            let m = dz.norm();
            if !m.is_finite() || m >= last {
                break;
            }
            last = m;
            let next = z - dz;
            if next == z {
                break;
            }
            z = next;
        }
        (z.re.is_finite() && z.im.is_finite()).then_some(z)
    }
}

/// What the grid found: a bracket for every root, or for all but one or
/// two (which Vieta's relations then give).
enum Bracketed {
    All(Vec<(f64, f64, i8)>),
    AllButOneOrTwo(Vec<(f64, f64, i8)>),
}

/// The sign changes of evaluated, sorted points (x, sign, ln|p|) as
/// brackets (lo, hi, sign at lo); `None` if a point is an exact root.
fn brackets_of(at: &[(f64, i8, f64)]) -> Option<Vec<(f64, f64, i8)>> {
    let mut b = Vec::new();
    for w in at.windows(2) {
        if w[0].1 == 0 || w[1].1 == 0 {
            return None;
        }
        if w[0].1 != w[1].1 {
            b.push((w[0].0, w[1].0, w[0].1));
        }
    }
    Some(b)
}

/// x = a / 2^f exactly, with a an integer and f ≥ 0 (None for non-finite x).
fn dyadic(x: f64) -> Option<(num_bigint::BigInt, usize)> {
    if !x.is_finite() {
        return None;
    }
    if x == 0.0 {
        return Some((num_bigint::BigInt::from(0), 0));
    }
    let bits = x.to_bits();
    let sign = if bits >> 63 == 1 { -1i64 } else { 1 };
    let exp = ((bits >> 52) & 0x7ff) as i64;
    let frac = bits & ((1u64 << 52) - 1);
    let (mant, e) = if exp == 0 {
        (frac, -1074)
    } else {
        (frac | (1u64 << 52), exp - 1075)
    };
    let a = num_bigint::BigInt::from(mant) * sign;
    if e >= 0 {
        Some((a << (e as usize), 0))
    } else {
        Some((a, (-e) as usize))
    }
}

/// Eigenvalues of a symmetric rational matrix, ascending.
pub fn sym_eigenvalues(m: &QMat) -> Vec<f64> {
    let a = DMatrix::from_row_slice(m.rows, m.cols, &m.to_f64());
    let mut v: Vec<f64> = a.symmetric_eigenvalues().iter().copied().collect();
    v.sort_by(f64::total_cmp);
    v
}

/// Eigenvalues of a general rational matrix (faer, real Schur form).
pub fn eigenvalues(m: &QMat) -> Vec<C64> {
    general_eigenvalues(&DMatrix::from_row_slice(m.rows, m.cols, &m.to_f64()))
}

/// Eigenvalues of a square real matrix: faer's real Schur form, nalgebra's
/// Schur iteration (bounded to 1000·n sweeps) as a second opinion. Never
/// hangs and never panics: a matrix with non-finite entries, or one on which
/// both solvers fail to converge, gives NaN eigenvalues, which every caller
/// refuses with an error naming the model (a derivation must not hang a
/// build on an absurd but finite model file; `tests/properties.rs` feeds it
/// mutated files).
pub fn general_eigenvalues(a: &DMatrix<f64>) -> Vec<C64> {
    let n = a.nrows();
    let nan = || vec![C64::new(f64::NAN, f64::NAN); n];
    if n == 0 || n != a.ncols() {
        return if n == 0 { Vec::new() } else { nan() };
    }
    if a.iter().any(|x| !x.is_finite()) {
        return nan();
    }
    let f = faer::Mat::<f64>::from_fn(n, n, |i, j| a[(i, j)]);
    if let Ok(ev) = f.eigenvalues() {
        let v: Vec<C64> = ev.into_iter().map(|c| C64::new(c.re, c.im)).collect();
        if v.len() == n && v.iter().all(|c| c.re.is_finite() && c.im.is_finite()) {
            return v;
        }
    }
    match a.clone().try_schur(f64::EPSILON, 1000 * n) {
        Some(s) => {
            let v: Vec<C64> = s.complex_eigenvalues().iter().copied().collect();
            if v.len() == n { v } else { nan() }
        }
        None => nan(),
    }
}

/// Fallback for a polynomial with no known matrix: the eigenvalues of its
/// balanced companion matrix. Only used for degenerate models whose direct
/// terms vanish; flagged in the derivation report.
pub fn companion_roots(p: &QPoly) -> Vec<C64> {
    let deg = p.degree();
    if deg == 0 {
        return Vec::new();
    }
    let c = p.to_f64();
    let lead = c[deg];
    let mut m = DMatrix::<f64>::zeros(deg, deg);
    for j in 0..deg {
        m[(0, j)] = -c[deg - 1 - j] / lead;
    }
    for i in 1..deg {
        m[(i, i - 1)] = 1.0;
    }
    general_eigenvalues(&m)
}

/// s-plane roots of a σ-root ζ: s = ±ω√ζ (ω² = `omega2`).
pub fn s_pair(zeta: C64, omega2: f64) -> [C64; 2] {
    if zeta == C64::new(0.0, 0.0) {
        return [C64::new(0.0, 0.0); 2];
    }
    let r = (zeta * omega2).sqrt();
    // Orient each pair so that the first root has a non-negative imaginary part.
    if r.im < 0.0 || (r.im == 0.0 && r.re < 0.0) {
        [-r, r]
    } else {
        [r, -r]
    }
}

/// Evaluates a rational polynomial at a complex point, in f64 (Horner);
/// only used in tests and reports, never to find roots.
pub fn eval_poly_c(p: &QPoly, x: C64) -> C64 {
    let mut acc = C64::new(0.0, 0.0);
    for c in p.0.iter().rev() {
        acc = acc * x + C64::new(to_f64(c), 0.0);
    }
    acc
}

/// How far `lead · Π(σ − ζ)` is from the exact polynomial, as the largest
/// |ln|product| − ln|exact|| over test points σ placed between and beyond
/// the roots (on the side away from them, so neither side is near zero):
/// ≈ the relative error of the factored form that the discretisation uses.
/// Exact evaluation (integer Horner), no overflow (logarithms).
pub fn factored_log_error(exact: &QPoly, roots: &[C64]) -> f64 {
    let deg = exact.degree();
    if deg == 0 || exact.is_zero() {
        return 0.0;
    }
    if roots.len() != deg || roots.iter().any(|r| !r.re.is_finite() || !r.im.is_finite()) {
        return f64::INFINITY;
    }
    let poly = IntPoly::new(exact);
    let lead = poly.c[deg].clone();
    let lead_ln = big_ln(&lead);
    let mut mags: Vec<f64> = roots
        .iter()
        .map(|r| r.norm())
        .filter(|m| *m > 0.0)
        .collect();
    mags.sort_by(f64::total_cmp);
    let mut points: Vec<f64> = mags.windows(2).map(|w| (w[0] * w[1]).sqrt()).collect();
    if let (Some(a), Some(b)) = (mags.first(), mags.last()) {
        points.push(0.5 * a);
        points.push(2.0 * b);
    } else {
        points.push(1.0);
    }
    let mut worst: f64 = 0.0;
    for mag in points {
        for x in [mag, -mag] {
            // The product's log-magnitude.
            let prod_ln: f64 = roots
                .iter()
                .map(|r| (C64::new(x, 0.0) - r).norm().ln())
                .sum::<f64>()
                + lead_ln;
            let Some((a, f)) = dyadic(x) else {
                return f64::INFINITY;
            };
            let v = IntPoly::horner(&poly.c, &a, f);
            if v.bits() == 0 {
                continue; // x is a root: nothing to compare
            }
            let exact_ln = big_ln(&v) - (f * deg) as f64 * std::f64::consts::LN_2;
            worst = worst.max((prod_ln - exact_ln).abs());
        }
    }
    worst
}

/// ln|x| of a nonzero big integer, to f64 accuracy.
fn big_ln(x: &num_bigint::BigInt) -> f64 {
    use num_traits::ToPrimitive;
    let bits = x.bits();
    if bits <= 1000 {
        return x.to_f64().map(|v| v.abs().ln()).unwrap_or(f64::NAN);
    }
    let shift = bits - 64;
    let top = (x.magnitude() >> shift).to_f64().unwrap_or(f64::NAN);
    top.ln() + shift as f64 * std::f64::consts::LN_2
}

#[cfg(test)]
mod certified_tests {
    use super::*;
    use crate::lumped::Lumped;

    /// n = 16: the zero matrices' eigenvalues put complex pairs where the
    /// exact numerators have real roots (BENCHMARKS §4); the certified
    /// roots reproduce every polynomial to ~1e−14.
    #[test]
    fn large_n_roots_reproduce_the_exact_polynomials() {
        let l = Lumped::new(16);
        let t = l.transfer();
        let mut polys: Vec<(String, SigmaPoly)> = vec![(
            "d".into(),
            SigmaPoly {
                exact: t.den.clone(),
                matrix: Some(l.symmetric.scale(&-crate::exact::Q::from_integer(1.into()))),
                symmetric: true,
                roots_cache: Default::default(),
            },
        )];
        for i in 0..2 {
            for j in 0..2 {
                polys.push((
                    format!("g{}{}", i + 1, j + 1),
                    SigmaPoly {
                        exact: t.num[i][j].clone(),
                        matrix: l.zero_matrix(i, j),
                        symmetric: false,
                        roots_cache: Default::default(),
                    },
                ));
            }
        }
        for (name, p) in &polys {
            let r = p.roots();
            assert_eq!(r.len(), p.exact.degree(), "{name}");
            assert!(r.iter().all(|z| z.im == 0.0), "{name}: all real");
            let e = factored_log_error(&p.exact, &r);
            assert!(e < 1e-12, "{name}: {e:e}");
        }
        // The raw eigenvalues of g22's zero matrix are far off (what the
        // certification replaces).
        let raw = eigenvalues(&l.zero_matrix(1, 1).unwrap());
        assert!(factored_log_error(&t.num[1][1], &raw) > 1e-3);
    }

    /// The σ-polynomials depend on n alone (the physical scales enter
    /// afterwards), so checking every n checks every model file: for
    /// n = 1..=20 every root of d, the g_ij numerators and det G is real
    /// where the exact polynomial says so and the factored forms reproduce
    /// the exact polynomials to 1e−12 (n = 32, 48, 64: BENCHMARKS §4).
    #[test]
    fn every_n_up_to_20_has_certified_roots() {
        for n in 1..=20 {
            let l = Lumped::new(n);
            let t = l.transfer();
            let mut polys = vec![(
                "d",
                t.den.clone(),
                Some(l.symmetric.scale(&-crate::exact::Q::from_integer(1.into()))),
                true,
            )];
            for (name, i, j) in [("g11", 0, 0), ("g12", 0, 1), ("g21", 1, 0), ("g22", 1, 1)] {
                polys.push((name, t.num[i][j].clone(), l.zero_matrix(i, j), false));
            }
            polys.push(("det G", t.det_num.clone(), l.det_zero_matrix(), false));
            for (name, exact, matrix, symmetric) in polys {
                let p = SigmaPoly {
                    exact,
                    matrix,
                    symmetric,
                    roots_cache: Default::default(),
                };
                let r = p.roots();
                let e = factored_log_error(&p.exact, &r);
                assert!(e < 1e-12, "n = {n}, {name}: {e:e}");
                assert!(r.iter().all(|z| z.im == 0.0), "n = {n}, {name}: {r:?}");
            }
        }
    }

    fn from_roots(roots: &[i64], den: i64) -> QPoly {
        use crate::exact::{q, qi};
        roots.iter().fold(QPoly::constant(qi(1)), |p, &r| {
            p.mul(&QPoly(vec![q(-r, den), qi(1)]))
        })
    }

    /// Roots 0.05 % apart (below the grid's 1.2 %) with useless estimates:
    /// the zoom or, failing it, Vieta's sum and product recover them.
    #[test]
    fn crowded_roots_are_recovered_from_bad_estimates() {
        let p = from_roots(&[10, 20, 35, 20_000, 20_010, -7], 10);
        let bad: Vec<C64> = [1.0, 2.0, 3.0, 5e3, 1e4, -1.0]
            .iter()
            .map(|&x| C64::new(x, 3e3))
            .collect();
        let ip = IntPoly::new(&p);
        let mut r = ip.certified_real_roots(&bad).expect("certified");
        r.sort_by(f64::total_cmp);
        assert_eq!(r, vec![-0.7, 1.0, 2.0, 3.5, 2000.0, 2001.0]);
        // Vieta directly: the last two from the other four.
        let rest = ip
            .vieta_rest(&[-0.7, 1.0, 2.0, 3.5], 2)
            .expect("two real roots");
        assert_eq!(rest, vec![2000.0, 2001.0]);
        let one = ip
            .vieta_rest(&[-0.7, 1.0, 2.0, 3.5, 2000.0], 1)
            .expect("one root");
        assert_eq!(one, vec![2001.0]);
    }

    #[test]
    fn a_polynomial_with_complex_roots_falls_back_to_polished_eigenvalues() {
        use crate::exact::qi;
        // (σ² + 1)(σ − 2)(σ + 3) = σ⁴ + σ³ − 5σ² + σ − 6
        let p = QPoly(vec![qi(-6), qi(1), qi(-5), qi(1), qi(1)]);
        let sp = SigmaPoly {
            exact: p.clone(),
            matrix: None,
            symmetric: false,
            roots_cache: Default::default(),
        };
        let r = sp.roots();
        let e = factored_log_error(&p, &r);
        assert!(e < 1e-13, "{e} {r:?}"); // the roots are exact: this is the log sums' rounding
        assert_eq!(r.iter().filter(|z| z.im != 0.0).count(), 2);
    }
}
