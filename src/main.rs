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
    /// List the physical effects the plants can switch on (effect_<name> flags) with their
    /// parameters, units, ranges and start values: per model of this library, or those
    /// declared in an FMU's modelDescription.
    Effects {
        /// An FMU whose declared effects to list (default: every model of this library).
        #[arg(long)]
        fmu: Option<PathBuf>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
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
    /// Compare a model with measurements: metrics, J2951, failing windows (DIR/compare.json,
    /// DIR/report.html).
    Compare(CompareArgs),
    /// Make a measurement set with a hidden cause (an effect or a mis-set parameter): a built-in
    /// driver follows a cycle, sensors add lag, noise and quantisation; the truth goes to a
    /// separate JSON file.
    Synth(SynthArgs),
    /// Rank the candidate explanations of the model's error (missing effects, mis-set
    /// parameters) with fitted values, intervals and a held-out significance test
    /// (DIR/diagnosis.json, DIR/report.html); a top finding that leaves more than the noise
    /// is fitted again beside every other candidate (a second cause; if those pairs leave
    /// more, a lone FMU's pairs led by the next two findings are tried, and a pair that
    /// explains the record leads the ranking; a pair that still leaves more is warned of:
    /// apply it and diagnose again); --apply reruns with the top candidate, or with the pair.
    Diagnose(DiagnoseArgs),
}

/// Arguments of `hevfmu synth`.
#[derive(clap::Args)]
struct SynthArgs {
    /// The plant FMU (.fmu or an unpacked folder); needs inputs drive_torque, brake_torque.
    #[arg(long, required_unless_present = "system", conflicts_with = "system")]
    fmu: Option<PathBuf>,
    /// A closed-loop system (.ssp or .ssd) instead: its own driver follows its cycle; names
    /// (effects, --param, --set, --signals) are component.variable.
    #[arg(long)]
    system: Option<PathBuf>,
    /// Hidden effect: NAME or NAME=param:value,param:value (from the FMU's catalogue);
    /// repeat it to hide several effects at once.
    #[arg(long)]
    effect: Vec<String>,
    /// Drive cycle: udds, hwfet or a CSV file (time_s,speed_mps).
    #[arg(long, default_value = "udds")]
    cycle: String,
    /// Only this section of the cycle: FROM,TO [s].
    #[arg(long, value_name = "FROM,TO")]
    section: Option<String>,
    /// Sensor noise: default, none, a factor on the defaults, or signal=sigma[:quantum],...
    #[arg(long, default_value = "default")]
    noise: String,
    /// Seed of the noise and the parameter mismatches.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Measurement CSV to write.
    #[arg(long)]
    out: PathBuf,
    /// Truth JSON to write (never part of the CSV).
    #[arg(long)]
    truth: Option<PathBuf>,
    /// Mis-set parameter of the truth run: name=value (repeatable).
    #[arg(long = "param", value_name = "NAME=VALUE")]
    param: Vec<String>,
    /// Configuration shared by the truth and the nominal model: name=value (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
    /// Measured outputs (comma-separated).
    #[arg(long, default_value = "speed,acceleration,distance")]
    signals: String,
    /// Sample interval [s].
    #[arg(long, default_value_t = 0.1)]
    sample: f64,
    /// Largest relative mismatch of the other candidate parameters in the truth run.
    #[arg(long, default_value_t = hevfmu::analysis::synth::DEFAULT_MISMATCH)]
    mismatch: f64,
    /// With --system: a record for this component's FMU alone (its connected inputs as exact
    /// input columns, its outputs measured, its own names); the truth JSON says which --set
    /// to give `diagnose --fmu`. The system runs at --sample, so the commands are exact.
    #[arg(long, value_name = "COMPONENT", requires = "system")]
    replay: Option<String>,
    /// A mis-calibrated sensor, outside every catalogue: SIGNAL=gain:G,offset:B (either part
    /// may be left out) logs G x true + B before the lag and noise (repeatable).
    #[arg(long = "sensor-error", value_name = "SIGNAL=gain:G,offset:B")]
    sensor_error: Vec<String>,
}

