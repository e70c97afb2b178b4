//! The contract between one FMU model and the shared FMI layer.
//!
//! A model owns its physics state (components), reads parameters and inputs from the value
//! [`Store`] through the handles generated from its XML, and writes its outputs back. The FMI
//! layer owns everything else: the state machine, argument checks, logging, time, the internal
//! step loop, FMU-state snapshots and serialization. Models never see a pointer.

use crate::fmi2::vars::{ModelInfo, Store};
use serde::{de::DeserializeOwned, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Why an internal step failed.
#[derive(Debug, Clone, PartialEq)]
pub enum StepError {
    /// The step cannot be completed but the instance is sound (FMI `fmi2Discard`), e.g. the
    /// state left the model's validity range.
    Discard(String),
    /// The model is in an invalid state (FMI `fmi2Error`).
    Error(String),
}

/// Messages a model sends to the host while it runs. The FMI layer routes them to the logger
/// callback with the categories of the modelDescription.
pub trait Log {
    /// A warning that is reported once per `key` and instance lifetime (until fmi2Reset),
    /// e.g. an input clamped to its range.
    fn warn_once(&mut self, key: &'static str, message: &str);
    /// An event (gear shift, engine start, ...): category logEvents.
    fn event(&mut self, message: &str);
    /// Debug detail: category logAll.
    fn debug(&mut self, message: &str);
}

/// A log that forgets everything (for pure-Rust use of the models, e.g. benches).
#[derive(Default)]
pub struct NullLog {
    pub warnings: Vec<String>,
}
impl Log for NullLog {
    fn warn_once(&mut self, key: &'static str, message: &str) {
        if !self.warnings.iter().any(|w| w.starts_with(key)) {
            self.warnings.push(format!("{key}: {message}"));
        }
    }
    fn event(&mut self, _message: &str) {}
    fn debug(&mut self, _message: &str) {}
}

/// Verified read access to the files a model ships in its `resources/` folder.
#[derive(Clone, Debug, Default)]
pub struct Resources {
    /// Unpacked `resources/` folder of the FMU, when running from an FMU.
    pub dir: Option<PathBuf>,
    /// Files embedded in the library (used when no folder is given, e.g. in unit tests).
    pub embedded: BTreeMap<String, Vec<u8>>,
}

impl Resources {
    pub fn embedded(files: &[(&str, &[u8])]) -> Resources {
        Resources {
            dir: None,
            embedded: files
                .iter()
                .map(|(n, b)| (n.to_string(), b.to_vec()))
                .collect(),
        }
    }
    /// Bytes of `resources/<name>`.
    pub fn bytes(&self, name: &str) -> Result<Vec<u8>, String> {
        if let Some(dir) = &self.dir {
            let path = dir.join(name);
            return std::fs::read(&path)
                .map_err(|e| format!("cannot read resource {}: {e}", path.display()));
        }
        self.embedded
            .get(name)
            .cloned()
            .ok_or_else(|| format!("resource {name} is not available"))
    }
    pub fn text(&self, name: &str) -> Result<String, String> {
        String::from_utf8(self.bytes(name)?)
            .map_err(|_| format!("resource {name} is not valid UTF-8"))
    }
    /// A path-like name for messages.
    pub fn describe(&self, name: &str) -> String {
        match &self.dir {
            Some(d) => d.join(name).display().to_string(),
            None => format!("<embedded>/{name}"),
        }
    }
}

/// One FMU model: a small file of equations wired to components, plus its variable list (XML).
pub trait Model: Clone + Serialize + DeserializeOwned + 'static {
    /// The generated variable table of this model.
    fn info() -> &'static ModelInfo;
    /// Files this model ships in `resources/` (name, bytes), written by the packager and
    /// checked against the manifest at instantiation.
    fn resource_files() -> Vec<(&'static str, &'static [u8])> {
        Vec::new()
    }
    /// Extra documentation for `documentation/index.html`: equations, validity limits, sources
    /// (HTML fragment).
    fn documentation() -> &'static str;
    /// Build the model from its resources (called by fmi2Instantiate).
    fn instantiate(resources: &Resources) -> Result<Self, String>;
    /// Validate the parameters and set the initial state from them; compute the outputs.
    /// Called during initialization mode whenever values are read and at
    /// fmi2ExitInitializationMode. An error names the offending parameter.
    fn initialize(&mut self, s: &mut Store, log: &mut dyn Log) -> Result<(), String>;
    /// Largest internal integration step [s] (a parameter of most models).
    fn max_internal_step_s(&self, s: &Store) -> f64;
    /// Advance the state by `dt_s` (<= max_internal_step_s) from `time_s`, inputs held.
    fn step(
        &mut self,
        s: &mut Store,
        time_s: f64,
        dt_s: f64,
        log: &mut dyn Log,
    ) -> Result<(), StepError>;
    /// `n` internal steps of `dt_s` from `time_s` with the inputs held, the `i`-th from
    /// `time_s + dt_s * i` (what one fmi2DoStep asks for); a failure names the step it happened
    /// in. The default calls `step` `n` times. A model overrides it when it can read and check
    /// its inputs, or do per-call bookkeeping, once per communication step instead of once per
    /// internal step, with the same results.
    fn step_n(
        &mut self,
        s: &mut Store,
        time_s: f64,
        dt_s: f64,
        n: u64,
        log: &mut dyn Log,
    ) -> Result<(), (u64, StepError)> {
        step_each(self, s, time_s, dt_s, n, log)
    }
    /// Write the outputs that follow from the state and the present inputs.
    fn update_outputs(&mut self, s: &mut Store, log: &mut dyn Log);
    /// Parameter sets (name, value) that together exercise every variable of the model; the
    /// audit test runs each and checks every parameter/input is read and every output written.
    fn audit_scenarios() -> Vec<Vec<(&'static str, f64)>> {
        vec![vec![]]
    }
}

/// The clock of a discrete-time controller: it samples at `t0 + k * sample_time` (t0 = the time
/// of the first step, so the samples stay on time whatever communication step the host uses).
/// Sample 0 is taken at initialization; a step that ends on or after a sample instant runs it.
#[derive(Clone, Debug, Default, Serialize, serde::Deserialize, PartialEq)]
pub struct SampleClock {
    anchor_s: Option<f64>,
    next: u64,
}

impl SampleClock {
    pub fn reset(&mut self) {
        *self = SampleClock::default();
    }
    /// Anchor the clock at the first step; true when this call anchored it.
    pub fn start(&mut self, time_s: f64) -> bool {
        if self.anchor_s.is_some() {
            return false;
        }
        self.anchor_s = Some(time_s);
        self.next = 1;
        true
    }
    /// The next sample instant not after `t_end` (advancing the clock), if any.
    pub fn next_due(&mut self, t_end: f64, sample_time_s: f64) -> Option<f64> {
        let anchor = self.anchor_s?;
        // A host accumulating t += h drifts by a few ulps; that must not skip a sample.
        let tol = 1e-9 * t_end.abs().max(1.0);
        let tk = anchor + self.next as f64 * sample_time_s;
        if tk > t_end + tol {
            return None;
        }
        self.next += 1;
        Some(tk)
    }
    /// Index of the next sample due.
    pub fn next_index(&self) -> u64 {
        self.next
    }
}

/// An input clamped to its validity range [lo, hi], with a warning once per input (`key`);
/// NaN (which fmi2SetReal refuses, but a plant may compute) becomes 0 clamped into the range.
#[inline]
pub fn clamp_input(
    log: &mut dyn Log,
    key: &'static str,
    x: f64,
    lo: f64,
    hi: f64,
    unit: &str,
) -> f64 {
    if x >= lo && x <= hi {
        return x;
    }
    clamp_input_and_warn(log, key, x, lo, hi, unit)
}

#[cold]
#[inline(never)]
fn clamp_input_and_warn(
    log: &mut dyn Log,
    key: &'static str,
    x: f64,
    lo: f64,
    hi: f64,
    unit: &str,
) -> f64 {
    if x.is_nan() {
        log.warn_once(key, &format!("{key} is NaN; using 0"));
        return 0.0_f64.clamp(lo, hi);
    }
    log.warn_once(key, &format!("{key} {x} {unit} clamped to {lo}..{hi}"));
    x.clamp(lo, hi)
}

/// `n` calls of [`Model::step`], the `i`-th from `time_s + dt_s * i`; a failure names the step
/// it happened in. The default [`Model::step_n`], and the building block of overrides that add
/// bookkeeping around the same sub-steps.
pub fn step_each<M: Model>(
    m: &mut M,
    s: &mut Store,
    time_s: f64,
    dt_s: f64,
    n: u64,
    log: &mut dyn Log,
) -> Result<(), (u64, StepError)> {
    for i in 0..n {
        m.step(s, time_s + dt_s * i as f64, dt_s, log)
            .map_err(|e| (i, e))?;
    }
    Ok(())
}
