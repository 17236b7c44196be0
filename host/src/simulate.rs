//! One simulated maneuver of a model file's arm with the runtime's
//! estimator (and, closed loop, its controller) in the loop: the library
//! side of `flexid simulate`. [`Request`] holds the typed choices, [`run`]
//! returns the typed [`Report`] (what `--json` prints) and the
//! [`Outcome`] with the recorded samples (what `--csv` and `--plot` use).

use crate::scenario::{Fault, Loop, MAX_SAMPLES, Outcome, Scenario};
use model_derive::model::Model;
use runtime::Method;
use serde::Serialize;
use simulator::{Measurement, PlantConfig, PlantKind, Reference};

/// Parses `single`, `lumped:N`, `distributed:K` (1 ≤ N, K ≤
/// [`simulator::MAX_ORDER`]).
pub fn parse_plant(s: &str) -> Result<PlantKind, String> {
    let max = simulator::MAX_ORDER;
    let bad = || format!("`{s}`: expected single, lumped:N or distributed:K (1 ≤ N, K ≤ {max})");
    if s == "single" {
        return Ok(PlantKind::Single);
    }
    let (kind, n) = s.split_once(':').ok_or_else(bad)?;
    let n: usize = n.parse().map_err(|_| bad())?;
    if n == 0 || n > max {
        return Err(bad());
    }
    match kind {
        "lumped" => Ok(PlantKind::Lumped(n)),
        "distributed" => Ok(PlantKind::Distributed(n)),
        _ => Err(bad()),
    }
}

/// The `--plant` spelling of `p` (the inverse of [`parse_plant`]).
pub fn plant_spec(p: PlantKind) -> String {
    match p {
        PlantKind::Single => "single".into(),
        PlantKind::Lumped(n) => format!("lumped:{n}"),
        PlantKind::Distributed(k) => format!("distributed:{k}"),
    }
}

/// Parses `ramp:RATE` (rad/s) and `step:ANGLE` (rad).
pub fn parse_reference(s: &str) -> Result<Reference, String> {
    let bad = || format!("`{s}`: expected ramp:RATE (rad/s) or step:ANGLE (rad)");
    let (kind, v) = s.split_once(':').ok_or_else(bad)?;
    let v: f64 = v.parse().map_err(|_| bad())?;
    if !v.is_finite() {
        return Err(bad());
    }
    match kind {
        "ramp" => Ok(Reference::Ramp { rate: v }),
        "step" => Ok(Reference::Step { angle: v }),
        _ => Err(bad()),
    }
}

/// The plant's damping from the model file's `beam.damping` (a plant
/// built from a file is the arm the file describes): the per-mode ratios
/// as given; none where the file asks to estimate it.
pub fn apply_model_damping(cfg: &mut PlantConfig, m: &Model) {
    if let model_derive::Damping::Known(v) = &m.beam.damping
        && let Some(p) = simulator::DampingProfile::per_mode(v)
    {
        cfg.damping_profile = p;
    }
}

/// What to simulate (`flexid simulate`'s options, typed).
#[derive(Clone, Debug)]
pub struct Request {
    /// The plant the maneuver runs on.
    pub plant: PlantKind,
    /// Tip mass, kg (> 0).
    pub payload: f64,
    /// θm_ref (open loop) or θt_ref (closed loop).
    pub reference: Reference,
    /// Simulated time, s (ignored when `horizon` is set).
    pub duration: f64,
    /// Variance of white noise on Γc per sample, (N m)².
    pub noise_var: f64,
    /// Noise seed.
    pub seed: u64,
    /// Encoder step of θm, rad.
    pub encoder_step: Option<f64>,
    /// ζ of every plant mode; `None`: the model's `beam.damping`.
    pub damping: Option<f64>,
    /// The estimator; `None`: the model file's.
    pub method: Option<Method>,
    /// The outer loop.
    pub outer: Loop,
    /// Run the estimator in f32 instead of f64.
    pub f32: bool,
    /// A sensor fault injected on Γc.
    pub fault: Option<Fault>,
    /// Run exactly this long and report the running estimate and the bound
    /// at the end (equal data for every estimator), s.
    pub horizon: Option<f64>,
    /// Keep every sample in [`Outcome::rows`].
    pub record: bool,
}