/// Arguments of `hevfmu diagnose`.
#[derive(clap::Args)]
struct DiagnoseArgs {
    /// The model: a lone FMU (.fmu or an unpacked folder).
    #[arg(long, required_unless_present = "system", conflicts_with = "system")]
    fmu: Option<PathBuf>,
    /// The model: a closed-loop system (.ssp or .ssd); names are component.variable.
    #[arg(long)]
    system: Option<PathBuf>,
    /// Measurement CSV: time, then columns named after the model's variables.
    #[arg(long)]
    measurements: PathBuf,
    /// The model as configured: name=value (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
    /// Output folder for diagnosis.json, diagnosis_details.json and report.html.
    #[arg(long)]
    out: PathBuf,
    /// Rerun with the top candidate on and its fitted parameters; error before and after.
    #[arg(long)]
    apply: bool,
    /// Parallel workers (0 = all cores).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Only these candidates, comma-separated, named as in the ranking (default: all).
    #[arg(long, value_delimiter = ',')]
    candidates: Vec<String>,
    /// Take the other parameters as exact: fit no small mismatches inside each candidate's fit
    /// (by default each parameter candidate may be off by up to +-2 % in every fit).
    #[arg(long)]
    no_mismatches: bool,
    /// Leave the sensors out of the ranking: by default each fitted signal's sensor
    /// calibration (measured = gain x model + offset) is a candidate beside the catalogue.
    #[arg(long)]
    no_sensor_candidates: bool,
    /// Diagnose even when a compared column (or the time column) looks logged in another unit
    /// or with the other sign (by default that stops the diagnosis: see compare's unit_slips).
    #[arg(long)]
    ignore_unit_slips: bool,
    /// How residuals are weighed in the fits and tests: squares, or huber (squares within 3
    /// noise sigmas, linear beyond: a gear shift or engine start that a closed loop makes a
    /// few steps earlier or later than the vehicle does not steer the fit); auto = huber for
    /// --system, squares for --fmu.
    #[arg(long, value_enum, default_value_t = hevfmu::analysis::diagnose::LossChoice::Auto)]
    loss: hevfmu::analysis::diagnose::LossChoice,
    /// Leave out of the fits and tests the samples within SECONDS of a standstill (measured
    /// speed below 0.3 m/s): where a stop's instant moves with every resistive parameter, the
    /// fit of constant forces (driveline loss constant, rolling coefficients) can end short of
    /// the truth; without these samples it does not, at the price of wider intervals. auto =
    /// 1 s for a lone FMU whose measurements have a speed column, every sample for --system;
    /// off keeps every sample.
    #[arg(long, value_name = "auto|off|SECONDS", default_value_t = hevfmu::analysis::diagnose::StopExclusion::Auto)]
    exclude_stops: hevfmu::analysis::diagnose::StopExclusion,
    /// Compare or diagnose this component of the system alone, its connected inputs replayed
    /// from the record's `COMPONENT.x` columns (a log of the commands it received): the
    /// controllers' own decisions cannot blur the result. The component's record (and its FMU,
    /// out of an .ssp) go to OUT/replay/.
    #[arg(long, value_name = "COMPONENT", requires = "system")]
    replay: Option<String>,
    /// The system's communication step [s] (default: the record's time base, its median
    /// interval): the controllers count time in these steps, so a record whose intervals are
    /// uneven (a logger's jitter) or slower than the vehicle's controllers needs it.
    #[arg(long, requires = "system", conflicts_with = "replay")]
    step: Option<f64>,
    #[command(flatten)]
    timing: RecordTiming,
    /// No progress on stderr (by default a bar per stage on a terminal, a line per stage in a
    /// log: a diagnosis runs for minutes to an hour).
    #[arg(long)]
    quiet: bool,
}

fn pairs(items: &[String], what: &str) -> Result<Vec<(String, String)>, String> {
    items
        .iter()
        .map(|s| {
            s.split_once('=')
                .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
                .ok_or_else(|| format!("{what} {s}: expected name=value"))
        })
        .collect()
}

