//! The host reference of the Cortex-M4F firmware (`firmware/qemu-m4f`).
//!
//! The firmware replays the committed closed-loop trace
//! `firmware/qemu-m4f/trace/lab_arm_table8_99g_seed1.csv` through
//! `runtime::models::lab_arm::f32::adaptive()` and compares what it gets
//! with `firmware/qemu-m4f/expected.txt`. This test runs the very same code
//! on the host — `firmware/qemu-m4f/src/check.rs` is included here verbatim —
//! over the same trace, read the same way (f64 text rounded with `as f32`),
//! and requires `expected.txt` to be exactly what it produces. So the
//! firmware's expectation is the host's f32 run, never a hand-edited number.
//!
//! After a deliberate change (model, estimator, controller, trace),
//! regenerate with
//! `FLEXID_BLESS=1 cargo test -p tests --test firmware_reference`.

#[allow(dead_code)]
#[path = "../../firmware/qemu-m4f/src/check.rs"]
mod check;

use std::path::PathBuf;

const TRACE: &str = "trace/lab_arm_table8_99g_seed1.csv";
const HEADER: &str = "t,theta_t_ref,theta_m,gamma_c,theta_m_ref";

// The tolerances the firmware applies (written into expected.txt). The run
// is in fact bit-exact (the digest says so on every firmware run); the
// tolerances leave room for a different, still correctly rounded libm or
// code generator on another toolchain, and no more.
/// Samples: the target must converge and switch at exactly the host's sample.
const TOLERANCE_SAMPLE: &str = "0";
/// kg, on the converged and final estimates (1 mg; ~134 f32 ulps at 0.1 kg).
const TOLERANCE_ESTIMATE: &str = "1e-6";
/// On Kp and Kv (about 10 ulps of |Kp| ~ 0.7).
const TOLERANCE_GAIN: &str = "1e-6";
/// rad, on every θm_ref output against the simulator's trace.
const TOLERANCE_THETA_M_REF: &str = "1e-6";

fn firmware_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../firmware/qemu-m4f")
}

fn read_trace() -> Vec<check::Sample> {
    let path = firmware_dir().join(TRACE);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    assert_eq!(lines.next().map(str::trim), Some(HEADER));
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            // As build.rs and `flexid simulate --f32` do: f64, then `as f32`.
            let c: Vec<f32> = l
                .split(',')
                .map(|s| s.trim().parse::<f64>().unwrap() as f32)
                .collect();
            assert_eq!(c.len(), 5, "{l}");
            check::Sample {
                theta_t_ref: c[1],
                theta_m: c[2],
                gamma_c: c[3],
                theta_m_ref: c[4],
            }
        })
        .collect()
}

fn opt(x: Option<u32>) -> String {
    x.map_or_else(|| "none".to_string(), |v| v.to_string())
}

fn render(out: &check::Outcome) -> String {
    let estimate = out.converged.map_or(f32::NAN, |(_, e)| e);
    format!(
        "# The host's f32 run of runtime::models::lab_arm::f32::adaptive() over the\n\
         # trace below (src/check.rs, shared with tests/tests/firmware_reference.rs).\n\
         # Written by that test (FLEXID_BLESS=1) and checked by it; embedded by\n\
         # build.rs; the firmware fails (semihosting EXIT_FAILURE) when its own\n\
         # run differs by more than the tolerances.\n\
         model = lab_arm\n\
         trace = {TRACE}\n\
         samples = {}\n\
         converged_sample = {}\n\
         estimate = {estimate:?}    # kg, at the converged sample\n\
         final_estimate = {:?}    # kg, after the last sample\n\
         nominal_kp = {:?}\n\
         nominal_kv = {:?}    # s\n\
         switch_sample = {}    # first output on the identified gains\n\
         kp = {:?}    # after the last sample\n\
         kv = {:?}    # s\n\
         ref_mismatches = {}    # theta_m_ref outputs not bit-identical to the simulator's\n\
         digest = {:#010x}    # FNV-1a over every sample's estimate, std, theta_m_ref, Kp, Kv bits\n\
         tolerance_sample = {TOLERANCE_SAMPLE}\n\
         tolerance_estimate = {TOLERANCE_ESTIMATE}    # kg\n\
         tolerance_gain = {TOLERANCE_GAIN}\n\
         tolerance_theta_m_ref = {TOLERANCE_THETA_M_REF}    # rad\n",
        out.samples,
        opt(out.converged.map(|c| c.0)),
        out.final_estimate,
        out.nominal.0,
        out.nominal.1,
        opt(out.switched.map(|s| s.0)),
        out.gains.0,
        out.gains.1,
        out.ref_mismatches,
        out.digest,
    )
}

#[test]
fn expected_txt_is_the_host_f32_run_of_the_trace() {
    let trace = read_trace();
    assert_eq!(trace.len(), 1001, "2 s at T = 2 ms, samples 0..=1000");
    let out = check::run(&trace);
    let text = render(&out);
    let path = firmware_dir().join("expected.txt");
    if std::env::var_os("FLEXID_BLESS").is_some() {
        std::fs::write(&path, &text).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap();
    assert_eq!(
        committed, text,
        "firmware/qemu-m4f/expected.txt is not the host's f32 run; \
         if the change is deliberate, regenerate with FLEXID_BLESS=1"
    );
}

#[test]
fn the_generated_controller_is_what_the_simulator_ran() {
    // The trace's theta_m_ref column is the simulator's f32 adaptive loop
    // (`flexid simulate --loop adaptive --f32`); the generated
    // `lab_arm::f32::adaptive()` replayed on its measurements must give
    // the same outputs, bit for bit.
    let out = check::run(&read_trace());
    assert_eq!(out.ref_mismatches, 0, "max |diff| {}", out.ref_max_diff);
}

#[test]
fn the_trace_identifies_the_payload_and_switches_gains() {
    // Table 8's 99.82 g with noise (seed 1): the host run must converge
    // close to it and switch to identified gains, or the firmware check
    // would prove little.
    let out = check::run(&read_trace());
    let (sample, estimate) = out.converged.expect("the host f32 run converges");
    assert!(sample > 40 && sample < 1000, "{sample}");
    assert!((estimate - 0.09982).abs() < 0.005, "{estimate}");
    let (switch, payload) = out.switched.expect("the gains switch");
    assert_eq!(
        switch, sample,
        "the switch acts on the converged sample's output"
    );
    assert_eq!(payload, estimate);
    assert_ne!(out.gains, out.nominal);
}
