//! `flexid reproduce`: the paper's open-loop identification tables (2–6) and
//! the table "6+" the paper could not make, rerun with the runtime's
//! estimator in the loop, the paper's numbers printed beside ours.
//!
//! Setups (§4.1–4.3): 1 rad/s ramp through the motor loop (α = 0.02 s),
//! T = 2 ms, window 40, σ_m = 1 g, initial −2 kg, no noise. The lab arm's
//! beam mass is not given by the paper; 6.9 g is used (a solid carbon-fibre
//! rod of r = 1.4 mm, l = 0.7 m; see `models/lab_arm.toml` and
//! `shared/notes/derivation.md`, "Table 1 data").
//!
//! Two methods per row:
//! - `paper`: the paper's algorithm as printed — its discretization (Eqs.
//!   36–37), the pointwise ratio Ñ/D̃, the paper's form of Eq. 5, the
//!   absolute stopping rule, and the m_b/4 correction wherever the paper
//!   applied it (Tables 3–6);
//! - `flexid`: the model file's defaults — Tustin, the stable form,
//!   least squares with the relative stopping rule; the m_b/4 correction only
//!   for the single-mass estimator on a plant with beam mass (Tables 3, 5).

use crate::scenario::{Loop, Outcome, Scenario, run};
use estimator_codegen::Discretized;
use model_derive::model::{Discretization, Form, Method, Model};
use serde::Serialize;
use simulator::{Measurement, PlantConfig, PlantKind, Reference, TABLE1_PAYLOADS};

/// One row of a reproduced table.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// The true payload, g.
    pub payload_g: f64,
    /// `paper` or `flexid`.
    pub method: String,
    /// Our estimate, g (the converged value, else the last window mean).
    pub estimate_g: f64,
    /// 100·(estimate − payload)/payload.
    pub error_pct: f64,
    /// When the stopping rule fired, s (null if it did not).
    pub time_s: Option<f64>,
    /// Whether it fired.
    pub converged: bool,
    /// The paper's estimate, g (null where the paper has none).
    pub paper_estimate_g: Option<f64>,
    /// The paper's relative error, % (as printed: unsigned).
    pub paper_error_pct: Option<f64>,
    /// `generated` or `interpreted`.
    pub engine: String,
}

/// One reproduced table.
#[derive(Clone, Debug, Serialize)]
pub struct Table {
    /// "2" … "6", "6+".
    pub table: String,
    /// What it is.
    pub title: String,
    /// Rows, payload-major, `paper` before `flexid`.
    pub rows: Vec<Row>,
}

/// The paper's Tables 2–6: (estimate g, relative error %), rows by payload.
const PAPER: [(&str, [(f64, f64); 5]); 5] = [
    (
        "2",
        [
            (20.66, 3.18),
            (59.54, 2.10),
            (98.16, 1.66),
            (148.16, 1.38),
            (197.55, 1.19),
        ],
    ),
    (
        "3",
        [
            (23.36, 9.47),
            (62.40, 2.60),
            (101.85, 2.03),
            (151.46, 0.82),
            (200.07, 0.08),
        ],
    ),
    (
        "4",
        [
            (26.41, 23.76),
            (66.95, 10.08),
            (104.34, 4.47),
            (154.45, 2.81),
            (205.62, 2.85),
        ],
    ),
    (
        "5",
        [
            (23.75, 11.29),
            (67.11, 10.34),
            (109.48, 9.67),
            (164.13, 9.25),
            (217.94, 9.01),
        ],
    ),
    (
        "6",
        [
            (23.14, 8.43),
            (66.27, 8.96),
            (109.98, 10.18),
            (162.47, 8.15),
            (221.16, 10.62),
        ],
    ),
];

