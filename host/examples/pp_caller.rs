use flexid_host::pickplace::Rearm;
fn main() {
    let mut m = flexid_host::reproduce::load("lab_arm").unwrap();
    if let Ok(v) = std::env::var("ZETA") {
        m.beam.damping = model_derive::Damping::Known(vec![v.parse().unwrap()]);
    }
    if let Ok(v) = std::env::var("REL") {
        m.estimator.relative_limit = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("WIN") {
        m.estimator.window = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("BF") {
        m.estimator.bank_forgetting = v.parse().unwrap();
    }
    let d = estimator_codegen::discretize_default(&m).unwrap();
    let n: u64 = std::env::args().nth(1).map_or(10, |s| s.parse().unwrap());
    let (mut errs, mut delays, mut os, mut faults, mut rej) =
        (Vec::new(), Vec::new(), Vec::new(), 0, 0);
    for seed in 1..=n {
        let per: f64 = std::env::var("PER").map_or(2.0, |v| v.parse().unwrap());
        let mut sched = flexid_host::tablepp::cycle(seed, false);
        for (i, r) in sched.iter_mut().enumerate() {
            r.t = i as f64 * per;
        }
        let mut plant =
            simulator::PlantConfig::new(m.plant_beam(), 0.06, simulator::PlantKind::Distributed(5));
        plant.modal_damping = 0.01;
        let meas = simulator::Measurement {
            noise_variance: 1e-5,
            seed,
            encoder_step: Some(7e-5),
        };
        let o = flexid_host::pickplace::run::<f64>(
            &d,
            &plant,
            &sched,
            12.0 * per,
            &meas,
            Rearm::Caller,
            false,
        )
        .unwrap();
        if o.fault_s.is_some() {
            faults += 1;
        }
        rej += o.rejected;
        for (i, mv) in o.moves.iter().enumerate() {
            if mv.error_pct.unwrap_or(0.0).abs() > 2.5 {
                let p = &o.moves[i.saturating_sub(1)];
                eprintln!(
                    "seed {seed} move {i}: {:.1} g -> {:.1} g err {:.2} delay {:?} prev settle {:?} prev os {:.2}",
                    p.payload_kg * 1e3,
                    mv.payload_kg * 1e3,
                    mv.error_pct.unwrap(),
                    mv.identified_at_s.map(|t| t - mv.start_s),
                    p.settling_s,
                    p.overshoot_pct
                );
            }
            errs.push(mv.error_pct.unwrap_or(f64::NAN));
            delays.push(mv.identified_at_s.map_or(f64::INFINITY, |t| t - mv.start_s));
            if i > 0 {
                os.push(mv.overshoot_pct);
            }
        }
    }
    let mut ae: Vec<f64> = errs.iter().map(|e| e.abs()).collect();
    ae.sort_by(f64::total_cmp);
    delays.sort_by(f64::total_cmp);
    os.sort_by(f64::total_cmp);
    let q = |v: &Vec<f64>, p: f64| v[((p * v.len() as f64) as usize).min(v.len() - 1)];
    let mean = errs.iter().sum::<f64>() / errs.len() as f64;
    println!(
        "{} moves, {faults} faulted cycles, {rej} rejected samples: |err| p50 {:.2} p95 {:.2} max {:.2} (mean signed {:.2}); within 1%: {}; delay p50 {:.3} p95 {:.3} max {:.3}, within 0.5 s: {}; overshoot (moves 2..) p95 {:.2} max {:.2}",
        errs.len(),
        q(&ae, 0.5),
        q(&ae, 0.95),
        ae.last().unwrap(),
        mean,
        ae.iter().filter(|e| **e <= 1.0).count(),
        q(&delays, 0.5),
        q(&delays, 0.95),
        delays.last().unwrap(),
        delays.iter().filter(|d| **d <= 0.5).count(),
        q(&os, 0.95),
        os.last().unwrap()
    );
}
#[allow(dead_code)]
pub fn worst() {}
