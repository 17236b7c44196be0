//! Scaling of the derivation with the number of masses n, and the accuracy
//! of the numeric g_ij against an independent exact evaluation.
//!
//! For each n: the Table 1 arm (l = 0.7 m, EI = 0.37146 N m², m_b = 6.9 g,
//! T = 2 ms, ω_f = 10 rad/s, stable form, Tustin) with n masses.
//! - time of `model_derive::derive` (and of its exact part alone:
//!   `Lumped::new` + `transfer`), of `estimator_codegen::discretize_default`
//!   (which derives again, then discretises) and of
//!   `estimator_codegen::generate(&[d])`;
//! - accuracy: on a log grid of ω kept ≥ 5 % away from every pole and
//!   imaginary-axis zero of the g_ij, σ = −ω²/ω0² is taken as an exact
//!   rational (the f64 value, exactly) and g_ij(σ) = scale·num(σ)/den(σ) is
//!   evaluated in ℚ from `derivation.transfer`; it is compared with the
//!   numeric zero–pole–gain form `derivation.g[i][j].zpk().eval(jω)` (what the
//!   discretisation uses) and, for contrast, with f64 Horner on the rounded
//!   σ-coefficients (`eval_exact`).

use model_derive::exact::{Q, to_f64};
use model_derive::roots::C64;
use model_derive::{Form, Model};
use num_traits::Zero;
use std::time::{Duration, Instant};

/// The model text for n masses.
pub fn model_text(n: usize) -> String {
    format!(
        "name = \"scaling_n{n}\"\n\
         [beam]\nlength = 0.7\nyoungs_modulus = 123.0e9\nsecond_moment = 3.02e-12\n\
         masses = {n}\nmass = 0.0069\n\
         [sampling]\nperiod = 0.002\n\
         [filter]\ncutoff = 10.0\n"
    )
}

/// The model for n masses.
pub fn model(n: usize) -> Model {
    Model::from_str_named(&model_text(n), &format!("scaling_n{n}.toml"), "scaling")
        .unwrap_or_else(|e| panic!("n = {n}: {e}"))
}

/// One row of the scaling table.
#[derive(Clone, Debug)]
pub struct Row {
    /// n.
    pub n: usize,
    /// `Lumped::new(n)` (A_n, its reduction, the state-space form), exact.
    pub lumped: Duration,
    /// `transfer()` (five characteristic polynomials and det G), exact.
    pub exact: Duration,
    /// `derive` (exact part, roots, paths).
    pub derive: Duration,
    /// `discretize_default` (derive again + discretise + SOS + f32 check), or its error.
    pub discretize: Result<Duration, String>,
    /// `generate(&[d])`.
    pub generate: Option<Duration>,
    /// Bytes of generated source.
    pub source_bytes: usize,
    /// Second-order sections, all paths.
    pub sections: usize,
    /// Grid points used (after the exclusions).
    pub grid: usize,
    /// max over i, j and the grid of |zpk − exact|/|exact|.
    pub zpk_error: f64,
    /// Where: (i, j, ω).
    pub zpk_worst: (usize, usize, f64),
    /// The same for f64 Horner on the rounded σ-coefficients.
    pub horner_error: f64,
    /// max over the grid of |lead·Π(σ − ζ) − d(σ)|/|d(σ)| with ζ the computed
    /// roots of the common denominator (symmetric eigenproblem).
    pub den_root_error: f64,
    /// The same for the four numerators (non-symmetric eigenproblems).
    pub num_root_error: f64,
    /// Lowest and highest pole frequency, rad/s.
    pub modes: (f64, f64),
}

fn time<R>(reps: usize, mut f: impl FnMut() -> R) -> (Duration, R) {
    let mut best = Duration::MAX;
    let mut out = None;
    for _ in 0..reps.max(1) {
        let t = Instant::now();
        let r = f();
        best = best.min(t.elapsed());
        out = Some(r);
    }
    (best, out.expect("one repetition"))
}

fn exact_q(x: f64) -> Q {
    Q::from_float(x).expect("finite")
}

