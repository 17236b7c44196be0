//! The adaptive loop on the arm, not on the model it was designed
//! from: every shipped model with a `[controller]`, in the runtime's own
//! adaptive loop (`flexid::scenario::run`, the code `flexid simulate` and the
//! firmware run), on its own n-mass plant and on the distributed beam (5
//! modes) with damping 0 and 0.01; the paper's Eq. 41 loop entering its
//! fault state on that beam; and table 8d, reduced.

use std::path::{Path, PathBuf};

use flexid::scenario::{Loop, Outcome, Scenario, run};
use model_derive::Model;
use simulator::{Measurement, PlantConfig, PlantKind, Reference};

fn models_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models")
}

/// Every shipped model file with a `[controller]` section.
fn controller_models() -> Vec<Model> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(models_dir())
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
        .iter()
        .map(|p| Model::from_path(p).unwrap())
        .filter(|m| m.controller.is_some())
        .collect()
}

fn scenario(m: &Model, payload: f64, kind: PlantKind, damping: f64, duration: f64) -> Scenario {
    let ctl = m.controller.as_ref().unwrap();
    let mut plant = PlantConfig::new(m.plant_beam(), payload, kind);
    plant.modal_damping = damping;
    plant.motor_time_constant = ctl.motor_time_constant;
    Scenario {
        plant,
        reference: Reference::Step { angle: 1.0 },
        duration,
        measurement: Measurement {
            noise_variance: 0.0,
            seed: 1,
            encoder_step: None,
        },
        outer: Loop::Adaptive,
        stop_at_convergence: false,
        fault: None,
    }
}

/// The specification the build verifies, in the running loop: converged,
/// not wrong by more than 10 %, no fault, overshoot ≤ 0.5 % and 2 %
/// settling by 1.6 t_s after the gain switch (`switching::SWITCH_FACTORS`:
/// until the switch the arm runs on the nominal gains), and at rest at the
/// end (within 0.5 % of the step: a growing mode would show here).
fn check(label: &str, m: &Model, payload: f64, o: &Outcome) -> Result<(), String> {
    let ts = m.controller.as_ref().unwrap().settling_time;
    let mut why = Vec::new();
    if !o.converged {
        why.push("never converged".to_string());
    } else if ((o.estimate_kg - payload) / payload).abs() > 0.10 {
        why.push(format!("wrong estimate {} kg", o.estimate_kg));
    }
    if let Some(f) = o.fault_s {
        why.push(format!("fault at {f} s"));
    }
    let os = o.overshoot_pct.unwrap_or(f64::INFINITY);
    if os > model_derive::gains::MAX_OVERSHOOT_PCT {
        why.push(format!("overshoot {os:.3} %"));
    }
    let switch = o.switch_s.unwrap_or(0.0);
    match o.settling_s {
        Some(s) if s <= switch + model_derive::gains::MAX_SETTLING_FACTOR * ts => {}
        s => why.push(format!("2 % settling {s:?} s after a switch at {switch} s")),
    }
    let end = o.rows.last().map_or(f64::NAN, |r| r.theta_t);
    if end.is_nan() || (end - 1.0).abs() > 0.005 {
        why.push(format!("θt = {end} at the end"));
    }
    if why.is_empty() {
        Ok(())
    } else {
        Err(format!("{label}: {}", why.join(", ")))
    }
}

