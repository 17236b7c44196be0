//! `flexid control` (README.md, "Commands"): the runtime's adaptive
//! controller behind a line protocol, co-simulated through the pipes with
//! the simulator's distributed beam, against
//! `flexid simulate --loop adaptive`.

use std::io::{BufRead, BufReader, Write};
use std::process::Stdio;

use simulator::{Measurement, PlantConfig, PlantKind, Sensor, Simulation};

mod common;
use common::{flexid, json_of, root};

/// `flexid control MODEL` with all three pipes.
fn spawn_control(model: &std::path::Path) -> std::process::Child {
    flexid()
        .arg("control")
        .arg(model)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn scratch(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("flexid-control-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The rig's side of the co-simulation: the plant of `simulate` and its
/// sensors, the controller a child process talking over stdin/stdout.
#[test]
fn control_co_simulation_reproduces_simulate_sample_for_sample() {
    let model = root().join("models/lab_arm.toml");
    let m = model_derive::Model::from_path(&model).unwrap();
    let (payload, damping, noise, enc, seed, duration) = (0.09982, 0.01, 1e-5, 7e-5, 3u64, 2.0);
    let period = m.period;

    // The reference run.
    let dir = scratch("cosim");
    let csv = dir.join("simulate.csv");
    let out = flexid()
        .arg("simulate")
        .arg(&model)
        .args(["--payload", &payload.to_string()])
        .args([
            "--plant",
            "distributed:5",
            "--loop",
            "adaptive",
            "--reference",
            "step:1",
        ])
        .args(["--damping", &damping.to_string()])
        .args(["--noise-var", &noise.to_string()])
        .args(["--encoder-step", &enc.to_string()])
        .args(["--seed", &seed.to_string()])
        .args(["--duration", &duration.to_string()])
        .arg("--json")
        .arg("--csv")
        .arg(&csv)
        .output()
        .unwrap();
    let sim_json = json_of(&out);
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (ci_m, ci_g) = (col("theta_m"), col("gamma_c"));
    let reference: Vec<(f64, f64)> = lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[ci_m].parse().unwrap(), f[ci_g].parse().unwrap())
        })
        .collect();

    // The co-simulation.
    let mut child = spawn_control(&model);
    let mut stdin = child.stdin.take().unwrap();
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    stdout.read_line(&mut line).unwrap();
    assert_eq!(
        line.trim_end(),
        "theta_m_ref,theta_t_hat,estimate_kg,status"
    );

    let mut cfg = PlantConfig::new(m.plant_beam(), payload, PlantKind::Distributed(5));
    cfg.modal_damping = damping;
    cfg.motor_time_constant = m.controller.as_ref().unwrap().motor_time_constant;
    let mut sim = Simulation::new(&cfg, period).unwrap();
    let mut sensor = Sensor::try_new(&Measurement {
        noise_variance: noise,
        seed,
        encoder_step: Some(enc),
    })
    .unwrap();
    // A comment and a blank line are skipped without output.
    writeln!(stdin, "# rig: lab arm, co-simulation\n").unwrap();
    let steps = (duration / period).round() as usize;
    let mut last = Vec::new();
    for (k, &(ref_m, ref_g)) in reference.iter().enumerate().take(steps + 1) {
        let s = sim.sample();
        let (theta_m, gamma_c) = sensor.measure(&s);
        assert_eq!(
            (theta_m, gamma_c),
            (ref_m, ref_g),
            "sample {k}: the co-simulated measurements left simulate's"
        );
        writeln!(stdin, "1,{theta_m:e},{gamma_c:e}").unwrap();
        stdin.flush().unwrap();
        line.clear();
        stdout.read_line(&mut line).unwrap();
        let f: Vec<String> = line.trim_end().split(',').map(str::to_string).collect();
        assert_eq!(f.len(), 4, "sample {k}: {line:?}");
        let u: f64 = f[0].parse().unwrap();
        sim.advance(u, u);
        last = f;
    }
    drop(stdin);
    let status = child.wait_with_output().unwrap();
    assert!(status.status.success());
    let summary = String::from_utf8_lossy(&status.stderr);
    assert!(
        summary.contains(&format!("{} samples", steps + 1)),
        "{summary}"
    );

    // Same decision, same estimate.
    assert_eq!(last[3], "converged");
    let est: f64 = last[2].parse().unwrap();
    assert_eq!(est, sim_json["estimate_kg"].as_f64().unwrap());
    assert_eq!(sim_json["converged"], true);
    assert!(((est - payload) / payload).abs() < 0.02, "{est}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The protocol's errors: a malformed line names its number and field, exit 1.
#[test]
fn control_refuses_a_malformed_line() {
    let model = root().join("models/lab_arm.toml");
    let mut child = spawn_control(&model);
    {
        let mut stdin = child.stdin.take().unwrap();
        writeln!(stdin, "1,0,0\n\n# note\n1,zero,0").unwrap();
    }
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(stdout.lines().count(), 2, "{stdout}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("line 4") && err.contains("theta_m"), "{err}");
}
