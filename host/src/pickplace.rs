//! Pick and place: a schedule of moves whose payload changes between them,
//! re-identified on every move (`flexid simulate --schedule`, `flexid
//! reproduce --tables pp`).
//!
//! A schedule is a CSV of rows `t,theta_t_ref,payload_kg`: from `t` on the
//! tip reference is `theta_t_ref` (a step, as §4.4's), and the payload
//! becomes `payload_kg` (empty: unchanged) with the arm's state continuous
//! (`simulator::Simulation::set_payload`). A row whose reference differs
//! from the one before starts a move. With [`Rearm::Caller`] the
//! controller is told at every payload change
//! (`AdaptiveController::rearm`, what firmware does at a grasp); with
//! [`Rearm::Detection`] only the model's change detection
//! (`runtime::change`) can find it.

use crate::engine::{Sample as Real, estimator_for};
use crate::scenario::host_loop;
use estimator_codegen::Discretized;
use runtime::{GainSource, Identification, Status};
use simulator::{Measurement, PlantConfig, Sensor, Simulation};

/// One schedule row.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ScheduleRow {
    /// From this time on, s.
    pub t: f64,
    /// The tip reference, rad.
    pub theta_t_ref: f64,
    /// The payload from `t` on, kg (`None`: unchanged).
    pub payload_kg: Option<f64>,
}

/// Parses a schedule CSV (header `t,theta_t_ref,payload_kg`, `#` comments,
/// times ascending, the first row's payload given); `source` names the
/// file in errors.
pub fn parse_schedule(text: &str, source: &str) -> Result<Vec<ScheduleRow>, String> {
    let mut rows: Vec<ScheduleRow> = Vec::new();
    let mut header = false;
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let at = |what: String| format!("{source}:{}: {what}", i + 1);
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if !header {
            if f != ["t", "theta_t_ref", "payload_kg"] {
                return Err(at(format!(
                    "expected the header `t,theta_t_ref,payload_kg`, got `{line}`"
                )));
            }
            header = true;
            continue;
        }
        if f.len() != 3 {
            return Err(at(format!(
                "expected 3 fields t,theta_t_ref,payload_kg, got {}",
                f.len()
            )));
        }
        let num = |name: &str, s: &str| -> Result<f64, String> {
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| at(format!("`{name}` = `{s}` is not a finite number")))
        };
        let t = num("t", f[0])?;
        let theta = num("theta_t_ref", f[1])?;
        let payload = if f[2].is_empty() {
            None
        } else {
            let p = num("payload_kg", f[2])?;
            if p <= 0.0 {
                return Err(at(format!("`payload_kg` = {p} must be positive, kg")));
            }
            Some(p)
        };
        if t < 0.0 {
            return Err(at(format!("`t` = {t} is negative")));
        }
        if let Some(prev) = rows.last()
            && t <= prev.t
        {
            return Err(at(format!(
                "`t` = {t} does not follow the previous row's {} (times must ascend)",
                prev.t
            )));
        }
        if rows.is_empty() && payload.is_none() {
            return Err(at(
                "the first row must give `payload_kg` (the payload at its time)".into(),
            ));
        }
        rows.push(ScheduleRow {
            t,
            theta_t_ref: theta,
            payload_kg: payload,
        });
    }
    if rows.is_empty() {
        return Err(format!(
            "{source}: no schedule rows (header `t,theta_t_ref,payload_kg`)"
        ));
    }
    Ok(rows)
}

/// Who tells the controller that the payload changed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rearm {
    /// The caller rearms at every payload change (`--rearm-on-change`).
    Caller,
    /// Only the change detection (the model's, forced on).
    Detection,
}