/// Which tables to run.
pub fn parse_tables(s: &str) -> Result<Vec<String>, String> {
    let all = [
        "2", "3", "4", "5", "6", "6+", "7", "8", "8+", "8d", "9r", "pp", "arms",
    ];
    let mut out = Vec::new();
    for t in s.split(',').map(str::trim).filter(|t| !t.is_empty()) {
        if !all.contains(&t) {
            return Err(format!(
                "unknown table `{t}` (expected some of {})",
                all.join(",")
            ));
        }
        out.push(t.to_string());
    }
    Ok(out)
}

/// A shipped model by name (embedded at build time, see [`crate::models`]).
pub fn load(name: &str) -> Result<Model, String> {
    crate::models::load(name)
}

/// The paper's algorithm on `m`: its discretization, form, ratio and rule.
pub fn paper_variant(m: &Model, correction: f64) -> Result<Discretized, String> {
    let mut m = m.clone();
    m.estimator.method = Method::Ratio;
    m.estimator.relative_limit = 0.0;
    m.estimator.min_correlation = 0.0;
    m.estimator.beam_mass_correction = correction;
    m.filter.order = None;
    estimator_codegen::discretize_model(&m, Form::Paper, Discretization::Paper)
        .map_err(|e| e.to_string())
}

/// flexid's default estimator on `m` with the beam-mass correction.
pub fn flexid_variant(m: &Model, correction: f64) -> Result<Discretized, String> {
    let mut m = m.clone();
    m.estimator.beam_mass_correction = correction;
    estimator_codegen::discretize_default(&m).map_err(|e| e.to_string())
}

struct Setup {
    table: &'static str,
    title: &'static str,
    estimator: &'static str,
    plant: PlantKind,
    paper_correction: f64,
    flexid_correction: f64,
}

const SETUPS: [Setup; 6] = [
    Setup {
        table: "2",
        title: "single-mass plant, single-mass estimator (§4.1)",
        estimator: "lab_arm",
        plant: PlantKind::Single,
        paper_correction: 0.0,
        flexid_correction: 0.0,
    },
    Setup {
        table: "3",
        title: "two-mass plant (Eq. 40), single-mass estimator, m_b/4 correction (§4.2.1)",
        estimator: "lab_arm",
        plant: PlantKind::Lumped(2),
        paper_correction: 0.25,
        flexid_correction: 0.25,
    },
    Setup {
        table: "4",
        title: "two-mass plant, two-mass estimator (§4.2.2)",
        estimator: "lab_arm_two_mass",
        plant: PlantKind::Lumped(2),
        paper_correction: 0.25,
        flexid_correction: 0.0,
    },
    Setup {
        table: "5",
        title: "distributed plant (2 modes), single-mass estimator, m_b/4 correction (§4.3)",
        estimator: "lab_arm",
        plant: PlantKind::Distributed(2),
        paper_correction: 0.25,
        flexid_correction: 0.25,
    },
    Setup {
        table: "6",
        title: "distributed plant (2 modes), two-mass estimator (§4.3)",
        estimator: "lab_arm_two_mass",
        plant: PlantKind::Distributed(2),
        paper_correction: 0.25,
        flexid_correction: 0.0,
    },
    Setup {
        table: "6+",
        title: "distributed plant (3 modes), eight-mass estimator (new)",
        estimator: "lab_arm_eight_mass",
        plant: PlantKind::Distributed(3),
        paper_correction: 0.0,
        flexid_correction: 0.0,
    },
];

/// The open-loop scenario of §4.1 for a payload on a plant of the lab arm's beam.
pub fn open_loop(m: &Model, payload: f64, plant: PlantKind, duration: f64) -> Scenario {
    Scenario {
        plant: PlantConfig::new(m.plant_beam(), payload, plant),
        reference: Reference::Ramp { rate: 1.0 },
        duration,
        measurement: Measurement {
            noise_variance: 0.0,
            seed: 0,
            encoder_step: None,
        },
        outer: Loop::Open,
        stop_at_convergence: false,
        fault: None,
    }
}

/// A run's samples, for CSV and figures.
pub struct Recorded {
    /// Table.
    pub table: String,
    /// Method.
    pub method: String,
    /// Payload, kg.
    pub payload: f64,
    /// The run.
    pub outcome: Outcome,
}

