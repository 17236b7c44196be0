//! The `flexid` command line.

use clap::{Parser, Subcommand};
use flexid::load::{Overrides, load};
use model_derive::model::{Discretization, Form};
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
    /// Print the derivation of a model: A_n, ω, G(s), the estimator's paths, the discrete sections.
    Derive {
        /// The model file (TOML).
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
    }
}

fn run() -> Result<(), String> {
    let cli = Cli::parse();
    match cli.command {
        Command::Derive {
            model,
            common,
            json,
        } => {
            let m = load(&model, &overrides(&common))?;
            let d = model_derive::derive(&m, m.estimator.form)
                .map_err(|e| format!("{}: {e}", m.file))?;
            let disc = estimator_codegen::discretize_default(&m).map_err(|e| e.to_string())?;
            if json {
                let v = flexid::derive_cmd::derive_json(&d, &disc);
                println!(
                    "{}",
                    serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?
                );
            } else {
                print!("{}", model_derive::report::summary(&d));
                println!("\ndiscrete ({}, T = {} s):", disc.method.as_str(), m.period);
                print!("{}", estimator_codegen::review::review(&disc));
            }
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
