//! One simulated experiment: a plant from the simulator, the runtime's
//! estimator in the loop at the model's period, a reference, noise.

use crate::engine::{Sample as Real, estimator_for};
use estimator_codegen::Discretized;
use runtime::{AdaptiveController, GainRow, GainSource, LoopConfig, Method, Observer, Status};
use simulator::{Measurement, PlantConfig, Reference, Sensor, Simulation};

/// The outer loop around the motor loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Loop {
    /// θm_ref is the reference itself (§4.1–4.3).
    Open,
    /// The PD outer loop on the nominal gains (Fig. 11); the estimator runs.
    Pd,
    /// The adaptive PD loop of Fig. 10: gains switched once identified.
    Adaptive,
}

impl Loop {
    /// Parses `open`, `pd`, `adaptive`.
    pub fn parse(s: &str) -> Option<Loop> {
        match s {
            "open" => Some(Loop::Open),
            "pd" => Some(Loop::Pd),
            "adaptive" => Some(Loop::Adaptive),
            _ => None,
        }
    }

    /// The `--loop` spelling (the inverse of [`Loop::parse`]).
    pub fn as_str(self) -> &'static str {
        match self {
            Loop::Open => "open",
            Loop::Pd => "pd",
            Loop::Adaptive => "adaptive",
        }
    }
}

/// A sensor fault injected on the measured Γc (`flexid simulate --fault`;
/// README.md, "What the estimator does with bad data").
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fault {
    /// One sample at time `t` gets `amplitude` (N m) added.
    Spike {
        /// s
        t: f64,
        /// N m
        amplitude: f64,
    },
    /// No data between `t0` and `t1`: the samples are NaN (a missing reading).
    Dropout {
        /// s
        t0: f64,
        /// s
        t1: f64,
    },
    /// From `t0` on the gauge repeats its last value.
    Stuck {
        /// s
        t0: f64,
    },
    /// Every reading has `amplitude` (N m) added: a strain-gauge bridge's
    /// offset (drift, an untared bridge).
    Offset {
        /// N m
        amplitude: f64,
    },
}

impl Fault {
    /// Parses `spike:T,AMPLITUDE`, `dropout:T0,T1`, `stuck:T0`,
    /// `offset:AMPLITUDE`.
    pub fn parse(s: &str) -> Result<Fault, String> {
        let bad = || {
            format!(
                "`{s}`: expected spike:T,AMPLITUDE | dropout:T0,T1 | stuck:T0 | offset:AMPLITUDE"
            )
        };
        let (kind, args) = s.split_once(':').ok_or_else(bad)?;
        let v: Vec<f64> = args
            .split(',')
            .map(|x| x.trim().parse::<f64>().map_err(|_| bad()))
            .collect::<Result<_, _>>()?;
        if v.iter().any(|x| !x.is_finite()) {
            return Err(bad());
        }
        match (kind, v.as_slice()) {
            ("spike", [t, a]) if *t >= 0.0 => Ok(Fault::Spike {
                t: *t,
                amplitude: *a,
            }),
            ("dropout", [t0, t1]) if *t0 >= 0.0 && t1 > t0 => {
                Ok(Fault::Dropout { t0: *t0, t1: *t1 })
            }
            ("stuck", [t0]) if *t0 >= 0.0 => Ok(Fault::Stuck { t0: *t0 }),
            ("offset", [a]) => Ok(Fault::Offset { amplitude: *a }),
            _ => Err(bad()),
        }
    }

    /// The `--fault` spelling (the inverse of [`Fault::parse`]).
    pub fn spec(self) -> String {
        match self {
            Fault::Spike { t, amplitude } => format!("spike:{t},{amplitude}"),
            Fault::Dropout { t0, t1 } => format!("dropout:{t0},{t1}"),
            Fault::Stuck { t0 } => format!("stuck:{t0}"),
            Fault::Offset { amplitude } => format!("offset:{amplitude}"),
        }
    }

