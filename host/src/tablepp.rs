//! `flexid reproduce --tables pp`: a pick-and-place cycle on the arm.
//!
//! 12 moves of 1 rad (alternately out and back) of [`MOVE_S`] each (the
//! design's settling time plus a 1 s dwell), the payload redrawn uniformly
//! from 20–200 g at each move's start (a grasp at the end of the dwell),
//! on a `distributed:5` plant with ζ = 0.01, noise 1e-5 (N m)² on Γc and
//! encoder steps of 7e-5 rad. Each cycle runs three times: the caller
//! rearming at every change, detection only, and detection only with the
//! payload held constant (every detection there is a false alarm).

use crate::figure::Figure;
use crate::pickplace::{Move, PickOutcome, Rearm, ScheduleRow, run};
use crate::reproduce::load;
use rayon::prelude::*;
use simulator::{Measurement, PlantConfig, PlantKind};

/// The model.
pub const MODEL: &str = "lab_arm_pick_place";
/// Cycles of the full table (`flexid reproduce --tables pp`).
pub const CYCLES: usize = 200;
/// Moves per cycle.
pub const MOVES: usize = 12;
/// One move and its dwell, s.
pub const MOVE_S: f64 = 2.0;
/// Payload range of the draws, kg.
pub const PAYLOADS: [f64; 2] = [0.02, 0.2];
/// The plant's modes, damping, noise and encoder step (as Table 8d).
pub const MODES: usize = 5;
/// ζ of the plant.
pub const DAMPING: f64 = 0.01;
/// Γc noise variance, (N m)².
pub const NOISE_VARIANCE: f64 = 1e-5;
/// Encoder step, rad.
pub const ENCODER_STEP: f64 = 7e-5;
/// Goals.
pub const GOAL_IDENTIFIED_S: f64 = 0.5;
/// |error| goal, %.
pub const GOAL_ERROR_PCT: f64 = 1.0;
/// Overshoot goal, %.
pub const GOAL_OVERSHOOT_PCT: f64 = 1.0;
/// Detection delay goal, s.
pub const GOAL_DETECTION_S: f64 = 0.3;

