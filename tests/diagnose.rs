//! `synth` and `diagnose` end to end on the VehicleBody FMU (a short UDDS section, so the debug
//! build stays fast): a mis-set mass is ranked first with its interval covering the truth, and
//! `--apply` cuts the speed NRMSE by at least 70 %; noise-only sets give the verdict "none".
//!
//! The seed sweeps (20 seeds each, success rates printed) are `#[ignore]`d; run them with
//! `cargo test --release --test diagnose -- --ignored --nocapture`.

use hevfmu::analysis::diagnose::{
    diagnose, write_outputs, DiagnoseOptions, DiagnoseOutcome, StopExclusion,
};
use hevfmu::analysis::synth::{synth, SynthOptions};
mod common;
use common::{lone_fmu, vehicle_body_fmu};
use std::path::{Path, PathBuf};

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hevfmu-diagnose-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The first 200 s of UDDS (two hills with stops), sampled at 10 Hz.
const SECTION: (f64, f64) = (0.0, 200.0);

/// The sweeps' VehicleBody signals.
const SWEEP_SIGNALS: [&str; 4] = ["speed", "acceleration", "distance", "wheel_speed"];

/// The sweeps' configuration: the hilly route on in truth and model, `effect` off in the model.
fn hilly_sets(effect: &str) -> Vec<(String, String)> {
    vec![
        ("grade_table".to_string(), common::GRADE_TABLE.to_string()),
        ("effect_road_grade".to_string(), "true".to_string()),
        (format!("effect_{effect}"), "false".to_string()),
    ]
}

/// A sweep set as `sweep` makes it: SECTION of UDDS on the hilly route, `effect` (NAME=params)
/// hidden in the truth, `signals` measured.
fn hilly_set(fmu: &Path, out: &Path, seed: u64, effect: &str, signals: &[&str]) {
    let name = effect.split('=').next().unwrap();
    synth(&SynthOptions {
        fmu: fmu.to_path_buf(),
        section: Some(SECTION),
        seed,
        effects: vec![effect.to_string()],
        sets: hilly_sets(name),
        signals: signals.iter().map(|s| s.to_string()).collect(),
        out: out.to_path_buf(),
        ..Default::default()
    })
    .unwrap();
}

struct Case {
    verdict: String,
    top: String,
    top_value: Option<(f64, f64, f64)>,
    speed_reduction: Option<f64>,
    warnings: Vec<String>,
}

fn run_case(
    fmu: &Path,
    dir: &Path,
    seed: u64,
    mass: Option<f64>,
    section: Option<(f64, f64)>,
    apply: bool,
) -> Case {
    let csv = dir.join(format!("m{seed}.csv"));
    let truth = dir.join(format!("t{seed}.json"));
    synth(&SynthOptions {
        fmu: fmu.to_path_buf(),
        section,
        seed,
        out: csv.clone(),
        truth: Some(truth.clone()),
        params: mass
            .map(|m| vec![("mass".into(), format!("{m}"))])
            .unwrap_or_default(),
        ..Default::default()
    })
    .unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(!text.contains("mass"), "the truth must not be in the CSV");
    let out = diagnose(&DiagnoseOptions {
        fmu: fmu.to_path_buf(),
        measurements: csv,
        apply,
        ..Default::default()
    })
    .unwrap();
    let od = dir.join(format!("d{seed}"));
    write_outputs(&out, &od).unwrap();
    let d = &out.diagnosis;
    let top = d.ranking.first().unwrap();
    Case {
        verdict: d.verdict.clone(),
        top: top.candidate.clone(),
        top_value: top
            .parameters
            .get("mass")
            .map(|e| (e.value, e.ci_low, e.ci_high)),
        speed_reduction: d.apply.as_ref().and_then(|a| {
            let s = a.signals.iter().find(|s| s.signal == "speed")?;
            Some(1.0 - s.nrmse_after? / s.nrmse_before?)
        }),
        warnings: out.warnings.clone(),
    }
}