    fn apply(&self, t: f64, period: f64, gamma_c: f64, held: &mut Option<f64>) -> f64 {
        match *self {
            Fault::Spike { t: ts, amplitude } => {
                if (t - ts).abs() < 0.5 * period {
                    gamma_c + amplitude
                } else {
                    gamma_c
                }
            }
            Fault::Dropout { t0, t1 } => {
                if t >= t0 && t < t1 {
                    f64::NAN
                } else {
                    gamma_c
                }
            }
            Fault::Stuck { t0 } => {
                if t >= t0 {
                    *held.get_or_insert(gamma_c)
                } else {
                    gamma_c
                }
            }
            Fault::Offset { amplitude } => gamma_c + amplitude,
        }
    }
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
    /// An optional sensor fault on Γc.
    pub fault: Option<Fault>,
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
    /// `Step::n`: Ñ (ratio, lsq, iv) or the bank's cost J (oe); see
    /// `runtime::Step::statistics`. CSV column `n_tilde` or `cost`.
    pub n: f64,
    /// `Step::d`: D̃ (ratio, lsq, iv) or the information Σŝ² (oe). CSV
    /// column `d_tilde` or `information`.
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
    /// Closed loop: overshoot of θt over the step, % (None in open loop).
    pub overshoot_pct: Option<f64>,
    /// Closed loop: last time θt was outside the 2 % band, s.
    pub settling_s: Option<f64>,
    /// Closed loop: the gains in use at the end (Kp, Kv).
    pub gains: Option<(f64, f64)>,
    /// Closed loop: "nominal" or "identified".
    pub gain_source: Option<&'static str>,
    /// Closed loop: the time the gains were switched, s.
    pub switch_s: Option<f64>,
    /// Closed loop: the time the controller entered its fault state, s.
    pub fault_s: Option<f64>,
    /// The estimator's running estimate after the last sample, kg (what a
    /// fixed-horizon comparison reads, converged or not).
    pub final_estimate_kg: f64,
    /// The 0-based sample at which the rule fired.
    pub sample: Option<usize>,
    /// Samples processed (the last one is `samples − 1`).
    pub samples: usize,
    /// The motor inputs (θm_ref(t_k), θm_ref(t_{k+1})) of every interval
    /// simulated, for re-running the plant (the Cramér–Rao bound); with a
    /// computational delay, (u(k−1), u(k)) of [`simulator::Simulation::with_delay`].
    pub inputs: Vec<(f64, f64)>,
    /// The closed loop's computational delay, s (`None`: open loop, or none).
    pub delay: Option<f64>,
    /// `Step::n` and `Step::d` at the stopping sample (oe: the cost J and
    /// the information Σŝ² there), NaN without convergence.
    pub at_stop: (f64, f64),
    /// `Step::damping` and `Step::damping_information` at the stopping
    /// sample (or after the last one without convergence): ζ identified
    /// with the payload, NaN where the model gives it.
    pub damping: (f64, f64),
    /// The estimator's fault count at the end ([`Estimator::faults`]:
    /// rejected samples and filter resets; 0 on clean data).
    ///
    /// [`Estimator::faults`]: runtime::Estimator::faults
    pub faults: u32,
}

/// The columns of a run's CSV (`flexid simulate --csv`): Ñ and D̃ (Eqs.
/// 36–37) for ratio, lsq and iv; for oe (`oe`) the same two slots hold the
/// bank's cost J and its information Σŝ², and are named so.
pub fn run_csv_header(oe: bool) -> [&'static str; 9] {
    let (n, d) = if oe {
        ("cost", "information")
    } else {
        ("n_tilde", "d_tilde")
    };
    [
        "t",
        "theta_m_ref",
        "theta_m",
        "theta_t",
        "gamma_c",
        n,
        d,
        "estimate",
        "window_std",
    ]
}

impl Outcome {
    /// Writes the recorded samples (`record` on) as CSV with
    /// [`run_csv_header`]; `oe`: the run's estimator was the bank.
    pub fn write_csv(&self, path: &std::path::Path, oe: bool) -> Result<(), String> {
        crate::csvout::write_csv(
            path,
            &run_csv_header(oe),
            self.rows.iter().map(|r| {
                vec![
                    r.t,
                    r.theta_m_ref,
                    r.theta_m,
                    r.theta_t,
                    r.gamma_c,
                    r.n,
                    r.d,
                    r.estimate,
                    r.std,
                ]
            }),
        )
    }
}

