//! Table "arms": the controller on arms flexid was not written for.
//!
//! Each arm of the seeded family ([`crate::family`]) is written as the
//! short model file a new user writes (the beam, the sampling period and a
//! `[controller]` with the arm's payloads, every other key at its default:
//! the computation delay one period). Per arm: whether its gain table is
//! designed and verified, the reason where it is not, and, where it is, the
//! adaptive loop run on a plant it was not derived from: the distributed
//! beam ([`MODES`] modes, modal damping [`DAMPING`]), white noise on Γc at
//! [`NOISE_SHARE`] of the noise-free run's peak |Γc|, the encoder quantised
//! in steps of [`ENCODER_STEP`] rad, a step of 1 rad, [`DURATION_FACTOR`]·t_s
//! long, at every payload of the table. And, apart from the controller,
//! the identification a file with the beam and the sampling period only
//! gets on that arm ([`crate::armident`]): its cases and their summary.

use crate::family::{Arm, arm};
use crate::scenario::{Loop, Scenario, run};
use serde::Serialize;
use simulator::{Measurement, PlantConfig, PlantKind, Reference};

pub use crate::armident::{ENCODER_STEP, MODES, NOISE_SHARE};
/// The closed loop's modal damping ratio.
pub const DAMPING: f64 = 0.005;
/// Run length in settling times.
pub const DURATION_FACTOR: f64 = 4.0;
/// The arms of `flexid reproduce --tables arms` without `--seeds`.
pub const DEFAULT_ARMS: usize = 100;

/// One arm (the JSON field names are a contract).
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// The family seed (`flexid::family::arm(seed)` is the arm).
    pub seed: u64,
    /// aluminium, steel or carbon.
    pub material: &'static str,
    /// rod or strip.
    pub section: &'static str,
    /// l, m.
    pub length_m: f64,
    /// n of the model file.
    pub masses: usize,
    /// m_b, kg.
    pub beam_mass_kg: f64,
    /// m_b/m at the lightest and the heaviest payload.
    pub beam_ratio: [f64; 2],
    /// The loaded first mode at the nominal payload, rad/s.
    pub omega1_rad_s: f64,
    /// α, s.
    pub motor_time_constant_s: f64,
    /// T, s.
    pub period_s: f64,
    /// The requested t_s, s.
    pub settling_time_s: f64,
    /// t_s in periods of the loaded first mode.
    pub settling_periods: f64,
    /// t_s ≥ 10 α and t_s ≥ one first-mode period.
    pub reasonable: bool,
    /// The gain table was designed and verified.
    pub verified: bool,
    /// The fastest settling time of the design's ladder whose table is
    /// verified, s (`None`: none is).
    pub fastest_settling_time_s: Option<f64>,
    /// Why not (the design's error), where it was not.
    pub reason: Option<String>,
    /// Seconds the design took.
    pub design_s: f64,
    /// The adaptive loop on the distributed beam: the largest overshoot over
    /// the table's payloads, % (verified arms only).
    pub overshoot_pct_max: Option<f64>,
    /// The latest 2 % settling over the payloads in units of t_s (`None`:
    /// not verified, or some payload never settled).
    pub settling_ratio_max: Option<f64>,
    /// Payloads whose run identified the payload (stopping rule fired).
    pub identified: usize,
    /// Payloads run.
    pub payloads: usize,
    /// The `[controller] structure` designed (`None`: the file did not
    /// parse).
    pub structure: Option<&'static str>,
    /// Open-loop identification from the beam and the sampling period
    /// only ([`crate::armident`]): the summary of its cases.
    pub identification: crate::armident::Summary,
    /// Its cases (payloads × dampings).
    pub identification_cases: Vec<crate::armident::Case>,
    /// Why the identification did not run, where it did not.
    pub identification_error: Option<String>,
}

/// The scenario of one payload.
fn scenario(a: &Arm, payload: f64, noise_variance: f64) -> Scenario {
    let beam = simulator::Beam {
        length: a.length,
        ei: a.youngs_modulus * a.second_moment,
        beam_mass: a.beam_mass,
    };
    let mut plant = PlantConfig::new(beam, payload, PlantKind::Distributed(MODES));
    plant.modal_damping = DAMPING;
    plant.motor_time_constant = a.motor_time_constant;
    Scenario {
        plant,
        reference: Reference::Step { angle: 1.0 },
        duration: DURATION_FACTOR * a.settling_time,
        measurement: Measurement {
            noise_variance,
            seed: a.seed,
            encoder_step: Some(ENCODER_STEP),
        },
        outer: Loop::Adaptive,
        stop_at_convergence: false,
        fault: None,
    }
}