fn quiet_logger() {
    let _ = log::set_boxed_logger(Box::new(hevfmu::runner::fmu::StderrLogger {
        verbose: false,
    }));
    log::set_max_level(log::LevelFilter::Warn);
}

fn synth(a: SynthArgs) -> Result<(), String> {
    use hevfmu::analysis::synth::{synth, SynthOptions};
    quiet_logger();
    let section = match &a.section {
        None => None,
        Some(s) => {
            let v: Vec<f64> = s
                .split(',')
                .map(|x| x.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| format!("--section {s}: expected FROM,TO in seconds"))?;
            if v.len() != 2 {
                return Err(format!("--section {s}: expected FROM,TO in seconds"));
            }
            Some((v[0], v[1]))
        }
    };
    let o = SynthOptions {
        fmu: a.fmu.unwrap_or_default(),
        system: a.system,
        effects: a.effect,
        cycle: a.cycle,
        section,
        noise: a.noise,
        seed: a.seed,
        out: a.out.clone(),
        truth: a.truth.clone(),
        params: pairs(&a.param, "--param")?,
        sets: pairs(&a.set, "--set")?,
        signals: a.signals.split(',').map(|s| s.trim().to_string()).collect(),
        sample_s: a.sample,
        mismatch: a.mismatch,
        replay: a.replay,
        sensor_errors: a.sensor_error,
    };
    let r = synth(&o)?;
    if let Some(n) = &r.truth.replay {
        let sets: Vec<String> = n
            .sets
            .iter()
            .map(|(k, v)| format!("--set {k}={v}"))
            .collect();
        let with = if sets.is_empty() {
            " (no --set: the system sets none of its parameters)".to_string()
        } else {
            format!(" and {}", sets.join(" "))
        };
        println!(
            "the record is for {} alone: replay it with --fmu on its FMU ({} in the system){with}",
            n.component, n.fmu,
        );
    }
    println!(
        "wrote {} ({} samples, hidden cause: {}){}",
        a.out.display(),
        r.time.len(),
        r.truth.kind,
        a.truth
            .map(|p| format!("; truth in {}", p.display()))
            .unwrap_or_default()
    );
    if !r.visibility.is_empty() {
        let v: Vec<String> = r
            .visibility
            .iter()
            .map(|v| match v.max_change_sigma {
                Some(z) => format!("{} {z:.3} sigma", v.signal),
                None => format!(
                    "{} {:.3e} (its own unit: no noise sigma)",
                    v.signal, v.max_change
                ),
            })
            .collect();
        println!("largest change the hidden cause makes: {}", v.join(", "));
    }
    for w in &r.warnings {
        eprintln!("warning: {w}");
    }
    Ok(())
}

/// `--replay COMPONENT` of compare and diagnose: the component's record, FMU and sets (in
/// OUT/replay/), its warnings printed; `None` without `--replay`.
fn replayed(
    replay: &Option<String>,
    system: Option<&std::path::Path>,
    measurements: &std::path::Path,
    sets: &[(String, String)],
    out: &std::path::Path,
) -> Result<Option<hevfmu::analysis::lone::Prepared>, String> {
    let Some(comp) = replay else {
        return Ok(None);
    };
    let Some(sys) = system else {
        return Err(format!(
            "--replay {comp}: needs --system (the closed loop whose record logs {comp}'s inputs)"
        ));
    };
    let p = hevfmu::analysis::lone::prepare(sys, comp, measurements, sets, &out.join("replay"))?;
    for w in &p.warnings {
        eprintln!("hevfmu: warning: {w}");
    }
    Ok(Some(p))
}