/// Runs the selected tables; `progress` is told each finished row.
pub fn run_tables(
    tables: &[String],
    duration: f64,
    mut progress: impl FnMut(&str),
) -> Result<(Vec<Table>, Vec<Recorded>), String> {
    let mut out = Vec::new();
    let mut recorded = Vec::new();
    for setup in SETUPS
        .iter()
        .filter(|s| tables.iter().any(|t| t == s.table))
    {
        let m = load(setup.estimator)?;
        let flexid = flexid_variant(&m, setup.flexid_correction)?;
        let variants = [
            ("paper", paper_variant(&m, setup.paper_correction)?, None),
            ("flexid", flexid.clone(), None),
            // flexid's equation-error estimator (the default before the
            // output-error bank), for comparison.
            ("iv", flexid, Some(runtime::Method::Iv)),
        ];
        let paper = PAPER
            .iter()
            .find(|(t, _)| *t == setup.table)
            .map(|(_, r)| r);
        let mut rows = Vec::new();
        for (i, &payload) in TABLE1_PAYLOADS.iter().enumerate() {
            for (method, d, over) in &variants {
                let sc = open_loop(&m, payload, setup.plant, duration);
                let o = run::<f64>(d, &sc, *over, true)?;
                let est_g = o.estimate_kg * 1e3;
                rows.push(Row {
                    payload_g: payload * 1e3,
                    method: (*method).to_string(),
                    estimate_g: est_g,
                    error_pct: 100.0 * (o.estimate_kg - payload) / payload,
                    time_s: o.time_s,
                    converged: o.converged,
                    paper_estimate_g: if *method == "paper" {
                        paper.map(|r| r[i].0)
                    } else {
                        None
                    },
                    paper_error_pct: if *method == "paper" {
                        paper.map(|r| r[i].1)
                    } else {
                        None
                    },
                    engine: o.engine.to_string(),
                });
                recorded.push(Recorded {
                    table: setup.table.to_string(),
                    method: (*method).to_string(),
                    payload,
                    outcome: o,
                });
            }
            progress(&format!(
                "table {}: {:.2} g done",
                setup.table,
                payload * 1e3
            ));
        }
        out.push(Table {
            table: setup.table.to_string(),
            title: setup.title.to_string(),
            rows,
        });
    }
    Ok((out, recorded))
}

/// The tables as text, the paper's numbers beside ours.
pub fn format_tables(tables: &[Table]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    for t in tables {
        let _ = writeln!(s, "\nTable {}: {}", t.table, t.title);
        let _ = writeln!(
            s,
            "  payload g | method |  estimate g |  error % | time s | paper estimate g | paper error %"
        );
        for r in &t.rows {
            let pe = r
                .paper_estimate_g
                .map_or("           —".into(), |v| format!("{v:12.2}"));
            let pr = r
                .paper_error_pct
                .map_or("      —".into(), |v| format!("{v:7.2}"));
            let time = r.time_s.map_or("  none".into(), |v| format!("{v:6.3}"));
            let _ = writeln!(
                s,
                "  {:9.2} | {:6} | {:11.3} | {:+8.3} | {} |     {} |   {}",
                r.payload_g, r.method, r.estimate_g, r.error_pct, time, pe, pr
            );
        }
    }
    s
}

/// A row of Table 7: our gains beside the paper's, verified on the exact loop.
#[derive(Clone, Debug, Serialize)]
pub struct GainRowOut {
    /// g
    pub payload_g: f64,
    /// ours
    pub kp: f64,
    /// ours, s
    pub kv: f64,
    /// Table 7
    pub paper_kp: Option<f64>,
    /// Table 7, s
    pub paper_kv: Option<f64>,
    /// exact closed loop, %
    pub overshoot_pct: f64,
    /// 2 % band, s
    pub settling_s: Option<f64>,
    /// the nominal gains on this payload: overshoot, % (Fig. 11)
    pub nominal_overshoot_pct: f64,
}

