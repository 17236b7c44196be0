//! Identification on the seeded family of arms, reduced for CI: the first
//! `FLEXID_FAMILY_ARMS` (default 20) arms of `flexid::family`, each file
//! giving the beam and the sampling period only, at its five payloads × ζ ∈
//! {0, 0.013, 0.03} unknown to the file, open loop on distributed:5 with Γc
//! noise at 1.5 % of the peak and encoder steps (`flexid::armident`). The
//! full family is `flexid reproduce --tables arms --seeds 100`.
//!
//! Asserted, in f64 and in f32 (the same arms, the generated f32
//! coefficients' rounding): no converged estimate more than 10 % off without
//! a fault, anywhere; and the family's goals (|error| ≤ 1 % in ≥ 95 % of
//! the cases, ≤ 3 Cramér–Rao bounds in ≥ 90 %, converged within 1.5 loaded
//! first-mode periods in ≥ 95 %). The first 20 arms hold the family's
//! slowest (ω₁ = 1.2–1.5 rad/s at T = 1–2 ms), where a direct-form bank
//! loses its poles in f32.

use flexid::armident::{Case, Conditions, cases, goals_missed, summarise};
use flexid::family::arm;

fn family_cases(arms: u64, c: &Conditions) -> Vec<(u64, Case)> {
    let seeds: Vec<u64> = (0..arms).collect();
    // Two threads: the machine CI runs on has two cores.
    let halves: Vec<Vec<u64>> = seeds
        .chunks(seeds.len().div_ceil(2).max(1))
        .map(<[u64]>::to_vec)
        .collect();
    std::thread::scope(|s| {
        let handles: Vec<_> = halves
            .iter()
            .map(|h| {
                s.spawn(move || {
                    h.iter()
                        .flat_map(|&seed| {
                            let cs =
                                cases(&arm(seed), c).unwrap_or_else(|e| panic!("arm {seed}: {e}"));
                            cs.into_iter().map(move |k| (seed, k))
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("a worker panicked"))
            .collect()
    })
}

fn check(c: &Conditions) {
    let arms: u64 = std::env::var("FLEXID_FAMILY_ARMS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20);
    let all = family_cases(arms, c);
    assert_eq!(all.len() as u64, arms * 15, "every arm ran its 15 cases");
    let wrong: Vec<String> = all
        .iter()
        .filter(|(_, c)| c.wrong_without_fault())
        .map(|(s, c)| {
            format!(
                "arm {s} at {} kg, ζ = {}: {:+.2} %",
                c.payload_kg, c.damping, c.error_pct
            )
        })
        .collect();
    assert!(wrong.is_empty(), "wrong without a fault: {wrong:?}");
    let s = summarise(all.iter().map(|(_, c)| c));
    let missed = goals_missed(&s);
    assert!(missed.is_empty(), "{missed:?} ({s:?})");
}

#[test]
fn family_arms_identify_by_default_and_no_estimate_is_wrong_without_a_fault() {
    check(&Conditions::default());
}

#[test]
fn family_arms_identify_in_f32() {
    check(&Conditions {
        f32: true,
        ..Conditions::default()
    });
}

/// A gauge offset of 5 % of the peak Γc, on a file that estimates it
/// (`[sensors] gauge_offset = "estimate"`): every case's estimate is the
/// one without the offset to within 0.2 % of the payload (the profiled cost
/// does not see a constant), and the family's goals still hold with the
/// information the offset costs.
#[test]
fn a_gauge_offset_of_5_percent_costs_at_most_0_2_percent() {
    let arms: u64 = std::env::var("FLEXID_FAMILY_ARMS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20)
        .min(10);
    let with = |share: f64| Conditions {
        offset_share: share,
        gauge_offset: Some(model_derive::model::GaugeOffset::Estimate),
        ..Conditions::default()
    };
    let clean = family_cases(arms, &with(0.0));
    let offset = family_cases(arms, &with(0.05));
    assert_eq!(clean.len(), offset.len());
    let moved: Vec<String> = clean
        .iter()
        .zip(&offset)
        .filter(|((_, a), (_, b))| {
            !(a.converged && b.converged && (a.error_pct - b.error_pct).abs() <= 0.2)
        })
        .map(|((s, a), (_, b))| {
            format!(
                "arm {s} at {} kg, ζ = {}: {:+.3} % → {:+.3} % (converged {} / {})",
                a.payload_kg, a.damping, a.error_pct, b.error_pct, a.converged, b.converged
            )
        })
        .collect();
    assert!(moved.is_empty(), "the offset moved: {moved:?}");
    let s = summarise(offset.iter().map(|(_, c)| c));
    let missed = goals_missed(&s);
    assert!(missed.is_empty(), "{missed:?} ({s:?})");
}
