//! `hevfmu synth`: measurement sets with a known hidden cause, for testing `diagnose`.
//!
//! 1. The input table for the lone plant comes from a drive cycle: a simple built-in
//!    speed-tracking driver (feed-forward of the cycle's acceleration and the nominal road load,
//!    plus a proportional speed correction, [`DRIVER_GAIN_PER_S`]) computes the wheel drive and
//!    brake torque once per sample interval from the truth run's own speed, so the truth run
//!    follows the cycle. The torques are held over each interval and recorded as the input
//!    columns, so replaying them reproduces the truth run's inputs exactly.
//! 2. The truth model has the hidden cause: the effect switched on (`--effect NAME[=p:v,...]`,
//!    its other parameters at their start values; repeated, several effects at once) or
//!    mis-set parameters (`--param name=value`), or both,
//!    and every other candidate parameter (see [`super::diagnose::parameter_candidates`]) off
//!    its nominal value by a uniform relative mismatch of up to [`DEFAULT_MISMATCH`] (+-0.5 %).
//! 3. The sensors: a mis-calibration where `--sensor-error SIGNAL=gain:G,offset:B` asks for
//!    one (logged `G x true + B`; outside every catalogue), a first-order lag
//!    ([`SENSOR_LAG_S`], 50 ms) on each measured output, then white Gaussian noise (seeded per
//!    signal), then quantisation (see [`default_noise`]).
//! 4. The CSV holds time, the input columns and the measured outputs; the truth (cause,
//!    parameter values, mismatches, noise, seed) goes to a separate JSON file, never into the CSV.

use super::compare::load_fmu;
use super::stats::Rng;
use crate::components::drive_cycle::DriveCycle;
use crate::runner::fmu::{status_name, Fmu, VarType};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Proportional gain of the driver's speed correction [1/s].
pub const DRIVER_GAIN_PER_S: f64 = 1.5;
/// Time constant of the first-order sensor lag [s].
pub const SENSOR_LAG_S: f64 = 0.05;
/// Largest relative mismatch of the other candidate parameters in the truth model.
pub const DEFAULT_MISMATCH: f64 = 0.005;
/// Brake torque that holds the vehicle at rest while the cycle stands still [N m].
pub const HOLD_TORQUE_N_M: f64 = 600.0;

/// Sensor noise standard deviation and quantisation step of a measured signal.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Sensor {
    pub sigma: f64,
    pub quantum: f64,
}

impl Sensor {
    /// No noise and no quantisation: the value written as computed.
    pub const EXACT: Sensor = Sensor {
        sigma: 0.0,
        quantum: 0.0,
    };
}

/// Default sensors: speed 0.02 m/s (quantum 0.01 m/s), acceleration 0.03 m/s2 (0.005),
/// distance 0.05 m (0.01 m), jerk 0.3 m/s3 (0.01), wheel speeds 0.05 rad/s (0.01 rad/s, a
/// wheel-speed sensor's pulse counting), engine and motor speeds 1 rad/s (0.1), currents 0.5 A
/// (0.1 A), voltages 0.1 V (0.01 V), fuel rate 5e-6 kg/s (1e-6 kg/s); other signals none
/// (they are written exact, and [`exact_signals_warning`] says so).
pub fn default_noise(signal: &str) -> Sensor {
    let (sigma, quantum) = match signal.rsplit('.').next().unwrap_or(signal) {
        "speed" | "vehicle_speed" => (0.02, 0.01),
        "acceleration" => (0.03, 0.005),
        "distance" => (0.05, 0.01),
        "jerk" => (0.3, 0.01),
        "wheel_speed" | "front_wheel_speed" | "rear_wheel_speed" => (0.05, 0.01),
        // The bus's machines and ring gear, like the engine and the ParallelHev motors.
        "engine_speed" | "motor1_speed" | "motor2_speed" | "mg1_speed" | "mg2_speed"
        | "ring_speed" => (1.0, 0.1),
        "battery_current" | "motor1_current" | "motor2_current" => (0.5, 0.1),
        "battery_voltage" | "motor1_voltage" | "motor2_voltage" => (0.1, 0.01),
        "fuel_rate" => (5e-6, 1e-6),
        _ => (0.0, 0.0),
    };
    Sensor { sigma, quantum }
}

#[derive(Clone, Debug)]
pub struct SynthOptions {
    pub fmu: PathBuf,
    /// A closed-loop system instead of the lone plant (see [`synth_system`]).
    pub system: Option<PathBuf>,
    /// Hidden effects, each `NAME` or `NAME=p1:v1,p2:v2` (of the FMU's catalogue).
    pub effects: Vec<String>,
    /// `udds`, `hwfet` or a cycle CSV (`time_s,speed_mps`).
    pub cycle: String,
    /// Only this section of the cycle [s] (default: all of it).
    pub section: Option<(f64, f64)>,
    /// `default`, `none`, a factor on the defaults (`2`), or `speed=0.02,acceleration=0.05`.
    pub noise: String,
    pub seed: u64,
    pub out: PathBuf,
    pub truth: Option<PathBuf>,
    /// Mis-set parameters of the truth run: name=value.
    pub params: Vec<(String, String)>,
    /// The configuration shared by truth and nominal model (also pass it to diagnose as --set).
    pub sets: Vec<(String, String)>,
    /// Measured outputs (default speed, acceleration, distance).
    pub signals: Vec<String>,
    /// Sample interval [s].
    pub sample_s: f64,
    pub mismatch: f64,
    /// `synth --system` only: make the record for this component alone (see
    /// [`synth_system`], "Replay").
    pub replay: Option<String>,
    /// Mis-calibrated sensors, each `SIGNAL=gain:G,offset:B` (either part may be left out):
    /// the logger records `G x true + B` before its lag, noise and quantisation. A cause
    /// outside every catalogue, for checking that `diagnose` puts it down to the sensor.
    pub sensor_errors: Vec<String>,
}