/// The output-error estimator's own standard deviation of its estimate, kg:
/// √(σ̂²/Σŝ²) with σ̂² = J/N_eff, N_eff = Σ_{j ≤ k} λʲ the forgetting
/// window's weight after k + 1 samples (restarts after faults ignored): the
/// Cramér–Rao bound with the model's own sensitivities and the residual as
/// the noise level, from the data alone.
pub fn oe_std_kg(cost: f64, information: f64, sample: usize, forgetting: f64) -> Option<f64> {
    let n_eff = if forgetting < 1.0 {
        (1.0 - forgetting.powi(sample as i32 + 1)) / (1.0 - forgetting)
    } else {
        sample as f64 + 1.0
    };
    let v = cost / n_eff / information;
    (v.is_finite() && v >= 0.0).then(|| v.sqrt())
}

/// The Cramér–Rao bound on the payload, kg, from the Γc samples 0..=`upto`
/// of a run of `sc` (noise variance `sc.measurement.noise_variance`), the
/// sensitivities along the motor inputs the run actually applied
/// ([`simulator::payload_sensitivity`]). 0 for noise-free data.
pub fn crlb_std_kg(sc: &Scenario, period: f64, o: &Outcome, upto: usize) -> Result<f64, String> {
    let upto = upto.min(o.inputs.len());
    let s = simulator::payload_sensitivity_delayed(&sc.plant, period, o.delay, &o.inputs[..upto])
        .map_err(|e| e.to_string())?;
    let fi = simulator::cumulative_fisher(&s, sc.measurement.noise_variance);
    Ok(fi.last().map_or(f64::INFINITY, |&i| simulator::crlb_std(i)))
}

/// [`crlb_std_kg`] with the gauges' offset an unknown constant besides the
/// payload (`[sensors] gauge_offset = "estimate"`): the offset profiled out
/// of the Fisher information, I = (Σŝ² − (Σŝ)²/N)/σ² (the sensitivity about
/// its mean: the part of it a constant cannot explain).
pub fn crlb_std_kg_offset(
    sc: &Scenario,
    period: f64,
    o: &Outcome,
    upto: usize,
) -> Result<f64, String> {
    let upto = upto.min(o.inputs.len());
    let s = simulator::payload_sensitivity_delayed(&sc.plant, period, o.delay, &o.inputs[..upto])
        .map_err(|e| e.to_string())?;
    let n = s.len() as f64;
    let (sum, sq) = s.iter().fold((0.0, 0.0), |(a, b), v| (a + v, b + v * v));
    let centred = if n > 0.0 { sq - sum * sum / n } else { 0.0 };
    let var = sc.measurement.noise_variance;
    let fisher = if var > 0.0 {
        centred / var
    } else if centred > 0.0 {
        f64::INFINITY
    } else {
        0.0
    };
    Ok(simulator::crlb_std(fisher))
}

/// The longest run [`run`] simulates, in samples (its records and inputs
/// are kept in memory: about 90 B per sample).
pub const MAX_SAMPLES: usize = 2_000_000;