#[test]
fn misset_mass_is_found_and_apply_cuts_the_speed_error() {
    let dir = tmp("mass");
    let fmu = vehicle_body_fmu(&dir);
    for seed in [1, 2] {
        let truth = 1130.0 * 1.12;
        let c = run_case(&fmu, &dir, seed, Some(truth), Some(SECTION), true);
        assert_eq!(c.verdict, "parameter", "seed {seed}");
        assert_eq!(c.top, "mass", "seed {seed}");
        let (v, lo, hi) = c.top_value.unwrap();
        assert!(
            lo <= truth && truth <= hi,
            "seed {seed}: {truth} not in [{lo}, {hi}] (fit {v})"
        );
        let red = c.speed_reduction.unwrap();
        assert!(
            red >= 0.7,
            "seed {seed}: speed NRMSE reduced by only {:.0} %",
            100.0 * red
        );
        let j: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join(format!("d{seed}/diagnosis.json"))).unwrap(),
        )
        .unwrap();
        for k in [
            "candidate",
            "kind",
            "explained_fraction",
            "p_value",
            "parameters",
            "windows",
        ] {
            assert!(
                j["ranking"][0].get(k).is_some(),
                "diagnosis.json ranking lacks {k}"
            );
        }
        assert!(j["ranking"][0]["parameters"]["mass"]["ci_low"].is_number());
        let html = std::fs::read_to_string(dir.join(format!("d{seed}/report.html"))).unwrap();
        assert!(html.contains("<svg") && html.contains("After applying mass"));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn noise_only_sets_give_none() {
    let dir = tmp("none");
    let fmu = vehicle_body_fmu(&dir);
    for seed in [11, 12] {
        let c = run_case(&fmu, &dir, seed, None, Some(SECTION), false);
        assert_eq!(c.verdict, "none", "seed {seed}: top {}", c.top);
        // Nothing fails, so no signal is put down to a sensor's calibration either.
        common::assert_no_calibration_hint(&format!("seed {seed}"), &c.warnings);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn sweep(mass_factor: Option<f64>, section: Option<(f64, f64)>, seeds: std::ops::Range<u64>) {
    let dir = tmp(&format!("sweep-{}", mass_factor.unwrap_or(0.0)));
    let fmu = vehicle_body_fmu(&dir);
    let (mut ok_verdict, mut ok_top, mut ok_ci, mut ok_apply, mut n) = (0, 0, 0, 0, 0);
    for seed in seeds {
        let truth = mass_factor.map(|f| 1130.0 * f);
        let c = run_case(&fmu, &dir, seed, truth, section, truth.is_some());
        n += 1;
        match truth {
            None => ok_verdict += (c.verdict == "none") as usize,
            Some(t) => {
                ok_verdict += (c.verdict == "parameter") as usize;
                ok_top += (c.top == "mass") as usize;
                if let Some((_, lo, hi)) = c.top_value {
                    ok_ci += (lo <= t && t <= hi) as usize;
                }
                ok_apply += c.speed_reduction.is_some_and(|r| r >= 0.7) as usize;
            }
        }
        eprintln!(
            "seed {seed}: verdict {} top {} value {:?} speed NRMSE reduction {:?}",
            c.verdict, c.top, c.top_value, c.speed_reduction
        );
    }
    eprintln!(
        "mass factor {mass_factor:?}: verdict right {ok_verdict}/{n}, mass first {ok_top}/{n}, \
         CI covers truth {ok_ci}/{n}, apply -70 % {ok_apply}/{n}"
    );
    let _ = std::fs::remove_dir_all(&dir);
    assert!(ok_verdict * 10 >= 9 * n);
    if mass_factor.is_some() {
        assert!(ok_top * 10 >= 9 * n && ok_ci * 10 >= 9 * n && ok_apply * 10 >= 9 * n);
    }
}

#[test]
#[ignore]
fn sweep_misset_mass_20_seeds_full_udds() {
    sweep(Some(1.10), None, 100..120);
}

#[test]
#[ignore]
fn sweep_noise_only_20_seeds_full_udds() {
    sweep(None, None, 200..220);
}

#[test]
#[ignore]
fn sweep_misset_mass_20_seeds_section() {
    sweep(Some(0.92), Some(SECTION), 300..320);
}

#[test]
#[ignore]
fn sweep_noise_only_20_seeds_section() {
    sweep(None, Some(SECTION), 400..420);
}

/// Mismatches of the other parameters (here up to +-1.5 %, three times synth's default) are
/// fitted inside the candidate's fit, not credited to it: with them fitted the hidden drag
/// area lies in its interval, with the other parameters taken as exact it does not (the
/// mass and rolling mismatches bias it by about 4 %).
#[test]
fn mismatches_of_other_parameters_are_fitted_not_credited_to_the_effect() {
    let dir = tmp("mismatch");
    let fmu = vehicle_body_fmu(&dir);
    let truth = 0.8;
    for seed in [3, 4] {
        let csv = dir.join(format!("mm{seed}.csv"));
        let off = vec![("effect_aero_drag".to_string(), "false".to_string())];
        synth(&SynthOptions {
            fmu: fmu.clone(),
            section: Some(SECTION),
            seed,
            effects: vec![format!("aero_drag=drag_area:{truth}")],
            mismatch: 0.015,
            sets: off.clone(),
            signals: ["speed", "acceleration", "distance", "wheel_speed"]
                .map(String::from)
                .to_vec(),
            out: csv.clone(),
            ..Default::default()
        })
        .unwrap();
        let fit = |mismatches: bool| {
            let out = diagnose(&DiagnoseOptions {
                fmu: fmu.clone(),
                measurements: csv.clone(),
                sets: off.clone(),
                candidates: vec!["aero_drag".into()],
                mismatches,
                ..Default::default()
            })
            .unwrap();
            let e = &out.diagnosis.ranking[0].parameters["drag_area"];
            let fitted_mass = out.details[0].mismatches.get("mass").copied();
            (e.value, e.ci_low, e.ci_high, fitted_mass)
        };
        let (v, lo, hi, mass) = fit(true);
        assert!(
            lo <= truth && truth <= hi,
            "seed {seed}: mismatches fitted: {truth} not in [{lo}, {hi}] (fit {v})"
        );
        assert!(
            mass.is_some_and(|m| m.abs() > 0.003),
            "seed {seed}: {mass:?}"
        );
        let (v, lo, hi, mass) = fit(false);
        assert!(mass.is_none());
        assert!(
            !(lo <= truth && truth <= hi),
            "seed {seed}: without the mismatches the fit {v} [{lo}, {hi}] should be biased"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Two sweep sets (hilly route, aero_drag hidden, seeds 1008 and 1009) whose drag intervals
/// missed the truth: in 1009 a stop that a drag 0.0001 m2 higher moved before a sample instant
/// put a 20-sigma step into that sample's point acceleration (now the step's mean), and in
/// 1008 two Gauss-Newton passes over the mismatches left the fit 40 noise variances above the
/// real optimum (now re-centred until the linearisation agrees).
#[test]
fn aero_drag_intervals_cover_the_truth_past_stops_and_curved_mismatches() {
    let dir = tmp("aero-walls");
    let fmu = vehicle_body_fmu(&dir);
    let sets = hilly_sets("aero_drag");
    for (seed, truth) in [(1008, 0.9372090811341691), (1009, 0.33233089530195986)] {
        let csv = dir.join(format!("a{seed}.csv"));
        let effect = format!("aero_drag=drag_area:{truth}");
        hilly_set(&fmu, &csv, seed, &effect, &SWEEP_SIGNALS);
        let out = diagnose(&DiagnoseOptions {
            fmu: fmu.clone(),
            measurements: csv,
            sets: sets.clone(),
            candidates: vec!["aero_drag".into()],
            ..Default::default()
        })
        .unwrap();
        let e = &out.diagnosis.ranking[0].parameters["drag_area"];
        common::assert_covers(&format!("seed {seed}"), e, truth);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Whether a diagnosis warned with a message containing `text`.
fn warned(out: &DiagnoseOutcome, text: &str) -> bool {
    out.warnings.iter().any(|w| w.contains(text))
}

/// Seed 1006 of the driveline_losses sweep: with every sample (`--exclude-stops off`) the loss
/// constant comes out at 18.62 [18.32, 18.85] N m for a truth of 19.19 (the search ends in a
/// local minimum of the faceted sum of squares along the constant, the rolling coefficient and
/// the mass; see `near_standstill`). By default a lone plant's fits leave out the samples
/// within 1 s of a standstill, and both intervals cover the truth; a set without a speed
/// column, or a window out of range, is an error when a window is asked for explicitly.
#[test]
fn excluding_the_stops_lets_the_loss_constant_interval_cover_the_truth() {
    let dir = tmp("exclude-stops");
    let fmu = vehicle_body_fmu(&dir);
    let sets = hilly_sets("driveline_losses");
    let (c0, c1) = (19.192652823426904, 0.031128364108963576);
    let effect =
        format!("driveline_losses=driveline_loss_constant:{c0},driveline_loss_fraction:{c1}");
    let csv = dir.join("losses1006.csv");
    hilly_set(&fmu, &csv, 1006, &effect, &SWEEP_SIGNALS);
    let options = |measurements: PathBuf, exclude_stops: StopExclusion| DiagnoseOptions {
        fmu: fmu.clone(),
        measurements,
        sets: sets.clone(),
        candidates: vec!["driveline_losses".into()],
        exclude_stops,
        ..Default::default()
    };
    let covers = |out: &DiagnoseOutcome, name: &str, truth: f64| {
        let r = &out.diagnosis.ranking[0];
        assert_eq!(r.candidate, "driveline_losses");
        let e = &r.parameters[name];
        (e.ci_low <= truth && truth <= e.ci_high, e.clone())
    };
    let out = diagnose(&options(csv.clone(), StopExclusion::Auto)).unwrap();
    assert!(
        warned(&out, "within 1 s of a standstill"),
        "{:?}",
        out.warnings
    );
    // The finding names what outside the catalogue leaves the same trace.
    assert_eq!(out.diagnosis.verdict, "effect");
    assert!(
        warned(&out, "torque sensor's scale error"),
        "{:?}",
        out.warnings
    );
    for (name, truth) in [
        ("driveline_loss_constant", c0),
        ("driveline_loss_fraction", c1),
    ] {
        let (ok, e) = covers(&out, name, truth);
        assert!(
            ok,
            "{name}: {truth} not in [{}, {}] (fit {})",
            e.ci_low, e.ci_high, e.value
        );
    }
    let left = out.stops_left_out.as_ref().expect("recorded");
    assert_eq!((left.window_s, left.speed_signal.as_str()), (1.0, "speed"));
    assert!(left.samples_left_out > left.samples / 5 && left.samples_left_out < left.samples / 2);
    write_outputs(&out, &dir.join("d")).unwrap();
    let html = std::fs::read_to_string(dir.join("d/report.html")).unwrap();
    assert!(html.contains("within 1 s of a standstill"));
    assert!(html.contains("causes outside the catalogue that leave the same trace"));
    let all = diagnose(&options(csv.clone(), StopExclusion::Off)).unwrap();
    assert!(!warned(&all, "standstill"));
    assert!(all.stops_left_out.is_none());
    let (ok, e) = covers(&all, "driveline_loss_constant", c0);
    assert!(
        !ok,
        "with every sample the constant was expected short of {c0}: {} [{}, {}]",
        e.value, e.ci_low, e.ci_high
    );
    let err = diagnose(&options(csv, StopExclusion::Within(11.0)))
        .err()
        .expect("a window of 11 s is refused");
    assert!(err.contains("--exclude-stops 11"), "{err}");
    let no_speed = dir.join("nospeed.csv");
    hilly_set(
        &fmu,
        &no_speed,
        1006,
        &effect,
        &["acceleration", "wheel_speed"],
    );
    let err = diagnose(&options(no_speed.clone(), StopExclusion::Within(1.0)))
        .err()
        .expect("no speed column is refused");
    assert!(err.contains("needs a measured speed column"), "{err}");
    let auto = diagnose(&options(no_speed, StopExclusion::Auto)).unwrap();
    assert!(!warned(&auto, "standstill"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A record that mostly stands (UDDS starts with 20 s at rest): the automatic window would
/// leave out too much of it and keeps every sample, saying so; an explicit window still
/// applies.
#[test]
fn a_record_that_mostly_stands_keeps_every_sample_unless_asked() {
    let dir = tmp("mostly-standing");
    let fmu = vehicle_body_fmu(&dir);
    let csv = dir.join("idle.csv");
    synth(&SynthOptions {
        fmu: fmu.clone(),
        section: Some((0.0, 30.0)),
        seed: 5,
        out: csv.clone(),
        ..Default::default()
    })
    .unwrap();
    let run = |exclude_stops| {
        diagnose(&DiagnoseOptions {
            fmu: fmu.clone(),
            measurements: csv.clone(),
            candidates: vec!["mass".into()],
            exclude_stops,
            ..Default::default()
        })
        .unwrap()
    };
    let auto = run(StopExclusion::Auto);
    assert!(auto.stops_left_out.is_none());
    assert!(warned(&auto, "every sample is kept"), "{:?}", auto.warnings);
    let asked = run(StopExclusion::Within(1.0));
    let left = asked.stops_left_out.expect("an explicit window applies");
    assert!(left.samples_left_out * 10 > left.samples * 6, "{left:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Exactly one warning, containing every one of `needles`.
fn assert_one_warning(warnings: &[String], needles: &[&str]) {
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    for n in needles {
        assert!(warnings[0].contains(n), "{n}: {}", warnings[0]);
    }
}

/// synth runs the record again without the hidden cause: a road_grade on the default flat
/// grade table changes nothing and is warned about (naming the table), the hilly route's is
/// not, and a mis-set mass shows in the speed. An effect the model already has on is warned
/// about too.
#[test]
fn synth_warns_of_a_hidden_cause_that_no_signal_shows() {
    let dir = tmp("visibility");
    let fmu = vehicle_body_fmu(&dir);
    let make = |effect: Option<&str>, params: Vec<(String, String)>, sets| {
        synth(&SynthOptions {
            fmu: fmu.clone(),
            section: Some((0.0, 120.0)),
            seed: 4,
            effects: effect.into_iter().map(String::from).collect(),
            params,
            sets,
            out: dir.join("m.csv"),
            ..Default::default()
        })
        .unwrap()
    };
    let flat = make(Some("road_grade=grade_scale:-1.5"), vec![], vec![]);
    assert_eq!(flat.visibility.len(), 3, "{:?}", flat.visibility);
    assert!(flat.visibility.iter().all(|v| v.max_change == 0.0));
    assert_one_warning(&flat.warnings, &["road_grade", "grade_table"]);
    let hilly = make(
        Some("road_grade=grade_scale:-1.5"),
        vec![],
        hilly_sets("road_grade"),
    );
    assert!(hilly.warnings.is_empty(), "{:?}", hilly.warnings);
    let speed = hilly
        .visibility
        .iter()
        .find(|v| v.signal == "speed")
        .unwrap();
    assert!(speed.max_change_sigma.unwrap() > 10.0, "{speed:?}");
    let mass = make(None, vec![("mass".into(), "1250".into())], vec![]);
    assert!(mass.warnings.is_empty(), "{:?}", mass.warnings);
    assert!(mass.visibility[0].max_change_sigma.unwrap() > 1.0);
    let clean = make(None, vec![], vec![]);
    assert!(clean.visibility.is_empty() && clean.warnings.is_empty());
    // aero_drag is on in the preset: hiding it only changes its drag area.
    let on = make(Some("aero_drag=drag_area:0.9"), vec![], vec![]);
    assert_one_warning(&on.warnings, &["already on", "effect_aero_drag=false"]);
    let off = make(
        Some("aero_drag=drag_area:0.9"),
        vec![],
        vec![("effect_aero_drag".into(), "false".into())],
    );
    assert!(off.warnings.is_empty(), "{:?}", off.warnings);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Several hidden effects at once: the truth run has each of them on with its parameters, the
/// truth file lists them all, and one named twice is refused.
#[test]
fn synth_hides_several_effects_at_once() {
    let dir = tmp("two-effects");
    let fmu = vehicle_body_fmu(&dir);
    let make = |effects: &[&str]| {
        synth(&SynthOptions {
            fmu: fmu.clone(),
            section: Some((0.0, 120.0)),
            seed: 4,
            effects: effects.iter().map(|e| e.to_string()).collect(),
            noise: "none".into(),
            out: dir.join("m.csv"),
            ..Default::default()
        })
    };
    let loss = "driveline_losses=driveline_loss_constant:12";
    let compliance = "driveline_compliance=driveline_stiffness:2500";
    let both = make(&[loss, compliance]).unwrap();
    assert_eq!(both.truth.kind, "effect");
    let names: Vec<&str> = both.truth.effects.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(names, ["driveline_losses", "driveline_compliance"]);
    assert_eq!(
        both.truth.effects[0].parameters["driveline_loss_constant"],
        12.0
    );
    assert_eq!(
        both.truth.effects[1].parameters["driveline_stiffness"],
        2500.0
    );
    // The truth run has both: it differs from each effect alone.
    let speed = |s: &hevfmu::analysis::synth::Synthesised| {
        s.clean
            .iter()
            .find(|(n, _)| n == "speed")
            .unwrap()
            .1
            .clone()
    };
    let apart = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    };
    for one in [loss, compliance] {
        let alone = make(&[one]).unwrap();
        assert_eq!(alone.truth.effects.len(), 1);
        assert!(apart(&speed(&both), &speed(&alone)) > 1e-3, "{one}");
    }
    let err = make(&[loss, "driveline_losses"]).err().unwrap();
    assert!(err.contains("given twice"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// synth's built-in driver needs a drive_torque input: a plant that controller FMUs drive is
/// refused with the way to a record of it (its closed loop, and --replay for it alone).
#[test]
fn synth_refuses_a_controller_driven_plant_and_names_the_closed_loop() {
    let dir = tmp("controller-driven");
    let Err(err) = synth(&SynthOptions {
        fmu: lone_fmu(&dir, "ParallelHev"),
        effects: vec!["engine_lag".into()],
        out: dir.join("m.csv"),
        ..Default::default()
    }) else {
        panic!("synth made a record of a plant without a drive_torque input");
    };
    for needle in [
        "no input drive_torque",
        "--system",
        "--replay plant",
        "ParallelHev alone",
    ] {
        assert!(err.contains(needle), "{needle}: {err}");
    }
    assert!(!dir.join("m.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Two causes at once, as a real vehicle can have them: a driveline loss the model lacks and
/// the mass 9 % high. Fitted alone, the loss absorbs part of the mass (its fraction's interval
/// misses the truth) and leaves several noise sigmas; fitted beside it, the mass is the second
/// cause, the pair's intervals cover all three values and `--apply` applies both, taking the
/// speed to its noise. The loss alone on the same seed leaves nothing for a second cause.
#[test]
fn a_missing_effect_and_a_mis_set_mass_are_found_as_two_causes() {
    let dir = tmp("two-causes");
    let fmu = vehicle_body_fmu(&dir);
    let (c0, c1, mass) = (15.0, 0.04, 1230.0);
    let effect =
        format!("driveline_losses=driveline_loss_constant:{c0},driveline_loss_fraction:{c1}");
    let record = |name: &str, params: Vec<(String, String)>| {
        let csv = dir.join(name);
        synth(&SynthOptions {
            fmu: fmu.clone(),
            section: Some(SECTION),
            seed: 4000,
            effects: vec![effect.clone()],
            params,
            sets: hilly_sets("driveline_losses"),
            signals: SWEEP_SIGNALS.iter().map(|s| s.to_string()).collect(),
            out: csv.clone(),
            ..Default::default()
        })
        .unwrap();
        csv
    };
    let options = |measurements: PathBuf| DiagnoseOptions {
        fmu: fmu.clone(),
        measurements,
        sets: hilly_sets("driveline_losses"),
        candidates: vec![
            "driveline_losses".into(),
            "mass".into(),
            "rolling_f0".into(),
        ],
        apply: true,
        ..Default::default()
    };
    let out = diagnose(&options(record(
        "both.csv",
        vec![("mass".into(), format!("{mass}"))],
    )))
    .unwrap();
    let d = &out.diagnosis;
    assert_eq!(d.verdict, "effect");
    assert_eq!(d.ranking[0].candidate, "driveline_losses");
    let alone = &d.ranking[0].parameters["driveline_loss_fraction"];
    assert!(
        !(alone.ci_low <= c1 && c1 <= alone.ci_high),
        "alone the fraction was expected to absorb the mass: {} [{}, {}]",
        alone.value,
        alone.ci_low,
        alone.ci_high
    );
    let sc = d.second_cause.as_ref().expect("a second cause");
    assert_eq!(
        (sc.candidate.as_str(), sc.with.as_str()),
        ("mass", "driveline_losses")
    );
    assert!(
        sc.explained_fraction_of_left >= 0.5 && sc.removed_sigma >= 1.0,
        "{sc:?}"
    );
    for (name, truth) in [
        ("driveline_loss_constant", c0),
        ("driveline_loss_fraction", c1),
        ("mass", mass),
    ] {
        common::assert_covers(name, &sc.parameters[name], truth);
    }
    // The pair leaves the noise: no third cause is suspected.
    assert!(!warned(&out, "third cause"), "{:?}", out.warnings);
    let ap = d.apply.as_ref().expect("applied");
    assert_eq!(ap.candidate, "driveline_losses + mass");
    assert!(ap.sets.iter().any(|(k, _)| k == "mass"));
    let speed = ap.signals.iter().find(|s| s.signal == "speed").unwrap();
    let after = speed.rmse_after_through_lag.unwrap();
    assert!(
        after < 1.5 * speed.noise_sigma,
        "speed after {after} for a noise of {}",
        speed.noise_sigma
    );
    write_outputs(&out, &dir.join("d")).unwrap();
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("d/diagnosis.json")).unwrap())
            .unwrap();
    assert_eq!(j["second_cause"]["candidate"], "mass");
    assert!(j["second_cause"]["parameters"]["mass"]["ci_high"].is_number());
    let html = std::fs::read_to_string(dir.join("d/report.html")).unwrap();
    assert!(html.contains("second cause: mass"));
    let one = diagnose(&options(record("loss.csv", vec![]))).unwrap();
    assert_eq!(one.diagnosis.verdict, "effect");
    assert_eq!(one.diagnosis.ranking[0].candidate, "driveline_losses");
    assert!(one.diagnosis.second_cause.is_none());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Two causes that put a third candidate on top: the drag area 21 % high and compliant
/// half-shafts (6630 N m/rad, 31.4 N m s/rad) on 90 s of HWFET (seed 1200, the hilly route).
/// On a highway a rolling force takes the drag's share of the resistance, so rolling_f0 comes
/// out on top alone, and beside it neither the drag area nor the compliance reaches the noise
/// (6.8 noise variances per held-out sample left). The pairs led by the next findings are
/// fitted too, and the drag area beside the compliance leaves about one: the drag area leads
/// the ranking, the compliance is the second cause and the joint fit covers all three values.
/// Before that stage the diagnosis said "parameter" with rolling_f0, a cause the record lacks.
#[test]
fn a_pair_the_top_stands_in_for_is_found_and_leads_the_ranking() {
    let dir = tmp("pair-led");
    let fmu = vehicle_body_fmu(&dir);
    let (stiffness, damping, drag_area) = (6630.1, 31.396, 0.71599);
    let csv = dir.join("m.csv");
    synth(&SynthOptions {
        fmu: fmu.clone(),
        cycle: "hwfet".into(),
        section: Some((0.0, 90.0)),
        seed: 1200,
        effects: vec![format!(
            "driveline_compliance=driveline_stiffness:{stiffness},driveline_damping:{damping}"
        )],
        params: vec![("drag_area".into(), format!("{drag_area}"))],
        sets: hilly_sets("driveline_compliance"),
        signals: SWEEP_SIGNALS.iter().map(|s| s.to_string()).collect(),
        out: csv.clone(),
        ..Default::default()
    })
    .unwrap();
    let out = diagnose(&DiagnoseOptions {
        fmu,
        measurements: csv,
        sets: hilly_sets("driveline_compliance"),
        candidates: ["rolling_f0", "drag_area", "driveline_compliance"]
            .map(String::from)
            .to_vec(),
        ..Default::default()
    })
    .unwrap();
    let d = &out.diagnosis;
    assert_eq!(d.ranking[0].candidate, "drag_area", "{:?}", d.ranking);
    assert_eq!(d.verdict, "parameter");
    // Alone, rolling_f0 explains more than the drag area: the pair put the drag area first.
    let alone = |n: &str| {
        d.ranking
            .iter()
            .find(|r| r.candidate == n)
            .unwrap()
            .explained_fraction
    };
    assert!(alone("rolling_f0") > alone("drag_area"));
    assert!(warned(
        &out,
        "drag_area is ranked first instead of rolling_f0"
    ));
    assert!(warned(&out, "pairs led by the next findings"));
    let sc = d.second_cause.as_ref().expect("a second cause");
    assert_eq!(
        (sc.candidate.as_str(), sc.with.as_str()),
        ("driveline_compliance", "drag_area")
    );
    for (name, truth) in [
        ("drag_area", drag_area),
        ("driveline_stiffness", stiffness),
        ("driveline_damping", damping),
    ] {
        common::assert_covers(name, &sc.parameters[name], truth);
    }
    assert!(!warned(&out, "third cause"), "{:?}", out.warnings);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A record whose speed column is in km/h: `diagnose` stops before fitting anything, naming
/// the column and the unit it looks logged in (any fit would be physics bent to a unit
/// error).
#[test]
fn a_speed_logged_in_km_h_stops_the_diagnosis_with_the_column_named() {
    let dir = tmp("km-h");
    let fmu = vehicle_body_fmu(&dir);
    let csv = dir.join("m.csv");
    synth(&SynthOptions {
        fmu: fmu.clone(),
        section: Some((0.0, 60.0)),
        seed: 5,
        out: csv.clone(),
        ..Default::default()
    })
    .unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    let col = header.split(',').position(|c| c == "speed").unwrap();
    let mut kmh = format!("{header}\n");
    for l in lines {
        let cells: Vec<String> = l
            .split(',')
            .enumerate()
            .map(|(i, c)| match (i == col, c.parse::<f64>()) {
                (true, Ok(x)) => (3.6 * x).to_string(),
                _ => c.to_string(),
            })
            .collect();
        kmh.push_str(&cells.join(","));
        kmh.push('\n');
    }
    let bad = dir.join("kmh.csv");
    std::fs::write(&bad, kmh).unwrap();
    let options = |measurements: PathBuf| DiagnoseOptions {
        fmu: fmu.clone(),
        measurements,
        candidates: vec!["mass".into()],
        ..Default::default()
    };
    let e = diagnose(&options(bad.clone()))
        .err()
        .expect("a km/h column is refused");
    assert!(
        e.contains("kmh.csv") && e.contains("speed:") && e.contains("looks logged in km/h"),
        "{e}"
    );
    // Asked to go on, it does, with the slip among the warnings.
    let out = diagnose(&DiagnoseOptions {
        ignore_unit_slips: true,
        ..options(bad)
    })
    .unwrap();
    assert!(warned(&out, "looks logged in km/h"), "{:?}", out.warnings);
    // The same record in m/s diagnoses.
    diagnose(&options(csv)).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}

/// A wheel-speed sensor 2.9 % low (seed 1305 of the sensor sweep): its gain is the wheel
/// radius by another name (the motion the speed records stays put when the radius, mass, drag
/// area and inertias move together), and fitted with every mismatch free it wandered along that
/// ridge to 0.954 [0.943, 0.965]. With the radius held it lands on the truth as the record
/// sees it (the gain over the truth's own radius mismatch), the interval widened by the
/// radius's tolerance and a warning naming it.
#[test]
fn a_wheel_speed_gain_is_fitted_with_the_radius_held_and_its_tolerance_in_the_interval() {
    let dir = tmp("wheel-speed-gain");
    let fmu = vehicle_body_fmu(&dir);
    let csv = dir.join("m.csv");
    let (gain, offset) = (0.97124, -0.3246);
    let sets = vec![
        ("grade_table".to_string(), common::GRADE_TABLE.to_string()),
        ("effect_road_grade".to_string(), "true".to_string()),
    ];
    let s = synth(&SynthOptions {
        fmu: fmu.clone(),
        section: Some(SECTION),
        seed: 1305,
        sets: sets.clone(),
        signals: SWEEP_SIGNALS.iter().map(|s| s.to_string()).collect(),
        sensor_errors: vec![format!("wheel_speed=gain:{gain},offset:{offset}")],
        out: csv.clone(),
        ..Default::default()
    })
    .unwrap();
    let radius = &s.truth.mismatches["wheel_radius"];
    let seen = gain * radius.nominal / radius.truth;
    let out = diagnose(&DiagnoseOptions {
        fmu,
        measurements: csv,
        sets,
        candidates: vec!["sensor(wheel_speed)".into()],
        ..Default::default()
    })
    .unwrap();
    let top = &out.diagnosis.ranking[0];
    assert_eq!(top.candidate, "sensor(wheel_speed)");
    let g = &top.parameters["sensor(wheel_speed).gain"];
    assert!(
        (g.value - seen).abs() < 0.003,
        "gain {} for {seen} as the record sees it",
        g.value
    );
    assert!(g.ci_low <= gain && gain <= g.ci_high, "{g:?} for {gain}");
    // The interval holds the radius's +-2 % on either side.
    assert!(g.ci_high - g.ci_low > 0.035, "{g:?}");
    assert!(
        warned(&out, "holds wheel_radius at its nominal value"),
        "{:?}",
        out.warnings
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A 60 s UDDS record of a VehicleBody 1300 kg heavy (nominal 1130): its folder, the FMU
/// and the CSV.
fn heavy_car_record(tag: &str, seed: u64) -> (PathBuf, PathBuf, PathBuf) {
    let dir = tmp(tag);
    let fmu = vehicle_body_fmu(&dir);
    let csv = dir.join("m.csv");
    synth(&SynthOptions {
        fmu: fmu.clone(),
        section: Some((0.0, 60.0)),
        seed,
        out: csv.clone(),
        params: vec![("mass".into(), "1300".into())],
        ..Default::default()
    })
    .unwrap();
    (dir, fmu, csv)
}

/// A diagnosis runs for minutes: in a log (stderr not a terminal) the CLI says which stage it
/// is in as each starts, and how long the whole took; `--quiet` says none of it. The
/// diagnosis itself (stdout) is the same either way.
#[test]
fn the_cli_reports_each_stage_of_a_diagnosis_unless_quiet() {
    let (dir, fmu, csv) = heavy_car_record("progress", 7);
    let run = |quiet: bool| {
        let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_hevfmu"));
        c.args(["diagnose", "--candidates", "mass,drag_area", "--fmu"])
            .arg(&fmu)
            .arg("--measurements")
            .arg(&csv)
            .arg("--out")
            .arg(dir.join(if quiet { "quiet" } else { "loud" }));
        if quiet {
            c.arg("--quiet");
        }
        let out = c.output().unwrap();
        assert!(out.status.success(), "{out:?}");
        (
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (loud_out, loud_err) = run(false);
    for stage in [
        "hevfmu: diagnose: comparing with the nominal model, at ",
        "hevfmu: diagnose: sensitivities to the small mismatches (",
        "hevfmu: diagnose: fitting the null",
        "hevfmu: diagnose: fitting the candidates (2), at ",
        "hevfmu: diagnose: done in ",
    ] {
        assert!(loud_err.contains(stage), "no '{stage}' in:\n{loud_err}");
    }
    let (quiet_out, quiet_err) = run(true);
    assert!(!quiet_err.contains("hevfmu: diagnose:"), "{quiet_err}");
    // The same ranking: only the output folder's name differs.
    assert_eq!(
        loud_out.replace("loud", "X"),
        quiet_out.replace("quiet", "X")
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// On a level road without a grade table the grade scale moves nothing, and the VehicleBody's
/// driveline inertia acts only through a wheel degree of freedom (tyre slip, a compliant
/// shaft): fitted, each used to come back with the null's figures under its own name and an
/// interval spanning its range. Now they are named as not acting and left out of the ranking,
/// while every candidate that acts is ranked as before.
#[test]
fn candidates_that_move_no_fitted_signal_are_named_and_not_ranked() {
    let (dir, fmu, csv) = heavy_car_record("not-acting", 8);
    let out = diagnose(&DiagnoseOptions {
        fmu: fmu.clone(),
        measurements: csv,
        candidates: vec![
            "mass".into(),
            "road_grade".into(),
            "driveline_inertia".into(),
            "drag_area".into(),
        ],
        ..Default::default()
    })
    .unwrap();
    let d = &out.diagnosis;
    assert_eq!(d.not_acting, ["road_grade", "driveline_inertia"], "{d:?}");
    let ranked: Vec<&str> = d.ranking.iter().map(|r| r.candidate.as_str()).collect();
    assert_eq!(ranked, ["mass", "drag_area"]);
    assert_eq!(d.verdict, "parameter");
    assert!(
        warned(&out, "road_grade, driveline_inertia move no fitted signal"),
        "{:?}",
        out.warnings
    );
    let _ = std::fs::remove_dir_all(&dir);
}