#[test]
fn every_shipped_controller_meets_its_specification_on_the_arm() {
    let models = controller_models();
    assert!(
        models.len() >= 3,
        "expected lab_arm, lab_arm_eight_mass, aluminium_strip"
    );
    let mut failures = Vec::new();
    let mut runs = 0;
    for m in &models {
        let d = estimator_codegen::discretize_default(m).unwrap();
        let ctl = m.controller.as_ref().unwrap();
        let n = m.beam.masses;
        let own = if n == 1 {
            PlantKind::Single
        } else {
            PlantKind::Lumped(n)
        };
        for &payload in &ctl.payloads {
            for (kind, damping) in [
                (own, 0.0),
                (PlantKind::Distributed(5), 0.0),
                (PlantKind::Distributed(5), 0.01),
            ] {
                let sc = scenario(m, payload, kind, damping, 4.0 * ctl.settling_time);
                let o = run::<f64>(&d, &sc, None, true).unwrap();
                let label = format!("{} at {payload} kg on {kind:?}, ζ = {damping}", m.name);
                println!(
                    "{label}: estimate {:.5} kg at {:?} s, overshoot {:.3} %, settling {:?} s",
                    o.estimate_kg,
                    o.time_s,
                    o.overshoot_pct.unwrap_or(f64::NAN),
                    o.settling_s
                );
                if let Err(e) = check(&label, m, payload, &o) {
                    failures.push(e);
                }
                runs += 1;
            }
        }
    }
    assert!(runs >= 45);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The paper's Eq. 41 loop (`structure = "paper"`) on the distributed beam:
/// the second mode grows, Γc samples are rejected as spikes, and the
/// controller must enter its fault state (gains frozen, θm_ref held) within
/// a bounded time, not hide the instability behind the rejection.
#[test]
fn the_paper_loop_on_the_beam_enters_its_fault_state() {
    let text = std::fs::read_to_string(models_dir().join("lab_arm.toml"))
        .unwrap()
        .replace("structure = \"observer\"", "structure = \"paper\"");
    let m = Model::from_str_named(&text, "lab_arm_paper.toml", "lab_arm_paper").unwrap();
    let d = estimator_codegen::discretize_default(&m).unwrap();
    let cd = d.controller().unwrap().unwrap();
    // The design knows: its checks on the beam fail (reported, not built).
    assert!(
        cd.rows.iter().any(|r| !r.ok()),
        "the paper structure passed on the beam?"
    );
    let bound = 0.5;
    for &payload in &m.controller.as_ref().unwrap().payloads {
        for kind in [PlantKind::Distributed(5), PlantKind::Distributed(3)] {
            let sc = scenario(&m, payload, kind, 0.0, 2.0);
            let o = run::<f64>(&d, &sc, None, false).unwrap();
            let f = o.fault_s.unwrap_or_else(|| {
                panic!(
                    "{payload} kg on {kind:?}: no fault (converged {})",
                    o.converged
                )
            });
            assert!(f <= bound, "{payload} kg on {kind:?}: fault only at {f} s");
            assert_eq!(o.gain_source, Some("fault"));
        }
    }
    // And the observer structure, on the same beam, does not fault.
    let m = Model::from_path(&models_dir().join("lab_arm.toml")).unwrap();
    let d = estimator_codegen::discretize_default(&m).unwrap();
    let o = run::<f64>(
        &d,
        &scenario(&m, 0.09982, PlantKind::Distributed(5), 0.0, 2.0),
        None,
        false,
    )
    .unwrap();
    assert_eq!(o.fault_s, None);
}

/// Table 8d reduced (8 seeds per payload instead of 2000, both models): the
/// controller's goals — every run converges, none wrong
/// (> 10 %) or faulted, overshoot ≤ 1 %, and 2 % settling by 1.6 t_s after
/// the gain switch. (The identification goals of the table, |mean error|
/// and the p95 time to converge, depend on the estimator's model of the
/// beam's mass and damping: README.md, "Identification on a real arm". They
/// are printed here and measured at full size by
/// `flexid reproduce --tables 8d`.)
#[test]
fn table_8d_reduced_meets_the_controller_goals() {
    let rows = flexid::table8d::table8d(8, &|_, _| {}).unwrap();
    print!("{}", flexid::table8d::format(&rows));
    assert_eq!(rows.len(), 10);
    for r in &rows {
        let label = format!("{} {:.2} g", r.model, r.payload_g);
        assert_eq!(r.converged_runs, r.runs, "{label}");
        assert_eq!(r.wrong_runs, 0, "{label}");
        assert_eq!(r.faults, 0, "{label}");
        assert!(
            r.overshoot_pct_max <= 1.0,
            "{label}: {}",
            r.overshoot_pct_max
        );
        let after = r.settling_after_switch_s_max.expect("settled");
        assert!(
            after <= 1.6 * r.settling_time_s,
            "{label}: settles {after} s after the switch"
        );
    }
}

/// A row of structure `modal` in the runtime's own loop (the PD law, the
/// eight-state observer and the row's feedback, `flexid::scenario::run`)
/// steps as the design's verification says it does: the steel test arm's
/// nominal row on the damped distributed beam, its output applied
/// `computation_delay` late, against the design's check on that plant.
#[test]
fn a_modal_row_runs_in_the_runtime_as_it_was_verified() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("arms/steel_rod.toml");
    let m = Model::from_path(&path).unwrap();
    let d = estimator_codegen::discretize_default(&m).unwrap();
    let cd = d.controller().unwrap().expect("a verified modal table");
    let ctl = m.controller.as_ref().unwrap();
    let check = cd
        .nominal
        .checks
        .iter()
        .find(|c| {
            c.plant == "distributed:5"
                && c.damping == 0.01
                && c.delay_s == ctl.computation_delay
                && c.payload == ctl.nominal_payload
        })
        .expect("the design's check on the damped beam");
    let mut sc = scenario(
        &m,
        ctl.nominal_payload,
        PlantKind::Distributed(5),
        0.01,
        4.0 * ctl.settling_time,
    );
    sc.outer = Loop::Pd;
    let o = run::<f64>(&d, &sc, None, true).unwrap();
    let (os, st) = (o.overshoot_pct.unwrap(), o.settling_s.unwrap());
    let (vos, vst) = (check.overshoot_pct.unwrap(), check.settling_s.unwrap());
    println!("runtime: overshoot {os:.6} %, settling {st} s; design: {vos:.6} %, {vst} s");
    assert!((os - vos).abs() <= 1e-6, "overshoot {os} % against {vos} %");
    assert!(
        (st - vst).abs() <= 1.5 * m.period,
        "settling {st} s against {vst} s"
    );
}

