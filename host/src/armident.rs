//! Identification on the family of arms: the estimator a new user gets
//! from a file that gives the beam and the sampling period only
//! ([`Arm::estimator_toml`]; every estimator setting derived from the
//! model), on a plant it was not derived from.
//!
//! Each case is one payload of the arm's table and one damping ratio the
//! file does not know ([`DAMPINGS`], ζ ∈ [0, 0.03]), open loop (the §4.1
//! ramp at [`RAMP_RATE`], [`RUN_PERIODS`] loaded first-mode periods long),
//! on the distributed beam ([`MODES`] modes), with white noise on Γc at
//! [`NOISE_SHARE`] of the noise-free run's peak |Γc| and the encoder
//! quantised in steps of [`ENCODER_STEP`] rad. A case reports its error,
//! its time to converge in loaded first-mode periods, the Cramér–Rao bound
//! of its data at the stopping sample ([`crate::scenario::crlb_std_kg`],
//! the plant's own sensitivities: ζ taken as known, so the bound is, if
//! anything, optimistic for an estimator that also estimates ζ; with
//! `gauge_offset = "estimate"` the bound of the offset unknown as well,
//! [`crate::scenario::crlb_std_kg_offset`]) and its estimator's fault
//! count.
//!
//! `flexid reproduce --tables arms` reports the summary per arm and over
//! the family; `cargo run --release -p flexid-host --example
//! family_identification` prints every case.

use crate::family::Arm;
use crate::scenario::{Loop, Scenario, crlb_std_kg, run};
use serde::Serialize;
use simulator::{Measurement, PlantConfig, PlantKind, Reference};

/// Modes of the distributed plant.
pub const MODES: usize = 5;
/// The plant's modal damping ratios, unknown to the file: both ends of
/// [0, 0.03] and a value between the default bank's grid points.
pub const DAMPINGS: [f64; 3] = [0.0, 0.013, 0.03];
/// The gauge noise's standard deviation as a share of the peak |Γc| of the
/// noise-free run (the lab arm's 1e-5 (N m)² is 1.4 % of its maneuver's).
pub const NOISE_SHARE: f64 = 0.015;
/// Encoder resolution, rad.
pub const ENCODER_STEP: f64 = 7e-5;
/// The ramp's rate, rad/s (§4.1's maneuver).
pub const RAMP_RATE: f64 = 1.0;
/// Run length in first-mode periods of the loaded arm.
pub const RUN_PERIODS: f64 = 6.0;
/// An estimate this far off, %, converged without a fault, is a wrong
/// estimate the user has no way to tell from a right one.
pub const WRONG_PCT: f64 = 10.0;

/// The plant the cases run on, beyond the file.
#[derive(Clone, Debug)]
pub struct Conditions {
    /// The modal damping ratios (one case per payload and ratio).
    pub dampings: Vec<f64>,
    /// The plant's EI over the file's (1: the file's beam).
    pub ei_factor: f64,
    /// Run the estimator in f32 (else f64).
    pub f32: bool,
    /// A gauge offset on every Γc reading, as a share of the noise-free
    /// run's peak |Γc| (0: none).
    pub offset_share: f64,
    /// `[sensors] gauge_offset` for the arm's file (None: the file does
    /// not give it, the default).
    pub gauge_offset: Option<model_derive::model::GaugeOffset>,
}

impl Default for Conditions {
    fn default() -> Self {
        Self {
            dampings: DAMPINGS.to_vec(),
            ei_factor: 1.0,
            f32: false,
            offset_share: 0.0,
            gauge_offset: None,
        }
    }
}

/// One identification run (the JSON field names are a contract).
#[derive(Clone, Debug, Serialize)]
pub struct Case {
    /// The plant's payload, kg.
    pub payload_kg: f64,
    /// The plant's modal damping ratio.
    pub damping: f64,
    /// The stopping rule fired.
    pub converged: bool,
    /// (estimate − payload)/payload, %: the converged estimate, or the
    /// running one at the end of the run.
    pub error_pct: f64,
    /// The time to converge in first-mode periods of the loaded arm.
    pub time_periods: Option<f64>,
    /// The Cramér–Rao bound on the payload from the data up to the
    /// stopping sample (the whole run without convergence), % of it.
    pub bound_pct: Option<f64>,
    /// The estimator's fault count (rejected samples, filter resets).
    pub faults: u32,
}

