//! `compare` end to end on the VehicleBody FMU: a measurement made with 10 % more mass is flagged
//! (speed NRMSE well above zero, a failing window), one made with the nominal model is not.

use hevfmu::analysis::compare::{
    compare, load_fmu, simulate_fmu, write_outputs, CompareOptions, ModelSource,
};
use hevfmu::analysis::measurements::{Column, Measurements, Role};
mod common;
use common::vehicle_body_fmu;
use std::path::{Path, PathBuf};

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hevfmu-compare-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Accelerate, cruise, brake, accelerate again: 60 s at 10 Hz.
fn inputs() -> Measurements {
    let time: Vec<f64> = (0..=600).map(|i| i as f64 * 0.1).collect();
    let drive = time
        .iter()
        .map(|&t| match t {
            t if t < 20.0 => 900.0,
            t if t < 40.0 => 250.0,
            t if t < 48.0 => 0.0,
            _ => 700.0,
        })
        .collect();
    let brake = time
        .iter()
        .map(|&t| {
            if (40.0..48.0).contains(&t) {
                800.0
            } else {
                0.0
            }
        })
        .collect();
    Measurements {
        file: "inputs".into(),
        time,
        columns: vec![
            Column {
                name: "drive_torque".into(),
                role: Role::Input,
                values: drive,
                si_unit: None,
            },
            Column {
                name: "brake_torque".into(),
                role: Role::Input,
                values: brake,
                si_unit: None,
            },
        ],
        warnings: vec![],
    }
}

/// A measurement CSV from a run of `fmu` with `sets`; one gap in the speed, one unknown column.
fn measurement_csv(fmu: &Path, sets: &[(String, String)], path: &Path) {
    let m = inputs();
    let mut lf = load_fmu(fmu).unwrap();
    let sim = simulate_fmu(&mut lf.fmu, &m, sets, None, false).unwrap();
    let speed = sim.column("speed").unwrap();
    let distance = sim.column("distance").unwrap();
    let mut s = String::from("time,drive_torque,brake_torque,speed,distance,gps_altitude\n");
    for k in 0..m.time.len() {
        let v = if (30.0..30.35).contains(&m.time[k]) {
            String::new()
        } else {
            speed[k].to_string()
        };
        s.push_str(&format!(
            "{},{},{},{v},{},100\n",
            m.time[k], m.columns[0].values[k], m.columns[1].values[k], distance[k]
        ));
    }
    std::fs::write(path, s).unwrap();
}

fn options(fmu: &Path, csv: &Path) -> CompareOptions {
    CompareOptions {
        model: ModelSource::Fmu(fmu.to_path_buf()),
        measurements: csv.to_path_buf(),
        sets: vec![],
        step: None,
        jacobi: false,
        time_shift_s: 0.0,
        progress: false,
        windows: Default::default(),
        road_load: None,
        ignore_unit_slips: false,
    }
}