/// One move's result (the `moves` array of `flexid simulate --json`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Move {
    /// The move's start, s.
    pub start_s: f64,
    /// The payload the move starts with, kg. A payload that changes later
    /// without a new reference (a grasp or a release at rest, before the
    /// next move) belongs to the next move: from that sample on, this
    /// move's identification fields (`estimate_kg`, `error_pct`,
    /// `identified_at_s`, `rearm`, `switch_bump_rad`) stay as they were,
    /// and an identification or a rearm that follows is the next move's.
    pub payload_kg: f64,
    /// The payload the gains use at the move's end, kg (None: nominal).
    pub estimate_kg: Option<f64>,
    /// 100 (estimate − payload)/payload.
    pub error_pct: Option<f64>,
    /// When an identification converged during the move, s (absolute).
    pub identified_at_s: Option<f64>,
    /// Overshoot of θt beyond the move's target, % of the move.
    pub overshoot_pct: f64,
    /// Last time θt was outside 2 % of the move around the target, s
    /// after the start (None: not settled before the next move).
    pub settling_s: Option<f64>,
    /// Why an identification started during the move: "caller",
    /// "detected" or None.
    pub rearm: Option<&'static str>,
    /// When it started, s (absolute).
    pub rearm_at_s: Option<f64>,
    /// The largest |second difference| of θm_ref at a gain switch during
    /// the move, rad (a bump shows here; None: no switch).
    pub switch_bump_rad: Option<f64>,
}

/// One recorded sample of a schedule run.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PickRow {
    /// s
    pub t: f64,
    /// rad
    pub theta_t_ref: f64,
    /// rad
    pub theta_m_ref: f64,
    /// rad (true)
    pub theta_t: f64,
    /// θm as measured, rad
    pub theta_m: f64,
    /// Γc as measured, N m
    pub gamma_c: f64,
    /// whether the estimator accepted the sample
    pub accepted: bool,
    /// kg, the true payload
    pub payload: f64,
    /// kg, the payload the gains use (NaN: nominal)
    pub gains_payload: f64,
    /// kg, the estimator's running estimate
    pub estimate: f64,
    /// the change detection's statistic
    pub change: f64,
    /// its Δ̂, kg
    pub change_delta: f64,
    /// The estimator's `Step::d` (oe: the information Σŝ², (N m/kg)²).
    pub information: f64,
}

/// A schedule run.
#[derive(Clone, Debug)]
pub struct PickOutcome {
    /// Per move.
    pub moves: Vec<Move>,
    /// Every change declared by the detection, s.
    pub detections_s: Vec<f64>,
    /// The largest |second difference| of θm_ref away from gain switches
    /// and reference steps, rad (the scale a bump is judged against).
    pub motion_second_difference_rad: f64,
    /// When the controller entered its fault state, s (None: never).
    pub fault_s: Option<f64>,
    /// Γc samples the estimator rejected (spikes, jumps).
    pub rejected: usize,
    /// Recorded samples (when asked).
    pub rows: Vec<PickRow>,
    /// "generated" or "interpreted".
    pub engine: &'static str,
}

