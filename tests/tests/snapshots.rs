//! Snapshot tests (insta): the exact derivation against the paper's
//! Eqs. 28–33 and 42–43, and every shipped model's coefficients and generated
//! code, so that any change of derivation or code is a reviewable diff.

#![allow(clippy::needless_range_loop)] // matrix indices read best as indices

use model_derive::exact::{QPoly, q, qi};
use model_derive::lumped::Lumped;
use model_derive::model::{Discretization, Form, Model};
use model_derive::report::{mat_str, poly_str};
use std::fmt::Write;
use std::path::{Path, PathBuf};

fn models_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models")
}

fn model(name: &str) -> Model {
    let text = std::fs::read_to_string(models_dir().join(format!("{name}.toml"))).unwrap();
    Model::from_str_named(&text, &format!("models/{name}.toml"), name).unwrap()
}

/// Eqs. 31–32: A_2, A_1 = 24, P_1 = −5 and the four g_ij of the two-mass beam,
/// exactly. The paper prints g22 = l(¼s² + 24ω²)/…; the sign is lost in print
/// (`shared/notes/derivation.md`): g22 = −l(24ω² − s²/4)/(s² + 24ω²).
#[test]
fn eq31_32_two_mass_model() {
    let l = Lumped::new(2);
    let t = l.transfer();
    // The paper's values, asserted before they are pinned.
    assert_eq!(*l.a_n.get(0, 0), q(24, 7) * qi(32));
    assert_eq!(t.num[0][0], QPoly(vec![qi(24), q(-1, 4)]));
    assert_eq!(t.num[0][1], QPoly(vec![qi(8), q(7, 96)]));
    assert_eq!(t.num[1][0], QPoly(vec![qi(0), qi(6)]));
    assert_eq!(t.num[1][1], QPoly(vec![qi(-24), q(1, 4)]));
    let mut s = String::new();
    let _ = writeln!(
        s,
        "A_2 = (Eq. 31: (24/7)·[[32, -20], [-5, 4]])\n{}",
        mat_str(&l.a_n)
    );
    let _ = writeln!(
        s,
        "A_1 = {}  P_1 = {}",
        mat_str(&l.a_reduced).trim(),
        model_derive::report::frac(&l.p[0])
    );
    let _ = writeln!(s, "d(σ) = {}", poly_str(&t.den, "σ"));
    let names = [["g11", "g12 / (l²/EI)"], ["g21 / (EI/l)", "g22 / l"]];
    for i in 0..2 {
        for j in 0..2 {
            let _ = writeln!(
                s,
                "{} = ({}) / ({})",
                names[i][j],
                poly_str(&t.num[i][j], "σ"),
                poly_str(&t.den, "σ")
            );
        }
    }
    let _ = writeln!(
        s,
        "det G / l = ({}) / ({})",
        poly_str(&t.det_num, "σ"),
        poly_str(&t.den, "σ")
    );
    let _ = writeln!(
        s,
        "paper Eq. 32 as printed: g11 = (-¼s² + 24ω²)/(s² + 24ω²), g12 = (l²/EI)(7/96 s² + 8ω²)/(s² + 24ω²), g21 = 2cs²/(s² + 24ω²), g22 = l(¼s² + 24ω²)/(s² + 24ω²) [sign lost: see notes]"
    );
    insta::assert_snapshot!("eq31_32_two_mass", s);
}

/// Eqs. 28–29: the massless beam G = [[1, l²/3EI], [0, −l]] and the
/// estimator m = Γc / (l² s² (θm − (l/3EI)·Γc)) (our paths are Eq. 5 with
/// both N and D negated: Ñ = F·Γc, D̃ = F·l²s²·(θm − Γc/c)).
#[test]
fn eq28_29_massless_beam() {
    let m = model("lab_arm");
    let d = model_derive::derive(&m, Form::Stable).unwrap();
    let t = &d.transfer;
    assert_eq!(t.num[0][0], QPoly(vec![qi(1)]));
    assert_eq!(t.num[0][1], QPoly(vec![q(1, 3)]));
    assert!(t.num[1][0].is_zero());
    assert_eq!(t.num[1][1], QPoly(vec![qi(-1)]));
    let mut s = String::new();
    let _ = writeln!(
        s,
        "G / [[1, l²/EI], [EI/l, l]] = [[{}, {}], [{}, {}]]  (Eq. 28)",
        poly_str(&t.num[0][0], "σ"),
        poly_str(&t.num[0][1], "σ"),
        poly_str(&t.num[1][0], "σ"),
        poly_str(&t.num[1][1], "σ")
    );
    let l = m.beam.length;
    let c = m.beam.stiffness;
    for p in &d.paths {
        let (num, den) = p.polys_s();
        let _ = writeln!(s, "{}: num {:?} den {:?}", p.name, num, den);
    }
    // d_gamma / d_theta = −1/c and d_theta = l²·s²·F (Eq. 29)
    let (nt, _) = d.paths[2].polys_s();
    let (ng, _) = d.paths[3].polys_s();
    assert!((nt[0] - l * l * 100.0).abs() < 1e-12);
    assert!((ng[0] / nt[0] + 1.0 / c).abs() < 1e-15);
    let _ = writeln!(
        s,
        "d_gamma/d_theta = {:e} = -1/c with c = {c}",
        ng[0] / nt[0]
    );
    insta::assert_snapshot!("eq28_29_massless", s);
}

