//! A realistic input trajectory: the §4.1 open-loop maneuver (1 rad/s ramp
//! through the motor loop) on the model's own beam as a lumped plant with
//! its n masses, at the model's period, with the §4.4 noise (variance 1e−5
//! (N m)² on Γc, seed 1). Every variant of a benchmark sees the same samples.

use estimator_codegen::Discretized;
use simulator::{Measurement, PlantConfig, PlantKind, Reference, Sensor, Simulation};

/// The payload used for the trajectory: the model's nominal payload, else
/// the paper's nominal 60.82 g.
pub fn payload(d: &Discretized) -> f64 {
    d.model
        .controller
        .as_ref()
        .map_or(0.06082, |c| c.nominal_payload)
}

/// `len` measured samples (θm, Γc) of the maneuver.
pub fn trajectory(d: &Discretized, len: usize) -> Vec<(f64, f64)> {
    let m = &d.model;
    let kind = if m.beam.masses == 1 {
        PlantKind::Single
    } else {
        PlantKind::Lumped(m.beam.masses)
    };
    let beam = m.plant_beam();
    let cfg = PlantConfig::new(beam, payload(d), kind);
    let mut sim = Simulation::new(&cfg, m.period).expect("plant");
    let mut sensor = Sensor::new(&Measurement {
        noise_variance: 1e-5,
        seed: 1,
        encoder_step: None,
    });
    let r = Reference::Ramp { rate: 1.0 };
    let mut out = Vec::with_capacity(len);
    for k in 0..len {
        out.push(sensor.measure(&sim.sample()));
        let t = k as f64 * m.period;
        sim.advance(r.at(t), r.at(t + m.period));
    }
    out
}