/// Runs `scenario` with the estimator of `d` in type `T`.
pub fn run<T: Real>(
    d: &Discretized,
    sc: &Scenario,
    method: Option<Method>,
    record: bool,
) -> Result<Outcome, String> {
    crate::engine::check_method(d, method)?;
    let t = d.model.period;
    // A closed loop's output reaches the motor loop `computation_delay`
    // after the sample it was computed from.
    let delay = match sc.outer {
        Loop::Open => None,
        Loop::Pd | Loop::Adaptive => computation_delay(d),
    };
    let mut sim = match delay {
        Some(tau) => Simulation::with_delay(&sc.plant, t, tau),
        None => Simulation::new(&sc.plant, t),
    }
    .map_err(|e| e.to_string())?;
    let mut sensor = Sensor::try_new(&sc.measurement).map_err(|e| e.to_string())?;
    let est = estimator_for::<T>(d, method);
    let engine = est.filters().engine();
    // The loop's table, nominal row and constants (the controller holds
    // references to them).
    let host = match sc.outer {
        Loop::Open => None,
        Loop::Pd | Loop::Adaptive => {
            let Some(cd) = d.controller().map_err(|e| e.to_string())? else {
                return Err(format!(
                    "{}: a closed loop needs the model's [controller] section (the PD gain table)",
                    d.model.file
                ));
            };
            Some(host_loop::<T>(d, cd))
        }
    };
    let mut controller = host.as_ref().map(|(rows, nominal, cfg)| {
        HostController::new(
            est.clone(),
            rows.as_slice(),
            nominal,
            cfg,
            sc.outer == Loop::Adaptive,
        )
    });
    let mut est = est;
    let steps = sc.duration / t;
    if !(steps.is_finite() && steps >= 0.0 && steps <= MAX_SAMPLES as f64) {
        return Err(format!(
            "a run of {} s is {steps:e} samples at T = {t} s; at most {MAX_SAMPLES} samples are simulated",
            sc.duration
        ));
    }
    let steps = steps.round() as usize;
    let mut rows = Vec::with_capacity(if record { steps + 1 } else { 0 });
    let mut last = f64::NAN;
    let mut status = Status::Running;
    let target = match sc.reference {
        Reference::Step { angle } => angle,
        Reference::Ramp { .. } => f64::NAN,
    };
    let mut peak = f64::NEG_INFINITY;
    let mut last_outside: Option<f64> = Some(0.0);
    let mut switch_s = None;
    let mut fault_s = None;
    let mut held = None;
    let mut inputs = Vec::with_capacity(steps);
    let mut at_stop = (f64::NAN, f64::NAN);
    let mut damping = (f64::NAN, 0.0);
    let mut samples = 0usize;
    // The output still acting over a delay (the plant starts at rest on 0).
    let mut u_prev = 0.0;
    for k in 0..=steps {
        samples = k + 1;
        let s = sim.sample();
        let (theta_m, gamma_c) = sensor.measure(&s);
        let t_now = k as f64 * t;
        let gamma_c = match &sc.fault {
            Some(f) => f.apply(t_now, t, gamma_c, &mut held),
            None => gamma_c,
        };
        let (step, u) = match controller.as_mut() {
            None => {
                let step = est.update(T::from_f64(theta_m), T::from_f64(gamma_c));
                (step, None)
            }
            Some(ctl) => {
                let r = T::from_f64(sc.reference.at(t_now));
                let out = ctl.update(r, T::from_f64(theta_m), T::from_f64(gamma_c));
                if switch_s.is_none() && matches!(out.source, GainSource::Identified { .. }) {
                    switch_s = Some(t_now);
                }
                if fault_s.is_none() && matches!(out.source, GainSource::Fault { .. }) {
                    fault_s = Some(t_now);
                }
                (out.step, Some(out.theta_m_ref.to_f64()))
            }
        };
        last = step.estimate.to_f64();
        if matches!(status, Status::Running) {
            damping = (step.damping.to_f64(), step.damping_information.to_f64());
            if matches!(step.status, Status::Converged { .. }) {
                at_stop = (step.n.to_f64(), step.d.to_f64());
            }
        }
        status = step.status;
        if target.is_finite() && target != 0.0 {
            let y = s.theta_t / target;
            peak = peak.max(y);
            if (y - 1.0).abs() > 0.02 {
                last_outside = Some(t_now);
            }
        }
        if record {
            rows.push(Row {
                t: s.t,
                theta_m_ref: s.theta_m_ref,
                theta_m,
                theta_t: s.theta_t,
                gamma_c,
                n: step.n.to_f64(),
                d: step.d.to_f64(),
                estimate: last,
                std: step.std.to_f64(),
            });
        }
        if sc.stop_at_convergence && matches!(status, Status::Converged { .. }) {
            break;
        }
        if k == steps {
            break;
        }
        let (u0, u1) = match (u, delay) {
            (None, _) => (sc.reference.at(t_now), sc.reference.at(t_now + t)),
            (Some(u), None) => (u, u),
            (Some(u), Some(_)) => (std::mem::replace(&mut u_prev, u), u),
        };
        inputs.push((u0, u1));
        sim.advance(u0, u1);
    }
    let (estimate_kg, converged, time_s, sample) = match status {
        Status::Converged { sample, estimate } => (
            estimate.to_f64(),
            true,
            Some(sample as f64 * t),
            Some(sample as usize),
        ),
        Status::Running => (last, false, None, None),
    };
    let closed = controller.is_some();
    let (gains, gain_source) = match controller.as_ref().map(|c| c.gains()) {
        Some((g, src)) => (
            Some((g.kp.to_f64(), g.kv.to_f64())),
            Some(match src {
                GainSource::Nominal => "nominal",
                GainSource::Identified { .. } => "identified",
                GainSource::Fault { .. } => "fault",
            }),
        ),
        None => (None, None),
    };
    let settled = closed && target.is_finite() && target != 0.0;
    let faults = match controller.as_ref() {
        Some(c) => c.estimator().faults(),
        None => est.faults(),
    };
    Ok(Outcome {
        estimate_kg,
        converged,
        time_s,
        engine,
        rows,
        overshoot_pct: settled.then(|| (100.0 * (peak - 1.0)).max(0.0)),
        settling_s: if settled {
            last_outside.filter(|&v| v < steps as f64 * t)
        } else {
            None
        },
        gains,
        gain_source,
        switch_s,
        fault_s,
        final_estimate_kg: last,
        sample,
        samples,
        inputs,
        delay,
        at_stop,
        damping,
        faults,
    })
}

