//! `flexid calibrate`: the parameters a datasheet gets a few percent wrong,
//! fitted to one recorded maneuver with a known payload.
//!
//! # The fit
//! Output error, as the bank's estimator but over the arm's parameters with
//! the payload known: Γc\[k\] = k_g · Ĥ(θm; EI, ζ, m_b)\[k\] + v\[k\], with Ĥ the
//! model's own predictor of the loaded arm (`model_derive::output_error`:
//! the file's `beam_model`, the same modal form, discretisation and
//! residual mode the bank runs) driven by the encoder's θm, and v the gauge
//! noise. Minimising Σ v² is maximum likelihood for white Gaussian v; it is
//! solved by Levenberg–Marquardt on x = (ln EI-scale, ζ, ln m_b, ln k_g)
//! with central-difference Jacobians. The standard errors are the
//! Cramér–Rao ones of the fit, σ̂²(JᵀJ)⁻¹ with σ̂² = cost/(N − p).
//!
//! # What is refused
//! A trace without motion; a parameter the trace cannot separate from
//! another (|correlation| > 0.999) or that does not move the prediction at
//! all; `beam_mass` on a model that does not carry the beam (one lumped
//! mass, `beam_model = "lumped"`: its predictor has no beam mass in it).
//!
//! # The output file
//! A copy of the model file with only the fitted keys changed
//! (`toml_edit`: comments, order and formatting kept): `beam.youngs_modulus`
//! (or `beam.stiffness` where the file gives c), `beam.damping`,
//! `beam.mass`, `sensors.gauge_gain`. The copy is validated as a model
//! before it is written, and written atomically.

use model_derive::output_error::{LoadedMode, bank_modal_form, mode_section, modes_to_keep};
use model_derive::{BeamModel, Damping, Model};
use nalgebra::{DMatrix, DVector};
use std::path::{Path, PathBuf};

use crate::trace::Trace;

/// A parameter `calibrate --fit` can fit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Param {
    /// EI (the file's E, or its c), as a scale factor on the file's value.
    Stiffness,
    /// The modal damping ratio ζ (every mode).
    Damping,
    /// m_b, kg.
    BeamMass,
    /// k_g: the gauges read k_g·Γc.
    GaugeGain,
}

impl Param {
    /// The `--fit` name.
    pub fn name(self) -> &'static str {
        match self {
            Param::Stiffness => "stiffness",
            Param::Damping => "damping",
            Param::BeamMass => "beam_mass",
            Param::GaugeGain => "gauge_gain",
        }
    }

    /// Parses `--fit stiffness,damping,beam_mass,gauge_gain`.
    pub fn parse_list(s: &str) -> Result<Vec<Param>, String> {
        let mut out = Vec::new();
        for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let p = match part {
                "stiffness" => Param::Stiffness,
                "damping" => Param::Damping,
                "beam_mass" => Param::BeamMass,
                "gauge_gain" => Param::GaugeGain,
                o => {
                    return Err(format!(
                        "--fit `{o}`: expected some of stiffness, damping, beam_mass, gauge_gain"
                    ));
                }
            };
            if out.contains(&p) {
                return Err(format!("--fit: `{part}` is listed twice"));
            }
            out.push(p);
        }
        if out.is_empty() {
            return Err(
                "--fit: name at least one of stiffness, damping, beam_mass, gauge_gain".into(),
            );
        }
        Ok(out)
    }
}

/// The default `--fit`: what a datasheet gets wrong and a scale cannot
/// weigh (the beam's mass can be weighed).
pub const DEFAULT_FIT: [Param; 3] = [Param::Stiffness, Param::Damping, Param::GaugeGain];

/// The arm's parameters in the fit's natural units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arm {
    /// EI, N m².
    pub ei: f64,
    /// ζ.
    pub zeta: f64,
    /// m_b, kg.
    pub beam_mass: f64,
    /// k_g.
    pub gauge_gain: f64,
    /// Whether ζ is fitted (one ratio for every mode); otherwise the file's
    /// per-mode damping is kept.
    pub zeta_fitted: bool,
}

impl Arm {
    /// The file's values.
    pub fn of(m: &Model) -> Arm {
        Arm {
            ei: m.beam.ei,
            zeta: match &m.beam.damping {
                Damping::Known(v) => v.first().copied().unwrap_or(0.0),
                Damping::Estimate { range } => 0.5 * (range[0] + range[1]),
            },
            beam_mass: m.beam.mass,
            gauge_gain: m.sensors.gauge_gain,
            zeta_fitted: false,
        }
    }

    fn get(&self, p: Param) -> f64 {
        match p {
            Param::Stiffness => self.ei,
            Param::Damping => self.zeta,
            Param::BeamMass => self.beam_mass,
            Param::GaugeGain => self.gauge_gain,
        }
    }

