//! The `flexid` command line.
//!
//! The doc comments of the argument structs below are clap's `--help`
//! texts, written for a terminal (`[controller]` is a model-file section,
//! not a link), so rustdoc's link check does not apply to them.
#![allow(rustdoc::broken_intra_doc_links)]

mod calibrate_cmd;
mod commands;
mod estimate_cmd;

use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{CommandFactory, Parser, Subcommand};
use flexid::load::{Overrides, load};
use flexid::scenario::{Fault, Loop};
use flexid::simulate::{parse_plant, parse_reference};
use model_derive::model::{Discretization, Form};
use runtime::Method;
use simulator::{PlantKind, Reference};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "flexid",
    version,
    about = "Online payload identification for flexible arms (model files → derivation, simulation, the paper's reproduction)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Args, Clone, Debug)]
struct Common {
    /// Override the model's [estimator].form: stable | paper.
    #[arg(long, value_parser = parse_form)]
    form: Option<Form>,
    /// Override the model's [filter].discretization: paper | tustin | zoh.
    #[arg(long, value_parser = parse_disc)]
    discretization: Option<Discretization>,
    /// Set the model's [estimator].change_detection = true: after each
    /// identification, rearm by itself when the payload changes (pick and
    /// place without a grasp signal).
    #[arg(long)]
    change_detection: bool,
}

/// Where a run's results go besides the text report (`simulate`, `estimate`).
#[derive(clap::Args, Clone, Debug, Default)]
pub struct Outputs {
    /// Write every sample to this CSV (t, signals, Ñ and D̃ — for oe its
    /// cost and information — the estimate and the window std).
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Plot the estimate and its window std (.svg or .png).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// JSON summary on stdout instead of text.
    #[arg(long)]
    pub json: bool,
}

/// How a recorded trace is laid out (`estimate`, `calibrate`).
#[derive(clap::Args)]
struct TraceFormatArgs {
    /// The trace's column names for t, θm and Γc, e.g. `t=time,theta_m=enc,gamma_c=gauge`
    /// (any subset; default t, theta_m, gamma_c).
    #[arg(long)]
    columns: Option<String>,
    /// Field separator: comma, semicolon, tab, or auto (the header's: `,`, then `;`, then tab).
    #[arg(long, default_value = "auto")]
    delimiter: String,
    /// Unit of the time column: s, ms, us, or seconds per unit.
    #[arg(long, default_value = "s")]
    time_unit: String,
    /// Unit of the θm column: rad, deg, counts:N (N encoder counts per revolution), or rad per unit.
    #[arg(long, default_value = "rad")]
    theta_m_unit: String,
    /// Unit of the Γc column: Nm, Nmm, V:GAIN (volts, GAIN N m per volt), or N m per unit.
    #[arg(long, default_value = "Nm")]
    gamma_c_unit: String,
}

impl TraceFormatArgs {
    fn build(&self) -> Result<flexid::trace::TraceFormat, String> {
        let mut f = flexid::trace::TraceFormat::default();
        if let Some(c) = &self.columns {
            f = f.with_columns(c)?;
        }
        f.with_delimiter(&self.delimiter)?
            .with_time_unit(&self.time_unit)?
            .with_theta_m_unit(&self.theta_m_unit)?
            .with_gamma_c_unit(&self.gamma_c_unit)
    }
}

/// `--estimator`: the values are listed in `--help`; another is a usage error.
fn method_parser() -> impl TypedValueParser<Value = Method> {
    PossibleValuesParser::new(["ratio", "lsq", "iv", "oe"]).map(|s| match s.as_str() {
        "ratio" => Method::Ratio,
        "lsq" => Method::Lsq,
        "iv" => Method::Iv,
        _ => Method::Oe,
    })
}

/// `--loop`.
fn loop_parser() -> impl TypedValueParser<Value = Loop> {
    PossibleValuesParser::new(["open", "pd", "adaptive"])
        .map(|s| Loop::parse(&s).unwrap_or(Loop::Open))
}

/// A number > 0 (and finite).
fn positive(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(v) => Err(format!("must be a positive number, got {v}")),
        Err(_) => Err(format!("`{s}` is not a number")),
    }
}

