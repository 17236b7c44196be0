//! The n-lumped-mass beam of paper §2.2, derived exactly (Eqs. 6–24).
//!
//! Everything here is dimensionless and rational. The physical scales are
//! put back by [`crate::estimator`] (each [`crate::estimator::SigmaTf`]'s `scale`):
//! g11 = ĝ11, g12 = (l²/EI)·ĝ12, g21 = (EI/l)·ĝ21, g22 = l·ĝ22, σ = s²/ω².
//!
//! **A_n** (Eqs. 9, 11; the paper's Ref. \[14\] "continuity conditions"; checked
//! against the paper in `shared/notes/derivation.md`):
//! point masses at x_i = i·l/n; the flexibility of a massless clamped–free
//! Euler–Bernoulli beam C_ij = a²(3b − a)/(6EI), a = min, b = max; K = C⁻¹;
//! in angle coordinates A_n = (l³/EI)·diag(1/x)·K·diag(x).
//!
//! **The reduced model** (Eqs. 13–20): with r the first n−1 entries of A_n's
//! last row and a = A_n\[n,n\],
//! A_{n−1} = A₁₁ − A_{1:n−1,n}·r/a, P_{n−1} = A_{1:n−1,n}/a (Eq. 18).
//!
//! **G(σ) as a state-space system** (Eqs. 14, 19, 22): with the state
//! x = Θ_{n−1}, inputs (θm, F̂ = (l²/EI)F_t) and outputs (θt, Γ̂c = (l/EI)Γc),
//! ```text
//! σ x  = −A_{n−1} x + [A_{n−1}·1, −P] u
//! θt   = −(r/a) x + [1 + Σr/a, 1/a] u
//! Γ̂c   = −Λ A_{n−1} x + [Λ A_{n−1}·1, −(ΛP + 1)] u
//! ```
//! so ĝ_ij = D_ij + C_i (σI + A_{n−1})⁻¹ B_j and all share the denominator
//! d(σ) = det(σI + A_{n−1}) (Eq. 24).

use crate::exact::{Q, QMat, QPoly, qi};
use num_traits::{One, Zero};

/// The exact lumped model for one n.
#[derive(Clone, Debug)]
pub struct Lumped {
    /// n.
    pub n: usize,
    /// A_n, n×n, dimensionless.
    pub a_n: QMat,
    /// A_{n−1} (Eq. 18), (n−1)×(n−1).
    pub a_reduced: QMat,
    /// P_{n−1} (Eq. 18), length n−1.
    pub p: Vec<Q>,
    /// Λ_{n−1} (Eq. 8): i²/n², i = 1..n−1.
    pub lambda: Vec<Q>,
    /// diag(x)·A_{n−1}·diag(1/x): symmetric, with A_{n−1}'s eigenvalues (the
    /// condensed stiffness of the unloaded beam in deflection coordinates).
    pub symmetric: QMat,
    /// State-space input matrix, (n−1)×2.
    pub b: QMat,
    /// State-space output matrix, 2×(n−1).
    pub c: QMat,
    /// Direct term, 2×2: Ĝ(σ → ∞).
    pub d: QMat,
}

/// The four g_ij and det G over the common denominator, exactly.
#[derive(Clone, Debug)]
pub struct TransferPolys {
    /// d(σ) = det(σI + A_{n−1}) (monic; 1 for n = 1).
    pub den: QPoly,
    /// Numerators of ĝ11, ĝ12, ĝ21, ĝ22 over `den`.
    pub num: [[QPoly; 2]; 2],
    /// Numerator of det Ĝ = ĝ11ĝ22 − ĝ12ĝ21 over `den` (not den²: the
    /// Schur-complement identity det G · d = det [[σI + A, −B], [C, D]]).
    pub det_num: QPoly,
}

