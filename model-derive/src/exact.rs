//! Exact rational arithmetic: polynomials and matrices over ℚ.
//!
//! A_n and every coefficient of the g_ij in σ = s²/ω² are rational numbers
//! (issue 2). They are derived here without rounding; physical parameters are
//! substituted only afterwards, and floating point is used only for roots,
//! which come from eigenproblems (see [`crate::roots`]).

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};

/// An exact rational number.
pub type Q = BigRational;

/// `p/q` as a rational.
pub fn q(p: i64, qd: i64) -> Q {
    Q::new(BigInt::from(p), BigInt::from(qd))
}

/// An integer as a rational.
pub fn qi(p: i64) -> Q {
    Q::from_integer(BigInt::from(p))
}

/// The nearest f64 to a rational, without overflow for large numerators and
/// denominators (both are scaled to a common exponent first).
pub fn to_f64(x: &Q) -> f64 {
    if x.is_zero() {
        return 0.0;
    }
    let (n, d) = (x.numer(), x.denom());
    if let (Some(a), Some(b)) = (n.to_f64(), d.to_f64())
        && a.is_finite()
        && b.is_finite()
        && a != 0.0
        && b != 0.0
    {
        let r = a / b;
        // Accurate when both fit in 53 bits; otherwise fall through.
        if n.bits() <= 53 && d.bits() <= 53 {
            return r;
        }
    }
    // Shift so that the quotient carries 64 significant bits, then scale.
    let nb = n.bits() as i64;
    let db = d.bits() as i64;
    let shift = 64 - (nb - db);
    let num = if shift >= 0 {
        n.abs() << (shift as usize)
    } else {
        n.abs() >> ((-shift) as usize)
    };
    let quo = &num / d;
    let mant = quo.to_f64().unwrap_or(f64::NAN);
    let v = mant * 2f64.powi(-(shift as i32));
    if n.is_negative() { -v } else { v }
}

/// A polynomial with rational coefficients, lowest power first.
#[derive(Clone, Debug, PartialEq)]
pub struct QPoly(pub Vec<Q>);