/// The row of the arm of `seed`, its file asking for `structure` where
/// given (`[controller] structure`; else the file's default).
pub fn row(seed: u64, structure: Option<model_derive::Structure>) -> Row {
    let a = arm(seed);
    let mut r = Row {
        seed,
        material: a.material.as_str(),
        section: a.section.as_str(),
        length_m: a.length,
        masses: a.masses,
        beam_mass_kg: a.beam_mass,
        beam_ratio: [
            a.beam_mass / a.payloads[0],
            a.beam_mass / a.payloads[a.payloads.len() - 1],
        ],
        omega1_rad_s: a.omega1,
        motor_time_constant_s: a.motor_time_constant,
        period_s: a.period,
        settling_time_s: a.settling_time,
        settling_periods: a.settling_time * a.omega1 / (2.0 * std::f64::consts::PI),
        reasonable: a.reasonable(),
        verified: false,
        fastest_settling_time_s: None,
        reason: None,
        design_s: 0.0,
        overshoot_pct_max: None,
        settling_ratio_max: None,
        identified: 0,
        payloads: 0,
        structure: None,
        identification: crate::armident::Summary::default(),
        identification_cases: Vec::new(),
        identification_error: None,
    };
    match crate::armident::cases(&a, &crate::armident::Conditions::default()) {
        Ok(c) => {
            r.identification = crate::armident::summarise(&c);
            r.identification_cases = c;
        }
        Err(e) => r.identification_error = Some(e),
    }
    let model = a.model().map(|mut m| {
        if let (Some(s), Some(c)) = (structure, m.controller.as_mut()) {
            c.structure = s;
        }
        m
    });
    r.structure = model
        .as_ref()
        .ok()
        .and_then(|m| m.controller.as_ref())
        .map(|c| c.structure.as_str());
    let d = match model
        .clone()
        .and_then(|m| estimator_codegen::discretize_default(&m).map_err(|e| e.to_string()))
    {
        Ok(d) => d,
        Err(e) => {
            r.reason = Some(format!("estimator: {e}"));
            return r;
        }
    };
    let t0 = std::time::Instant::now();
    let designed = d.controller();
    r.design_s = t0.elapsed().as_secs_f64();
    if let Err(e) = designed {
        let e = e.to_string();
        // The design's error already searched the fastest settling time.
        r.fastest_settling_time_s = estimator_codegen::controller::suggested_settling_time(&e);
        r.reason = Some(e);
        return r;
    }
    r.verified = true;
    if let Ok(m) = &model {
        r.fastest_settling_time_s =
            estimator_codegen::controller::fastest_settling_time(m).unwrap_or(None);
    }
    let mut overshoot = 0.0f64;
    let mut settling = Some(0.0f64);
    for &p in &a.payloads {
        // The noise is set from the maneuver's own peak coupling torque.
        let clean = match run::<f64>(&d, &scenario(&a, p, 0.0), None, true) {
            Ok(o) => o,
            Err(e) => {
                r.reason = Some(format!("closed loop at {p} kg: {e}"));
                return r;
            }
        };
        let peak = clean
            .rows
            .iter()
            .map(|x| x.gamma_c.abs())
            .fold(0.0, f64::max);
        let sigma = NOISE_SHARE * peak;
        let o = match run::<f64>(&d, &scenario(&a, p, sigma * sigma), None, false) {
            Ok(o) => o,
            Err(e) => {
                r.reason = Some(format!("closed loop at {p} kg: {e}"));
                return r;
            }
        };
        r.payloads += 1;
        r.identified += usize::from(o.converged);
        overshoot = overshoot.max(o.overshoot_pct.unwrap_or(f64::INFINITY));
        settling = match (settling, o.settling_s) {
            (Some(s), Some(v)) => Some(s.max(v / a.settling_time)),
            _ => None,
        };
    }
    r.overshoot_pct_max = Some(overshoot);
    r.settling_ratio_max = settling;
    r
}

/// The family's first `arms` arms, in parallel; `progress(k, n)` after each.
pub fn table(
    arms: usize,
    structure: Option<model_derive::Structure>,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Vec<Row> {
    use rayon::prelude::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    let done = AtomicUsize::new(0);
    (0..arms as u64)
        .into_par_iter()
        .map(|s| {
            let r = row(s, structure);
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, arms);
            r
        })
        .collect()
}

