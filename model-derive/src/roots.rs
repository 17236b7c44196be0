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
}

impl SigmaPoly {
    /// The roots in σ. Roots that are exactly zero (known from the exact
    /// coefficients) are returned as exact zeros.
    pub fn roots(&self) -> Vec<C64> {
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
        r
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
/// build on an absurd but finite model file: issue 8).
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