/// The closed loop's computational delay of `d`'s `[controller]` (`None`
/// when it is 0 or there is no controller): how long after a sample its
/// output reaches the motor loop.
pub fn computation_delay(d: &Discretized) -> Option<f64> {
    d.model
        .controller
        .as_ref()
        .map(|c| c.computation_delay)
        .filter(|&tau| tau > 0.0)
}

/// The host's adaptive controller: room for the exact handover of every row
/// it runs (firmware sizes it to its model's loop).
pub type HostController<'a, T, F, B, G, C> =
    AdaptiveController<'a, T, F, B, G, C, { runtime::gains::HANDOVER_ROWS }>;

/// The runtime's outer-loop data from the build-time design: the rows of
/// `cd` and `estimator_codegen::constants::loop_values`, the numbers the
/// generated `GAINS`, `NOMINAL` and `LOOP` hold, rounded to `T` as their
/// literals are.
pub fn host_loop<T: runtime::real::Real>(
    d: &Discretized,
    cd: &estimator_codegen::controller::ControllerDesign,
) -> (Vec<GainRow<T>>, GainRow<T>, LoopConfig<T>) {
    let row = |r: &estimator_codegen::controller::RowDesign| GainRow {
        payload: T::from_f64(r.payload),
        kp: T::from_f64(r.gains.kp),
        kv: T::from_f64(r.gains.kv),
        observer: match &r.observer {
            Some(o) => Observer {
                phi: o.phi.map(|row| row.map(T::from_f64)),
                gamma: o.gamma.map(T::from_f64),
                gain: o.gain.map(|g| g.map(T::from_f64)),
                feedback: o.feedback.map(T::from_f64),
            },
            None => Observer::ZERO,
        },
    };
    let v = estimator_codegen::constants::loop_values(d, cd);
    let cfg = LoopConfig {
        stiffness: T::from_f64(v.stiffness),
        inv_period: T::from_f64(v.inv_period),
        derivative_gain: T::from_f64(v.derivative_gain),
        offset_decay: T::from_f64(v.offset_decay),
        structure: match v.structure {
            model_derive::Structure::Observer | model_derive::Structure::Modal => {
                runtime::Structure::Observer
            }
            model_derive::Structure::Paper => runtime::Structure::Paper,
        },
        prefilter_phi: v.prefilter_phi.map(|r| r.map(T::from_f64)),
        prefilter_gamma: v.prefilter_gamma.map(T::from_f64),
        fault_samples: v.fault_samples,
        exact_handover: v.exact_handover,
    };
    (cd.rows.iter().map(row).collect(), row(&cd.nominal), cfg)
}
