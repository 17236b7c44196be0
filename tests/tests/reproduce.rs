//! The reproduction's goals that flexid reaches (issue 4), asserted; the
//! rows it misses are reported in the closing note, not hidden here.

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
        for pair in t.rows.chunks(2) {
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
        parse_tables("2,7")
            .unwrap_err()
            .contains("unknown table `7`")
    );
}
