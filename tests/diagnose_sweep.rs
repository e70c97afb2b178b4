//! Seed sweeps over every effect of the VehicleBody catalogue (lone plant, replayed wheel
//! torques), of the ParallelHev catalogue (closed loop, `systems/hev12_iw`) and of the
//! PowerSplitBus catalogue (closed loop, `systems/bus_tcrl`); see
//! `hevfmu::analysis::sweep` for how the sets are made and what is measured. The effects come
//! from the FMUs' catalogues, so new effects join the sweeps by themselves.
//!
//! The full sweep is `#[ignore]`d (release, minutes):
//! `cargo test --release --test diagnose_sweep -- --ignored --nocapture`.

use hevfmu::analysis::sweep::{sweep, table, EffectRow, Hide, SweepOptions};
mod common;
use common::{system_ssd, vehicle_body_fmu, GRADE_TABLE, PHEV_SIGNALS};
use std::path::PathBuf;

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hevfmu-sweep-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn options(tag: &str, seeds: std::ops::Range<u64>, section: (f64, f64)) -> SweepOptions {
    let dir = tmp(tag);
    SweepOptions {
        fmu: vehicle_body_fmu(&dir),
        system: None,
        effects: None,
        seeds,
        cycle: "udds".into(),
        section: Some(section),
        signals: ["speed", "acceleration", "distance", "wheel_speed"]
            .map(String::from)
            .to_vec(),
        noise: "default".into(),
        shared: vec![
            ("grade_table".into(), GRADE_TABLE.into()),
            ("effect_road_grade".into(), "true".into()),
        ],
        threads: 0,
        dir,
        verbose: true,
        exclude_stops: Default::default(),
        replay: None,
        hide: Hide::Effects,
    }
}

/// `HEVFMU_SWEEP_SEEDS=N` (default 10), `HEVFMU_SWEEP_FIRST_SEED=S`, `HEVFMU_SWEEP_EFFECTS=a,b`
/// and `HEVFMU_SWEEP_THREADS=T` (default: every core) size a run by hand;
/// `HEVFMU_SWEEP_EXCLUDE_STOPS=auto|off|SECONDS` diagnoses with `--exclude-stops`.
fn sized(mut o: SweepOptions) -> SweepOptions {
    let number = |k: &str| std::env::var(k).ok().and_then(|s| s.parse::<u64>().ok());
    if let Some(s) = number("HEVFMU_SWEEP_FIRST_SEED") {
        o.seeds = s..s + (o.seeds.end - o.seeds.start);
    }
    if let Some(n) = number("HEVFMU_SWEEP_SEEDS") {
        o.seeds = o.seeds.start..o.seeds.start + n;
    }
    if let Some(t) = number("HEVFMU_SWEEP_THREADS") {
        o.threads = t as usize;
    }
    if let Ok(w) = std::env::var("HEVFMU_SWEEP_EXCLUDE_STOPS") {
        o.exclude_stops = w
            .parse()
            .expect("HEVFMU_SWEEP_EXCLUDE_STOPS: auto, off or seconds");
    }
    if let Ok(e) = std::env::var("HEVFMU_SWEEP_EFFECTS") {
        o.effects = Some(e.split(',').map(String::from).collect());
    }
    o
}