impl Default for SynthOptions {
    fn default() -> Self {
        SynthOptions {
            fmu: PathBuf::from("dist/VehicleBody.fmu"),
            system: None,
            effects: vec![],
            cycle: "udds".into(),
            section: None,
            noise: "default".into(),
            seed: 1,
            out: PathBuf::from("measurements.csv"),
            truth: None,
            params: vec![],
            sets: vec![],
            signals: vec!["speed".into(), "acceleration".into(), "distance".into()],
            sample_s: 0.1,
            mismatch: DEFAULT_MISMATCH,
            replay: None,
            sensor_errors: vec![],
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct TruthEffect {
    pub name: String,
    pub flag: String,
    pub parameters: BTreeMap<String, f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Mismatch {
    pub nominal: f64,
    pub truth: f64,
}

/// The hidden cause a truth record names: a catalogue effect wins over mis-set parameters.
fn truth_kind(has_effect: bool, mis_set: &BTreeMap<String, f64>, has_sensor: bool) -> String {
    if has_effect {
        "effect"
    } else if !mis_set.is_empty() {
        "parameter"
    } else if has_sensor {
        "sensor"
    } else {
        "none"
    }
    .into()
}

/// What the truth run had: written to the truth JSON.
#[derive(Clone, Debug, Serialize)]
pub struct Truth {
    pub fmu: String,
    pub cycle: String,
    pub section_s: Option<(f64, f64)>,
    pub seed: u64,
    /// "effect" (one or more hidden effects, mis-set parameters or not), "parameter",
    /// "sensor" (mis-calibrated sensors only) or "none".
    pub kind: String,
    /// The hidden effects, in the order given.
    pub effects: Vec<TruthEffect>,
    /// Mis-set parameters: name -> truth value (the nominal model has the start value).
    pub parameters: BTreeMap<String, f64>,
    pub nominal: BTreeMap<String, f64>,
    pub mismatches: BTreeMap<String, Mismatch>,
    pub noise: BTreeMap<String, Sensor>,
    pub sensor_lag_s: f64,
    /// The logger filters each sample with `y += dt / (tau + dt) (x - y)`, a lag of
    /// `sensor_lag_s` discretised at `sample_s`. The same recursion is the exact first-order
    /// lag of this time constant, `dt / ln((tau + dt) / tau)` (91 ms for 50 ms at 0.1 s): what
    /// `diagnose`'s fitted sensor lags estimate.
    pub sensor_lag_equivalent_s: f64,
    pub sample_s: f64,
    pub sets: Vec<(String, String)>,
    /// With `replay`: the component, its FMU inside the system, and the configuration the
    /// system gives it (pass it to `compare`/`diagnose --fmu` as `--set`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub replay: Option<ReplayNote>,
    /// The mis-calibrated sensors (`sensor_errors`), by signal.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub sensor_errors: BTreeMap<String, SensorError>,
}

/// A mis-calibrated sensor: it logs `gain x true + offset` (offset in the signal's unit).
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct SensorError {
    pub gain: f64,
    pub offset: f64,
}

/// A sensor error on a discrete signal (a gear, a flag) makes no record a real logger writes:
/// such a signal is logged as the integer the bus carries, and diagnose offers no calibration
/// for it, so the set could only be misjudged.
fn refuse_discrete_sensor_errors(
    errors: &BTreeMap<String, SensorError>,
    signals: &[String],
    discrete: &[bool],
) -> Result<(), String> {
    for (s, &d) in signals.iter().zip(discrete) {
        if d && errors.contains_key(s) {
            return Err(format!(
                "--sensor-error {s}: '{s}' is a discrete signal (an integer or a flag); a \
                 sensor's gain and offset apply to continuous signals only"
            ));
        }
    }
    Ok(())
}

/// The sensor errors of `o`, checked: each names a measured signal once, with
/// finite numbers and a positive gain.
pub fn parse_sensor_errors(o: &SynthOptions) -> Result<BTreeMap<String, SensorError>, String> {
    let mut out = BTreeMap::new();
    for spec in &o.sensor_errors {
        let bad = |why: &str| format!("--sensor-error {spec}: {why}");
        let (signal, rest) = spec
            .split_once('=')
            .ok_or_else(|| bad("expected SIGNAL=gain:G,offset:B"))?;
        let signal = signal.trim();
        if !o.signals.iter().any(|s| s == signal) {
            return Err(bad(&format!(
                "'{signal}' is not a measured signal (--signals {})",
                o.signals.join(",")
            )));
        }
        let mut e = SensorError {
            gain: 1.0,
            offset: 0.0,
        };
        for part in rest.split(',').filter(|p| !p.trim().is_empty()) {
            let (k, v) = part
                .split_once(':')
                .ok_or_else(|| bad(&format!("'{part}': expected gain:G or offset:B")))?;
            let x: f64 = v
                .trim()
                .parse()
                .ok()
                .filter(|x: &f64| x.is_finite())
                .ok_or_else(|| bad(&format!("'{v}' is not a finite number")))?;
            match k.trim() {
                "gain" if x > 0.0 => e.gain = x,
                "gain" => return Err(bad("the gain must be positive")),
                "offset" => e.offset = x,
                other => return Err(bad(&format!("'{other}': expected gain or offset"))),
            }
        }
        if out.insert(signal.to_string(), e).is_some() {
            return Err(bad(&format!("'{signal}' is given twice")));
        }
    }
    Ok(out)
}

/// What a replay record was made for (see [`synth_system`], "Replay").
#[derive(Clone, Debug, Serialize)]
pub struct ReplayNote {
    pub component: String,
    pub fmu: String,
    pub sets: Vec<(String, String)>,
    pub inputs: Vec<String>,
}

/// The synthesised record (also written to `out`).
pub struct Synthesised {
    pub truth: Truth,
    pub time: Vec<f64>,
    pub inputs: Vec<(String, Vec<f64>)>,
    pub measured: Vec<(String, Vec<f64>)>,
    /// The truth run's outputs before the sensors.
    pub clean: Vec<(String, Vec<f64>)>,
    /// How far the hidden cause moves each measured signal: a run with everything but the
    /// cause (the same inputs, sets and small mismatches) against the truth run, before the
    /// sensors. Empty for a set without a hidden cause.
    pub visibility: Vec<Visibility>,
    /// What the user should know about the set (a cause that no signal shows).
    pub warnings: Vec<String>,
}

/// The largest change a hidden cause makes in one measured signal.
#[derive(Clone, Debug, PartialEq)]
pub struct Visibility {
    pub signal: String,
    /// max |truth - cause-free| over the samples, in the signal's unit.
    pub max_change: f64,
    /// The same in noise sigmas (None without noise on the signal).
    pub max_change_sigma: Option<f64>,
}

/// Below this many noise sigmas at every sample of every signal, a cause is out of reach: even
/// summed over ten thousand samples its squares stay under one noise variance.
pub const INVISIBLE_SIGMA: f64 = 0.01;

/// The visibility of the cause in each signal, and a warning when it shows in none.
fn visibility(
    signals: &[String],
    noise: &BTreeMap<String, Sensor>,
    truth: &[Vec<f64>],
    free: &[Vec<f64>],
) -> Vec<Visibility> {
    signals
        .iter()
        .zip(truth.iter().zip(free))
        .map(|(s, (a, b))| {
            let max_change = a
                .iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .filter(|d| !d.is_nan())
                .fold(0.0, f64::max);
            let sigma = noise.get(s).map(|n| n.sigma).unwrap_or(0.0);
            Visibility {
                signal: s.clone(),
                max_change,
                max_change_sigma: (sigma > 0.0).then(|| max_change / sigma),
            }
        })
        .collect()
}

/// A warning when the cause moves no signal beyond [`INVISIBLE_SIGMA`] (without noise: not at
/// all), naming what would make it visible.
fn invisible_warning(cause: &str, vis: &[Visibility], hints: &[String]) -> Option<String> {
    let hidden = |v: &Visibility| match v.max_change_sigma {
        Some(z) => z < INVISIBLE_SIGMA,
        None => v.max_change == 0.0,
    };
    if vis.is_empty() || !vis.iter().all(hidden) {
        return None;
    }
    let names: Vec<&str> = vis.iter().map(|v| v.signal.as_str()).collect();
    let how = if vis.iter().all(|v| v.max_change == 0.0) {
        "at all".to_string()
    } else {
        let largest: Vec<String> = vis
            .iter()
            .map(|v| match v.max_change_sigma {
                Some(z) => format!("{} {z:.4} sigma", v.signal),
                None => format!("{} {:.3e}", v.signal, v.max_change),
            })
            .collect();
        format!(
            "beyond {INVISIBLE_SIGMA} noise sigma (largest change: {})",
            largest.join(", ")
        )
    };
    let (verb, it) = if cause.starts_with("effects ") {
        ("change", "them")
    } else {
        ("changes", "it")
    };
    let mut w = format!(
        "the hidden {cause} {verb} none of the measured signals ({}) {how}: no diagnosis can \
         find {it} in this record",
        names.join(", ")
    );
    for h in hints {
        w.push_str("; ");
        w.push_str(h);
    }
    Some(w)
}

/// How the warnings name the hidden cause, and the hints for it when it is an effect. `md` is
/// the model (a system: the effect's component `comp`) and `sets` its configuration under its
/// own names.
fn cause_and_hints(
    e: &TruthEffect,
    comp: &str,
    md: Option<&crate::runner::fmu::ModelDescription>,
    sets: &[(String, String)],
    measured: &[String],
) -> (String, Vec<String>) {
    let bare = e.name.strip_prefix(&format!("{comp}.")).unwrap_or(&e.name);
    let acts_on = md
        .and_then(|md| md.effects.iter().find(|d| d.name == bare))
        .map(|d| d.signals.clone())
        .unwrap_or_default();
    let table = md.and_then(|md| super::diagnose::configured_text(md, sets, "grade_table"));
    (
        format!("effect {}", e.name),
        effect_hints(&e.name, table.as_deref(), &acts_on, measured),
    )
}

/// One name and the hints of every hidden effect (see [`cause_and_hints`]); none: a parameter
/// change.
fn combined_cause(parts: Vec<(String, Vec<String>)>) -> (String, Vec<String>) {
    if parts.len() < 2 {
        return parts
            .into_iter()
            .next()
            .unwrap_or_else(|| ("parameter change".to_string(), vec![]));
    }
    let names: Vec<&str> = parts
        .iter()
        .map(|(c, _)| c.strip_prefix("effect ").unwrap_or(c))
        .collect();
    let cause = format!("effects {} together", names.join(" and "));
    (cause, parts.into_iter().flat_map(|(_, h)| h).collect())
}

/// Hints for an invisible effect: a flat grade table for road_grade, and the signals the
/// catalogue says the effect acts on when none of them is measured.
fn effect_hints(
    effect: &str,
    grade_table: Option<&str>,
    acts_on: &[String],
    measured: &[String],
) -> Vec<String> {
    let mut hints = Vec::new();
    let bare = effect.rsplit('.').next().unwrap_or(effect);
    if bare == "road_grade" && grade_table.is_some_and(flat_table) {
        let key = match effect.rsplit_once('.') {
            Some((c, _)) => format!("{c}.grade_table"),
            None => "grade_table".to_string(),
        };
        hints.push(format!(
            "road_grade scales the grade_table, which is flat ({}): give the route with --set \
             {key}=d0:g0,d1:g1,... (distance in m, grade in rad)",
            grade_table.unwrap_or_default()
        ));
    }
    let bare_measured: Vec<&str> = measured
        .iter()
        .map(|m| m.rsplit('.').next().unwrap_or(m))
        .collect();
    if !acts_on.is_empty() && !acts_on.iter().any(|a| bare_measured.contains(&a.as_str())) {
        hints.push(format!(
            "the catalogue says it acts on {}: measure one of them with --signals",
            acts_on.join(", ")
        ));
    }
    hints
}

/// The warning for a hidden effect that the model already has on: only its parameters can
/// differ, which is a mis-set parameter, not a missing effect.
fn already_on_warning(effect: &str, flag: &str, params: &[String]) -> String {
    format!(
        "the effect {effect} is already on in the model as configured ({flag} is true): the \
         truth differs from the model only in its parameters ({}), so a diagnosis finds a \
         mis-set parameter, not a missing effect. To hide the effect, switch it off in both \
         with --set {flag}=false (the truth turns it on again)",
        params.join(", ")
    )
}

/// Whether a `distance:grade,...` table has no grade but zero (or does not parse).
fn flat_table(text: &str) -> bool {
    text.split(',').filter(|p| !p.trim().is_empty()).all(|p| {
        p.split_once(':')
            .and_then(|(_, g)| g.trim().parse::<f64>().ok())
            .is_none_or(|g| g == 0.0)
    })
}

fn cycle(spec: &str) -> Result<DriveCycle, String> {
    match spec {
        "udds" => DriveCycle::parse(include_str!("../../data/cycles/udds.csv"), "udds"),
        "hwfet" => DriveCycle::parse(include_str!("../../data/cycles/hwfet.csv"), "hwfet"),
        path => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| format!("--cycle {path}: cannot read: {e}"))?;
            DriveCycle::parse(&text, path)
        }
    }
}

/// The measured Real signals left exact because they have no default sensor (a factor on
/// none is none) and `--noise` neither names them nor is `none`: a diagnosis then weighs them
/// by their tiny residual scatter, and the record is cleaner than any sensor would give.
/// `is_real` tells Real signals from discrete ones (a gear, a flag), which are read exactly.
pub fn exact_signals_warning(
    spec: &str,
    noise: &BTreeMap<String, Sensor>,
    is_real: impl Fn(&str) -> bool,
) -> Option<String> {
    if spec.trim() == "none" {
        return None;
    }
    let named = |name: &str| {
        spec.split(',')
            .any(|item| item.split('=').next().is_some_and(|k| k.trim() == name))
    };
    let exact: Vec<&str> = noise
        .iter()
        .filter(|(name, s)| {
            **s == Sensor::EXACT
                && default_noise(name) == Sensor::EXACT
                && !named(name)
                && is_real(name)
        })
        .map(|(name, _)| name.as_str())
        .collect();
    if exact.is_empty() {
        return None;
    }
    Some(format!(
        "no sensor noise for {} (no default sensor for {}): written exact; give it one with \
         --noise {}=SIGMA[:QUANTUM] (the other signals keep their defaults)",
        exact.join(", "),
        if exact.len() == 1 { "it" } else { "them" },
        exact[0]
    ))
}

/// Parse `--noise`.
pub fn parse_noise(spec: &str, signals: &[String]) -> Result<BTreeMap<String, Sensor>, String> {
    let mut out: BTreeMap<String, Sensor> = signals
        .iter()
        .map(|s| (s.clone(), default_noise(s)))
        .collect();
    let spec = spec.trim();
    if spec.is_empty() || spec == "default" {
        return Ok(out);
    }
    if spec == "none" {
        for s in out.values_mut() {
            *s = Sensor::EXACT;
        }
        return Ok(out);
    }
    if let Ok(f) = spec.parse::<f64>() {
        if !(f >= 0.0 && f.is_finite()) {
            return Err(format!("--noise {spec}: a factor must be >= 0"));
        }
        for s in out.values_mut() {
            s.sigma *= f;
        }
        return Ok(out);
    }
    for item in spec.split(',') {
        let (k, v) = item.split_once('=').ok_or_else(|| {
            format!("--noise {spec}: expected signal=sigma[:quantum], got '{item}'")
        })?;
        let (sig, q) = match v.split_once(':') {
            Some((a, b)) => (a, Some(b)),
            None => (v, None),
        };
        let sigma: f64 = sig
            .trim()
            .parse()
            .map_err(|_| format!("--noise {item}: '{sig}' is not a number"))?;
        let e = out.get_mut(k.trim()).ok_or_else(|| {
            format!(
                "--noise {item}: '{k}' is not a measured signal ({})",
                signals.join(", ")
            )
        })?;
        e.sigma = sigma;
        if let Some(q) = q {
            e.quantum = q
                .trim()
                .parse()
                .map_err(|_| format!("--noise {item}: '{q}' is not a number"))?;
        }
    }
    Ok(out)
}

fn set_value(fmu: &mut Fmu, name: &str, text: &str) -> Result<(), String> {
    let v = fmu
        .md
        .var(name)
        .ok_or_else(|| format!("the FMU {} has no variable '{name}'", fmu.md.model_name))?
        .clone();
    let bad = || format!("{name}={text}: not a valid {:?}", v.ty);
    let r = match v.ty {
        VarType::Real => fmu.set_real(&[v.vr], &[text.parse().map_err(|_| bad())?]),
        VarType::Integer => fmu.set_integer(&[v.vr], &[text.parse().map_err(|_| bad())?]),
        VarType::Boolean => fmu.set_boolean(
            &[v.vr],
            &[match text {
                "true" | "1" => 1,
                "false" | "0" => 0,
                _ => return Err(bad()),
            }],
        ),
        VarType::String => fmu.set_string(v.vr, text),
    };
    r.map_err(|e| format!("setting {name}={text}: {}", status_name(e.status)))
}

/// Parse `NAME[=p1:v1,p2:v2]`.
pub fn parse_effect_spec(spec: &str) -> Result<(String, Vec<(String, String)>), String> {
    let (name, rest) = match spec.split_once('=') {
        Some((n, r)) => (n.trim(), Some(r)),
        None => (spec.trim(), None),
    };
    let mut ps = Vec::new();
    if let Some(r) = rest {
        for item in r.split(',').filter(|s| !s.trim().is_empty()) {
            let (k, v) = item.split_once(':').ok_or_else(|| {
                format!("--effect {spec}: expected parameter:value, got '{item}'")
            })?;
            ps.push((k.trim().to_string(), v.trim().to_string()));
        }
    }
    Ok((name.to_string(), ps))
}

/// Make the record; writes `o.out` (and `o.truth`).
pub fn synth(o: &SynthOptions) -> Result<Synthesised, String> {
    if o.system.is_some() {
        return synth_system(o);
    }
    if let Some(c) = &o.replay {
        return Err(format!(
            "--replay {c}: needs --system (the record of one component of a closed loop)"
        ));
    }
    let errors = parse_sensor_errors(o)?;
    let mut lf = load_fmu(&o.fmu)?;
    let fmu = &mut lf.fmu;
    let md = fmu.md.clone();
    let h = o.sample_s;
    if !(h > 0.0 && h.is_finite()) {
        return Err(format!("sample interval {h}: must be > 0"));
    }
    for need in ["drive_torque", "brake_torque"] {
        if md.var(need).is_none_or(|v| v.causality != "input") {
            return Err(format!(
                "the built-in driver of synth needs a plant with inputs drive_torque and \
                 brake_torque and an output speed; {} has no input {need}. A plant driven by \
                 controller FMUs is synthesised in its closed loop: synth --system \
                 dist/systems/<name>.ssp --effect plant.<effect>[=param:value,...], and \
                 with --replay plant the record is for {} alone (the controllers' commands \
                 logged as its input columns, for diagnose --fmu; see hevfmu synth --help)",
                md.model_name, md.model_name
            ));
        }
    }
    let speed_vr = md
        .var("speed")
        .ok_or_else(|| format!("{} has no output speed", md.model_name))?
        .vr;
    for s in &o.signals {
        match md.var(s) {
            None => {
                return Err(format!(
                    "--signal {s}: {} has no such variable",
                    md.model_name
                ))
            }
            Some(v) if v.ty != VarType::Real => {
                return Err(format!(
                    "--signal {s}: a {:?} variable; a lone FMU's measured signals are Reals",
                    v.ty
                ))
            }
            Some(_) => {}
        }
    }
    let discrete: Vec<bool> = o
        .signals
        .iter()
        .map(|s| md.var(s).is_some_and(is_discrete))
        .collect();
    refuse_discrete_sensor_errors(&errors, &o.signals, &discrete)?;
    let cyc = cycle(&o.cycle)?;
    let (t0, t1) = o
        .section
        .unwrap_or((cyc.start_s(), cyc.start_s() + cyc.duration_s()));
    if t1 <= t0 + h {
        return Err(format!("cycle section {t0} s .. {t1} s is too short"));
    }
    let n = ((t1 - t0) / h + 1e-9).floor() as usize + 1;
    let time: Vec<f64> = (0..n)
        .map(|k| ((t0 + k as f64 * h) * 1e9).round() / 1e9)
        .collect();
    let tn = time[n - 1];
    let noise = parse_noise(&o.noise, &o.signals)?;
    // Nominal values as the model is configured (start values, then the shared sets).
    let nominal_of = |name: &str| -> Option<f64> {
        if let Some((_, v)) = o.sets.iter().rev().find(|(k, _)| k == name) {
            return v.parse().ok();
        }
        md.var(name)?.start.as_ref()?.parse().ok()
    };
    // The hidden cause.
    let mut truth_sets: Vec<(String, String)> = Vec::new();
    let mut effects: Vec<TruthEffect> = Vec::new();
    let mut exclude: Vec<String> = Vec::new();
    let mut already_on = Vec::new();
    for spec in &o.effects {
        let (name, ps) = parse_effect_spec(spec)?;
        let e = md.effects.iter().find(|e| e.name == name).ok_or_else(|| {
            let known: Vec<&str> = md.effects.iter().map(|e| e.name.as_str()).collect();
            format!(
                "--effect {name}: {} declares no such effect (it has: {}); a mis-set parameter \
                 is made with --param name=value",
                md.model_name,
                if known.is_empty() {
                    "none".to_string()
                } else {
                    known.join(", ")
                }
            )
        })?;
        if effects.iter().any(|x| x.name == e.name) {
            return Err(format!("--effect {name}: given twice"));
        }
        already_on.extend(
            super::diagnose::is_on(&md, &o.sets, &e.flag)
                .then(|| already_on_warning(&e.name, &e.flag, &e.parameters)),
        );
        truth_sets.push((e.flag.clone(), "true".into()));
        let mut params = BTreeMap::new();
        for (k, v) in &ps {
            if !e.parameters.contains(k) {
                return Err(format!(
                    "--effect {spec}: '{k}' is not a parameter of {name} ({})",
                    e.parameters.join(", ")
                ));
            }
            truth_sets.push((k.clone(), v.clone()));
        }
        for p in &e.parameters {
            let v = ps
                .iter()
                .find(|(k, _)| k == p)
                .and_then(|(_, v)| v.parse().ok())
                .or_else(|| nominal_of(p))
                .unwrap_or(f64::NAN);
            params.insert(p.clone(), v);
            exclude.push(p.clone());
        }
        effects.push(TruthEffect {
            name: e.name.clone(),
            flag: e.flag.clone(),
            parameters: params,
        });
    }
    let mut mis = BTreeMap::new();
    let mut nominal = BTreeMap::new();
    for (k, v) in &o.params {
        let x: f64 = v
            .parse()
            .map_err(|_| format!("--param {k}={v}: not a number"))?;
        if md.var(k).is_none() {
            return Err(format!(
                "--param {k}: {} has no such parameter",
                md.model_name
            ));
        }
        mis.insert(k.clone(), x);
        if let Some(n0) = nominal_of(k) {
            nominal.insert(k.clone(), n0);
        }
        exclude.push(k.clone());
        truth_sets.push((k.clone(), v.clone()));
    }
    // Small mismatches of the other candidate parameters.
    let mut mismatches = BTreeMap::new();
    for c in super::diagnose::parameter_candidates(&md, &o.sets) {
        let u = mismatch_draw(o.seed, &c.name);
        if exclude.contains(&c.name) || o.mismatch <= 0.0 {
            continue;
        }
        let x = c.nominal * (1.0 + o.mismatch * u);
        truth_sets.push((c.name.clone(), format!("{x}")));
        mismatches.insert(
            c.name.clone(),
            Mismatch {
                nominal: c.nominal,
                truth: x,
            },
        );
    }
    // Driver model: nominal road load.
    let p = |n: &str, d: f64| nominal_of(n).unwrap_or(d);
    let mass = p("mass", 1130.0);
    let r = p("wheel_radius", 0.3);
    let m_eq = mass + p("rotating_inertia", 0.0) / (r * r);
    let g = p("gravity", 9.81);
    let f0 = p("rolling_f0", 0.01);
    let f1 = p("rolling_f1", 0.0);
    let rho_cda = p("air_density", 1.2) * p("drag_area", 0.6);
    let torque = |v: f64, v_now: f64, v_next: f64| -> (f64, f64) {
        if v_now < 0.01 && v_next < 0.01 && v < 0.5 {
            return (0.0, HOLD_TORQUE_N_M);
        }
        let a = (v_next - v_now) / h + DRIVER_GAIN_PER_S * (v_now - v);
        let vp = v.max(0.0);
        let road = f0 * (1.0 + f1 * vp) * mass * g + 0.5 * rho_cda * vp * vp;
        let f = m_eq * a + if v > 0.05 || a > 0.0 { road } else { 0.0 };
        if f >= 0.0 {
            (f * r, 0.0)
        } else {
            (0.0, -f * r)
        }
    };
    let name = md.model_name.clone();
    let call = |e: crate::runner::fmu::CallError, t: f64| {
        format!(
            "FMU {name} returned {} from {} at t = {t} s",
            status_name(e.status),
            e.function
        )
    };
    let vr = |n: &str| md.var(n).map(|v| v.vr).unwrap_or(u32::MAX);
    let (drive_vr, brake_vr) = (vr("drive_torque"), vr("brake_torque"));
    let out_vrs: Vec<u32> = o.signals.iter().map(|s| vr(s)).collect();
    fmu.setup_and_enter_init(time[0], Some(tn))
        .map_err(|e| call(e, time[0]))?;
    for (k, v) in o.sets.iter().chain(&truth_sets) {
        set_value(fmu, k, v)?;
    }
    let v0 = p("initial_speed", 0.0);
    let mut drive = Vec::with_capacity(n);
    let mut brake = Vec::with_capacity(n);
    let (d, b) = torque(v0, cyc.speed_m_s(time[0]), cyc.speed_m_s(time[1]));
    fmu.set_real(&[drive_vr, brake_vr], &[d, b])
        .map_err(|e| call(e, time[0]))?;
    drive.push(d);
    brake.push(b);
    fmu.exit_init().map_err(|e| call(e, time[0]))?;
    let mut clean: Vec<Vec<f64>> = vec![Vec::with_capacity(n); o.signals.len()];
    let mut buf = vec![0.0; out_vrs.len()];
    fmu.get_real(&out_vrs, &mut buf)
        .map_err(|e| call(e, time[0]))?;
    for (c, x) in clean.iter_mut().zip(&buf) {
        c.push(*x);
    }
    for k in 0..n - 1 {
        fmu.do_step(time[k], time[k + 1] - time[k])
            .map_err(|e| call(e, time[k]))?;
        fmu.get_real(&out_vrs, &mut buf)
            .map_err(|e| call(e, time[k + 1]))?;
        for (c, x) in clean.iter_mut().zip(&buf) {
            c.push(*x);
        }
        let mut v = [0.0];
        fmu.get_real(&[speed_vr], &mut v)
            .map_err(|e| call(e, time[k + 1]))?;
        let next = time.get(k + 2).copied().unwrap_or(time[k + 1] + h);
        let (d, b) = torque(v[0], cyc.speed_m_s(time[k + 1]), cyc.speed_m_s(next));
        fmu.set_real(&[drive_vr, brake_vr], &[d, b])
            .map_err(|e| call(e, time[k + 1]))?;
        drive.push(d);
        brake.push(b);
    }
    let _ = fmu.terminate();
    // The same inputs without the cause: what it changes in each measured signal.
    let mut vis = Vec::new();
    let mut warnings: Vec<String> = already_on.into_iter().collect();
    warnings.extend(exact_signals_warning(&o.noise, &noise, |n| {
        md.var(n).is_some_and(|v| v.ty == VarType::Real)
    }));
    if !effects.is_empty() || !mis.is_empty() {
        let free_sets: Vec<(String, String)> = mismatches
            .iter()
            .map(|(k, m)| (k.clone(), format!("{}", m.truth)))
            .collect();
        fmu.reset().map_err(|e| call(e, time[0]))?;
        fmu.setup_and_enter_init(time[0], Some(tn))
            .map_err(|e| call(e, time[0]))?;
        for (k, v) in o.sets.iter().chain(&free_sets) {
            set_value(fmu, k, v)?;
        }
        let mut free: Vec<Vec<f64>> = vec![Vec::with_capacity(n); o.signals.len()];
        fmu.set_real(&[drive_vr, brake_vr], &[drive[0], brake[0]])
            .map_err(|e| call(e, time[0]))?;
        fmu.exit_init().map_err(|e| call(e, time[0]))?;
        for k in 0..n {
            if k > 0 {
                fmu.do_step(time[k - 1], time[k] - time[k - 1])
                    .map_err(|e| call(e, time[k - 1]))?;
                fmu.set_real(&[drive_vr, brake_vr], &[drive[k], brake[k]])
                    .map_err(|e| call(e, time[k]))?;
            }
            fmu.get_real(&out_vrs, &mut buf)
                .map_err(|e| call(e, time[k]))?;
            for (c, x) in free.iter_mut().zip(&buf) {
                c.push(*x);
            }
        }
        let _ = fmu.terminate();
        vis = visibility(&o.signals, &noise, &clean, &free);
        let (cause, hints) = combined_cause(
            effects
                .iter()
                .map(|e| cause_and_hints(e, "", Some(&md), &o.sets, &o.signals))
                .collect(),
        );
        warnings.extend(invisible_warning(&cause, &vis, &hints));
    }
    let measured = sensors(o, &noise, &clean, &discrete, &errors);
    let truth = Truth {
        fmu: o.fmu.display().to_string(),
        cycle: o.cycle.clone(),
        section_s: o.section,
        seed: o.seed,
        kind: truth_kind(!effects.is_empty(), &mis, !errors.is_empty()),
        effects,
        parameters: mis,
        nominal,
        mismatches,
        noise,
        sensor_lag_s: SENSOR_LAG_S,
        sensor_lag_equivalent_s: equivalent_lag_s(SENSOR_LAG_S, h),
        sample_s: h,
        sets: o.sets.clone(),
        replay: None,
        sensor_errors: errors,
    };
    let inputs = vec![
        ("drive_torque".to_string(), drive),
        ("brake_torque".to_string(), brake),
    ];
    finish(o, truth, time, inputs, measured, clean, (vis, warnings))
}

/// The relative mismatch of parameter `name` in the set of `seed`, uniform in [-1, 1): drawn
/// from the seed and the name alone, so a parameter's mismatch does not change when the model
/// gains or loses other candidates.
fn mismatch_draw(seed: u64, name: &str) -> f64 {
    2.0 * Rng::new(seed.wrapping_mul(0x2545_F491_4F6C_DD1D) ^ 0xA5A5 ^ fnv1a(name)).uniform() - 1.0
}

/// FNV-1a hash of a name: seeds a draw of its own per variable.
pub(crate) fn fnv1a(name: &str) -> u64 {
    name.bytes().fold(0xCBF2_9CE4_8422_2325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01B3)
    })
}

