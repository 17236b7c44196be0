//! Pick and place (a payload that changes between moves), on the arm, not
//! on the model: `lab_arm_pick_place` (the massless single-mass model, its
//! damping from `flexid calibrate`) on the distributed beam (5 modes,
//! ζ = 0.01) with Γc noise 1e-5 and encoder steps 7e-5 rad, the payload
//! redrawn at every move (`flexid::tablepp::cycle`). These are the reduced
//! versions of `flexid reproduce --tables pp` (200 cycles; README "Pick
//! and place" has its numbers).

use flexid::pickplace::{Rearm, parse_schedule};
use flexid::tablepp::{
    GOAL_ERROR_PCT, GOAL_IDENTIFIED_S, GOAL_OVERSHOOT_PCT, MODEL, MOVE_S, run_cycle,
};
use runtime::{GainSource, Identification};

fn pick_place_arm() -> estimator_codegen::Discretized {
    let m = flexid::reproduce::load(MODEL).unwrap();
    estimator_codegen::discretize_default(&m).unwrap()
}

/// The caller rearms at every grasp (10 cycles, 120 moves): every move is
/// re-identified, the controller never faults, the gains switch with the
/// bumpless offset (the θm_ref second difference at a switch is no larger
/// than in motion), and the goals — identified within 0.5 s of the move's
/// start, |error| ≤ 1 %, overshoot ≤ 1 % — hold for these moves.
///
/// The full table (2400 moves) misses them in a few: 11 moves identified
/// later than 0.5 s (worst 0.564 s), 41 beyond 1 % (worst 1.57 %, RMS
/// 0.37 %), one overshoot of 1.05 %. Those are asserted here as their
/// bounds (every move within 0.6 s and 2 %), the goals as the share of the
/// moves that meet them (at least 97 %).
///
/// History: with the predictors started at rest (the arm still deflected
/// by the loop's tail at the grasp) and `lab_arm`'s undamped model and five
/// gain rows, 1347 of 2400 were within 1 %, 765 identified within 0.5 s.
#[test]
fn the_caller_rearming_reidentifies_every_move() {
    let d = pick_place_arm();
    let (mut in_time, mut accurate, mut calm, mut n) = (0, 0, 0, 0);
    let (mut worst_err, mut worst_delay, mut worst_os): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for seed in 1..=10 {
        let o = run_cycle(&d, seed, Rearm::Caller, false, false).unwrap();
        assert_eq!(o.moves.len(), 12);
        for (i, mv) in o.moves.iter().enumerate() {
            let at = mv
                .identified_at_s
                .unwrap_or_else(|| panic!("seed {seed} move {i} never identified: {mv:?}"));
            let delay = at - mv.start_s;
            if i > 0 {
                assert_eq!(mv.rearm, Some("caller"), "seed {seed} move {i}");
            }
            let e = mv.error_pct.unwrap().abs();
            n += 1;
            in_time += usize::from(delay <= GOAL_IDENTIFIED_S);
            accurate += usize::from(e <= GOAL_ERROR_PCT);
            calm += usize::from(mv.overshoot_pct <= GOAL_OVERSHOOT_PCT);
            worst_err = worst_err.max(e);
            worst_delay = worst_delay.max(delay);
            worst_os = worst_os.max(mv.overshoot_pct);
            assert!(
                delay <= 0.6,
                "seed {seed} move {i}: identified {delay} s in: {mv:?}"
            );
            assert!(e <= 2.0, "seed {seed} move {i}: {e} % off: {mv:?}");
            assert!(mv.overshoot_pct <= 1.1, "seed {seed} move {i}: {mv:?}");
            if let Some(b) = mv.switch_bump_rad {
                assert!(
                    b <= o.motion_second_difference_rad,
                    "seed {seed} move {i}: a bump of {b:e} rad at the switch (motion {:e})",
                    o.motion_second_difference_rad
                );
            }
        }
        assert!(
            o.detections_s.is_empty(),
            "detection is off for the caller run"
        );
        assert_eq!(o.fault_s, None, "seed {seed}");
    }
    eprintln!(
        "{n} moves: {in_time} identified within {GOAL_IDENTIFIED_S} s (worst {worst_delay:.3} s), \
         {accurate} within {GOAL_ERROR_PCT} % (worst {worst_err:.2} %), \
         {calm} overshoot within {GOAL_OVERSHOOT_PCT} % (worst {worst_os:.2} %)"
    );
    for (what, k) in [
        ("identified in time", in_time),
        ("within 1 %", accurate),
        ("overshoot ≤ 1 %", calm),
    ] {
        assert!(100 * k >= 97 * n, "{what}: {k} of {n} moves");
    }
}

