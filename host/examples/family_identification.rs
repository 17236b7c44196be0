//! Identification on the family of arms (`flexid_host::armident`), every
//! case printed: each arm's file gives the beam and the sampling period
//! only; its five payloads × the dampings `ZS` (unknown to the file), open
//! loop on distributed:5 with Γc noise at 1.5 % of the peak and encoder
//! steps. Prints each case's error and time to converge in first-mode
//! periods (NC: not converged; `!k`: k faults), then the summary and the
//! goals missed.
//!
//! ```sh
//! cargo run --release -p flexid-host --example family_identification -- 0 20
//! ```
//!
//! Knobs (environment): `ZS` the plant's dampings (default 0,0.013,0.03);
//! `EOFF` the plant's EI over the file's (default 1); `F32` runs the
//! estimator in f32; `OFFSET` a gauge offset on Γc, a share of the peak
//! |Γc| (default 0); `GAUGE_OFFSET` = `estimate` or `none` writes
//! `[sensors] gauge_offset` into each arm's file (default: not written).
use flexid_host::armident::{Conditions, cases, goals_missed, summarise};
use flexid_host::family::arm;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let from: u64 = args.get(1).map_or(0, |s| s.parse().expect("FROM: a seed"));
    let to: u64 = args.get(2).map_or(20, |s| s.parse().expect("TO: a seed"));
    let mut c = Conditions::default();
    if let Ok(v) = std::env::var("ZS") {
        c.dampings = v
            .split(',')
            .map(|x| x.parse().expect("ZS: dampings, comma-separated"))
            .collect();
    }
    if let Ok(v) = std::env::var("EOFF") {
        c.ei_factor = v.parse().expect("EOFF: a factor");
    }
    c.f32 = std::env::var("F32").is_ok();
    if let Ok(v) = std::env::var("OFFSET") {
        c.offset_share = v.parse().expect("OFFSET: a share of the peak");
    }
    if let Ok(v) = std::env::var("GAUGE_OFFSET") {
        c.gauge_offset = Some(match v.as_str() {
            "estimate" => model_derive::model::GaugeOffset::Estimate,
            "none" => model_derive::model::GaugeOffset::None,
            _ => panic!("GAUGE_OFFSET: estimate or none"),
        });
    }
    let mut all = Vec::new();
    for seed in from..to {
        let a = arm(seed);
        let mut line = format!(
            "arm{seed} ({} n={} T={} w1={:.2}):",
            a.material.as_str(),
            a.masses,
            a.period,
            a.omega1
        );
        match cases(&a, &c) {
            Ok(cs) => {
                for k in &cs {
                    let faults = if k.faults > 0 {
                        format!("!{}", k.faults)
                    } else {
                        String::new()
                    };
                    match k.time_periods {
                        Some(t) if k.converged => {
                            line += &format!(" {:+.2}%@{t:.2}P{faults}", k.error_pct)
                        }
                        _ => line += &format!(" NC({:+.1}%){faults}", k.error_pct),
                    }
                }
                all.extend(cs);
            }
            Err(e) => line += &format!(" not run: {e}"),
        }
        println!("{line}");
    }
    let s = summarise(&all);
    println!(
        "cases {}: within 1 % {}, within 3 bounds {}, converged {}, within 1.5 P {}, faulted {}, wrong >10 % without a fault {}, rms/bound {:?}",
        s.cases,
        s.within_1pct,
        s.within_3_bounds,
        s.converged,
        s.within_1_5_periods,
        s.faulted,
        s.wrong_without_fault,
        s.rms_over_bound
    );
    for m in goals_missed(&s) {
        println!("goal missed: {m}");
    }
}