impl QPoly {
    /// The zero polynomial.
    pub fn zero() -> Self {
        QPoly(Vec::new())
    }
    /// A constant.
    pub fn constant(c: Q) -> Self {
        QPoly(vec![c]).trimmed()
    }
    /// The polynomial `x`.
    pub fn x() -> Self {
        QPoly(vec![Q::zero(), Q::one()])
    }
    fn trimmed(mut self) -> Self {
        while self.0.last().is_some_and(|c| c.is_zero()) {
            self.0.pop();
        }
        self
    }
    /// True for the zero polynomial.
    pub fn is_zero(&self) -> bool {
        self.0.iter().all(|c| c.is_zero())
    }
    /// Degree (0 for constants, including zero).
    pub fn degree(&self) -> usize {
        self.0.len().saturating_sub(1)
    }
    /// The leading coefficient (0 for the zero polynomial).
    pub fn lead(&self) -> Q {
        self.0.last().cloned().unwrap_or_else(Q::zero)
    }
    /// The coefficient of x^k.
    pub fn coef(&self, k: usize) -> Q {
        self.0.get(k).cloned().unwrap_or_else(Q::zero)
    }
    /// How many times x divides the polynomial (0 for the zero polynomial).
    pub fn zero_root_multiplicity(&self) -> usize {
        if self.is_zero() {
            return 0;
        }
        self.0.iter().take_while(|c| c.is_zero()).count()
    }
    /// Sum.
    pub fn add(&self, o: &QPoly) -> QPoly {
        let n = self.0.len().max(o.0.len());
        QPoly((0..n).map(|k| self.coef(k) + o.coef(k)).collect()).trimmed()
    }
    /// Difference.
    pub fn sub(&self, o: &QPoly) -> QPoly {
        let n = self.0.len().max(o.0.len());
        QPoly((0..n).map(|k| self.coef(k) - o.coef(k)).collect()).trimmed()
    }
    /// Product.
    pub fn mul(&self, o: &QPoly) -> QPoly {
        if self.is_zero() || o.is_zero() {
            return QPoly::zero();
        }
        let mut out = vec![Q::zero(); self.0.len() + o.0.len() - 1];
        for (i, a) in self.0.iter().enumerate() {
            if a.is_zero() {
                continue;
            }
            for (j, b) in o.0.iter().enumerate() {
                out[i + j] += a * b;
            }
        }
        QPoly(out).trimmed()
    }
    /// Times a constant.
    pub fn scale(&self, c: &Q) -> QPoly {
        QPoly(self.0.iter().map(|a| a * c).collect()).trimmed()
    }
    /// Exact division: `Some(quotient)` when `o` divides `self`.
    pub fn div_exact(&self, o: &QPoly) -> Option<QPoly> {
        if o.is_zero() {
            return None;
        }
        let mut rem = self.clone().trimmed();
        if rem.is_zero() {
            return Some(QPoly::zero());
        }
        if rem.degree() < o.degree() {
            return None;
        }
        let dq = rem.degree() - o.degree();
        let mut quo = vec![Q::zero(); dq + 1];
        let lead = o.lead();
        for k in (0..=dq).rev() {
            let c = rem.coef(k + o.degree()) / &lead;
            if !c.is_zero() {
                for (j, b) in o.0.iter().enumerate() {
                    rem.0[k + j] -= &c * b;
                }
            }
            quo[k] = c;
        }
        if rem.trimmed().is_zero() {
            Some(QPoly(quo).trimmed())
        } else {
            None
        }
    }
    /// Value at a rational point.
    pub fn eval(&self, x: &Q) -> Q {
        let mut acc = Q::zero();
        for c in self.0.iter().rev() {
            acc = acc * x + c;
        }
        acc
    }
    /// Coefficients as f64, lowest power first.
    pub fn to_f64(&self) -> Vec<f64> {
        self.0.iter().map(to_f64).collect()
    }
}

/// A dense matrix over ℚ.
#[derive(Clone, Debug, PartialEq)]
pub struct QMat {
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// Row-major entries.
    pub data: Vec<Q>,
}