/// The table's summary: what share of the arms works.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Arms in the table.
    pub arms: usize,
    /// Arms whose requested specification is physically reasonable.
    pub reasonable: usize,
    /// Arms with a verified gain table.
    pub verified: usize,
    /// Reasonable arms with a verified table.
    pub verified_reasonable: usize,
    /// Arms with a verified table at the requested settling time or a
    /// fastest verified settling time.
    pub table_or_fastest: usize,
    /// Verified arms whose adaptive loop on the distributed beam kept
    /// overshoot ≤ 1 % and settling ≤ 1.6 t_s at every payload.
    pub within_goals: usize,
    /// The failures by kind: the first words of each reason, counted.
    pub reasons: Vec<(String, usize)>,
    /// The identification over every arm's cases.
    pub identification: crate::armident::Summary,
    /// The identification goals the family misses, each with its share
    /// ([`crate::armident::goals_missed`]; empty: all met).
    pub identification_goals_missed: Vec<String>,
    /// Arms whose identification did not run (their estimator failed).
    pub identification_errors: usize,
}

/// The reason's kind: the key it names, or its first clause. A failed
/// check on the arm is a lost mode's damping when its least damping is
/// below what it needs, else a missed step.
fn reason_kind(reason: &str) -> String {
    if reason.starts_with("estimator:") {
        return "estimator (the model file discretises badly)".into();
    }
    for (needle, kind) in [
        (
            "too short for the motor time constant",
            "t_s too short for α (the paper rule needs t_s > 16 α)",
        ),
        ("outside 1e-6", "loop frequencies out of range"),
    ] {
        if reason.contains(needle) {
            return kind.into();
        }
    }
    if reason.contains("fail on the arm") {
        return if lost_damping(reason) == Some(true) {
            "a bending mode loses damping on the arm".into()
        } else {
            "a row's step (or switched step) misses its specification on the arm".into()
        };
    }
    if reason.contains("overshoot") {
        return "a paper-rule row misses its step specification on the design model".into();
    }
    reason.chars().take(60).collect()
}

/// Whether the failed check of a design error ("least damping ζ = X at …
/// (need ≥ Y)") lost damping: X < Y.
fn lost_damping(reason: &str) -> Option<bool> {
    let (_, rest) = reason.split_once("least damping ζ = ")?;
    let (zeta, rest) = rest.split_once(' ')?;
    let (_, rest) = rest.split_once("(need ≥ ")?;
    let (need, _) = rest.split_once(')')?;
    Some(zeta.parse::<f64>().ok()? < need.parse::<f64>().ok()?)
}

/// The summary of `rows`.
pub fn summarise(rows: &[Row]) -> Summary {
    let mut reasons: Vec<(String, usize)> = Vec::new();
    for r in rows.iter().filter(|r| !r.verified) {
        let k = reason_kind(r.reason.as_deref().unwrap_or(""));
        match reasons.iter_mut().find(|(x, _)| *x == k) {
            Some(e) => e.1 += 1,
            None => reasons.push((k, 1)),
        }
    }
    reasons.sort_by_key(|r| std::cmp::Reverse(r.1));
    let ident = crate::armident::summarise(rows.iter().flat_map(|r| &r.identification_cases));
    Summary {
        arms: rows.len(),
        reasonable: rows.iter().filter(|r| r.reasonable).count(),
        verified: rows.iter().filter(|r| r.verified).count(),
        verified_reasonable: rows.iter().filter(|r| r.verified && r.reasonable).count(),
        table_or_fastest: rows
            .iter()
            .filter(|r| r.verified || r.fastest_settling_time_s.is_some())
            .count(),
        within_goals: rows
            .iter()
            .filter(|r| {
                r.verified
                    && r.overshoot_pct_max.is_some_and(|o| o <= 1.0)
                    && r.settling_ratio_max.is_some_and(|s| s <= 1.6)
            })
            .count(),
        reasons,
        identification: ident.clone(),
        identification_goals_missed: crate::armident::goals_missed(&ident),
        identification_errors: rows
            .iter()
            .filter(|r| r.identification_error.is_some())
            .count(),
    }
}