impl Case {
    /// Converged more than [`WRONG_PCT`] off with no fault reported.
    pub fn wrong_without_fault(&self) -> bool {
        self.converged && self.error_pct.abs() > WRONG_PCT && self.faults == 0
    }
}

/// The scenario of one case (`noise_variance` on Γc).
fn scenario(a: &Arm, payload: f64, damping: f64, ei_factor: f64, noise_variance: f64) -> Scenario {
    let beam = simulator::Beam {
        length: a.length,
        ei: a.youngs_modulus * a.second_moment * ei_factor,
        beam_mass: a.beam_mass,
    };
    let mut plant = PlantConfig::new(beam, payload, PlantKind::Distributed(MODES));
    plant.modal_damping = damping;
    plant.motor_time_constant = a.motor_time_constant;
    Scenario {
        plant,
        reference: Reference::Ramp { rate: RAMP_RATE },
        duration: RUN_PERIODS * 2.0 * std::f64::consts::PI / a.omega1_at(payload),
        measurement: Measurement {
            noise_variance,
            seed: a.seed * 7 + 1,
            encoder_step: Some(ENCODER_STEP),
        },
        outer: Loop::Open,
        stop_at_convergence: true,
        fault: None,
    }
}

/// The arm's cases: every payload of its table × `c.dampings`. An error
/// names the arm's file (its estimator did not build, or a run failed).
pub fn cases(a: &Arm, c: &Conditions) -> Result<Vec<Case>, String> {
    let file = format!("{}.toml", a.name());
    let mut text = a.estimator_toml();
    if let Some(g) = c.gauge_offset {
        text.push_str(&format!("\n[sensors]\ngauge_offset = \"{}\"\n", g.as_str()));
    }
    let model =
        model_derive::Model::from_str_named(&text, &file, &a.name()).map_err(|e| e.to_string())?;
    let d = estimator_codegen::discretize_default(&model).map_err(|e| e.to_string())?;
    let mut out = Vec::new();
    for &p in &a.payloads {
        let period = 2.0 * std::f64::consts::PI / a.omega1_at(p);
        for &z in &c.dampings {
            let clean = Scenario {
                stop_at_convergence: false,
                ..scenario(a, p, z, c.ei_factor, 0.0)
            };
            let clean = run::<f64>(&d, &clean, None, true)?;
            let peak = clean
                .rows
                .iter()
                .map(|r| r.gamma_c.abs())
                .fold(0.0, f64::max);
            let sigma = NOISE_SHARE * peak;
            let mut sc = scenario(a, p, z, c.ei_factor, sigma * sigma);
            if c.offset_share != 0.0 {
                sc.fault = Some(crate::scenario::Fault::Offset {
                    amplitude: c.offset_share * peak,
                });
            }
            let o = if c.f32 {
                run::<f32>(&d, &sc, None, false)?
            } else {
                run::<f64>(&d, &sc, None, false)?
            };
            let upto = o.sample.map_or(o.samples, |k| k + 1);
            // With the offset estimated, the bound of the same unknowns.
            let bound = if model.sensors.gauge_offset == model_derive::model::GaugeOffset::Estimate
            {
                crate::scenario::crlb_std_kg_offset(&sc, a.period, &o, upto)
            } else {
                crlb_std_kg(&sc, a.period, &o, upto)
            };
            let bound = bound.ok().filter(|b| b.is_finite()).map(|b| 100.0 * b / p);
            out.push(Case {
                payload_kg: p,
                damping: z,
                converged: o.converged,
                error_pct: 100.0 * (o.estimate_kg - p) / p,
                time_periods: o.time_s.map(|t| t / period),
                bound_pct: bound,
                faults: o.faults,
            });
        }
    }
    Ok(out)
}