fn diagnose(a: DiagnoseArgs) -> Result<(), String> {
    use hevfmu::analysis::diagnose::{diagnose, write_outputs, DiagnoseOptions};
    quiet_logger();
    let mut sets = pairs(&a.set, "--set")?;
    let (mut fmu, mut system, mut measurements) =
        (a.fmu.unwrap_or_default(), a.system, a.measurements);
    if let Some(p) = replayed(&a.replay, system.as_deref(), &measurements, &sets, &a.out)? {
        (fmu, system, measurements, sets) = (p.fmu, None, p.measurements, p.sets);
    }
    let o = DiagnoseOptions {
        fmu,
        system,
        measurements,
        sets,
        apply: a.apply,
        threads: a.threads,
        candidates: a.candidates,
        mismatches: !a.no_mismatches,
        sensors: !a.no_sensor_candidates,
        ignore_unit_slips: a.ignore_unit_slips,
        loss: a.loss,
        exclude_stops: a.exclude_stops,
        step: a.step,
        jacobi: a.timing.jacobi,
        time_shift_s: a.timing.time_shift,
        progress: !a.quiet,
        ..Default::default()
    };
    let out = diagnose(&o)?;
    write_outputs(&out, &a.out)?;
    for w in &out.warnings {
        eprintln!("hevfmu: warning: {w}");
    }
    let d = &out.diagnosis;
    println!("verdict: {}", d.verdict);
    if let Some(basis) = hevfmu::analysis::diagnose::verdict_basis(&out) {
        println!("  {basis}");
    }
    if let Some(basis) = hevfmu::analysis::diagnose::explained_basis(&out) {
        println!("  {basis}");
    }
    println!(
        "{:<4} {:<28} {:<10} {:>10} {:>10}  parameters",
        "#", "candidate", "kind", "explained", "p-value"
    );
    for (i, c) in d.ranking.iter().enumerate() {
        println!(
            "{:<4} {:<28} {:<10} {:>9.1}% {:>10.2e}  {}",
            i + 1,
            c.candidate,
            c.kind,
            100.0 * c.explained_fraction,
            c.p_value,
            hevfmu::analysis::diagnose::format_estimates(&c.parameters)
        );
    }
    if !d.indistinguishable_from_top.is_empty() {
        println!(
            "the held-out data cannot tell {} from: {}",
            d.ranking[0].candidate,
            d.indistinguishable_from_top.join(", ")
        );
    }
    if !d.aliases_of_top.is_empty() {
        println!(
            "{} acts only in combination with {} (the same response on every sample): their \
             order is arbitrary",
            d.aliases_of_top.join(", "),
            d.ranking[0].candidate
        );
    }
    if !d.not_acting.is_empty() {
        println!(
            "not ranked (they move no fitted signal of this record): {}",
            d.not_acting.join(", ")
        );
    }
    if let Some(sc) = &d.second_cause {
        println!("{}", hevfmu::analysis::diagnose::describe_second_cause(sc));
    }
    if let Some(ap) = &d.apply {
        println!("applied {}:", ap.candidate);
        if let Some(m) = &ap.mismatches_refined {
            println!("  {}", hevfmu::analysis::diagnose::describe_refinement(m));
        }
        for s in &ap.signals {
            let through_lag = match (s.sensor_lag_s, s.rmse_after_through_lag) {
                (Some(l), Some(r)) if l > 0.0 => {
                    format!("; {r:.5} through the fitted {l:.3} s sensor lag")
                }
                _ => String::new(),
            };
            println!(
                "  {:<24} RMSE {:.5} -> {:.5} ({:+.1} %{through_lag})",
                s.signal, s.rmse_before, s.rmse_after, -s.reduction_percent
            );
        }
    }
    println!(
        "results in {}/diagnosis.json and {}/report.html",
        a.out.display(),
        a.out.display()
    );
    Ok(())
}

/// How a record's run is timed, shared by `compare` and `diagnose`.
#[derive(clap::Args)]
struct RecordTiming {
    /// Step the system with the Jacobi master (every FMU on the previous exchange's values),
    /// as fmpy.ssp.simulate_ssp and `hevfmu simulate --jacobi` run it: for a record that such a
    /// master made. Default: Gauss-Seidel in connection order.
    #[arg(long, requires = "system", conflicts_with = "replay")]
    jacobi: bool,
    /// Seconds added to every time of the record (a logger's clock offset; 0.01 for a record
    /// that fmpy.ssp made at 10 ms, whose rows it labels with their step's start). The model
    /// starts at the record's first time, moved, in its initial state, where fmpy's first row
    /// holds the state after one step.
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 0.0,
        allow_negative_numbers = true,
        conflicts_with = "replay"
    )]
    time_shift: f64,
}