const PAPER_TABLE7: [(f64, f64); 5] = [
    (-0.9227, 0.003248),
    (-0.7963, 0.07447),
    (-0.6697, 0.1458),
    (-0.4780, 0.2538),
    (-0.3203, 0.3427),
];

/// Table 7 for the lab arm.
pub fn table7() -> Result<Vec<GainRowOut>, String> {
    let m = load("lab_arm")?;
    let d = estimator_codegen::discretize_default(&m).map_err(|e| e.to_string())?;
    let (Some((rows, nominal)), Some(c)) = (d.gains().map_err(|e| e.to_string())?, &m.controller)
    else {
        return Err("models/lab_arm.toml has no [controller] section".into());
    };
    let b = &m.beam;
    Ok(rows
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let nom = model_derive::gains::simulate_step(
                b.stiffness,
                b.length,
                r.payload,
                c.motor_time_constant,
                *nominal,
                1.0,
                4.0 * c.settling_time,
                1e-3,
            );
            let paper =
                (TABLE1_PAYLOADS.get(i).copied() == Some(r.payload)).then(|| PAPER_TABLE7[i]);
            GainRowOut {
                payload_g: r.payload * 1e3,
                kp: r.gains.kp,
                kv: r.gains.kv,
                paper_kp: paper.map(|p| p.0),
                paper_kv: paper.map(|p| p.1),
                overshoot_pct: r.overshoot_pct,
                settling_s: r.settling_s,
                nominal_overshoot_pct: nom.overshoot_pct,
            }
        })
        .collect())
}

/// A row of Table 8 (closed loop, noise, Monte Carlo).
#[derive(Clone, Debug, Serialize)]
pub struct McRow {
    /// g
    pub payload_g: f64,
    /// `paper` or `flexid`
    pub method: String,
    /// runs
    pub runs: usize,
    /// runs whose stopping rule fired
    pub converged_runs: usize,
    /// converged more than 10 % off
    pub wrong_runs: usize,
    /// mean of the converged estimates, g
    pub estimate_g_mean: f64,
    /// their std, g
    pub estimate_g_std: f64,
    /// error of the mean, %
    pub error_pct: f64,
    /// mean stopping time, s
    pub time_s: Option<f64>,
    /// Table 8
    pub paper_estimate_g: Option<f64>,
    /// Table 8 (unsigned)
    pub paper_error_pct: Option<f64>,
}

const PAPER_TABLE8: [(f64, f64); 5] = [
    (19.60, 8.15),
    (56.90, 6.44),
    (93.62, 6.21),
    (148.60, 1.08),
    (192.87, 3.53),
];