/// Without the bending-state observer (`observer_time = 0`: the predictors
/// start at rest at every rearm) the same cycles are clearly worse: the
/// observer is what the accuracy above rests on.
#[test]
fn the_observer_is_what_makes_the_rearm_accurate() {
    let d = pick_place_arm();
    let rms = |d: &estimator_codegen::Discretized| {
        let mut v = Vec::new();
        for seed in 1..=4 {
            let o = run_cycle(d, seed, Rearm::Caller, false, false).unwrap();
            v.extend(o.moves.iter().skip(1).filter_map(|m| m.error_pct));
        }
        (v.iter().map(|e| e * e).sum::<f64>() / v.len() as f64).sqrt()
    };
    let with = rms(&d);
    let mut m = d.model.clone();
    m.estimator.observer_time = 0.0;
    // Another name: the interpreter runs it (the generated code is the
    // shipped file's, observer on).
    m.name = "pick_place_without_observer".into();
    let without = rms(&estimator_codegen::discretize_default(&m).unwrap());
    eprintln!("RMS error after a rearm: {with:.2} % with the observer, {without:.2} % without");
    assert!(with < 0.6, "{with}");
    assert!(without > 2.0 * with, "{without} against {with}");
}

/// After a rearm the gains stay those of the last payload until the new
/// identification converges; then they switch, with the reason `Rearmed`.
#[test]
fn a_rearm_keeps_the_gains_until_the_new_estimate() {
    use runtime::models::lab_arm::f64 as m;
    let mut ctl = m::adaptive();
    // Identify on the model's own single-mass arm: a ramp-like motion.
    let mut sim = simulator::Simulation::new(
        &simulator::PlantConfig::new(
            flexid::reproduce::load("lab_arm").unwrap().plant_beam(),
            0.1,
            simulator::PlantKind::Single,
        ),
        0.002,
    )
    .unwrap();
    let mut first = None;
    for k in 0..2000 {
        let s = sim.sample();
        let out = ctl.update(1.0, s.theta_m, s.gamma_c);
        if first.is_none()
            && let GainSource::Identified { reason, .. } = out.source
        {
            assert_eq!(reason, Identification::Initial);
            first = Some(out.gains);
        }
        sim.advance(out.theta_m_ref, out.theta_m_ref);
        let _ = k;
    }
    let before = first.expect("identified");
    let (g0, src0) = ctl.gains();
    assert_eq!(g0, before);
    ctl.rearm();
    // At rest nothing converges: the gains and their source are kept.
    let s = sim.sample();
    let out = ctl.update(1.0, s.theta_m, s.gamma_c);
    assert_eq!(out.step.rearm, Some(Identification::Rearmed));
    assert_eq!(out.gains, g0);
    assert_eq!(out.source, src0);
    assert!(matches!(out.step.status, runtime::Status::Running));
}

