//! A `[controller]` that cannot be met costs that model its controller
//! only: the model discretises, its generated module keeps the estimator
//! and says why it has no `adaptive()`, and the other models are untouched.

use flexid_estimator_codegen::{discretize_default, generate};
use model_derive::Model;

fn models_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models")
}

#[test]
fn an_unmet_controller_leaves_the_estimator_and_the_other_models() {
    let lab = std::fs::read_to_string(models_dir().join("lab_arm.toml")).unwrap();
    // t_s = 0.2 s is too short for α = 0.02 s.
    let text = lab.replace("settling_time = 1.0", "settling_time = 0.2");
    let bad = Model::from_str_named(&text, "models/short.toml", "short").unwrap();
    let bad = {
        let mut m = bad;
        m.name = "short".into();
        m
    };
    let d = discretize_default(&bad).expect("the estimator does not need the controller");
    assert!(
        !d.controller_is_designed(),
        "designed before it was asked for"
    );
    let e = d
        .controller()
        .expect_err("t_s = 0.2 s cannot be met")
        .to_string();
    assert!(
        e.contains("models/short.toml") && e.contains("too short"),
        "{e}"
    );
    let other = Model::from_path(&models_dir().join("lab_arm_two_mass.toml")).unwrap();
    let ds = vec![d, discretize_default(&other).unwrap()];
    let src = generate(&ds).expect("the runtime is generated");
    let short =
        &src[src.find("pub mod short").unwrap()..src.find("pub mod lab_arm_two_mass").unwrap()];
    assert!(short.contains("CONTROLLER_ERROR") && short.contains("too short"));
    assert!(!short.contains("fn adaptive"));
    assert!(
        short.contains("pub const fn estimator"),
        "the estimator is generated"
    );
    // The registry knows it has no controller.
    assert!(src.contains("Self::short(_) => None"), "registry");
}
