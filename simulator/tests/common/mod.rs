// Shared helpers for the integration tests (included with `mod common;`).
#![allow(dead_code)]

use flexid_simulator::{Beam, PlantConfig, PlantKind};

pub const T: f64 = 0.002;

pub fn table1(payload: f64, kind: PlantKind) -> PlantConfig {
    PlantConfig::new(Beam::TABLE1, payload, kind)
}

pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}
