//! The `flexid` binary: JSON contracts and errors that name file and key.

use std::path::Path;
use std::process::Command;

fn flexid() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flexid"))
}

fn root() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

#[test]
fn derive_json_has_the_contract_fields_for_n_1_to_16() {
    let dir = std::env::temp_dir().join(format!("flexid-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for n in [1usize, 2, 3, 5, 8, 12, 16] {
        let f = dir.join(format!("arm{n}.toml"));
        std::fs::write(
            &f,
            format!("[beam]\nlength = 0.7\nyoungs_modulus = 123e9\nsecond_moment = 3.02e-12\nmasses = {n}\nmass = 0.0069\n[sampling]\nperiod = 0.002\n[filter]\ncutoff = 10.0\n"),
        )
        .unwrap();
        let out = flexid()
            .args(["derive", "--json"])
            .arg(&f)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "n = {n}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        for k in [
            "name",
            "masses",
            "length",
            "ei",
            "stiffness",
            "beam_mass",
            "omega2",
            "a_n",
            "g",
            "estimator",
            "discrete",
        ] {
            assert!(v.get(k).is_some(), "n = {n}: missing {k}");
        }
        assert_eq!(v["masses"], n);
        assert_eq!(v["omega2"].is_null(), n == 1);
        assert_eq!(v["estimator"]["form"], "stable");
        assert_eq!(v["estimator"]["filter_order"], 2 * n);
        for p in ["n_theta", "n_gamma", "d_theta", "d_gamma"] {
            assert!(v["estimator"][p]["den"].is_array());
            assert!(v["discrete"][p].is_array());
        }
        assert_eq!(v["discrete"]["method"], "tustin");
    }
}

#[test]
fn bad_files_and_flags_get_clear_errors() {
    let dir = std::env::temp_dir().join(format!("flexid-cli-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("bad.toml");
    let good = std::fs::read_to_string(root().join("models/lab_arm.toml")).unwrap();
    std::fs::write(
        &f,
        good.replace("cutoff = 10.0", "cutoff = 10.0\nwidth = 3"),
    )
    .unwrap();
    let out = flexid().arg("derive").arg(&f).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("bad.toml") && err.contains("unknown field `width`"),
        "{err}"
    );
    let out = flexid()
        .args(["simulate", "--payload", "0.1", "--plant", "lumped:0"])
        .arg(root().join("models/lab_arm.toml"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--plant `lumped:0`"));
}

#[test]
fn simulate_json_contract() {
    let out = flexid()
        .args(["simulate", "--payload", "0.06082", "--json"])
        .arg(root().join("models/lab_arm.toml"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["converged"], true);
    assert!(v["error_pct"].as_f64().unwrap().abs() < 0.1);
    for k in [
        "payload_kg",
        "estimate_kg",
        "error_pct",
        "converged",
        "time_s",
    ] {
        assert!(v.get(k).is_some());
    }
}