/// splitmix64: the payload draws of cycle `seed` (documented, so that
/// another implementation can redraw them).
fn splitmix(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// The schedule of cycle `seed` (`constant`: the first draw held).
pub fn cycle(seed: u64, constant: bool) -> Vec<ScheduleRow> {
    let mut st = seed;
    let mut first = None;
    (0..MOVES)
        .map(|i| {
            let u = splitmix(&mut st);
            let p = PAYLOADS[0] + (PAYLOADS[1] - PAYLOADS[0]) * u;
            let p = if constant { *first.get_or_insert(p) } else { p };
            ScheduleRow {
                t: i as f64 * MOVE_S,
                theta_t_ref: if i % 2 == 0 { 1.0 } else { 0.0 },
                payload_kg: Some(p),
            }
        })
        .collect()
}

fn plant(m: &model_derive::Model) -> PlantConfig {
    let mut p = PlantConfig::new(m.plant_beam(), 0.06, PlantKind::Distributed(MODES));
    p.modal_damping = DAMPING;
    if let Some(c) = &m.controller {
        p.motor_time_constant = c.motor_time_constant;
    }
    p
}

fn measurement(seed: u64) -> Measurement {
    Measurement {
        noise_variance: NOISE_VARIANCE,
        seed,
        encoder_step: Some(ENCODER_STEP),
    }
}

/// One run of cycle `seed`.
pub fn run_cycle(
    d: &estimator_codegen::Discretized,
    seed: u64,
    rearm: Rearm,
    constant: bool,
    record: bool,
) -> Result<PickOutcome, String> {
    let sched = cycle(seed, constant);
    run::<f64>(
        d,
        &plant(&d.model),
        &sched,
        MOVES as f64 * MOVE_S,
        &measurement(seed),
        rearm,
        record,
    )
}

/// The table's numbers.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Summary {
    /// The model's name ([`MODEL`] unless `flexid reproduce --pp-model`).
    pub model: String,
    /// Cycles run.
    pub cycles: usize,
    /// Moves with a payload change (caller run; the first move of a cycle
    /// is its initial identification and is counted too).
    pub moves: usize,
    /// Caller: moves identified within the goal after their start.
    pub caller_identified_in_time: usize,
    /// Caller: the 95th percentile and the worst identification delay, s
    /// (None: a move never identified).
    pub caller_delay_p95_s: Option<f64>,
    /// Caller: worst delay.
    pub caller_delay_max_s: Option<f64>,
    /// Caller: moves never identified before the next one.
    pub caller_unidentified: usize,
    /// Caller: RMS and worst |error| of the estimate in use at the move's end, %.
    pub caller_error_rms_pct: f64,
    /// Caller: worst |error|.
    pub caller_error_max_pct: f64,
    /// Caller: moves within the error goal.
    pub caller_error_in_goal: usize,
    /// Caller: worst overshoot, %.
    pub caller_overshoot_max_pct: f64,
    /// Caller: moves within the overshoot goal.
    pub caller_overshoot_in_goal: usize,
    /// Caller: the largest θm_ref second difference at a switch, and away from switches, rad.
    pub caller_switch_bump_max_rad: f64,
    /// Caller: the same away from switches and reference steps.
    pub caller_motion_second_difference_rad: f64,
    /// Detection: changes (moves after the first) whose payload differs.
    pub detection_changes: usize,
    /// Detection: changes detected within the goal.
    pub detected_in_time: usize,
    /// Detection: changes never detected during their move.
    pub undetected: usize,
    /// Detection: undetected changes smaller than the model's `change_min`.
    pub undetected_below_min: usize,
    /// Detection: delay percentiles, s.
    pub detection_delay_p50_s: Option<f64>,
    /// p95.
    pub detection_delay_p95_s: Option<f64>,
    /// Worst.
    pub detection_delay_max_s: Option<f64>,
    /// Detection: RMS and worst |error| at the move's end, %.
    pub detection_error_rms_pct: f64,
    /// Worst.
    pub detection_error_max_pct: f64,
    /// Detection: worst overshoot, %.
    pub detection_overshoot_max_pct: f64,
    /// Constant payload: detections (false alarms) in all cycles.
    pub false_alarms: usize,
    /// Constant payload: moves watched.
    pub constant_moves: usize,
}