/// A schedule file with a defect names the line and what is wrong.
#[test]
fn bad_schedules_are_refused_with_the_line() {
    let ok = parse_schedule("t,theta_t_ref,payload_kg\n0,1,0.1\n2,0,\n", "s.csv").unwrap();
    assert_eq!(ok.len(), 2);
    assert_eq!(ok[1].payload_kg, None);
    for (text, want) in [
        ("t,theta,payload\n0,1,0.1\n", "s.csv:1: expected the header"),
        (
            "t,theta_t_ref,payload_kg\n0,1\n",
            "s.csv:2: expected 3 fields",
        ),
        ("t,theta_t_ref,payload_kg\n0,1,x\n", "`payload_kg` = `x`"),
        ("t,theta_t_ref,payload_kg\n0,1,-0.1\n", "must be positive"),
        (
            "t,theta_t_ref,payload_kg\n0,1,0.1\n0,0,0.1\n",
            "times must ascend",
        ),
        (
            "t,theta_t_ref,payload_kg\n0,1,\n",
            "the first row must give `payload_kg`",
        ),
        ("t,theta_t_ref,payload_kg\n", "no schedule rows"),
        (
            "t,theta_t_ref,payload_kg\n0,inf,0.1\n",
            "`theta_t_ref` = `inf`",
        ),
    ] {
        let e = parse_schedule(text, "s.csv").unwrap_err();
        assert!(e.contains(want), "{text:?}: {e}");
    }
}

/// Detection only (`change_detection` forced on, the caller never told):
/// on 5 cycles (55 payload changes) every change of 10 % or more is
/// detected, the median detection is within the goal's 0.3 s of the move's
/// start and every detected move is re-identified before the next one; the
/// same cycles with the payload held constant raise no alarm.
///
/// The full table (2200 changes, 2400 constant-payload moves): 1998
/// detected within 0.3 s (median 0.14 s, 95th percentile 0.31 s); 87
/// undetected, 84 of them below `change_min` (3 %); one false alarm, on a
/// 20.8 g payload (README "Pick and place").
#[test]
fn detection_finds_the_changes_and_no_false_alarm() {
    let d = pick_place_arm();
    let mut delays = Vec::new();
    for seed in 1..=5 {
        let o = run_cycle(&d, seed, Rearm::Detection, false, false).unwrap();
        assert_eq!(o.fault_s, None, "seed {seed}");
        for (i, w) in o.moves.windows(2).enumerate() {
            let rel = (w[1].payload_kg - w[0].payload_kg) / w[0].payload_kg;
            let detected = w[1].rearm == Some("detected");
            if rel.abs() >= 0.10 {
                assert!(
                    detected,
                    "seed {seed} move {}: a {:.1} % change not detected: {:?}",
                    i + 1,
                    100.0 * rel,
                    w[1]
                );
            }
            if detected {
                let t = w[1].rearm_at_s.unwrap() - w[1].start_s;
                assert!(t < MOVE_S, "seed {seed} move {}", i + 1);
                delays.push(t);
                assert!(
                    w[1].identified_at_s.is_some(),
                    "seed {seed} move {}: detected but not re-identified: {:?}",
                    i + 1,
                    w[1]
                );
            }
        }
        let c = run_cycle(&d, seed, Rearm::Detection, true, false).unwrap();
        assert!(
            c.detections_s.is_empty(),
            "seed {seed}: false alarms at {:?} s",
            c.detections_s
        );
    }
    delays.sort_by(f64::total_cmp);
    let median = delays[delays.len() / 2];
    eprintln!(
        "{} detections, median {median:.3} s, worst {:.3} s",
        delays.len(),
        delays.last().unwrap()
    );
    assert!(
        median <= 0.3,
        "median detection {median} s after the move's start"
    );
}

/// Rearms, the shadow sums and the detection run the same kernel in the
/// generated code and in the interpreter: a detection-only cycle and a
/// caller cycle give the same moves to the bit on both engines (the
/// interpreter runs when the model's name is not a built-in one).
#[test]
fn generated_and_interpreted_agree_through_rearms() {
    let d = pick_place_arm();
    let mut other = d.clone();
    other.model.name = "pick_place_not_built_in".into();
    for rearm in [Rearm::Caller, Rearm::Detection] {
        let a = run_cycle(&d, 2, rearm, false, false).unwrap();
        let b = run_cycle(&other, 2, rearm, false, false).unwrap();
        assert_eq!(a.engine, "generated");
        assert_eq!(b.engine, "interpreted");
        assert_eq!(a.moves, b.moves, "{rearm:?}");
        assert_eq!(a.detections_s, b.detections_s, "{rearm:?}");
    }
}

