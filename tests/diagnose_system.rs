//! `synth --system` and `diagnose --system` on the closed-loop hybrid (driver, power
//! management and ParallelHev plant, `systems/hev12_iw`): a battery resistance the model lacks
//! is found in the plant component, its fitted ohmic resistance covers the truth, and `--apply`
//! cuts the battery-voltage error. Short section and a few candidates, so the debug build stays
//! fast; the sweep over every plant effect is in tests/diagnose_sweep.rs.

use hevfmu::analysis::diagnose::{
    diagnose, verdict_basis, write_outputs, DiagnoseOptions, DiagnoseOutcome,
};
use hevfmu::analysis::lone::prepare;
use hevfmu::analysis::metrics::signal_metrics;
use hevfmu::analysis::synth::{synth, SynthOptions, Synthesised};
use std::path::Path;
mod common;
use common::{system_ssd, GRADE_TABLE, PHEV_SIGNALS};

/// An empty folder of this test process.
fn fresh_dir(tag: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("hevfmu-diagnose-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A closed-loop record of the system `ssd` in `csv`, measuring the ParallelHev sweep signals,
/// with `effect` hidden in the truth (None: effect-free) and `sets` shared by truth and model.
fn closed_loop_set(
    ssd: &Path,
    csv: &Path,
    effect: Option<&str>,
    section: (f64, f64),
    seed: u64,
    sets: &[(String, String)],
) -> Synthesised {
    synth(&SynthOptions {
        system: Some(ssd.to_path_buf()),
        effects: effect.into_iter().map(String::from).collect(),
        section: Some(section),
        seed,
        out: csv.to_path_buf(),
        sets: sets.to_vec(),
        signals: PHEV_SIGNALS.map(String::from).to_vec(),
        ..Default::default()
    })
    .unwrap()
}

/// `diagnose` of the system `ssd` on `csv` with `candidate` alone.
fn diagnose_alone(
    ssd: &Path,
    csv: &Path,
    sets: &[(String, String)],
    candidate: &str,
    apply: bool,
) -> DiagnoseOutcome {
    diagnose(&DiagnoseOptions {
        system: Some(ssd.to_path_buf()),
        measurements: csv.to_path_buf(),
        sets: sets.to_vec(),
        candidates: vec![candidate.into()],
        apply,
        ..Default::default()
    })
    .unwrap()
}

/// A replayed ParallelHev record (`synth --system --replay plant`) of 200 s on the hilly
/// route, the battery resistance off in the model, `effects` hidden in the truth, the usual
/// six signals measured.
fn replayed_hilly_record(ssd: &Path, csv: &Path, seed: u64, effects: Vec<String>) -> Synthesised {
    synth(&SynthOptions {
        system: Some(ssd.to_path_buf()),
        replay: Some("plant".into()),
        effects,
        section: Some((0.0, 200.0)),
        sample_s: 0.1,
        seed,
        out: csv.to_path_buf(),
        sets: vec![
            ("plant.grade_table".into(), GRADE_TABLE.into()),
            ("plant.effect_road_grade".into(), "true".into()),
            ("plant.effect_battery_resistance".into(), "false".into()),
        ],
        signals: PHEV_SIGNALS.map(String::from).to_vec(),
        ..Default::default()
    })
    .unwrap()
}

/// The noise floor of the record's engine speed: the NRMSE of the measured signal against the
/// truth run's noise-free one.
fn engine_speed_floor(s: &Synthesised) -> f64 {
    let k = s
        .measured
        .iter()
        .position(|(n, _)| n == "plant.engine_speed")
        .unwrap();
    signal_metrics(&s.time, &s.measured[k].1, &s.clean[k].1)
        .nrmse
        .unwrap()
}

/// `--apply` left the engine speed's NRMSE at most `limit`.
fn assert_engine_speed_after_apply_within(out: &DiagnoseOutcome, limit: f64) {
    let a = out.diagnosis.apply.as_ref().unwrap();
    let engine = a
        .signals
        .iter()
        .find(|c| c.signal == "plant.engine_speed")
        .unwrap();
    let after = engine.nrmse_after.unwrap();
    assert!(
        after <= limit,
        "engine speed after --apply {after:.5}, limit {limit:.5}"
    );
}

#[test]
fn closed_loop_battery_resistance_is_found_in_the_plant() {
    let dir = fresh_dir("system");
    let ssd = system_ssd(&dir, "hev12_iw");
    let nominal = vec![(
        "plant.effect_battery_resistance".to_string(),
        "false".to_string(),
    )];
    let csv = dir.join("m.csv");
    let truth_r0 = 0.0032;
    let s = synth(&SynthOptions {
        system: Some(ssd.clone()),
        effects: vec![format!(
            "plant.battery_resistance=battery_r0_cell:{truth_r0}"
        )],
        section: Some((0.0, 80.0)),
        seed: 5,
        out: csv.clone(),
        sets: nominal.clone(),
        signals: [
            "plant.vehicle_speed",
            "plant.battery_current",
            "plant.battery_voltage",
        ]
        .map(String::from)
        .to_vec(),
        ..Default::default()
    })
    .unwrap();
    assert_eq!(s.truth.kind, "effect");
    assert!(
        s.inputs.is_empty(),
        "a system's record has no input columns"
    );
    let header = std::fs::read_to_string(&csv).unwrap();
    assert!(header.starts_with("time,plant.vehicle_speed,"));
    assert!(
        !header.contains("battery_r0"),
        "the truth must not be in the CSV"
    );
    let out = diagnose(&DiagnoseOptions {
        system: Some(ssd),
        measurements: csv,
        sets: nominal,
        apply: true,
        candidates: [
            "plant.battery_resistance",
            "plant.mass",
            "plant.battery_capacity",
        ]
        .map(String::from)
        .to_vec(),
        ..Default::default()
    })
    .unwrap();
    write_outputs(&out, &dir.join("d")).unwrap();
    let d = &out.diagnosis;
    assert_eq!(d.verdict, "effect");
    let top = &d.ranking[0];
    assert_eq!(top.candidate, "plant.battery_resistance");
    common::assert_covers(
        "plant.battery_r0_cell",
        &top.parameters["plant.battery_r0_cell"],
        truth_r0,
    );
    let a = d.apply.as_ref().unwrap();
    assert!(a.compare_command.contains("--system"));
    let v = a
        .signals
        .iter()
        .find(|s| s.signal == "plant.battery_voltage")
        .unwrap();
    let red = 1.0 - v.nrmse_after.unwrap() / v.nrmse_before.unwrap();
    assert!(
        red >= 0.7,
        "battery voltage NRMSE reduced by only {:.0} %",
        100.0 * red
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A current clamp reading 3 A high in a closed-loop record (outside every catalogue): the
/// battery current's sensor calibration is found, with the offset's interval covering it, and
/// the map that `--apply` puts on the simulated current removes the error. The sensor's map
/// acts after the system's run, on a system's `component.variable` name.
#[test]
fn a_current_clamps_offset_in_a_closed_loop_is_put_down_to_its_sensor() {
    let dir = fresh_dir("clamp");
    let ssd = system_ssd(&dir, "hev12_iw");
    let clean = dir.join("clean.csv");
    synth(&SynthOptions {
        system: Some(ssd.clone()),
        section: Some((0.0, 80.0)),
        seed: 5,
        out: clean.clone(),
        signals: [
            "plant.vehicle_speed",
            "plant.battery_current",
            "plant.battery_voltage",
        ]
        .map(String::from)
        .to_vec(),
        ..Default::default()
    })
    .unwrap();
    let offset_a = 3.0;
    let text = std::fs::read_to_string(&clean).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    let k = header
        .split(',')
        .position(|c| c == "plant.battery_current")
        .unwrap();
    let mut out_text = format!("{header}\n");
    for line in lines {
        let cells: Vec<String> = line
            .split(',')
            .enumerate()
            .map(|(i, c)| match (i == k, c.parse::<f64>()) {
                (true, Ok(x)) => format!("{}", x + offset_a),
                _ => c.to_string(),
            })
            .collect();
        out_text.push_str(&cells.join(","));
        out_text.push('\n');
    }
    let csv = dir.join("clamp.csv");
    std::fs::write(&csv, out_text).unwrap();
    let out = diagnose(&DiagnoseOptions {
        system: Some(ssd),
        measurements: csv,
        apply: true,
        candidates: [
            "sensor(plant.battery_current)",
            "sensor(plant.battery_voltage)",
            "plant.battery_capacity",
            "plant.mass",
        ]
        .map(String::from)
        .to_vec(),
        ..Default::default()
    })
    .unwrap();
    write_outputs(&out, &dir.join("d")).unwrap();
    let d = &out.diagnosis;
    assert_eq!(d.verdict, "parameter", "{:?}", &d.ranking[..2]);
    let top = &d.ranking[0];
    assert_eq!(top.candidate, "sensor(plant.battery_current)");
    common::assert_covers(
        "sensor(plant.battery_current).offset",
        &top.parameters["sensor(plant.battery_current).offset"],
        offset_a,
    );
    common::assert_covers(
        "sensor(plant.battery_current).gain",
        &top.parameters["sensor(plant.battery_current).gain"],
        1.0,
    );
    let a = d.apply.as_ref().unwrap();
    let i = a
        .signals
        .iter()
        .find(|s| s.signal == "plant.battery_current")
        .unwrap();
    // Seen through its fitted sensor lag (the record's logger filters every signal), the
    // current is left at its noise floor.
    let after = i.rmse_after_through_lag.unwrap();
    assert!(
        after <= 1.5 * i.noise_sigma && after <= 0.3 * i.rmse_before,
        "battery current {:.3} A RMS before, {after:.3} A after through the lag, noise {:.3} A",
        i.rmse_before,
        i.noise_sigma
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A gear is logged as it is: no sensor scales it, so it gets no sensor candidate, while the
/// vehicle speed beside it does.
#[test]
fn a_discrete_signal_gets_no_sensor_candidate() {
    let dir = fresh_dir("discrete");
    let ssd = system_ssd(&dir, "hev12_iw");
    let csv = dir.join("g.csv");
    synth(&SynthOptions {
        system: Some(ssd.clone()),
        section: Some((0.0, 30.0)),
        seed: 3,
        out: csv.clone(),
        signals: ["plant.vehicle_speed", "plant.gear"]
            .map(String::from)
            .to_vec(),
        ..Default::default()
    })
    .unwrap();
    let e = diagnose(&DiagnoseOptions {
        system: Some(ssd),
        measurements: csv,
        candidates: vec!["sensor(plant.gear)".into()],
        ..Default::default()
    })
    .err()
    .expect("the gear has no sensor candidate");
    let listed = e.split_once("as configured").unwrap().1;
    assert!(listed.contains("sensor(plant.vehicle_speed)"), "{e}");
    assert!(!listed.contains("sensor(plant.gear)"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A closed loop makes its own decisions: with the truth's small parameter mismatches, a gear
/// shift or an engine start comes a few controller steps earlier or later than the vehicle's,
/// and the engine speed jumps by tens of noise sigmas for a second. Least squares let that
/// one second steer a manifold lag of 0.29 s to 0.35 s (interval [0.33, 0.37]) with a held-out
/// residual at 3.4 times the noise; the Huber loss, which a system gets by default, fits the
/// truth with the held-out residual at the noise floor, and finds nothing on the clean twin.
#[test]
fn closed_loop_engine_lag_is_not_steered_by_a_shifted_event() {
    let dir = fresh_dir("lag");
    let ssd = system_ssd(&dir, "hev12_iw");
    // The sweep's hilly route and seed 2001 of its ParallelHev set (tests/diagnose_sweep.rs).
    let nominal: Vec<(String, String)> = [
        ("plant.grade_table", GRADE_TABLE),
        ("plant.effect_road_grade", "true"),
        ("plant.effect_engine_lag", "false"),
    ]
    .map(|(k, v)| (k.to_string(), v.to_string()))
    .to_vec();
    let truth_tau = 0.2900511979675578;
    let (lagged, clean) = (dir.join("lag.csv"), dir.join("clean.csv"));
    let effect = format!("plant.engine_lag=engine_lag_time_constant:{truth_tau}");
    closed_loop_set(&ssd, &lagged, Some(&effect), (0.0, 200.0), 2001, &nominal);
    closed_loop_set(&ssd, &clean, None, (0.0, 200.0), 2001, &nominal);
    let run = |csv: &Path| diagnose_alone(&ssd, csv, &nominal, "plant.engine_lag", false);
    let out = run(&lagged);
    assert_eq!(out.huber_threshold_sigma, Some(3.0));
    assert_eq!(out.diagnosis.verdict, "effect");
    // The caveat on closed-loop values, naming the candidate and the way out.
    let caveat = hevfmu::analysis::diagnose::closed_loop_interval_warning("plant.engine_lag");
    assert!(out.warnings.contains(&caveat), "{:?}", out.warnings);
    common::assert_covers(
        "plant.engine_lag_time_constant",
        &out.diagnosis.ranking[0].parameters["plant.engine_lag_time_constant"],
        truth_tau,
    );
    let d = &out.details[0];
    let per_sample = d.heldout_ssr / d.heldout_samples as f64;
    assert!(
        per_sample < 1.3,
        "held-out residual {per_sample:.2} noise variances per sample"
    );
    let twin = run(&clean);
    assert_eq!(twin.diagnosis.verdict, "none");
    // An effect-free closed-loop record puts no signal down to a sensor's calibration.
    common::assert_no_calibration_hint("twin", &twin.warnings);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Seed 2003 of the closed-loop sweep's road_grade set: the fit of the grade scale was right,
/// but `--apply` left one engine start at 43.8 s 0.15 s early (74 % of the engine-speed error
/// left, 1.68 noise floors), and a real run at the fit's point lost 20 % more than its
/// linearised mismatches promised. Judged on the better of two real runs (the fitted mismatches
/// and those the last run carried), at the step the record was written with, the judged run
/// keeps the promise and the engine speed ends at the floor.
#[test]
fn the_judged_real_run_puts_an_engine_start_in_place_that_the_linearised_mismatches_moved() {
    let dir = fresh_dir("judged");
    let ssd = system_ssd(&dir, "hev12_iw");
    let nominal: Vec<(String, String)> = [
        ("plant.grade_table", GRADE_TABLE),
        ("plant.effect_road_grade", "false"),
    ]
    .map(|(k, v)| (k.to_string(), v.to_string()))
    .to_vec();
    let csv = dir.join("grade.csv");
    let effect = "plant.road_grade=grade_scale:1.5622292113562997";
    let s = closed_loop_set(&ssd, &csv, Some(effect), (0.0, 200.0), 2003, &nominal);
    let floor = engine_speed_floor(&s);
    let out = diagnose_alone(&ssd, &csv, &nominal, "plant.road_grade", true);
    assert_eq!(out.diagnosis.verdict, "effect");
    // The judged run is a real one (its loss is the held-out test's), and here it keeps what
    // the linearised mismatches promised (a real run at their point gives 20 % more).
    let d = &out.details[0];
    let real = d.real_run_ssr;
    assert!(
        (real - (d.train_ssr + d.heldout_ssr)).abs() < 0.01 * real,
        "{real} {d:?}"
    );
    let promised = d.train_ssr_linearised + d.heldout_ssr_linearised;
    assert!(real < 1.05 * promised, "{real} against {promised}");
    assert_engine_speed_after_apply_within(&out, 1.2 * floor);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Seed 2004 of the closed-loop sweep's rolling_speed_dependence set. The record's times are
/// decimals (0.1, 0.2, ...), whose median interval is a few ulps short of 0.1 s; run at that
/// step, the system's controllers counted their timers one step longer than when the record
/// was made, an engine start at 45 s was cancelled where the record has the engine run for 5 s,
/// and even the truth's own parameters missed it by 31 rad/s RMSE. The verdict was "none"
/// (0.86 noise sigmas removed beyond the null) and the engine speed stayed at 1.67 noise
/// floors after `--apply`. Run at the step the record was written with, the effect is found,
/// the real run keeps what the linearised mismatches promised, and the engine speed ends at the
/// floor.
#[test]
fn a_closed_loop_record_runs_at_the_step_it_was_written_with() {
    let dir = fresh_dir("step");
    let ssd = system_ssd(&dir, "hev12_iw");
    let nominal: Vec<(String, String)> = [
        ("plant.grade_table", GRADE_TABLE),
        ("plant.effect_road_grade", "true"),
        ("plant.effect_rolling_speed_dependence", "false"),
    ]
    .map(|(k, v)| (k.to_string(), v.to_string()))
    .to_vec();
    let csv = dir.join("rolling.csv");
    let truth_f1 = 0.012723803439073717;
    let effect = format!("plant.rolling_speed_dependence=rolling_f1:{truth_f1}");
    let s = closed_loop_set(&ssd, &csv, Some(&effect), (0.0, 200.0), 2004, &nominal);
    let floor = engine_speed_floor(&s);
    let out = diagnose_alone(&ssd, &csv, &nominal, "plant.rolling_speed_dependence", true);
    assert_eq!(out.diagnosis.verdict, "effect");
    common::assert_covers(
        "plant.rolling_f1",
        &out.diagnosis.ranking[0].parameters["plant.rolling_f1"],
        truth_f1,
    );
    let d = &out.details[0];
    let promised = d.train_ssr_linearised + d.heldout_ssr_linearised;
    assert!(
        d.real_run_ssr < 1.05 * promised,
        "{} against {promised}",
        d.real_run_ssr
    );
    assert_engine_speed_after_apply_within(&out, 1.2 * floor);
    let _ = std::fs::remove_dir_all(&dir);
}

/// On the highway the engine runs only in the first seconds of the cycle, so a lag it lacks is
/// all of the error there and a small part of a 300 s record's: the record-wide rules alone
/// call it "none"; judged where it acts it is found (and the lag-free twin stays "none").
#[test]
fn an_engine_lag_that_acts_only_in_the_first_seconds_of_a_highway_record_is_found() {
    let dir = fresh_dir("hwlag");
    let ssd = system_ssd(&dir, "hev12_iw");
    let nominal = vec![("driver.cycle".to_string(), "hwfet".to_string())];
    let truth_tau = 0.4;
    let (lagged, clean) = (dir.join("lag.csv"), dir.join("clean.csv"));
    let effect = format!("plant.engine_lag=engine_lag_time_constant:{truth_tau}");
    closed_loop_set(&ssd, &lagged, Some(&effect), (0.0, 300.0), 43, &nominal);
    closed_loop_set(&ssd, &clean, None, (0.0, 300.0), 43, &nominal);
    let run = |csv: &Path| diagnose_alone(&ssd, csv, &nominal, "plant.engine_lag", false);
    let out = run(&lagged);
    let d = &out.details[0];
    assert!(d.significant, "{d:?}");
    // The record-wide rule misses it; the window rule finds it.
    assert!(
        out.diagnosis.ranking[0].explained_fraction < 0.5,
        "{}",
        out.diagnosis.ranking[0].explained_fraction
    );
    assert!(d.material_where_acting, "{d:?}");
    assert_eq!(out.diagnosis.verdict, "effect");
    let basis = verdict_basis(&out).expect("the verdict says the window rule made it");
    // The window of the first seconds, where the engine runs (it ends at 14.3-14.4 s with the
    // set's small mismatches).
    assert!(
        basis.starts_with("judged where it acts") && basis.contains("2.8-14."),
        "{basis}"
    );
    common::assert_covers(
        "plant.engine_lag_time_constant",
        &out.diagnosis.ranking[0].parameters["plant.engine_lag_time_constant"],
        truth_tau,
    );
    let windows = &out.diagnosis.ranking[0].windows;
    assert!(windows.iter().any(|w| w[0] < 12.0), "{windows:?}");
    let twin = run(&clean);
    assert_eq!(twin.diagnosis.verdict, "none", "{:?}", twin.details[0]);
    // An effect-free closed-loop record puts no signal down to a sensor's calibration.
    common::assert_no_calibration_hint("twin", &twin.warnings);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `synth --system --replay plant`: a record for the plant FMU alone, made by the closed loop.
/// Replaying its command columns into the lone plant reproduces the closed loop's own run
/// (before the sensors): the commands are logged exactly and each row holds the value in
/// effect until the next. Logged as sampled at the end of each step instead, they would act a
/// step late and the engine speed would be off by about 0.7 rad/s RMS.
#[test]
fn a_replay_record_drives_the_lone_plant_as_the_closed_loop_did() {
    use hevfmu::analysis::compare::{fmu_classifier, load_fmu, simulate_fmu};
    let dir = fresh_dir("replay");
    let ssd = system_ssd(&dir, "hev12_iw");
    let csv = dir.join("m.csv");
    let s = synth(&SynthOptions {
        system: Some(ssd.clone()),
        replay: Some("plant".into()),
        section: Some((0.0, 40.0)),
        sample_s: 0.01,
        noise: "none".into(),
        mismatch: 0.0,
        out: csv.clone(),
        sets: vec![
            ("plant.grade_table".into(), GRADE_TABLE.into()),
            ("plant.effect_road_grade".into(), "true".into()),
        ],
        signals: ["plant.vehicle_speed", "plant.engine_speed"]
            .map(String::from)
            .to_vec(),
        ..Default::default()
    })
    .unwrap();
    let names: Vec<&str> = s.inputs.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "throttle",
            "gear_request",
            "motor_torque_request",
            "brake_torque_request",
            "engine_on"
        ]
    );
    let gears = &s.inputs[1].1;
    assert!(
        gears.iter().all(|g| g.fract() == 0.0) && gears.iter().any(|&g| g >= 2.0),
        "the gear request is logged as whole gears, and the record shifts"
    );
    let header = std::fs::read_to_string(&csv).unwrap();
    assert!(
        header.starts_with("time,throttle,gear_request,"),
        "{}",
        &header[..80]
    );
    let note = s.truth.replay.as_ref().expect("the truth names the replay");
    assert_eq!(note.component, "plant");
    assert!(note.sets.contains(&("configuration".into(), "2".into())));
    let mut lf = load_fmu(&ssd.parent().unwrap().join(&note.fmu)).unwrap();
    let m = hevfmu::analysis::measurements::read(&csv, &fmu_classifier(&lf.fmu)).unwrap();
    let sim = simulate_fmu(&mut lf.fmu, &m, &note.sets, None, false).unwrap();
    for (signal, tolerance) in [("vehicle_speed", 0.002), ("engine_speed", 0.1)] {
        let lone = sim.at_times(signal, &s.time).unwrap();
        let (_, closed) = s.clean.iter().find(|(n, _)| n == signal).unwrap();
        let rms = (lone
            .iter()
            .zip(closed)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            / lone.len() as f64)
            .sqrt();
        assert!(rms < tolerance, "{signal}: RMS {rms} off the closed loop");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A slow polarisation (r1 0.00052 ohm over c1 33391 F: a 17 s branch) beside a small ohmic
/// resistance, in the replayed plant of the closed loop (seed 2002 of the closed-loop sweep).
/// The greedy slices before the local search, one parameter after the other, led it into a
/// 0.24 s branch with no ohmic part (r0 0, r1 0.00101, c1 241 F, the voltage left at 3.5 noise
/// floors) which no one-parameter slice leaves; the start itself lies in the truth's valley.
/// The local search runs from both and keeps the lower optimum.
#[test]
fn a_slow_polarisation_is_not_traded_for_a_fast_branch_by_the_scans() {
    let dir = fresh_dir("polarisation");
    let ssd = system_ssd(&dir, "hev12_iw");
    let csv = dir.join("m.csv");
    let truth = [
        ("battery_r0_cell", 0.000_823_024_666_548_975_4),
        ("battery_r1_cell", 0.000_521_531_489_320_574_2),
        ("battery_c1_cell", 33_390.709_808_684_05),
    ];
    let effect = truth
        .iter()
        .map(|(n, v)| format!("{n}:{v}"))
        .collect::<Vec<_>>()
        .join(",");
    let s = replayed_hilly_record(
        &ssd,
        &csv,
        2002,
        vec![format!("plant.battery_resistance={effect}")],
    );
    let note = s.truth.replay.as_ref().expect("the truth names the replay");
    // As a log of the closed loop would name its columns: `plant.` first, and a controller's
    // signal beside them (`diagnose --system --replay plant` takes it from there).
    let logged = dir.join("logged.csv");
    prefix_columns(&csv, &logged, "plant.", "driver.accelerator_pedal");
    let user_sets = [
        ("plant.grade_table", GRADE_TABLE),
        ("plant.effect_road_grade", "true"),
        ("plant.effect_battery_resistance", "false"),
    ]
    .map(|(k, v)| (k.to_string(), v.to_string()));
    let p = prepare(&ssd, "plant", &logged, &user_sets, &dir.join("replay")).unwrap();
    assert_eq!(p.sets, note.sets, "the system's configuration of the plant");
    assert_eq!(p.fmu, ssd.parent().unwrap().join(&note.fmu));
    assert!(
        p.warnings
            .iter()
            .any(|w| w.contains("driver.accelerator_pedal")),
        "{:?}",
        p.warnings
    );
    let out = diagnose(&DiagnoseOptions {
        fmu: p.fmu.clone(),
        measurements: p.measurements.clone(),
        sets: p.sets.clone(),
        apply: true,
        candidates: vec!["battery_resistance".into()],
        ..Default::default()
    })
    .unwrap();
    let d = &out.diagnosis;
    assert_eq!(d.verdict, "effect");
    // The plant alone makes no decisions: no closed-loop caveat.
    assert!(
        !out.warnings
            .iter()
            .any(|w| w.contains("fitted in a closed loop")),
        "{:?}",
        out.warnings
    );
    let top = &d.ranking[0];
    assert_eq!(top.candidate, "battery_resistance");
    for (name, value) in truth {
        common::assert_covers(name, &top.parameters[name], value);
    }
    let a = d.apply.as_ref().unwrap();
    let v = a
        .signals
        .iter()
        .find(|s| s.signal == "battery_voltage")
        .unwrap();
    let (_, measured) = s
        .measured
        .iter()
        .find(|(n, _)| n == "battery_voltage")
        .unwrap();
    let (_, clean) = s
        .clean
        .iter()
        .find(|(n, _)| n == "battery_voltage")
        .unwrap();
    let floor = signal_metrics(&s.time, measured, clean).nrmse.unwrap();
    assert!(
        v.nrmse_after.unwrap() <= 1.5 * floor,
        "battery voltage NRMSE {} after, noise floor {floor}",
        v.nrmse_after.unwrap()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `file` with `prefix` before every column name but `time`, and a column `extra` of zeros.
fn prefix_columns(file: &std::path::Path, to: &std::path::Path, prefix: &str, extra: &str) {
    let text = std::fs::read_to_string(file).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .enumerate()
        .map(|(i, n)| {
            if i == 0 {
                n.to_string()
            } else {
                format!("{prefix}{n}")
            }
        })
        .collect();
    let mut out = format!("{},{extra}\n", header.join(","));
    for l in lines.filter(|l| !l.is_empty()) {
        out.push_str(l);
        out.push_str(",0\n");
    }
    std::fs::write(to, out).unwrap();
}

/// A closed loop's log with the plant's commands: `compare --system` says the plant can be
/// replayed alone; `--replay plant` compares exactly what the lone plant with the replayed
/// commands gives, and a log that lacks one of the commands is refused, naming it.
#[test]
fn a_log_of_the_plants_commands_replays_the_plant_alone() {
    use hevfmu::analysis::compare::{compare, CompareOptions, ModelSource};
    let dir = fresh_dir("lone");
    let ssd = system_ssd(&dir, "hev12_iw");
    let csv = dir.join("m.csv");
    let sets = vec![
        ("plant.grade_table".to_string(), GRADE_TABLE.to_string()),
        ("plant.effect_road_grade".to_string(), "true".to_string()),
    ];
    let s = synth(&SynthOptions {
        system: Some(ssd.clone()),
        replay: Some("plant".into()),
        section: Some((0.0, 30.0)),
        seed: 7,
        out: csv.clone(),
        sets: sets.clone(),
        signals: PHEV_SIGNALS.map(String::from).to_vec(),
        ..Default::default()
    })
    .unwrap();
    let note = s.truth.replay.as_ref().unwrap();
    let logged = dir.join("logged.csv");
    prefix_columns(&csv, &logged, "plant.", "driver.accelerator_pedal");
    let options = |model, measurements, sets| CompareOptions {
        model,
        measurements,
        sets,
        step: None,
        jacobi: false,
        time_shift_s: 0.0,
        progress: false,
        windows: Default::default(),
        road_load: None,
        ignore_unit_slips: false,
    };
    let closed = compare(&options(
        ModelSource::System(ssd.clone()),
        logged.clone(),
        sets.clone(),
    ))
    .unwrap();
    assert!(
        closed
            .report
            .warnings
            .iter()
            .any(|w| w.contains("every input the system connects into plant")
                && w.contains("--replay plant")),
        "{:?}",
        closed.report.warnings
    );
    let p = prepare(&ssd, "plant", &logged, &sets, &dir.join("replay")).unwrap();
    let lone = compare(&options(
        ModelSource::Fmu(ssd.parent().unwrap().join(&note.fmu)),
        csv.clone(),
        note.sets.clone(),
    ))
    .unwrap();
    let replayed = compare(&options(ModelSource::Fmu(p.fmu), p.measurements, p.sets)).unwrap();
    assert_eq!(lone.report.signals.len(), PHEV_SIGNALS.len());
    for (a, b) in lone.report.signals.iter().zip(&replayed.report.signals) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.metrics.rmse, b.metrics.rmse, "{}", a.name);
    }
    // A sensor map of one of the plant's outputs goes with it, under the plant's own name.
    let with_sensor = [
        sets.clone(),
        vec![(
            "sensor(plant.vehicle_speed).gain".to_string(),
            "1.03".to_string(),
        )],
    ]
    .concat();
    let ps = prepare(&ssd, "plant", &logged, &with_sensor, &dir.join("replay-s")).unwrap();
    assert!(
        ps.sets
            .contains(&("sensor(vehicle_speed).gain".into(), "1.03".into())),
        "{:?}",
        ps.sets
    );
    assert!(
        !ps.warnings.iter().any(|w| w.contains("sensor(")),
        "{:?}",
        ps.warnings
    );
    // Without the gear request the plant alone would run in its start gear: refused.
    let text = std::fs::read_to_string(&logged).unwrap();
    let header = text
        .lines()
        .next()
        .unwrap()
        .replace("plant.gear_request", "gear");
    let cut = format!("{header}\n{}", text.split_once('\n').unwrap().1);
    std::fs::write(&logged, cut).unwrap();
    let e = prepare(&ssd, "plant", &logged, &sets, &dir.join("replay2")).unwrap_err();
    assert!(e.contains("no column for plant.gear_request"), "{e}");
    let e = prepare(&ssd, "pump", &csv, &sets, &dir.join("replay3")).unwrap_err();
    assert!(e.contains("no component pump"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A logger's jitter: the record's intervals are not one step. The closed loop's controllers
/// count time in communication steps, so `diagnose` names the spread and the step it took, and
/// `--step` (here the 0.1 s the record was made at) sets it and silences the warning.
#[test]
fn a_jittered_time_base_is_named_and_the_step_can_be_given() {
    let dir = fresh_dir("jitter");
    let ssd = system_ssd(&dir, "hev12_iw");
    let csv = dir.join("clean.csv");
    closed_loop_set(&ssd, &csv, None, (0.0, 30.0), 7, &[]);
    // Move every seventh sample 3 ms late (times stay increasing).
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let mut jittered = format!("{}\n", lines.next().unwrap());
    for (k, line) in lines.enumerate() {
        let (t, rest) = line.split_once(',').unwrap();
        let t: f64 = t.parse().unwrap();
        let t = if k % 7 == 3 { t + 0.003 } else { t };
        jittered.push_str(&format!("{t},{rest}\n"));
    }
    let csv_j = dir.join("jittered.csv");
    std::fs::write(&csv_j, jittered).unwrap();
    let run = |step: Option<f64>| {
        diagnose(&DiagnoseOptions {
            system: Some(ssd.clone()),
            measurements: csv_j.clone(),
            candidates: vec!["plant.mass".into()],
            step,
            ..Default::default()
        })
        .unwrap()
    };
    let uneven = |o: &DiagnoseOutcome| {
        o.warnings
            .iter()
            .any(|w| w.contains("sample intervals range") && w.contains("--step"))
    };
    let default_step = run(None);
    assert!(uneven(&default_step), "{:?}", default_step.warnings);
    let given = run(Some(0.1));
    assert!(!uneven(&given), "{:?}", given.warnings);
    assert_eq!(given.diagnosis.verdict, "none");
    // The step reaches every run of the fits, not only the baseline comparison.
    let finer = run(Some(0.05));
    assert_ne!(
        finer.details[0].real_run_ssr, given.details[0].real_run_ssr,
        "the fits ran at the same step"
    );
    // A step that cannot be is refused with a message naming it.
    let e = diagnose(&DiagnoseOptions {
        system: Some(ssd.clone()),
        measurements: csv_j.clone(),
        step: Some(-0.1),
        ..Default::default()
    })
    .err()
    .unwrap();
    assert!(e.contains("--step -0.1"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A rolling radius 3.9 % long, in the replayed plant of the closed loop: it shows in the
/// engine speed (the wheels turn slower for the same road speed) and little elsewhere, so over
/// all six signals pooled it removes less than a noise sigma beyond the nominal model, and the
/// pooled rule called it "none". Judged on the signal where it shows most it is a finding; its
/// radius-free twin stays "none".
#[test]
fn a_parameter_that_shows_in_one_signal_is_judged_on_that_signal() {
    let dir = fresh_dir("radius");
    let ssd = system_ssd(&dir, "hev12_iw");
    let truth = 0.2987;
    let record = |csv: &Path, params: Vec<(String, String)>| {
        synth(&SynthOptions {
            system: Some(ssd.clone()),
            replay: Some("plant".into()),
            params,
            section: Some((0.0, 200.0)),
            seed: 2106,
            out: csv.to_path_buf(),
            sets: vec![
                ("plant.grade_table".into(), GRADE_TABLE.into()),
                ("plant.effect_road_grade".into(), "true".into()),
            ],
            signals: PHEV_SIGNALS.map(String::from).to_vec(),
            ..Default::default()
        })
        .unwrap()
    };
    let (long, clean) = (dir.join("long.csv"), dir.join("clean.csv"));
    let s = record(
        &long,
        vec![("plant.tyre_radius".into(), format!("{truth}"))],
    );
    record(&clean, vec![]);
    let note = s.truth.replay.as_ref().expect("the truth names the replay");
    let fmu = ssd.parent().unwrap().join(&note.fmu);
    let run = |csv: &Path| {
        diagnose(&DiagnoseOptions {
            fmu: fmu.clone(),
            measurements: csv.to_path_buf(),
            sets: note.sets.clone(),
            candidates: vec!["tyre_radius".into()],
            ..Default::default()
        })
        .unwrap()
    };
    let out = run(&long);
    let d = &out.details[0];
    assert_eq!(out.diagnosis.verdict, "parameter", "{d:?}");
    assert!(d.significant, "{d:?}");
    // What makes this the one-signal rule's case: pooled it is too small.
    assert!(d.removed_beyond_tolerance_sigma < 1.0, "{d:?}");
    let (signal, removed) = d
        .removed_beyond_tolerance_sigma_by_signal
        .iter()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .unwrap();
    assert_eq!(signal, "engine_speed", "{d:?}");
    assert!(*removed >= 1.0, "{d:?}");
    let basis = verdict_basis(&out).expect("the verdict says the one-signal rule made it");
    assert!(
        basis.starts_with("judged on the signal where it shows most (engine_speed)"),
        "{basis}"
    );
    common::assert_covers(
        "tyre_radius",
        &out.diagnosis.ranking[0].parameters["tyre_radius"],
        truth,
    );
    let twin = run(&clean);
    assert_eq!(twin.diagnosis.verdict, "none", "{:?}", twin.details[0]);
    // An effect-free closed-loop record puts no signal down to a sensor's calibration.
    common::assert_no_calibration_hint("twin", &twin.warnings);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Two missing effects in a replayed ParallelHev record (seed 4300): a driveline loss of 12 N m
/// plus 4 % and the battery resistance (r0 2.5, r1 1.5 mohm, c1 15000 F). A constant loss and a
/// rolling force look alike, so rolling_f0 comes out on top alone, tied with the loss; the
/// resistance is the second cause, and fitted beside the loss (the tied candidate) the pair
/// fits better than beside rolling_f0: every interval covers the truth and the vehicle speed
/// ends at its noise (beside rolling_f0 it ended at four noise sigmas). So the loss leads the
/// ranking, rolling_f0 tied with it, and the verdict is "effect". By hand (about 6
/// minutes in release): `cargo test --release --test diagnose_system -- --ignored`.
#[test]
#[ignore]
fn a_second_cause_is_fitted_beside_the_candidate_tied_with_the_top() {
    let dir = fresh_dir("two-effects-tied");
    let ssd = system_ssd(&dir, "hev12_iw");
    let csv = dir.join("m.csv");
    let (c0, c1) = (12.0, 0.04);
    let battery = [
        ("battery_r0_cell", 0.0025),
        ("battery_r1_cell", 0.0015),
        ("battery_c1_cell", 15000.0),
    ];
    let spec = |name: &str, ps: &[(&str, f64)]| {
        let ps: Vec<String> = ps.iter().map(|(n, v)| format!("{n}:{v}")).collect();
        format!("plant.{name}={}", ps.join(","))
    };
    let s = replayed_hilly_record(
        &ssd,
        &csv,
        4300,
        vec![
            spec("battery_resistance", &battery),
            spec(
                "driveline_losses",
                &[
                    ("driveline_loss_constant", c0),
                    ("driveline_loss_fraction", c1),
                ],
            ),
        ],
    );
    let note = s.truth.replay.as_ref().expect("the truth names the replay");
    let out = diagnose(&DiagnoseOptions {
        fmu: ssd.parent().unwrap().join(&note.fmu),
        measurements: csv,
        sets: note.sets.clone(),
        apply: true,
        candidates: [
            "rolling_f0",
            "driveline_losses",
            "battery_resistance",
            "mass",
        ]
        .map(String::from)
        .to_vec(),
        ..Default::default()
    })
    .unwrap();
    let d = &out.diagnosis;
    assert_eq!(
        d.ranking[0].candidate, "driveline_losses",
        "{:?}",
        d.ranking
    );
    assert_eq!(d.verdict, "effect");
    assert!(d
        .indistinguishable_from_top
        .iter()
        .any(|c| c == "rolling_f0"));
    assert!(out
        .warnings
        .iter()
        .any(|w| w.starts_with("driveline_losses is ranked first instead of rolling_f0")));
    let sc = d.second_cause.as_ref().expect("a second cause");
    assert_eq!(
        (sc.candidate.as_str(), sc.with.as_str()),
        ("battery_resistance", "driveline_losses")
    );
    // Fitted beside the old top too (the first stage), which it now follows.
    assert_eq!(sc.also_beside, ["rolling_f0"]);
    for (name, truth) in battery.into_iter().chain([
        ("driveline_loss_constant", c0),
        ("driveline_loss_fraction", c1),
    ]) {
        common::assert_covers(name, &sc.parameters[name], truth);
    }
    let a = d.apply.as_ref().expect("applied");
    assert_eq!(a.candidate, "driveline_losses + battery_resistance");
    let v = a
        .signals
        .iter()
        .find(|s| s.signal == "vehicle_speed")
        .unwrap();
    let after = v.rmse_after_through_lag.unwrap();
    assert!(after < 1.5 * v.noise_sigma, "{after} for {}", v.noise_sigma);
    let _ = std::fs::remove_dir_all(&dir);
}
