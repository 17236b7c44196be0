//! `flexid export-c` (README.md, "From C"): the exported C library of every
//! shipped model compiles with `-std=c99 -Wall -Wextra -Werror -pedantic`,
//! and its replay and control examples give the Rust runtime's numbers bit
//! for bit (`flexid estimate`, `flexid control`) on traces of the
//! distributed beam with noise, encoder steps and sensor faults, in f32 and
//! f64, for every method of the export. Needs a C compiler (`cc`).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

mod common;
use common::{flexid, json_of, root};

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("flexid-c-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn shipped() -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(root().join("models"))
        .unwrap()
        .filter_map(|e| {
            let p = e.ok()?.path();
            (p.extension()? == "toml").then(|| p.file_stem().unwrap().to_string_lossy().into())
        })
        .collect();
    v.sort();
    v
}

fn run_ok(cmd: &mut Command, what: &str) -> std::process::Output {
    let out = cmd.output().unwrap_or_else(|e| panic!("{what}: {e}"));
    assert!(
        out.status.success(),
        "{what}: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn export(model: &str, dir: &Path, float: &str, extra: &[&str]) -> serde_json::Value {
    json_of(
        &flexid()
            .args(["export-c", model, "--float", float, "--json", "--out"])
            .arg(dir)
            .args(extra)
            .output()
            .unwrap(),
    )
}

/// Compiles the export in `dir` with `example`, strictly.
fn compile(dir: &Path, example: &str, exe: &Path) {
    let mut cmd = Command::new("cc");
    cmd.args([
        "-std=c99",
        "-Wall",
        "-Wextra",
        "-Werror",
        "-pedantic",
        "-O2",
    ]);
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "c") {
            cmd.arg(p);
        }
    }
    cmd.arg(dir.join("examples").join(example))
        .arg(format!("-I{}", dir.display()))
        .arg("-lm")
        .arg("-o")
        .arg(exe);
    run_ok(&mut cmd, &format!("cc {}", dir.display()));
}