/// A number ≥ 0 (and finite).
fn non_negative(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        Ok(v) => Err(format!("must be a non-negative number, got {v}")),
        Err(_) => Err(format!("`{s}` is not a number")),
    }
}

/// A count ≥ 1.
fn at_least_one(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(v) if v >= 1 => Ok(v),
        _ => Err(format!("must be a whole number ≥ 1, got `{s}`")),
    }
}

/// A `[controller] structure` name.
fn structure(s: &str) -> Result<model_derive::Structure, String> {
    model_derive::Structure::parse(s)
        .ok_or_else(|| format!("`{s}` is not a structure (observer, modal or paper)"))
}

/// A damping ratio in [0, 1).
fn damping_ratio(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && (0.0..1.0).contains(&v) => Ok(v),
        Ok(v) => Err(format!("must be a ratio in [0, 1), got {v}")),
        Err(_) => Err(format!("`{s}` is not a number")),
    }
}

fn parse_form(s: &str) -> Result<Form, String> {
    Form::parse(s).ok_or_else(|| format!("unknown form `{s}` (expected stable or paper)"))
}
fn parse_disc(s: &str) -> Result<Discretization, String> {
    Discretization::parse(s)
        .ok_or_else(|| format!("unknown discretization `{s}` (expected paper, tustin or zoh)"))
}

