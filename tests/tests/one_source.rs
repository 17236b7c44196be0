//! One source of truth from model file to runtime: for every model built
//! into the runtime, the generated constants (`CONFIG`, `GAINS`, `NOMINAL`,
//! `LOOP`, the bank's rows, dampings and coordinates) equal, bit for bit in
//! f32 and f64, what the host library builds from the same file — and the
//! host therefore runs the generated code for it ("generated" engine), so
//! a CLI result on a shipped model is the firmware's result.

use estimator_codegen::Discretized;
use flexid::engine::{GeneratedLoop, OwnedFilters, Sample, config_for, filters_for_method};

/// Every model the runtime was built with, discretised as its build script
/// discretised them (from the embedded copies of `models/`).
fn built_in() -> Vec<Discretized> {
    let names = runtime::models::NAMES;
    assert!(names.len() >= 4, "{names:?}");
    names
        .iter()
        .map(|n| {
            let m = flexid::models::load(n).unwrap_or_else(|e| panic!("{n}: {e}"));
            estimator_codegen::discretize_default(&m).unwrap_or_else(|e| panic!("{n}: {e}"))
        })
        .collect()
}

/// Debug text of floats is their shortest round-trip form: equal text is
/// equal bits (for the finite values compared here).
fn same<A: std::fmt::Debug, B: std::fmt::Debug>(a: &A, b: &B) -> bool {
    format!("{a:?}") == format!("{b:?}")
}

fn check<T: Sample>(d: &Discretized)
where
    T::Any: Copy,
{
    let name = &d.model.name;
    let any = T::generated(name).expect("built in");
    let generated = runtime_config::<T>(&any);
    let host = config_for::<T>(d, None);
    assert!(
        same(&generated, &host),
        "{name}: CONFIG\n generated {generated:?}\n host      {host:?}"
    );
    // The outer loop.
    let gen_loop = runtime_controller::<T>(&any);
    match (d.controller().unwrap(), gen_loop) {
        (Some(cd), Some((rows, nominal, cfg))) => {
            let (h_rows, h_nominal, h_cfg) = flexid::scenario::host_loop::<T>(d, cd);
            assert!(same(&rows, &h_rows), "{name}: GAINS");
            assert!(same(&nominal, &h_nominal), "{name}: NOMINAL");
            assert!(same(&cfg, &h_cfg), "{name}: LOOP");
        }
        (None, None) => {}
        (h, g) => panic!(
            "{name}: controller on the host {}, generated {}",
            h.is_some(),
            g.is_some()
        ),
    }
    // The bank: rows, dampings, coordinates. It is generated for the
    // models whose method is oe (the others keep their filters lean and the
    // host runs a bank for `--estimator oe` on the interpreter).
    let owned = OwnedFilters::<T>::from_sections(&d.sections).with_bank(d.bank.as_ref());
    let (gen_modes, gen_z) = T::generated_bank(&any);
    let oe = host.method == runtime::Method::Oe;
    match owned.bank() {
        Some(b) if oe => {
            assert!(!gen_modes.is_empty(), "{name}: no generated bank");
            assert!(same(&b.modes(), &gen_modes), "{name}: BANK");
            assert!(same(&b.dampings(), &gen_z), "{name}: BANK_DAMPINGS");
            assert!(
                same(&b.coordinates(), &runtime_coordinates::<T>(&any)),
                "{name}: BANK_COORDINATES"
            );
        }
        _ => assert!(
            gen_modes.is_empty(),
            "{name}: a generated bank the host has not"
        ),
    }
    // Hence the host runs the generated code: the paths always, the bank
    // where it was generated.
    assert_eq!(
        filters_for_method::<T>(d, false).engine(),
        "generated",
        "{name}"
    );
    if oe {
        assert_eq!(
            filters_for_method::<T>(d, true).engine(),
            "generated",
            "{name} (bank)"
        );
    }
}

fn runtime_config<T: Sample>(any: &T::Any) -> runtime::Config<T> {
    <T as Sample>::generated_config(any)
}
fn runtime_controller<T: Sample>(any: &T::Any) -> Option<GeneratedLoop<T>> {
    <T as Sample>::generated_controller(any)
}
fn runtime_coordinates<T: Sample>(any: &T::Any) -> &'static [runtime::bank::Coordinate<T>] {
    <T as Sample>::generated_coordinates(any)
}

#[test]
fn generated_constants_equal_the_hosts_on_every_built_in_model() {
    for d in built_in() {
        check::<f64>(&d);
        check::<f32>(&d);
    }
}