/// The modal structure's gain switch in the runtime (every row's observer
/// running, the identified row handed its own state) is the switch the
/// design verified (`estimator_codegen::switching::switched_step` with
/// `exact`): the steel test arm at its lightest payload, noise-free on the
/// damped distributed beam with the computation delay, switched where the
/// runtime's estimator converged, against the design's simulation of that
/// switch at that sample.
#[test]
fn a_modal_switch_runs_in_the_runtime_as_it_was_verified() {
    use estimator_codegen::switching::{SwitchFrom, SwitchRow, switched_step};
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("arms/steel_rod.toml");
    let m = Model::from_path(&path).unwrap();
    let d = estimator_codegen::discretize_default(&m).unwrap();
    let cd = d.controller().unwrap().expect("a verified modal table");
    let ctl = m.controller.as_ref().unwrap();
    let payload = ctl.payloads[0];
    let sc = scenario(
        &m,
        payload,
        PlantKind::Distributed(5),
        0.01,
        4.0 * ctl.settling_time,
    );
    let o = run::<f64>(&d, &sc, None, true).unwrap();
    let k = o.sample.expect("the runtime's estimator converges");
    let row = cd
        .rows
        .iter()
        .find(|r| Some((r.gains.kp, r.gains.kv)) == o.gains)
        .expect("switched to a table row");
    assert_eq!(row.payload, payload, "the identified row");
    let plant = simulator::SampledPlant::new(&sc.plant, m.period)
        .unwrap()
        .with_delay(ctl.computation_delay)
        .unwrap();
    let from = SwitchFrom {
        nominal: SwitchRow {
            gains: cd.nominal.gains,
            observer: cd.nominal.observer.as_ref().unwrap(),
        },
        prefilter: cd.prefilter.as_ref().unwrap(),
        offset_decay: cd.offset_decay,
        exact: true,
    };
    let to = SwitchRow {
        gains: row.gains,
        observer: row.observer.as_ref().unwrap(),
    };
    let v = switched_step(&plant, from, to, k, 1.0, 4.0 * ctl.settling_time, None);
    let (os, st) = (o.overshoot_pct.unwrap(), o.settling_s.unwrap());
    let vst = v.settling_s.unwrap();
    println!(
        "switch at sample {k}: runtime overshoot {os:.6} %, settling {st} s; design {:.6} %, {vst} s",
        v.overshoot_pct
    );
    assert!(
        (os - v.overshoot_pct).abs() <= 1e-6,
        "overshoot {os} % against {} %",
        v.overshoot_pct
    );
    assert!(
        (st - vst).abs() <= 1.5 * m.period,
        "settling {st} s against {vst} s"
    );
}
