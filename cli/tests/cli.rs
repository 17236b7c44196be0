//! The `flexid` binary: JSON contracts and errors that name file and key.

use std::path::Path;

mod common;
use common::{flexid, json_labelled, json_of, root};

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
        let v = json_labelled(&out, &format!("n = {n}"));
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
        // Every identification setting says where it came from: the file's
        // cut-off, the window derived from the arm.
        let settings = v["settings"].as_array().expect("settings");
        let source = |k: &str| {
            settings
                .iter()
                .find(|s| s["key"] == k)
                .and_then(|s| s["source"].as_str())
                .unwrap_or_else(|| panic!("n = {n}: no setting {k}"))
                .to_string()
        };
        assert_eq!(source("filter.cutoff"), "file");
        assert!(source("estimator.window").starts_with("from the arm"));
    }
}

/// `flexid derive` prints every identification setting with its source.
#[test]
fn derive_prints_each_setting_and_where_it_came_from() {
    let out = flexid()
        .arg("derive")
        .arg(root().join("models/lab_arm.toml"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let line = |k: &str| {
        text.lines()
            .find(|l| l.trim_start().starts_with(k))
            .unwrap_or_else(|| panic!("no line for {k}: {text}"))
            .to_string()
    };
    assert!(line("estimator.window").ends_with("(file)"));
    assert!(line("estimator.window").contains("40 samples = 0.0800 s"));
    assert!(line("estimator.gamma_step_limit").contains("from the arm: 0.02 c"));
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
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "a usage error: {err}");
    assert!(
        err.contains("'lumped:0' for '--plant") && err.contains("1 ≤ N, K ≤ 128"),
        "{err}"
    );
}

#[test]
fn simulate_json_contract() {
    let out = flexid()
        .args([
            "simulate",
            "--payload",
            "0.06082",
            "--plant",
            "distributed:5",
            "--json",
        ])
        .arg(root().join("models/lab_arm.toml"))
        .output()
        .unwrap();
    let v = json_of(&out);
    assert_eq!(v["converged"], true);
    // The single-mass file on the distributed beam it describes, with the
    // default m_b/4 correction: within 1 % (README.md, "Identification on a
    // real arm").
    assert!(
        v["error_pct"].as_f64().unwrap().abs() < 1.0,
        "{}",
        v["error_pct"]
    );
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

fn scratch(tag: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("flexid-cli-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A trace written by `flexid simulate --csv` (a valid trace, README.md
/// "Commands"), read back by `flexid estimate`, gives the simulation's own
/// estimate — bit for bit, in f64 and f32, for the default estimator and
/// for an override.
#[test]
fn estimate_on_a_simulated_trace_gives_the_simulations_estimate() {
    let dir = scratch("estimate");
    let model = root().join("models/lab_arm.toml");
    for (extra, tag) in [
        (vec![], "f64"),
        (vec!["--f32"], "f32"),
        (vec!["--estimator", "lsq"], "lsq"),
        (vec!["--estimator", "ratio"], "ratio"),
        (vec!["--estimator", "iv"], "iv"),
        (vec!["--estimator", "oe", "--f32"], "oe32"),
    ] {
        let csv = dir.join(format!("{tag}.csv"));
        let sim = json_of(
            &flexid()
                .arg("simulate")
                .arg(&model)
                .args([
                    "--payload",
                    "0.09982",
                    "--plant",
                    "distributed:5",
                    "--noise-var",
                    "1e-6",
                    "--seed",
                    "5",
                    "--encoder-step",
                    "7e-5",
                    "--json",
                    "--csv",
                ])
                .arg(&csv)
                .args(&extra)
                .output()
                .unwrap(),
        );
        let est = json_of(
            &flexid()
                .arg("estimate")
                .arg(&model)
                .arg("--trace")
                .arg(&csv)
                .arg("--json")
                .args(&extra)
                .output()
                .unwrap(),
        );
        for k in [
            "estimate_kg",
            "converged",
            "time_s",
            "engine",
            "float",
            "discretization",
            "form",
        ] {
            assert_eq!(
                sim[k], est[k],
                "{tag}: {k}: simulate {} vs estimate {}",
                sim[k], est[k]
            );
        }
        assert!(
            est.get("payload_kg").is_none(),
            "no payload fields in estimate's JSON"
        );
        assert_eq!(est["samples"], 1001);
        assert!(est["period"]["max_jitter_s"].as_f64().unwrap() < 1e-12);
        if tag != "ratio" {
            assert_eq!(est["converged"], true, "{tag}");
            let e = est["estimate_kg"].as_f64().unwrap();
            assert!((e - 0.09982).abs() < 0.01 * 0.09982, "{tag}: {e}");
        }
    }
    // The text report: estimate, convergence time and the std over time.
    let out = flexid()
        .arg("estimate")
        .arg(&model)
        .arg("--trace")
        .arg(dir.join("f64.csv"))
        .args(["--reference-payload", "0.09982", "--plot"])
        .arg(dir.join("e.svg"))
        .arg("--csv")
        .arg(dir.join("e.csv"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("converged at t ="), "{text}");
    assert!(text.contains("window std over time"), "{text}");
    assert!(std::fs::metadata(dir.join("e.svg")).unwrap().len() > 1000);
    let back = std::fs::read_to_string(dir.join("e.csv")).unwrap();
    // lab_arm runs oe: the two estimator columns hold its cost and
    // information, and say so.
    assert!(
        back.starts_with("t,theta_m,gamma_c,cost,information,estimate,window_std"),
        "{}",
        back.lines().next().unwrap_or("")
    );
    assert_eq!(back.lines().count(), 1002);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every kind of bad trace is refused with the file, the line and (where it
/// applies) the column — and the process exits with an error, not a panic.
#[test]
fn estimate_refuses_bad_traces_naming_line_and_column() {
    let dir = scratch("badtrace");
    let model = root().join("models/lab_arm.toml");
    let cases: Vec<(&str, Vec<u8>, Vec<&str>)> = vec![
        ("empty", vec![], vec!["empty file"]),
        (
            "missing_column",
            b"t,theta_m\n0,0\n".to_vec(),
            vec![":1", "gamma_c"],
        ),
        (
            "non_numeric",
            b"t,theta_m,gamma_c\n0,0,0\n0.002,abc,0\n".to_vec(),
            vec![":3", "theta_m", "abc"],
        ),
        (
            "non_monotonic",
            b"t,theta_m,gamma_c\n0,0,0\n0.002,0,0\n0.002,0,0\n".to_vec(),
            vec![":4", "`t`"],
        ),
        (
            "nan",
            b"t,theta_m,gamma_c\n0,0,0\n0.002,0,nan\n".to_vec(),
            vec![":3", "gamma_c"],
        ),
        (
            "not_csv",
            vec![0x7f, b'E', b'L', b'F', 0, 0, 0xff, 0xfe, 1, 2, 3],
            vec!["not a CSV"],
        ),
        (
            "ragged",
            b"t,theta_m,gamma_c\n0,0,0\n0.002,0\n".to_vec(),
            vec![":3"],
        ),
        (
            "wrong_period",
            format!(
                "t,theta_m,gamma_c\n{}",
                (0..50)
                    .map(|k| format!("{},0,0\n", k as f64 * 0.001))
                    .collect::<String>()
            )
            .into_bytes(),
            vec!["period", "0.001 s", "0.002 s"],
        ),
    ];
    for (name, bytes, parts) in cases {
        let f = dir.join(format!("{name}.csv"));
        std::fs::write(&f, bytes).unwrap();
        let out = flexid()
            .arg("estimate")
            .arg(&model)
            .arg("--trace")
            .arg(&f)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{name}: accepted");
        assert_eq!(out.status.code(), Some(1), "{name}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
        assert!(
            err.contains(&format!("{name}.csv")),
            "{name}: no file in {err}"
        );
        for p in parts {
            assert!(err.contains(p), "{name}: `{p}` not in {err}");
        }
    }
    // A good file with jitter within tolerance is accepted and the jitter reported.
    let f = dir.join("jitter.csv");
    let jittered: String = (0..200)
        .map(|k| {
            let t = k as f64 * 0.002 + if k % 2 == 1 { 1e-4 } else { 0.0 };
            format!("{t},{},{}\n", k as f64 * 1e-3, 1e-4)
        })
        .collect();
    std::fs::write(&f, format!("t,theta_m,gamma_c\n{jittered}")).unwrap();
    let v = json_of(
        &flexid()
            .arg("estimate")
            .arg(&model)
            .arg("--trace")
            .arg(&f)
            .arg("--json")
            .output()
            .unwrap(),
    );
    let j = v["period"]["max_jitter_s"].as_f64().unwrap();
    assert!((j - 1e-4).abs() < 2e-6, "{v}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A rig's log (`flexid estimate`'s trace-format flags, README.md
/// "Commands"): the arm the file describes (distributed beam, noise, encoder
/// steps), written as a rig writes it — its own column names, `;`-separated,
/// ms, degrees, gauge volts at 0.5 N m/V — gives `estimate` (and
/// `calibrate`) the same answer as the SI trace.
#[test]
fn a_rig_log_in_its_own_columns_and_units_gives_the_same_estimate() {
    let dir = scratch("riglog");
    let model = root().join("models/lab_arm.toml");
    let si = dir.join("si.csv");
    let sim = flexid()
        .arg("simulate")
        .arg(&model)
        .args([
            "--payload",
            "0.06082",
            "--plant",
            "distributed:5",
            "--noise-var",
            "1e-5",
            "--encoder-step",
            "7e-5",
            "--seed",
            "9",
        ])
        .arg("--csv")
        .arg(&si)
        .output()
        .unwrap();
    assert!(
        sim.status.success(),
        "{}",
        String::from_utf8_lossy(&sim.stderr)
    );
    let text = std::fs::read_to_string(&si).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let (ti, thi, gi) = (col("t"), col("theta_m"), col("gamma_c"));
    let mut rig = String::from("# rig log\ngauge_V;time_ms;enc_deg;status\n");
    for l in lines {
        let f: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        rig.push_str(&format!(
            "{:e};{:e};{:e};ok\n",
            f[gi] / 0.5,
            f[ti] * 1e3,
            f[thi].to_degrees()
        ));
    }
    let rig_path = dir.join("rig.csv");
    std::fs::write(&rig_path, rig).unwrap();
    let est = |path: &Path, extra: &[&str]| {
        json_of(
            &flexid()
                .arg("estimate")
                .arg(&model)
                .arg("--trace")
                .arg(path)
                .args(extra)
                .arg("--json")
                .output()
                .unwrap(),
        )
    };
    let a = est(&si, &[]);
    let flags = [
        "--columns",
        "t=time_ms,theta_m=enc_deg,gamma_c=gauge_V",
        "--time-unit",
        "ms",
        "--theta-m-unit",
        "deg",
        "--gamma-c-unit",
        "V:0.5",
    ];
    let b = est(&rig_path, &flags);
    assert_eq!(a["converged"], true);
    assert_eq!(a["sample"], b["sample"]);
    let (x, y) = (
        a["estimate_kg"].as_f64().unwrap(),
        b["estimate_kg"].as_f64().unwrap(),
    );
    assert!((x - y).abs() <= 1e-9 * x, "{x} vs {y}");
    // calibrate reads the same log through the same flags.
    let c = flexid()
        .arg("calibrate")
        .arg(&model)
        .arg("--trace")
        .arg(&rig_path)
        .args(flags)
        .args(["--payload", "0.06082", "--fit", "stiffness", "--json"])
        .output()
        .unwrap();
    let c = json_of(&c);
    assert_eq!(c["fit"][0]["key"], "beam.youngs_modulus");
    // Without the mapping the rig's names are refused, naming the fix.
    let e = flexid()
        .arg("estimate")
        .arg(&model)
        .arg("--trace")
        .arg(&rig_path)
        .output()
        .unwrap();
    assert!(!e.status.success());
    let msg = String::from_utf8_lossy(&e.stderr);
    assert!(
        msg.contains("rig.csv:2: missing required columns") && msg.contains("--columns"),
        "{msg}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A closed output pipe ends a command quietly, as it ends any Unix tool
/// (SIGPIPE), with no panic or backtrace.
#[cfg(unix)]
#[test]
fn a_closed_pipe_ends_quietly() {
    use std::io::Read;
    use std::process::Stdio;
    let mut child = flexid()
        .arg("derive")
        .arg(root().join("models/lab_arm_eight_mass.toml"))
        // 67 kB of JSON in one write: more than a pipe holds, so the write
        // is still pending when the reader goes away.
        .arg("--json")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 16];
    child.stdout.take().unwrap().read_exact(&mut first).unwrap();
    // The read end is closed here; the rest of the output meets EPIPE.
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !err.contains("panicked") && !err.contains("Broken pipe"),
        "{err}"
    );
    use std::os::unix::process::ExitStatusExt;
    assert!(
        out.status.success() || out.status.signal() == Some(13),
        "{:?}",
        out.status
    );
}

/// Absurd arguments are refused with the allowed range, never a crash
/// (exit 2, as clap's own): a negative payload is read as a number, a duration too long
/// for memory and a plant order beyond the simulator's are named.
#[test]
fn absurd_simulate_arguments_are_refused_with_the_range() {
    let model = root().join("models/lab_arm.toml");
    for (args, want) in [
        (
            vec!["--payload", "-0.1"],
            "'-0.1' for '--payload <PAYLOAD>': must be a positive number, got -0.1",
        ),
        (
            vec!["--payload", "0.1", "--duration", "1e9"],
            "at most 2000000 samples (4000 s)",
        ),
        (
            vec!["--payload", "0.1", "--plant", "lumped:100000"],
            "(1 ≤ N, K ≤ 128)",
        ),
    ] {
        let out = flexid()
            .arg("simulate")
            .arg(&model)
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: a usage error: {err}");
        assert!(
            err.contains(want) && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
}

/// The CLI's choices are clap values: `--help` lists them, and a value
/// outside them (or a malformed spec) is a usage error, exit 2, before the
/// model file is read.
#[test]
fn choices_are_listed_and_bad_ones_are_usage_errors() {
    let help = flexid().args(["simulate", "--help"]).output().unwrap();
    let text = String::from_utf8_lossy(&help.stdout);
    for values in ["ratio, lsq, iv, oe", "open, pd, adaptive"] {
        assert!(text.contains(values), "`{values}` not in --help: {text}");
    }
    let model = root().join("models/lab_arm.toml");
    for (args, want) in [
        (vec!["--loop", "closed"], "'closed' for '--loop"),
        (vec!["--estimator", "kalman"], "'kalman' for '--estimator"),
        (vec!["--fault", "melt:1"], "expected spike:T,AMPLITUDE"),
        (vec!["--reference", "sine:1"], "expected ramp:RATE"),
        (vec!["--damping", "1.5"], "a ratio in [0, 1), got 1.5"),
        (vec!["--noise-var", "-1"], "non-negative number, got -1"),
    ] {
        let out = flexid()
            .arg("simulate")
            .arg(&model)
            .args(["--payload", "0.1"])
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: `{want}` not in {err}");
    }
    let out = flexid()
        .args(["reproduce", "--seeds", "0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let out = flexid()
        .args(["reproduce", "--tables", "2,99"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("unknown table `99`"), "{err}");
}

/// The shipped models are in the binary: listed, printed, and usable by name
/// from a directory that holds no model files.
#[test]
fn shipped_models_work_from_any_directory() {
    let dir = std::env::temp_dir().join(format!("flexid-shipped-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let list = flexid().arg("models").current_dir(&dir).output().unwrap();
    assert!(list.status.success());
    let list = String::from_utf8_lossy(&list.stdout);
    for name in ["lab_arm", "lab_arm_two_mass", "lab_arm_eight_mass"] {
        assert!(list.contains(name), "{list}");
    }
    let text = flexid()
        .args(["models", "lab_arm"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert_eq!(
        String::from_utf8_lossy(&text.stdout),
        std::fs::read_to_string(root().join("models/lab_arm.toml")).unwrap()
    );
    let out = flexid()
        .args(["simulate", "lab_arm", "--payload", "0.1", "--json"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = flexid().args(["models", "no_such_arm"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A `[controller]` that cannot be met costs the controller only: derive,
/// open-loop simulate, estimate and export-c work (with the error as a
/// warning where it is known without a design), the loop's commands refuse
/// with it.
#[test]
fn an_unreachable_controller_leaves_the_estimator_working() {
    let dir = std::env::temp_dir().join(format!("flexid-cli-unmet-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = std::fs::read_to_string(root().join("models/lab_arm.toml")).unwrap();
    // t_s = 0.2 s is too short for α = 0.02 s (the rule needs t_s > 16α).
    let f = dir.join("short.toml");
    std::fs::write(
        &f,
        good.replace("settling_time = 1.0", "settling_time = 0.2")
            .replace("name = \"lab_arm\"", "name = \"short\""),
    )
    .unwrap();
    let stderr = |o: &std::process::Output| String::from_utf8_lossy(&o.stderr).into_owned();
    let derive = flexid()
        .args(["derive", "--json"])
        .arg(&f)
        .output()
        .unwrap();
    json_labelled(&derive, "derive");
    assert!(
        stderr(&derive).contains("warning") && stderr(&derive).contains("too short"),
        "{}",
        stderr(&derive)
    );
    let csv = dir.join("trace.csv");
    let sim = flexid()
        .arg("simulate")
        .arg(&f)
        .args([
            "--payload",
            "0.1",
            "--duration",
            "1",
            "--noise-var",
            "0",
            "--json",
            "--csv",
        ])
        .arg(&csv)
        .output()
        .unwrap();
    let v = json_labelled(&sim, "simulate --loop open");
    assert!(stderr(&sim).contains("too short"), "{}", stderr(&sim));
    assert!(v["estimate_kg"].as_f64().is_some(), "{v}");
    let est = flexid()
        .arg("estimate")
        .arg(&f)
        .arg("--trace")
        .arg(&csv)
        .arg("--json")
        .output()
        .unwrap();
    json_labelled(&est, "estimate");
    let out = dir.join("c");
    let exp = flexid()
        .arg("export-c")
        .arg(&f)
        .arg("--out")
        .arg(&out)
        .arg("--json")
        .output()
        .unwrap();
    let v = json_labelled(&exp, "export-c");
    assert_eq!(v["controller"], false);
    assert!(
        v["controller_warning"]
            .as_str()
            .is_some_and(|w| w.contains("too short")),
        "{v}"
    );
    for args in [
        &["simulate", "--loop", "adaptive", "--payload", "0.1"][..],
        &["gains"],
    ] {
        let o = flexid()
            .args(&args[..1])
            .arg(&f)
            .args(&args[1..])
            .output()
            .unwrap();
        assert!(!o.status.success(), "{args:?} ran");
        assert!(
            stderr(&o).contains("short.toml")
                && stderr(&o).contains("too short")
                && stderr(&o).contains("is the fastest verified for this arm"),
            "{args:?}: {}",
            stderr(&o)
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `reproduce --tables arms`, reduced to two family arms: the table's CSV
/// (with the fastest verified settling time), its figure and its text, and
/// every arm gets a verified table, a fastest verified t_s or a reason.
#[test]
fn reproduce_arms_writes_the_family_table() {
    let dir = std::env::temp_dir().join(format!("flexid-cli-arms-{}", std::process::id()));
    let o = flexid()
        .args(["reproduce", "--tables", "arms", "--seeds", "2", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("Table arms"), "{text}");
    assert!(dir.join("tablearms.svg").is_file());
    let csv = std::fs::read_to_string(dir.join("tablearms.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |k: &str| {
        header
            .iter()
            .position(|h| *h == k)
            .unwrap_or_else(|| panic!("{k}"))
    };
    let (verified, fastest, reason) = (
        col("verified"),
        col("fastest_settling_time_s"),
        col("reason"),
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 2, "{csv}");
    for r in rows {
        // The reason is last and may hold commas (quoted).
        let cells: Vec<&str> = r.splitn(header.len(), ',').collect();
        assert!(
            cells[verified] == "true"
                || !cells[fastest].is_empty()
                || !cells[reason].trim_matches('"').is_empty(),
            "{r}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
