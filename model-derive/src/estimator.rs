//! The payload estimator m = Ñ/D̃ of Eqs. 5, 34 and 35, for any n.
//!
//! Solving Eq. 1 for θt and F_t (Eq. 3) and using F_t = −m l s² θt (Eqs. 2, 4):
//! ```text
//! m = Ñ/D̃,  Ñ = F(s)·(Γc − g21·θm),  D̃ = −F(s)·l s²·(det G·θm + g12·Γc)
//! ```
//! This is Eq. 5 with numerator and denominator both negated, so that D̃ has
//! the sign of the tip acceleration (for n = 1, D̃ = F·l²s²(θm − Γc/c), Eq. 30).
//! The four paths are Ñ = n_θ·θm + n_Γ·Γc and D̃ = d_θ·θm + d_Γ·Γc.
//!
//! **Forms.** In the paper's form each path keeps the g_ij's denominator
//! d(σ), whose roots are the undamped modes of the unloaded beam
//! (`shared/notes/derivation.md`, "A structural fact for n ≥ 2"): the paths
//! are marginally stable. The stable form (the default) multiplies N and D
//! by d(σ)/d(0) — the ratio is unchanged, the static gains are unchanged,
//! and every path then has only the filter's poles. Its paths have numerators of degree 2n in s, so the
//! filter order rises to 2n: F(s) = (ω_f/(s+ω_f))²·(ω_h/(s+ω_h))^(2n−2), with
//! the extra poles at ω_h well above ω_f so the estimate is not slowed.

use crate::error::DeriveError;
use crate::exact::{Q, QPoly, to_f64};
use crate::lumped::{Lumped, TransferPolys};
use crate::model::{Form, Model};
use crate::roots::{C64, SigmaPoly, s_pair};
use num_traits::One;

/// A rational function of s of the form `scale · s^s_power · num(σ)/den(σ)`,
/// σ = s²/ω², with its zeros and poles from eigenproblems.
#[derive(Clone, Debug)]
pub struct SigmaTf {
    /// Physical constant in front.
    pub scale: f64,
    /// Explicit power of s.
    pub s_power: usize,
    /// Numerator in σ, exact.
    pub num: SigmaPoly,
    /// Denominator in σ, exact.
    pub den: SigmaPoly,
    /// ω² (None for n = 1, where num and den are constants).
    pub omega2: Option<f64>,
}

/// The low-pass filter F(s) of Eqs. 34–35 (generalised to order k).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FilterSpec {
    /// ω_f, rad/s: the first two poles.
    pub cutoff: f64,
    /// ω_h, rad/s: poles 3..k.
    pub extra_cutoff: f64,
    /// k.
    pub order: usize,
    /// The locations (rad/s) of poles 3..k when they are not all at
    /// `extra_cutoff` (the default tracks the unloaded modes, see
    /// [`default_extra_poles`]); empty: all at `extra_cutoff`.
    pub extra_poles: Vec<f64>,
}

impl FilterSpec {
    /// The filter's poles in s.
    pub fn poles(&self) -> Vec<C64> {
        (0..self.order)
            .map(|i| {
                C64::new(
                    -if i < 2 {
                        self.cutoff
                    } else {
                        self.extra_poles
                            .get(i - 2)
                            .copied()
                            .unwrap_or(self.extra_cutoff)
                    },
                    0.0,
                )
            })
            .collect()
    }
    /// Where poles 3..k are, for reports: `ω_h = 300 rad/s` when all sit at
    /// ω_h, else the list (`61.374793, 61.374793 rad/s (min(ω_uk, ω_h = 300))`).
    pub fn extra_poles_text(&self) -> String {
        if self.extra_poles.is_empty() {
            format!("ω_h = {} rad/s", self.extra_cutoff)
        } else {
            let v: Vec<String> = self.extra_poles.iter().map(|p| format!("{p:.6}")).collect();
            format!(
                "{} rad/s (min(ω_uk, ω_h = {}))",
                v.join(", "),
                self.extra_cutoff
            )
        }
    }
    /// DC-unity gain ω_f^min(k,2) · ω_h^(k−2).
    pub fn gain(&self) -> f64 {
        self.poles().iter().map(|p| -p.re).product()
    }
    /// Denominator polynomial in s, highest power first.
    pub fn den_s(&self) -> Vec<f64> {
        let mut p = vec![1.0];
        for pole in self.poles() {
            p = poly_mul_hf(&p, &[1.0, -pole.re]);
        }
        p
    }
}

