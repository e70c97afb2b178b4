//! `hevfmu engine generate|train|evaluate`: the engine-ANN workflow of the power-split bus with
//! shipped defaults (the generator's default data set, the shipped network), built on the
//! helpers of [`super::cli`].
//!
//! * `generate --out DATA.csv [--seed ...]`: the synthetic 8.5 L diesel data set (defaults: 6
//!   cycles x 10 parts at 50 Hz, seed 2024).
//! * `train [DATA.csv] --hidden 35 --out engine_ann.json [--sweep 5:50:5] [--json]`: trains on cycle
//!   1 parts 1-5 (all segments), evaluates on the other parts, writes the network, a
//!   predicted-vs-measured PNG of one held-out part next to it, and with `--sweep` the MSE/R vs
//!   hidden-neuron PNG.
//! * `evaluate [--ann FILE] [DATA.csv] [--json]`: per-cycle error of a network (default: the
//!   shipped `resources/engine_ann.json` of the PowerSplitBus FMU) on the held-out parts.
//!
//! Without a data argument the data set is regenerated in memory from the generator's defaults
//! (deterministic; about 120 000 samples), so nothing large has to be shipped.

use super::cli::{
    generate_command, load_dataset, load_model, parse_index_list, GenerateArgs, GenerateReport,
};
use super::dataset::Sample;
use super::train::{evaluate, sweep, train, EvalReport, SweepPoint, TrainOptions, TrainReport};
use crate::components::diesel_mve::{generate_dataset, DatasetSpec, DieselMve};
use crate::components::engine_ann::EngineAnn;
use crate::plot::{png, Panel, Series};
use clap::{Args, Subcommand};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The network shipped with the PowerSplitBus FMU.
pub const SHIPPED_ENGINE_ANN: &str = include_str!("../../data/engine_ann.json");

/// Training selection of the shipped network (and the default of `train`).
pub const TRAIN_CYCLE: u32 = 1;
/// See [`TRAIN_CYCLE`].
pub const TRAIN_PARTS: &str = "1-5";

#[derive(Subcommand, Clone, Debug)]
pub enum EngineCommand {
    /// Generate the synthetic bus-diesel data set (CSV).
    Generate(GenerateArgs),
    /// Train the 2-H-1 engine network (Levenberg-Marquardt) and evaluate it on held-out parts.
    Train(EngineTrainArgs),
    /// Evaluate a network per cycle on the held-out parts.
    Evaluate(EngineEvaluateArgs),
}

#[derive(Args, Clone, Debug)]
pub struct EngineTrainArgs {
    /// Data set CSV (default: the generator's default data set, regenerated in memory).
    pub data: Option<PathBuf>,
    /// Hidden neurons.
    #[arg(long, default_value_t = 35)]
    pub hidden: usize,
    /// Output network JSON.
    #[arg(long, default_value = "engine_ann.json")]
    pub out: PathBuf,
    /// Also sweep the hidden-neuron count, START:STOP:STEP (e.g. 5:50:5).
    #[arg(long)]
    pub sweep: Option<String>,
    /// Seed of division and initialisation.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Clone, Debug)]
pub struct EngineEvaluateArgs {
    /// Data set CSV (default: the generator's default data set, regenerated in memory).
    pub data: Option<PathBuf>,
    /// Network JSON (default: the shipped resources/engine_ann.json).
    #[arg(long)]
    pub ann: Option<PathBuf>,
    /// Leave out these parts, CYCLE:PARTS (default 1:1-5, the training parts; "none" keeps all).
    #[arg(long, default_value = "1:1-5")]
    pub exclude: String,
    /// PNG of predicted vs measured torque for one held-out part.
    #[arg(long, default_value = "engine_ann_evaluate.png")]
    pub plot: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Per-cycle entry of the JSON report.
#[derive(Clone, Debug, Serialize)]
pub struct CycleError {
    pub name: String,
    pub max_error_pct: f64,
}

/// `{"mse", "r", "cycles": [...]}` plus context.
#[derive(Clone, Debug, Serialize)]
pub struct EngineReport {
    /// Normalised-output MSE on the evaluated samples.
    pub mse: f64,
    /// Correlation coefficient on the evaluated samples.
    pub r: f64,
    /// Largest error per cycle, percent of the engine's peak torque (signed).
    pub cycles: Vec<CycleError>,
    /// Samples evaluated.
    pub samples: usize,
    /// Network file used.
    pub ann: String,
    /// Data source.
    pub data: String,
    /// PNG files written.
    pub plots: Vec<String>,
    /// Training outcome (train only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub training: Option<TrainReport>,
    /// Hidden-neuron sweep (train --sweep only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sweep: Option<Vec<SweepPoint>>,
}

/// Parses "START:STOP:STEP" (inclusive) or a plain index list ("5-40", "10,35").
pub fn parse_sweep(text: &str) -> Result<Vec<usize>, String> {
    let parts: Vec<&str> = text.split(':').collect();
    if parts.len() == 3 {
        let n = |s: &str| {
            s.trim()
                .parse::<usize>()
                .map_err(|_| format!("--sweep `{text}`: `{s}` is not a positive integer"))
        };
        let (a, b, c) = (n(parts[0])?, n(parts[1])?, n(parts[2])?);
        if a == 0 || c == 0 || a > b {
            return Err(format!(
                "--sweep `{text}`: need 1 <= START <= STOP and STEP >= 1"
            ));
        }
        return Ok((a..=b).step_by(c).collect());
    }
    Ok(parse_index_list(text)?
        .into_iter()
        .map(|h| h as usize)
        .filter(|h| *h > 0)
        .collect())
}

fn default_dataset() -> Result<Vec<Sample>, String> {
    generate_dataset(&DieselMve::bus_default()?, &DatasetSpec::default())
}

fn dataset(path: &Option<PathBuf>) -> Result<(Vec<Sample>, String), String> {
    match path {
        Some(p) => Ok((load_dataset(p)?, p.display().to_string())),
        None => Ok((
            default_dataset()?,
            "generator defaults (seed 2024, 6 cycles x 10 parts, 50 Hz)".into(),
        )),
    }
}

fn parse_exclude(text: &str) -> Result<Option<(u32, Vec<u32>)>, String> {
    if text.trim().eq_ignore_ascii_case("none") || text.trim().is_empty() {
        return Ok(None);
    }
    let (c, p) = text
        .split_once(':')
        .ok_or_else(|| format!("--exclude `{text}`: expected CYCLE:PARTS, e.g. 1:1-5"))?;
    let c: u32 = c
        .trim()
        .parse()
        .map_err(|_| format!("--exclude `{text}`: bad cycle `{c}`"))?;
    Ok(Some((c, parse_index_list(p)?)))
}

fn sibling(path: &Path, suffix: &str) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "engine_ann".into());
    path.with_file_name(format!("{stem}{suffix}"))
}