impl QMat {
    /// The zero matrix.
    pub fn zeros(rows: usize, cols: usize) -> Self {
        QMat {
            rows,
            cols,
            data: vec![Q::zero(); rows * cols],
        }
    }
    /// The identity.
    pub fn identity(n: usize) -> Self {
        let mut m = QMat::zeros(n, n);
        for i in 0..n {
            m.set(i, i, Q::one());
        }
        m
    }
    /// Builds from a function of (row, column).
    pub fn from_fn(rows: usize, cols: usize, f: impl Fn(usize, usize) -> Q) -> Self {
        let mut m = QMat::zeros(rows, cols);
        for i in 0..rows {
            for j in 0..cols {
                m.set(i, j, f(i, j));
            }
        }
        m
    }
    /// Entry (i, j).
    pub fn get(&self, i: usize, j: usize) -> &Q {
        &self.data[i * self.cols + j]
    }
    /// Sets entry (i, j).
    pub fn set(&mut self, i: usize, j: usize, v: Q) {
        self.data[i * self.cols + j] = v;
    }
    /// Product.
    pub fn mul(&self, o: &QMat) -> QMat {
        assert_eq!(self.cols, o.rows, "QMat::mul: inner dimensions differ");
        let mut out = QMat::zeros(self.rows, o.cols);
        for i in 0..self.rows {
            for k in 0..self.cols {
                let a = self.get(i, k);
                if a.is_zero() {
                    continue;
                }
                for j in 0..o.cols {
                    let v = out.get(i, j) + a * o.get(k, j);
                    out.set(i, j, v);
                }
            }
        }
        out
    }
    /// Sum.
    pub fn add(&self, o: &QMat) -> QMat {
        QMat {
            rows: self.rows,
            cols: self.cols,
            data: self.data.iter().zip(&o.data).map(|(a, b)| a + b).collect(),
        }
    }
    /// Times a constant.
    pub fn scale(&self, c: &Q) -> QMat {
        QMat {
            rows: self.rows,
            cols: self.cols,
            data: self.data.iter().map(|a| a * c).collect(),
        }
    }
    /// Transpose.
    pub fn transpose(&self) -> QMat {
        QMat::from_fn(self.cols, self.rows, |i, j| self.get(j, i).clone())
    }
    /// Inverse by Gauss–Jordan elimination; `None` if singular.
    pub fn inverse(&self) -> Option<QMat> {
        let n = self.rows;
        let mut a = self.clone();
        let mut inv = QMat::identity(n);
        for c in 0..n {
            let p = (c..n).find(|&r| !a.get(r, c).is_zero())?;
            if p != c {
                for j in 0..n {
                    a.data.swap(p * n + j, c * n + j);
                    inv.data.swap(p * n + j, c * n + j);
                }
            }
            let piv = a.get(c, c).clone();
            for j in 0..n {
                let v = a.get(c, j) / &piv;
                a.set(c, j, v);
                let v = inv.get(c, j) / &piv;
                inv.set(c, j, v);
            }
            for r in 0..n {
                if r == c {
                    continue;
                }
                let f = a.get(r, c).clone();
                if f.is_zero() {
                    continue;
                }
                for j in 0..n {
                    let v = a.get(r, j) - &f * a.get(c, j);
                    a.set(r, j, v);
                    let v = inv.get(r, j) - &f * inv.get(c, j);
                    inv.set(r, j, v);
                }
            }
        }
        Some(inv)
    }

    /// The characteristic polynomial det(xI − M), exactly: similarity
    /// reduction to upper Hessenberg form, then the Hessenberg recurrence
    /// (Cohen, *A Course in Computational Algebraic Number Theory*, Alg. 2.2.9).
    pub fn charpoly(&self) -> QPoly {
        let n = self.rows;
        assert_eq!(n, self.cols, "charpoly of a non-square matrix");
        let mut h = self.clone();
        for m in 1..n.saturating_sub(1) {
            let Some(i) = (m..n).find(|&i| !h.get(i, m - 1).is_zero()) else {
                continue;
            };
            if i != m {
                for j in 0..n {
                    h.data.swap(i * n + j, m * n + j);
                }
                for r in 0..n {
                    h.data.swap(r * n + i, r * n + m);
                }
            }
            let piv = h.get(m, m - 1).clone();
            for j in (m + 1)..n {
                let u = h.get(j, m - 1) / &piv;
                if u.is_zero() {
                    continue;
                }
                for c in 0..n {
                    let v = h.get(j, c) - &u * h.get(m, c);
                    h.set(j, c, v);
                }
                for r in 0..n {
                    let v = h.get(r, m) + &u * h.get(r, j);
                    h.set(r, m, v);
                }
            }
        }
        // p[k] = det(xI − H[0..k, 0..k])
        let mut p: Vec<QPoly> = vec![QPoly::constant(Q::one())];
        for k in 1..=n {
            let hkk = h.get(k - 1, k - 1).clone();
            let xm = QPoly(vec![-hkk, Q::one()]);
            let mut pk = xm.mul(&p[k - 1]);
            let mut t = Q::one();
            for i in (1..k).rev() {
                t *= h.get(i, i - 1);
                if t.is_zero() {
                    break;
                }
                let coef = &t * h.get(i - 1, k - 1);
                if !coef.is_zero() {
                    pk = pk.sub(&p[i - 1].scale(&coef));
                }
            }
            p.push(pk);
        }
        p.pop().unwrap_or_else(|| QPoly::constant(Q::one()))
    }

