//! Adding a new beam model file to `models/` and rebuilding (README.md, "A
//! model file"): a scratch models folder with one extra, never-seen model is
//! handed to the runtime's build script (FLEXID_MODELS_DIR), a tiny crate that
//! uses the new module is built against it, run, and must print the module's
//! estimate.
//! Also: a broken model file fails the build with the file, key and reason.
//!
//! Both build the runtime's generator in the firmware profile (minutes on 2
//! cores from an empty target dir), so they are `#[ignore]`d by the README's
//! test command; `.ci/run` runs them (`cargo test --workspace --test
//! add_model -- --ignored`: with `--workspace` the features are the test
//! command's, so nothing it built is rebuilt), before the Cortex-M4F images
//! that reuse the generator's build.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .canonicalize()
        .unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("flexid-add-model-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The release profile of `firmware/qemu-m4f/Cargo.toml`, copied into the
/// probe: with the same profile and the same host-side features (below), the
/// probe's build of the runtime's generator (estimator-codegen and its
/// dependencies, run on the host by the build script) is the one the
/// Cortex-M4F images use, and a CI run builds it once for all of them.
fn firmware_profile() -> String {
    let toml = std::fs::read_to_string(root().join("firmware/qemu-m4f/Cargo.toml")).unwrap();
    let at = toml
        .find("[profile.release]")
        .expect("firmware/qemu-m4f/Cargo.toml has a [profile.release]");
    toml[at..].to_string()
}

fn write_probe(dir: &Path, main: &str) -> PathBuf {
    let krate = dir.join("probe");
    std::fs::create_dir_all(krate.join("src")).unwrap();
    std::fs::write(
        krate.join("Cargo.toml"),
        format!(
            "[package]\nname = \"probe\"\nversion = \"0.0.0\"\nedition = \"2024\"\n[workspace]\n[dependencies]\nruntime = {{ package = \"flexid-runtime\", path = \"{}\" }}\n\
             # Not used (proc macros, run on the host): they turn on syn's `extra-traits`\n\
             # as in firmware/qemu-m4f, so the generator's build is shared with it.\n\
             cortex-m-macros = \"0.7.8\"\ncortex-m-rt-macros = \"0.7.7\"\n{}",
            root().join("runtime").display(),
            firmware_profile()
        ),
    )
    .unwrap();
    // The versions the firmware builds use (the probe is resolved offline).
    std::fs::copy(
        root().join("firmware/qemu-m4f/Cargo.lock"),
        krate.join("Cargo.lock"),
    )
    .unwrap();
    std::fs::write(krate.join("src/main.rs"), main).unwrap();
    krate
}

fn cargo(krate: &Path, models: &Path, target: &Path, args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO"))
        .args(args)
        // The firmware profile (optimised build scripts, as README asks of a
        // crate that depends on `runtime`: the build script designs and
        // verifies the outer loop).
        .arg("--release")
        // An explicit target, as for the Cortex-M4F images: the build
        // script's dependencies are then host units, built as there.
        .arg("--target")
        .arg(host_triple())
        .arg("--manifest-path")
        .arg(krate.join("Cargo.toml"))
        .env("FLEXID_MODELS_DIR", models)
        .env("CARGO_TARGET_DIR", target)
        // A throw-away build: no incremental cache (disk on CI machines is
        // small), and the probe itself unoptimised (its own code and the
        // runtime's generated modules; the build script and its generator
        // keep the profile's build-override, shared with the firmware:
        // the root's opt-level and codegen-units do not reach them, its
        // `lto` does, so that stays).
        .env("CARGO_INCREMENTAL", "0")
        .env("CARGO_PROFILE_RELEASE_OPT_LEVEL", "0")
        .env("CARGO_PROFILE_RELEASE_CODEGEN_UNITS", "16")
        .output()
        .unwrap()
}

/// The host's target triple (`rustc -vV`).
fn host_triple() -> String {
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let out = Command::new(rustc).arg("-vV").output().unwrap();
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .find_map(|l| l.strip_prefix("host: "))
        .expect("rustc -vV names the host")
        .trim()
        .to_string()
}

/// The probe's target dir: the one the Cortex-M4F images are built in
/// (`.ci/run`), inside the workspace's (so `cargo clean` removes it and it
/// sits on the disk the build was sized for), shared by both tests so the
/// dependencies are built once.
fn probe_target() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target"))
        .join("firmware")
}

const EXTRA: &str = r#"
name = "scratch_arm"
[beam]
length = 0.5
youngs_modulus = 70.0e9
radius = 1.0e-3
masses = 3
mass = 0.004
[sampling]
period = 0.001
[filter]
cutoff = 12.0
"#;

#[test]
#[ignore = "slow (builds the generator); run by .ci/run: cargo test --workspace --test add_model -- --ignored"]
fn a_new_model_file_becomes_a_module() {
    let dir = scratch("ok");
    let models = dir.join("models");
    std::fs::create_dir_all(&models).unwrap();
    std::fs::copy(
        root().join("models/lab_arm.toml"),
        models.join("lab_arm.toml"),
    )
    .unwrap();
    std::fs::write(models.join("scratch_arm.toml"), EXTRA).unwrap();
    let krate = write_probe(
        &dir,
        r#"fn main() {
    use runtime::models::scratch_arm;
    let mut e = scratch_arm::f32::estimator();
    let s = e.update(0.0, 0.0);
    assert!(s.accepted);
    println!("{} n={} sections={} names={:?}", scratch_arm::NAME, scratch_arm::MASSES, scratch_arm::f64::TOTAL_SECTIONS, runtime::models::NAMES);
}"#,
    );
    let target = probe_target();
    let out = cargo(&krate, &models, &target, &["run", "--quiet"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "build failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("scratch_arm n=3"), "{stdout}");
    assert!(stdout.contains("\"lab_arm\", \"scratch_arm\""), "{stdout}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
#[ignore = "slow (builds the generator); run by .ci/run: cargo test --workspace --test add_model -- --ignored"]
fn a_broken_model_file_fails_the_build_with_its_name_and_key() {
    let dir = scratch("bad");
    let models = dir.join("models");
    std::fs::create_dir_all(&models).unwrap();
    std::fs::write(
        models.join("broken.toml"),
        EXTRA.replace("radius = 1.0e-3", "radius = -1.0e-3"),
    )
    .unwrap();
    let krate = write_probe(&dir, "fn main() {}");
    let target = probe_target();
    let out = cargo(&krate, &models, &target, &["build", "--quiet"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.contains("models/broken.toml:6:1: key `beam.radius`: must be positive"),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
