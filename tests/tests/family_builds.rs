//! Every arm of the seeded family builds, in f32 and in f64: its file as a
//! new user writes it (the beam and the sampling period only,
//! `flexid::family::Arm::estimator_toml`) is derived, discretised and
//! generated as `runtime`'s build script does it, and no path or bank
//! section is refused (the f32 pole check included: the slowest arms put
//! their filters' poles closest to z = 1).

use estimator_codegen::{discretize_default, generate};
use flexid::family::arm;
use model_derive::model::Model;

#[test]
fn every_family_arm_generates_its_f32_and_f64_code() {
    let arms: u64 = std::env::var("FLEXID_FAMILY_ARMS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100);
    let mut refused = Vec::new();
    for seed in 0..arms {
        let a = arm(seed);
        let text = a.estimator_toml();
        let name = format!("family_arm_{seed}");
        let result = Model::from_str_named(&text, &format!("{name}.toml"), &name)
            .map_err(|e| e.to_string())
            .and_then(|m| discretize_default(&m).map_err(|e| e.to_string()))
            .and_then(|d| generate(&[d]).map_err(|e| e.to_string()));
        match result {
            Ok(code) => {
                // Both sample types, and the bank, are in the module.
                assert!(code.contains("pub mod f32"), "arm {seed}: no f32 module");
                assert!(code.contains("pub mod f64"), "arm {seed}: no f64 module");
                assert!(code.contains("pub const BANK:"), "arm {seed}: no bank");
            }
            Err(e) => refused.push(format!("arm {seed} (ω₁ = {:.2} rad/s): {e}", a.omega1)),
        }
    }
    assert!(
        refused.is_empty(),
        "{} refused:\n{}",
        refused.len(),
        refused.join("\n")
    );
}