    /// Entries as f64, row-major.
    pub fn to_f64(&self) -> Vec<f64> {
        self.data.iter().map(to_f64).collect()
    }

    /// True when the matrix equals its transpose.
    pub fn is_symmetric(&self) -> bool {
        self.rows == self.cols
            && (0..self.rows).all(|i| (0..i).all(|j| self.get(i, j) == self.get(j, i)))
    }
}

/// The common denominator's logarithmic size of a rational, for reports.
pub fn bits(x: &Q) -> u64 {
    x.numer().bits().max(x.denom().bits())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn charpoly_of_known_matrix() {
        // [[2,1],[1,3]]: x² − 5x + 5
        let m = QMat::from_fn(2, 2, |i, j| qi([[2, 1], [1, 3]][i][j]));
        assert_eq!(m.charpoly(), QPoly(vec![qi(5), qi(-5), qi(1)]));
        // A 3x3 with a zero subdiagonal entry exercises the pivot search.
        let m = QMat::from_fn(3, 3, |i, j| qi([[1, 2, 3], [0, 4, 5], [7, 0, 6]][i][j]));
        let p = m.charpoly();
        // det(xI − M) = x³ − 11x² + (4+6+6 −21 −0 −0 + 24 ... ) checked by evaluation:
        for x in [-2i64, 0, 1, 3, 10] {
            let xi_m = QMat::from_fn(3, 3, |i, j| {
                let d = if i == j { qi(x) } else { qi(0) };
                d - m.get(i, j)
            });
            let det = {
                let a = |i: usize, j: usize| xi_m.get(i, j).clone();
                a(0, 0) * (a(1, 1) * a(2, 2) - a(1, 2) * a(2, 1))
                    - a(0, 1) * (a(1, 0) * a(2, 2) - a(1, 2) * a(2, 0))
                    + a(0, 2) * (a(1, 0) * a(2, 1) - a(1, 1) * a(2, 0))
            };
            assert_eq!(p.eval(&qi(x)), det);
        }
    }

    #[test]
    fn inverse_and_division() {
        let m = QMat::from_fn(2, 2, |i, j| qi([[4, 7], [2, 6]][i][j]));
        let inv = m.inverse().unwrap();
        assert_eq!(m.mul(&inv), QMat::identity(2));
        let a = QPoly(vec![qi(-1), qi(0), qi(1)]); // x² − 1
        let b = QPoly(vec![qi(1), qi(1)]); // x + 1
        assert_eq!(a.div_exact(&b), Some(QPoly(vec![qi(-1), qi(1)])));
        assert_eq!(a.div_exact(&QPoly(vec![qi(2), qi(1)])), None);
    }

    #[test]
    fn to_f64_handles_huge_fractions() {
        let big = Q::new(
            BigInt::from(10).pow(400) + 1,
            BigInt::from(3) * BigInt::from(10).pow(400),
        );
        assert!((to_f64(&big) - 1.0 / 3.0).abs() < 1e-16);
        assert_eq!(to_f64(&q(-7, 2)), -3.5);
    }
}

