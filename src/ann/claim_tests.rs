//! The paper's claim on synthetic data: an ANN engine model trained on normal operation only fails
//! in the start/stop windows, while the full-time model (trained with start and stop segments too)
//! predicts the torque there as well as in normal operation.

use super::*;
use crate::components::diesel_mve::{generate_part, DatasetSpec, DieselMve};

struct Outcome {
    full: EvalReport,
    normal_only: EvalReport,
    full_report: TrainReport,
}

fn seg_max(ev: &EvalReport, seg: Segment) -> f64 {
    ev.per_segment
        .iter()
        .find(|s| s.0 == seg)
        .map(|s| s.1.max_error_pct.abs())
        .unwrap_or(0.0)
}

fn run(
    hidden: usize,
    train_parts: &[u32],
    held_out: &[(u32, u32)],
    max_train_samples: usize,
) -> Outcome {
    let e = DieselMve::bus_default().unwrap();
    let spec = DatasetSpec::default();
    let mut training = Vec::new();
    for &p in train_parts {
        training.extend(generate_part(&e, &spec, 1, p).unwrap());
    }
    let mut test = Vec::new();
    for &(c, p) in held_out {
        assert!(
            !(c == 1 && train_parts.contains(&p)),
            "held-out part {c}/{p} is in the training set"
        );
        test.extend(generate_part(&e, &spec, c, p).unwrap());
    }
    let opts = TrainOptions {
        max_train_samples,
        seed: 1,
        ..Default::default()
    };
    let (full_ann, full_report) = train(&training, hidden, &opts).unwrap();
    let normal: Vec<Sample> = training
        .iter()
        .filter(|s| s.segment == Segment::Normal)
        .cloned()
        .collect();
    let (normal_ann, _) = train(&normal, hidden, &opts).unwrap();
    let t_ref = e.peak_torque_n_m();
    Outcome {
        full: evaluate(&full_ann, &test, t_ref).unwrap(),
        normal_only: evaluate(&normal_ann, &test, t_ref).unwrap(),
        full_report,
    }
}

fn check(o: &Outcome) {
    for (name, ev) in [("full-time", &o.full), ("normal-only", &o.normal_only)] {
        eprintln!(
            "{name}: R {:.5} MSE {:.3e}; start {:.2} %, normal {:.2} %, stop {:.2} %; per cycle {:?}",
            ev.r,
            ev.mse,
            seg_max(ev, Segment::Start),
            seg_max(ev, Segment::Normal),
            seg_max(ev, Segment::Stop),
            ev.per_cycle.iter().map(|c| (c.0, (c.1.max_error_pct * 100.0).round() / 100.0)).collect::<Vec<_>>()
        );
    }
    assert!(
        o.full_report.r_train >= 0.999,
        "R on the training part {}",
        o.full_report.r_train
    );
    for (c, s) in &o.full.per_cycle {
        assert!(
            s.max_error_pct.abs() <= 6.0,
            "full-time net, cycle {c}: max error {:.2} %",
            s.max_error_pct
        );
    }
    let full_ss = seg_max(&o.full, Segment::Start).max(seg_max(&o.full, Segment::Stop));
    let normal_ss =
        seg_max(&o.normal_only, Segment::Start).max(seg_max(&o.normal_only, Segment::Stop));
    assert!(
        full_ss <= 6.0,
        "full-time net in start/stop windows: {full_ss:.2} %"
    );
    assert!(
        normal_ss >= 10.0,
        "normal-only net should fail in start/stop windows, max error {normal_ss:.2} %"
    );
    assert!(normal_ss >= 3.0 * full_ss);
    // The normal-only net is not simply a bad net: in its own regime its RMS error is close to
    // the full-time net's, while in the start/stop windows it is many times larger.
    let rmse = |ev: &EvalReport, seg: Segment| {
        ev.per_segment
            .iter()
            .find(|s| s.0 == seg)
            .map(|s| s.1.rmse_n_m)
            .unwrap_or(0.0)
    };
    let n_normal = rmse(&o.normal_only, Segment::Normal);
    eprintln!(
        "RMSE N m: normal-only normal {n_normal:.1}, start {:.1}, stop {:.1}; full-time normal {:.1}, start {:.1}, stop {:.1}",
        rmse(&o.normal_only, Segment::Start),
        rmse(&o.normal_only, Segment::Stop),
        rmse(&o.full, Segment::Normal),
        rmse(&o.full, Segment::Start),
        rmse(&o.full, Segment::Stop)
    );
    assert!(n_normal <= 2.0 * rmse(&o.full, Segment::Normal));
    for seg in [Segment::Start, Segment::Stop] {
        assert!(rmse(&o.normal_only, seg) >= 4.0 * n_normal.max(rmse(&o.full, seg)));
    }
}

fn all_parts_except(train_parts: &[u32]) -> Vec<(u32, u32)> {
    let mut held = Vec::new();
    for c in 1..=6 {
        for p in 1..=10 {
            if !(c == 1 && train_parts.contains(&p)) {
                held.push((c, p));
            }
        }
    }
    held
}

#[test]
fn full_time_model_captures_start_stop_that_normal_only_model_misses() {
    // The paper's setting, small but real: trained on Cycle 1 Part 1 only, 10 neurons, evaluated
    // on four held-out parts from four cycles.
    let o = run(10, &[1], &[(1, 7), (2, 3), (4, 5), (6, 9)], 3000);
    check(&o);
}

#[test]
#[ignore = "full size: all 59 held-out parts; ~3 s in release"]
fn full_time_model_full_size_part1() {
    check(&run(10, &[1], &all_parts_except(&[1]), 3000));
}

#[test]
#[ignore = "the paper's 35 neurons, trained on Cycle 1 Parts 1-5, 55 held-out parts; ~3 s in release"]
fn full_time_model_full_size_35_neurons() {
    let parts = [1, 2, 3, 4, 5];
    check(&run(35, &parts, &all_parts_except(&parts), 3000));
}
