//! What an arm can reach: the fastest verified settling time, found by the
//! design itself, named in the error of a file that asks for less, and a
//! table that verifies when the file asks for it.

use flexid_estimator_codegen::controller::{
    design_controller, fastest_settling_time, ladder, observer_ltr, suggested_settling_time,
};
use flexid_estimator_codegen::{discretize_default, resolve_fastest};
use model_derive::Model;

fn lab_arm(settling_time: &str) -> Model {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/lab_arm.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let text = text.replace(
        "settling_time = 1.0 ",
        &format!("settling_time = {settling_time} "),
    );
    Model::from_str_named(&text, "models/fast.toml", "fast").unwrap()
}

#[test]
fn a_settling_time_too_short_names_the_fastest_verified_one_and_that_one_verifies() {
    // 0.2 s < 16 α: the paper rule has no table at all.
    let e = design_controller(&lab_arm("0.2"))
        .expect_err("t_s = 0.2 s cannot be met")
        .to_string();
    assert!(e.contains("too short"), "{e}");
    let ts = suggested_settling_time(&e).unwrap_or_else(|| panic!("no suggestion in: {e}"));
    assert!(
        e.contains(&format!(
            "key `controller.settling_time`: settling_time = {ts} is the fastest verified for this arm"
        )),
        "{e}"
    );
    // It is on the ladder, within the file's request of 1 s (which is
    // verified), and a file that asks for it gets its table.
    assert!(ladder(&lab_arm("0.2")).contains(&ts), "{ts}");
    assert!(ts > 0.2 && ts <= 1.0, "{ts}");
    let d = design_controller(&lab_arm(&format!("{ts}")))
        .unwrap_or_else(|e| panic!("the suggested {ts} s fails: {e}"))
        .expect("a table");
    assert!(d.rows.iter().all(|r| r.ok()) && d.nominal.ok());
    // The ladder's step below it does not verify (it is the fastest).
    let below: Vec<f64> = ladder(&lab_arm("0.2"))
        .into_iter()
        .filter(|&t| t < ts)
        .collect();
    if let Some(&prev) = below.last() {
        assert!(
            design_controller(&lab_arm(&format!("{prev}"))).is_err(),
            "{prev} s verifies too"
        );
    }
}

#[test]
fn a_verified_file_reaches_at_least_its_own_settling_time() {
    let m = lab_arm("1.0");
    let ts = fastest_settling_time(&m)
        .unwrap()
        .expect("lab_arm verifies at 1 s");
    assert!(ts <= 1.0, "{ts}");
}

#[test]
fn a_recovery_observer_has_stable_error_dynamics_and_reports_its_slowest_pole() {
    let m = lab_arm("1.0");
    let c = m.controller.as_ref().unwrap();
    for q in [1e-2, 1e4, 1e8] {
        let o = observer_ltr(
            m.beam.stiffness,
            m.beam.length,
            0.06082,
            c.motor_time_constant,
            m.period,
            100.0,
            q,
            1e-2,
        )
        .expect("a recovery observer");
        let phi = nalgebra::SMatrix::<f64, 6, 6>::from_fn(|i, j| o.phi[i][j]);
        let mut lc = nalgebra::SMatrix::<f64, 6, 6>::zeros();
        for i in 0..6 {
            lc[(i, 0)] = o.gain[i][0];
            lc[(i, 5)] = o.gain[i][1];
        }
        let err = (nalgebra::SMatrix::<f64, 6, 6>::identity() - lc) * phi;
        let radius = err
            .complex_eigenvalues()
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max);
        assert!(radius < 1.0, "q = {q}: spectral radius {radius}");
        // Its slowest pole, as reported, is one of the error dynamics'.
        let slowest = (-o.zeta_d * o.omega_d * m.period).exp();
        assert!(
            err.complex_eigenvalues()
                .iter()
                .any(|z| (z.norm() - slowest).abs() < 1e-9),
            "q = {q}: ω_d = {}, ζ_d = {}",
            o.omega_d,
            o.zeta_d
        );
        assert_eq!(o.recovery, Some([q, 1e-2]));
    }
}

#[test]
fn settling_time_fastest_designs_for_the_fastest_verified_one() {
    let m = lab_arm("\"fastest\"");
    assert!(m.controller.as_ref().unwrap().settling_time_fastest);
    let want = fastest_settling_time(&m)
        .unwrap()
        .expect("lab_arm reaches one");
    let r = resolve_fastest(&m).unwrap().expect("resolved");
    let c = r.controller.as_ref().unwrap();
    assert_eq!(c.settling_time, want);
    assert!(!c.settling_time_fastest);
    // The discretised model carries it, and its table verifies there.
    let d = discretize_default(&m).unwrap();
    assert_eq!(d.model.controller.as_ref().unwrap().settling_time, want);
    let design = d.controller().unwrap().expect("a table");
    assert!(design.nominal.ok() && design.rows.iter().all(|r| r.ok()));
    // A file that gives its settling time has nothing to resolve.
    assert!(resolve_fastest(&lab_arm("1.0")).unwrap().is_none());
}