/// Arguments of `hevfmu compare`.
#[derive(clap::Args)]
struct CompareArgs {
    /// The model: a lone FMU (.fmu or an unpacked folder).
    #[arg(long, conflicts_with = "system", required_unless_present = "system")]
    fmu: Option<PathBuf>,
    /// The model: an SSP system (.ssp or .ssd).
    #[arg(long)]
    system: Option<PathBuf>,
    /// Measurement CSV: time, then columns named after the model's variables.
    #[arg(long)]
    measurements: PathBuf,
    /// Set a parameter: name=value (component.variable=value for a system; repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
    /// Communication step [s] (default: the measurement's time base).
    #[arg(long)]
    step: Option<f64>,
    #[command(flatten)]
    timing: RecordTiming,
    /// Output folder for compare.json, report.html and simulated.csv.
    #[arg(long)]
    out: PathBuf,
    /// Failing-window threshold in noise standard deviations.
    #[arg(long, default_value_t = 3.0)]
    k: f64,
    /// Shortest failing window [s].
    #[arg(long, default_value_t = 1.0)]
    min_duration: f64,
    /// Road-load coefficients F0,F1,F2 [N, N s/m, N s2/m2] for J2951 (default: from the plant).
    #[arg(long, value_name = "F0,F1,F2")]
    road_load: Option<String>,
    /// Test mass for J2951 [kg] (with --road-load).
    #[arg(long)]
    test_mass: Option<f64>,
    /// Compare even when the time column looks logged in ms, min or h (by default that is an
    /// error: the run would span the wrong length of time). Other unit slips are warnings.
    #[arg(long)]
    ignore_unit_slips: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Compare or diagnose this component of the system alone, its connected inputs replayed
    /// from the record's `COMPONENT.x` columns (a log of the commands it received): the
    /// controllers' own decisions cannot blur the result. The component's record (and its FMU,
    /// out of an .ssp) go to OUT/replay/.
    #[arg(long, value_name = "COMPONENT", requires = "system")]
    replay: Option<String>,
}