/// What a set of cases shows (one arm's, or the family's; the JSON field
/// names are a contract).
#[derive(Clone, Debug, Default, Serialize)]
pub struct Summary {
    /// Cases run.
    pub cases: usize,
    /// Cases whose stopping rule fired.
    pub converged: usize,
    /// Converged within 1 % of the payload.
    pub within_1pct: usize,
    /// Converged with |error| ≤ 3 Cramér–Rao bounds.
    pub within_3_bounds: usize,
    /// Converged within 1.5 first-mode periods of the loaded arm.
    pub within_1_5_periods: usize,
    /// Cases whose estimator reported a fault.
    pub faulted: usize,
    /// Converged more than [`WRONG_PCT`] off without a fault.
    pub wrong_without_fault: usize,
    /// The largest |error| of the converged cases, % (None: none).
    pub worst_error_pct: Option<f64>,
    /// The median |error| of the converged cases, %.
    pub median_error_pct: Option<f64>,
    /// RMS error over RMS bound of the converged cases.
    pub rms_over_bound: Option<f64>,
    /// The median time to converge, first-mode periods.
    pub median_time_periods: Option<f64>,
    /// The longest time to converge, first-mode periods.
    pub worst_time_periods: Option<f64>,
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// The summary of `cases`.
pub fn summarise<'a>(cases: impl IntoIterator<Item = &'a Case>) -> Summary {
    let cases: Vec<&Case> = cases.into_iter().collect();
    let conv: Vec<&Case> = cases.iter().copied().filter(|c| c.converged).collect();
    let errs: Vec<f64> = conv.iter().map(|c| c.error_pct.abs()).collect();
    let times: Vec<f64> = conv.iter().filter_map(|c| c.time_periods).collect();
    let bounded: Vec<(f64, f64)> = conv
        .iter()
        .filter_map(|c| c.bound_pct.map(|b| (c.error_pct, b)))
        .collect();
    let rms_over_bound = (!bounded.is_empty()).then(|| {
        let e2: f64 = bounded.iter().map(|(e, _)| e * e).sum();
        let b2: f64 = bounded.iter().map(|(_, b)| b * b).sum();
        (e2 / b2).sqrt()
    });
    Summary {
        cases: cases.len(),
        converged: conv.len(),
        within_1pct: errs.iter().filter(|&&e| e <= 1.0).count(),
        within_3_bounds: conv
            .iter()
            .filter(|c| c.bound_pct.is_some_and(|b| c.error_pct.abs() <= 3.0 * b))
            .count(),
        within_1_5_periods: times.iter().filter(|&&t| t <= 1.5).count(),
        faulted: cases.iter().filter(|c| c.faults > 0).count(),
        wrong_without_fault: cases.iter().filter(|c| c.wrong_without_fault()).count(),
        worst_error_pct: errs.iter().copied().reduce(f64::max),
        median_error_pct: median(errs),
        rms_over_bound: rms_over_bound.filter(|v| v.is_finite()),
        median_time_periods: median(times.clone()),
        worst_time_periods: times.into_iter().reduce(f64::max),
    }
}

/// The family's identification goals (the share of cases): |error| ≤ 1 %
/// in ≥ 95 %, ≤ 3 bounds in ≥ 90 %, converged within 1.5 periods in
/// ≥ 95 %, and no wrong estimate without a fault. Returns the goals
/// missed, each with its measured share.
pub fn goals_missed(s: &Summary) -> Vec<String> {
    let share = |k: usize| k as f64 / s.cases.max(1) as f64;
    let mut missed = Vec::new();
    for (name, k, goal) in [
        ("|error| ≤ 1 %", s.within_1pct, 0.95),
        ("|error| ≤ 3 bounds", s.within_3_bounds, 0.90),
        ("converged within 1.5 periods", s.within_1_5_periods, 0.95),
    ] {
        if share(k) < goal {
            missed.push(format!(
                "{name}: {k}/{} = {:.1} % (goal ≥ {:.0} %)",
                s.cases,
                100.0 * share(k),
                100.0 * goal
            ));
        }
    }
    if s.wrong_without_fault > 0 {
        missed.push(format!(
            "{} estimates more than {WRONG_PCT} % off without a fault (goal 0)",
            s.wrong_without_fault
        ));
    }
    missed
}