/// Whether a variable is discrete (an Integer or Boolean, or a Real of discrete variability:
/// a gear, an engine-on flag, a held command).
pub(crate) fn is_discrete(v: &crate::runner::fmu::VarDesc) -> bool {
    v.ty != VarType::Real || v.variability == "discrete"
}

/// The exact first-order lag that the logger's recursion `y += dt / (tau + dt) (x - y)`
/// equals at the sample interval `dt`: its gain `1 - exp(-dt / tau_eq)` is `dt / (tau + dt)`.
pub fn equivalent_lag_s(tau: f64, dt: f64) -> f64 {
    dt / ((tau + dt) / tau).ln()
}

/// The sensors on the clean outputs: first-order lag, seeded noise, quantisation. A discrete
/// signal (`discrete[i]`) is logged as the value itself, the way a data logger records a gear
/// or a flag from the bus: no lag (a filtered gear of 0.83 is no gear), and noise only if
/// `--noise` names it.
fn sensors(
    o: &SynthOptions,
    noise: &BTreeMap<String, Sensor>,
    clean: &[Vec<f64>],
    discrete: &[bool],
    errors: &BTreeMap<String, SensorError>,
) -> Vec<(String, Vec<f64>)> {
    let alpha = o.sample_s / (SENSOR_LAG_S + o.sample_s);
    let mut measured = Vec::new();
    for (i, s) in o.signals.iter().enumerate() {
        let sensor = noise[s];
        let alpha = if discrete.get(i).copied().unwrap_or(false) {
            1.0
        } else {
            alpha
        };
        let mut g = Rng::new(
            o.seed
                .wrapping_mul(1_000_003)
                .wrapping_add(i as u64 * 7919 + 17),
        );
        let cal = errors.get(s).copied().unwrap_or(SensorError {
            gain: 1.0,
            offset: 0.0,
        });
        let logged = |x: f64| cal.gain * x + cal.offset;
        let mut y = logged(clean[i][0]);
        let vals: Vec<f64> = clean[i]
            .iter()
            .map(|&x| {
                y += alpha * (logged(x) - y);
                let z = y + sensor.sigma * g.normal();
                if sensor.quantum > 0.0 {
                    (z / sensor.quantum).round() * sensor.quantum
                } else {
                    z
                }
            })
            .collect();
        measured.push((s.clone(), vals));
    }
    measured
}