/// The default locations of the filter's poles 3..k in the stable form.
///
/// The stable form multiplies every path by d(σ)/d(0), whose roots are the
/// unloaded beam's modes ω_u1 < … < ω_u(n−1) (imaginary-axis zero pairs at
/// ±jω_uk). Pole pair k of the filter sits at p_k = min(ω_uk, ω_h): each
/// factor (1 + s²/ω_uk²)·(p_k/(s + p_k))² then has magnitude ≤ 1 at every
/// frequency (a notch at ω_uk when p_k = ω_uk, a notch and a roll-off when
/// p_k = ω_h < ω_uk), so the filtered paths never amplify what the
/// second-order filter at ω_f lets through. Placing all of them at
/// ω_h (the previous default) amplifies everything between ω_u1 and ω_h by up
/// to Π(ω_h/ω_uk)², which on a very flexible arm (ω_u1 below ω_f) buries the
/// payload's signal under the start-up transient and the higher modes
/// (`tests/tests/properties.rs`: converged errors up to +1300 %). Poles
/// beyond 2n are at ω_h.
pub fn default_extra_poles(order: usize, omega_h: f64, modes: &[f64]) -> Vec<f64> {
    (0..order.saturating_sub(2))
        .map(|i| match modes.get(i / 2) {
            Some(&w) if w.is_finite() && w > 0.0 => w.min(omega_h),
            _ => omega_h,
        })
        .collect()
}

/// One estimator path: a [`SigmaTf`] times the filter.
#[derive(Clone, Debug)]
pub struct Path {
    /// `n_theta`, `n_gamma`, `d_theta` or `d_gamma`.
    pub name: &'static str,
    /// The model part.
    pub tf: SigmaTf,
    /// The filter.
    pub filter: FilterSpec,
}

/// A transfer function in zero–pole–gain form, s-plane.
#[derive(Clone, Debug, PartialEq)]
pub struct Zpk {
    /// Zeros.
    pub zeros: Vec<C64>,
    /// Poles.
    pub poles: Vec<C64>,
    /// Gain: H(s) = k·Π(s − z)/Π(s − p).
    pub gain: f64,
}

impl Zpk {
    /// H(s).
    pub fn eval(&self, s: C64) -> C64 {
        let mut h = C64::new(self.gain, 0.0);
        for z in &self.zeros {
            h *= s - z;
        }
        for p in &self.poles {
            h /= s - p;
        }
        h
    }
    /// True for an identically zero transfer function.
    pub fn is_zero(&self) -> bool {
        self.gain == 0.0
    }
}

