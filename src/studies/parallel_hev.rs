//! Table 2 of the parallel-HEV paper: five vehicles on UDDS (= NBR 6601), co-simulated with the
//! Driver and ParallelHevPms controller FMUs.

use super::{decimate, Table};
use crate::plot::{png, Panel, Series};
use crate::runner::master::{Options, System};
use serde::Serialize;
use std::path::Path;

/// (vehicle, distance km, fuel ml, km/l, final SoC) as printed in the paper; the final SoC is
/// only shown in Figure 14, and the text says which runs end at the 40 % limit.
pub const PAPER: [(&str, f64, f64, f64, Option<f64>); 5] = [
    ("conventional", 11.69, 1001.0, 11.68, None),
    ("hev5_dif", 11.91, 579.0, 20.57, Some(0.40)),
    ("hev12_dif", 11.99, 775.5, 15.46, None),
    ("hev5_iw", 11.90, 525.6, 22.64, Some(0.40)),
    ("hev12_iw", 11.91, 472.4, 25.21, Some(0.40)),
];

#[derive(Serialize)]
pub struct VehicleResult {
    pub vehicle: String,
    pub distance_km: f64,
    pub fuel_ml: f64,
    pub km_per_l: f64,
    pub final_soc: f64,
    pub paper_distance_km: f64,
    pub paper_fuel_ml: f64,
    pub paper_km_per_l: f64,
    pub paper_final_soc: Option<f64>,
    pub fuel_difference_pct: f64,
    pub distance_difference_pct: f64,
    pub fuel_reduction_vs_conventional_pct: Option<f64>,
    pub paper_fuel_reduction_vs_conventional_pct: Option<f64>,
    pub ev_share_of_time: f64,
    pub speed_rms_error_m_s: f64,
}

pub fn run(out: &Path, dist: &Path, progress: bool) -> Result<Vec<VehicleResult>, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let mut results: Vec<VehicleResult> = Vec::new();
    let mut soc_series = Vec::new();
    for (vehicle, pd, pf, pk, psoc) in PAPER {
        let ssp = dist.join("systems").join(format!("{vehicle}.ssp"));
        let opts = Options {
            step_size: 0.01,
            record: [
                "pms.mode",
                "driver.cycle_speed",
                "plant.battery_soc",
                "plant.distance",
                "plant.fuel_used",
                "plant.engine_torque",
                "plant.motor1_torque",
                "plant.engine_speed",
            ]
            .iter()
            .map(|s| s.to_string())
            .collect(),
            progress,
            ..Options::default()
        };
        let mut sys = System::load(&ssp, &opts)?;
        let csv = out.join(format!("{vehicle}.csv"));
        let file = std::fs::File::create(&csv)
            .map_err(|e| format!("cannot create {}: {e}", csv.display()))?;
        let mut w = std::io::BufWriter::new(file);
        sys.run(&opts, &mut w)
            .map_err(|e| format!("{vehicle}: {e}"))?;
        drop(w);
        let t = Table::read(&csv)?;
        let distance_km = t.last("plant.distance")? / 1000.0;
        let fuel_ml = t.last("plant.fuel_used")?;
        let final_soc = t.last("plant.battery_soc")?;
        let time = t.col("time")?;
        let mode = t.col("pms.mode")?;
        let ev = mode.iter().filter(|&&m| m == 1.0).count() as f64 / mode.len().max(1) as f64;
        let v = t.col("plant.vehicle_speed")?;
        let vc = t.col("driver.cycle_speed")?;
        let rms = (v.iter().zip(vc).map(|(a, b)| (a - b).powi(2)).sum::<f64>()
            / v.len().max(1) as f64)
            .sqrt();
        let conventional_fuel = results.first().map(|r| r.fuel_ml);
        results.push(VehicleResult {
            vehicle: vehicle.to_string(),
            distance_km,
            fuel_ml,
            km_per_l: if fuel_ml > 0.0 {
                distance_km / (fuel_ml / 1000.0)
            } else {
                f64::INFINITY
            },
            final_soc,
            paper_distance_km: pd,
            paper_fuel_ml: pf,
            paper_km_per_l: pk,
            paper_final_soc: psoc,
            fuel_difference_pct: 100.0 * (fuel_ml - pf) / pf,
            distance_difference_pct: 100.0 * (distance_km - pd) / pd,
            fuel_reduction_vs_conventional_pct: conventional_fuel
                .map(|c| 100.0 * (1.0 - fuel_ml / c)),
            paper_fuel_reduction_vs_conventional_pct: (vehicle != "conventional")
                .then(|| 100.0 * (1.0 - pf / 1001.0)),
            ev_share_of_time: ev,
            speed_rms_error_m_s: rms,
        });
        // Drive-system activity like the paper's Figures 10-13.
        let et = t.col("plant.engine_torque")?;
        let mt = t.col("plant.motor1_torque")?;
        png(
            &out.join(format!("{vehicle}_activity.png")),
            1100,
            260,
            "time [s]",
            &[
                Panel {
                    title: &format!("{vehicle}: speed"),
                    y_label: "m/s",
                    series: vec![
                        Series {
                            label: "cycle",
                            points: decimate(time, vc, 3000),
                        },
                        Series {
                            label: "vehicle",
                            points: decimate(time, v, 3000),
                        },
                    ],
                },
                Panel {
                    title: "drive systems",
                    y_label: "N m",
                    series: vec![
                        Series {
                            label: "engine torque",
                            points: decimate(time, et, 3000),
                        },
                        Series {
                            label: "motor 1 torque",
                            points: decimate(time, mt, 3000),
                        },
                    ],
                },
                Panel {
                    title: "PMS mode (0 stop, 1 EV, 2 engine, 3 hybrid, 4 regen, 5 friction brake)",
                    y_label: "mode",
                    series: vec![Series {
                        label: "",
                        points: decimate(time, mode, 3000),
                    }],
                },
            ],
        )?;
        if vehicle != "conventional" {
            soc_series.push((vehicle, decimate(time, t.col("plant.battery_soc")?, 2000)));
        }
    }
    // Figure 14: SoC of the hybrids.
    png(
        &out.join("soc.png"),
        1100,
        420,
        "time [s]",
        &[Panel {
            title: "battery state of charge (paper Figure 14)",
            y_label: "SoC",
            series: soc_series
                .iter()
                .map(|(n, p)| Series {
                    label: n,
                    points: p.clone(),
                })
                .collect(),
        }],
    )?;
    let json = serde_json::to_string_pretty(&results).map_err(|e| e.to_string())?;
    std::fs::write(out.join("summary.json"), json)
        .map_err(|e| format!("cannot write summary.json: {e}"))?;
    Ok(results)
}

pub fn print_table(results: &[VehicleResult]) {
    println!(
        "{:<14} {:>9} {:>9} {:>9} {:>9} {:>8} {:>8} {:>7}",
        "vehicle", "dist km", "paper", "fuel ml", "paper", "km/l", "paper", "SoC"
    );
    for r in results {
        println!(
            "{:<14} {:>9.2} {:>9.2} {:>9.1} {:>9.1} {:>8.2} {:>8.2} {:>7.3}",
            r.vehicle,
            r.distance_km,
            r.paper_distance_km,
            r.fuel_ml,
            r.paper_fuel_ml,
            r.km_per_l,
            r.paper_km_per_l,
            r.final_soc
        );
    }
}
