//! Path-in, report-out helpers for the command-line front end (`hevfmu ann ...`). Each command
//! returns a serde-serialisable report; the binary decides how to print it.

use super::dataset::{read_dataset_csv, write_dataset_csv, Sample, Segment};
use super::train::{evaluate, sweep, train, EvalReport, SweepPoint, TrainOptions, TrainReport};
use crate::components::diesel_mve::{generate_dataset, DatasetSpec, DieselMve};
use crate::components::engine_ann::EngineAnn;
use clap::Args;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// `generate`: simulate the 8.5 L bus diesel over cycles x parts and write the dataset CSV.
#[derive(Args, Clone, Debug)]
pub struct GenerateArgs {
    /// Output CSV path.
    #[arg(long)]
    pub out: PathBuf,
    /// Master seed.
    #[arg(long, default_value_t = 2024)]
    pub seed: u64,
    /// Number of cycles.
    #[arg(long, default_value_t = 6)]
    pub cycles: u32,
    /// Parts per cycle.
    #[arg(long, default_value_t = 10)]
    pub parts: u32,
    /// Sample rate (10-100 Hz).
    #[arg(long, default_value_t = 50.0)]
    pub rate_hz: f64,
}

/// `train`: fit the full-time (or normal-only) ANN engine model on selected parts of a dataset.
#[derive(Args, Clone, Debug)]
pub struct TrainArgs {
    /// Dataset CSV.
    #[arg(long)]
    pub data: PathBuf,
    /// Output network JSON.
    #[arg(long)]
    pub out: PathBuf,
    /// Hidden neurons (the paper's choice: 35).
    #[arg(long, default_value_t = 35)]
    pub hidden: usize,
    /// Cycle to train on.
    #[arg(long, default_value_t = 1)]
    pub train_cycle: u32,
    /// Parts of that cycle to train on, e.g. "1-5" or "1,3,4".
    #[arg(long, default_value = "1-5")]
    pub train_parts: String,
    /// Segments to train on, comma separated (start,normal,stop,off); "normal" alone gives the
    /// conventional normal-operation model.
    #[arg(long, default_value = "start,normal,stop,off")]
    pub segments: String,
    /// Seed of division and initialisation.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Training-subset size cap.
    #[arg(long, default_value_t = 3000)]
    pub max_train_samples: usize,
    /// Also run a hidden-neuron sweep over this range (e.g. "5-40"), reported as Figure 7 data.
    #[arg(long)]
    pub sweep: Option<String>,
}

/// `evaluate`: per-cycle and per-segment error of a network on a dataset.
#[derive(Args, Clone, Debug)]
pub struct EvaluateArgs {
    /// Network JSON.
    #[arg(long)]
    pub model: PathBuf,
    /// Dataset CSV.
    #[arg(long)]
    pub data: PathBuf,
    /// Reference torque for percentages; default: the shipped map's peak full-load torque.
    #[arg(long)]
    pub reference_torque_n_m: Option<f64>,
    /// Leave out these parts (the training parts), as "CYCLE:PARTS", e.g. "1:1-5".
    #[arg(long)]
    pub exclude: Option<String>,
}

/// Report of `generate`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct GenerateReport {
    /// Written file.
    pub path: String,
    /// Rows written.
    pub samples: usize,
    /// Samples per segment (start, normal, stop, off).
    pub per_segment: Vec<(Segment, usize)>,
}

/// Report of `train`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TrainCommandReport {
    /// Written network.
    pub model_path: String,
    /// Training outcome.
    pub training: TrainReport,
    /// Hidden-neuron sweep, when requested.
    pub sweep: Option<Vec<SweepPoint>>,
}

/// Parses "1-5,7,9-10" into a sorted list of indices.
pub fn parse_index_list(text: &str) -> Result<Vec<u32>, String> {
    let mut out = Vec::new();
    for item in text.split(',').map(|s| s.trim()).filter(|s| !s.is_empty()) {
        let num = |s: &str| {
            s.trim()
                .parse::<u32>()
                .map_err(|_| format!("index list `{text}`: `{s}` is not a non-negative integer"))
        };
        match item.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (num(a)?, num(b)?);
                if a > b {
                    return Err(format!("index list `{text}`: range `{item}` is descending"));
                }
                out.extend(a..=b);
            }
            None => out.push(num(item)?),
        }
    }
    if out.is_empty() {
        return Err(format!("index list `{text}` is empty"));
    }
    out.sort_unstable();
    out.dedup();
    Ok(out)
}

fn parse_segments(text: &str) -> Result<Vec<Segment>, String> {
    text.split(',')
        .map(|s| s.trim())
        .filter(|s| !s.is_empty())
        .map(|s| {
            Segment::parse(s)
                .ok_or_else(|| format!("segment `{s}` is not one of start|normal|stop|off"))
        })
        .collect()
}

fn read_text(path: &Path) -> Result<String, String> {
    std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))
}

