//! `hevfmu bench`: the closed-loop UDDS of the hev12_iw system through the runner, and the same
//! system through an fmpy-scripted master, measured in one invocation.

use crate::runner::master::{Options, System};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

#[derive(Serialize)]
pub struct BenchReport {
    pub wall_s: f64,
    pub realtime_factor: f64,
    pub ns_per_internal_step: f64,
    pub runner_share: f64,
    /// The runner's own code alone, outside every FMU call (get and set as well as
    /// fmi2DoStep), from a second run that times each call; `runner_share` minus this is the
    /// time inside the FMUs' get and set functions.
    pub runner_own_share: f64,
    pub fmpy_wall_s: Option<f64>,
    pub speedup_vs_fmpy: Option<f64>,
    pub communication_steps: u64,
    pub plant_internal_steps: u64,
    pub simulated_s: f64,
}

const FMPY_MASTER: &str = r#"
import sys, time
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import read_ssv
ssp, stop, step = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
ps = read_ssv(ssp, resource="resources/parameters.ssv")
t0 = time.perf_counter()
simulate_ssp(ssp, stop_time=stop, step_size=step, parameter_set=ps)
print(time.perf_counter() - t0)
"#;

/// Run the benchmark. `python` runs the fmpy master (None skips it).
pub fn run(
    system: &Path,
    python: Option<&Path>,
    plant_internal_step_s: f64,
) -> Result<BenchReport, String> {
    let opts = Options {
        step_size: 0.01,
        progress: false,
        format_results: false,
        ..Options::default()
    };
    // Nothing is written (format_results is off); the sink only satisfies the signature.
    let mut sink = std::io::sink();
    // The wall time from a run that reads no clock inside its loop.
    let mut sys = System::load(system, &opts)?;
    let t0 = Instant::now();
    let stats = sys.run(&opts, &mut sink).map_err(|e| e.to_string())?;
    let wall = t0.elapsed().as_secs_f64();
    // The shares, each from a run of its own: the fmi2DoStep calls timed, then every get and
    // set call too. Reading the time-stamp counter around a call costs its run little where
    // it overlaps the call (40 alternations of these runs with the untimed one, 2026-12-25:
    // 0.7 ms more for the 410,700 timed steps, 3.7 ms for the 1.6 M timed calls, in runs of
    // 0.42 s), so the shares are taken as measured.
    let profiled = |profile_calls: bool| {
        let o = Options {
            profile: true,
            profile_calls,
            ..opts.clone()
        };
        System::load(system, &o)?
            .run(&o, &mut std::io::sink())
            .map_err(|e| e.to_string())
    };
    let share = profiled(false)?.runner_share();
    let own = profiled(true)?.runner_own_share();
    let simulated = stats.stop_time - sys.decl.start_time.unwrap_or(0.0);
    let internal = (simulated / plant_internal_step_s).round() as u64;
    let fmpy_wall = match python {
        None => None,
        Some(py) => {
            let out = std::process::Command::new(py)
                .args(["-c", FMPY_MASTER])
                .arg(system)
                .arg(format!("{simulated}"))
                .arg("0.01")
                .output()
                .map_err(|e| format!("cannot run {}: {e}", py.display()))?;
            if !out.status.success() {
                return Err(format!(
                    "the fmpy master failed: {}",
                    String::from_utf8_lossy(&out.stderr)
                ));
            }
            Some(
                String::from_utf8_lossy(&out.stdout)
                    .trim()
                    .lines()
                    .last()
                    .unwrap_or("")
                    .parse::<f64>()
                    .map_err(|_| "the fmpy master printed no time".to_string())?,
            )
        }
    };
    Ok(BenchReport {
        wall_s: wall,
        realtime_factor: simulated / wall,
        ns_per_internal_step: wall * 1e9 / internal.max(1) as f64,
        runner_share: share,
        runner_own_share: own,
        fmpy_wall_s: fmpy_wall,
        speedup_vs_fmpy: fmpy_wall.map(|f| f / wall),
        communication_steps: stats.steps,
        plant_internal_steps: internal,
        simulated_s: simulated,
    })
}
