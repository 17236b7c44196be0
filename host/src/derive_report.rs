//! The documents of `flexid derive --json` and `flexid gains --json`: the
//! derivation of one model and its verified PD gain table, as JSON values.

use estimator_codegen::{Discretized, PATH_NAMES};
use model_derive::estimator::{Derivation, SigmaTf};
use model_derive::report::{frac, poly_str};
use serde_json::{Value, json};

fn tf_json(tf: &SigmaTf) -> Value {
    let (num, den) = tf.polys_s();
    json!({
        "num": num,
        "den": den,
        "num_sigma_exact": poly_str(&tf.num.exact, "σ"),
        "den_sigma_exact": poly_str(&tf.den.exact, "σ"),
        "scale": tf.scale,
    })
}

/// The `--json` document: the model, A_n, the g_ij, the estimator's paths,
/// `"discrete"` and `"bank"`. The JSON field names are a contract (scripts
/// read them).
pub fn derive_json(d: &Derivation, disc: &Discretized) -> Value {
    let m = &d.model;
    let n = m.beam.masses;
    let a_n: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| model_derive::exact::to_f64(d.lumped.a_n.get(i, j)))
                .collect()
        })
        .collect();
    let a_exact: Vec<Vec<String>> = (0..n)
        .map(|i| (0..n).map(|j| frac(d.lumped.a_n.get(i, j))).collect())
        .collect();
    let mut est = serde_json::Map::new();
    est.insert("form".into(), json!(d.form.as_str()));
    est.insert("filter_order".into(), json!(d.filter.order));
    est.insert("cutoff".into(), json!(d.filter.cutoff));
    est.insert("extra_cutoff".into(), json!(d.filter.extra_cutoff));
    est.insert(
        "extra_poles".into(),
        json!(
            d.filter
                .poles()
                .iter()
                .skip(2)
                .map(|p| -p.re)
                .collect::<Vec<f64>>()
        ),
    );
    for p in &d.paths {
        let (num, den) = p.polys_s();
        est.insert(p.name.into(), json!({"num": num, "den": den}));
    }
    let mut discrete = serde_json::Map::new();
    discrete.insert("method".into(), json!(disc.method.as_str()));
    discrete.insert("period".into(), json!(m.period));
    for (i, name) in PATH_NAMES.iter().enumerate() {
        discrete.insert((*name).into(), json!(disc.sections[i]));
    }
    discrete.insert(
        "f32_pole_check".into(),
        json!({
            "max_radius": disc.f32_check.max_radius,
            "max_shift": disc.f32_check.max_shift,
            "max_relative_shift": disc.f32_check.max_relative_shift,
        }),
    );
    json!({
        "name": m.name,
        "file": m.file,
        "masses": n,
        "length": m.beam.length,
        "ei": m.beam.ei,
        "stiffness": m.beam.stiffness,
        "beam_mass": m.beam.mass,
        "omega2": d.omega2,
        "a_n": a_n,
        "a_n_exact": a_exact,
        "modes_rad_s": d.modes,
        "g": {
            "g11": tf_json(&d.g[0][0]),
            "g12": tf_json(&d.g[0][1]),
            "g21": tf_json(&d.g[1][0]),
            "g22": tf_json(&d.g[1][1]),
            "det_g": tf_json(&d.det_g),
        },
        "estimator": Value::Object(est),
        "settings": m.settings,
        "discrete": Value::Object(discrete),
        "bank": disc.bank.as_ref().map(|b| json!({
            "method_is_oe": m.estimator.method == model_derive::Method::Oe,
            "forgetting": m.estimator.bank_forgetting,
            "hypotheses_kg": b.hypotheses,
            "beam_model": m.estimator.beam_model.as_str(),
            "damping_hypotheses": b.dampings,
            "modes_per_hypothesis": b.modes_per_hypothesis,
            "modes": b.modes,
            "sections": b.sections.iter().map(|sec| {
                let (p, d) = model_derive::output_error::mode_sections_of(sec);
                json!({"predictor": p, "derivative": d, "gain_ratio": sec.gain_ratio})
            }).collect::<Vec<_>>(),
        })),
    })
}

/// The identification settings as `flexid derive` prints them: each key,
/// its value, and where the value came from (the file, or the rule that
/// derived it from the arm).
pub fn settings_text(m: &model_derive::Model) -> String {
    use std::fmt::Write;
    let mut s = String::from("\nsettings (value; where it came from):\n");
    let width = m.settings.iter().map(|x| x.key.len()).max().unwrap_or(0);
    for x in &m.settings {
        let _ = writeln!(s, "  {:width$}  {}  ({})", x.key, x.value, x.source);
    }
    s
}

/// The `flexid gains --json` document: the PD gain table of `m`'s
/// `[controller]` section, each row's overshoot and settling time on the
/// exact closed loop, and the outer loop's verification on the arm. The
/// JSON field names are a contract (scripts read them).
pub fn gains_json(m: &model_derive::Model, d: &Discretized) -> Result<Value, String> {
    let Some(c) = &m.controller else {
        return Err(format!(
            "{}: no [controller] section: nothing to design",
            m.file
        ));
    };
    let Some((rows, nominal)) = d.gains().map_err(|e| e.to_string())? else {
        return Err(format!("{}: no gain table", m.file));
    };
    let cd = d.controller().map_err(|e| e.to_string())?;
    Ok(json!({
        "model": m.name,
        "stiffness": m.beam.stiffness,
        "length": m.beam.length,
        "motor_time_constant": c.motor_time_constant,
        "settling_time": c.settling_time,
        "nominal": {"payload_kg": c.nominal_payload, "kp": nominal.kp, "kv": nominal.kv},
        "rows": rows.iter().map(|r| json!({
            "payload_kg": r.payload, "kp": r.gains.kp, "kv": r.gains.kv,
            "overshoot_pct": r.overshoot_pct, "settling_s": r.settling_s,
        })).collect::<Vec<_>>(),
        "structure": cd.map(|cd| cd.structure.as_str()),
        "prefilter_rad_s": cd.and_then(|cd| cd.prefilter.as_ref().map(|p| p.omega)),
        "damping_margin": estimator_codegen::controller::DAMPING_MARGIN,
        "verification": cd.map(|cd| {
            std::iter::once(("nominal", &cd.nominal))
                .chain(cd.rows.iter().map(|r| ("row", r)))
                .map(|(kind, r)| json!({
                    "kind": kind,
                    "payload_kg": r.payload,
                    "kp": r.gains.kp,
                    "kv": r.gains.kv,
                    "observer": r.observer.as_ref().map(|o| json!({"omega_d": o.omega_d, "zeta_d": o.zeta_d, "recovery": o.recovery, "states": o.order, "modal": o.modal, "feedback": &o.feedback[..o.order]})),
                    "plants": r.checks,
                }))
                .collect::<Vec<_>>()
        }),
    }))
}