impl Lumped {
    /// Derives A_n and the reduced model for `n ≥ 1` masses.
    pub fn new(n: usize) -> Lumped {
        assert!(n >= 1, "Lumped::new needs n >= 1");
        let ni = n as i64;
        // C = C_int / (6 n³) with C_int[i][j] = a²(3b − a) for a = min(i, j), b = max(i, j).
        let c_int = QMat::from_fn(n, n, |i, j| {
            let (a, b) = ((i.min(j) + 1) as i64, (i.max(j) + 1) as i64);
            qi(a * a * (3 * b - a))
        });
        let k = c_int
            .inverse()
            .expect("the clamped-beam flexibility matrix is positive definite")
            .scale(&qi(6 * ni * ni * ni));
        // A_n = diag(1/x) K diag(x) with x_i ∝ i.
        let a_n = QMat::from_fn(n, n, |i, j| {
            k.get(i, j) * qi((j + 1) as i64) / qi((i + 1) as i64)
        });
        let m = n - 1;
        let ann = a_n.get(n - 1, n - 1).clone();
        let col: Vec<Q> = (0..m).map(|i| a_n.get(i, n - 1).clone()).collect();
        let row: Vec<Q> = (0..m).map(|j| a_n.get(n - 1, j).clone()).collect();
        let a_reduced = QMat::from_fn(m, m, |i, j| a_n.get(i, j) - &col[i] * &row[j] / &ann);
        let p: Vec<Q> = col.iter().map(|c| c / &ann).collect();
        let n2 = qi(ni * ni);
        let lambda: Vec<Q> = (1..=m as i64).map(|i| qi(i * i) / &n2).collect();
        let symmetric = QMat::from_fn(m, m, |i, j| {
            a_reduced.get(i, j) * qi((i + 1) as i64) / qi((j + 1) as i64)
        });

        // State space.
        let a1: Vec<Q> = (0..m)
            .map(|i| (0..m).fold(Q::zero(), |s, j| s + a_reduced.get(i, j)))
            .collect();
        let b = QMat::from_fn(
            m,
            2,
            |i, j| if j == 0 { a1[i].clone() } else { -p[i].clone() },
        );
        let lam_a: Vec<Q> = (0..m)
            .map(|j| (0..m).fold(Q::zero(), |s, i| s + &lambda[i] * a_reduced.get(i, j)))
            .collect();
        let c = QMat::from_fn(2, m, |i, j| {
            if i == 0 {
                -row[j].clone() / &ann
            } else {
                -lam_a[j].clone()
            }
        });
        let sum_r = row.iter().fold(Q::zero(), |s, r| s + r);
        let lam_a1 = (0..m).fold(Q::zero(), |s, i| s + &lambda[i] * &a1[i]);
        let lam_p = (0..m).fold(Q::zero(), |s, i| s + &lambda[i] * &p[i]);
        let mut d = QMat::zeros(2, 2);
        d.set(0, 0, Q::one() + sum_r / &ann);
        d.set(0, 1, Q::one() / &ann);
        d.set(1, 0, lam_a1);
        d.set(1, 1, -(lam_p + Q::one()));
        Lumped {
            n,
            a_n,
            a_reduced,
            p,
            lambda,
            symmetric,
            b,
            c,
            d,
        }
    }

    /// Number of states, n − 1.
    pub fn states(&self) -> usize {
        self.n - 1
    }

    /// The matrix −(A_{n−1} + B_j C_i / D_ij) whose characteristic polynomial,
    /// times D_ij, is the numerator of ĝ_ij; `None` when D_ij = 0.
    pub fn zero_matrix(&self, i: usize, j: usize) -> Option<QMat> {
        let dij = self.d.get(i, j);
        if dij.is_zero() {
            return None;
        }
        let m = self.states();
        Some(QMat::from_fn(m, m, |r, c| {
            -(self.a_reduced.get(r, c) + self.b.get(r, j) * self.c.get(i, c) / dij)
        }))
    }

    /// The matrix −(A_{n−1} + B D⁻¹ C) whose characteristic polynomial, times
    /// det D, is the numerator of det Ĝ; `None` when D is singular.
    pub fn det_zero_matrix(&self) -> Option<QMat> {
        let dinv = {
            let d = &self.d;
            let det = d.get(0, 0) * d.get(1, 1) - d.get(0, 1) * d.get(1, 0);
            if det.is_zero() {
                return None;
            }
            QMat::from_fn(2, 2, |i, j| match (i, j) {
                (0, 0) => d.get(1, 1) / &det,
                (0, 1) => -d.get(0, 1) / &det,
                (1, 0) => -d.get(1, 0) / &det,
                _ => d.get(0, 0) / &det,
            })
        };
        let bdc = self.b.mul(&dinv).mul(&self.c);
        Some(self.a_reduced.add(&bdc).scale(&-Q::one()))
    }

    /// det D.
    pub fn det_d(&self) -> Q {
        let d = &self.d;
        d.get(0, 0) * d.get(1, 1) - d.get(0, 1) * d.get(1, 0)
    }