fn pct(v: &mut [f64], p: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let i = ((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    Some(v[i])
}

fn rms(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

/// Runs `cycles` cycles (seeds 1..=cycles) of each kind on [`MODEL`] and
/// summarises.
pub fn table(cycles: usize, progress: &(dyn Fn(usize, usize) + Sync)) -> Result<Summary, String> {
    table_for(&load(MODEL)?, cycles, progress)
}

/// [`table`] on another model (`flexid reproduce --pp-model FILE`: the
/// same cycles, plant and goals; it needs a `[controller]`).
pub fn table_for(
    m: &model_derive::Model,
    cycles: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Summary, String> {
    let change_min = m.estimator.change_min;
    let d = estimator_codegen::discretize_default(m).map_err(|e| e.to_string())?;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let runs: Vec<(PickOutcome, PickOutcome, PickOutcome)> = (1..=cycles as u64)
        .into_par_iter()
        .map(|seed| {
            let a = run_cycle(&d, seed, Rearm::Caller, false, false)?;
            let b = run_cycle(&d, seed, Rearm::Detection, false, false)?;
            let c = run_cycle(&d, seed, Rearm::Detection, true, false)?;
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(n, cycles);
            Ok((a, b, c))
        })
        .collect::<Result<_, String>>()?;
    let mut delays = Vec::new();
    let mut errs = Vec::new();
    let (mut in_time, mut unident, mut err_ok, mut os_ok) = (0, 0, 0, 0);
    let (mut os_max, mut bump, mut motion): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let mut moves = 0;
    let mut det_delays = Vec::new();
    let mut det_errs = Vec::new();
    let (mut det_changes, mut det_in_time, mut undetected, mut below) = (0, 0, 0, 0);
    let mut det_os: f64 = 0.0;
    let (mut false_alarms, mut constant_moves) = (0, 0);
    for (a, b, c) in &runs {
        for mv in &a.moves {
            moves += 1;
            match mv.identified_at_s {
                Some(t) => {
                    let dly = t - mv.start_s;
                    delays.push(dly);
                    if dly <= GOAL_IDENTIFIED_S {
                        in_time += 1;
                    }
                }
                None => {
                    unident += 1;
                    delays.push(f64::INFINITY);
                }
            }
            let e = mv.error_pct.unwrap_or(f64::INFINITY);
            errs.push(e);
            if e.abs() <= GOAL_ERROR_PCT {
                err_ok += 1;
            }
            os_max = os_max.max(mv.overshoot_pct);
            if mv.overshoot_pct <= GOAL_OVERSHOOT_PCT {
                os_ok += 1;
            }
            bump = bump.max(mv.switch_bump_rad.unwrap_or(0.0));
        }
        motion = motion.max(a.motion_second_difference_rad);
        let mut prev: Option<&Move> = None;
        for mv in &b.moves {
            if let Some(p) = prev
                && p.payload_kg != mv.payload_kg
            {
                det_changes += 1;
                match (mv.rearm, mv.rearm_at_s) {
                    (Some("detected"), Some(t)) => {
                        let dly = t - mv.start_s;
                        det_delays.push(dly);
                        if dly <= GOAL_DETECTION_S {
                            det_in_time += 1;
                        }
                    }
                    _ => {
                        undetected += 1;
                        if (mv.payload_kg - p.payload_kg).abs() < change_min * p.payload_kg {
                            below += 1;
                        }
                    }
                }
            }
            det_errs.push(mv.error_pct.unwrap_or(f64::INFINITY));
            det_os = det_os.max(mv.overshoot_pct);
            prev = Some(mv);
        }
        false_alarms += c.detections_s.len();
        constant_moves += c.moves.len();
    }
    let finite = |v: &[f64]| {
        v.iter()
            .copied()
            .filter(|x| x.is_finite())
            .collect::<Vec<_>>()
    };
    let max_abs = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    Ok(Summary {
        model: m.name.clone(),
        cycles,
        moves,
        caller_identified_in_time: in_time,
        caller_delay_p95_s: pct(&mut delays.clone(), 0.95).filter(|x| x.is_finite()),
        caller_delay_max_s: pct(&mut delays, 1.0).filter(|x| x.is_finite()),
        caller_unidentified: unident,
        caller_error_rms_pct: rms(&finite(&errs)),
        caller_error_max_pct: max_abs(&errs),
        caller_error_in_goal: err_ok,
        caller_overshoot_max_pct: os_max,
        caller_overshoot_in_goal: os_ok,
        caller_switch_bump_max_rad: bump,
        caller_motion_second_difference_rad: motion,
        detection_changes: det_changes,
        detected_in_time: det_in_time,
        undetected,
        undetected_below_min: below,
        detection_delay_p50_s: pct(&mut det_delays.clone(), 0.5),
        detection_delay_p95_s: pct(&mut det_delays.clone(), 0.95),
        detection_delay_max_s: pct(&mut det_delays, 1.0),
        detection_error_rms_pct: rms(&finite(&det_errs)),
        detection_error_max_pct: max_abs(&det_errs),
        detection_overshoot_max_pct: det_os,
        false_alarms,
        constant_moves,
    })
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("—".into(), |x| format!("{x:.digits$}"))
}

/// The table as text, with the goals beside.
pub fn format(s: &Summary) -> String {
    use std::fmt::Write;
    let mut o = String::new();
    let _ = writeln!(
        o,
        "\nTable pp: pick and place on the arm ({}; distributed:{MODES}, ζ = {DAMPING}, noise {NOISE_VARIANCE:e}, encoder {ENCODER_STEP:e} rad; {MOVES} moves of 1 rad, {MOVE_S} s each, payload redrawn from {}–{} g; {} cycles)",
        s.model,
        PAYLOADS[0] * 1e3,
        PAYLOADS[1] * 1e3,
        s.cycles
    );
    let _ = writeln!(o, "| run | quantity | measured | goal |");
    let _ = writeln!(o, "|---|---|---|---|");
    let n = s.moves;
    let _ = writeln!(
        o,
        "| caller rearms | identified within {GOAL_IDENTIFIED_S} s of the move's start | {}/{n} (p95 {} s, worst {} s, never {}) | every move |",
        s.caller_identified_in_time,
        opt(s.caller_delay_p95_s, 3),
        opt(s.caller_delay_max_s, 3),
        s.caller_unidentified
    );
    let _ = writeln!(
        o,
        "| caller rearms | estimate in use at the move's end within ±{GOAL_ERROR_PCT} % | {}/{n} (RMS {:.2} %, worst {:.2} %) | every move |",
        s.caller_error_in_goal, s.caller_error_rms_pct, s.caller_error_max_pct
    );
    let _ = writeln!(
        o,
        "| caller rearms | overshoot ≤ {GOAL_OVERSHOOT_PCT} % | {}/{n} (worst {:.2} %) | every move |",
        s.caller_overshoot_in_goal, s.caller_overshoot_max_pct
    );
    let _ = writeln!(
        o,
        "| caller rearms | θm_ref second difference at a gain switch | {:.2e} rad (elsewhere in motion up to {:.2e}) | no bump: not above motion |",
        s.caller_switch_bump_max_rad, s.caller_motion_second_difference_rad
    );
    let _ = writeln!(
        o,
        "| detection only | changes detected within {GOAL_DETECTION_S} s | {}/{} (median {} s, p95 {} s, worst {} s; undetected {}, of which {} below change_min) | every change |",
        s.detected_in_time,
        s.detection_changes,
        opt(s.detection_delay_p50_s, 3),
        opt(s.detection_delay_p95_s, 3),
        opt(s.detection_delay_max_s, 3),
        s.undetected,
        s.undetected_below_min
    );
    let _ = writeln!(
        o,
        "| detection only | estimate at the move's end | RMS {:.2} %, worst {:.2} %; overshoot worst {:.2} % | — |",
        s.detection_error_rms_pct, s.detection_error_max_pct, s.detection_overshoot_max_pct
    );
    let _ = writeln!(
        o,
        "| constant payload, detection on | false alarms | {} in {} moves | 0 |",
        s.false_alarms, s.constant_moves
    );
    o
}

/// The figure: one cycle (seed 1), caller rearming and detection only: tip
/// angle, and payload beside its estimate in use.
pub fn figure() -> Result<Figure, String> {
    figure_for(&load(MODEL)?)
}

/// [`figure`] on another model.
pub fn figure_for(m: &model_derive::Model) -> Result<Figure, String> {
    let d = estimator_codegen::discretize_default(m).map_err(|e| e.to_string())?;
    let mut panels = Vec::new();
    for (rearm, name) in [
        (Rearm::Caller, "caller rearms"),
        (Rearm::Detection, "detection only"),
    ] {
        let o = run_cycle(&d, 1, rearm, false, true)?;
        panels.extend(o.panels(name));
    }
    Ok(Figure {
        title: format!(
            "Table pp: one pick-and-place cycle ({} on distributed:{MODES}, ζ = {DAMPING}, noise {NOISE_VARIANCE:e}, encoder {ENCODER_STEP:e} rad), seed 1",
            m.name
        ),
        panels,
        columns: 2,
    })
}