#[derive(Subcommand)]
enum Command {
    /// Rerun the paper's tables — the open-loop identification (Tables 2–6,
    /// 6+), the PD gains and the closed loop (7, 8), the estimators against the
    /// Cramér–Rao bound (8+), the adaptive loop on the arm (8d), Table 9 on a
    /// simulated rig (9r) and pick and place (pp: min(--seeds, 200) cycles) —
    /// our numbers beside the paper's; CSVs and figures into --out.
    Reproduce {
        /// Output folder.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Tables to run, e.g. 2,4,6+,8 (also `arms`: the controller on a
        /// seeded family of arms, not in the default set).
        #[arg(long, default_value = "2,3,4,5,6,6+,7,8,8+,8d,9r,pp")]
        tables: String,
        /// Monte Carlo seeds per payload and method for Table 8 (default
        /// 2000, the paper's); for table arms, the number of family arms
        /// (default 100).
        #[arg(long, value_parser = at_least_one)]
        seeds: Option<usize>,
        /// Simulated time per run, s (> 0).
        #[arg(long, default_value_t = 2.0, value_parser = positive)]
        duration: f64,
        /// The model of the pick-and-place table (pp): a model file or a
        /// shipped name, with a [controller] (default: lab_arm_pick_place).
        /// The same cycles, plant and goals: how a change to the file
        /// moves them.
        #[arg(long)]
        pp_model: Option<PathBuf>,
        /// For table arms: the `[controller] structure` every family file
        /// asks for (observer, modal or paper; default: the files' default).
        #[arg(long, value_parser = structure)]
        structure: Option<model_derive::Structure>,
        /// One JSON document on stdout instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Export the model's estimator (every method it can generate), its
    /// stopping rule and fault handling, and its adaptive controller as a
    /// self-contained C99 library for firmware (no malloc, no recursion),
    /// bit for bit the Rust runtime. DIR is written whole or not at all.
    #[command(name = "export-c")]
    ExportC {
        /// The model file (TOML), or a shipped model's name (`flexid models`).
        model: PathBuf,
        #[command(flatten)]
        common: Common,
        /// The directory to write (created; replaced only if empty or an earlier export).
        #[arg(long)]
        out: PathBuf,
        /// The sample type: f32 (float, the firmware's) or f64 (double).
        #[arg(long, default_value = "f32", value_parser = ["f32", "f64"])]
        float: String,
        /// Also write the filter sections in CMSIS-DSP's
        /// arm_biquad_cascade_df2T_f32/_f64 layout (its sign convention for a1, a2).
        #[arg(long)]
        cmsis: bool,
        /// JSON on stdout instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Print the PD gain table of a model's [controller] section with each
    /// row's overshoot and settling time on the exact closed loop.
    Gains {
        /// The model file (TOML), or a shipped model's name (`flexid models`).
        model: PathBuf,
        /// JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// The runtime's adaptive controller behind a line protocol on
    /// stdin/stdout (for a rig's software or a co-simulation): writes the
    /// header `theta_m_ref,theta_t_hat,estimate_kg,status`, then one output
    /// line per input line `theta_t_ref,theta_m,gamma_c[,rearm]` (blank and
    /// `#` lines skipped; an optional fourth field `1` rearms the controller
    /// at that sample: a grasp or a release), flushed each time; a summary
    /// on stderr at the end.
    Control {
        /// The model file (TOML) or a shipped model's name; it needs a [controller] section.
        model: PathBuf,
        #[command(flatten)]
        common: Common,
        /// Run in f32 (the firmware's precision).
        #[arg(long)]
        f32: bool,
        /// Estimator (default: the model file's).
        #[arg(long, value_parser = method_parser())]
        estimator: Option<Method>,
        /// Gains: adaptive (switch to the identified payload) | nominal.
        #[arg(long, value_parser = ["adaptive", "nominal"], default_value = "adaptive")]
        gains: String,
    },
    /// Simulate one maneuver of the model's arm — open loop, nominal PD or
    /// the adaptive loop — on a plant of your choice, with the model's
    /// estimator in the loop; optional noise, encoder steps and Γc faults.
    #[command(allow_negative_numbers = true)]
    Simulate {
        /// The model file (TOML), or a shipped model's name (`flexid models`).
        model: PathBuf,
        #[command(flatten)]
        common: Common,
        /// Plant: single | lumped:N | distributed:K (1 ≤ N, K ≤ 128).
        #[arg(long, default_value = "single", value_parser = parse_plant)]
        plant: PlantKind,
        /// Tip mass, kg (> 0); with --schedule, the schedule's rows give it.
        #[arg(long, value_parser = positive, required_unless_present = "schedule")]
        payload: Option<f64>,
        /// Pick and place: a CSV of rows `t,theta_t_ref,payload_kg` (header
        /// line; an empty payload keeps it). From each row's time on, the tip
        /// reference is theta_t_ref and the payload payload_kg (changed with
        /// the arm's state continuous). Runs the adaptive loop; --json gives
        /// a `moves` array.
        #[arg(long, conflicts_with_all = ["payload", "reference", "fault", "horizon", "estimator"])]
        schedule: Option<PathBuf>,
        /// With --schedule: the controller is told at every payload change
        /// (`rearm()`, what firmware does at a grasp); without it, only the
        /// model's change detection (forced on) can find the change.
        #[arg(long, requires = "schedule")]
        rearm_on_change: bool,
        /// ramp:RATE (rad/s) or step:ANGLE (rad).
        #[arg(long, default_value = "ramp:1", value_parser = parse_reference)]
        reference: Reference,
        /// Simulated time, s (> 0; at most 2,000,000 samples of the model's
        /// period; default 2, with --schedule the last row's time plus two
        /// settling times).
        #[arg(long, value_parser = positive)]
        duration: Option<f64>,
        /// Variance of white noise on Γc per sample, (N m)² (≥ 0).
        #[arg(long, default_value_t = 0.0, value_parser = non_negative)]
        noise_var: f64,
        /// Noise seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Encoder step of θm, rad (e.g. 7e-5); none by default.
        #[arg(long)]
        encoder_step: Option<f64>,
        /// Modal damping ratio of the plant, every mode, in [0, 1) (default:
        /// the model file's `beam.damping`; 0 where it is "estimate" or absent).
        #[arg(long, value_parser = damping_ratio)]
        damping: Option<f64>,
        /// Estimator (default: the model file's).
        #[arg(long, value_parser = method_parser())]
        estimator: Option<Method>,
        /// The outer loop: open, pd (nominal gains) or adaptive (Fig. 10);
        /// closed loops need a [controller] section.
        #[arg(long = "loop", default_value = "open", value_parser = loop_parser())]
        outer: Loop,
        /// Run in f32 instead of f64.
        #[arg(long)]
        f32: bool,
        #[command(flatten)]
        outputs: Outputs,
        /// A sensor fault on Γc: spike:T,AMPLITUDE | dropout:T0,T1 | stuck:T0 | offset:AMPLITUDE.
        #[arg(long, value_parser = Fault::parse)]
        fault: Option<Fault>,
        /// Run exactly S seconds (overrides --duration) and report the running
        /// estimate and the Cramér–Rao bound at S: estimators compared at equal data.
        #[arg(long, value_parser = positive)]
        horizon: Option<f64>,
    },
    /// Identify the payload from a recorded experiment: CSV with columns
    /// t (s), theta_m (rad), gamma_c (N m) — e.g. what `simulate --csv` writes;
    /// other names, separators and units with --columns, --delimiter and --*-unit.
    Estimate {
        /// The model file (TOML), or a shipped model's name (`flexid models`).
        model: PathBuf,
        #[command(flatten)]
        common: Common,
        /// The recorded trace (CSV).
        #[arg(long)]
        trace: PathBuf,
        /// Estimator (default: the model file's).
        #[arg(long, value_parser = method_parser())]
        estimator: Option<Method>,
        /// Run in f32 instead of f64.
        #[arg(long)]
        f32: bool,
        /// Relative tolerance on the trace's mean sampling period against the model's T.
        #[arg(long, default_value_t = flexid::trace::DEFAULT_PERIOD_TOLERANCE, value_parser = non_negative)]
        period_tolerance: f64,
        /// The weighed payload, kg, if known: the report adds the error.
        #[arg(long, value_parser = positive)]
        reference_payload: Option<f64>,
        #[command(flatten)]
        outputs: Outputs,
        #[command(flatten)]
        format: TraceFormatArgs,
    },
    /// Fit the parameters a datasheet gets wrong (stiffness, damping, beam
    /// mass, gauge gain) to one recorded maneuver with a known payload.
    Calibrate {
        /// The model file (TOML), or a shipped model's name (`flexid models`).
        model: PathBuf,
        #[command(flatten)]
        common: Common,
        /// The recorded maneuver (CSV, as for `estimate`).
        #[arg(long)]
        trace: PathBuf,
        /// The payload during the maneuver, kg (> 0).
        #[arg(long, value_parser = positive)]
        payload: f64,
        /// What to fit: some of stiffness, damping, beam_mass, gauge_gain.
        #[arg(long, default_value = "stiffness,damping,gauge_gain")]
        fit: String,
        /// Write the calibrated model file here (a copy of MODEL with only the fitted keys changed).
        #[arg(long)]
        out: Option<PathBuf>,
        /// JSON on stdout.
        #[arg(long)]
        json: bool,
        /// Relative tolerance on the trace's mean sampling period against the model's T.
        #[arg(long, default_value_t = flexid::trace::DEFAULT_PERIOD_TOLERANCE, value_parser = non_negative)]
        period_tolerance: f64,
        #[command(flatten)]
        format: TraceFormatArgs,
    },
    /// List the model files shipped with flexid (embedded in the binary), or
    /// print one: `flexid models lab_arm > my_arm.toml` starts a new file.
    /// Wherever a command takes MODEL, a shipped name works as well as a path.
    Models {
        /// A shipped model's name: print its file.
        name: Option<String>,
    },
    /// Print the derivation of a model: A_n, ω, G(s), the estimator's paths, the discrete sections.
    Derive {
        /// The model file (TOML), or a shipped model's name (`flexid models`).
        model: PathBuf,
        #[command(flatten)]
        common: Common,
        /// One JSON document instead of text.
        #[arg(long)]
        json: bool,
    },
}

fn overrides(c: &Common) -> Overrides {
    Overrides {
        form: c.form,
        discretization: c.discretization,
        change_detection: c.change_detection,
    }
}

/// How a command failed: a usage error (bad arguments: exit 2, as clap's
/// own) or a failure of the work itself (exit 1).
enum Failure {
    Usage(String),
    Run(String),
}

impl From<String> for Failure {
    fn from(e: String) -> Self {
        Failure::Run(e)
    }
}

fn usage(e: String) -> Failure {
    Failure::Usage(e)
}

/// A `[controller]` that cannot be met, said on stderr by the commands that
/// do not need it (they go on with the estimator).
fn warn_controller(error: &str) {
    eprintln!("warning: the controller is not available (the estimator is): {error}");
}

/// The checks of the file's `[controller]` that need no design on the arm
/// (`estimator_codegen::controller_precheck`), as a warning: a command that
/// does not run the loop never designs it (that takes seconds), and never
/// fails because of it.
fn precheck_controller(m: &model_derive::Model) {
    if let Err(e) = estimator_codegen::controller_precheck(m) {
        warn_controller(&e.to_string());
    }
}

fn run() -> Result<(), Failure> {
    let cli = Cli::parse();
    match cli.command {
        Command::Reproduce {
            out,
            tables,
            duration,
            seeds,
            pp_model,
            structure,
            json,
        } => {
            let tables = flexid::reproduce::parse_tables(&tables).map_err(usage)?;
            let pp = match &pp_model {
                Some(p) => Some(load(p, &Default::default())?),
                None => None,
            };
            commands::reproduce(&out, &tables, duration, seeds, pp.as_ref(), structure, json)?;
        }
        Command::ExportC {
            model,
            common,
            out,
            float,
            cmsis,
            json,
        } => {
            let m = load(&model, &overrides(&common))?;
            let float = estimator_codegen::export_c::CFloat::parse(&float)
                .ok_or_else(|| usage(format!("--float: expected f32 or f64, got `{float}`")))?;
            let rep = flexid::export::run(&m, &out, float, cmsis)?;
            if let Some(w) = &rep.controller_warning {
                warn_controller(w);
            }
            if json {
                commands::print_json(&rep)?;
            } else {
                println!(
                    "{}: exported to {} ({}, methods {}{}): {}",
                    rep.model,
                    rep.dir,
                    rep.float,
                    rep.methods.join(", "),
                    if rep.controller {
                        ", adaptive controller"
                    } else {
                        ""
                    },
                    rep.files.join(", ")
                );
            }
        }
        Command::Gains { model, json } => {
            let m = load(&model, &Overrides::default())?;
            commands::gains(&m, json)?;
        }
        Command::Simulate {
            model,
            common,
            plant,
            payload,
            schedule,
            rearm_on_change,
            reference,
            duration,
            noise_var,
            seed,
            encoder_step,
            damping,
            estimator,
            outer,
            f32,
            outputs,
            fault,
            horizon,
        } => {
            let m = load(&model, &overrides(&common))?;
            if schedule.is_none() && outer == Loop::Open {
                precheck_controller(&m);
            }
            if let Some(path) = schedule {
                if outer == Loop::Pd {
                    return Err(usage(
                        "--schedule runs the adaptive loop; --loop pd cannot be combined with it"
                            .into(),
                    ));
                }
                let text = std::fs::read_to_string(&path)
                    .map_err(|e| format!("{}: {e}", path.display()))?;
                let source = path.display().to_string();
                let rows = flexid::pickplace::parse_schedule(&text, &source)?;
                let request = flexid::pickplace::ScheduleRequest {
                    schedule: rows,
                    source,
                    plant,
                    damping,
                    noise_var,
                    seed,
                    encoder_step,
                    duration,
                    rearm_on_change,
                    f32,
                    record: outputs.csv.is_some() || outputs.plot.is_some(),
                };
                commands::simulate_schedule(&m, &request, &outputs)?;
                return Ok(());
            }
            let Some(payload) = payload else {
                return Err(usage("--payload is required without --schedule".into()));
            };
            let request = flexid::simulate::Request {
                plant,
                payload,
                reference,
                duration: duration.unwrap_or(2.0),
                noise_var,
                seed,
                encoder_step,
                damping,
                method: estimator,
                outer,
                f32,
                fault,
                horizon,
                record: false,
            };
            // The checks that need the model (a run that fits in memory at its
            // period) are usage errors too.
            flexid::simulate::check(&m, &request).map_err(usage)?;
            commands::simulate(&m, &request, &outputs)?;
        }
        Command::Estimate {
            model,
            common,
            trace,
            estimator,
            f32,
            period_tolerance,
            reference_payload,
            outputs,
            format,
        } => {
            let format = format.build().map_err(usage)?;
            let m = load(&model, &overrides(&common))?;
            precheck_controller(&m);
            let args = estimate_cmd::EstimateArgs {
                format,
                trace,
                request: flexid::estimate::Request {
                    method: estimator,
                    f32,
                    period_tolerance,
                    reference_payload,
                },
                outputs,
            };
            estimate_cmd::estimate(&m, &args)?;
        }
        Command::Calibrate {
            model,
            common,
            trace,
            payload,
            fit,
            out,
            json,
            period_tolerance,
            format,
        } => {
            let format = format.build().map_err(usage)?;
            let fit = flexid::calibrate::Param::parse_list(&fit).map_err(usage)?;
            let m = load(&model, &overrides(&common))?;
            precheck_controller(&m);
            let args = calibrate_cmd::CalibrateArgs {
                model_path: model,
                trace,
                format,
                payload,
                fit,
                out,
                json,
                period_tolerance,
            };
            calibrate_cmd::run(&m, &args)?;
        }
        Command::Control {
            model,
            common,
            f32,
            estimator,
            gains,
        } => {
            let m = load(&model, &overrides(&common))?;
            let d = estimator_codegen::discretize_default(&m).map_err(|e| e.to_string())?;
            let adapt = gains == "adaptive";
            let stdin = std::io::stdin().lock();
            let stdout = std::io::stdout().lock();
            let s = if f32 {
                flexid::control::run::<f32, _, _>(&d, estimator, adapt, stdin, stdout)?
            } else {
                flexid::control::run::<f64, _, _>(&d, estimator, adapt, stdin, stdout)?
            };
            eprintln!(
                "flexid control: {} samples, converged at {}, estimate {}, {} samples in fault",
                s.samples,
                s.converged_at
                    .map_or("never".to_string(), |k| format!("sample {k}")),
                s.estimate_kg
                    .map_or("none".to_string(), |e| format!("{e} kg")),
                s.fault_samples
            );
            if s.rearms > 0 {
                eprintln!(
                    "flexid control: {} rearms, last estimate {}",
                    s.rearms,
                    s.last_estimate_kg
                        .map_or("none".to_string(), |e| format!("{e} kg"))
                );
            }
        }
        Command::Models { name } => match name {
            None => {
                for m in flexid::models::SHIPPED {
                    println!("{:<20} {}", m.name, m.file);
                }
            }
            Some(n) => match flexid::models::shipped(&n) {
                Some(m) => print!("{}", m.text),
                None => {
                    return Err(usage(format!(
                        "no shipped model `{n}` (shipped: {})",
                        flexid::models::names().join(", ")
                    )));
                }
            },
        },
        Command::Derive {
            model,
            common,
            json,
        } => {
            let m = load(&model, &overrides(&common))?;
            precheck_controller(&m);
            let disc = estimator_codegen::discretize_default(&m).map_err(|e| e.to_string())?;
            let d = &disc.derivation;
            if json {
                let v = flexid::derive_report::derive_json(d, &disc);
                crate::commands::print_json(&v)?;
            } else {
                print!("{}", model_derive::report::summary(d));
                print!("{}", flexid::derive_report::settings_text(&m));
                println!("\ndiscrete ({}, T = {} s):", disc.method.as_str(), m.period);
                print!("{}", estimator_codegen::review::review(&disc));
            }
        }
    }
    Ok(())
}

/// A closed output pipe (`flexid derive … | head`) ends the process as it
/// ends any Unix tool — quietly, by SIGPIPE — instead of a `println!` panic:
/// Rust ignores SIGPIPE by default, so the write would fail with EPIPE and
/// the standard library's print macros panic on that.
fn restore_sigpipe() {
    #[cfg(unix)]
    // SAFETY: called once at the start of `main`, before any thread exists;
    // SIG_DFL is a valid disposition for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> ExitCode {
    restore_sigpipe();
    // Designed outer loops are kept between runs (keyed by the model and
    // this executable; `FLEXID_CACHE=off` turns it off).
    if let Some(dir) = estimator_codegen::cache::default_dir() {
        estimator_codegen::cache::enable(dir);
    }
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        // clap's format and exit code 2, as for a value clap itself refuses.
        Err(Failure::Usage(e)) => Cli::command()
            .error(clap::error::ErrorKind::ValueValidation, e)
            .exit(),
        Err(Failure::Run(e)) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
