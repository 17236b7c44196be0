//! Pick and place on the command line (README.md, "Pick and place"):
//! `flexid simulate --schedule` and its `moves`, `flexid control`'s
//! optional fourth field.

use std::io::Write;
use std::process::Stdio;

mod common;
use common::{flexid, json_of};

fn scratch(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("flexid-pp-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

const SCHEDULE: &str = "# out with 60 g, back with 150 g, out with 30 g\n\
t,theta_t_ref,payload_kg\n0,1,0.06\n2,0,0.15\n4,1,0.03\n";

fn arm_args(cmd: &mut std::process::Command) -> &mut std::process::Command {
    cmd.args([
        "--plant",
        "distributed:5",
        "--damping",
        "0.01",
        "--noise-var",
        "1e-5",
        "--encoder-step",
        "7e-5",
        "--seed",
        "3",
    ])
}

/// `--schedule --rearm-on-change --json`: one entry per move with the
/// contract's fields; every move re-identified (measured on this schedule,
/// seed 3: errors of 1.0 % at the most; the 2 % asserted is this run's
/// regression bound, not the 1 % goal, which a part of the moves of the
/// pick-and-place cycle misses: README), moves after the first rearmed by
/// the caller.
#[test]
fn a_schedule_gives_the_moves() {
    let dir = scratch("schedule");
    let path = dir.join("moves.csv");
    std::fs::write(&path, SCHEDULE).unwrap();
    let out = arm_args(
        flexid()
            .args(["simulate", "lab_arm", "--schedule"])
            .arg(&path)
            .args(["--rearm-on-change", "--json", "--csv"])
            .arg(dir.join("run.csv")),
    )
    .output()
    .unwrap();
    let v = json_of(&out);
    assert_eq!(v["rearm_mode"], "caller");
    let moves = v["moves"].as_array().unwrap();
    assert_eq!(moves.len(), 3, "{v}");
    for (i, (mv, payload)) in moves.iter().zip([0.06, 0.15, 0.03]).enumerate() {
        for key in [
            "start_s",
            "payload_kg",
            "estimate_kg",
            "error_pct",
            "identified_at_s",
            "overshoot_pct",
            "settling_s",
            "rearm",
        ] {
            assert!(mv.get(key).is_some(), "move {i}: no `{key}`: {mv}");
        }
        assert_eq!(mv["payload_kg"].as_f64(), Some(payload));
        assert_eq!(mv["start_s"].as_f64(), Some(2.0 * i as f64));
        let e = mv["error_pct"].as_f64().unwrap();
        assert!(e.abs() <= 2.0, "move {i}: {mv}");
        assert!(mv["identified_at_s"].as_f64().unwrap() > mv["start_s"].as_f64().unwrap());
        let want = if i == 0 {
            serde_json::Value::Null
        } else {
            "caller".into()
        };
        assert_eq!(mv["rearm"], want, "move {i}");
    }
    let csv = std::fs::read_to_string(dir.join("run.csv")).unwrap();
    assert!(
        csv.starts_with("t,theta_t_ref,theta_m_ref,theta_m,theta_t,gamma_c,payload_kg"),
        "{}",
        &csv[..80]
    );
    // Without --rearm-on-change the detection finds the two changes.
    let out = arm_args(
        flexid()
            .args(["simulate", "lab_arm", "--schedule"])
            .arg(&path)
            .arg("--json"),
    )
    .output()
    .unwrap();
    let v = json_of(&out);
    assert_eq!(v["rearm_mode"], "detection");
    let moves = v["moves"].as_array().unwrap();
    assert_eq!(moves[1]["rearm"], "detected", "{v}");
    assert_eq!(moves[2]["rearm"], "detected", "{v}");
    std::fs::remove_dir_all(&dir).ok();
}

/// A schedule with a defect is refused naming the file and the line; a
/// schedule with `--payload` is a usage error.
#[test]
fn a_bad_schedule_is_refused() {
    let dir = scratch("bad");
    let path = dir.join("bad.csv");
    std::fs::write(&path, "t,theta_t_ref,payload_kg\n0,1,0.06\n0,0,0.1\n").unwrap();
    let out = flexid()
        .args(["simulate", "lab_arm", "--schedule"])
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.csv:3") && err.contains("times must ascend"),
        "{err}"
    );
    let out = flexid()
        .args(["simulate", "lab_arm", "--payload", "0.1", "--schedule"])
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    std::fs::remove_dir_all(&dir).ok();
}

/// `flexid control MODEL ARGS…` fed `input` on stdin, to the end.
fn control(args: &[&str], input: &str) -> std::process::Output {
    let mut child = flexid()
        .arg("control")
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The last output line's estimate, which must be a converged one.
fn converged_estimate(out: &std::process::Output) -> f64 {
    let stdout = String::from_utf8_lossy(&out.stdout);
    let last = stdout.lines().last().unwrap();
    let f: Vec<&str> = last.split(',').collect();
    assert_eq!(f[3], "converged", "{last}");
    f[2].parse().unwrap()
}

/// `flexid control` with the fourth field: a recorded schedule run fed
/// back with `1` on the sample of the payload change re-identifies the
/// second payload; three-field lines are unchanged.
#[test]
fn control_rearms_on_the_fourth_field() {
    let dir = scratch("control");
    let path = dir.join("moves.csv");
    std::fs::write(&path, "t,theta_t_ref,payload_kg\n0,1,0.06\n2,0,0.15\n").unwrap();
    let out = arm_args(
        flexid()
            .args(["simulate", "lab_arm", "--schedule"])
            .arg(&path)
            .args(["--rearm-on-change", "--duration", "4", "--csv"])
            .arg(dir.join("run.csv")),
    )
    .output()
    .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.join("run.csv")).unwrap();
    let mut input = String::new();
    for line in csv.lines().skip(1) {
        let f: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        // t, theta_t_ref, theta_m_ref, theta_m, theta_t, gamma_c, …
        let rearm = if (f[0] - 2.0).abs() < 1e-9 { ",1" } else { "" };
        input.push_str(&format!("{},{},{}{rearm}\n", f[1], f[3], f[5]));
    }
    let out = control(&["lab_arm"], &input);
    let est = converged_estimate(&out);
    assert!(
        (est - 0.15).abs() <= 0.02 * 0.15,
        "re-identified {est} kg, payload 0.15 kg"
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("1 rearms"), "{err}");
    // No fourth field, `--change-detection`: the detection finds it.
    let plain: String = input
        .lines()
        .map(|l| format!("{}\n", l.trim_end_matches(",1")))
        .collect();
    let est = converged_estimate(&control(&["lab_arm", "--change-detection"], &plain));
    assert!(
        (est - 0.15).abs() <= 0.02 * 0.15,
        "detected and re-identified {est} kg, payload 0.15 kg"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// `reproduce --tables pp --pp-model FILE`: the table on another model file
/// (its name in the title); a model without a `[controller]` is refused
/// with the file named.
#[test]
fn reproduce_pp_runs_on_another_model_file() {
    let d = scratch("ppmodel");
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let text = std::fs::read_to_string(root.join("models/lab_arm_pick_place.toml")).unwrap();
    let run = |file: &str, contents: &str| {
        let model = d.join(file);
        std::fs::write(&model, contents).unwrap();
        flexid()
            .args(["reproduce", "--tables", "pp", "--seeds", "1", "--pp-model"])
            .arg(&model)
            .arg("--out")
            .arg(d.join(format!("out-{file}")))
            .output()
            .unwrap()
    };
    let out = run(
        "mine.toml",
        &text
            .replace("name = \"lab_arm_pick_place\"", "name = \"my_arm\"")
            .replace("observer_time = 0.2", "observer_time = 0"),
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("Table pp: pick and place on the arm (my_arm;"),
        "{stdout}"
    );
    let cut = text.find("[controller]").unwrap();
    let out = run("loopless.toml", &text[..cut]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("loopless.toml") && stderr.contains("[controller]"),
        "{stderr}"
    );
}
