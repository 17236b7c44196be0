//! Per-sample cost of `Simulation::advance` (and of a whole Monte-Carlo
//! inner step: advance + sample + measure), release mode:
//!
//! `cargo run --release -p flexid-simulator --example advance_cost`

use std::hint::black_box;
use std::time::Instant;

use flexid_simulator::{Beam, Measurement, PlantConfig, PlantKind, Reference, Sensor, Simulation};

fn main() {
    let period = 0.002;
    let runs = 2_000;
    let steps = 1_000;
    let r = Reference::Ramp { rate: 1.0 };
    for kind in [
        PlantKind::Single,
        PlantKind::Lumped(2),
        PlantKind::Distributed(3),
        PlantKind::Lumped(8),
        PlantKind::Distributed(32),
    ] {
        let cfg = PlantConfig::new(Beam::TABLE1, 0.06082, kind);
        let mut sim = Simulation::new(&cfg, period).unwrap();
        let builds = 200;
        let t0 = Instant::now();
        for _ in 0..builds {
            black_box(Simulation::new(black_box(&cfg), period).unwrap());
        }
        let build = t0.elapsed().as_secs_f64() / builds as f64;

        // advance alone
        let t0 = Instant::now();
        for _ in 0..runs {
            sim.reset();
            for k in 0..steps {
                let t = k as f64 * period;
                sim.advance(black_box(r.at(t)), black_box(r.at(t + period)));
            }
            black_box(sim.sample());
        }
        let adv = t0.elapsed().as_secs_f64() / (runs * steps) as f64;

        // advance + sample + noisy measurement
        let mut sensor = Sensor::new(&Measurement {
            noise_variance: 1e-5,
            seed: 1,
            encoder_step: Some(7e-5),
        });
        let mut acc = 0.0;
        let t0 = Instant::now();
        for _ in 0..runs {
            sim.reset();
            for k in 0..steps {
                let t = k as f64 * period;
                sim.advance(r.at(t), r.at(t + period));
                let (th, gc) = sensor.measure(&sim.sample());
                acc += th + gc;
            }
        }
        black_box(acc);
        let full = t0.elapsed().as_secs_f64() / (runs * steps) as f64;
        println!(
            "{:>16}: build {:>8.1} µs, advance {:>6.1} ns/sample, advance+sample+measure {:>6.1} ns/sample",
            format!("{kind:?}"),
            build * 1e6,
            adv * 1e9,
            full * 1e9
        );
    }
}