#[test]
fn heavier_vehicle_is_flagged_nominal_is_not() {
    let dir = tmp("mass");
    let fmu = vehicle_body_fmu(&dir);
    let heavy = dir.join("heavy.csv");
    measurement_csv(&fmu, &[("mass".into(), (1130.0 * 1.1).to_string())], &heavy);
    let nominal = dir.join("nominal.csv");
    measurement_csv(&fmu, &[], &nominal);

    let out = compare(&options(&fmu, &heavy)).unwrap();
    let r = &out.report;
    assert!(
        r.warnings.iter().any(|w| w.contains("gps_altitude")),
        "{:?}",
        r.warnings
    );
    assert_eq!(r.inputs, vec!["drive_torque", "brake_torque"]);
    let speed = r.signals.iter().find(|s| s.name == "speed").unwrap();
    let nrmse = speed.metrics.nrmse.unwrap();
    assert!(nrmse > 0.01, "speed NRMSE {nrmse}");
    // The model is lighter: it is faster than the measurement.
    assert!(speed.metrics.bias > 0.0);
    assert!(speed.metrics.n < 601, "the gap is excluded");
    assert!(!speed.windows.is_empty(), "no failing window on speed");
    let j = speed.j2951.as_ref().expect("J2951 for the speed");
    assert!(j.dr_percent.unwrap() > 1.0, "{j:?}");
    assert!(r.totals.is_empty() || r.totals.iter().all(|t| t.error_percent.is_some()));
    write_outputs(&out, &dir.join("heavy")).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("heavy/compare.json")).unwrap())
            .unwrap();
    assert!(
        !json["signals"][0]["windows"].as_array().unwrap().is_empty()
            || json["signals"].as_array().unwrap().len() > 1
    );
    let html = std::fs::read_to_string(dir.join("heavy/report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("J2951"));
    // The affine map of each signal, in the JSON and the table.
    let c = speed
        .calibration
        .as_ref()
        .expect("an affine map for the speed");
    assert!(c.rms_after <= c.rms_before && c.gain.is_finite());
    assert!(json["signals"][0]["calibration"]["gain"].is_number());
    assert!(
        html.contains("<th>affine map</th>") && html.contains(&format!("{:.4} &times;", c.gain))
    );
    assert!(
        !html.contains("src=\"http"),
        "the report must be self-contained"
    );

    assert!(
        !r.warnings
            .iter()
            .any(|w| w.contains("looks logged") || w.contains("sign flipped")),
        "a 10 % heavier vehicle is no unit slip: {:?}",
        r.warnings
    );

    let out = compare(&options(&fmu, &nominal)).unwrap();
    assert!(
        !out.report
            .warnings
            .iter()
            .any(|w| w.contains("looks logged")),
        "{:?}",
        out.report.warnings
    );
    for s in &out.report.signals {
        assert!(s.metrics.rmse < 1e-9, "{}: RMSE {}", s.name, s.metrics.rmse);
        assert!(s.windows.is_empty(), "{}: {:?}", s.name, s.windows);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn cli_names_file_line_and_column() {
    let dir = tmp("cli");
    let fmu = vehicle_body_fmu(&dir);
    let csv = dir.join("bad.csv");
    std::fs::write(&csv, "time,drive_torque,speed\n0,1,0\n0.1,abc,0\n").unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_hevfmu"))
        .args(["compare", "--quiet", "--fmu"])
        .arg(&fmu)
        .arg("--measurements")
        .arg(&csv)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.csv: line 3, column 2 (drive_torque): 'abc' is not a number"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn cli_replay_of_a_component_needs_a_system() {
    let dir = tmp("cli-replay");
    let fmu = vehicle_body_fmu(&dir);
    let csv = dir.join("m.csv");
    std::fs::write(&csv, "time,drive_torque,speed\n0,1,0\n0.1,1,0\n").unwrap();
    for verb in ["compare", "diagnose"] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_hevfmu"))
            .args([verb, "--replay", "plant", "--fmu"])
            .arg(&fmu)
            .arg("--measurements")
            .arg(&csv)
            .arg("--out")
            .arg(dir.join("out"))
            .output()
            .unwrap();
        assert!(!out.status.success(), "{verb}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("--replay plant: needs --system"),
            "{verb}: {err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A reader that goes away (`hevfmu effects | head -1`) ends the CLI quietly, as it does any
/// Unix filter, instead of a panic with a backtrace on the broken pipe.
#[cfg(unix)]
#[test]
fn cli_ends_quietly_when_its_reader_goes_away() {
    use std::os::unix::process::ExitStatusExt;
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_hevfmu"))
        .arg("effects")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        out.status.success() || out.status.signal() == Some(13),
        "{:?}",
        out.status
    );
}

/// A speed column logged in km/h and a distance in km, the rest of the record right: each is
/// named with the unit it looks logged in; the same record with the speed's sign flipped is
/// named as a sign convention; a replayed grade in degrees is named as leaving its range.
#[test]
fn a_column_in_another_unit_or_sign_is_named() {
    let dir = tmp("units");
    let fmu = vehicle_body_fmu(&dir);
    let nominal = dir.join("nominal.csv");
    measurement_csv(&fmu, &[], &nominal);
    let text = std::fs::read_to_string(&nominal).unwrap();
    let rewrite = |speed: f64, distance: f64| -> String {
        let mut lines = text.lines();
        let mut out = format!("{}\n", lines.next().unwrap());
        for l in lines {
            let c: Vec<&str> = l.split(',').collect();
            let scaled = |s: &str, f: f64| {
                s.parse::<f64>()
                    .map(|x| (f * x).to_string())
                    .unwrap_or_default()
            };
            out.push_str(&format!(
                "{},{},{},{},{},{}\n",
                c[0],
                c[1],
                c[2],
                scaled(c[3], speed),
                scaled(c[4], distance),
                c[5]
            ));
        }
        out
    };
    let km = dir.join("km.csv");
    std::fs::write(&km, rewrite(3.6, 1e-3)).unwrap();
    let w = compare(&options(&fmu, &km)).unwrap().report.warnings;
    assert!(
        w.iter()
            .any(|w| w.starts_with("speed:") && w.contains("looks logged in km/h")),
        "{w:?}"
    );
    assert!(
        w.iter()
            .any(|w| w.starts_with("distance:") && w.contains("looks logged in km,")),
        "{w:?}"
    );
    let flipped = dir.join("flipped.csv");
    std::fs::write(&flipped, rewrite(-1.0, 1.0)).unwrap();
    let w = compare(&options(&fmu, &flipped)).unwrap().report.warnings;
    assert!(
        w.iter()
            .any(|w| w.starts_with("speed:") && w.contains("sign flipped")),
        "{w:?}"
    );
    assert!(!w.iter().any(|w| w.starts_with("distance:")), "{w:?}");

    // A road grade logged in degrees leaves the input's range [-0.5, 0.5] rad; one in rad
    // does not.
    let with_grade = |grade: f64| -> String {
        let mut lines = text.lines();
        let mut out = format!("{},road_grade\n", lines.next().unwrap());
        for l in lines {
            let t: f64 = l.split(',').next().unwrap().parse().unwrap();
            out.push_str(&format!("{l},{}\n", if t >= 10.0 { grade } else { 0.0 }));
        }
        out
    };
    let deg = dir.join("deg.csv");
    std::fs::write(&deg, with_grade(2.0)).unwrap();
    let w = compare(&options(&fmu, &deg)).unwrap().report.warnings;
    assert!(
        w.iter().any(
            |w| w.contains("input column 'road_grade' leaves the variable's range")
                && w.contains("first at t = 10 s: 2")
                && w.contains("logged in deg")
        ),
        "{w:?}"
    );
    let rad = dir.join("rad.csv");
    std::fs::write(&rad, with_grade(0.035)).unwrap();
    let w = compare(&options(&fmu, &rad)).unwrap().report.warnings;
    assert!(
        !w.iter().any(|w| w.contains("leaves the variable's range")),
        "{w:?}"
    );
    assert!(!w.iter().any(|w| w.contains("time column")), "{w:?}");
    // This record's speed is the flat road's, so the grade acts on the vehicle as if it were
    // 57 times smaller: read in degrees, the column explains the record, and that is named
    // (with the other reading of a column that does not act as logged).
    assert!(
        w.iter().any(
            |w| w.contains("input column 'road_grade' looks logged in deg")
                && w.contains("does not act on the vehicle as logged")
        ),
        "{w:?}"
    );

    // Declared in the header, km/h is read and converted, not a slip; a unit the model does
    // not use and the reader cannot convert is refused, naming the column.
    let declared = |header_unit: &str| -> String {
        let mut out = text.replacen("speed,", &format!("speed [{header_unit}],"), 1);
        if header_unit == "km/h" {
            out = rewrite(3.6, 1.0).replacen("speed,", "speed [km/h],", 1);
        }
        out
    };
    let kmh = dir.join("declared_kmh.csv");
    std::fs::write(&kmh, declared("km/h")).unwrap();
    let r = compare(&options(&fmu, &kmh)).unwrap().report;
    assert!(r.unit_slips.is_empty(), "{:?}", r.unit_slips);
    assert!(
        r.warnings.iter().any(|w| w.contains("speed [km/h] to m/s")),
        "{:?}",
        r.warnings
    );
    let rpm = dir.join("declared_rpm.csv");
    std::fs::write(&rpm, declared("rpm")).unwrap();
    let e = compare(&options(&fmu, &rpm)).err().expect("refused");
    assert!(
        e.contains("declared_rpm.csv: column 'speed' declares the unit rpm")
            && e.contains("the model's speed is in m/s (the reader converts km/h, mph)"),
        "{e}"
    );

    // A drive torque in kN.m leaves the vehicle standing, and no scale of the model's speed
    // makes it drive: the rerun with the column read in kN.m does; so for a drive torque logged
    // with the other sign.
    let input_scaled = |col: usize, f: f64| -> String {
        let mut lines = text.lines();
        let mut out = format!("{}\n", lines.next().unwrap());
        for l in lines {
            let mut c: Vec<String> = l.split(',').map(String::from).collect();
            c[col] = (f * c[col].parse::<f64>().unwrap()).to_string();
            out.push_str(&c.join(","));
            out.push('\n');
        }
        out
    };
    let knm = dir.join("knm.csv");
    std::fs::write(&knm, input_scaled(1, 1e-3)).unwrap();
    let r = compare(&options(&fmu, &knm)).unwrap().report;
    assert!(
        r.unit_slips.iter().any(|w| w.contains(
            "input column 'drive_torque' looks logged in kN.m, not N.m: read so (x 1000)"
        )),
        "{:?}",
        r.unit_slips
    );
    let negative = dir.join("negative.csv");
    std::fs::write(&negative, input_scaled(1, -1.0)).unwrap();
    let r = compare(&options(&fmu, &negative)).unwrap().report;
    assert!(
        r.unit_slips.iter().any(|w| w
            .contains("input column 'drive_torque' looks logged with the other sign convention")),
        "{:?}",
        r.unit_slips
    );
    // The record as logged names no input.
    let r = compare(&options(&fmu, &nominal)).unwrap().report;
    assert!(r.unit_slips.is_empty(), "{:?}", r.unit_slips);

    // A time column in ms: the distance's rate of change against it is a thousandth of the
    // speed, and the run (a thousand times too long) is refused before it starts.
    let mut lines = text.lines();
    let mut ms = format!("{}\n", lines.next().unwrap());
    for l in lines {
        let (t, rest) = l.split_once(',').unwrap();
        ms.push_str(&format!("{},{rest}\n", 1000.0 * t.parse::<f64>().unwrap()));
    }
    let in_ms = dir.join("in_ms.csv");
    std::fs::write(&in_ms, ms).unwrap();
    let e = compare(&options(&fmu, &in_ms)).err().expect("refused");
    assert!(
        e.contains("in_ms.csv: the time column looks logged in ms")
            && e.contains("'distance'")
            && e.contains("--ignore-unit-slips"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_time_shift_moves_the_record_and_is_said() {
    let dir = tmp("shift");
    let fmu = vehicle_body_fmu(&dir);
    let nominal = dir.join("nominal.csv");
    measurement_csv(&fmu, &[], &nominal);
    let plain = compare(&options(&fmu, &nominal)).unwrap().report;
    let moved = compare(&CompareOptions {
        time_shift_s: 100.0,
        ..options(&fmu, &nominal)
    })
    .unwrap()
    .report;
    assert_eq!(plain.start_s, 0.0);
    assert_eq!(moved.start_s, 100.0);
    assert!((moved.stop_s - plain.stop_s - 100.0).abs() < 1e-9);
    assert!(
        moved
            .warnings
            .iter()
            .any(|w| w.contains("every time moved by +100 s (--time-shift)")),
        "{:?}",
        moved.warnings
    );
    // The model runs on the moved times with the same inputs: the same speed trace.
    let rmse = |r: &hevfmu::analysis::compare::CompareReport| {
        r.signals
            .iter()
            .find(|s| s.name == "speed")
            .unwrap()
            .metrics
            .rmse
    };
    assert!((rmse(&moved) - rmse(&plain)).abs() < 1e-9);
    let e = compare(&CompareOptions {
        time_shift_s: f64::NAN,
        ..options(&fmu, &nominal)
    })
    .err()
    .unwrap();
    assert!(e.contains("--time-shift NaN"), "{e}");
}

#[test]
fn jacobi_on_a_lone_fmu_is_said_to_be_ignored() {
    let dir = tmp("jacobi");
    let fmu = vehicle_body_fmu(&dir);
    let nominal = dir.join("nominal.csv");
    measurement_csv(&fmu, &[], &nominal);
    let r = compare(&CompareOptions {
        jacobi: true,
        ..options(&fmu, &nominal)
    })
    .unwrap()
    .report;
    assert!(
        r.warnings
            .iter()
            .any(|w| w.starts_with("--jacobi is ignored")),
        "{:?}",
        r.warnings
    );
    assert!(r.master.is_none());
    let _ = std::fs::remove_dir_all(&dir);
}