/// Table 8: the adaptive closed loop of §4.4 (step of 1 rad, T = 2 ms,
/// ω_f = 10 rad/s, white noise of variance 10⁻⁵ (N m)² on Γc), `seeds`
/// runs per payload and method, in parallel.
pub fn table8(
    seeds: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<McRow>, String> {
    use rayon::prelude::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    let m = load("lab_arm")?;
    let flexid = flexid_variant(&m, 0.0)?;
    let variants = [
        ("paper", paper_variant(&m, 0.0)?, None),
        ("flexid", flexid.clone(), None),
        ("iv", flexid, Some(runtime::Method::Iv)),
    ];
    let total = seeds * TABLE1_PAYLOADS.len() * variants.len();
    let done = AtomicUsize::new(0);
    let mut out = Vec::new();
    for (i, &payload) in TABLE1_PAYLOADS.iter().enumerate() {
        for (method, d, over) in &variants {
            let results: Vec<Result<Outcome, String>> = (0..seeds)
                .into_par_iter()
                .map(|seed| {
                    let mut sc = open_loop(&m, payload, PlantKind::Single, 2.0);
                    sc.reference = Reference::Step { angle: 1.0 };
                    sc.outer = Loop::Adaptive;
                    sc.measurement.noise_variance = 1e-5;
                    sc.measurement.seed = seed as u64 + 1;
                    sc.stop_at_convergence = true;
                    let r = run::<f64>(d, &sc, *over, false);
                    let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                    if k.is_multiple_of((total / 20).max(1)) || k == total {
                        progress(k, total);
                    }
                    r
                })
                .collect();
            let results: Vec<Outcome> = results.into_iter().collect::<Result<_, _>>()?;
            let conv: Vec<&Outcome> = results.iter().filter(|o| o.converged).collect();
            let pool: Vec<f64> = if conv.is_empty() {
                results.iter().map(|o| o.estimate_kg).collect()
            } else {
                conv.iter().map(|o| o.estimate_kg).collect()
            };
            let finite: Vec<f64> = pool.into_iter().filter(|v| v.is_finite()).collect();
            let n = finite.len().max(1) as f64;
            let mean = finite.iter().sum::<f64>() / n;
            let var = finite.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
            let wrong = conv
                .iter()
                .filter(|o| ((o.estimate_kg - payload) / payload).abs() > 0.10)
                .count();
            let times: Vec<f64> = conv.iter().filter_map(|o| o.time_s).collect();
            out.push(McRow {
                payload_g: payload * 1e3,
                method: (*method).to_string(),
                runs: seeds,
                converged_runs: conv.len(),
                wrong_runs: wrong,
                estimate_g_mean: mean * 1e3,
                estimate_g_std: var.sqrt() * 1e3,
                error_pct: 100.0 * (mean - payload) / payload,
                time_s: (!times.is_empty()).then(|| times.iter().sum::<f64>() / times.len() as f64),
                paper_estimate_g: (*method == "paper").then_some(PAPER_TABLE8[i].0),
                paper_error_pct: (*method == "paper").then_some(PAPER_TABLE8[i].1),
            });
        }
    }
    Ok(out)
}

/// Table 7 and Table 8 as text.
pub fn format_closed_loop(t7: &[GainRowOut], t8: &[McRow]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    if !t7.is_empty() {
        let _ = writeln!(
            s,
            "\nTable 7: PD gains (design: no overshoot, t_s = 1 s; each row verified on the exact closed loop)"
        );
        let _ = writeln!(
            s,
            "  payload g |      Kp |      Kv | paper Kp | paper Kv | overshoot % | settling s (2 %) | nominal gains: overshoot %"
        );
        for r in t7 {
            let _ = writeln!(
                s,
                "  {:9.2} | {:7.4} | {:7.5} | {:>8} | {:>8} | {:11.3} | {:>16} | {:8.2}",
                r.payload_g,
                r.kp,
                r.kv,
                r.paper_kp.map_or("—".into(), |v| format!("{v:.4}")),
                r.paper_kv.map_or("—".into(), |v| format!("{v:.5}")),
                r.overshoot_pct,
                r.settling_s.map_or("—".into(), |v| format!("{v:.3}")),
                r.nominal_overshoot_pct
            );
        }
    }
    if !t8.is_empty() {
        let _ = writeln!(
            s,
            "\nTable 8: closed-loop adaptive identification with noise (variance 1e-5 on Γc), Monte Carlo"
        );
        let _ = writeln!(
            s,
            "  payload g | method | runs | converged | wrong (>10 %) | mean g | std g | error % | time s | paper g | paper error %"
        );
        for r in t8 {
            let _ = writeln!(
                s,
                "  {:9.2} | {:6} | {:4} | {:9} | {:13} | {:6.2} | {:5.2} | {:+7.2} | {:>6} | {:>7} | {:>6}",
                r.payload_g,
                r.method,
                r.runs,
                r.converged_runs,
                r.wrong_runs,
                r.estimate_g_mean,
                r.estimate_g_std,
                r.error_pct,
                r.time_s.map_or("—".into(), |v| format!("{v:.3}")),
                r.paper_estimate_g.map_or("—".into(), |v| format!("{v:.2}")),
                r.paper_error_pct.map_or("—".into(), |v| format!("{v:.2}"))
            );
        }
    }
    s
}

/// Everything `flexid reproduce` computes for a list of tables (the CLI
/// writes its files, figures and text from it; the Python package returns
/// [`Reproduction::json`]).
pub struct Reproduction {
    /// Tables 2–6 and 6+ (open loop), with the runs they recorded.
    pub tables: Vec<Table>,
    /// The recorded runs of those tables.
    pub recorded: Vec<Recorded>,
    /// Table 7 (empty unless asked for).
    pub t7: Vec<GainRowOut>,
    /// Table 8.
    pub t8: Vec<McRow>,
    /// Table 8+.
    pub t8p: Vec<crate::table8plus::Row>,
    /// Table 8d.
    pub t8d: Vec<crate::table8d::Row>,
    /// Table 9r.
    pub t9r: Vec<crate::table9r::Row>,
    /// Table pp.
    pub tpp: Option<crate::tablepp::Summary>,
    /// Table arms.
    pub tarms: Vec<crate::tablearms::Row>,
}

/// The Monte Carlo seeds of `flexid reproduce` without `--seeds` (the
/// paper's 2000).
pub const DEFAULT_SEEDS: usize = 2000;

/// Computes `tables` (the spellings of [`parse_tables`]) with `seeds`
/// Monte Carlo seeds (default [`DEFAULT_SEEDS`]; `min(seeds,
/// tablepp::CYCLES)` pick-and-place cycles, on `pp_model` or else
/// `tablepp::MODEL`; `seeds` family arms, default
/// `tablearms::DEFAULT_ARMS`, each file asking for `arms_structure` where
/// given); `log` receives the announcements and the
/// progress lines the CLI prints on stderr.
pub fn reproduce_all(
    tables: &[String],
    duration: f64,
    seeds: Option<usize>,
    pp_model: Option<&Model>,
    arms_structure: Option<model_derive::Structure>,
    log: &(dyn Fn(&str) + Sync),
) -> Result<Reproduction, String> {
    let arms = seeds.unwrap_or(crate::tablearms::DEFAULT_ARMS);
    let seeds = seeds.unwrap_or(DEFAULT_SEEDS);
    let want = |t: &str| tables.iter().any(|x| x == t);
    let progress = |table: &'static str| {
        move |k: usize, n: usize| {
            log(&format!(
                "  table {table}: {k}/{n} runs ({:.0} %)",
                100.0 * k as f64 / n as f64
            ))
        }
    };
    let t7 = if want("7") { table7()? } else { vec![] };
    let t8 = if want("8") {
        log(&format!(
            "table 8: {seeds} seeds x 5 payloads x 3 methods (closed loop, noise 1e-5)"
        ));
        table8(seeds, &progress("8"))?
    } else {
        vec![]
    };
    let t8p = if want("8+") {
        log(&format!(
            "table 8+: {seeds} seeds x 5 payloads x 2 scenarios x 5 methods, with the Cramér–Rao bound"
        ));
        crate::table8plus::table8plus(seeds, &progress("8+"))?
    } else {
        vec![]
    };
    let t8d = if want("8d") {
        use crate::table8d as d;
        log(&format!(
            "table 8d: {seeds} seeds x 5 payloads x {} models (adaptive loop on distributed:{}, ζ = {}, noise {:e}, encoder {:e} rad)",
            d::MODELS.len(),
            d::MODES,
            d::DAMPING,
            d::NOISE_VARIANCE,
            d::ENCODER_STEP
        ));
        d::table8d(seeds, &progress("8d"))?
    } else {
        vec![]
    };
    let t9r = if want("9r") {
        use crate::table9r as r;
        log(&format!(
            "table 9r: {seeds} seeds x 5 payloads x {} configurations (adaptive loop on distributed:{}, ζ = {}, noise {:e}, encoder {:e} rad, E {:+.0} % off)",
            r::CONFIGS.len(),
            r::MODES,
            r::DAMPING,
            r::NOISE_VARIANCE,
            r::ENCODER_STEP,
            100.0 * (r::E_RIG - 1.0)
        ));
        r::table9r(seeds, &progress("9r"))?
    } else {
        vec![]
    };
    let tpp = if want("pp") {
        use crate::tablepp as p;
        let cycles = seeds.min(p::CYCLES);
        let m = match pp_model {
            Some(m) => m.clone(),
            None => load(p::MODEL)?,
        };
        log(&format!(
            "table pp: {cycles} pick-and-place cycles x 3 runs ({} moves each, {} on distributed:{}, ζ = {}, noise {:e}, encoder {:e} rad)",
            p::MOVES,
            m.name,
            p::MODES,
            p::DAMPING,
            p::NOISE_VARIANCE,
            p::ENCODER_STEP
        ));
        Some(p::table_for(&m, cycles, &progress("pp"))?)
    } else {
        None
    };
    let tarms = if want("arms") {
        use crate::tablearms as a;
        log(&format!(
            "table arms: {arms} family arms, each designed and verified, then the adaptive loop at its payloads on distributed:{}, ζ = {}, noise {} % of the peak Γc, encoder {:e} rad",
            a::MODES,
            a::DAMPING,
            100.0 * a::NOISE_SHARE,
            a::ENCODER_STEP
        ));
        a::table(arms, arms_structure, &progress("arms"))
    } else {
        vec![]
    };
    let total = tables
        .iter()
        .filter(|t| !["7", "8", "8+", "8d", "9r", "pp", "arms"].contains(&t.as_str()))
        .count()
        * 5;
    let mut done = 0usize;
    let (tabs, recorded) = run_tables(tables, duration, |msg| {
        done += 1;
        log(&format!("[{done:>2}/{total}] {msg}"));
    })?;
    Ok(Reproduction {
        tables: tabs,
        recorded,
        t7,
        t8,
        t8p,
        t8d,
        t9r,
        tpp,
        tarms,
    })
}