/// Measures n; `reps` repetitions of each timing (the minimum is kept).
#[allow(clippy::needless_range_loop)] // (i, j) index g, transfer and zpks alike
pub fn measure(n: usize, reps: usize, grid_points: usize) -> Row {
    let m = model(n);
    let (lumped, l) = time(reps, || model_derive::lumped::Lumped::new(n));
    let (exact, _) = time(reps, || l.transfer());
    let (derive, d) = time(reps, || {
        model_derive::derive(&m, Form::Stable).unwrap_or_else(|e| panic!("n = {n}: {e}"))
    });
    let disc = time(reps, || estimator_codegen::discretize_default(&m));
    let (discretize, generate, source_bytes, sections) = match disc.1 {
        Ok(dz) => {
            let (tg, src) = time(reps, || {
                estimator_codegen::generate(std::slice::from_ref(&dz))
            });
            let src = src.map(|s| s.len()).unwrap_or(0);
            let secs = dz.sections.iter().map(Vec::len).sum();
            (Ok(disc.0), Some(tg), src, secs)
        }
        Err(e) => (Err(e.to_string()), None, 0, 0),
    };

    // Frequencies to keep away from: poles (the modes) and zeros on the jω axis.
    let mut avoid: Vec<f64> = d.modes.clone();
    let zpks: Vec<Vec<_>> = (0..2)
        .map(|i| (0..2).map(|j| d.g[i][j].zpk()).collect())
        .collect();
    for z in zpks.iter().flatten() {
        for r in &z.zeros {
            if r.norm() > 0.0 && r.re.abs() <= 1e-6 * r.norm() {
                avoid.push(r.im.abs());
            }
        }
    }
    let (lo, hi) = if d.modes.is_empty() {
        (1.0, 1.0)
    } else {
        (d.modes[0], d.modes[d.modes.len() - 1])
    };
    let w2 = d.omega2.unwrap_or(1.0);
    let (wmin, wmax) = (0.01 * lo, 10.0 * hi);
    let mut grid = 0;
    let mut zpk_error = 0.0f64;
    let mut zpk_worst = (0, 0, 0.0);
    let mut horner_error = 0.0f64;
    let mut den_root_error = 0.0f64;
    let mut num_root_error = 0.0f64;
    // σ-polynomial from its computed roots: lead·Π(σ − ζ), in f64 complex.
    let from_roots = |p: &model_derive::roots::SigmaPoly, sigma: f64| -> C64 {
        let mut v = C64::new(to_f64(&p.exact.lead()), 0.0);
        for z in p.roots() {
            v *= C64::new(sigma, 0.0) - z;
        }
        v
    };
    let den_roots_poly = &d.g[0][0].den;
    for k in 0..grid_points {
        let w = wmin * (wmax / wmin).powf(k as f64 / (grid_points - 1).max(1) as f64);
        if avoid.iter().any(|&a| (w - a).abs() < 0.05 * a) {
            continue;
        }
        grid += 1;
        let sigma = -(w * w) / w2;
        let s = C64::new(0.0, (-sigma * w2).sqrt());
        let sq = exact_q(sigma);
        let den_exact = to_f64(&d.transfer.den.eval(&sq));
        if den_exact != 0.0 {
            let e = (from_roots(den_roots_poly, sigma) - C64::new(den_exact, 0.0)).norm()
                / den_exact.abs();
            den_root_error = den_root_error.max(e);
        }
        for i in 0..2 {
            for j in 0..2 {
                let g = &d.g[i][j];
                let num = d.transfer.num[i][j].eval(&sq);
                let den = d.transfer.den.eval(&sq);
                if den.is_zero() {
                    continue;
                }
                let exact = to_f64(&(exact_q(g.scale) * num / den));
                if exact == 0.0 {
                    continue;
                }
                let e = (zpks[i][j].eval(s) - C64::new(exact, 0.0)).norm() / exact.abs();
                if e > zpk_error {
                    zpk_error = e;
                    zpk_worst = (i + 1, j + 1, w);
                }
                let ne = to_f64(&d.transfer.num[i][j].eval(&sq));
                if ne != 0.0 {
                    let e = (from_roots(&g.num, sigma) - C64::new(ne, 0.0)).norm() / ne.abs();
                    num_root_error =
                        num_root_error.max(if e.is_finite() { e } else { f64::INFINITY });
                }
                let h = (g.eval_exact(s) - C64::new(exact, 0.0)).norm() / exact.abs();
                horner_error = horner_error.max(if h.is_finite() { h } else { f64::INFINITY });
            }
        }
    }
    Row {
        n,
        lumped,
        exact,
        derive,
        discretize,
        generate,
        source_bytes,
        sections,
        grid,
        zpk_error,
        zpk_worst,
        horner_error,
        den_root_error,
        num_root_error,
        modes: (lo, hi),
    }
}

fn ms(d: Duration) -> String {
    format!("{:.3}", d.as_secs_f64() * 1e3)
}

/// The table header (Markdown).
pub fn header() -> String {
    "| n | Lumped::new ms | transfer ms | derive ms (all) | discretize ms | generate ms | sections | source KiB | modes rad/s | grid | max rel. err. zpk | worst (i,j, ω) | max rel. err. f64 Horner | d(σ) from its roots | g_ij numerators from their roots |\n\
     |---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
        .to_string()
}

/// One table line (Markdown).
pub fn line(r: &Row) -> String {
    format!(
        "| {} | {} | {} | {} | {} | {} | {} | {:.1} | {:.3e} – {:.3e} | {} | {:.2e} | g{}{}, {:.3e} | {:.2e} | {:.2e} | {:.2e} |",
        r.n,
        ms(r.lumped),
        ms(r.exact),
        ms(r.derive),
        match &r.discretize {
            Ok(d) => ms(*d),
            Err(e) => format!("error: {e}"),
        },
        r.generate.map_or("—".into(), ms),
        r.sections,
        r.source_bytes as f64 / 1024.0,
        r.modes.0,
        r.modes.1,
        r.grid,
        r.zpk_error,
        r.zpk_worst.0,
        r.zpk_worst.1,
        r.zpk_worst.2,
        r.horner_error,
        r.den_root_error,
        r.num_root_error,
    )
}