/// Eqs. 42–43: the paper's discretisation at ω_f = 10 rad/s, T = 0.002 s.
/// The exact values beside the printed ones. The printed denominator
/// z² − 1.961z + 0.961 factors as (z − 1)(z − 0.961) — an integrator — so it
/// is an erratum, not a rounding: correctly rounded it is z² − 1.960z + 0.961.
#[test]
fn eq42_43_paper_discretization() {
    let m = model("lab_arm");
    let d = estimator_codegen::discretize_model(&m, Form::Paper, Discretization::Paper).unwrap();
    let l2 = m.beam.length * m.beam.length;
    let f = d.sections[1][0]; // n_gamma = F(z)
    let s2f = d.sections[2][0]; // d_theta = l² · Z[s² F]
    let p = (-10.0f64 * 0.002).exp();
    // Eq. 42: F(z) = (1 − p)² z² / (z² − 2p z + p²)
    assert!((f[0] - (1.0 - p).powi(2)).abs() < 1e-15 && f[1] == 0.0 && f[2] == 0.0);
    assert!((f[4] + 2.0 * p).abs() < 1e-15 && (f[5] - p * p).abs() < 1e-15);
    // Eq. 43: (1 − p)²/T² (z² − 2z + 1) / (same denominator), times l²
    let k = (1.0 - p).powi(2) / 0.002f64.powi(2);
    assert!(
        (s2f[0] / l2 - k).abs() < 1e-9
            && (s2f[1] / l2 + 2.0 * k).abs() < 1e-9
            && (s2f[2] / l2 - k).abs() < 1e-9
    );
    let mut s = String::new();
    let _ = writeln!(s, "p = exp(-omega_f T) = {p:.10}");
    let _ = writeln!(s, "Eq. 42 F(z) = b(z)/a(z):");
    let _ = writeln!(
        s,
        "  exact   b = [{:.10e}, {}, {}]  a = [1, {:.10}, {:.10}]",
        f[0], f[1], f[2], f[4], f[5]
    );
    let _ = writeln!(
        s,
        "  printed b = [0.0198^2 = 3.9204e-4, 0, 0]  a = [1, -1.961, 0.961]   <- erratum: roots 1 and 0.961"
    );
    let _ = writeln!(s, "Eq. 43 Z[s^2 F(s)] = b(z)/a(z):");
    let _ = writeln!(
        s,
        "  exact   b = [{:.6}, {:.6}, {:.6}]  a = [1, {:.10}, {:.10}]",
        s2f[0] / l2,
        s2f[1] / l2,
        s2f[2] / l2,
        s2f[4],
        s2f[5]
    );
    let _ = writeln!(
        s,
        "  printed b = [98.023, -196.046, 98.023]  a = [1, -1.961, 0.961]"
    );
    let roots = estimator_codegen::sos::quad_roots(-1.961, 0.961);
    let _ = writeln!(
        s,
        "  printed denominator roots: {:.6}, {:.6}",
        roots[0].re, roots[1].re
    );
    insta::assert_snapshot!("eq42_43_paper_discretization", s);
}

/// One readable snapshot per shipped model: the exact derivation, the
/// numeric coefficients, the review dump and the generated source.
#[test]
fn every_shipped_model() {
    let files = estimator_codegen::model_files(&models_dir()).unwrap();
    assert!(files.len() >= 3, "ship at least three models");
    for f in files {
        // A relative label, so that the snapshots do not depend on where the
        // repository is checked out.
        let label = format!("models/{}", f.file_name().unwrap().to_string_lossy());
        let stem = f.file_stem().unwrap().to_string_lossy().to_string();
        let m =
            Model::from_str_named(&std::fs::read_to_string(&f).unwrap(), &label, &stem).unwrap();
        let d = model_derive::derive(&m, m.estimator.form).unwrap();
        let disc = estimator_codegen::discretize_default(&m).unwrap();
        let source = estimator_codegen::generate(std::slice::from_ref(&disc)).unwrap();
        insta::assert_snapshot!(
            format!("model_{}_derivation", m.name),
            model_derive::report::summary(&d)
        );
        insta::assert_snapshot!(
            format!("model_{}_review", m.name),
            estimator_codegen::review::review(&disc)
        );
        insta::assert_snapshot!(format!("model_{}_source", m.name), source);
    }
}
