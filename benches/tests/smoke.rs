//! Smoke runs of the benchmark driver in its quick modes: every table is
//! produced and well formed. No timing is asserted anywhere; the only
//! numeric assertion is the derivation's accuracy, which is not a timing.
//! `callgrind_quick` needs valgrind and is `#[ignore]`d (CI runs it with
//! `--include-ignored`).

use std::process::Command;

fn fxbench(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_fxbench"))
        .args(args)
        .output()
        .expect("fxbench runs");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "fxbench {args:?} failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

#[test]
fn sizes_table() {
    let s = fxbench(&["sizes"]);
    for m in benches::MODELS {
        assert!(s.contains(&format!("| {m} | f32 |")), "{s}");
        assert!(s.contains(&format!("| {m} | f64 |")), "{s}");
    }
}

#[test]
fn scaling_quick_is_accurate() {
    let s = fxbench(&["scaling", "--quick"]);
    let rows: Vec<&str> = s
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| n "))
        .collect();
    assert_eq!(rows.len(), 4, "{s}");
    for r in rows {
        let cols: Vec<&str> = r.split('|').map(str::trim).collect();
        assert!(!cols[5].starts_with("error"), "{r}");
        let err: f64 = cols[11].parse().expect("zpk error column");
        assert!(err < 1e-9, "g_ij relative error {err} in {r}");
    }
}

#[test]
fn throughput_quick() {
    let s = fxbench(&["throughput", "--quick", "--threads", "2"]);
    assert!(
        s.contains("| at convergence (as Table 8) | 20 | 2 |"),
        "{s}"
    );
    assert!(s.contains("per sample"), "{s}");
}

#[test]
#[ignore = "needs valgrind; run by .ci/run with --include-ignored"]
fn callgrind_quick() {
    let s = fxbench(&["callgrind", "--quick"]);
    assert!(s.contains("| lab_arm | f32 |"), "{s}");
}