/// The characteristic polynomial det(xI − M) by evaluation and
/// interpolation: M is scaled to an integer matrix, det(kI − M_int) is taken
/// at k = 0..n by fraction-free (Bareiss) elimination — exact integer
/// divisions, entries bounded by Hadamard's bound — and the monic polynomial
/// is interpolated exactly. Much faster than elimination over ℚ, where every
/// operation pays a gcd and the fractions grow.
pub fn charpoly_bareiss(m: &QMat) -> QPoly {
    use num_integer::Integer;
    let n = m.rows;
    if n == 0 {
        return QPoly::constant(Q::one());
    }
    // Common denominator L and M_int = L·M.
    let mut l = BigInt::one();
    for v in &m.data {
        l = l.lcm(v.denom());
    }
    let mint: Vec<BigInt> = m
        .data
        .iter()
        .map(|v| (v * Q::from_integer(l.clone())).to_integer())
        .collect();
    // det(kI − M_int) for k = 0..n.
    let mut values: Vec<BigInt> = Vec::with_capacity(n + 1);
    for k in 0..=n {
        let kk = BigInt::from(k as i64);
        let mut a: Vec<BigInt> = (0..n * n)
            .map(|idx| {
                let (i, j) = (idx / n, idx % n);
                let d = if i == j { kk.clone() } else { BigInt::zero() };
                d - &mint[idx]
            })
            .collect();
        values.push(bareiss_det(&mut a, n));
    }
    // The characteristic polynomial of an integer matrix has integer
    // coefficients, so its forward differences Δ^i p(0) are divisible by i!
    // and the Newton form p(x) = Σ c_i x(x−1)…(x−i+1) has integer c_i:
    // everything below is exact integer arithmetic (no gcds).
    let mut diff: Vec<BigInt> = values;
    let mut newton: Vec<BigInt> = Vec::with_capacity(n + 1);
    let mut fact = BigInt::one();
    for i in 0..=n {
        if i > 0 {
            fact *= BigInt::from(i as i64);
        }
        newton.push(&diff[0] / &fact);
        let next: Vec<BigInt> = diff.windows(2).map(|w| &w[1] - &w[0]).collect();
        diff = next;
    }
    // Expand in the monomial basis with integers.
    let mut coeffs: Vec<BigInt> = vec![BigInt::zero(); n + 1];
    let mut basis: Vec<BigInt> = vec![BigInt::one()];
    for (i, c) in newton.iter().enumerate() {
        for (k, b) in basis.iter().enumerate() {
            coeffs[k] += c * b;
        }
        // basis *= (x − i)
        let mut nb = vec![BigInt::zero(); basis.len() + 1];
        let ii = BigInt::from(i as i64);
        for (k, b) in basis.iter().enumerate() {
            nb[k + 1] += b;
            nb[k] -= b * &ii;
        }
        basis = nb;
    }
    let p = QPoly(coeffs.into_iter().map(Q::from_integer).collect());
    // det(σI − M) = L^{−n} p(Lσ): coefficient k scales by L^{k−n}.
    let lq = Q::from_integer(l);
    let mut out = Vec::with_capacity(n + 1);
    let mut scale = Q::one() / num_traits::pow(lq.clone(), n);
    for k in 0..=n {
        out.push(p.coef(k) * &scale);
        scale *= &lq;
    }
    QPoly(out).trim_public()
}

fn bareiss_det(a: &mut [BigInt], n: usize) -> BigInt {
    let mut sign = BigInt::one();
    let mut prev = BigInt::one();
    for k in 0..n {
        if a[k * n + k].is_zero() {
            let Some(p) = ((k + 1)..n).find(|&r| !a[r * n + k].is_zero()) else {
                return BigInt::zero();
            };
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
            sign = -sign;
        }
        for i in (k + 1)..n {
            for j in (k + 1)..n {
                let v = (&a[i * n + j] * &a[k * n + k] - &a[i * n + k] * &a[k * n + j]) / &prev;
                a[i * n + j] = v;
            }
        }
        prev = a[k * n + k].clone();
    }
    sign * &a[n * n - 1]
}

impl QPoly {
    /// Drops trailing zero coefficients.
    pub fn trim_public(self) -> Self {
        self.trimmed()
    }
}

#[cfg(test)]
mod bareiss_tests {
    use super::*;

    #[test]
    fn bareiss_charpoly_equals_hessenberg() {
        for n in 1..7 {
            let m = QMat::from_fn(n, n, |i, j| {
                q((i * 7 + j * 3) as i64 % 11 - 5, (i + 2 * j + 1) as i64)
            });
            assert_eq!(charpoly_bareiss(&m), m.charpoly(), "n = {n}");
        }
    }
}
