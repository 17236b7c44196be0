//! The readable derivation summary (`flexid derive`, snapshot tests).
//!
//! Exact parts are printed as fractions; numeric parts at full precision.

use crate::estimator::{Derivation, SigmaTf};
use crate::exact::{Q, QMat, QPoly};
use num_traits::{One, Signed, Zero};
use std::fmt::Write;

/// A rational as `p/q` (or `p`).
pub fn frac(x: &Q) -> String {
    if x.denom().is_one() {
        x.numer().to_string()
    } else {
        format!("{}/{}", x.numer(), x.denom())
    }
}

/// An exact polynomial in `var`, highest power first: `7/96 σ + 8`.
pub fn poly_str(p: &QPoly, var: &str) -> String {
    if p.is_zero() {
        return "0".into();
    }
    let mut terms = Vec::new();
    for k in (0..p.0.len()).rev() {
        let c = &p.0[k];
        if c.is_zero() {
            continue;
        }
        let sign = if c.is_negative() { "-" } else { "+" };
        let mag = frac(&c.abs());
        let body = match k {
            0 => mag,
            1 if mag == "1" => var.to_string(),
            1 => format!("{mag} {var}"),
            _ if mag == "1" => format!("{var}^{k}"),
            _ => format!("{mag} {var}^{k}"),
        };
        terms.push((sign, body));
    }
    let mut s = String::new();
    for (i, (sign, body)) in terms.iter().enumerate() {
        if i == 0 {
            if *sign == "-" {
                s.push('-');
            }
        } else {
            s.push_str(if *sign == "-" { " - " } else { " + " });
        }
        s.push_str(body);
    }
    s
}

/// A matrix of fractions, one row per line.
pub fn mat_str(m: &QMat) -> String {
    let mut s = String::new();
    for i in 0..m.rows {
        let row: Vec<String> = (0..m.cols).map(|j| frac(m.get(i, j))).collect();
        let _ = writeln!(s, "  [{}]", row.join(", "));
    }
    s
}

fn coeffs(v: &[f64]) -> String {
    let c: Vec<String> = v.iter().map(|x| format!("{x:e}")).collect();
    format!("[{}]", c.join(", "))
}

fn tf_line(name: &str, scale_txt: &str, tf: &SigmaTf) -> String {
    let (num, den) = tf.polys_s();
    format!(
        "{name}(σ) = {scale_txt}({}) / ({})\n  in s: num {}\n        den {}\n",
        poly_str(&tf.num.exact, "σ"),
        poly_str(&tf.den.exact, "σ"),
        coeffs(&num),
        coeffs(&den)
    )
}

/// The full text summary of a derivation.
pub fn summary(d: &Derivation) -> String {
    let m = &d.model;
    let b = &m.beam;
    let mut s = String::new();
    let _ = writeln!(s, "model `{}` ({})", m.name, m.file);
    if let Some(desc) = &m.description {
        let _ = writeln!(s, "  {desc}");
    }
    let _ = writeln!(
        s,
        "beam: n = {}, l = {} m, EI = {} N m^2, c = 3EI/l = {} N m/rad, m_b = {} kg",
        b.masses, b.length, b.ei, b.stiffness, b.mass
    );
    match d.omega2 {
        Some(w2) => {
            let _ = writeln!(
                s,
                "omega^2 = (n-1)EI/(m_b l^3) = {w2} rad^2/s^2, omega = {} rad/s",
                w2.sqrt()
            );
        }
        None => {
            let _ = writeln!(s, "omega^2: none (n = 1, massless beam)");
        }
    }
    let _ = writeln!(
        s,
        "\nA_n (exact, dimensionless):\n{}",
        mat_str(&d.lumped.a_n)
    );
    if b.masses >= 2 {
        let _ = writeln!(s, "A_(n-1) (Eq. 18):\n{}", mat_str(&d.lumped.a_reduced));
        let p: Vec<String> = d.lumped.p.iter().map(frac).collect();
        let _ = writeln!(s, "P_(n-1) (Eq. 18): [{}]", p.join(", "));
        let l: Vec<String> = d.lumped.lambda.iter().map(frac).collect();
        let _ = writeln!(s, "Lambda_(n-1) (Eq. 8): [{}]", l.join(", "));
        let modes: Vec<String> = d.modes.iter().map(|w| format!("{w}")).collect();
        let _ = writeln!(
            s,
            "poles of every g_ij: s = ±j·w for the unloaded beam's modes (tip free), w = [{}] rad/s",
            modes.join(", ")
        );
    }
    let _ = writeln!(
        s,
        "\nG(s), sigma = s^2/omega^2 (Eq. 24); numerators over the common d(sigma):"
    );
    s.push_str(&tf_line("g11", "", &d.g[0][0]));
    s.push_str(&tf_line("g12", "(l^2/EI)·", &d.g[0][1]));
    s.push_str(&tf_line("g21", "(EI/l)·", &d.g[1][0]));
    s.push_str(&tf_line("g22", "l·", &d.g[1][1]));
    s.push_str(&tf_line("det G", "l·", &d.det_g));
    let f = &d.filter;
    let _ = writeln!(
        s,
        "\nestimator (form `{}`): m = Ñ/D̃, Ñ = F·(Γc − g21·θm), D̃ = −F·l·s²·(det G·θm + g12·Γc)",
        d.form.as_str()
    );
    let _ = writeln!(
        s,
        "F(s) = (ω_f/(s+ω_f))^{} · Π p_i/(s+p_i) (i = 3..{}), ω_f = {} rad/s, p_i: {} (order {})",
        f.order.min(2),
        f.order,
        f.cutoff,
        f.extra_poles_text(),
        f.order
    );
    for p in &d.paths {
        let (num, den) = p.polys_s();
        let z = p.zpk();
        let _ = writeln!(s, "{}: num {}", p.name, coeffs(&num));
        let _ = writeln!(s, "{}  den {}", " ".repeat(p.name.len()), coeffs(&den));
        if !z.is_zero() {
            let poles: Vec<String> = z.poles.iter().map(|c| format!("{c:.6}")).collect();
            let zeros: Vec<String> = z.zeros.iter().map(|c| format!("{c:.6}")).collect();
            let _ = writeln!(
                s,
                "{}  zeros [{}]",
                " ".repeat(p.name.len()),
                zeros.join(", ")
            );
            let _ = writeln!(
                s,
                "{}  poles [{}]",
                " ".repeat(p.name.len()),
                poles.join(", ")
            );
        }
    }
    if d.companion_fallback {
        let _ = writeln!(
            s,
            "note: some zeros came from a companion matrix (a direct term vanished)"
        );
    }
    s
}
