//! Identification on the family of arms (`flexid_host::family`), each file
//! written as a new user writes it: the beam (E, I, l, n, m_b) and the
//! sampling period, every estimator setting at its default. Per arm, its
//! five payloads × the dampings `ZS`, open loop (the §4.1 ramp, 1 rad/s,
//! six loaded first-mode periods) on distributed:5 with that damping
//! (unknown to the file), white Γc noise at 1.5 % of the noise-free run's
//! peak |Γc|, the encoder in steps of 7e-5 rad. Prints each case's error
//! and its time to converge in first-mode periods, and the counts
//! BENCHMARKS.md quotes.
//!
//! ```sh
//! cargo run --release -p flexid-host --example family_identification -- 0 20
//! ```
//!
//! Knobs (environment): `ZS` the plant's dampings (default 0,0.01,0.03);
//! `EOFF` the plant's EI over the file's (default 1); `NOFILTER` leaves
//! `[filter]` out (the default cut-off); `RANGE_LO`/`RANGE_HI` the payload
//! range in beam masses (default 0.5, 50); `WINDOW_P` the window in
//! first-mode periods; `BANK_P` the bank's memory in heavy-payload periods;
//! `GSL` the spike limit (N m; 0 = off); `DAMP` writes `damping =
//! "estimate"` over [0, 0.04]; `EXTRA` lines appended to `[estimator]`.
use flexid_host::family::arm;
use flexid_host::scenario::{Loop, Scenario, run};
use simulator::{Measurement, PlantConfig, PlantKind, Reference};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let from: u64 = args.get(1).map_or(0, |s| s.parse().unwrap());
    let to: u64 = args.get(2).map_or(20, |s| s.parse().unwrap());
    let extra = std::env::var("EXTRA")
        .unwrap_or_default()
        .replace("\\n", "\n");
    let filter = std::env::var("NOFILTER").is_err();
    let dampings: Vec<f64> = std::env::var("ZS").map_or(vec![0.0, 0.01, 0.03], |v| {
        v.split(',').map(|x| x.parse().unwrap()).collect()
    });
    let eoff: f64 = std::env::var("EOFF").map_or(1.0, |v| v.parse().unwrap());
    let (mut cases, mut ok1, mut conv, mut wrong, mut fast) = (0, 0, 0, 0, 0);
    for seed in from..to {
        let a = arm(seed);
        let mut text = format!(
            "[beam]\nlength = {:e}\nyoungs_modulus = {:e}\nsecond_moment = {:e}\nmasses = {}\nmass = {:e}\n{}[sampling]\nperiod = {:e}\n",
            a.length,
            a.youngs_modulus,
            a.second_moment,
            a.masses,
            a.beam_mass,
            if std::env::var("DAMP").is_ok() {
                "damping = \"estimate\"\ndamping_range = [0.0, 0.04]\n"
            } else {
                ""
            },
            a.period
        );
        if filter {
            text += &format!("[filter]\ncutoff = {:e}\n", a.cutoff());
        }
        let envf = |k: &str| std::env::var(k).ok().map(|v| v.parse::<f64>().unwrap());
        let ei0 = a.youngs_modulus * a.second_moment;
        let lo = envf("RANGE_LO").unwrap_or(0.5) * a.beam_mass;
        let hi = envf("RANGE_HI").unwrap_or(50.0) * a.beam_mass;
        let per_at = |m: f64| {
            2.0 * std::f64::consts::PI
                / (3.0 * ei0 / (a.length.powi(3) * (m + 33.0 / 140.0 * a.beam_mass))).sqrt()
        };
        let mut est = String::new();
        if envf("RANGE_LO").is_some() || envf("RANGE_HI").is_some() {
            est += &format!("payload_range = [{lo:e}, {hi:e}]\n");
        }
        if let Some(w) = envf("WINDOW_P") {
            let win = ((w * per_at((lo * hi).sqrt()) / a.period).round() as i64).clamp(1, 4096);
            est += &format!("window = {win}\n");
        }
        if let Some(b) = envf("BANK_P") {
            let lam = (-a.period / (b * per_at(hi))).exp();
            est += &format!("bank_forgetting = {lam:e}\n");
        }
        if let Some(g) = envf("GSL") {
            est += &format!("gamma_step_limit = {g:e}\n");
        }
        text += &format!("[estimator]\n{est}");
        text += &extra;
        let name = format!("arm{seed}.toml");
        let m = match model_derive::Model::from_str_named(&text, &name, "arm") {
            Ok(m) => m,
            Err(e) => {
                println!("arm{seed}: MODEL {e}");
                cases += 5 * dampings.len();
                continue;
            }
        };
        let d = match estimator_codegen::discretize_default(&m) {
            Ok(d) => d,
            Err(e) => {
                println!("arm{seed}: DERIVE {e}");
                cases += 5 * dampings.len();
                continue;
            }
        };
        let mut line = format!(
            "arm{seed} ({} n={} T={} w1={:.2}):",
            a.material.as_str(),
            a.masses,
            a.period,
            a.omega1
        );
        for &p in &a.payloads {
            let ei = a.youngs_modulus * a.second_moment;
            let w1 = (3.0 * ei / (a.length.powi(3) * (p + 33.0 / 140.0 * a.beam_mass))).sqrt();
            let per = 2.0 * std::f64::consts::PI / w1;
            for &z in &dampings {
                let beam = simulator::Beam {
                    length: a.length,
                    ei: ei * eoff,
                    beam_mass: a.beam_mass,
                };
                let mut plant = PlantConfig::new(beam, p, PlantKind::Distributed(5));
                plant.modal_damping = z;
                plant.motor_time_constant = a.motor_time_constant;
                let mk = |nv: f64| Scenario {
                    plant,
                    reference: Reference::Ramp { rate: 1.0 },
                    duration: 6.0 * per,
                    measurement: Measurement {
                        noise_variance: nv,
                        seed: seed * 7 + 1,
                        encoder_step: Some(7e-5),
                    },
                    outer: Loop::Open,
                    stop_at_convergence: true,
                    fault: None,
                };
                let clean = run::<f64>(
                    &d,
                    &Scenario {
                        stop_at_convergence: false,
                        ..mk(0.0)
                    },
                    None,
                    true,
                )
                .unwrap();
                let peak = clean
                    .rows
                    .iter()
                    .map(|r| r.gamma_c.abs())
                    .fold(0.0, f64::max);
                let s = 0.015 * peak;
                let o = run::<f64>(&d, &mk(s * s), None, false).unwrap();
                cases += 1;
                let err = 100.0 * (o.estimate_kg - p) / p;
                if o.converged {
                    conv += 1;
                    if err.abs() <= 1.0 {
                        ok1 += 1;
                    }
                    if err.abs() > 10.0 {
                        wrong += 1;
                    }
                    let tp = o.time_s.unwrap() / per;
                    if tp <= 1.5 {
                        fast += 1;
                    }
                    line += &format!(" {err:+.2}%@{tp:.2}P");
                } else {
                    line += &format!(" NC({err:+.1}%)");
                }
            }
        }
        println!("{line}");
    }
    println!(
        "cases {cases}: within 1 % {ok1}, converged {conv}, within 1.5 P {fast}, wrong >10 % {wrong}"
    );
}
