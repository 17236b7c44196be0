//! The modal structure: the placement puts the poles where it is asked to
//! at a short period, a one-mode row leaves the modal states alone, and on
//! an arm the one-mode design verifies no table for, the modal design
//! verifies one whose rows damp the second mode through their feedback.

use flexid_estimator_codegen::controller::{
    OBSERVER_STATES, ONE_MODE_STATES, SampledPlants, design_controller, design_table, observer,
    observer_controller, prefilter, verify_on,
};
use flexid_estimator_codegen::modal::{MODAL_MODES, modal_model, mode_index, place, target_poles};
use model_derive::{Model, Structure};
use nalgebra::{Complex, DMatrix, DVector};

fn steel_rod(structure: &str) -> Model {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/arms/steel_rod.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let text = text.replace(
        "structure = \"modal\"",
        &format!("structure = \"{structure}\""),
    );
    Model::from_str_named(&text, "tests/arms/steel_rod.toml", "steel_rod").unwrap()
}

/// Ackermann in delta-operator form on the sampled modal model: every
/// pole of Φ − ΓK within 1e-6 (relative, in s) of its target, at T = 0.5,
/// 1 and 2 ms, where Ackermann on Φ itself is singular to working
/// precision.
#[test]
fn placement_hits_every_pole_at_a_short_period() {
    for period in [5e-4, 1e-3, 2e-3] {
        let mut m = steel_rod("modal");
        m.period = period;
        let alpha = m.controller.as_ref().unwrap().motor_time_constant;
        for payload in [0.1427, 0.513] {
            let mm = modal_model(&m, payload, alpha, MODAL_MODES, 20.0).expect("model");
            assert_eq!(mm.order(), OBSERVER_STATES);
            let poles = target_poles(&m, &mm, 10.0, 1.0 / alpha, 0.1);
            let k = place(&mm, &poles, period).expect("placed");
            assert_eq!((k[4], k[5]), (0.0, 0.0), "no feedback on the low-pass");
            // The plant part's closed loop (all but the low-pass states).
            let idx: Vec<usize> = (0..mm.order()).filter(|&i| i != 4 && i != 5).collect();
            let phi = DMatrix::from_fn(idx.len(), idx.len(), |i, j| mm.phi[(idx[i], idx[j])]);
            let gam = DVector::from_fn(idx.len(), |i, _| mm.gamma[idx[i]]);
            let kp = DMatrix::from_fn(1, idx.len(), |_, j| k[idx[j]]);
            let got: Vec<Complex<f64>> = (&phi - &gam * &kp)
                .complex_eigenvalues()
                .iter()
                .map(|z| z.ln() / period)
                .collect();
            for z in &poles {
                let s = z.ln() / period;
                let miss = got
                    .iter()
                    .map(|g| (g - s).norm())
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    miss <= 1e-6 * s.norm(),
                    "T = {period}, {payload} kg: {s} missed by {miss}"
                );
            }
        }
    }
}

/// The one-mode design's observer fills six states and leaves the rest
/// (and the feedback) zero, so the runtime's eight-state update computes
/// what a six-state one did.
#[test]
fn a_one_mode_row_leaves_the_modal_states_at_zero() {
    let o = observer(104.46, 0.6479, 0.27, 0.02457, 2e-3, 20.0, 15.0, 0.7).unwrap();
    assert_eq!(o.order, ONE_MODE_STATES);
    for i in 0..OBSERVER_STATES {
        assert_eq!(o.feedback[i], 0.0);
        for j in 0..OBSERVER_STATES {
            if i >= ONE_MODE_STATES || j >= ONE_MODE_STATES {
                assert_eq!(o.phi[i][j], 0.0);
            }
        }
        if i >= ONE_MODE_STATES {
            assert_eq!((o.gamma[i], o.gain[i]), (0.0, [0.0; 2]));
        }
    }
    // And its controller has the six states (and the low-pass's two).
    let pf = prefilter(20.0, 2e-3);
    let g = model_derive::gains::Gains { kp: -0.9, kv: 0.01 };
    assert_eq!(
        observer_controller(g, &o, &pf).a.nrows(),
        ONE_MODE_STATES + 2
    );
}

/// The steel rod: the one-mode design verifies no table at its settling
/// time; the modal one does, every row verified on the distributed beam
/// (E nominal and ±5 %, both ends of the delay range), the nominal row at
/// every payload, and every row's feedback acting on the second mode.
#[test]
fn the_modal_design_verifies_an_arm_the_one_mode_design_cannot() {
    assert!(design_table(&steel_rod("observer"), true).is_err());
    let m = steel_rod("modal");
    assert_eq!(m.controller.as_ref().unwrap().structure, Structure::Modal);
    let d = design_controller(&m)
        .unwrap_or_else(|e| panic!("{e}"))
        .expect("a table");
    assert_eq!(d.rows.len(), 5);
    let i2 = mode_index(1);
    for (i, row) in std::iter::once(&d.nominal).chain(&d.rows).enumerate() {
        assert!(row.ok(), "{} kg", row.payload);
        let plants: Vec<&str> = row.checks.iter().map(|c| c.plant.as_str()).collect();
        for p in ["distributed:5", "distributed:5 E-5%", "distributed:5 E+5%"] {
            assert!(plants.contains(&p), "{plants:?}");
        }
        assert!(row.checks.iter().any(|c| c.delay_s > 0.0));
        let o = row.observer.as_ref().unwrap();
        assert_eq!(o.order, OBSERVER_STATES);
        assert!(o.modal.is_some());
        assert!(o.feedback[i2] != 0.0 || o.feedback[i2 + 1] != 0.0, "{o:?}");
        // The row's own controller, re-verified from its observer alone.
        let pf = d.prefilter.as_ref().unwrap();
        let ctrl = observer_controller(row.gains, o, pf);
        let plants = SampledPlants::new(&m, row.payload).unwrap();
        let mut checks = verify_on(&m, &plants, &ctrl, true, None).unwrap();
        if i == 0 {
            // The nominal row is held to `PlantCheck::carry`: the margins
            // and the overshoot, its settling owned by the switched rows.
            for c in &mut checks {
                c.carry();
            }
        }
        assert!(checks.iter().all(|c| c.ok), "{} kg", row.payload);
    }
}