impl Reproduction {
    /// `flexid reproduce --json`: `{"tables": [{table, title, rows}…]}`
    /// (table pp: `summary` instead of `rows`). The field names are a
    /// contract.
    pub fn json(&self) -> serde_json::Value {
        use serde_json::json;
        let mut all = serde_json::to_value(&self.tables).unwrap_or_else(|_| json!([]));
        if let Some(a) = all.as_array_mut() {
            if !self.t7.is_empty() {
                a.push(json!({"table": "7", "title": "PD gains", "rows": self.t7}));
            }
            if !self.t8.is_empty() {
                a.push(json!({"table": "8", "title": "closed-loop identification with noise, Monte Carlo", "rows": self.t8}));
            }
            if !self.t8p.is_empty() {
                a.push(json!({"table": "8+", "title": "estimators against the Cramér–Rao bound", "rows": self.t8p}));
            }
            if !self.t8d.is_empty() {
                a.push(json!({"table": "8d", "title": "the adaptive loop on the arm (distributed beam, damping, noise, encoder steps), Monte Carlo", "rows": self.t8d}));
            }
            if !self.t9r.is_empty() {
                a.push(json!({"table": "9r", "title": "Table 9 on a simulated rig (adaptive loop, distributed beam, damping, noise, encoder steps, E 3 % off), per estimator configuration", "rows": self.t9r}));
            }
            if let Some(pp) = &self.tpp {
                a.push(json!({"table": "pp", "title": "pick and place on the arm: the payload redrawn at every move, caller rearming and detection only", "summary": pp}));
            }
            if !self.tarms.is_empty() {
                a.push(json!({"table": "arms", "title": "the controller on a seeded family of arms, files as a new user writes them", "rows": self.tarms, "summary": crate::tablearms::summarise(&self.tarms)}));
            }
        }
        json!({ "tables": all })
    }
}