/// The table as text.
pub fn format(rows: &[Row]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    if rows.is_empty() {
        return s;
    }
    let sm = summarise(rows);
    let _ = writeln!(
        s,
        "\nTable arms: the controller on {} family arms (files as a new user writes them; the adaptive loop on distributed:{MODES}, ζ = {DAMPING}, noise {:.1} % of the peak Γc, encoder {ENCODER_STEP:e} rad)",
        sm.arms,
        100.0 * NOISE_SHARE
    );
    let _ = writeln!(
        s,
        "  seed | material  | sect  |  l m | n | m_b/m        | ω₁ rad/s |  α ms | T ms |  t_s s (periods) | ok | fastest s | overshoot % | settling/t_s | identified | reason"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "  {:4} | {:9} | {:5} | {:4.2} | {} | {:5.2}..{:5.2} | {:8.2} | {:5.1} | {:4.1} | {:7.3} ({:4.2}) | {:2} | {:>9} | {:>11} | {:>12} | {:>4}/{:<4}  | {}",
            r.seed,
            r.material,
            r.section,
            r.length_m,
            r.masses,
            r.beam_ratio[1],
            r.beam_ratio[0],
            r.omega1_rad_s,
            r.motor_time_constant_s * 1e3,
            r.period_s * 1e3,
            r.settling_time_s,
            r.settling_periods,
            if r.verified { "✓" } else { "—" },
            r.fastest_settling_time_s
                .map_or("—".into(), |v| format!("{v}")),
            r.overshoot_pct_max
                .map_or("—".into(), |v| format!("{v:.2}")),
            r.settling_ratio_max
                .map_or("—".into(), |v| format!("{v:.2}")),
            r.identified,
            r.payloads,
            r.reason.as_deref().map_or(String::new(), |x| {
                let x: String = x.chars().take(140).collect();
                x
            }),
        );
    }
    let _ = writeln!(
        s,
        "  verified: {}/{} arms; {}/{} of the arms whose spec is reasonable (t_s ≥ 10 α, t_s ≥ one first-mode period); {}/{} with a table or a fastest verified t_s; {} of the verified within overshoot ≤ 1 % and settling ≤ 1.6 t_s on the distributed beam",
        sm.verified,
        sm.arms,
        sm.verified_reasonable,
        sm.reasonable,
        sm.table_or_fastest,
        sm.arms,
        sm.within_goals
    );
    for (k, n) in &sm.reasons {
        let _ = writeln!(s, "  not verified, {n}: {k}");
    }
    s += &format_identification(rows, &sm);
    s
}

/// The identification block of [`format`]: per arm, then the family's
/// shares against the goals, then the worst arms.
fn format_identification(rows: &[Row], sm: &Summary) -> String {
    use crate::armident::{DAMPINGS, RUN_PERIODS};
    use std::fmt::Write;
    let mut s = String::new();
    let f = |v: Option<f64>, p: usize| v.map_or("—".to_string(), |v| format!("{v:.p$}"));
    let _ = writeln!(
        s,
        "\nTable arms, identification: files with the beam and the sampling period only; open loop (§4.1 ramp, {RUN_PERIODS} loaded periods) on distributed:{MODES}, ζ ∈ {DAMPINGS:?} unknown to the file, noise {:.1} % of the peak Γc, encoder {ENCODER_STEP:e} rad",
        100.0 * NOISE_SHARE
    );
    let _ = writeln!(
        s,
        "  seed | cases | conv | ≤1 % | ≤3 bnd | ≤1.5 P | worst % | median % | rms/bound | t P median (worst) | faulted | wrong, no fault"
    );
    for r in rows {
        let i = &r.identification;
        if let Some(e) = &r.identification_error {
            let e: String = e.chars().take(140).collect();
            let _ = writeln!(s, "  {:4} | not run: {e}", r.seed);
            continue;
        }
        let _ = writeln!(
            s,
            "  {:4} | {:5} | {:4} | {:4} | {:6} | {:6} | {:>7} | {:>8} | {:>9} | {:>7} ({:>5}) | {:7} | {}",
            r.seed,
            i.cases,
            i.converged,
            i.within_1pct,
            i.within_3_bounds,
            i.within_1_5_periods,
            f(i.worst_error_pct, 2),
            f(i.median_error_pct, 3),
            f(i.rms_over_bound, 2),
            f(i.median_time_periods, 2),
            f(i.worst_time_periods, 2),
            i.faulted,
            i.wrong_without_fault,
        );
    }
    let i = &sm.identification;
    let pct = |k: usize| 100.0 * k as f64 / i.cases.max(1) as f64;
    let _ = writeln!(
        s,
        "  family: {} cases; converged {} ({:.1} %); |error| ≤ 1 % {} ({:.1} %, goal ≥ 95 %); ≤ 3 bounds {} ({:.1} %, goal ≥ 90 %); within 1.5 periods {} ({:.1} %, goal ≥ 95 %); wrong without a fault {} (goal 0); faulted {}; rms/bound {}; worst |error| {} %",
        i.cases,
        i.converged,
        pct(i.converged),
        i.within_1pct,
        pct(i.within_1pct),
        i.within_3_bounds,
        pct(i.within_3_bounds),
        i.within_1_5_periods,
        pct(i.within_1_5_periods),
        i.wrong_without_fault,
        i.faulted,
        f(i.rms_over_bound, 2),
        f(i.worst_error_pct, 2),
    );
    if sm.identification_errors > 0 {
        let _ = writeln!(s, "  not run: {} arms", sm.identification_errors);
    }
    if sm.identification_goals_missed.is_empty() {
        let _ = writeln!(s, "  identification goals: all met");
    }
    for m in &sm.identification_goals_missed {
        let _ = writeln!(s, "  identification goal missed: {m}");
    }
    // The worst arms: by their worst |error|, non-converged cases first.
    let mut worst: Vec<&Row> = rows
        .iter()
        .filter(|r| r.identification_error.is_none())
        .collect();
    worst.sort_by(|a, b| {
        let key = |r: &Row| {
            (
                r.identification.cases - r.identification.converged,
                r.identification.worst_error_pct.unwrap_or(f64::INFINITY),
            )
        };
        let (ka, kb) = (key(a), key(b));
        kb.0.cmp(&ka.0).then(kb.1.total_cmp(&ka.1))
    });
    let names: Vec<String> = worst
        .iter()
        .take(5)
        .map(|r| {
            format!(
                "{} ({} not converged, worst {} %)",
                r.seed,
                r.identification.cases - r.identification.converged,
                f(r.identification.worst_error_pct, 2)
            )
        })
        .collect();
    let _ = writeln!(s, "  worst arms: {}", names.join(", "));
    s
}