    /// The fit's coordinate of `p`: logarithms for the positive scales, ζ as is.
    fn coord(&self, p: Param) -> f64 {
        match p {
            Param::Damping => self.zeta,
            _ => self.get(p).ln(),
        }
    }

    fn with_coord(mut self, p: Param, x: f64) -> Arm {
        match p {
            Param::Stiffness => self.ei = x.exp(),
            Param::Damping => self.zeta = x.max(0.0),
            Param::BeamMass => self.beam_mass = x.exp(),
            Param::GaugeGain => self.gauge_gain = x.exp(),
        }
        self
    }
}

/// One fitted parameter.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Fitted {
    /// The `--fit` name.
    pub parameter: &'static str,
    /// The model-file key written.
    pub key: String,
    /// The file's value.
    pub initial: f64,
    /// The fitted value (the key's units: Pa for E, N m/rad for c, kg, 1).
    pub value: f64,
    /// Its standard error.
    pub std: f64,
}

/// What `calibrate` found.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Calibration {
    /// Each fitted parameter.
    pub fit: Vec<Fitted>,
    /// RMS of Γc − prediction after the fit, N m (the gauge noise's σ̂).
    pub residual_rms: f64,
    /// RMS of the same with the file's values, N m.
    pub initial_residual_rms: f64,
    /// RMS of the measured Γc, N m.
    pub gamma_c_rms: f64,
    /// Samples used.
    pub samples: usize,
    /// Levenberg–Marquardt iterations.
    pub iterations: usize,
    /// The fitted arm.
    #[serde(skip)]
    pub arm: Arm,
}

/// The model with the arm's values in it (EI, damping, m_b, gauge gain).
fn model_with(m: &Model, a: &Arm) -> Model {
    let mut m = m.clone();
    let scale = a.ei / m.beam.ei;
    m.beam.ei = a.ei;
    m.beam.stiffness *= scale;
    m.beam.youngs_modulus *= scale;
    m.beam.mass = a.beam_mass;
    if a.zeta_fitted || matches!(m.beam.damping, Damping::Estimate { .. }) {
        m.beam.damping = Damping::Known(vec![a.zeta]);
    }
    m.sensors.gauge_gain = a.gauge_gain;
    m
}

