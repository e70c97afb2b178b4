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
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Package { lib, out, models } => {
            for p in hevfmu::packaging::package_all(&lib, &out, &models)? {
                println!("wrote {}", p.display());
            }
            Ok(())
        }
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
