//! The reproduction's goals that flexid reaches, asserted; the rows it misses
//! are not hidden: `flexid reproduce` prints them beside the paper's numbers.

use flexid::reproduce::{parse_tables, run_tables};

#[test]
fn tables_2_4_and_6plus_reach_their_goals() {
    let tables = parse_tables("2,4,6+").unwrap();
    let (tabs, _) = run_tables(&tables, 2.0, |_| {}).unwrap();
    assert_eq!(tabs.len(), 3);
    for t in &tabs {
        let goal = match t.table.as_str() {
            "2" => 0.5,
            "4" => 1.0,
            _ => 1.0,
        };
        for r in t.rows.iter().filter(|r| r.method == "flexid") {
            assert!(
                r.converged,
                "table {} {} g did not converge",
                t.table, r.payload_g
            );
            assert!(
                r.error_pct.abs() <= goal,
                "table {} {} g: {} %",
                t.table,
                r.payload_g,
                r.error_pct
            );
            assert!(
                r.time_s.unwrap() <= 0.5,
                "table {} {} g: {:?} s",
                t.table,
                r.payload_g,
                r.time_s
            );
            assert_eq!(
                r.engine, "generated",
                "the built-in model must run the generated code"
            );
        }
        // Every flexid row beats the paper's printed error where the paper has one.
        for pair in t.rows.chunks(3) {
            assert_eq!(
                (
                    pair[0].method.as_str(),
                    pair[1].method.as_str(),
                    pair[2].method.as_str()
                ),
                ("paper", "flexid", "iv")
            );
            if let (Some(p), f) = (pair[0].paper_error_pct, &pair[1]) {
                assert!(
                    f.error_pct.abs() < p,
                    "table {} {} g: {} % vs paper {} %",
                    t.table,
                    f.payload_g,
                    f.error_pct,
                    p
                );
            }
        }
    }
}

#[test]
fn unknown_tables_are_refused() {
    assert!(
        parse_tables("2,9")
            .unwrap_err()
            .contains("unknown table `9`")
    );
}

/// Table 8 on a small Monte Carlo (100 seeds): flexid's default never
/// converges to a wrong value and its mean error is below the paper's on
/// every row. (The fraction of runs converged within 2 s is measured in
/// BENCHMARKS.md §3 and §7.3; this asserts the floor we reach.)
#[test]
fn table8_small_monte_carlo() {
    let rows = flexid::reproduce::table8(100, &|_, _| {}).unwrap();
    for r in rows.iter().filter(|r| r.method == "flexid") {
        assert_eq!(r.wrong_runs, 0, "{} g", r.payload_g);
        assert!(
            r.converged_runs >= 75,
            "{} g: {} of 100 converged",
            r.payload_g,
            r.converged_runs
        );
        let paper = rows
            .iter()
            .find(|p| p.method == "paper" && p.payload_g == r.payload_g)
            .and_then(|p| p.paper_error_pct)
            .unwrap();
        assert!(
            r.error_pct.abs() < paper,
            "{} g: {} % vs paper {} %",
            r.payload_g,
            r.error_pct,
            paper
        );
    }
}

/// Table 7's nominal row within 1 % of the paper; every row meets the spec.
#[test]
fn table7_nominal_row() {
    let rows = flexid::reproduce::table7().unwrap();
    let nominal = rows
        .iter()
        .find(|r| (r.payload_g - 60.82).abs() < 1e-9)
        .unwrap();
    assert!((nominal.kp / nominal.paper_kp.unwrap() - 1.0).abs() < 0.01);
    assert!((nominal.kv / nominal.paper_kv.unwrap() - 1.0).abs() < 0.01);
    for r in &rows {
        assert!(r.overshoot_pct < 0.5);
    }
    // With the nominal gains, 200 g overshoots (paper Fig. 11: 14 %).
    assert!(rows.last().unwrap().nominal_overshoot_pct > 10.0);
}

/// Table 8+'s goals for flexid's default estimator, on 200 seeds (the
/// reproduction runs 2000; also measured on 10,000): converged in every
/// run, within 0.5 s on average, no wrong convergence, and RMS error within
/// 2× the Cramér–Rao bound at the stopping time, closed and open loop.
/// Measured: RMS/CRLB 0.96–1.07, 0.24–0.48 s.
#[test]
fn table_8plus_default_estimator_is_at_the_cramer_rao_bound() {
    let rows = flexid::table8plus::table8plus_methods(200, Some(&["flexid"]), &|_, _| {}).unwrap();
    assert_eq!(rows.len(), 10);
    for r in &rows {
        assert_eq!(r.converged_runs, r.runs, "{r:?}");
        assert_eq!(r.wrong_runs, 0, "{r:?}");
        assert!(r.time_s.unwrap() <= 0.5, "{r:?}");
        let ratio = r.rms_over_crlb.unwrap();
        assert!((0.5..=2.0).contains(&ratio), "{r:?}");
    }
}

/// oe's own standard deviation (√(σ̂²/Σŝ²) at the stopping sample, from the
/// data alone) tracks the Cramér–Rao bound computed from the plant: the
/// experimenter gets the bound without a plant model. Measured over 100
/// seeds per case: RMS ratio 0.89–1.10 (asserted within 0.8–1.25).
#[test]
fn the_oe_estimators_own_std_tracks_the_bound() {
    use flexid::scenario::{Loop, crlb_std_kg, oe_std_kg, run};
    let m = flexid::reproduce::load("lab_arm").unwrap();
    let d = flexid::reproduce::flexid_variant(&m, 0.0).unwrap();
    for &p in &[0.02134, 0.09982, 0.19992] {
        for closed in [false, true] {
            let mut sc = flexid::reproduce::open_loop(&m, p, simulator::PlantKind::Single, 2.0);
            sc.measurement.noise_variance = 1e-5;
            sc.stop_at_convergence = true;
            if closed {
                sc.reference = simulator::Reference::Step { angle: 1.0 };
                sc.outer = Loop::Adaptive;
            }
            let (mut own, mut bound) = (0.0, 0.0);
            let seeds = 100;
            for seed in 1..=seeds {
                sc.measurement.seed = seed;
                let o = run::<f64>(&d, &sc, None, false).unwrap();
                let k = o.sample.expect("converges");
                own += oe_std_kg(o.at_stop.0, o.at_stop.1, k, m.estimator.bank_forgetting)
                    .unwrap()
                    .powi(2);
                bound += crlb_std_kg(&sc, m.period, &o, k).unwrap().powi(2);
            }
            let r = (own / bound).sqrt();
            eprintln!("{p} kg, closed {closed}: own/bound {r:.3}");
            assert!((0.8..=1.25).contains(&r), "{p} kg, closed {closed}: {r}");
        }
    }
}