/// The held-out part plotted: the first (cycle, part) of `held` (cycle 2 part 1 by default).
fn plot_fit(ann: &EngineAnn, held: &[Sample], path: &Path) -> Result<(), String> {
    let Some(first) = held.first() else {
        return Ok(());
    };
    let (c, p) = (first.cycle, first.part);
    let part: Vec<&Sample> = held
        .iter()
        .filter(|s| s.cycle == c && s.part == p)
        .collect();
    let measured = part
        .iter()
        .map(|s| (s.time_s, s.engine_torque_n_m))
        .collect();
    let predicted = part
        .iter()
        .map(|s| {
            (
                s.time_s,
                ann.predict(s.engine_speed_rad_s, s.fuel_rate_kg_s),
            )
        })
        .collect();
    let title = format!("Engine torque, held-out cycle {c} part {p}");
    png(
        path,
        1000,
        420,
        "time [s]",
        &[Panel {
            title: &title,
            y_label: "torque [N m]",
            series: vec![
                Series {
                    label: "measured (generator)",
                    points: measured,
                },
                Series {
                    label: "ANN",
                    points: predicted,
                },
            ],
        }],
    )
}

fn plot_sweep(points: &[SweepPoint], path: &Path) -> Result<(), String> {
    let mse = points
        .iter()
        .map(|p| (p.hidden as f64, p.mse_train.log10()))
        .collect();
    let mse_val = points
        .iter()
        .map(|p| (p.hidden as f64, p.mse_val.log10()))
        .collect();
    let r = points
        .iter()
        .map(|p| (p.hidden as f64, p.r_train))
        .collect();
    png(
        path,
        900,
        320,
        "hidden neurons",
        &[
            Panel {
                title: "MSE (normalised output) vs hidden neurons",
                y_label: "log10 MSE",
                series: vec![
                    Series {
                        label: "training",
                        points: mse,
                    },
                    Series {
                        label: "validation",
                        points: mse_val,
                    },
                ],
            },
            Panel {
                title: "Correlation R (training) vs hidden neurons",
                y_label: "R",
                series: vec![Series {
                    label: "",
                    points: r,
                }],
            },
        ],
    )
}

fn report(
    ann: &EngineAnn,
    held: &[Sample],
    ann_name: String,
    data_name: String,
) -> Result<EngineReport, String> {
    let ev: EvalReport = evaluate(ann, held, DieselMve::bus_default()?.peak_torque_n_m())?;
    Ok(EngineReport {
        mse: ev.mse,
        r: ev.r,
        cycles: ev
            .per_cycle
            .iter()
            .map(|(c, s)| CycleError {
                name: format!("cycle {c}"),
                max_error_pct: s.max_error_pct,
            })
            .collect(),
        samples: ev.overall.samples,
        ann: ann_name,
        data: data_name,
        plots: Vec::new(),
        training: None,
        sweep: None,
    })
}

