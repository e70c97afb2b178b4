//! Tables 3 and 4 of the power-split bus paper: jerk peaks of the original strategy, their
//! dominant source and mode transition, and what TCRL leaves of them, on a city cycle.

use super::{decimate, Table};
use crate::plot::{png, Panel, Series};
use crate::runner::master::{Options, System};
use serde::Serialize;
use std::path::Path;

/// Jerk magnitude the paper's passengers notice.
pub const THRESHOLD_M_S3: f64 = 5.0;
/// Peaks closer than this are one event.
const MERGE_S: f64 = 0.5;

#[derive(Serialize)]
pub struct Peak {
    pub time_s: f64,
    pub jerk_before: f64,
    pub jerk_after: f64,
    pub reduction_pct: f64,
    /// The power source with the largest relative torque changing rate (eqs. 17-19) at the peak.
    pub source: String,
    /// Mode shortly before -> shortly after the peak.
    pub transition: String,
    pub max_relative_rate_rad_s3: f64,
}

#[derive(Serialize)]
pub struct Summary {
    pub cycle: String,
    pub threshold_m_s3: f64,
    pub peaks: Vec<Peak>,
    pub speed_rms_diff_mps: f64,
    pub max_abs_jerk_before: f64,
    pub max_abs_jerk_after: f64,
    pub peaks_after_above_threshold: usize,
    pub distance_before_m: f64,
    pub distance_after_m: f64,
    /// Battery state of charge at the start and at the end of each run: the strategy is
    /// charge-sustaining (`evte_soc_gain` of the controller), so the ends stay near the start.
    pub soc_start: f64,
    pub soc_end_before: f64,
    pub soc_end_after: f64,
    pub paper: PaperFigures,
}

#[derive(Serialize)]
pub struct PaperFigures {
    pub peaks_before_m_s3: [f64; 4],
    pub peaks_after_m_s3: [f64; 4],
    pub reductions_pct: [f64; 4],
    pub note: &'static str,
}

pub fn mode_name(m: i64) -> &'static str {
    match m {
        0 => "stop",
        1 => "EV",
        2 => "engine start",
        3 => "EVT-S",
        4 => "EVT-E",
        5 => "RB",
        6 => "engine stop",
        _ => "?",
    }
}

/// Local maxima of |j| above the threshold, one per event (merged within MERGE_S).
pub fn find_peaks(t: &[f64], j: &[f64], threshold: f64) -> Vec<usize> {
    let mut peaks: Vec<usize> = Vec::new();
    for k in 1..j.len().saturating_sub(1) {
        let a = j[k].abs();
        if a > threshold && a >= j[k - 1].abs() && a >= j[k + 1].abs() {
            match peaks.last_mut() {
                Some(last) if t[k] - t[*last] < MERGE_S => {
                    if a > j[*last].abs() {
                        *last = k;
                    }
                }
                _ => peaks.push(k),
            }
        }
    }
    peaks
}

fn value_at(t: &[f64], x: &[f64], time: f64) -> f64 {
    let k = t
        .partition_point(|&s| s < time)
        .min(x.len().saturating_sub(1));
    x[k]
}