fn check(rows: &[EffectRow]) {
    let r = |k, n| EffectRow::rate(k, n);
    let mut failures = Vec::new();
    for x in rows {
        for (what, rate) in [
            ("ranked first", r(x.ranked_first, x.sets)),
            ("none on clean sets", r(x.clean_none, x.sets)),
            ("apply -70 %", r(x.apply_reduction_ok, x.sets - x.invisible)),
            (
                "within 1.5x noise floor",
                r(x.within_floor_ok, x.sets - x.invisible),
            ),
            ("CI coverage", r(x.ci_covered, x.ci_total)),
        ] {
            // An effect invisible in every set has no apply criterion to judge (the table
            // shows it as invisible); any other empty rate is a failure.
            let no_visible_set =
                x.sets == x.invisible && (what.starts_with("apply") || what.starts_with("within"));
            if rate.is_nan() && no_visible_set {
                continue;
            }
            if rate.is_nan() || rate < 0.9 {
                failures.push(format!("{}: {what} {:.0} %", x.effect, 100.0 * rate));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The cheap always-on variant: one effect, one seed, a 60 s section; every criterion holds.
#[test]
fn one_seed_driveline_losses_meets_every_criterion() {
    let mut o = options("vb-one", 7..8, (0.0, 60.0));
    o.effects = Some(vec!["driveline_losses".into()]);
    let (rows, sets) = sweep(&o).unwrap();
    println!("{}", table(&rows));
    let _ = std::fs::remove_dir_all(&o.dir);
    assert_eq!(rows.len(), 1);
    assert_eq!(sets.len(), 1);
    assert!(
        !sets[0].affected.is_empty(),
        "the effect must show in some signal"
    );
    assert_eq!(
        sets[0].estimates.len(),
        2,
        "both loss parameters are fitted"
    );
    check(&rows);
}

/// The same for a mis-set parameter: the mass, one seed, a 60 s section.
#[test]
fn one_seed_mis_set_mass_is_found_as_a_parameter() {
    let mut o = options("vb-one-mass", 7..8, (0.0, 60.0));
    o.hide = Hide::Parameters;
    o.effects = Some(vec!["mass".into()]);
    let (rows, sets) = sweep(&o).unwrap();
    println!("{}", table(&rows));
    let _ = std::fs::remove_dir_all(&o.dir);
    assert_eq!(sets.len(), 1);
    let s = &sets[0];
    assert_eq!((s.kind.as_str(), s.top.as_str()), ("parameter", "mass"));
    assert_eq!(s.verdict, "parameter");
    let truth = s.truth[0].1;
    assert!(
        (truth / 1130.0).max(1130.0 / truth) >= 1.08 - 1e-9,
        "the truth is mis-set by a factor of at least 1.08: {truth}"
    );
    assert_eq!(rows[0].found, 1);
    check(&rows);
}

/// A mis-calibrated speed sensor (outside every catalogue), one seed, a 60 s section: its
/// calibration is the top candidate with the verdict "parameter", both intervals covering, and
/// the clean twin "none".
#[test]
fn one_seed_speed_sensor_error_is_put_down_to_the_sensor() {
    let mut o = options("vb-one-sensor", 7..8, (0.0, 60.0));
    o.hide = Hide::Sensors;
    o.effects = Some(vec!["sensor(speed)".into()]);
    let (rows, sets) = sweep(&o).unwrap();
    println!("{}", table(&rows));
    let _ = std::fs::remove_dir_all(&o.dir);
    assert_eq!(sets.len(), 1);
    let s = &sets[0];
    assert_eq!(
        (s.top.as_str(), s.verdict.as_str()),
        ("sensor(speed)", "parameter")
    );
    assert_eq!(s.estimates.len(), 2, "gain and offset are both checked");
    assert!(
        s.affected.iter().any(|a| a.0 == "speed"),
        "the speed is off by more than its floor allows: {:?}",
        s.affected
    );
    let gain = s.truth[0].1;
    assert!(
        (gain.max(1.0 / gain) - 1.0) >= 0.02 - 1e-12,
        "the gain is off by 2-6 %: {gain}"
    );
    check(&rows);
}

/// Mis-calibrated sensors instead of missing effects (`Hide::Sensors`): each fitted signal's
/// sensor off in gain and offset in turn; expected that sensor's calibration on top with the
/// verdict "parameter" and every other criterion of the effect sweeps.
#[test]
#[ignore]
fn sweep_vehicle_body_sensor_errors_5_seeds() {
    let mut o = options("vb-sensor", 1300..1305, (0.0, 200.0));
    o.hide = Hide::Sensors;
    sweep_and_check(&sized(o));
}

#[test]
#[ignore]
fn sweep_vehicle_body_every_effect_10_seeds() {
    sweep_and_check(&sized(options("vb", 1000..1010, (0.0, 200.0))));
}

/// Mis-set parameters instead of missing effects: each parameter candidate of the
/// VehicleBody's diagnosis (mass, rolling coefficients, drag area, inertias) 8-30 % off in the
/// truth; expected are that parameter on top, the verdict "parameter" and every other
/// criterion of the effect sweeps (`HEVFMU_SWEEP_EFFECTS` picks parameters by name).
#[test]
#[ignore]
fn sweep_vehicle_body_every_parameter_5_seeds() {
    let mut o = options("vb-param", 1100..1105, (0.0, 200.0));
    o.hide = Hide::Parameters;
    sweep_and_check(&sized(o));
}

/// Two causes in each set (`Hide::Pairs`): a missing effect beside a mis-set parameter or a
/// second missing effect, on the hilly route. Expected on top of every criterion of the
/// single-cause sweeps: the other cause named as the second cause beside the top, and the
/// joint fit's intervals covering both truths. `HEVFMU_SWEEP_EFFECTS=a+b,c+d` picks the pairs
/// (each an effect or a parameter candidate); by default the four below.
#[test]
#[ignore]
fn sweep_vehicle_body_two_causes_3_seeds() {
    let mut o = options("vb-pairs", 1200..1203, (0.0, 200.0));
    o.hide = Hide::Pairs;
    o.effects = Some(
        [
            "driveline_losses+mass",
            "driveline_losses+driveline_compliance",
            "driveline_losses+tyre_slip",
            "driveline_compliance+drag_area",
        ]
        .map(String::from)
        .to_vec(),
    );
    let o = sized(o);
    let (rows, sets) = sweep(&o).unwrap();
    println!("{}", table(&rows));
    let _ = std::fs::remove_dir_all(&o.dir);
    let second = sets.iter().filter(|s| s.second_found == Some(true)).count();
    println!("second cause found in {second} of {} sets", sets.len());
    check(&rows);
    assert!(
        second as f64 >= 0.9 * sets.len() as f64,
        "second cause found in {second} of {} sets",
        sets.len()
    );
}

/// The replayed ParallelHev plant with a mis-set parameter (see
/// [`sweep_vehicle_body_every_parameter_5_seeds`]).
#[test]
#[ignore]
fn sweep_parallel_hev_replayed_plant_every_parameter_3_seeds() {
    let mut o = closed_loop_options(
        "phev-replay-param",
        2100..2103,
        "hev12_iw",
        &PHEV_SIGNALS,
        None,
    );
    o.replay = Some("plant".into());
    o.hide = Hide::Parameters;
    sweep_and_check(&o);
}

/// The options of a closed-loop sweep of `system` on the hilly route, measuring `signals` of
/// its plant; every effect of the catalogue, or `effects`.
fn closed_loop_options(
    tag: &str,
    seeds: std::ops::Range<u64>,
    system: &str,
    signals: &[&str],
    effects: Option<&[&str]>,
) -> SweepOptions {
    let mut o = options(tag, seeds, (0.0, 200.0));
    o.effects = effects.map(|e| e.iter().map(|x| x.to_string()).collect());
    let mut o = sized(o);
    o.system = Some(system_ssd(&o.dir, system));
    o.signals = signals.iter().map(|s| s.to_string()).collect();
    o.shared = vec![
        ("plant.grade_table".into(), GRADE_TABLE.into()),
        ("plant.effect_road_grade".into(), "true".into()),
    ];
    o
}

/// Sweep, print the table, clean up, check every criterion.
fn sweep_and_check(o: &SweepOptions) {
    let (rows, _) = sweep(o).unwrap();
    println!("{}", table(&rows));
    let _ = std::fs::remove_dir_all(&o.dir);
    check(&rows);
}

/// A closed-loop sweep (see [`closed_loop_options`]).
fn closed_loop_sweep(
    tag: &str,
    seeds: std::ops::Range<u64>,
    system: &str,
    signals: &[&str],
    effects: Option<&[&str]>,
) {
    sweep_and_check(&closed_loop_options(tag, seeds, system, signals, effects));
}

#[test]
#[ignore]
fn sweep_parallel_hev_closed_loop_every_effect_3_seeds() {
    closed_loop_sweep("phev", 2000..2003, "hev12_iw", &PHEV_SIGNALS, None);
}

/// The same closed-loop records, but for the ParallelHev FMU alone (`synth --replay plant`):
/// the PMS's commands logged as inputs and replayed, the plant diagnosed on its own, as an
/// engineer with a bus log of the commands would. No controller decides anything in the
/// replay, so an engine start or a gear shift cannot move.
#[test]
#[ignore]
fn sweep_parallel_hev_replayed_plant_every_effect_3_seeds() {
    let mut o = closed_loop_options("phev-replay", 2000..2003, "hev12_iw", &PHEV_SIGNALS, None);
    o.replay = Some("plant".into());
    sweep_and_check(&o);
}

/// Tyre slip moves the wheels against the car by a per cent or two under UDDS's accelerations:
/// through the driver and the PMS it hardly shows in the signals above, but the wheel-speed
/// (ABS) sensors see it. The catalogue's tyre_slip with both axles' wheel speeds measured too.
#[test]
#[ignore]
fn sweep_parallel_hev_tyre_slip_with_wheel_speeds_3_seeds() {
    closed_loop_sweep(
        "phev-slip",
        2000..2003,
        "hev12_iw",
        &[
            &PHEV_SIGNALS[..],
            &["plant.front_wheel_speed", "plant.rear_wheel_speed"],
        ]
        .concat(),
        Some(&["tyre_slip"]),
    );
}

/// The replayed plant's tyre slip with both axles' wheel speeds measured: without them the
/// slip of a per cent or two stays below the other signals' noise in the replay too.
#[test]
#[ignore]
fn sweep_parallel_hev_replayed_plant_tyre_slip_with_wheel_speeds_3_seeds() {
    let signals = [
        &PHEV_SIGNALS[..],
        &["plant.front_wheel_speed", "plant.rear_wheel_speed"],
    ]
    .concat();
    let mut o = closed_loop_options(
        "phev-replay-slip",
        2000..2003,
        "hev12_iw",
        &signals,
        Some(&["tyre_slip"]),
    );
    o.replay = Some("plant".into());
    sweep_and_check(&o);
}

/// What the PowerSplitBus closed-loop sets measure.
const BUS_SIGNALS: [&str; 6] = [
    "plant.vehicle_speed",
    "plant.acceleration",
    "plant.engine_speed",
    "plant.mg1_speed",
    "plant.battery_current",
    "plant.battery_voltage",
];

#[test]
#[ignore]
fn sweep_power_split_bus_closed_loop_every_effect_3_seeds() {
    closed_loop_sweep("bus", 3000..3003, "bus_tcrl", &BUS_SIGNALS, None);
}

/// The bus's tyre slip (a per cent or so under a city bus's accelerations) with the driven
/// wheels' speed measured too: through MG1 and the engine alone it hardly shows.
#[test]
#[ignore]
fn sweep_power_split_bus_tyre_slip_with_wheel_speed_3_seeds() {
    closed_loop_sweep(
        "bus-slip",
        3000..3003,
        "bus_tcrl",
        &[&BUS_SIGNALS[..], &["plant.wheel_speed"]].concat(),
        Some(&["tyre_slip"]),
    );
}
