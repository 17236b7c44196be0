//! A human-readable dump of one model's estimator: what a reviewer reads in
//! a snapshot diff when a model file or the derivation changes.

use crate::{Discretized, PATH_NAMES};
use model_derive::roots::C64;
use std::fmt::Write;

fn c(z: &C64) -> String {
    if z.im == 0.0 {
        format!("{:.9e}", z.re)
    } else {
        format!("{:.9e}{:+.9e}j", z.re, z.im)
    }
}

/// The review text of one discretised model.
pub fn review(d: &Discretized) -> String {
    let m = &d.model;
    let b = &m.beam;
    let mut s = String::new();
    let _ = writeln!(s, "model {} ({})", m.name, d.source_label);
    let _ = writeln!(
        s,
        "n = {}  l = {} m  EI = {:.9e} N m^2  c = {:.9e} N m/rad  m_b = {} kg",
        b.masses, b.length, b.ei, b.stiffness, b.mass
    );
    match d.omega2 {
        Some(w2) => {
            let _ = writeln!(s, "omega^2 = {w2:.9e} rad^2/s^2");
        }
        None => {
            let _ = writeln!(s, "omega^2 = none (massless beam)");
        }
    }
    let modes: Vec<String> = d.modes.iter().map(|w| format!("{w:.6}")).collect();
    let _ = writeln!(s, "unloaded beam modes (rad/s): [{}]", modes.join(", "));
    let _ = writeln!(
        s,
        "T = {} s  omega_f = {} rad/s  order = {}  extra poles: {}  form = {}  discretization = {}",
        m.period,
        d.filter.cutoff,
        d.filter.order,
        d.filter.extra_poles_text(),
        d.form.as_str(),
        d.method.as_str()
    );
    let _ = writeln!(
        s,
        "f32 pole check: max |z| = {:.9}  max shift = {:.3e}  max shift / (1 - |z|) = {:.3e}",
        d.f32_check.max_radius, d.f32_check.max_shift, d.f32_check.max_relative_shift
    );
    for (i, name) in PATH_NAMES.iter().enumerate() {
        let _ = writeln!(s, "\n[{name}]");
        let zs = &d.zpk_s[i];
        if zs.is_zero() {
            let _ = writeln!(s, "  identically zero");
            continue;
        }
        let _ = writeln!(s, "  s-plane gain {:.9e}", zs.gain);
        let _ = writeln!(
            s,
            "  s-plane zeros [{}]",
            zs.zeros.iter().map(c).collect::<Vec<_>>().join(", ")
        );
        let _ = writeln!(
            s,
            "  s-plane poles [{}]",
            zs.poles.iter().map(c).collect::<Vec<_>>().join(", ")
        );
        let zz = &d.zpk_z[i];
        let _ = writeln!(s, "  z-plane gain {:.9e}", zz.gain);
        let _ = writeln!(
            s,
            "  z-plane zeros [{}]",
            zz.zeros.iter().map(c).collect::<Vec<_>>().join(", ")
        );
        let _ = writeln!(
            s,
            "  z-plane poles [{}]",
            zz.poles.iter().map(c).collect::<Vec<_>>().join(", ")
        );
        let _ = writeln!(s, "  sections [b0, b1, b2, a0, a1, a2]:");
        for sec in &d.sections[i] {
            let row: Vec<String> = sec.iter().map(|v| format!("{v:.12e}")).collect();
            let _ = writeln!(s, "    [{}]", row.join(", "));
        }
    }
    match &d.bank {
        None => {
            let _ = writeln!(s, "\n[bank] none (no payload range)");
        }
        Some(bank) => {
            let _ = writeln!(
                s,
                "\n[bank] {} hypotheses x {} loaded modes, forgetting {} (generated into the runtime: {})",
                bank.hypotheses.len(),
                bank.modes_per_hypothesis,
                m.estimator.bank_forgetting,
                if m.estimator.method == model_derive::Method::Oe {
                    "yes, method oe"
                } else {
                    "no; the host interprets it for --estimator oe"
                }
            );
            let _ = writeln!(
                s,
                "  per mode: omega rad/s, zeta, a = gamma^2 omega^2 N m/rad, d(omega^2)/dm, (da/dm)/a; predictor g(z-1)^2/(z^2 + a1 z + a2), g'/g, a1', a2'"
            );
            if !bank.dampings.is_empty() {
                let _ = writeln!(
                    s,
                    "  damping hypotheses: {}",
                    bank.dampings
                        .iter()
                        .map(|z| format!("{z:.6}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                );
            }
            let n = bank.modes_per_hypothesis.max(1);
            let k = bank.hypotheses.len();
            for (j, ms) in bank.modes.iter().enumerate() {
                let h = bank.hypotheses[j % k];
                let _ = writeln!(s, "  m = {h:.9e} kg");
                for (i, md) in ms.iter().enumerate() {
                    let sec = bank.sections[j * n + i];
                    let _ = writeln!(
                        s,
                        "    {:.9e}  {:.4}  {:.9e}  {:.9e}  {:.9e}  g {:.12e}  a1 {:.12e}  a2 {:.12e}  g'/g {:.9e}  a1' {:.9e}  a2' {:.9e}",
                        md.omega2.sqrt(),
                        md.zeta,
                        md.weight,
                        md.d_omega2,
                        md.d_weight / md.weight,
                        sec.gain,
                        sec.a1,
                        sec.a2,
                        sec.gain_ratio,
                        sec.d_a1,
                        sec.d_a2
                    );
                }
            }
        }
    }
    s
}