impl Request {
    /// An open-loop ramp of 1 rad/s for 2 s on the single-mass plant,
    /// noise-free: `flexid simulate`'s defaults.
    pub fn new(payload: f64) -> Self {
        Self {
            plant: PlantKind::Single,
            payload,
            reference: Reference::Ramp { rate: 1.0 },
            duration: 2.0,
            noise_var: 0.0,
            seed: 0,
            encoder_step: None,
            damping: None,
            method: None,
            outer: Loop::Open,
            f32: false,
            fault: None,
            horizon: None,
            record: false,
        }
    }
}

/// The closed loop's gains at the end of a run.
#[derive(Clone, Debug, Serialize)]
pub struct GainsReport {
    /// N m/rad.
    pub kp: f64,
    /// N m s/rad.
    pub kv: f64,
    /// "nominal" or "identified".
    pub source: Option<&'static str>,
    /// When the gains were switched, s.
    pub switched_at_s: Option<f64>,
}

/// `flexid simulate --json`: one maneuver's result. The field names are a
/// contract (scripts read them).
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// The model's name.
    pub model: String,
    /// The true tip mass, kg.
    pub payload_kg: f64,
    /// The converged estimate (or the last window mean), kg.
    pub estimate_kg: f64,
    /// 100 (estimate − payload)/payload.
    pub error_pct: f64,
    /// Whether the stopping rule fired.
    pub converged: bool,
    /// When it fired, s.
    pub time_s: Option<f64>,
    /// "generated" (the compiled-in code) or "interpreted".
    pub engine: &'static str,
    /// "f32" or "f64".
    pub float: &'static str,
    /// The plant, as `--plant` spells it.
    pub plant: String,
    /// The discretization of the estimator's paths.
    pub discretization: &'static str,
    /// The form of the estimator's paths.
    pub form: &'static str,
    /// open | pd | adaptive.
    #[serde(rename = "loop")]
    pub outer: &'static str,
    /// The injected fault, as `--fault` spells it.
    pub fault: Option<String>,
    /// Whether the controller entered its fault state.
    pub controller_fault: bool,
    /// When, s.
    pub controller_fault_at_s: Option<f64>,
    /// Closed loop: overshoot of θt, %.
    pub overshoot_pct: Option<f64>,
    /// Closed loop: the 2 % settling time of θt, s.
    pub settling_s: Option<f64>,
    /// Closed loop: the gains at the end.
    pub gains: Option<GainsReport>,
    /// Variance of the Γc noise, (N m)².
    pub noise_var: f64,
    /// The Cramér–Rao bound on the payload from the data used, kg (null when
    /// it is not finite).
    pub crlb_std_kg: Option<f64>,
    /// The same, % of the payload.
    pub crlb_std_pct: Option<f64>,
    /// The span of data the bound is taken over, s.
    pub crlb_data_s: f64,
    /// oe: its own standard deviation from the data alone, kg.
    pub estimated_std_kg: Option<f64>,
    /// ζ identified with the payload (`damping = "estimate"`).
    pub damping: Option<f64>,
    /// Its standard deviation.
    pub damping_std: Option<f64>,
    /// The fixed horizon, s.
    pub horizon_s: Option<f64>,
    /// The running estimate at the horizon, kg.
    pub horizon_estimate_kg: Option<f64>,
    /// Its error, %.
    pub horizon_error_pct: Option<f64>,
}

fn check_positive(name: &str, v: f64) -> Result<f64, String> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{name} must be a positive number, got {v}"))
    }
}

/// Checks `r` against `m` before anything is simulated: positive payload
/// and time, a run that fits in memory, a damping ratio in [0, 1), a
/// non-negative noise variance. The message names the option and the
/// allowed range.
pub fn check(m: &Model, r: &Request) -> Result<(), String> {
    check_positive("--payload", r.payload)?;
    let (name, duration) = match r.horizon {
        Some(h) => ("--horizon", h),
        None => ("--duration", r.duration),
    };
    check_positive(name, duration)?;
    let samples = duration / m.period;
    if samples > MAX_SAMPLES as f64 {
        return Err(format!(
            "{name} {duration} s is {samples:e} samples at T = {} s; at most {MAX_SAMPLES} samples ({} s) are simulated",
            m.period,
            MAX_SAMPLES as f64 * m.period
        ));
    }
    if !(r.noise_var.is_finite() && r.noise_var >= 0.0) {
        return Err(format!(
            "--noise-var must be a non-negative number, got {}",
            r.noise_var
        ));
    }
    if let Some(z) = r.damping
        && !(z.is_finite() && (0.0..1.0).contains(&z))
    {
        return Err(format!("--damping must be a ratio in [0, 1), got {z}"));
    }
    Ok(())
}

