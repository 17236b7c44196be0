//! One simulated experiment: a plant from the simulator, the runtime's
//! estimator in the loop at the model's period, a reference, noise.

use crate::engine::{Sample as Real, estimator_for};
use estimator_codegen::Discretized;
use runtime::{Method, Status};
use simulator::{Measurement, PlantConfig, Reference, Sensor, Simulation};

/// The outer loop around the motor loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Loop {
    /// θm_ref is the reference itself (§4.1–4.3).
    Open,
}

/// A scenario.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// The plant.
    pub plant: PlantConfig,
    /// The reference.
    pub reference: Reference,
    /// How long to simulate, s.
    pub duration: f64,
    /// Noise on Γc and encoder quantisation.
    pub measurement: Measurement,
    /// The outer loop.
    pub outer: Loop,
    /// Stop as soon as the estimator converges (Monte Carlo).
    pub stop_at_convergence: bool,
}

/// One recorded sample.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct Row {
    /// t, s.
    pub t: f64,
    /// θm_ref, rad.
    pub theta_m_ref: f64,
    /// θm as measured, rad.
    pub theta_m: f64,
    /// θt (true), rad.
    pub theta_t: f64,
    /// Γc as measured, N m.
    pub gamma_c: f64,
    /// Ñ.
    pub n: f64,
    /// D̃.
    pub d: f64,
    /// Window mean minus correction, kg.
    pub estimate: f64,
    /// Window std, kg.
    pub std: f64,
}

/// What a run produced.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The converged estimate, or the last window mean, kg.
    pub estimate_kg: f64,
    /// Whether the stopping rule fired.
    pub converged: bool,
    /// When it fired, s.
    pub time_s: Option<f64>,
    /// "generated" or "interpreted".
    pub engine: &'static str,
    /// Samples, if recorded.
    pub rows: Vec<Row>,
}

/// Runs `scenario` with the estimator of `d` in type `T`.
pub fn run<T: Real>(
    d: &Discretized,
    sc: &Scenario,
    method: Option<Method>,
    record: bool,
) -> Result<Outcome, String> {
    let t = d.model.period;
    let mut sim = Simulation::new(&sc.plant, t).map_err(|e| e.to_string())?;
    let mut sensor = Sensor::try_new(&sc.measurement).map_err(|e| e.to_string())?;
    let mut est = estimator_for::<T>(d, method);
    let engine = est.filters().engine();
    let steps = (sc.duration / t).round() as usize;
    let mut rows = Vec::with_capacity(if record { steps + 1 } else { 0 });
    let mut last_mean = f64::NAN;
    for k in 0..=steps {
        let s = sim.sample();
        let (theta_m, gamma_c) = sensor.measure(&s);
        let step = est.update(T::from_f64(theta_m), T::from_f64(gamma_c));
        last_mean = step.estimate.to_f64();
        if record {
            rows.push(Row {
                t: s.t,
                theta_m_ref: s.theta_m_ref,
                theta_m,
                theta_t: s.theta_t,
                gamma_c,
                n: step.n.to_f64(),
                d: step.d.to_f64(),
                estimate: last_mean,
                std: step.std.to_f64(),
            });
        }
        if sc.stop_at_convergence && matches!(step.status, Status::Converged { .. }) {
            break;
        }
        let t_now = k as f64 * t;
        let (r0, r1) = match sc.outer {
            Loop::Open => (sc.reference.at(t_now), sc.reference.at(t_now + t)),
        };
        sim.advance(r0, r1);
    }
    let (estimate_kg, converged, time_s) = match est.status() {
        Status::Converged { sample, estimate } => {
            (estimate.to_f64(), true, Some(sample as f64 * t))
        }
        Status::Running => (last_mean, false, None),
    };
    Ok(Outcome {
        estimate_kg,
        converged,
        time_s,
        engine,
        rows,
    })
}