fn pipe(exe: &Path, args: &[&str], input: &[u8]) -> String {
    let mut child = Command::new(exe)
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Written from a thread: the child's output fills its pipe while it reads.
    let mut stdin = child.stdin.take().unwrap();
    let data = input.to_vec();
    let writer = std::thread::spawn(move || stdin.write_all(&data));
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap().unwrap();
    assert!(
        out.status.success(),
        "{} {args:?}: {}",
        exe.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// A trace of the distributed beam (5 modes, ζ = 0.01, noise, encoder
/// steps) for `model`, with two spikes of Γc written in (a missing
/// reading, NaN, is refused by `flexid estimate`'s trace reader; the
/// control test feeds one): `flexid estimate`'s CSV.
fn arm_trace(model: &str, dir: &Path, closed_loop: bool) -> PathBuf {
    arm_trace_at(model, model, "0.08", dir, closed_loop)
}

/// [`arm_trace`] of `model` (a name or a file) carrying `payload`, written
/// as `{tag}.csv`.
fn arm_trace_at(model: &str, tag: &str, payload: &str, dir: &Path, closed_loop: bool) -> PathBuf {
    let raw = dir.join(format!("{tag}-raw.csv"));
    let mut cmd = flexid();
    cmd.args([
        "simulate",
        model,
        "--payload",
        payload,
        "--plant",
        "distributed:5",
    ])
    .args([
        "--damping",
        "0.01",
        "--noise-var",
        "1e-6",
        "--encoder-step",
        "7e-5",
    ])
    .args(["--seed", "5", "--csv"])
    .arg(&raw);
    if closed_loop {
        cmd.args(["--loop", "adaptive"]);
    }
    run_ok(&mut cmd, "simulate");
    let text = std::fs::read_to_string(&raw).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    let cols: Vec<&str> = header.split(',').collect();
    let g = cols.iter().position(|c| *c == "gamma_c").unwrap();
    let mut out = format!("{header}\n");
    for (i, l) in lines.enumerate() {
        let mut f: Vec<String> = l.split(',').map(String::from).collect();
        if i == 150 {
            let v: f64 = f[g].parse().unwrap();
            f[g] = format!("{}", v - 3.0);
        }
        if i == 170 {
            let v: f64 = f[g].parse().unwrap();
            f[g] = format!("{}", v + 5.0);
        }
        out.push_str(&f.join(","));
        out.push('\n');
    }
    let p = dir.join(format!("{tag}.csv"));
    std::fs::write(&p, out).unwrap();
    p
}

/// `estimate_kg=<v> converged_sample=<k>` or `not converged`, from the CLI's JSON.
fn cli_line(j: &serde_json::Value) -> Option<(u64, u64)> {
    j["converged"].as_bool().unwrap().then(|| {
        (
            j["estimate_kg"].as_f64().unwrap().to_bits(),
            j["sample"].as_u64().unwrap(),
        )
    })
}

fn c_line(s: &str) -> Option<(u64, u64)> {
    let s = s.trim();
    if s == "not converged" {
        return None;
    }
    let rest = s
        .strip_prefix("estimate_kg=")
        .unwrap_or_else(|| panic!("{s}"));
    let (v, k) = rest.split_once(" converged_sample=").unwrap();
    Some((v.parse::<f64>().unwrap().to_bits(), k.parse().unwrap()))
}

/// Every shipped model, f32 and f64, every method of its export: the
/// replay example's result equals `flexid estimate`'s to the bit, and the
/// converged sample is the same.
#[test]
fn replay_equals_flexid_estimate_on_every_shipped_model() {
    let dir = scratch("replay");
    let mut compared = 0;
    let mut converged = 0;
    for model in shipped() {
        let trace = arm_trace(&model, &dir, false);
        let input = std::fs::read(&trace).unwrap();
        for float in ["f32", "f64"] {
            let out = dir.join(format!("{model}-{float}"));
            let rep = export(&model, &out, float, &[]);
            let exe = dir.join(format!("replay-{model}-{float}"));
            compile(&out, "replay.c", &exe);
            check_sizes(&out, &model, &rep);
            let methods: Vec<String> = rep["methods"]
                .as_array()
                .unwrap()
                .iter()
                .map(|m| m.as_str().unwrap().to_string())
                .collect();
            assert!(methods.len() >= 3, "{rep}");
            // The file's own method (no argument) and each method by name.
            let default = c_line(&pipe(&exe, &[], &input));
            let mut args: Vec<Option<&str>> = vec![None];
            args.extend(methods.iter().map(|m| Some(m.as_str())));
            for m in args {
                let c = match m {
                    None => default,
                    Some(m) => c_line(&pipe(&exe, &[m], &input)),
                };
                let mut cmd = flexid();
                cmd.args(["estimate", &model, "--json", "--trace"])
                    .arg(&trace);
                if float == "f32" {
                    cmd.arg("--f32");
                }
                if let Some(m) = m {
                    cmd.args(["--estimator", m]);
                }
                let r = cli_line(&json_of(&cmd.output().unwrap()));
                assert_eq!(c, r, "{model} {float} {m:?}: C against flexid estimate");
                compared += 1;
                converged += usize::from(r.is_some());
            }
        }
    }
    // Most runs converge (ratio on a trace this short does not on every
    // model); a comparison of two `not converged` alone would prove little.
    assert!(
        compared >= 32 && converged * 4 >= compared * 3,
        "{converged}/{compared}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A file that estimates the gauges' offset (`[sensors] gauge_offset =
/// "estimate"`), on a trace whose every Γc reading carries one: the C
/// replay equals `flexid estimate`, f32 and f64, and both report the same
/// payload as on the trace without the offset.
#[test]
fn gauge_offset_replay_equals_flexid_estimate() {
    let dir = scratch("offset");
    let text = std::fs::read_to_string(root().join("models/lab_arm.toml")).unwrap();
    let model = dir.join("lab_arm_offset.toml");
    assert!(text.contains("gauge_offset = \"none\""));
    std::fs::write(
        &model,
        text.replace("gauge_offset = \"none\"", "gauge_offset = \"estimate\""),
    )
    .unwrap();
    let model = model.to_str().unwrap().to_string();
    let clean = arm_trace_at(&model, "clean", "0.08", &dir, false);
    let raw = std::fs::read_to_string(&clean).unwrap();
    let mut lines = raw.lines();
    let header = lines.next().unwrap();
    let g = header.split(',').position(|c| c == "gamma_c").unwrap();
    let mut shifted = format!("{header}\n");
    for l in lines {
        let mut f: Vec<String> = l.split(',').map(String::from).collect();
        let v: f64 = f[g].parse().unwrap();
        f[g] = format!("{}", v + 0.01);
        shifted.push_str(&f.join(","));
        shifted.push('\n');
    }
    let offset = dir.join("offset.csv");
    std::fs::write(&offset, &shifted).unwrap();
    for float in ["f32", "f64"] {
        let out = dir.join(format!("offset-{float}"));
        let rep = export(&model, &out, float, &[]);
        let exe = dir.join(format!("replay-offset-{float}"));
        compile(&out, "replay.c", &exe);
        // The file keeps lab_arm's `name`: the export's prefix.
        check_sizes(&out, "lab_arm", &rep);
        let mut results = Vec::new();
        for trace in [&clean, &offset] {
            let c = c_line(&pipe(&exe, &[], &std::fs::read(trace).unwrap()));
            let mut cmd = flexid();
            cmd.args(["estimate", &model, "--json", "--trace"])
                .arg(trace);
            if float == "f32" {
                cmd.arg("--f32");
            }
            let j = json_of(&cmd.output().unwrap());
            let r = cli_line(&j);
            assert_eq!(
                c,
                r,
                "{float} {}: C against flexid estimate",
                trace.display()
            );
            assert!(r.is_some(), "{float}: not converged: {j}");
            results.push(j["estimate_kg"].as_f64().unwrap());
        }
        let moved = (results[1] - results[0]).abs() / 0.08;
        assert!(
            moved <= 2e-3,
            "{float}: the offset moved the estimate {results:?}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The state sizes the export reports (and its README states) are the
/// compiler's `sizeof`.
fn check_sizes(dir: &Path, model: &str, rep: &serde_json::Value) {
    let prog = dir.join("sizes.c");
    let controller = rep["controller"].as_bool().unwrap();
    std::fs::write(
        &prog,
        format!(
            "#include <stdio.h>\n#include \"flexid_{model}.h\"\nint main(void) {{\n    printf(\"%lu %lu\\n\", (unsigned long)sizeof(flexid_{model}_estimator), {});\n    return 0;\n}}\n",
            if controller {
                format!("(unsigned long)sizeof(flexid_{model}_controller)")
            } else {
                "0ul".to_string()
            }
        ),
    )
    .unwrap();
    let exe = dir.join("sizes");
    run_ok(
        Command::new("cc")
            .args(["-std=c99", "-Wall", "-Werror"])
            .arg(&prog)
            .arg(format!("-I{}", dir.display()))
            .arg("-o")
            .arg(&exe),
        "cc sizes.c",
    );
    let out = String::from_utf8(run_ok(&mut Command::new(&exe), "sizes").stdout).unwrap();
    let want = format!(
        "{} {}",
        rep["estimator_bytes"].as_u64().unwrap(),
        rep["controller_bytes"].as_u64().unwrap()
    );
    assert_eq!(
        out.trim(),
        want,
        "{model}: sizeof against the export's report"
    );
    let readme = std::fs::read_to_string(dir.join("README.md")).unwrap();
    assert!(
        readme.contains(&format!("{} bytes", rep["estimator_bytes"])),
        "{model}: README sizes"
    );
}

fn parse_control(s: &str) -> Vec<(u64, u64, u64, String)> {
    let mut lines = s.lines();
    assert_eq!(
        lines.next(),
        Some("theta_m_ref,theta_t_hat,estimate_kg,status")
    );
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let num = |x: &str| -> u64 {
                let v: f64 = x.parse().unwrap_or(f64::NAN);
                if v.is_nan() { u64::MAX } else { v.to_bits() }
            };
            (num(f[0]), num(f[1]), num(f[2]), f[3].to_string())
        })
        .collect()
}

/// The control example against `flexid control` on a closed-loop trace of
/// the distributed beam with a missing reading, a spike, a reference
/// change and a caller's rearm: every output line equal to the bit.
#[test]
fn control_equals_flexid_control() {
    let dir = scratch("control");
    let mut models = 0;
    for model in shipped() {
        let probe = dir.join(format!("{model}-probe"));
        if !export(&model, &probe, "f64", &[])["controller"]
            .as_bool()
            .unwrap()
        {
            continue;
        }
        models += 1;
        for (float, r) in control_matches(&model, &model, "0.08", &dir) {
            assert!(
                r.iter().any(|x| x.3 == "converged"),
                "{model} {float}: the run must converge to test the switch"
            );
        }
    }
    assert!(models >= 2, "{models} shipped models with a controller");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The same for an arm of structure `modal` (`tests/arms/steel_rod.toml`):
/// its rows' state feedback beside the PD law, in C as in Rust.
#[test]
fn modal_control_equals_flexid_control() {
    let dir = scratch("control-modal");
    let file = root().join("tests/arms/steel_rod.toml");
    let file = file.to_str().unwrap();
    let out = export(file, &dir.join("probe"), "f64", &[]);
    assert_eq!(out["controller"], true, "{out}");
    let runs = control_matches(file, "steel_rod", "0.2", &dir);
    assert_eq!(runs.len(), 2);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The parsed lines of a control run ([`parse_control`]).
type ControlLines = Vec<(u64, u64, u64, String)>;

/// Runs the exported controller (f32 and f64) and `flexid control` on
/// `model`'s closed-loop trace at `payload`; asserts every line equal and
/// returns the Rust lines per float.
fn control_matches(
    model: &str,
    tag: &str,
    payload: &str,
    dir: &Path,
) -> Vec<(&'static str, ControlLines)> {
    let trace = arm_trace_at(model, tag, payload, dir, true);
    let text = std::fs::read_to_string(&trace).unwrap();
    let mut lines = text.lines();
    let cols: Vec<&str> = lines.next().unwrap().split(',').collect();
    let (th, g) = (
        cols.iter().position(|c| *c == "theta_m").unwrap(),
        cols.iter().position(|c| *c == "gamma_c").unwrap(),
    );
    let mut input = String::new();
    for (i, l) in lines.enumerate() {
        let f: Vec<&str> = l.split(',').collect();
        let r = if i < 5 {
            0.0
        } else if i < 700 {
            1.0
        } else {
            0.5
        };
        let rearm = if i == 750 { ",1" } else { "" };
        // A missing reading (θm and Γc) besides the trace's spikes.
        let (t, gc) = if i == 400 {
            ("nan", "nan")
        } else {
            (f[th], f[g])
        };
        input.push_str(&format!("{r},{t},{gc}{rearm}\n"));
    }
    let mut runs = Vec::new();
    for float in ["f32", "f64"] {
        let out = dir.join(format!("{tag}-{float}"));
        export(model, &out, float, &[]);
        let exe = dir.join(format!("control-{tag}-{float}"));
        compile(&out, "control.c", &exe);
        let c = parse_control(&pipe(&exe, &[], input.as_bytes()));
        let mut cmd = flexid();
        cmd.args(["control", model]);
        if float == "f32" {
            cmd.arg("--f32");
        }
        let r = parse_control(&pipe(
            Path::new(env!("CARGO_BIN_EXE_flexid")),
            &cmd.get_args()
                .map(|a| a.to_str().unwrap())
                .collect::<Vec<_>>(),
            input.as_bytes(),
        ));
        assert_eq!(c.len(), r.len());
        assert!(!r.is_empty(), "{tag} {float}: no output");
        for (k, (a, b)) in c.iter().zip(&r).enumerate() {
            assert_eq!(a, b, "{tag} {float}: sample {k}");
        }
        runs.push((float, r));
    }
    runs
}

/// Pick and place with change detection (`--change-detection`): the
/// exported controller rearms itself where the Rust one does.
#[test]
fn change_detection_equals_flexid_control() {
    let dir = scratch("detect");
    let sched = dir.join("schedule.csv");
    std::fs::write(
        &sched,
        "t,theta_t_ref,payload_kg\n0,1,0.05\n2,0,0.15\n4,1,0.03\n6,0,0.12\n",
    )
    .unwrap();
    let csv = dir.join("pp.csv");
    run_ok(
        flexid()
            .args(["simulate", "lab_arm", "--schedule"])
            .arg(&sched)
            .args(["--plant", "distributed:5", "--noise-var", "1e-5"])
            .args(["--encoder-step", "7e-5", "--change-detection", "--csv"])
            .arg(&csv),
        "simulate --schedule",
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let cols: Vec<&str> = lines.next().unwrap().split(',').collect();
    let at = |n: &str| cols.iter().position(|c| *c == n).unwrap();
    let (r, th, g) = (at("theta_t_ref"), at("theta_m"), at("gamma_c"));
    let input: String = lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            format!("{},{},{}\n", f[r], f[th], f[g])
        })
        .collect();
    for float in ["f32", "f64"] {
        let out = dir.join(format!("x-{float}"));
        export("lab_arm", &out, float, &["--change-detection"]);
        let exe = dir.join(format!("control-{float}"));
        compile(&out, "control.c", &exe);
        let c = parse_control(&pipe(&exe, &[], input.as_bytes()));
        let mut args = vec!["control", "lab_arm", "--change-detection"];
        if float == "f32" {
            args.push("--f32");
        }
        let rust = parse_control(&pipe(
            Path::new(env!("CARGO_BIN_EXE_flexid")),
            &args,
            input.as_bytes(),
        ));
        assert_eq!(c, rust, "{float}");
        // A detection happened: the status goes back to identifying after
        // a convergence.
        let back = rust
            .windows(2)
            .filter(|w| w[0].3 == "converged" && w[1].3 == "identifying")
            .count();
        assert!(back >= 1, "{float}: no detection in the run");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The CMSIS-DSP layout (`--cmsis`): each path's stages run by CMSIS's
/// arm_biquad_cascade_df2T recursion (y = b0 x + d1; d1 = b1 x + a1 y + d2;
/// d2 = b2 x + a2 y, written here from CMSIS's documentation) equal the
/// direct DF2T of the model's sections (runtime::sos) to rounding.
#[test]
fn cmsis_layout_matches_a_direct_df2t() {
    let dir = scratch("cmsis");
    let out = dir.join("x");
    let rep = export("lab_arm", &out, "f64", &["--cmsis"]);
    let files: Vec<&str> = rep["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    assert!(files.contains(&"flexid_lab_arm_cmsis.h"), "{files:?}");
    let prog = dir.join("cmsis_check.c");
    std::fs::write(
        &prog,
        r#"#include <stdio.h>
#include "flexid_lab_arm_cmsis.h"
static void cascade(const double *c, unsigned stages, const double *x, double *y, unsigned n) {
    double st[64][2] = {{0}};
    for (unsigned k = 0; k < n; k++) {
        double v = x[k];
        for (unsigned s = 0; s < stages; s++) {
            const double *b = c + 5 * s;
            double acc = b[0] * v + st[s][0];
            st[s][0] = b[1] * v + st[s][1];
            st[s][0] += b[3] * acc;
            st[s][1] = b[2] * v;
            st[s][1] += b[4] * acc;
            v = acc;
        }
        y[k] = stages ? v : 0.0;
    }
}
int main(void) {
    enum { N = 400 };
    static double x[N], y[N];
    const double *c[4] = {flexid_lab_arm_cmsis_n_theta, flexid_lab_arm_cmsis_n_gamma,
                          flexid_lab_arm_cmsis_d_theta, flexid_lab_arm_cmsis_d_gamma};
    const unsigned st[4] = {FLEXID_LAB_ARM_CMSIS_N_THETA_STAGES, FLEXID_LAB_ARM_CMSIS_N_GAMMA_STAGES,
                            FLEXID_LAB_ARM_CMSIS_D_THETA_STAGES, FLEXID_LAB_ARM_CMSIS_D_GAMMA_STAGES};
    for (unsigned k = 0; k < N; k++) x[k] = (k == 0 ? 1.0 : 0.0) + 1e-3 * (double)(k % 17);
    for (int p = 0; p < 4; p++) {
        cascade(c[p], st[p], x, y, N);
        for (unsigned k = 0; k < N; k++) printf("%d %u %.17e\n", p, k, y[k]);
    }
    return 0;
}
"#,
    )
    .unwrap();
    let exe = dir.join("cmsis_check");
    run_ok(
        Command::new("cc")
            .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"])
            .arg(&prog)
            .arg(out.join("flexid_lab_arm_cmsis.c"))
            .arg(format!("-I{}", out.display()))
            .arg("-o")
            .arg(&exe),
        "cc cmsis_check",
    );
    let printed = String::from_utf8(run_ok(&mut Command::new(&exe), "cmsis_check").stdout).unwrap();
    // The direct evaluation: the model's sections in runtime::sos::df2t.
    let m = model_derive::model::Model::from_path(&root().join("models/lab_arm.toml")).unwrap();
    let d = estimator_codegen::discretize_default(&m).unwrap();
    let mut worst = 0.0f64;
    let mut stages = 0;
    for (p, secs) in d.sections.iter().enumerate() {
        stages += secs.len();
        let coefs: Vec<[f64; 5]> = secs
            .iter()
            .map(|s| [s[0], s[1], s[2], s[4], s[5]])
            .collect();
        let mut state = vec![[0.0f64; 2]; coefs.len()];
        let mut casc = runtime::sos::Cascade::new(&coefs[..], &mut state[..]).unwrap();
        let ys: Vec<f64> = (0..400)
            .map(|k| {
                let x = if k == 0 { 1.0 } else { 0.0 } + 1e-3 * (k % 17) as f64;
                casc.update(x)
            })
            .collect();
        let scale = ys.iter().fold(0.0f64, |a, v| a.max(v.abs())).max(1e-300);
        for line in printed.lines().filter(|l| l.starts_with(&format!("{p} "))) {
            let f: Vec<&str> = line.split(' ').collect();
            let k: usize = f[1].parse().unwrap();
            let v: f64 = f[2].parse().unwrap();
            worst = worst.max((v - ys[k]).abs() / scale);
        }
    }
    assert!(stages > 0);
    // The two recursions differ only in the order of one addition.
    assert!(
        worst < 1e-12,
        "CMSIS layout differs from the direct DF2T by {worst:e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Bad input: a model that fails validation is refused with the file and
/// key, and no directory is left; a directory that is not an earlier
/// export is refused and left alone; an earlier export is replaced whole.
#[test]
fn export_is_atomic_and_refuses_bad_input() {
    let dir = scratch("bad");
    let bad = dir.join("bad.toml");
    let text = std::fs::read_to_string(root().join("models/lab_arm.toml")).unwrap();
    let broken = text.replacen("[beam]", "[beam]\nlength = -1.0", 1);
    // A duplicate key or a negative length: either way refused, naming the file.
    std::fs::write(&bad, broken).unwrap();
    let out = dir.join("never");
    let o = flexid()
        .args(["export-c"])
        .arg(&bad)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("bad.toml") && err.contains("length"), "{err}");
    assert!(!out.exists());
    // f32 coefficients that fail the pole check (ω_f·T = 2e-4): refused
    // with the reason, nothing written.
    let tight = dir.join("tight.toml");
    let t = text
        .lines()
        .take_while(|l| !l.starts_with("[controller]"))
        .map(|l| {
            if l.starts_with("period =") {
                "period = 0.0002".to_string()
            } else if l.starts_with("cutoff =") {
                "cutoff = 1.0".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(&tight, t).unwrap();
    let o = flexid()
        .args(["export-c"])
        .arg(&tight)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("tight.toml") && err.contains("after rounding the coefficients to f32"),
        "{err}"
    );
    assert!(!out.exists());
    // Not an export: refused, untouched.
    let mine = dir.join("mine");
    std::fs::create_dir_all(&mine).unwrap();
    std::fs::write(mine.join("notes.txt"), "keep").unwrap();
    let o = flexid()
        .args(["export-c", "lab_arm_two_mass", "--out"])
        .arg(&mine)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not an earlier flexid export"));
    assert_eq!(
        std::fs::read_to_string(mine.join("notes.txt")).unwrap(),
        "keep"
    );
    // An earlier export: replaced whole (the f64 export's type is double).
    let x = dir.join("x");
    export("lab_arm_two_mass", &x, "f32", &["--cmsis"]);
    assert!(x.join("flexid_lab_arm_two_mass_cmsis.c").exists());
    export("lab_arm_two_mass", &x, "f64", &[]);
    assert!(!x.join("flexid_lab_arm_two_mass_cmsis.c").exists());
    let h = std::fs::read_to_string(x.join("flexid_lab_arm_two_mass.h")).unwrap();
    assert!(h.contains("typedef double flexid_lab_arm_two_mass_real;"));
    let siblings: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains("flexid-tmp"))
        .collect();
    assert!(siblings.is_empty(), "temporary directories left behind");
    // A bad --float is a usage error.
    let o = flexid()
        .args(["export-c", "lab_arm", "--float", "f16", "--out"])
        .arg(dir.join("y"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}