fn finish(
    o: &SynthOptions,
    truth: Truth,
    time: Vec<f64>,
    inputs: Vec<(String, Vec<f64>)>,
    measured: Vec<(String, Vec<f64>)>,
    clean: Vec<Vec<f64>>,
    (visibility, warnings): (Vec<Visibility>, Vec<String>),
) -> Result<Synthesised, String> {
    let clean: Vec<(String, Vec<f64>)> = o.signals.iter().cloned().zip(clean).collect();
    let out = Synthesised {
        truth,
        time,
        inputs,
        measured,
        clean,
        visibility,
        warnings,
    };
    write_csv(&out, &o.out)?;
    if let Some(p) = &o.truth {
        let json = serde_json::to_string_pretty(&out.truth).map_err(|e| e.to_string())?;
        std::fs::write(p, json).map_err(|e| format!("cannot write {}: {e}", p.display()))?;
    }
    Ok(out)
}

/// `synth --system`: the closed-loop system makes the record. Its own driver follows its own
/// cycle (set it with `--set driver.cycle=...`), so the CSV holds no input columns, only the
/// measured `component.variable` outputs; the system runs at the sample interval. The hidden
/// effect is `component.effect` (or an effect name only one component declares); the small
/// mismatches apply to the parameter candidates of the components with an effect catalogue
/// (the physical models).
///
/// # Replay
/// With `replay` = a component, the record is for that component's FMU alone, the way an
/// engineer logs a vehicle's bus: its connected inputs (the controllers' commands) as input
/// columns, exact (a logged command has no sensor), each row holding the value in effect from
/// that sample to the next; its measured outputs through the sensors; every column under the
/// component's own names. `compare`/`diagnose --fmu` on that FMU then replay the commands:
/// no controller decides anything, so a gear shift or an engine start cannot happen a step
/// earlier or later than in the record. The truth JSON's `replay` names the FMU and the
/// configuration the system gives it (pass it as `--set`). The system runs at the sample
/// interval, so the held commands are exactly what the component saw at any interval (the
/// controllers then act at that period).
pub fn synth_system(o: &SynthOptions) -> Result<Synthesised, String> {
    use super::compare::{run_system, system_descriptions};
    use super::diagnose::component_sets;
    use crate::runner::master::{Options, System};
    let path = o.system.as_ref().ok_or("synth_system: no system")?;
    let errors = parse_sensor_errors(o)?;
    let (decl, mds) = system_descriptions(path)?;
    let h = o.sample_s;
    if !(h > 0.0 && h.is_finite()) {
        return Err(format!("sample interval {h}: must be > 0"));
    }
    if o.cycle != "udds" {
        return Err(format!(
            "--cycle {}: a system's own driver follows its cycle parameter; use --set \
             driver.cycle=... (shared by truth and model)",
            o.cycle
        ));
    }
    // Measured signals as component.variable.
    let mut signals = Vec::new();
    for s in &o.signals {
        let full = match s.split_once('.') {
            Some(_) => s.clone(),
            None => {
                let owners: Vec<&str> = mds
                    .iter()
                    .filter(|(_, md)| md.var(s).is_some_and(|v| v.causality == "output"))
                    .map(|(c, _)| c.as_str())
                    .collect();
                match owners.as_slice() {
                    [c] => format!("{c}.{s}"),
                    [] => {
                        // Name the outputs that can be measured, so the fix is one copy away.
                        let outputs: Vec<String> = mds
                            .iter()
                            .flat_map(|(c, md)| {
                                md.variables
                                    .iter()
                                    .filter(|v| v.causality == "output")
                                    .map(move |v| format!("{c}.{}", v.name))
                            })
                            .collect();
                        return Err(format!(
                            "--signals {s}: no component of the system has an output {s}; \
                             choose from: {}",
                            outputs.join(", ")
                        ));
                    }
                    _ => {
                        return Err(format!(
                            "--signals {s}: name it component.variable ({} components have an \
                             output {s})",
                            owners.len()
                        ))
                    }
                }
            }
        };
        let (c, v) = full.split_once('.').unwrap();
        if !mds.iter().any(|(n, md)| n == c && md.var(v).is_some()) {
            return Err(format!("--signals {full}: the system has no such variable"));
        }
        signals.push(full);
    }
    let o = &SynthOptions {
        signals,
        ..o.clone()
    };
    let replay: Option<(ReplayNote, Vec<String>)> = match &o.replay {
        None => None,
        Some(comp) => {
            let c = super::lone::find_component(&decl, comp)?;
            let prefix = format!("{comp}.");
            if let Some(s) = o.signals.iter().find(|s| !s.starts_with(&prefix)) {
                return Err(format!(
                    "--replay {comp}: the measured signal {s} is not {comp}'s; a record for \
                     {comp} alone measures its outputs only"
                ));
            }
            let inputs = super::lone::connected_inputs(&decl, comp);
            if inputs.is_empty() {
                return Err(format!(
                    "--replay {comp}: no connection drives {comp}; nothing to replay"
                ));
            }
            let note = ReplayNote {
                component: comp.clone(),
                fmu: c.source.clone(),
                sets: component_sets(&decl, comp, &o.sets),
                inputs: inputs.clone(),
            };
            Some((note, inputs))
        }
    };
    let (t0, t1) = o.section.unwrap_or((
        decl.start_time.unwrap_or(0.0),
        decl.stop_time
            .ok_or("the system has no stop time; give --section")?,
    ));
    if t1 <= t0 + h {
        return Err(format!("section {t0} s .. {t1} s is too short"));
    }
    let n = ((t1 - t0) / h + 1e-9).floor() as usize + 1;
    let time: Vec<f64> = (0..n)
        .map(|k| ((t0 + k as f64 * h) * 1e9).round() / 1e9)
        .collect();
    let noise = parse_noise(&o.noise, &o.signals)?;
    let md_of = |c: &str| mds.iter().find(|(n, _)| n == c).map(|(_, md)| md);
    let nominal_of = |full: &str| -> Option<f64> {
        let (c, v) = full.split_once('.')?;
        let cs = component_sets(&decl, c, &o.sets);
        if let Some((_, x)) = cs.iter().rev().find(|(k, _)| k == v) {
            return x.parse().ok();
        }
        md_of(c)?.var(v)?.start.as_ref()?.parse().ok()
    };
    let mut truth_sets: Vec<(String, String)> = Vec::new();
    let mut effects: Vec<TruthEffect> = Vec::new();
    let mut exclude: Vec<String> = Vec::new();
    let mut already_on = Vec::new();
    for spec in &o.effects {
        let (name, ps) = parse_effect_spec(spec)?;
        let (comp, ename) = match name.split_once('.') {
            Some((c, e)) => (c.to_string(), e.to_string()),
            None => {
                let owners: Vec<&str> = mds
                    .iter()
                    .filter(|(_, md)| md.effects.iter().any(|e| e.name == name))
                    .map(|(c, _)| c.as_str())
                    .collect();
                match owners.as_slice() {
                    [c] => (c.to_string(), name.clone()),
                    _ => {
                        return Err(format!(
                            "--effect {name}: name it component.effect ({} components declare it)",
                            owners.len()
                        ))
                    }
                }
            }
        };
        let md = md_of(&comp).ok_or_else(|| format!("--effect {name}: no component {comp}"))?;
        let e = md
            .effects
            .iter()
            .find(|e| e.name == ename)
            .ok_or_else(|| format!("--effect {name}: {comp} declares no effect {ename}"))?;
        let flag = format!("{comp}.{}", e.flag);
        if effects.iter().any(|x| x.flag == flag) {
            return Err(format!("--effect {name}: given twice"));
        }
        already_on.extend(
            super::diagnose::is_on(md, &component_sets(&decl, &comp, &o.sets), &e.flag).then(
                || {
                    let params: Vec<String> =
                        e.parameters.iter().map(|p| format!("{comp}.{p}")).collect();
                    already_on_warning(&format!("{comp}.{ename}"), &flag, &params)
                },
            ),
        );
        truth_sets.push((flag, "true".into()));
        let mut params = BTreeMap::new();
        for (k, v) in &ps {
            let k = k.strip_prefix(&format!("{comp}.")).unwrap_or(k);
            if !e.parameters.iter().any(|p| p == k) {
                return Err(format!(
                    "--effect {spec}: '{k}' is not a parameter of {ename} ({})",
                    e.parameters.join(", ")
                ));
            }
            truth_sets.push((format!("{comp}.{k}"), v.clone()));
        }
        for p in &e.parameters {
            let full = format!("{comp}.{p}");
            let v = ps
                .iter()
                .find(|(k, _)| k == p || *k == full)
                .and_then(|(_, v)| v.parse().ok())
                .or_else(|| nominal_of(&full))
                .unwrap_or(f64::NAN);
            params.insert(full.clone(), v);
            exclude.push(full);
        }
        effects.push(TruthEffect {
            name: format!("{comp}.{ename}"),
            flag: format!("{comp}.{}", e.flag),
            parameters: params,
        });
    }
    let mut mis = BTreeMap::new();
    let mut nominal = BTreeMap::new();
    for (k, v) in &o.params {
        let x: f64 = v
            .parse()
            .map_err(|_| format!("--param {k}={v}: not a number"))?;
        let known = k
            .split_once('.')
            .is_some_and(|(c, n)| md_of(c).is_some_and(|md| md.var(n).is_some()));
        if !known {
            return Err(format!(
                "--param {k}: the system has no such parameter (component.variable)"
            ));
        }
        mis.insert(k.clone(), x);
        if let Some(n0) = nominal_of(k) {
            nominal.insert(k.clone(), n0);
        }
        exclude.push(k.clone());
        truth_sets.push((k.clone(), v.clone()));
    }
    let mut mismatches = BTreeMap::new();
    for (comp, md) in mds.iter().filter(|(_, md)| !md.effects.is_empty()) {
        let cs = component_sets(&decl, comp, &o.sets);
        for c in super::diagnose::parameter_candidates(md, &cs) {
            let full = format!("{comp}.{}", c.name);
            let u = mismatch_draw(o.seed, &full);
            if exclude.contains(&full) || o.mismatch <= 0.0 {
                continue;
            }
            let x = c.nominal * (1.0 + o.mismatch * u);
            truth_sets.push((full.clone(), format!("{x}")));
            mismatches.insert(
                full,
                Mismatch {
                    nominal: c.nominal,
                    truth: x,
                },
            );
        }
    }
    let opts = Options {
        start_time: Some(time[0]),
        stop_time: Some(time[n - 1]),
        step_size: h,
        overrides: o.sets.iter().chain(&truth_sets).cloned().collect(),
        record: o
            .signals
            .iter()
            .chain(replay.iter().flat_map(|(_, i)| i))
            .cloned()
            .collect(),
        progress: false,
        ..Options::default()
    };
    let mut sys = System::load(path, &opts)?;
    let sim = run_system(&mut sys, &opts)?;
    let sampled = |sim: &super::compare::SimTraces| -> Result<Vec<Vec<f64>>, String> {
        o.signals
            .iter()
            .map(|s| {
                sim.at_times(s, &time)
                    .ok_or_else(|| format!("the system run recorded no {s}"))
            })
            .collect()
    };
    let clean = sampled(&sim)?;
    // The same loop without the cause (its controllers answer the difference, as in a
    // diagnosis of the record): what the cause changes in each measured signal.
    let mut vis = Vec::new();
    let mut warnings: Vec<String> = already_on.into_iter().collect();
    warnings.extend(exact_signals_warning(&o.noise, &noise, |full| {
        full.split_once('.').is_some_and(|(c, v)| {
            md_of(c)
                .and_then(|md| md.var(v))
                .is_some_and(|v| v.ty == VarType::Real)
        })
    }));
    if !effects.is_empty() || !mis.is_empty() {
        let free_opts = Options {
            overrides: o
                .sets
                .iter()
                .cloned()
                .chain(
                    mismatches
                        .iter()
                        .map(|(k, m)| (k.clone(), format!("{}", m.truth))),
                )
                .collect(),
            ..opts.clone()
        };
        let mut free_sys = System::load(path, &free_opts)?;
        let free = sampled(&run_system(&mut free_sys, &free_opts)?)?;
        vis = visibility(&o.signals, &noise, &clean, &free);
        let (cause, hints) = combined_cause(
            effects
                .iter()
                .map(|e| {
                    let comp = e.name.split_once('.').map_or("", |(c, _)| c);
                    cause_and_hints(
                        e,
                        comp,
                        md_of(comp),
                        &component_sets(&decl, comp, &o.sets),
                        &o.signals,
                    )
                })
                .collect(),
        );
        warnings.extend(invisible_warning(&cause, &vis, &hints));
    }
    let discrete: Vec<bool> = o
        .signals
        .iter()
        .map(|s| {
            s.split_once('.')
                .and_then(|(c, v)| md_of(c)?.var(v))
                .is_some_and(is_discrete)
        })
        .collect();
    refuse_discrete_sensor_errors(&errors, &o.signals, &discrete)?;
    let measured = sensors(o, &noise, &clean, &discrete, &errors);
    let truth = Truth {
        fmu: path.display().to_string(),
        cycle: "the system's own".into(),
        section_s: o.section,
        seed: o.seed,
        kind: truth_kind(!effects.is_empty(), &mis, !errors.is_empty()),
        effects,
        parameters: mis,
        nominal,
        mismatches,
        noise,
        sensor_lag_s: SENSOR_LAG_S,
        sensor_lag_equivalent_s: equivalent_lag_s(SENSOR_LAG_S, h),
        sample_s: h,
        sets: o.sets.clone(),
        replay: replay.as_ref().map(|(note, _)| note.clone()),
        sensor_errors: errors,
    };
    match replay {
        None => finish(o, truth, time, vec![], measured, clean, (vis, warnings)),
        Some((note, vrs)) => {
            // The component's own names: the record is for its FMU alone.
            let prefix = format!("{}.", note.component);
            let bare = |n: &str| n.strip_prefix(&prefix).unwrap_or(n).to_string();
            let inputs: Vec<(String, Vec<f64>)> = note
                .inputs
                .iter()
                .map(|n| bare(n))
                .zip(held_inputs(&sim, &vrs, &time)?)
                .collect();
            let measured = measured.into_iter().map(|(n, v)| (bare(&n), v)).collect();
            let o = SynthOptions {
                signals: o.signals.iter().map(|n| bare(n)).collect(),
                ..o.clone()
            };
            finish(&o, truth, time, inputs, measured, clean, (vis, warnings))
        }
    }
}