/// The scenario `r` describes on `m`'s arm.
pub fn scenario(m: &Model, r: &Request) -> Scenario {
    let mut cfg = PlantConfig::new(m.plant_beam(), r.payload, r.plant);
    match r.damping {
        Some(z) => cfg.modal_damping = z,
        None => apply_model_damping(&mut cfg, m),
    }
    if let Some(c) = &m.controller {
        cfg.motor_time_constant = c.motor_time_constant;
    }
    Scenario {
        plant: cfg,
        reference: r.reference,
        duration: r.horizon.unwrap_or(r.duration),
        measurement: Measurement {
            noise_variance: r.noise_var,
            seed: r.seed,
            encoder_step: r.encoder_step,
        },
        outer: r.outer,
        stop_at_convergence: false,
        fault: r.fault,
    }
}

/// Runs `r` on `m` ([`check`] first): the report and the run's outcome.
pub fn run(m: &Model, r: &Request) -> Result<(Report, Outcome), String> {
    check(m, r)?;
    let d = estimator_codegen::discretize_default(m).map_err(|e| e.to_string())?;
    let sc = scenario(m, r);
    let o = if r.f32 {
        crate::scenario::run::<f32>(&d, &sc, r.method, r.record)?
    } else {
        crate::scenario::run::<f64>(&d, &sc, r.method, r.record)?
    };
    let payload = r.payload;
    // The Cramér–Rao bound from the data the estimator used: up to the
    // stopping sample, or (fixed horizon, or no convergence) all of them.
    let upto = match (r.horizon, o.sample) {
        (None, Some(k)) => k,
        _ => o.samples.saturating_sub(1),
    };
    let crlb = crate::scenario::crlb_std_kg(&sc, m.period, &o, upto)?;
    // oe's own uncertainty from the data alone (no plant model): compare
    // with the bound.
    let effective = r
        .method
        .unwrap_or(crate::engine::config_for::<f64>(&d, None).method);
    let forgetting = m.estimator.bank_forgetting;
    let own_std = match (o.sample, effective) {
        (Some(k), Method::Oe) => {
            crate::scenario::oe_std_kg(o.at_stop.0, o.at_stop.1, k, forgetting)
        }
        _ => None,
    };
    // ζ identified with the payload (`damping = "estimate"`): its own
    // standard deviation from the profile cost's curvature.
    let damping_std = match (o.sample, o.damping.0.is_finite()) {
        (Some(k), true) => crate::scenario::oe_std_kg(o.at_stop.0, o.damping.1, k, forgetting),
        _ => None,
    };
    let finite = |v: f64| v.is_finite().then_some(v);
    let report = Report {
        model: m.name.clone(),
        payload_kg: payload,
        estimate_kg: o.estimate_kg,
        error_pct: 100.0 * (o.estimate_kg - payload) / payload,
        converged: o.converged,
        time_s: o.time_s,
        engine: o.engine,
        float: if r.f32 { "f32" } else { "f64" },
        plant: plant_spec(r.plant),
        discretization: d.method.as_str(),
        form: d.form.as_str(),
        outer: r.outer.as_str(),
        fault: r.fault.map(|f| f.spec()),
        controller_fault: o.fault_s.is_some(),
        controller_fault_at_s: o.fault_s,
        overshoot_pct: o.overshoot_pct,
        settling_s: o.settling_s,
        gains: o.gains.map(|(kp, kv)| GainsReport {
            kp,
            kv,
            source: o.gain_source,
            switched_at_s: o.switch_s,
        }),
        noise_var: r.noise_var,
        crlb_std_kg: finite(crlb),
        crlb_std_pct: finite(100.0 * crlb / payload),
        crlb_data_s: upto as f64 * m.period,
        estimated_std_kg: own_std,
        damping: finite(o.damping.0),
        damping_std,
        horizon_s: r.horizon,
        horizon_estimate_kg: r.horizon.map(|_| o.final_estimate_kg),
        horizon_error_pct: r
            .horizon
            .map(|_| 100.0 * (o.final_estimate_kg - payload) / payload),
    };
    Ok((report, o))
}
