//! Exact rational arithmetic: polynomials and matrices over ℚ.
//!
//! A_n and every coefficient of the g_ij in σ = s²/ω² are rational numbers
//! (`flexid derive` prints them as fractions). They are derived here without
//! rounding; physical parameters are substituted only afterwards, and
//! floating point is used only for roots, which come from eigenproblems (see
//! [`crate::roots`]).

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
    QPoly(out).trimmed()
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

/// The characteristic polynomial det(xI − M) of a rational matrix,
/// multi-modularly: M is scaled to an integer matrix M_int = L·M, the
/// characteristic polynomial of M_int is computed modulo enough 62-bit
/// primes (Hessenberg reduction over 𝔽_p, O(n³) word operations per prime),
/// and its integer coefficients are recovered by the Chinese remainder
/// theorem (Garner), in the symmetric range. The number of primes comes
/// from a Hadamard bound on the coefficients (each is a sum of C(n, k)
/// principal k × k minors), so the result is exact, not probabilistic.
/// Same result as [`charpoly_bareiss`] (test), without any big-integer
/// elimination: n = 32 in milliseconds instead of seconds (BENCHMARKS §4).
#[allow(clippy::needless_range_loop)] // coefficient c across every prime's residues
pub fn charpoly_exact(m: &QMat) -> QPoly {
    use num_integer::Integer;
    let n = m.rows;
    if n == 0 {
        return QPoly::constant(Q::one());
    }
    let mut l = BigInt::one();
    for v in &m.data {
        l = l.lcm(v.denom());
    }
    let lq = Q::from_integer(l.clone());
    let mint: Vec<BigInt> = m.data.iter().map(|v| (v * &lq).to_integer()).collect();
    // Hadamard: |c_{n−k}| ≤ C(n, k)·Π of the k largest row 2-norms. In log2,
    // with ‖row‖₂ ≤ √n·max|entry| ≤ √n·2^bits.
    let mut row_log2: Vec<f64> = (0..n)
        .map(|i| {
            let bits = (0..n).map(|j| mint[i * n + j].bits()).max().unwrap_or(0);
            bits as f64 + 0.5 * (n as f64).log2()
        })
        .collect();
    row_log2.sort_by(|a, b| b.total_cmp(a));
    let mut bound_log2: f64 = 0.0;
    let (mut prod, mut binom) = (0.0f64, 0.0f64);
    for k in 1..=n {
        prod += row_log2[k - 1].max(0.0);
        binom += ((n - k + 1) as f64).log2() - (k as f64).log2();
        bound_log2 = bound_log2.max(prod + binom);
    }
    // Product of the primes must exceed 2·bound (sign) with margin.
    let needed_bits = bound_log2 + 4.0;
    let mut primes: Vec<u64> = Vec::new();
    let mut have_bits = 0.0;
    let mut cand: u64 = (1u64 << 62) - 57;
    while have_bits < needed_bits {
        if is_prime_u64(cand) {
            primes.push(cand);
            have_bits += (cand as f64).log2();
        }
        cand -= 2;
    }
    let residues: Vec<Vec<u64>> = primes
        .iter()
        .map(|&p| {
            let a: Vec<u64> = mint.iter().map(|x| mod_big(x, p)).collect();
            charpoly_mod_p(a, n, p)
        })
        .collect();
    // Garner: mixed-radix digits per coefficient, then the integer.
    let k = primes.len();
    let mut inv = vec![vec![0u64; k]; k];
    for i in 0..k {
        for j in 0..i {
            inv[j][i] = pow_mod(primes[j] % primes[i], primes[i] - 2, primes[i]);
        }
    }
    let mut modulus = BigInt::one();
    for &p in &primes {
        modulus *= BigInt::from(p);
    }
    let half = &modulus >> 1usize;
    let mut coeffs: Vec<BigInt> = Vec::with_capacity(n + 1);
    for c in 0..=n {
        let mut digits = vec![0u64; k];
        for i in 0..k {
            let p = primes[i];
            let mut x = residues[i][c] % p;
            for j in 0..i {
                // x = (x − digits[j])·inv(p_j) mod p_i
                let d = digits[j] % p;
                x = if x >= d { x - d } else { x + p - d };
                x = mul_mod(x, inv[j][i], p);
            }
            digits[i] = x;
        }
        let mut v = BigInt::zero();
        for i in (0..k).rev() {
            v = v * BigInt::from(primes[i]) + BigInt::from(digits[i]);
        }
        if v > half {
            v -= &modulus;
        }
        coeffs.push(v);
    }
    // det(σI − M) = L^{−n} p(Lσ): coefficient k scales by L^{k−n}.
    let mut out = Vec::with_capacity(n + 1);
    let mut scale = Q::one() / num_traits::pow(lq.clone(), n);
    for c in coeffs {
        out.push(Q::from_integer(c) * &scale);
        scale *= &lq;
    }
    QPoly(out).trimmed()
}

fn mul_mod(a: u64, b: u64, p: u64) -> u64 {
    ((a as u128 * b as u128) % p as u128) as u64
}