fn write_text(path: &Path, text: &str) -> Result<(), String> {
    std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Loads a dataset CSV, prefixing errors with the path.
pub fn load_dataset(path: &Path) -> Result<Vec<Sample>, String> {
    read_dataset_csv(&read_text(path)?).map_err(|e| format!("{}: {e}", path.display()))
}

/// Loads a network JSON, prefixing errors with the path.
pub fn load_model(path: &Path) -> Result<EngineAnn, String> {
    EngineAnn::from_json_str(&read_text(path)?).map_err(|e| format!("{}: {e}", path.display()))
}

/// Runs `generate`.
pub fn generate_command(args: &GenerateArgs) -> Result<GenerateReport, String> {
    let engine = DieselMve::bus_default()?;
    let spec = DatasetSpec {
        cycles: args.cycles,
        parts_per_cycle: args.parts,
        sample_rate_hz: args.rate_hz,
        seed: args.seed,
        ..Default::default()
    };
    let data = generate_dataset(&engine, &spec)?;
    write_text(&args.out, &write_dataset_csv(&data))?;
    let per_segment = [Segment::Start, Segment::Normal, Segment::Stop, Segment::Off]
        .iter()
        .map(|s| (*s, data.iter().filter(|x| x.segment == *s).count()))
        .collect();
    Ok(GenerateReport {
        path: args.out.display().to_string(),
        samples: data.len(),
        per_segment,
    })
}

/// Runs `train`.
pub fn train_command(args: &TrainArgs) -> Result<TrainCommandReport, String> {
    let data = load_dataset(&args.data)?;
    let parts = parse_index_list(&args.train_parts)?;
    let segs = parse_segments(&args.segments)?;
    let selected: Vec<Sample> = data
        .iter()
        .filter(|s| {
            s.cycle == args.train_cycle && parts.contains(&s.part) && segs.contains(&s.segment)
        })
        .cloned()
        .collect();
    if selected.is_empty() {
        return Err(format!(
            "{}: no samples in cycle {} parts {} with segments {}",
            args.data.display(),
            args.train_cycle,
            args.train_parts,
            args.segments
        ));
    }
    let opts = TrainOptions {
        seed: args.seed,
        max_train_samples: args.max_train_samples,
        ..Default::default()
    };
    let (mut ann, training) = train(&selected, args.hidden, &opts)?;
    ann.training.data = Some(format!(
        "{}: cycle {} parts {}, segments {}",
        args.data.display(),
        args.train_cycle,
        args.train_parts,
        args.segments
    ));
    write_text(&args.out, &ann.to_json_string())?;
    let sweep = match &args.sweep {
        Some(r) => Some(sweep(
            &selected,
            parse_index_list(r)?.into_iter().map(|h| h as usize),
            &opts,
        )?),
        None => None,
    };
    Ok(TrainCommandReport {
        model_path: args.out.display().to_string(),
        training,
        sweep,
    })
}

/// Runs `evaluate`.
pub fn evaluate_command(args: &EvaluateArgs) -> Result<EvalReport, String> {
    let ann = load_model(&args.model)?;
    let mut data = load_dataset(&args.data)?;
    if let Some(ex) = &args.exclude {
        let (c, p) = ex
            .split_once(':')
            .ok_or_else(|| format!("--exclude `{ex}`: expected CYCLE:PARTS, e.g. 1:1-5"))?;
        let c: u32 = c
            .trim()
            .parse()
            .map_err(|_| format!("--exclude `{ex}`: bad cycle `{c}`"))?;
        let parts = parse_index_list(p)?;
        data.retain(|s| !(s.cycle == c && parts.contains(&s.part)));
    }
    let t_ref = match args.reference_torque_n_m {
        Some(t) => t,
        None => DieselMve::bus_default()?.peak_torque_n_m(),
    };
    evaluate(&ann, &data, t_ref)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_lists() {
        assert_eq!(parse_index_list("1-3, 7,2").unwrap(), vec![1, 2, 3, 7]);
        assert!(parse_index_list("3-1").is_err());
        assert!(parse_index_list("a").unwrap_err().contains("`a`"));
        assert!(parse_index_list("").is_err());
    }

    #[test]
    fn generate_train_evaluate_round_trip() {
        let dir = std::env::temp_dir().join(format!("hevfmu-ann-cli-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let data = dir.join("d.csv");
        let model = dir.join("m.json");
        let g = generate_command(&GenerateArgs {
            out: data.clone(),
            seed: 5,
            cycles: 1,
            parts: 2,
            rate_hz: 20.0,
        })
        .unwrap();
        assert!(g.samples > 1000);
        let t = train_command(&TrainArgs {
            data: data.clone(),
            out: model.clone(),
            hidden: 6,
            train_cycle: 1,
            train_parts: "1".into(),
            segments: "start,normal,stop,off".into(),
            seed: 1,
            max_train_samples: 600,
            sweep: None,
        })
        .unwrap();
        assert!(t.training.r_train > 0.99, "{:?}", t.training);
        let ev = evaluate_command(&EvaluateArgs {
            model: model.clone(),
            data: data.clone(),
            reference_torque_n_m: None,
            exclude: Some("1:1".into()),
        })
        .unwrap();
        assert_eq!(ev.per_cycle.len(), 1);
        assert!(ev.overall.samples > 0 && ev.overall.samples < g.samples);
        let json = serde_json::to_string(&ev).unwrap();
        assert!(json.contains("per_cycle"));
        let err = evaluate_command(&EvaluateArgs {
            model: dir.join("missing.json"),
            data,
            reference_torque_n_m: None,
            exclude: None,
        })
        .unwrap_err();
        assert!(err.contains("missing.json"));
        std::fs::remove_dir_all(&dir).ok();
    }
}