/// The table's figure: each arm's fastest verified settling time against
/// the one its file requests (points; arms with none are left out and
/// counted in the title), with the line t_fastest = t_requested: an arm
/// below the line reaches more than it asked for, above it less.
pub fn figure(rows: &[Row]) -> crate::figure::Figure {
    use crate::figure::{Figure, Panel, Series};
    // Isolated points: a non-finite value between two ends every segment.
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for r in rows {
        if let Some(f) = r.fastest_settling_time_s {
            x.extend([r.settling_time_s, f64::NAN]);
            y.extend([f, f64::NAN]);
        }
    }
    let without = rows
        .iter()
        .filter(|r| r.fastest_settling_time_s.is_none())
        .count();
    let lo = rows
        .iter()
        .map(|r| r.settling_time_s)
        .fold(f64::INFINITY, f64::min);
    let hi = rows
        .iter()
        .flat_map(|r| [Some(r.settling_time_s), r.fastest_settling_time_s])
        .flatten()
        .fold(0.0, f64::max);
    let panel = Panel::new(
        format!(
            "{} arms; {} with a fastest verified t_s, {without} with none",
            rows.len(),
            rows.len() - without
        ),
        "requested t_s, s",
        "fastest verified t_s, s",
    )
    .with_series(Series::new("fastest verified", x, y))
    .with_series(Series::new(
        "= requested",
        vec![lo.min(hi), hi],
        vec![lo.min(hi), hi],
    ));
    Figure::new("Table arms: what each family arm's controller can reach").with_panel(panel)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reasons_are_told_apart() {
        let arm = |zeta: &str| {
            format!(
                "a.toml: key `controller.payloads`: the gains for 0.1 kg (Kp = -0.8, Kv = 0.1) fail on the arm: lumped:2 (ζ = 0, delay 0 s) at 0.1 kg: spectral radius 1.000024 at 48 rad/s, least damping ζ = {zeta} at 48 rad/s (need ≥ -0.00005), overshoot 0.637 %, 2 % settling 2.574 s"
            )
        };
        assert_eq!(
            reason_kind(&arm("-4.19e-4")),
            "a bending mode loses damping on the arm"
        );
        assert!(reason_kind(&arm("1.2e-3")).starts_with("a row's step"));
        assert!(
            reason_kind("a.toml: key `controller`: payload 0.02 kg (Kp = -0.96, Kv = -0.02): overshoot 0.691 % (allowed 0.5 %)")
                .starts_with("a paper-rule row")
        );
        assert!(
            reason_kind("a.toml: key `controller`: settling time ts = 0.2 s is too short for the motor time constant α = 0.02 s")
                .starts_with("t_s too short")
        );
    }
}
