//! `synth --system` and `diagnose --system` on the closed-loop hybrid (driver, power
//! management and ParallelHev plant, `systems/hev12_iw`): a battery resistance the model lacks
//! is found in the plant component, its fitted ohmic resistance covers the truth, and `--apply`
//! cuts the battery-voltage error. Short section and a few candidates, so the debug build stays
//! fast; the sweep over every plant effect is in tests/diagnose_sweep.rs.

use hevfmu::analysis::diagnose::{diagnose, write_outputs, DiagnoseOptions};
use hevfmu::analysis::synth::{synth, SynthOptions};
mod common;
use common::system_ssd;

#[test]
fn closed_loop_battery_resistance_is_found_in_the_plant() {
    let dir = std::env::temp_dir().join(format!("hevfmu-diagnose-system-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let ssd = system_ssd(&dir, "hev12_iw");
    let nominal = vec![(
        "plant.effect_battery_resistance".to_string(),
        "false".to_string(),
    )];
    let csv = dir.join("m.csv");
    let truth_r0 = 0.0032;
    let s = synth(&SynthOptions {
        system: Some(ssd.clone()),
        effect: Some(format!(
            "plant.battery_resistance=battery_r0_cell:{truth_r0}"
        )),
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
    let r0 = &top.parameters["plant.battery_r0_cell"];
    assert!(
        r0.ci_low <= truth_r0 && truth_r0 <= r0.ci_high,
        "{truth_r0} not in [{}, {}] (fit {})",
        r0.ci_low,
        r0.ci_high,
        r0.value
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