/// The prediction of the measured Γc (gauge gain included) along θm.
pub fn predict(m: &Model, a: &Arm, payload: f64, theta_m: &[f64]) -> Result<Vec<f64>, String> {
    let mm = model_with(m, a);
    let keep = modes_to_keep(&mm, payload)?;
    let modes = bank_modal_form(&mm, payload, keep)?;
    let secs: Vec<_> = modes
        .iter()
        .enumerate()
        .map(|(k, &(omega2, weight))| {
            mode_section(
                &LoadedMode {
                    omega2,
                    weight,
                    d_omega2: 0.0,
                    d_weight: 0.0,
                    zeta: mm.beam.damping.zeta(k),
                },
                m.period,
            )
        })
        .map(|s| runtime::bank::BankMode {
            gain: s.gain,
            c1: s.c1,
            c0: s.c0,
            gain_ratio: 0.0,
            d_c1: 0.0,
            d_c0: 0.0,
        })
        .collect();
    let mut state = vec![[0.0f64; 2]; secs.len()];
    let mut hist = [f64::NAN; 2];
    let mut out = Vec::with_capacity(theta_m.len());
    for &th in theta_m {
        let u = runtime::bank::second_difference(th, hist);
        hist = [th, hist[0]];
        let mut y_sum = 0.0;
        for (s, st) in secs.iter().zip(state.iter_mut()) {
            // The bank's own predictor (runtime::bank::update).
            y_sum += runtime::bank::predict(s, st, u);
        }
        out.push(a.gauge_gain * y_sum);
    }
    if out.iter().any(|v| !v.is_finite()) {
        return Err("the prediction is not finite at these parameters".into());
    }
    Ok(out)
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

/// Fits `params` of `m` to `trace` (θm, Γc) with the payload `payload` kg.
pub fn calibrate(
    m: &Model,
    trace: &Trace,
    payload: f64,
    params: &[Param],
) -> Result<Calibration, String> {
    if !(payload.is_finite() && payload > 0.0) {
        return Err(format!(
            "--payload must be a positive mass in kg, got {payload}"
        ));
    }
    if params.contains(&Param::BeamMass)
        && m.estimator.beam_model == BeamModel::Lumped
        && m.beam.masses == 1
    {
        return Err(format!(
            "{}: --fit beam_mass: the model's predictor has no beam mass in it (keys `beam.masses` = 1, `estimator.beam_model` = \"lumped\"); use beam_model = \"distributed\" or masses >= 2",
            m.file
        ));
    }
    let n = trace.len();
    let span = trace
        .theta_m
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        });
    let motion = span.1 - span.0;
    if n < 10 * (params.len() + 1) || !motion.is_finite() || motion <= 1e-4 {
        return Err(format!(
            "the trace cannot be calibrated on: {n} samples, θm spans {motion:e} rad; a maneuver (at least 1e-4 rad of motion, and more than {} samples) is needed to identify {}",
            10 * (params.len() + 1),
            params
                .iter()
                .map(|p| p.name())
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    let y = DVector::from_column_slice(&trace.gamma_c);
    let resid = |a: &Arm| -> Result<DVector<f64>, String> {
        let p = predict(m, a, payload, &trace.theta_m)?;
        Ok(&y - DVector::from_vec(p))
    };
    let start = Arm {
        zeta_fitted: params.contains(&Param::Damping),
        ..Arm::of(m)
    };
    let mut arm = start;
    let mut r = resid(&arm)?;
    let initial_rms = rms(r.as_slice());
    let mut cost = r.norm_squared();
    let mut lambda = 1e-3;
    let mut iterations = 0;
    let jacobian = |a: &Arm| -> Result<DMatrix<f64>, String> {
        let mut j = DMatrix::zeros(n, params.len());
        for (c, &p) in params.iter().enumerate() {
            let x = a.coord(p);
            // Relative for the logarithmic coordinates, absolute for ζ.
            let h = 1e-5;
            // ζ ≥ 0: one-sided at the boundary.
            let (lo, hi) = if p == Param::Damping && x < h {
                (x, x + h)
            } else {
                (x - h, x + h)
            };
            let plo = predict(m, &a.with_coord(p, lo), payload, &trace.theta_m)?;
            let phi = predict(m, &a.with_coord(p, hi), payload, &trace.theta_m)?;
            for k in 0..n {
                j[(k, c)] = (phi[k] - plo[k]) / (hi - lo);
            }
        }
        Ok(j)
    };
    let mut j = jacobian(&arm)?;
    for it in 0..100 {
        iterations = it + 1;
        let jtj = j.transpose() * &j;
        let g = j.transpose() * &r;
        let mut improved = false;
        for _ in 0..20 {
            let mut a = jtj.clone();
            for d in 0..params.len() {
                a[(d, d)] *= 1.0 + lambda;
            }
            let Some(step) = a.clone().cholesky().map(|c| c.solve(&g)) else {
                lambda *= 10.0;
                continue;
            };
            let mut cand = arm;
            for (c, &p) in params.iter().enumerate() {
                cand = cand.with_coord(p, arm.coord(p) + step[c]);
            }
            let rc = match resid(&cand) {
                Ok(rc) => rc,
                Err(_) => {
                    lambda *= 10.0;
                    continue;
                }
            };
            let cc = rc.norm_squared();
            if cc < cost {
                let rel = (cost - cc) / cost.max(f64::MIN_POSITIVE);
                arm = cand;
                r = rc;
                cost = cc;
                lambda = (lambda / 10.0).max(1e-12);
                improved = rel > 1e-12;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
        j = jacobian(&arm)?;
    }
    // Identifiability and standard errors at the optimum.
    let jtj = j.transpose() * &j;
    let dof = (n - params.len()) as f64;
    let sigma2 = cost / dof;
    for (c, &p) in params.iter().enumerate() {
        if !jtj[(c, c)].is_finite() || jtj[(c, c)] <= 0.0 {
            return Err(format!(
                "--fit {}: the trace does not move the prediction with it: it cannot be identified from this maneuver",
                p.name()
            ));
        }
    }
    let Some(inv) = jtj.clone().try_inverse() else {
        return Err("the fit's information matrix is singular: the parameters cannot be told apart on this trace".into());
    };
    for a in 0..params.len() {
        for b in a + 1..params.len() {
            let corr = inv[(a, b)] / (inv[(a, a)] * inv[(b, b)]).sqrt();
            if !corr.is_finite() || corr.abs() > 0.999 {
                return Err(format!(
                    "--fit {} and {} cannot be told apart on this trace (correlation {corr:.5}): fit one of them, or record a maneuver that excites the beam's modes",
                    params[a].name(),
                    params[b].name()
                ));
            }
        }
    }
    let fit = params
        .iter()
        .enumerate()
        .map(|(c, &p)| {
            let sd_coord = (sigma2 * inv[(c, c)]).sqrt();
            let (key, initial, value, std) = match p {
                Param::Stiffness => {
                    let s = arm.ei / m.beam.ei;
                    if m.beam.youngs_modulus * m.beam.second_moment == m.beam.ei
                        || (m.beam.youngs_modulus * m.beam.second_moment - m.beam.ei).abs()
                            <= 1e-12 * m.beam.ei
                    {
                        let e = m.beam.youngs_modulus * s;
                        (
                            "beam.youngs_modulus".to_string(),
                            m.beam.youngs_modulus,
                            e,
                            e * sd_coord,
                        )
                    } else {
                        let c = m.beam.stiffness * s;
                        (
                            "beam.stiffness".to_string(),
                            m.beam.stiffness,
                            c,
                            c * sd_coord,
                        )
                    }
                }
                Param::Damping => ("beam.damping".to_string(), start.zeta, arm.zeta, sd_coord),
                Param::BeamMass => (
                    "beam.mass".to_string(),
                    start.beam_mass,
                    arm.beam_mass,
                    arm.beam_mass * sd_coord,
                ),
                Param::GaugeGain => (
                    "sensors.gauge_gain".to_string(),
                    start.gauge_gain,
                    arm.gauge_gain,
                    arm.gauge_gain * sd_coord,
                ),
            };
            Fitted {
                parameter: p.name(),
                key,
                initial,
                value,
                std,
            }
        })
        .collect();
    Ok(Calibration {
        fit,
        residual_rms: rms(r.as_slice()),
        initial_residual_rms: initial_rms,
        gamma_c_rms: rms(&trace.gamma_c),
        samples: n,
        iterations,
        arm,
    })
}

/// The model file's text with the fitted keys set (comments and layout
/// kept), validated as a model.
pub fn edited_model_text(text: &str, file: &str, c: &Calibration) -> Result<String, String> {
    let mut doc: toml_edit::DocumentMut = text
        .parse()
        .map_err(|e| format!("{file}: cannot edit the model file: {e}"))?;
    for f in &c.fit {
        let (table, key) = f.key.split_once('.').expect("dotted key");
        if doc.get(table).is_none() {
            doc[table] = toml_edit::table();
        }
        let t = doc[table]
            .as_table_like_mut()
            .ok_or_else(|| format!("{file}: `{table}` is not a table"))?;
        // Keep the value's own decoration (an end-of-line comment).
        let decor = t
            .get(key)
            .and_then(|i| i.as_value())
            .map(|v| v.decor().clone());
        let mut v = toml_edit::Value::from(f.value);
        if let Some(d) = decor {
            *v.decor_mut() = d;
        }
        t.insert(key, toml_edit::Item::Value(v));
        if f.key == "beam.damping" {
            t.remove("damping_range");
        }
        if f.key == "beam.mass" {
            t.remove("lambda");
        }
    }
    let out = doc.to_string();
    Model::from_str_named(&out, file, "calibrated")
        .map_err(|e| format!("the calibrated model does not validate: {e}"))?;
    Ok(out)
}

/// Writes `text` to `path` atomically (a temporary file in the same
/// folder, then a rename).
pub fn write_atomically(path: &Path, text: &str) -> Result<(), String> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "model.toml".into());
    let tmp: PathBuf = dir.join(format!(".{name}.tmp{}", std::process::id()));
    std::fs::write(&tmp, text).map_err(|e| format!("{}: cannot write: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!("{}: cannot write: {e}", path.display())
    })
}

/// `flexid calibrate --json`: what was fitted, on which data, and where the
/// calibrated file went.
#[derive(Clone, Debug, serde::Serialize)]
pub struct CalibrationReport {
    /// The model's name.
    pub model: String,
    /// The trace's label (its path).
    pub trace: String,
    /// The payload during the maneuver, kg.
    pub payload_kg: f64,
    /// Samples used.
    pub samples: usize,
    /// Each fitted parameter.
    pub fit: Vec<Fitted>,
    /// RMS of Γc − prediction after the fit, N m.
    pub residual_rms_nm: f64,
    /// The same with the file's values, N m.
    pub initial_residual_rms_nm: f64,
    /// RMS of the measured Γc, N m.
    pub gamma_c_rms_nm: f64,
    /// Levenberg–Marquardt iterations.
    pub iterations: usize,
    /// The calibrated model file written, if any.
    pub out: Option<String>,
}

impl CalibrationReport {
    /// The report of `c`, fitted on `trace` with `payload_kg` on the arm.
    pub fn new(
        m: &Model,
        trace: &str,
        payload_kg: f64,
        c: &Calibration,
        out: Option<&Path>,
    ) -> Self {
        Self {
            model: m.name.clone(),
            trace: trace.to_string(),
            payload_kg,
            samples: c.samples,
            fit: c.fit.clone(),
            residual_rms_nm: c.residual_rms,
            initial_residual_rms_nm: c.initial_residual_rms,
            gamma_c_rms_nm: c.gamma_c_rms,
            iterations: c.iterations,
            out: out.map(|p| p.display().to_string()),
        }
    }
}