/// The observer corrects every mode of a multi-mode bank: on
/// `lab_arm_eight_mass` (3 loaded modes and a residual one) the rearmed
/// moves are far closer with it than with the predictors at rest (measured
/// on 20 cycles: 230 of 240 moves within 1 % against 159; correcting the
/// first mode alone gave 107, worse than at rest).
#[test]
fn the_observer_corrects_every_mode_of_a_multi_mode_bank() {
    let m = flexid::reproduce::load("lab_arm_eight_mass").unwrap();
    let rms = |m: &model_derive::Model| {
        let d = estimator_codegen::discretize_default(m).unwrap();
        let mut v = Vec::new();
        for seed in 1..=3 {
            let o = run_cycle(&d, seed, Rearm::Caller, false, false).unwrap();
            v.extend(o.moves.iter().skip(1).filter_map(|m| m.error_pct));
        }
        (v.iter().map(|e| e * e).sum::<f64>() / v.len() as f64).sqrt()
    };
    let with = rms(&m);
    let mut off = m.clone();
    off.estimator.observer_time = 0.0;
    off.name = "eight_mass_without_observer".into();
    let without = rms(&off);
    eprintln!(
        "lab_arm_eight_mass, RMS error after a rearm: {with:.2} % with the observer, {without:.2} % without"
    );
    assert!(with < 0.7, "{with}");
    assert!(without > 2.0 * with, "{without} against {with}");
}

/// A payload changed at rest (a grasp after the return move, before the
/// next move) belongs to the next move: the return move keeps its own
/// payload and the estimate it was identified with, and the rearm at the
/// grasp, with the identification that follows, is the next move's.
#[test]
fn a_payload_changed_at_rest_is_booked_to_the_next_move() {
    let d = pick_place_arm();
    let schedule = parse_schedule(
        "t,theta_t_ref,payload_kg\n0,1,0.06\n2,0,\n3,0,0.15\n4,1,\n",
        "grasp_at_rest.csv",
    )
    .unwrap();
    let mut plant = simulator::PlantConfig::new(
        d.model.plant_beam(),
        0.06,
        simulator::PlantKind::Distributed(flexid::tablepp::MODES),
    );
    plant.modal_damping = flexid::tablepp::DAMPING;
    plant.motor_time_constant = d.model.controller.as_ref().unwrap().motor_time_constant;
    let measurement = simulator::Measurement {
        noise_variance: flexid::tablepp::NOISE_VARIANCE,
        seed: 7,
        encoder_step: Some(flexid::tablepp::ENCODER_STEP),
    };
    let o = flexid::pickplace::run::<f64>(
        &d,
        &plant,
        &schedule,
        6.0,
        &measurement,
        Rearm::Caller,
        false,
    )
    .unwrap();
    assert_eq!(o.moves.len(), 3, "{:?}", o.moves);
    let (back, next) = (&o.moves[1], &o.moves[2]);
    assert_eq!(back.payload_kg, 0.06, "{back:?}");
    assert_eq!(back.rearm, None, "{back:?}");
    let e = back
        .error_pct
        .expect("the return move runs on identified gains");
    assert!(
        e.abs() <= 2.0,
        "the return move is judged by its own payload: {back:?}"
    );
    assert_eq!(next.payload_kg, 0.15, "{next:?}");
    assert_eq!(next.rearm, Some("caller"), "{next:?}");
    assert!((next.rearm_at_s.unwrap() - 3.0).abs() < 1e-9, "{next:?}");
    // Identified after the grasp (here from the return move's tail, at
    // rest, 3.91 s): the estimate is the grasped payload's (booked against
    // 0.06 kg it would read +144 %); its accuracy at rest is not this
    // test's subject (the cycles above assert the goals).
    let at = next
        .identified_at_s
        .expect("the grasped payload is identified");
    assert!(at > 3.0, "{next:?}");
    let e = next.error_pct.unwrap();
    assert!(e.abs() <= 5.0, "{next:?}");
}