/// Runs `engine train`.
pub fn train_engine(args: &EngineTrainArgs) -> Result<EngineReport, String> {
    let (data, data_name) = dataset(&args.data)?;
    let parts = parse_index_list(TRAIN_PARTS)?;
    let is_train = |s: &Sample| s.cycle == TRAIN_CYCLE && parts.contains(&s.part);
    let training: Vec<Sample> = data.iter().filter(|s| is_train(s)).cloned().collect();
    let held: Vec<Sample> = data.iter().filter(|s| !is_train(s)).cloned().collect();
    if training.is_empty() || held.is_empty() {
        return Err(format!(
            "{data_name}: need samples in cycle {TRAIN_CYCLE} parts {TRAIN_PARTS} (training) and elsewhere (evaluation)"
        ));
    }
    let opts = TrainOptions {
        seed: args.seed,
        ..Default::default()
    };
    let (mut ann, mut training_rep) = train(&training, args.hidden, &opts)?;
    ann.training.data = Some(format!(
        "{data_name}: cycle {TRAIN_CYCLE} parts {TRAIN_PARTS}, segments start,normal,stop,off"
    ));
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    std::fs::write(&args.out, ann.to_json_string())
        .map_err(|e| format!("{}: {e}", args.out.display()))?;
    training_rep.mse_history.clear();
    let mut rep = report(&ann, &held, args.out.display().to_string(), data_name)?;
    let fit = sibling(&args.out, "_fit.png");
    plot_fit(&ann, &held, &fit)?;
    rep.plots.push(fit.display().to_string());
    if let Some(s) = &args.sweep {
        let points = sweep(&training, parse_sweep(s)?, &opts)?;
        let p = sibling(&args.out, "_sweep.png");
        plot_sweep(&points, &p)?;
        rep.plots.push(p.display().to_string());
        rep.sweep = Some(points);
    }
    rep.training = Some(training_rep);
    Ok(rep)
}

/// Runs `engine evaluate`.
pub fn evaluate_engine(args: &EngineEvaluateArgs) -> Result<EngineReport, String> {
    let (ann, ann_name) = match &args.ann {
        Some(p) => (load_model(p)?, p.display().to_string()),
        None => (
            EngineAnn::from_json_str(SHIPPED_ENGINE_ANN)?,
            "shipped resources/engine_ann.json".to_string(),
        ),
    };
    let (mut data, data_name) = dataset(&args.data)?;
    if let Some((c, parts)) = parse_exclude(&args.exclude)? {
        data.retain(|s| !(s.cycle == c && parts.contains(&s.part)));
    }
    let mut rep = report(&ann, &data, ann_name, data_name)?;
    plot_fit(&ann, &data, &args.plot)?;
    rep.plots.push(args.plot.display().to_string());
    Ok(rep)
}

fn print_report(rep: &EngineReport, json: bool) -> Result<(), String> {
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(rep).map_err(|e| e.to_string())?
        );
        return Ok(());
    }
    if let Some(t) = &rep.training {
        println!(
            "trained {} hidden neurons: {} epochs ({}), MSE train {:.3e}, R train {:.6}",
            t.hidden, t.epochs, t.stop_reason, t.mse_train, t.r_train
        );
    }
    println!(
        "{}: {} samples of {}: MSE {:.3e}, R {:.6}",
        rep.ann, rep.samples, rep.data, rep.mse, rep.r
    );
    for c in &rep.cycles {
        println!("  {:<10} max error {:+.2} %", c.name, c.max_error_pct);
    }
    if let Some(s) = &rep.sweep {
        println!("  hidden  mse_train   mse_val     r_train");
        for p in s {
            println!(
                "  {:>6}  {:.3e}  {:.3e}  {:.6}",
                p.hidden, p.mse_train, p.mse_val, p.r_train
            );
        }
    }
    for p in &rep.plots {
        println!("plot: {p}");
    }
    Ok(())
}

/// Entry point of `hevfmu engine ...`.
pub fn run(cmd: &EngineCommand) -> Result<(), String> {
    match cmd {
        EngineCommand::Generate(a) => {
            let r: GenerateReport = generate_command(a)?;
            println!("wrote {} ({} samples)", r.path, r.samples);
            Ok(())
        }
        EngineCommand::Train(a) => print_report(&train_engine(a)?, a.json),
        EngineCommand::Evaluate(a) => print_report(&evaluate_engine(a)?, a.json),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweep_ranges() {
        assert_eq!(parse_sweep("5:50:5").unwrap().len(), 10);
        assert_eq!(parse_sweep("5:12:5").unwrap(), vec![5, 10]);
        assert_eq!(parse_sweep("3-5").unwrap(), vec![3, 4, 5]);
        assert!(parse_sweep("0:5:1").is_err());
        assert!(parse_sweep("5:1:1").is_err());
        assert!(parse_exclude("none").unwrap().is_none());
        assert_eq!(parse_exclude("1:1-5").unwrap().unwrap().1.len(), 5);
    }

    #[test]
    fn shipped_network_is_valid_and_has_35_neurons() {
        let ann = EngineAnn::from_json_str(SHIPPED_ENGINE_ANN).unwrap();
        assert_eq!(ann.hidden(), 35);
    }
}