/// Runs `schedule` for `duration` s on `plant` (its payload is replaced by
/// the first row's) with the adaptive loop of `d`.
pub fn run<T: Real>(
    d: &Discretized,
    plant: &PlantConfig,
    schedule: &[ScheduleRow],
    duration: f64,
    measurement: &Measurement,
    rearm: Rearm,
    record: bool,
) -> Result<PickOutcome, String> {
    let first = schedule
        .first()
        .ok_or_else(|| "an empty schedule".to_string())?;
    let t = d.model.period;
    let mut plant = *plant;
    plant.payload = first.payload_kg.unwrap_or(plant.payload);
    let delay = crate::scenario::computation_delay(d);
    let mut sim = match delay {
        Some(tau) => Simulation::with_delay(&plant, t, tau),
        None => Simulation::new(&plant, t),
    }
    .map_err(|e| e.to_string())?;
    // The output still acting over the computational delay.
    let mut u_prev = 0.0;
    let mut sensor = Sensor::try_new(&measurement.clone()).map_err(|e| e.to_string())?;
    let mut model = d.clone();
    if rearm == Rearm::Detection && !model.model.estimator.change_detection {
        model.model.estimator.change_detection = true;
    }
    let est = estimator_for::<T>(&model, None);
    let engine = est.filters().engine();
    let cd = d.controller().map_err(|e| e.to_string())?.ok_or_else(|| {
        format!(
            "{}: a pick-and-place schedule needs the model's [controller] section",
            d.model.file
        )
    })?;
    let (rows, nominal, cfg) = host_loop::<T>(d, cd);
    let mut ctl = crate::scenario::HostController::new(est, rows, &nominal, &cfg, true);
    let steps = duration / t;
    if !(steps.is_finite() && steps >= 0.0 && steps <= crate::scenario::MAX_SAMPLES as f64) {
        return Err(format!(
            "a schedule of {duration} s is {steps:e} samples at T = {t} s; at most {} are simulated",
            crate::scenario::MAX_SAMPLES
        ));
    }
    let steps = steps.round() as usize;
    let mut next_row = 0usize;
    let mut reference = 0.0f64;
    let mut payload = plant.payload;
    let mut moves: Vec<Move> = Vec::new();
    let mut move_from = 0.0f64;
    let mut peak = f64::NEG_INFINITY;
    let mut last_outside: Option<f64> = None;
    let mut out_rows = Vec::new();
    let mut detections = Vec::new();
    let mut u_hist = [f64::NAN; 2];
    let mut motion_d2: f64 = 0.0;
    let mut last_step_k: Option<usize> = None;
    let mut prev_status_conv = false;
    let mut prev_source_sample: Option<u32> = None;
    let mut fault_s = None;
    let mut rejected = 0usize;
    // The payload changed at rest since the current move started: its
    // identification is the next move's (see `Move::payload_kg`).
    let mut at_rest_change = false;
    let mut pending_rearm: Option<(&'static str, f64)> = None;
    let mut pending_identified: Option<f64> = None;
    let close = |m: &mut Move, peak: f64, last_outside: Option<f64>, end: f64| {
        m.overshoot_pct = (100.0 * (peak - 1.0)).max(0.0);
        m.settling_s = match last_outside {
            None => Some(0.0),
            Some(v) if v + 0.5 * t < end => Some(v - m.start_s),
            Some(_) => None,
        };
    };
    for k in 0..=steps {
        let t_now = k as f64 * t;
        let mut changed = false;
        while next_row < schedule.len() && schedule[next_row].t <= t_now + 0.5 * t {
            let row = schedule[next_row];
            if let Some(p) = row.payload_kg
                && p != payload
            {
                sim.set_payload(p)
                    .map_err(|e| format!("schedule row at t = {} s: {e}", row.t))?;
                payload = p;
                changed = true;
            }
            if row.theta_t_ref != reference || moves.is_empty() {
                if let Some(m) = moves.last_mut() {
                    close(m, peak, last_outside, t_now);
                }
                move_from = reference;
                reference = row.theta_t_ref;
                peak = f64::NEG_INFINITY;
                last_outside = None;
                last_step_k = Some(k);
                let (rearm_why, rearm_at) = pending_rearm.take().unzip();
                moves.push(Move {
                    start_s: t_now,
                    payload_kg: payload,
                    estimate_kg: None,
                    error_pct: None,
                    identified_at_s: pending_identified.take(),
                    overshoot_pct: 0.0,
                    settling_s: None,
                    rearm: rearm_why,
                    rearm_at_s: rearm_at,
                    switch_bump_rad: None,
                });
                at_rest_change = false;
            } else if changed && !moves.is_empty() {
                // A payload change without a new reference: the next move's.
                at_rest_change = true;
            }
            next_row += 1;
        }
        if changed && rearm == Rearm::Caller {
            ctl.rearm();
        }
        let s = sim.sample();
        let (theta_m, gamma_c) = sensor.measure(&s);
        let out = ctl.update(
            T::from_f64(reference),
            T::from_f64(theta_m),
            T::from_f64(gamma_c),
        );
        let u = out.theta_m_ref.to_f64();
        let step = out.step;
        if fault_s.is_none() && matches!(out.source, GainSource::Fault { .. }) {
            fault_s = Some(t_now);
        }
        if !step.accepted {
            rejected += 1;
        }
        let conv = matches!(step.status, Status::Converged { .. });
        let mv = moves.last_mut();
        if let Some(m) = mv {
            if let Some(why) = step.rearm {
                if why == Identification::ChangeDetected {
                    detections.push(t_now);
                }
                if at_rest_change {
                    pending_rearm.get_or_insert((why.as_str(), t_now));
                } else if m.rearm.is_none() {
                    m.rearm = Some(why.as_str());
                    m.rearm_at_s = Some(t_now);
                }
            }
            if conv && !prev_status_conv {
                if at_rest_change {
                    pending_identified.get_or_insert(t_now);
                } else if m.identified_at_s.is_none() {
                    m.identified_at_s = Some(t_now);
                }
            }
            let d2 = (u - 2.0 * u_hist[0] + u_hist[1]).abs();
            let mut switched = false;
            if let GainSource::Identified {
                payload: p, sample, ..
            } = out.source
            {
                let new_switch = prev_source_sample != Some(sample);
                if new_switch {
                    switched = true;
                    prev_source_sample = Some(sample);
                }
                if !at_rest_change {
                    m.estimate_kg = Some(p.to_f64());
                    m.error_pct = Some(100.0 * (p.to_f64() - m.payload_kg) / m.payload_kg);
                    if new_switch && d2.is_finite() {
                        m.switch_bump_rad = Some(m.switch_bump_rad.unwrap_or(0.0).max(d2));
                    }
                }
            }
            let near_step = last_step_k.is_some_and(|ks| k < ks + 3);
            if !switched && !near_step && d2.is_finite() {
                motion_d2 = motion_d2.max(d2);
            }
            let amp = reference - move_from;
            if amp != 0.0 {
                let y = (s.theta_t - move_from) / amp;
                peak = peak.max(y);
                if (y - 1.0).abs() > 0.02 {
                    last_outside = Some(t_now);
                }
            }
        }
        prev_status_conv = conv;
        u_hist = [u, u_hist[0]];
        if record {
            out_rows.push(PickRow {
                t: t_now,
                theta_t_ref: reference,
                theta_m_ref: u,
                theta_t: s.theta_t,
                theta_m,
                gamma_c,
                accepted: step.accepted,
                payload,
                gains_payload: match out.source {
                    GainSource::Identified { payload, .. } => payload.to_f64(),
                    _ => f64::NAN,
                },
                estimate: step.estimate.to_f64(),
                change: step.change.to_f64(),
                change_delta: step.change_delta.to_f64(),
                information: step.d.to_f64(),
            });
        }
        if k == steps {
            break;
        }
        match delay {
            Some(_) => sim.advance(std::mem::replace(&mut u_prev, u), u),
            None => sim.advance(u, u),
        }
    }
    let end = steps as f64 * t;
    if let Some(m) = moves.last_mut() {
        close(m, peak, last_outside, end + t);
    }
    Ok(PickOutcome {
        moves,
        detections_s: detections,
        motion_second_difference_rad: motion_d2,
        fault_s,
        rejected,
        rows: out_rows,
        engine,
    })
}

/// `flexid simulate --schedule`: what to run.
#[derive(Clone, Debug)]
pub struct ScheduleRequest {
    /// The schedule's rows.
    pub schedule: Vec<ScheduleRow>,
    /// Where they came from (named in the report).
    pub source: String,
    /// The plant.
    pub plant: simulator::PlantKind,
    /// ζ of every plant mode; `None`: the model's `beam.damping`.
    pub damping: Option<f64>,
    /// Γc noise variance, (N m)².
    pub noise_var: f64,
    /// Noise seed.
    pub seed: u64,
    /// Encoder step, rad.
    pub encoder_step: Option<f64>,
    /// Simulated time, s; `None`: the last row's time plus two settling
    /// times of the model's controller.
    pub duration: Option<f64>,
    /// The caller rearms at every payload change (`--rearm-on-change`);
    /// otherwise only the change detection can find it (forced on).
    pub rearm_on_change: bool,
    /// f32 instead of f64.
    pub f32: bool,
    /// Keep every sample.
    pub record: bool,
}

/// `flexid simulate --schedule --json`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ScheduleReport {
    /// The model's name.
    pub model: String,
    /// The schedule file.
    pub schedule: String,
    /// "caller" (`--rearm-on-change`) or "detection".
    pub rearm_mode: &'static str,
    /// "generated" or "interpreted".
    pub engine: &'static str,
    /// The plant (`--plant` spelling).
    pub plant: String,
    /// Simulated time, s.
    pub duration_s: f64,
    /// Per move.
    pub moves: Vec<Move>,
    /// Every change the detection declared, s.
    pub detections_s: Vec<f64>,
    /// When the controller entered its fault state, s.
    pub fault_s: Option<f64>,
    /// Γc samples the estimator rejected.
    pub rejected_samples: usize,
    /// The largest θm_ref second difference away from switches and
    /// reference steps, rad (what `switch_bump_rad` is judged against).
    pub motion_second_difference_rad: f64,
}