    /// The g_ij and det G as exact polynomials in σ over the common d(σ).
    pub fn transfer(&self) -> TransferPolys {
        let m = self.states();
        let neg_a = self.a_reduced.scale(&-Q::one());
        let den = crate::exact::charpoly_exact(&neg_a);
        let mut num: [[QPoly; 2]; 2] = Default::default();
        for (i, row) in num.iter_mut().enumerate() {
            for (j, slot) in row.iter_mut().enumerate() {
                // num = D_ij·d + C_i adj(σI + A) B_j, and by the matrix
                // determinant lemma C_i adj(M) B_j = det(M + B_j C_i) − det M.
                let upd = QMat::from_fn(m, m, |r, c| {
                    -(self.a_reduced.get(r, c) + self.b.get(r, j) * self.c.get(i, c))
                });
                let lemma = crate::exact::charpoly_exact(&upd).sub(&den);
                *slot = den.scale(self.d.get(i, j)).add(&lemma);
            }
        }
        let prod = num[0][0].mul(&num[1][1]).sub(&num[0][1].mul(&num[1][0]));
        let det_num = prod
            .div_exact(&den)
            .expect("det G · d(σ) is a polynomial (Schur complement of the Rosenbrock pencil)");
        TransferPolys { den, num, det_num }
    }
}

impl Default for QPoly {
    fn default() -> Self {
        QPoly::zero()
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // matrix indices read best as indices
mod tests {
    use super::*;
    use crate::exact::q;

    #[test]
    fn a1_and_a2_match_the_paper() {
        let l1 = Lumped::new(1);
        assert_eq!(l1.a_n.data, vec![qi(3)]); // Eq. 27
        let l2 = Lumped::new(2);
        let f = q(24, 7);
        let expect = [[32, -20], [-5, 4]];
        for i in 0..2 {
            for j in 0..2 {
                assert_eq!(*l2.a_n.get(i, j), &f * qi(expect[i][j]), "A_2[{i}][{j}]"); // Eq. 31
            }
        }
        assert_eq!(l2.a_reduced.data, vec![qi(24)]);
        assert_eq!(l2.p, vec![qi(-5)]);
    }

    #[test]
    fn a3_matches_the_notes() {
        let l3 = Lumped::new(3);
        let e = [[6480, -7452, 2916], [-1863, 3564, -1944], [324, -864, 567]];
        for i in 0..3 {
            for j in 0..3 {
                assert_eq!(*l3.a_n.get(i, j), q(e[i][j], 13));
            }
        }
    }

    #[test]
    fn symmetric_similarity_holds() {
        for n in 2..8 {
            assert!(Lumped::new(n).symmetric.is_symmetric(), "n = {n}");
        }
    }

    #[test]
    fn n2_transfer_functions_match_the_notes() {
        let t = Lumped::new(2).transfer();
        // d = σ + 24
        assert_eq!(t.den, QPoly(vec![qi(24), qi(1)]));
        // ĝ11 = (−σ/4 + 24)/(σ + 24)
        assert_eq!(t.num[0][0], QPoly(vec![qi(24), q(-1, 4)]));
        // ĝ12 = (7σ/96 + 8)/(σ + 24)
        assert_eq!(t.num[0][1], QPoly(vec![qi(8), q(7, 96)]));
        // ĝ21 = 6σ/(σ + 24)  (g21 = 2cσ/(σ+24), c = 3EI/l)
        assert_eq!(t.num[1][0], QPoly(vec![qi(0), qi(6)]));
        // ĝ22 = −(24 − σ/4)/(σ + 24)
        assert_eq!(t.num[1][1], QPoly(vec![qi(-24), q(1, 4)]));
        // det Ĝ = −(σ + 48)/2 / (σ + 24)
        assert_eq!(t.det_num, QPoly(vec![qi(-24), q(-1, 2)]));
    }

    #[test]
    fn reciprocity_and_statics_for_every_n() {
        for n in 1..=8 {
            let t = Lumped::new(n).transfer();
            // g22 = −l g11  ⇔  ĝ22 = −ĝ11
            assert_eq!(t.num[1][1], t.num[0][0].scale(&-Q::one()), "n = {n}");
            // G(0) = [[1, l²/3EI], [0, −l]]
            let d0 = t.den.coef(0);
            assert_eq!(t.num[0][0].coef(0) / &d0, qi(1), "n = {n}");
            assert_eq!(t.num[0][1].coef(0) / &d0, q(1, 3), "n = {n}");
            assert!(t.num[1][0].coef(0).is_zero(), "n = {n}");
        }
    }

    #[test]
    fn zero_matrices_reproduce_the_numerators() {
        for n in 2..=6 {
            let l = Lumped::new(n);
            let t = l.transfer();
            for i in 0..2 {
                for j in 0..2 {
                    let zm = l.zero_matrix(i, j).unwrap();
                    assert_eq!(zm.charpoly().scale(l.d.get(i, j)), t.num[i][j]);
                }
            }
            let dz = l.det_zero_matrix().unwrap();
            assert_eq!(dz.charpoly().scale(&l.det_d()), t.det_num);
        }
    }
}
