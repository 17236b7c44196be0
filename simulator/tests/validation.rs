//! Bad configurations are errors, never panics.

mod common;
use common::*;
use flexid_simulator::{
    Beam, MAX_ORDER, PlantConfig, PlantKind, SimError, Simulation, gamma_c_response,
    natural_frequencies,
};

#[test]
fn invalid_configurations_are_rejected() {
    let good = table1(0.06082, PlantKind::Single);
    let b = Beam::TABLE1;
    let bad: Vec<PlantConfig> = vec![
        PlantConfig {
            kind: PlantKind::Lumped(0),
            ..good
        },
        PlantConfig {
            kind: PlantKind::Distributed(0),
            ..good
        },
        PlantConfig {
            kind: PlantKind::Lumped(MAX_ORDER + 1),
            ..good
        },
        PlantConfig {
            kind: PlantKind::Distributed(MAX_ORDER + 1),
            ..good
        },
        PlantConfig {
            payload: 0.0,
            ..good
        },
        PlantConfig {
            payload: -0.1,
            ..good
        },
        PlantConfig {
            payload: f64::NAN,
            ..good
        },
        PlantConfig {
            payload: 0.0,
            kind: PlantKind::Lumped(3),
            ..good
        },
        PlantConfig {
            payload: -1e-3,
            kind: PlantKind::Distributed(2),
            ..good
        },
        PlantConfig {
            beam: Beam { length: 0.0, ..b },
            ..good
        },
        PlantConfig {
            beam: Beam {
                length: f64::INFINITY,
                ..b
            },
            ..good
        },
        PlantConfig {
            beam: Beam { ei: -1.0, ..b },
            ..good
        },
        PlantConfig {
            beam: Beam { ei: f64::NAN, ..b },
            ..good
        },
        PlantConfig {
            beam: Beam {
                beam_mass: -1.0,
                ..b
            },
            ..good
        },
        PlantConfig {
            beam: Beam {
                beam_mass: 0.0,
                ..b
            },
            kind: PlantKind::Lumped(2),
            ..good
        },
        PlantConfig {
            beam: Beam {
                beam_mass: 0.0,
                ..b
            },
            kind: PlantKind::Distributed(2),
            ..good
        },
        PlantConfig {
            modal_damping: -0.1,
            ..good
        },
        PlantConfig {
            modal_damping: f64::NAN,
            ..good
        },
        PlantConfig {
            motor_time_constant: 0.0,
            ..good
        },
        PlantConfig {
            motor_time_constant: f64::NAN,
            ..good
        },
    ];
    for cfg in &bad {
        let e = Simulation::new(cfg, T).err();
        assert!(e.is_some(), "accepted {cfg:?}");
        assert!(!e.unwrap().to_string().is_empty());
        assert!(natural_frequencies(cfg).is_err());
        assert!(gamma_c_response(cfg, 10.0).re.is_nan());
    }
    for period in [0.0, -T, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            Simulation::new(&good, period),
            Err(SimError::InvalidParameter { name: "period", .. })
        ));
    }
    assert!(gamma_c_response(&good, -1.0).re.is_nan());
}

#[test]
fn edge_configurations_are_accepted() {
    let b = Beam::TABLE1;
    // massless beam for the models that ignore or need no beam mass
    let massless = Beam {
        beam_mass: 0.0,
        ..b
    };
    assert!(Simulation::new(&PlantConfig::new(massless, 0.05, PlantKind::Single), T).is_ok());
    assert!(Simulation::new(&PlantConfig::new(massless, 0.05, PlantKind::Lumped(1)), T).is_ok());
    // bare cantilever, a nearly massless beam, a heavy beam, the largest orders
    for cfg in [
        PlantConfig::new(b, 0.0, PlantKind::Distributed(4)),
        PlantConfig::new(
            Beam {
                beam_mass: 1e-9,
                ..b
            },
            0.2,
            PlantKind::Distributed(2),
        ),
        PlantConfig::new(
            Beam {
                beam_mass: 10.0,
                ..b
            },
            0.02,
            PlantKind::Distributed(3),
        ),
        PlantConfig::new(b, 0.02, PlantKind::Lumped(MAX_ORDER)),
        PlantConfig::new(b, 0.02, PlantKind::Distributed(MAX_ORDER)),
    ] {
        let w = natural_frequencies(&cfg).unwrap();
        assert!(w.windows(2).all(|p| p[0] < p[1]), "{cfg:?}");
        let mut sim = Simulation::new(&cfg, T).unwrap();
        for _ in 0..100 {
            sim.advance(0.1, 0.1);
        }
        let s = sim.sample();
        assert!(
            s.gamma_c.is_finite() && s.theta_t.is_finite(),
            "{cfg:?}: {s:?}"
        );
    }
}