/// Runs a schedule on the model's arm: the report and the outcome.
pub fn simulate(
    m: &model_derive::Model,
    r: &ScheduleRequest,
) -> Result<(ScheduleReport, PickOutcome), String> {
    let ctl = m.controller.as_ref().ok_or_else(|| {
        format!(
            "{}: a schedule runs the adaptive loop, which needs the model's [controller] section",
            m.file
        )
    })?;
    let first = r
        .schedule
        .first()
        .ok_or_else(|| format!("{}: no rows", r.source))?;
    let mut plant = PlantConfig::new(m.plant_beam(), first.payload_kg.unwrap_or(0.0), r.plant);
    match r.damping {
        Some(z) => plant.modal_damping = z,
        None => crate::simulate::apply_model_damping(&mut plant, m),
    }
    plant.motor_time_constant = ctl.motor_time_constant;
    let last = r.schedule.last().map_or(0.0, |row| row.t);
    let duration = r.duration.unwrap_or(last + 2.0 * ctl.settling_time);
    let meas = Measurement {
        noise_variance: r.noise_var,
        seed: r.seed,
        encoder_step: r.encoder_step,
    };
    let d = estimator_codegen::discretize_default(m).map_err(|e| e.to_string())?;
    let mode = if r.rearm_on_change {
        Rearm::Caller
    } else {
        Rearm::Detection
    };
    let o = if r.f32 {
        run::<f32>(&d, &plant, &r.schedule, duration, &meas, mode, r.record)?
    } else {
        run::<f64>(&d, &plant, &r.schedule, duration, &meas, mode, r.record)?
    };
    Ok((
        ScheduleReport {
            model: m.name.clone(),
            schedule: r.source.clone(),
            rearm_mode: if r.rearm_on_change {
                "caller"
            } else {
                "detection"
            },
            engine: o.engine,
            plant: crate::simulate::plant_spec(r.plant),
            duration_s: duration,
            moves: o.moves.clone(),
            detections_s: o.detections_s.clone(),
            fault_s: o.fault_s,
            rejected_samples: o.rejected,
            motion_second_difference_rad: o.motion_second_difference_rad,
        },
        o,
    ))
}