fn run_system(ssp: &Path, csv: &Path, progress: bool) -> Result<Table, String> {
    let opts = Options {
        step_size: 0.01,
        record: [
            "plant.jerk",
            "plant.jerk_numeric",
            "plant.u1",
            "plant.u2",
            "plant.u3",
            "plant.engine_torque",
            "plant.mg1_torque",
            "plant.mg2_torque",
            "plant.distance",
            "plant.acceleration",
            "driver.cycle_speed",
            "ctl.mode",
            "ctl.tcrl_active",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect(),
        progress,
        ..Options::default()
    };
    let mut sys = System::load(ssp, &opts)?;
    let file =
        std::fs::File::create(csv).map_err(|e| format!("cannot create {}: {e}", csv.display()))?;
    let mut w = std::io::BufWriter::new(file);
    sys.run(&opts, &mut w)
        .map_err(|e| format!("{}: {e}", ssp.display()))?;
    drop(w);
    Table::read(csv)
}

pub fn run(out: &Path, dist: &Path, progress: bool) -> Result<Summary, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let before = run_system(
        &dist.join("systems/bus_original.ssp"),
        &out.join("bus_original.csv"),
        progress,
    )?;
    let after = run_system(
        &dist.join("systems/bus_tcrl.ssp"),
        &out.join("bus_tcrl.csv"),
        progress,
    )?;
    let tb = before.col("time")?;
    let jb = before.col("plant.jerk")?;
    let ta = after.col("time")?;
    let ja = after.col("plant.jerk")?;
    let mode = before.col("ctl.mode")?;
    let (u1, u2, u3) = (
        before.col("plant.u1")?,
        before.col("plant.u2")?,
        before.col("plant.u3")?,
    );
    let mut peaks = Vec::new();
    for k in find_peaks(tb, jb, THRESHOLD_M_S3) {
        let t = tb[k];
        // The same event in the TCRL run: the largest |jerk| within the merge window.
        let lo = ta.partition_point(|&s| s < t - MERGE_S);
        let hi = ta.partition_point(|&s| s <= t + MERGE_S).min(ja.len());
        let after_j =
            ja[lo..hi]
                .iter()
                .copied()
                .fold(0.0f64, |m, x| if x.abs() > m.abs() { x } else { m });
        let rates = [("MG1", u1[k]), ("MG2", u2[k]), ("engine", u3[k])];
        let (src, rate) = rates.iter().copied().fold(("none", 0.0f64), |best, r| {
            if r.1.abs() > best.1.abs() {
                r
            } else {
                best
            }
        });
        let m0 = value_at(tb, mode, t - 0.3) as i64;
        let m1 = value_at(tb, mode, t + 0.3) as i64;
        peaks.push(Peak {
            time_s: t,
            jerk_before: jb[k],
            jerk_after: after_j,
            reduction_pct: 100.0 * (1.0 - after_j.abs() / jb[k].abs()),
            source: src.to_string(),
            transition: format!("{} -> {}", mode_name(m0), mode_name(m1)),
            max_relative_rate_rad_s3: rate,
        });
    }
    let vb = before.col("plant.vehicle_speed")?;
    let va = after.col("plant.vehicle_speed")?;
    let n = vb.len().min(va.len());
    let rms = (vb[..n]
        .iter()
        .zip(&va[..n])
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        / n.max(1) as f64)
        .sqrt();
    let max_abs = |x: &[f64]| x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let summary = Summary {
        cycle: "udds_city: the stabilised phase of UDDS (its seconds 505-1369), 864 s".into(),
        threshold_m_s3: THRESHOLD_M_S3,
        peaks_after_above_threshold: find_peaks(ta, ja, THRESHOLD_M_S3).len(),
        peaks,
        speed_rms_diff_mps: rms,
        max_abs_jerk_before: max_abs(jb),
        max_abs_jerk_after: max_abs(ja),
        distance_before_m: before.last("plant.distance")?,
        distance_after_m: after.last("plant.distance")?,
        soc_start: before
            .col("plant.battery_soc")?
            .first()
            .copied()
            .unwrap_or(f64::NAN),
        soc_end_before: before.last("plant.battery_soc")?,
        soc_end_after: after.last("plant.battery_soc")?,
        paper: PaperFigures {
            peaks_before_m_s3: [6.851, -5.806, -5.133, 11.99],
            peaks_after_m_s3: [2.129, -2.365, -0.728, 2.133],
            reductions_pct: [68.92, 59.27, 85.82, 82.21],
            note: "Cycle 1 Part 4 of the paper's measured bus drives (not public); Tables 3 and 4",
        },
    };
    let cs = before.col("driver.cycle_speed")?;
    png(
        &out.join("jerk.png"),
        1200,
        260,
        "time [s]",
        &[
            Panel {
                title: "speed (paper Figure 14)",
                y_label: "m/s",
                series: vec![
                    Series {
                        label: "cycle",
                        points: decimate(tb, cs, 4000),
                    },
                    Series {
                        label: "original",
                        points: decimate(tb, vb, 4000),
                    },
                    Series {
                        label: "TCRL",
                        points: decimate(ta, va, 4000),
                    },
                ],
            },
            Panel {
                title: "jerk (paper Figures 11a and 13b)",
                y_label: "m/s3",
                series: vec![
                    Series {
                        label: "original",
                        points: decimate(tb, jb, 8000),
                    },
                    Series {
                        label: "TCRL",
                        points: decimate(ta, ja, 8000),
                    },
                ],
            },
            Panel {
                title: "relative torque changing rates, original (Figure 11b)",
                y_label: "rad/s3",
                series: vec![
                    Series {
                        label: "U1 MG1",
                        points: decimate(tb, u1, 4000),
                    },
                    Series {
                        label: "U2 MG2",
                        points: decimate(tb, u2, 4000),
                    },
                    Series {
                        label: "U3 engine",
                        points: decimate(tb, u3, 4000),
                    },
                ],
            },
            Panel {
                title: "controller mode (0 stop, 1 EV, 2 start, 3 EVT-S, 4 EVT-E, 5 RB, 6 stop)",
                y_label: "mode",
                series: vec![Series {
                    label: "original",
                    points: decimate(tb, mode, 4000),
                }],
            },
        ],
    )?;
    let json = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
    std::fs::write(out.join("summary.json"), json)
        .map_err(|e| format!("cannot write summary.json: {e}"))?;
    Ok(summary)
}

pub fn print_table(s: &Summary) {
    println!(
        "{:>9} {:>10} {:>10} {:>9}  {:<8} transition",
        "time s", "before", "after", "reduct %", "source"
    );
    for p in &s.peaks {
        println!(
            "{:>9.2} {:>10.2} {:>10.2} {:>9.1}  {:<8} {}",
            p.time_s, p.jerk_before, p.jerk_after, p.reduction_pct, p.source, p.transition
        );
    }
    println!(
        "{} peaks above {} m/s3 before, {} after; max |jerk| {:.1} -> {:.1} m/s3; RMS speed difference {:.3} m/s",
        s.peaks.len(),
        s.threshold_m_s3,
        s.peaks_after_above_threshold,
        s.max_abs_jerk_before,
        s.max_abs_jerk_after,
        s.speed_rms_diff_mps
    );
    println!(
        "battery SoC {:.3} at the start, {:.3} at the end without TCRL, {:.3} with it",
        s.soc_start, s.soc_end_before, s.soc_end_after
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn peaks_are_local_maxima_above_threshold_merged_per_event() {
        let t: Vec<f64> = (0..100).map(|k| k as f64 * 0.1).collect();
        let mut j = vec![0.0; 100];
        j[10] = 6.0;
        j[11] = 7.0; // same event as 10
        j[12] = 6.5;
        j[50] = -9.0;
        j[80] = 4.9; // below threshold
        let p = find_peaks(&t, &j, 5.0);
        assert_eq!(p, vec![11, 50]);
    }
}