/// The replayed component's inputs, sampled so that row k holds the value in effect over
/// `[t_k, t_k+1)`: a component's input is written before its step, so the value recorded at
/// the end of step k (at `t_k+1`) is the one the step used. The last row repeats its
/// predecessor's.
fn held_inputs(
    sim: &super::compare::SimTraces,
    names: &[String],
    time: &[f64],
) -> Result<Vec<Vec<f64>>, String> {
    names
        .iter()
        .map(|n| {
            let x = sim
                .at_times(n, time)
                .ok_or_else(|| format!("the system run recorded no {n}"))?;
            let mut held: Vec<f64> = x.iter().skip(1).copied().collect();
            held.push(*held.last().unwrap_or(&x[0]));
            Ok(held)
        })
        .collect()
}

fn write_csv(s: &Synthesised, path: &std::path::Path) -> Result<(), String> {
    use std::fmt::Write as _;
    let mut text = String::from("time");
    for (n, _) in s.inputs.iter().chain(&s.measured) {
        text.push(',');
        text.push_str(n);
    }
    text.push('\n');
    for (k, t) in s.time.iter().enumerate() {
        let _ = write!(text, "{t}");
        for (_, v) in s.inputs.iter().chain(&s.measured) {
            let _ = write!(text, ",{}", v[k]);
        }
        text.push('\n');
    }
    if let Some(d) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(d).map_err(|e| format!("cannot create {}: {e}", d.display()))?;
    }
    std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mismatch_draws_depend_on_the_seed_and_the_name_alone() {
        let a = mismatch_draw(7, "plant.mass");
        assert_eq!(a, mismatch_draw(7, "plant.mass"));
        assert_ne!(a, mismatch_draw(8, "plant.mass"));
        assert_ne!(a, mismatch_draw(7, "plant.drag_coefficient"));
        // Spread over [-1, 1): the mean and the extremes of many draws.
        let d: Vec<f64> = (0..2000).map(|s| mismatch_draw(s, "mass")).collect();
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        assert!(mean.abs() < 0.05, "{mean}");
        assert!(d.iter().all(|x| (-1.0..1.0).contains(x)));
        assert!(d.iter().any(|&x| x < -0.95) && d.iter().any(|&x| x > 0.95));
    }

    #[test]
    fn an_invisible_cause_is_warned_with_its_hints() {
        assert!(flat_table("0:0"));
        assert!(flat_table("0:0, 500:0.0,"));
        assert!(!flat_table("0:0,500:0.03"));
        let vis = |max_change, sigma: Option<f64>| Visibility {
            signal: "speed".into(),
            max_change,
            max_change_sigma: sigma,
        };
        let hints = effect_hints("road_grade", Some("0:0"), &[], &["speed".into()]);
        assert_eq!(hints.len(), 1);
        assert!(hints[0].contains("grade_table"), "{}", hints[0]);
        assert!(effect_hints("road_grade", Some("0:0,9:0.1"), &[], &[]).is_empty());
        let h = effect_hints("plant.road_grade", Some("0:0"), &[], &[]);
        assert!(h[0].contains("--set plant.grade_table="), "{}", h[0]);
        // A system's names: the measured plant.speed is one the effect acts on.
        let acts = vec!["wheel_speed".to_string(), "speed".to_string()];
        assert!(effect_hints("plant.tyre_slip", None, &acts, &["plant.speed".into()]).is_empty());
        let h = effect_hints("tyre_slip", None, &acts, &["distance".into()]);
        assert!(h.len() == 1 && h[0].contains("wheel_speed, speed"), "{h:?}");
        let w = invisible_warning("effect x", &[vis(0.0, Some(0.0))], &hints).unwrap();
        assert!(w.contains("at all") && w.contains("grade_table"), "{w}");
        let w = invisible_warning("effect x", &[vis(1e-5, Some(0.005))], &[]).unwrap();
        assert!(w.contains("0.0050 sigma"), "{w}");
        assert!(invisible_warning("effect x", &[vis(1e-3, Some(0.05))], &[]).is_none());
        // Without noise only an exact zero is out of reach.
        assert!(invisible_warning("effect x", &[vis(1e-9, None)], &[]).is_none());
        assert!(invisible_warning("effect x", &[vis(0.0, None)], &[]).is_some());
        assert!(invisible_warning("effect x", &[], &[]).is_none());
        // Several hidden effects are named together, with every effect's hints.
        let (cause, h) = combined_cause(vec![
            ("effect road_grade".into(), hints.clone()),
            (
                "effect tyre_slip".into(),
                vec!["measure wheel_speed".into()],
            ),
        ]);
        assert_eq!(cause, "effects road_grade and tyre_slip together");
        assert_eq!(h.len(), 2);
        let w = invisible_warning(&cause, &[vis(0.0, Some(0.0))], &h).unwrap();
        assert!(
            w.contains("together change none") && w.contains("find them"),
            "{w}"
        );
        assert_eq!(combined_cause(vec![]).0, "parameter change");
        assert_eq!(
            combined_cause(vec![("effect x".into(), vec![])]).0,
            "effect x"
        );
    }

    #[test]
    fn every_measured_speed_has_a_sensor_and_an_exact_one_is_named() {
        // The bus's machine and ring speeds have sensors like the engine's.
        for s in ["mg1_speed", "plant.mg2_speed", "ring_speed", "motor1_speed"] {
            assert_eq!(default_noise(s), default_noise("engine_speed"), "{s}");
        }
        let sig: Vec<String> = ["plant.vehicle_speed", "plant.mg1_torque", "plant.gear"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let real = |n: &str| n != "plant.gear";
        for spec in ["default", "2"] {
            let w = exact_signals_warning(spec, &parse_noise(spec, &sig).unwrap(), real).unwrap();
            assert!(w.contains("plant.mg1_torque") && w.contains("--noise plant.mg1_torque="));
            // Speeds have a sensor; a discrete signal is read exactly without a word.
            assert!(!w.contains("vehicle_speed") && !w.contains("gear"), "{w}");
        }
        assert!(exact_signals_warning("none", &parse_noise("none", &sig).unwrap(), real).is_none());
        let given = parse_noise("plant.mg1_torque=2", &sig).unwrap();
        assert!(exact_signals_warning("plant.mg1_torque=2", &given, real).is_none());
        // Asked for exact by name, or a speed's sensor switched off: the user's choice.
        let asked = parse_noise("plant.mg1_torque=0:0", &sig).unwrap();
        assert!(exact_signals_warning("plant.mg1_torque=0:0", &asked, real).is_none());
        let off = parse_noise("0", &sig).unwrap();
        let w = exact_signals_warning("0", &off, real).unwrap();
        assert!(
            w.contains("plant.mg1_torque") && !w.contains("vehicle_speed"),
            "{w}"
        );
    }

    #[test]
    fn noise_and_effect_specs() {
        let sig = vec!["speed".to_string(), "acceleration".to_string()];
        let d = parse_noise("default", &sig).unwrap();
        assert_eq!(d["speed"], default_noise("speed"));
        let z = parse_noise("none", &sig).unwrap();
        assert_eq!(z["acceleration"].sigma, 0.0);
        let two = parse_noise("2", &sig).unwrap();
        assert!((two["speed"].sigma - 0.04).abs() < 1e-12);
        let c = parse_noise("speed=0.1:0.05", &sig).unwrap();
        assert_eq!(
            c["speed"],
            Sensor {
                sigma: 0.1,
                quantum: 0.05
            }
        );
        assert!(parse_noise("jerk=1", &sig).is_err());
        let (n, p) = parse_effect_spec("aero_drag=drag_area:0.7,x:2").unwrap();
        assert_eq!(n, "aero_drag");
        assert_eq!(
            p,
            [("drag_area".into(), "0.7".into()), ("x".into(), "2".into())]
        );
        assert!(parse_effect_spec("a=b").is_err());
    }

    #[test]
    fn the_truths_equivalent_lag_is_the_lag_that_diagnose_fits() {
        // By hand: 50 ms at 0.1 s gives a gain of 2/3, the exact lag of 0.1 / ln 3.
        let eq = equivalent_lag_s(0.05, 0.1);
        assert!((eq - 0.1 / 3f64.ln()).abs() < 1e-15, "{eq}");
        // The logger's recursion on a ramp-and-step signal and diagnose's exact lag of the
        // equivalent time constant give the same samples.
        let t: Vec<f64> = (0..200).map(|k| k as f64 * 0.1).collect();
        let x: Vec<f64> = t
            .iter()
            .map(|&t| if t < 5.0 { 2.0 * t } else { 3.0 - t.sin() })
            .collect();
        let a = 0.1 / (0.05 + 0.1);
        let mut y = x[0];
        let logged: Vec<f64> = x
            .iter()
            .map(|&v| {
                y += a * (v - y);
                y
            })
            .collect();
        let fitted = crate::analysis::diagnose::sensor_lag(&t, &x, eq);
        for (k, (l, f)) in logged.iter().zip(&fitted).enumerate() {
            assert!((l - f).abs() < 1e-12, "sample {k}: {l} vs {f}");
        }
        // ... and the nominal 50 ms would not.
        let naive = crate::analysis::diagnose::sensor_lag(&t, &x, 0.05);
        assert!(logged.iter().zip(&naive).any(|(l, n)| (l - n).abs() > 0.1));
    }

    #[test]
    fn a_sensor_error_is_logged_before_the_lag_and_bad_ones_are_named() {
        let o = SynthOptions {
            signals: vec!["speed".into(), "acceleration".into()],
            noise: "none".into(),
            sensor_errors: vec!["speed=gain:1.5,offset:0.25".into()],
            ..Default::default()
        };
        let errors = parse_sensor_errors(&o).unwrap();
        assert_eq!(
            errors["speed"],
            SensorError {
                gain: 1.5,
                offset: 0.25
            }
        );
        let noise = parse_noise(&o.noise, &o.signals).unwrap();
        let flat = vec![2.0; 5];
        let m = sensors(
            &o,
            &noise,
            &[flat.clone(), flat.clone()],
            &[false, false],
            &errors,
        );
        assert!(
            m[0].1.iter().all(|&x| (x - 3.25).abs() < 1e-12),
            "{:?}",
            m[0].1
        );
        assert_eq!(m[1].1, flat, "the other signal is logged as it is");
        for (spec, why) in [
            ("wheel_speed=gain:1.1", "not a measured signal"),
            ("speed=gain:0", "positive"),
            ("speed=scale:1.1", "expected gain or offset"),
            ("speed=gain:x", "not a finite number"),
            ("speed", "expected SIGNAL="),
        ] {
            let bad = SynthOptions {
                sensor_errors: vec![spec.into()],
                ..o.clone()
            };
            let e = parse_sensor_errors(&bad).unwrap_err();
            assert!(e.contains(spec) && e.contains(why), "{e}");
        }
        let twice = SynthOptions {
            sensor_errors: vec!["speed=gain:1.1".into(), "speed=offset:1".into()],
            ..o.clone()
        };
        assert!(parse_sensor_errors(&twice).unwrap_err().contains("twice"));
    }

    #[test]
    fn a_sensor_error_on_a_discrete_signal_is_refused() {
        let signals: Vec<String> = vec!["plant.gear".into(), "plant.engine_speed".into()];
        let errors = |name: &str| {
            [(
                name.to_string(),
                SensorError {
                    gain: 1.1,
                    offset: 0.0,
                },
            )]
            .into_iter()
            .collect::<BTreeMap<_, _>>()
        };
        let e = refuse_discrete_sensor_errors(&errors("plant.gear"), &signals, &[true, false])
            .unwrap_err();
        assert!(
            e.contains("--sensor-error plant.gear") && e.contains("discrete"),
            "{e}"
        );
        assert!(refuse_discrete_sensor_errors(
            &errors("plant.engine_speed"),
            &signals,
            &[true, false]
        )
        .is_ok());
    }

    #[test]
    fn a_discrete_signal_is_logged_as_it_is_and_a_continuous_one_through_the_lag() {
        let o = SynthOptions {
            signals: vec!["plant.gear_request".into(), "plant.engine_speed".into()],
            noise: "none".into(),
            ..Default::default()
        };
        let noise = parse_noise(&o.noise, &o.signals).unwrap();
        let step: Vec<f64> = (0..20).map(|k| if k < 10 { 1.0 } else { 2.0 }).collect();
        let m = sensors(
            &o,
            &noise,
            &[step.clone(), step.clone()],
            &[true, false],
            &BTreeMap::new(),
        );
        assert_eq!(m[0].1, step, "a gear keeps its integer values");
        // The lag: the first sample after the step is part of the way up, not there.
        let first = m[1].1[10];
        assert!(first > 1.0 && first < 2.0, "{first}");
    }
}
