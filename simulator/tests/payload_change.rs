//! `Simulation::set_payload`: a payload picked up or put down mid-run keeps
//! the arm's state continuous.

use flexid_simulator::{Beam, PlantConfig, PlantKind, Simulation};

fn table1_beam() -> Beam {
    Beam::from_stiffness(0.7, 1.5919714285714288, 0.0069)
}

fn moving(kind: PlantKind, payload: f64) -> Simulation {
    let mut cfg = PlantConfig::new(table1_beam(), payload, kind);
    cfg.modal_damping = 0.01;
    let mut sim = Simulation::new(&cfg, 0.002).unwrap();
    // 0.3 s of a 1 rad/s ramp: the beam bent and vibrating.
    for k in 0..150 {
        let t = k as f64 * 0.002;
        sim.advance(t, t + 0.002);
    }
    sim
}

/// The same payload again: the state is unchanged (the projection onto the
/// same modes is the identity, to quadrature rounding).
#[test]
fn the_same_payload_changes_nothing() {
    for kind in [
        PlantKind::Single,
        PlantKind::Lumped(4),
        PlantKind::Distributed(5),
    ] {
        let mut sim = moving(kind, 0.06082);
        let before = sim.modal_state().to_vec();
        let s0 = sim.sample();
        sim.set_payload(0.06082).unwrap();
        // Relative to the largest entry of the state (the modes' scales differ).
        let scale = before.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        for (a, b) in before.iter().zip(sim.modal_state()) {
            for i in 0..2 {
                assert!(
                    (a[i] - b[i]).abs() <= 1e-10 * scale,
                    "{kind:?}: {a:?} -> {b:?}"
                );
            }
        }
        assert_eq!(sim.sample().t, s0.t);
        assert_eq!(sim.sample().theta_m, s0.theta_m);
    }
}

/// Another payload: θm and the tip deflection are continuous (the single
/// and lumped models exactly; the distributed beam's five modes to 1e-3 of
/// the deflection), and the torque changes only as the new modes carry the
/// same field.
#[test]
fn a_new_payload_keeps_the_deflection() {
    for (kind, tol) in [
        (PlantKind::Single, 1e-12),
        (PlantKind::Lumped(4), 1e-12),
        (PlantKind::Distributed(5), 1e-3),
    ] {
        let mut sim = moving(kind, 0.06082);
        let s0 = sim.sample();
        sim.set_payload(0.19992).unwrap();
        let s1 = sim.sample();
        assert_eq!(s1.theta_m, s0.theta_m);
        assert_eq!(s1.theta_m_dot, s0.theta_m_dot);
        let (d0, d1) = (s0.theta_t - s0.theta_m, s1.theta_t - s1.theta_m);
        assert!(
            (d1 - d0).abs() <= tol * d0.abs(),
            "{kind:?}: tip deflection {d0:e} -> {d1:e}"
        );
        assert_eq!(sim.config().payload, 0.19992);
        // The run goes on.
        sim.advance(0.3, 0.302);
        assert!(sim.sample().gamma_c.is_finite());
    }
}

/// An invalid payload is refused and the plant is unchanged.
#[test]
fn an_invalid_payload_is_refused() {
    let mut sim = moving(PlantKind::Single, 0.06082);
    let before = sim.modal_state().to_vec();
    assert!(sim.set_payload(-1.0).is_err());
    assert!(sim.set_payload(f64::NAN).is_err());
    assert_eq!(sim.modal_state(), &before[..]);
}
