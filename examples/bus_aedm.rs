//! Reproduces the full-time ANN engine model experiment on synthetic bus data:
//! `cargo run --release --example bus_aedm [OUT_DIR]`.
//!
//! Generates 6 cycles x 10 parts, trains a 35-neuron full-time network and a normal-operation-only
//! network on cycle 1 parts 1-5, evaluates both on the 55 held-out parts, runs a hidden-neuron sweep
//! (the paper's Figure 7) and prints a JSON report. With OUT_DIR, the dataset CSV and both networks
//! are written there.

use hevfmu::ann::{evaluate, sweep, train, write_dataset_csv, Sample, Segment, TrainOptions};
use hevfmu::components::diesel_mve::{generate_dataset, DatasetSpec, DieselMve};
use std::time::Instant;

fn main() -> Result<(), String> {
    let out_dir = std::env::args().nth(1).map(std::path::PathBuf::from);
    let engine = DieselMve::bus_default()?;
    let t0 = Instant::now();
    let data = generate_dataset(&engine, &DatasetSpec::default())?;
    let gen_s = t0.elapsed().as_secs_f64();
    let is_train = |s: &Sample| s.cycle == 1 && s.part <= 5;
    let training: Vec<Sample> = data.iter().filter(|s| is_train(s)).cloned().collect();
    let normal: Vec<Sample> = training
        .iter()
        .filter(|s| s.segment == Segment::Normal)
        .cloned()
        .collect();
    let held: Vec<Sample> = data.iter().filter(|s| !is_train(s)).cloned().collect();
    let opts = TrainOptions::default();
    let t_ref = engine.peak_torque_n_m();

    let t1 = Instant::now();
    let (full, full_rep) = train(&training, 35, &opts)?;
    let full_s = t1.elapsed().as_secs_f64();
    let (normal_ann, normal_rep) = train(&normal, 35, &opts)?;
    let full_ev = evaluate(&full, &held, t_ref)?;
    let normal_ev = evaluate(&normal_ann, &held, t_ref)?;
    // The paper trains on Cycle 1 Part 1 alone; on these synthetic parts that is too little
    // coverage for a large net (the operating points are 1-D trajectories), report it anyway.
    let part1: Vec<Sample> = data
        .iter()
        .filter(|s| s.cycle == 1 && s.part == 1)
        .cloned()
        .collect();
    let not_part1: Vec<Sample> = data
        .iter()
        .filter(|s| !(s.cycle == 1 && s.part == 1))
        .cloned()
        .collect();
    let mut single_part = Vec::new();
    for h in [10, 35] {
        let (ann, rep) = train(&part1, h, &opts)?;
        let ev = evaluate(&ann, &not_part1, t_ref)?;
        single_part.push(serde_json::json!({
            "hidden": h,
            "r_train": rep.r_train,
            "mse_train": rep.mse_train,
            "held_out_max_error_pct": ev.overall.max_error_pct,
            "held_out_per_cycle_max_error_pct": ev.per_cycle.iter().map(|c| (c.0, c.1.max_error_pct)).collect::<Vec<_>>(),
        }));
    }
    let t2 = Instant::now();
    let fig7 = sweep(
        &training,
        [1, 2, 3, 5, 8, 10, 15, 20, 25, 30, 35, 40],
        &opts,
    )?;
    let sweep_s = t2.elapsed().as_secs_f64();

    if let Some(dir) = &out_dir {
        std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
        let w = |name: &str, text: String| {
            std::fs::write(dir.join(name), text).map_err(|e| e.to_string())
        };
        w("bus_engine_dataset.csv", write_dataset_csv(&data))?;
        w("aedm_full_time_35.json", full.to_json_string())?;
        w("aedm_normal_only_35.json", normal_ann.to_json_string())?;
    }
    let mut full_rep = full_rep;
    let mut normal_rep = normal_rep;
    full_rep.mse_history.clear();
    normal_rep.mse_history.clear();
    let report = serde_json::json!({
        "samples": data.len(),
        "samples_training_parts": training.len(),
        "generate_s": gen_s,
        "train_full_time_s": full_s,
        "sweep_s": sweep_s,
        "full_time": { "training": full_rep, "held_out": full_ev },
        "normal_only": { "training": normal_rep, "held_out": normal_ev },
        "sweep": fig7,
        "single_part_training": single_part,
    });
    println!(
        "{}",
        serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?
    );
    Ok(())
}