fn compare(a: CompareArgs) -> Result<(), String> {
    use hevfmu::analysis::compare::{self, CompareOptions, ModelSource};
    let _ = log::set_boxed_logger(Box::new(hevfmu::runner::fmu::StderrLogger {
        verbose: false,
    }));
    log::set_max_level(log::LevelFilter::Warn);
    let mut model = match (a.fmu, a.system) {
        (Some(f), None) => ModelSource::Fmu(f),
        (None, Some(s)) => ModelSource::System(s),
        _ => return Err("give exactly one of --fmu and --system".into()),
    };
    let mut sets = pairs(&a.set, "--set")?;
    let mut measurements = a.measurements;
    let system = match &model {
        ModelSource::System(sys) => Some(sys.as_path()),
        ModelSource::Fmu(_) => None,
    };
    if let Some(p) = replayed(&a.replay, system, &measurements, &sets, &a.out)? {
        (model, measurements, sets) = (ModelSource::Fmu(p.fmu), p.measurements, p.sets);
    }
    let road_load = match a.road_load {
        None => None,
        Some(text) => {
            let c: Vec<f64> = text
                .split(',')
                .map(|x| x.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| format!("--road-load {text}: expected three numbers F0,F1,F2"))?;
            if c.len() != 3 {
                return Err(format!(
                    "--road-load {text}: expected three numbers F0,F1,F2"
                ));
            }
            let mass = a
                .test_mass
                .ok_or("--road-load needs --test-mass (kg) for the inertia term")?;
            Some(hevfmu::analysis::metrics::RoadLoad {
                f0_n: c[0],
                f1_n_s_m: c[1],
                f2_n_s2_m2: c[2],
                mass_kg: mass,
                inertia_factor: 1.015,
            })
        }
    };
    let opts = CompareOptions {
        model,
        measurements,
        sets,
        step: a.step,
        jacobi: a.timing.jacobi,
        time_shift_s: a.timing.time_shift,
        progress: !a.quiet,
        windows: hevfmu::analysis::windows::WindowOptions {
            k: a.k,
            min_duration_s: a.min_duration,
            ..Default::default()
        },
        road_load,
        ignore_unit_slips: a.ignore_unit_slips,
    };
    let out = compare::compare(&opts)?;
    compare::write_outputs(&out, &a.out)?;
    for w in &out.report.warnings {
        eprintln!("hevfmu: warning: {w}");
    }
    println!(
        "{:<32} {:>10} {:>8} {:>10} {:>8} {:>7} {:>20}",
        "signal", "RMSE", "NRMSE", "bias", "R2", "windows", "affine map: RMSE"
    );
    for s in &out.report.signals {
        let m = &s.metrics;
        // What a sensor's scale or offset would leave (measured = gain x simulated + offset).
        let map = s.calibration.as_ref().map_or_else(
            || "-".to_string(),
            |c| format!("{:.4}x{:+.3}: {:.4}", c.gain, c.offset, c.rms_after),
        );
        // A measured signal without range (a force that stays zero) has no NRMSE or R2.
        let nrmse = m
            .nrmse
            .filter(|x| x.is_finite())
            .map_or_else(|| "-".to_string(), |x| format!("{:.2}%", 100.0 * x));
        let r2 =
            m.r2.filter(|x| x.is_finite())
                .map_or_else(|| "-".to_string(), |x| format!("{x:.4}"));
        println!(
            "{:<32} {:>10.4} {:>8} {:>10.4} {:>8} {:>7} {:>20}",
            s.name,
            m.rmse,
            nrmse,
            m.bias,
            r2,
            s.windows.len(),
            map
        );
    }
    println!(
        "results in {}/compare.json and {}/report.html",
        a.out.display(),
        a.out.display()
    );
    Ok(())
}

#[derive(Subcommand)]
enum StudyKind {
    /// Tables 3-4 of the power-split bus paper: jerk peaks with the original strategy and TCRL.
    BusJerk {
        /// Output folder.
        #[arg(long, default_value = "out/bus-jerk")]
        out: PathBuf,
        /// Where the packaged FMUs and dist/systems/*.ssp are.
        #[arg(long, default_value = "dist")]
        dist: PathBuf,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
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
        Command::Compare(a) => compare(a),
        Command::Synth(a) => synth(a),
        Command::Diagnose(a) => diagnose(a),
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
                format_results: true,
                ..hevfmu::runner::master::Options::default()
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
            StudyKind::BusJerk { out, dist, quiet } => {
                let r = hevfmu::studies::bus_jerk::run(&out, &dist, !quiet)?;
                hevfmu::studies::bus_jerk::print_table(&r);
                println!("results in {}", out.display());
                Ok(())
            }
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
                    "wall {:.3} s, real-time factor {:.0}, {:.0} ns per internal plant step, runner share {:.1} % outside fmi2DoStep ({:.1} % in the runner's own code, outside every FMU call)",
                    r.wall_s,
                    r.realtime_factor,
                    r.ns_per_internal_step,
                    100.0 * r.runner_share,
                    100.0 * r.runner_own_share
                );
                if let (Some(f), Some(x)) = (r.fmpy_wall_s, r.speedup_vs_fmpy) {
                    println!("fmpy master {f:.2} s: {x:.1}x slower");
                }
            }
            Ok(())
        }
        Command::Engine { which } => hevfmu::ann::engine_cmd::run(&which),
        Command::Effects { fmu, json } => hevfmu::effects::run(fmu.as_deref(), json),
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
    // Like every Unix filter, end quietly when the reader of stdout goes away
    // (`hevfmu compare ... | head`): Rust ignores SIGPIPE, so the next print would panic.
    #[cfg(unix)]
    // SAFETY: called once at start-up, before any thread exists; SIG_DFL is a valid handler.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hevfmu: error: {e}");
            ExitCode::FAILURE
        }
    }
}