fn pow_mod(mut a: u64, mut e: u64, p: u64) -> u64 {
    let mut r = 1u64;
    a %= p;
    while e > 0 {
        if e & 1 == 1 {
            r = mul_mod(r, a, p);
        }
        a = mul_mod(a, a, p);
        e >>= 1;
    }
    r
}

/// Deterministic Miller–Rabin for 64-bit integers (these bases suffice
/// below 3.3·10²⁴).
fn is_prime_u64(n: u64) -> bool {
    if n < 2 {
        return false;
    }
    const BASES: [u64; 12] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37];
    for b in BASES {
        if n.is_multiple_of(b) {
            return n == b;
        }
    }
    let (mut d, mut s) = (n - 1, 0);
    while d % 2 == 0 {
        d /= 2;
        s += 1;
    }
    'bases: for b in BASES {
        let mut x = pow_mod(b, d, n);
        if x == 1 || x == n - 1 {
            continue;
        }
        for _ in 1..s {
            x = mul_mod(x, x, n);
            if x == n - 1 {
                continue 'bases;
            }
        }
        return false;
    }
    true
}

fn mod_big(x: &BigInt, p: u64) -> u64 {
    use num_integer::Integer;
    let r = x.mod_floor(&BigInt::from(p));
    r.to_u64().expect("a residue modulo a u64 fits in u64")
}

/// det(xI − A) over 𝔽_p, A n×n row-major with entries in [0, p): reduction
/// to upper Hessenberg form by similarity (Gaussian elimination with a
/// pivot search), then the classical recurrence on the leading principal
/// submatrices. Coefficients lowest power first, monic.
fn charpoly_mod_p(mut a: Vec<u64>, n: usize, p: u64) -> Vec<u64> {
    let sub = |x: u64, y: u64| if x >= y { x - y } else { x + p - y };
    let add = |x: u64, y: u64| {
        let s = x + y;
        if s >= p { s - p } else { s }
    };
    for m in 1..n.saturating_sub(1) {
        // Pivot: a nonzero entry in column m−1 at or below row m.
        let Some(piv) = (m..n).find(|&i| a[i * n + m - 1] != 0) else {
            continue;
        };
        if piv != m {
            for j in 0..n {
                a.swap(piv * n + j, m * n + j);
            }
            for i in 0..n {
                a.swap(i * n + piv, i * n + m);
            }
        }
        let inv = pow_mod(a[m * n + m - 1], p - 2, p);
        for i in (m + 1)..n {
            let u = mul_mod(a[i * n + m - 1], inv, p);
            if u == 0 {
                continue;
            }
            // row_i −= u·row_m
            for j in 0..n {
                a[i * n + j] = sub(a[i * n + j], mul_mod(u, a[m * n + j], p));
            }
            // col_m += u·col_i
            for r in 0..n {
                a[r * n + m] = add(a[r * n + m], mul_mod(u, a[r * n + i], p));
            }
        }
    }
    // p_0 = 1; p_k(x) = (x − h_kk) p_{k−1} − Σ_{i<k} h_ik (Π_{j=i+1}^{k} h_{j,j−1}) p_{i−1}
    let mut polys: Vec<Vec<u64>> = vec![vec![1]];
    for k in 0..n {
        let mut next = vec![0u64; k + 2];
        let prev = &polys[k];
        for (d, &c) in prev.iter().enumerate() {
            next[d + 1] = add(next[d + 1], c);
            next[d] = sub(next[d], mul_mod(a[k * n + k], c, p));
        }
        let mut t = 1u64;
        for i in (0..k).rev() {
            t = mul_mod(t, a[(i + 1) * n + i], p);
            if t == 0 {
                break;
            }
            let f = mul_mod(t, a[i * n + k], p);
            for (d, &c) in polys[i].iter().enumerate() {
                next[d] = sub(next[d], mul_mod(f, c, p));
            }
        }
        polys.push(next);
    }
    polys.pop().expect("n + 1 polynomials")
}

#[cfg(test)]
mod modular_tests {
    use super::*;

    #[test]
    fn modular_charpoly_equals_bareiss_and_hessenberg() {
        for n in 0..12 {
            let m = QMat::from_fn(n, n, |i, j| {
                q(
                    ((i * 7 + j * 3) as i64 % 11 - 5) * 1_000_003,
                    (i + 2 * j + 1) as i64,
                )
            });
            let e = charpoly_exact(&m);
            assert_eq!(e, charpoly_bareiss(&m), "n = {n}");
            if n < 7 {
                assert_eq!(e, m.charpoly(), "n = {n}");
            }
        }
        // Zero pivots (a permutation-like sparse matrix) and a zero matrix.
        let m = QMat::from_fn(5, 5, |i, j| if (i + 2) % 5 == j { qi(3) } else { qi(0) });
        assert_eq!(charpoly_exact(&m), charpoly_bareiss(&m));
        let z = QMat::zeros(4, 4);
        assert_eq!(charpoly_exact(&z), charpoly_bareiss(&z));
    }

    #[test]
    fn primes_are_primes() {
        assert!(is_prime_u64((1u64 << 61) - 1));
        assert!(!is_prime_u64((1u64 << 62) - 1));
        assert!(is_prime_u64(1_000_000_007));
        assert!(!is_prime_u64(1_000_000_007u64 * 3));
    }
}
