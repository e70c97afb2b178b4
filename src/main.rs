//! `hevfmu`: packaging, co-simulation runner and analysis tools.

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "hevfmu",
    version,
    about = "Hybrid-electric vehicle FMUs: package, simulate, analyse"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Write dist/<Model>.fmu for every model (or the named ones) around a built shared library.
    Package {
        /// The release cdylib (target/release/libhevfmu.so).
        #[arg(long, default_value = "target/release/libhevfmu.so")]
        lib: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "dist")]
        out: PathBuf,
        /// Models to package (default: all).
        models: Vec<String>,
    },
    /// List the models of this library with their GUIDs and variable counts.
    Models,
    /// Closed-loop UDDS of hev12_iw: runner wall time, real-time factor, runner share, and the
    /// same system through an fmpy-scripted master, measured in one run.
    Bench {
        /// The system to run.
        #[arg(long, default_value = "dist/systems/hev12_iw.ssp")]
        system: PathBuf,
        /// Python with fmpy for the comparison master.
        #[arg(long, default_value = ".venv/bin/python")]
        python: PathBuf,
        /// Skip the fmpy master.
        #[arg(long)]
        no_fmpy: bool,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Engine ANN of the power-split bus: generate data, train, evaluate.
    Engine {
        #[command(subcommand)]
        which: hevfmu::ann::engine_cmd::EngineCommand,
    },
    /// Reproduce a paper's study (writes DIR/summary.json, CSV traces and PNG plots).
    Study {
        #[command(subcommand)]
        which: StudyKind,
    },
    /// Pack a system folder (SystemStructure.ssd + .ssv files) and its FMUs into an .ssp.
    PackSsp {
        /// Folder with SystemStructure.ssd.
        system: PathBuf,
        /// Where the component FMUs are (resources/X.fmu is taken from FMUS/X.fmu).
        #[arg(long, default_value = "dist")]
        fmus: PathBuf,
        /// Output .ssp file.
        #[arg(long)]
        out: PathBuf,
    },
    /// Co-simulate an SSP archive (or a bare .ssd with FMUs next to it), writing a results CSV.
    Simulate {
        /// SystemStructure: an .ssp archive or an .ssd file.
        system: PathBuf,
        /// Results CSV (written while the simulation runs).
        #[arg(long, short, default_value = "results.csv")]
        out: PathBuf,
        /// Communication step [s].
        #[arg(long, default_value_t = 0.01)]
        step: f64,
        /// Start time [s] (default: the SSD's DefaultExperiment, else 0).
        #[arg(long)]
        start: Option<f64>,
        /// Stop time [s] (default: the SSD's DefaultExperiment).
        #[arg(long)]
        stop: Option<f64>,
        /// Step all FMUs with the inputs of the previous exchange (as fmpy.ssp does).
        #[arg(long)]
        jacobi: bool,
        /// Override a parameter: component.variable=value (repeatable).
        #[arg(long = "set", value_name = "COMP.VAR=VALUE")]
        set: Vec<String>,
        /// Also record component.variable (repeatable).
        #[arg(long = "output", value_name = "COMP.VAR")]
        output: Vec<String>,
        /// Ask the FMUs for debug logging.
        #[arg(long)]
        verbose: bool,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
}

#[derive(Subcommand)]
enum StudyKind {
    /// Table 2 of the parallel-HEV paper: five vehicles on UDDS (NBR 6601).
    ParallelHev {
        /// Output folder.
        #[arg(long, default_value = "out/parallel-hev")]
        out: PathBuf,
        /// Where the packaged FMUs and dist/systems/*.ssp are.
        #[arg(long, default_value = "dist")]
        dist: PathBuf,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
}

fn simulate(
    system: PathBuf,
    out: PathBuf,
    opts: hevfmu::runner::master::Options,
) -> Result<(), String> {
    use hevfmu::runner::master::System;
    let mut sys = System::load(&system, &opts)?;
    let file =
        std::fs::File::create(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let mut w = std::io::BufWriter::new(file);
    match sys.run(&opts, &mut w) {
        Ok(stats) => {
            eprintln!(
                "simulated {} to t = {} s in {} steps; results in {}",
                system.display(),
                stats.stop_time,
                stats.steps,
                out.display()
            );
            Ok(())
        }
        Err(e) => {
            use std::io::Write;
            let _ = w.flush();
            Err(match e.last_time {
                Some(t) => format!("{e}; results up to t = {t} s are in {}", out.display()),
                None => e.message,
            })
        }
    }
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Simulate {
            system,
            out,
            step,
            start,
            stop,
            jacobi,
            set,
            output,
            verbose,
            quiet,
        } => {
            let _ = log::set_boxed_logger(Box::new(hevfmu::runner::fmu::StderrLogger { verbose }));
            log::set_max_level(log::LevelFilter::Trace);
            let mut overrides = Vec::new();
            for s in set {
                let (k, v) = s
                    .split_once('=')
                    .ok_or_else(|| format!("--set {s}: expected component.variable=value"))?;
                overrides.push((k.to_string(), v.to_string()));
            }
            let opts = hevfmu::runner::master::Options {
                start_time: start,
                stop_time: stop,
                step_size: step,
                algorithm: if jacobi {
                    hevfmu::runner::master::Algorithm::Jacobi
                } else {
                    hevfmu::runner::master::Algorithm::GaussSeidel
                },
                overrides,
                record: output,
                progress: !quiet,
                logging_on: verbose,
                profile: false,
            };
            simulate(system, out, opts)
        }
        Command::Package { lib, out, models } => {
            for p in hevfmu::packaging::package_all(&lib, &out, &models)? {
                println!("wrote {}", p.display());
            }
            Ok(())
        }
        Command::PackSsp { system, fmus, out } => {
            hevfmu::packaging::pack_ssp(&system, &fmus, &out)?;
            println!("wrote {}", out.display());
            Ok(())
        }
        Command::Study { which } => match which {
            StudyKind::ParallelHev { out, dist, quiet } => {
                let r = hevfmu::studies::parallel_hev::run(&out, &dist, !quiet)?;
                hevfmu::studies::parallel_hev::print_table(&r);
                println!("results in {}", out.display());
                Ok(())
            }
        },
        Command::Bench {
            system,
            python,
            no_fmpy,
            json,
        } => {
            if !no_fmpy {
                eprintln!("bench: running the fmpy-scripted master too; this takes a minute");
            }
            let r = hevfmu::bench::run(&system, (!no_fmpy).then_some(python.as_path()), 1e-3)?;
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&r).map_err(|e| e.to_string())?
                );
            } else {
                println!(
                    "wall {:.3} s, real-time factor {:.0}, {:.0} ns per internal plant step, runner share {:.1} %",
                    r.wall_s,
                    r.realtime_factor,
                    r.ns_per_internal_step,
                    100.0 * r.runner_share
                );
                if let (Some(f), Some(x)) = (r.fmpy_wall_s, r.speedup_vs_fmpy) {
                    println!("fmpy master {f:.2} s: {x:.1}x slower");
                }
            }
            Ok(())
        }
        Command::Engine { which } => hevfmu::ann::engine_cmd::run(&which),
        Command::Models => {
            for e in hevfmu::models::REGISTRY {
                let info = (e.info)();
                println!(
                    "{:<24} {} {} variables",
                    info.model_name,
                    info.guid,
                    info.variables.len()
                );
            }
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hevfmu: error: {e}");
            ExitCode::FAILURE
        }
    }
}