fn poly_mul_hf(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

impl SigmaTf {
    fn omega2(&self) -> f64 {
        self.omega2.unwrap_or(1.0)
    }
    /// True if identically zero.
    pub fn is_zero(&self) -> bool {
        self.scale == 0.0 || self.num.exact.is_zero()
    }
    /// Zeros, poles and gain in s.
    pub fn zpk(&self) -> Zpk {
        if self.is_zero() {
            return Zpk {
                zeros: vec![],
                poles: vec![],
                gain: 0.0,
            };
        }
        let w2 = self.omega2();
        let mut zeros = vec![C64::new(0.0, 0.0); self.s_power];
        for z in self.num.roots() {
            zeros.extend(s_pair(z, w2));
        }
        let mut poles = Vec::new();
        for p in self.den.roots() {
            poles.extend(s_pair(p, w2));
        }
        let dn = self.num.exact.degree() as i32;
        let dd = self.den.exact.degree() as i32;
        let gain = self.scale * to_f64(&self.num.exact.lead()) / to_f64(&self.den.exact.lead())
            * w2.powi(dd - dn);
        Zpk { zeros, poles, gain }
    }
    /// H(s) evaluated from the exact σ-polynomials (Horner in f64; reports only).
    pub fn eval_exact(&self, s: C64) -> C64 {
        let sigma = s * s / self.omega2();
        let sp = s.powu(self.s_power as u32);
        crate::roots::eval_poly_c(&self.num.exact, sigma)
            / crate::roots::eval_poly_c(&self.den.exact, sigma)
            * sp
            * self.scale
    }
    /// Numerator and denominator polynomials in s, highest power first, with
    /// the denominator monic. Each coefficient is an exact rational rounded
    /// once, times powers of ω⁻².
    pub fn polys_s(&self) -> (Vec<f64>, Vec<f64>) {
        if self.is_zero() {
            return (vec![], vec![1.0]);
        }
        let w2 = self.omega2();
        let expand = |p: &QPoly, extra: usize| -> Vec<f64> {
            let deg = 2 * p.degree() + extra;
            let mut out = vec![0.0; deg + 1];
            for (k, c) in p.0.iter().enumerate() {
                let power = 2 * k + extra;
                out[deg - power] = to_f64(c) / w2.powi(k as i32);
            }
            out
        };
        let mut num = expand(&self.num.exact, self.s_power);
        let mut den = expand(&self.den.exact, 0);
        let lead = den[0];
        for c in den.iter_mut() {
            *c /= lead;
        }
        for c in num.iter_mut() {
            *c *= self.scale / lead;
        }
        // No negative zeros in reports.
        for c in num.iter_mut().chain(den.iter_mut()) {
            if *c == 0.0 {
                *c = 0.0;
            }
        }
        (num, den)
    }
}

impl Path {
    /// The path's zeros, poles and gain in s, filter included.
    pub fn zpk(&self) -> Zpk {
        let mut z = self.tf.zpk();
        if z.is_zero() {
            return z;
        }
        z.poles.extend(self.filter.poles());
        z.gain *= self.filter.gain();
        z
    }
    /// Numerator and denominator in s (highest power first), filter included.
    pub fn polys_s(&self) -> (Vec<f64>, Vec<f64>) {
        let (mut num, den) = self.tf.polys_s();
        if num.is_empty() {
            return (vec![], self.filter.den_s());
        }
        let g = self.filter.gain();
        for c in num.iter_mut() {
            *c *= g;
        }
        (num, poly_mul_hf(&den, &self.filter.den_s()))
    }
    /// H(s) from the exact polynomials (reports and tests).
    pub fn eval_exact(&self, s: C64) -> C64 {
        let mut f = C64::new(self.filter.gain(), 0.0);
        for p in self.filter.poles() {
            f /= s - p;
        }
        self.tf.eval_exact(s) * f
    }
}

/// Everything derived from one model: the lumped beam, G(s) and the estimator.
#[derive(Clone, Debug)]
pub struct Derivation {
    /// The model.
    pub model: Model,
    /// The estimator's form.
    pub form: Form,
    /// The exact lumped model.
    pub lumped: Lumped,
    /// The exact transfer polynomials.
    pub transfer: TransferPolys,
    /// ω² = (n−1)EI/(m_b l³) (Eq. 20); None for n = 1.
    pub omega2: Option<f64>,
    /// g11, g12, g21, g22 (Eq. 24), row-major.
    pub g: [[SigmaTf; 2]; 2],
    /// det G = g11 g22 − g12 g21.
    pub det_g: SigmaTf,
    /// The filter.
    pub filter: FilterSpec,
    /// n_θ, n_Γ, d_θ, d_Γ.
    pub paths: [Path; 4],
    /// Natural frequencies (rad/s) of the unloaded beam with its tip free
    /// (the roots of d(σ)): the poles of every g_ij.
    pub modes: Vec<f64>,
    /// True when some zeros had to come from a companion matrix (degenerate
    /// direct terms): reported, never silent.
    pub companion_fallback: bool,
}

/// Derives G(s) and the estimator for `model` in `form`.
pub fn derive(model: &Model, form: Form) -> Result<Derivation, DeriveError> {
    model.check_order(form).map_err(|e| DeriveError {
        model: model.name.clone(),
        reason: e.reason,
    })?;
    let n = model.beam.masses;
    let l = model.beam.length;
    let ei = model.beam.ei;
    let lumped = Lumped::new(n);
    let transfer = lumped.transfer();
    let omega2 = if n >= 2 {
        let w2 = (n as f64 - 1.0) * ei / (model.beam.mass * l.powi(3));
        // ω is the scale of every mode: outside 1e-6..1e12 rad/s the model
        // is not a beam anyone samples (and f64 eigen-solvers lose it).
        if !w2.is_finite() || !(1e-12..=1e24).contains(&w2) {
            return Err(DeriveError {
                model: model.name.clone(),
                reason: format!(
                    "keys `beam.mass`, `beam.length`, `beam.youngs_modulus`/`beam.second_moment`: ω = √((n−1)EI/(m_b l³)) = {:e} rad/s is outside 1e-6 … 1e12 rad/s; check the units (kg, m, Pa, m⁴)",
                    w2.sqrt()
                ),
            });
        }
        Some(w2)
    } else {
        None
    };

    let mut companion_fallback = false;
    let mut poly = |exact: QPoly, matrix: Option<crate::exact::QMat>, symmetric: bool| {
        if matrix.is_none() && exact.degree() > 0 {
            companion_fallback = true;
        }
        SigmaPoly {
            exact,
            matrix,
            symmetric,
            roots_cache: Default::default(),
        }
    };
    // d(σ) = det(σI + A_{n−1}): roots −eig(A_{n−1}) = −eig(S), S symmetric.
    let den = poly(
        transfer.den.clone(),
        Some(lumped.symmetric.scale(&-Q::one())),
        true,
    );
    let tf = |scale: f64, s_power: usize, num: SigmaPoly, den: SigmaPoly| SigmaTf {
        scale,
        s_power,
        num,
        den,
        omega2,
    };
    let scales = [[1.0, l * l / ei], [ei / l, l]];
    let mut g: [[Option<SigmaTf>; 2]; 2] = Default::default();
    for i in 0..2 {
        for j in 0..2 {
            let num = poly(transfer.num[i][j].clone(), lumped.zero_matrix(i, j), false);
            g[i][j] = Some(tf(scales[i][j], 0, num, den.clone()));
        }
    }
    let [[g11, g12], [g21, g22]] = g;
    let g = [
        [g11.expect("set"), g12.expect("set")],
        [g21.expect("set"), g22.expect("set")],
    ];
    let det_poly = poly(transfer.det_num.clone(), lumped.det_zero_matrix(), false);
    let det_g = tf(l, 0, det_poly.clone(), den.clone());

    // Every root the discretisation will use, checked against its exact
    // polynomial: the factored form must reproduce it (BENCHMARKS §4), or
    // the model is refused rather than generating a silently wrong
    // estimator. Certified real roots pass at ~1e−14 for n ≤ 32.
    let checks: [(&str, &SigmaPoly); 6] = [
        ("d (the poles)", &den),
        ("g11", &g[0][0].num),
        ("g12", &g[0][1].num),
        ("g21", &g[1][0].num),
        ("g22", &g[1][1].num),
        ("det G", &det_poly),
    ];
    for (what, p) in checks {
        let err = crate::roots::factored_log_error(&p.exact, &p.roots());
        if err.is_nan() || err > ROOT_TOLERANCE {
            return Err(DeriveError {
                model: model.name.clone(),
                reason: format!(
                    "key `beam.masses` = {}: the roots of {what}'s σ-polynomial (degree {}) could not be computed accurately in f64 (their product is {err:.1e} off the exact polynomial, tolerance {ROOT_TOLERANCE:e}); use fewer masses",
                    model.beam.masses,
                    p.exact.degree()
                ),
            });
        }
    }

    let modes = match omega2 {
        Some(w2) => {
            let mut m: Vec<f64> = crate::roots::sym_eigenvalues(&lumped.symmetric)
                .into_iter()
                .map(|lam| (lam * w2).sqrt())
                .collect();
            m.sort_by(f64::total_cmp);
            m
        }
        None => vec![],
    };

    let order = model.filter_order(form);
    let extra_cutoff = model.filter.extra_cutoff_or_default(model.period);
    let filter = FilterSpec {
        cutoff: model.filter.cutoff,
        extra_cutoff,
        order,
        extra_poles: match (form, model.filter.extra_cutoff) {
            (Form::Stable, None) => default_extra_poles(order, extra_cutoff, &modes),
            _ => vec![],
        },
    };

    // Ñ = F(Γc − g21 θm), D̃ = −F l s² (det G θm + g12 Γc).
    let one = SigmaPoly {
        exact: QPoly::constant(Q::one()),
        matrix: None,
        symmetric: false,
        roots_cache: Default::default(),
    };
    let (path_den, norm) = match form {
        Form::Paper => (den.clone(), 1.0),
        Form::Stable => (one.clone(), 1.0 / to_f64(&transfer.den.coef(0))),
    };
    // In the stable form the numerators are the g_ij numerators over d (the
    // common d cancels) and n_Γ = d itself.
    let (n_gamma_num, n_gamma_scale) = match form {
        Form::Paper => (den.clone(), 1.0),
        Form::Stable => (den.clone(), norm),
    };
    let mk = |name, scale: f64, s_power, num: SigmaPoly| Path {
        name,
        tf: tf(scale, s_power, num, path_den.clone()),
        filter: filter.clone(),
    };
    let n_gamma = Path {
        name: "n_gamma",
        tf: match form {
            // Paper form: n_Γ = F exactly (d/d).
            Form::Paper => tf(1.0, 0, one.clone(), one.clone()),
            Form::Stable => tf(n_gamma_scale, 0, n_gamma_num, one.clone()),
        },
        filter: filter.clone(),
    };
    let n_theta = mk("n_theta", -(ei / l) * norm, 0, g[1][0].num.clone());
    let d_theta = mk("d_theta", -l * l * norm, 2, det_poly.clone());
    let d_gamma = mk("d_gamma", -(l * l * l / ei) * norm, 2, g[0][1].num.clone());

    Ok(Derivation {
        model: model.clone(),
        form,
        lumped,
        transfer,
        omega2,
        g,
        det_g,
        filter,
        paths: [n_theta, n_gamma, d_theta, d_gamma],
        modes,
        companion_fallback,
    })
}

impl Derivation {
    /// The path named `name`.
    pub fn path(&self, name: &str) -> Option<&Path> {
        self.paths.iter().find(|p| p.name == name)
    }

    /// Ñ/D̃ evaluated at s for a plant described by its measured transfer
    /// Γc(s)/θm(s) (θm = 1): the estimate the continuous estimator would give.
    pub fn estimate_at(&self, s: C64, gamma_over_theta: C64) -> C64 {
        let e = |i: usize| self.paths[i].eval_exact(s);
        (e(0) + e(1) * gamma_over_theta) / (e(2) + e(3) * gamma_over_theta)
    }
}

impl Default for SigmaTf {
    fn default() -> Self {
        SigmaTf {
            scale: 0.0,
            s_power: 0,
            num: SigmaPoly {
                exact: QPoly::zero(),
                matrix: None,
                symmetric: false,
                roots_cache: Default::default(),
            },
            den: SigmaPoly {
                exact: QPoly::constant(Q::one()),
                matrix: None,
                symmetric: false,
                roots_cache: Default::default(),
            },
            omega2: None,
        }
    }
}

/// The largest accepted |ln|factored| − ln|exact|| of a derived polynomial
/// (≈ relative error of its zero–pole–gain form): far above the 1e−14 that
/// certified roots reach, far below anything an f32 estimator would notice.
pub const ROOT_TOLERANCE: f64 = 1e-8;

/// Γc(s)/θm(s) of the lumped plant carrying payload `m` at its tip, solved
/// directly from Eqs. 9–10 (a linear solve at one s; independent of G).
pub fn lumped_plant_response(model: &Model, payload: f64, s: C64) -> C64 {
    let n = model.beam.masses;
    let l = model.beam.length;
    let ei = model.beam.ei;
    let lumped = Lumped::new(n);
    let a = lumped.a_n.to_f64();
    let k = ei / l.powi(3);
    let mb = if n >= 2 {
        model.beam.mass / (n as f64 - 1.0)
    } else {
        0.0
    };
    // (M s² + k A) Θ = k A 1 θm with M = diag(mb, …, mb, payload).
    let mut mat = nalgebra::DMatrix::<C64>::zeros(n, n);
    let mut rhs = nalgebra::DVector::<C64>::zeros(n);
    for i in 0..n {
        for j in 0..n {
            mat[(i, j)] = C64::new(k * a[i * n + j], 0.0);
            rhs[i] += C64::new(k * a[i * n + j], 0.0);
        }
        let mi = if i + 1 == n { payload } else { mb };
        mat[(i, i)] += s * s * mi;
    }
    let Some(theta) = mat.lu().solve(&rhs) else {
        return C64::new(f64::NAN, f64::NAN);
    };
    // Γc = Σ m_i x_i² s² θ_i (Eq. 10 with F_t = −m l s² θt).
    let mut gc = C64::new(0.0, 0.0);
    for i in 0..n {
        let x = (i + 1) as f64 * l / n as f64;
        let mi = if i + 1 == n { payload } else { mb };
        gc += theta[i] * s * s * (mi * x * x);
    }
    gc
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(n: usize, form: &str) -> Model {
        let text = format!(
            "[beam]\nlength = 0.7\nyoungs_modulus = 123.0e9\nsecond_moment = 3.02e-12\nmasses = {n}\nmass = 0.0069\n[sampling]\nperiod = 0.002\n[filter]\ncutoff = 10.0\n[estimator]\nform = \"{form}\"\n"
        );
        Model::from_str_named(&text, "t.toml", "t").unwrap()
    }

    #[test]
    fn closing_the_tip_makes_the_estimate_exact() {
        for n in 1..=8 {
            for form in [Form::Stable, Form::Paper] {
                let m = model(n, form.as_str());
                let d = derive(&m, form).unwrap();
                for payload in [0.02134, 0.2] {
                    for s in [C64::new(0.3, 2.0), C64::new(-1.0, 17.0), C64::new(5.0, 0.5)] {
                        let gt = lumped_plant_response(&m, payload, s);
                        let est = d.estimate_at(s, gt);
                        assert!(
                            (est - payload).norm() < 1e-9 * payload,
                            "n = {n} {form:?}: {est} vs {payload}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn zpk_matches_exact_evaluation() {
        for n in [1, 2, 3, 5, 8, 12, 16] {
            let d = derive(&model(n, "stable"), Form::Stable).unwrap();
            for p in &d.paths {
                let z = p.zpk();
                for w in [0.5, 3.0, 11.0, 40.0] {
                    let s = C64::new(0.0, w);
                    let a = z.eval(s);
                    let b = p.eval_exact(s);
                    assert!(
                        (a - b).norm() <= 1e-9 * b.norm().max(1e-300),
                        "n={n} {} at {w}: {a} vs {b}",
                        p.name
                    );
                }
            }
        }
    }
}