/// The columns of a schedule run's CSV (`--csv`).
pub const CSV_HEADER: [&str; 11] = [
    "t",
    "theta_t_ref",
    "theta_m_ref",
    "theta_m",
    "theta_t",
    "gamma_c",
    "payload_kg",
    "gains_payload_kg",
    "estimate",
    "change",
    "change_delta",
];

impl PickOutcome {
    /// Two panels of a recorded run, titled with `name`: the tip angle
    /// beside its reference, and the payload beside the estimate the gains
    /// use.
    pub fn panels(&self, name: &str) -> Vec<crate::figure::Panel> {
        use crate::figure::{Panel, Series};
        let t: Vec<f64> = self.rows.iter().map(|r| r.t).collect();
        let col = |f: fn(&PickRow) -> f64| self.rows.iter().map(f).collect::<Vec<f64>>();
        vec![
            Panel {
                title: format!("{name}: tip angle θt"),
                x_label: "t (s)".into(),
                y_label: "rad".into(),
                series: vec![
                    Series::new("θt_ref", t.clone(), col(|r| r.theta_t_ref)),
                    Series::new("θt", t.clone(), col(|r| r.theta_t)),
                ],
                hlines: vec![],
                y_range: None,
                log_y: false,
            },
            Panel {
                title: format!("{name}: payload and the gains' estimate"),
                x_label: "t (s)".into(),
                y_label: "kg".into(),
                series: vec![
                    Series::new("payload", t.clone(), col(|r| r.payload)),
                    Series::new("estimate in use", t, col(|r| r.gains_payload)),
                ],
                hlines: vec![],
                y_range: None,
                log_y: false,
            },
        ]
    }

    /// Writes the recorded samples as CSV with [`CSV_HEADER`].
    pub fn write_csv(&self, path: &std::path::Path) -> Result<(), String> {
        crate::csvout::write_csv(
            path,
            &CSV_HEADER,
            self.rows.iter().map(|r| {
                vec![
                    r.t,
                    r.theta_t_ref,
                    r.theta_m_ref,
                    r.theta_m,
                    r.theta_t,
                    r.gamma_c,
                    r.payload,
                    r.gains_payload,
                    r.estimate,
                    r.change,
                    r.change_delta,
                ]
            }),
        )
    }
}
