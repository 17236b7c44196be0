//! The controller's design verdict on family arms, one line per arm: the
//! structure asked for, whether the whole table is designed and verified
//! at the requested settling time (`design_table(…, false)`, as
//! `design_controller` designs it), the time the design took and the first
//! failing check.
//!
//! ```sh
//! cargo run --release -p flexid-host --example controller_family -- 0 40
//! STRUCTURE=observer cargo run --release -p flexid-host --example controller_family -- 0 40
//! ```
//!
//! Knobs (environment): `STRUCTURE` (`modal`, the default here, `observer`
//! or `paper`), `EARLY=1` (the verdict of `fastest_settling_time`'s
//! ladder instead: the first verified Γc low-pass, the first grid only), `FASTEST=1` (for an arm that fails, the fastest
//! verified settling time of the ladder, and the time its search took).

use std::time::Instant;

fn main() {
    let args: Vec<u64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("seeds: FROM TO"))
        .collect();
    let (from, to) = (
        args.first().copied().unwrap_or(0),
        args.get(1).copied().unwrap_or(10),
    );
    let structure = std::env::var("STRUCTURE").unwrap_or_else(|_| "modal".into());
    let full = !std::env::var("EARLY").is_ok_and(|v| v == "1");
    let fastest = std::env::var("FASTEST").is_ok_and(|v| v == "1");
    let (mut verified, mut reasonable, mut total_s) = (0, 0, 0.0);
    for seed in from..to {
        let a = flexid_host::family::arm(seed);
        // The file's last section is `[controller]`.
        let text = format!("{}structure = \"{structure}\"\n", a.toml());
        let model = match model_derive::Model::from_str_named(&text, "arm.toml", &a.name()) {
            Ok(m) => m,
            Err(e) => {
                println!("arm {seed:3}: the file does not parse: {e}");
                continue;
            }
        };
        let t0 = Instant::now();
        let r = if full {
            estimator_codegen::controller::design_table(&model, false)
        } else {
            estimator_codegen::controller::design_table(&model, true)
        };
        let s = t0.elapsed().as_secs_f64();
        total_s += s;
        reasonable += usize::from(a.reasonable());
        let verdict = match &r {
            Ok(_) => {
                verified += 1;
                "verified".to_string()
            }
            Err(e) => {
                let e = e.to_string();
                if fastest {
                    let t1 = Instant::now();
                    let f = estimator_codegen::controller::fastest_settling_time(&model);
                    let s1 = t1.elapsed().as_secs_f64();
                    total_s += s1;
                    println!(
                        "arm {seed:3}: fastest verified t_s {:?} (requested {:.3}), searched in {s1:.1} s",
                        f.ok().flatten(),
                        a.settling_time
                    );
                }
                let short = e.split_once(": ").map_or(e.as_str(), |(_, r)| r);
                format!("FAILS {}", &short[..short.len().min(700)])
            }
        };
        println!(
            "arm {seed:3}: n {} ω₁ {:7.2} T {:.0e} α {:.3} t_s {:.3} ({:.2} P){} {s:7.2} s  {verdict}",
            a.masses,
            a.omega1,
            a.period,
            a.motor_time_constant,
            a.settling_time,
            a.settling_time * a.omega1 / (2.0 * std::f64::consts::PI),
            if a.reasonable() { "" } else { " unreasonable" },
        );
    }
    println!(
        "{structure}: {verified} of {} verified ({reasonable} reasonable), {total_s:.1} s in all",
        to - from
    );
}
