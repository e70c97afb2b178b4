//! One FMU instance: the FMI 2.0 co-simulation state machine around a [`Model`].
//!
//! Everything here is safe Rust; `exports.rs` turns C calls into calls on [`Instance`].

use super::logger::Logger;
use super::vars::{Causality, Kind, ModelInfo, Store, Variability, VariableInfo};
use crate::model::{Log, Model, Resources, StepError};
use serde::{Deserialize, Serialize};
use std::any::Any;

/// The states of FMI 2.0 co-simulation (section 4.2.4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum State {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepInProgress,
    StepFailed,
    StepCanceled,
    Terminated,
    Error,
    Fatal,
}

impl State {
    pub const fn bit(self) -> u32 {
        1 << (self as u32)
    }
}

/// Allowed-state masks of every function (FMI 2.0 CS state machine table).
pub mod mask {
    use super::State::*;
    pub const ANY: u32 = Instantiated.bit()
        | InitializationMode.bit()
        | StepComplete.bit()
        | StepInProgress.bit()
        | StepFailed.bit()
        | StepCanceled.bit()
        | Terminated.bit()
        | Error.bit()
        | Fatal.bit();
    pub const SET_DEBUG_LOGGING: u32 = ANY & !Fatal.bit();
    pub const FREE_INSTANCE: u32 = ANY & !StepInProgress.bit();
    pub const SETUP_EXPERIMENT: u32 = Instantiated.bit();
    pub const ENTER_INITIALIZATION_MODE: u32 = Instantiated.bit();
    pub const EXIT_INITIALIZATION_MODE: u32 = InitializationMode.bit();
    pub const TERMINATE: u32 = StepComplete.bit() | StepFailed.bit();
    pub const RESET: u32 = Instantiated.bit()
        | InitializationMode.bit()
        | StepComplete.bit()
        | StepFailed.bit()
        | StepCanceled.bit()
        | Terminated.bit()
        | Error.bit();
    pub const GET: u32 = InitializationMode.bit()
        | StepComplete.bit()
        | StepFailed.bit()
        | StepCanceled.bit()
        | Terminated.bit()
        | Error.bit();
    pub const SET: u32 = Instantiated.bit() | InitializationMode.bit() | StepComplete.bit();
    pub const FMU_STATE: u32 = RESET;
    pub const DIRECTIONAL_DERIVATIVE: u32 = GET & !Instantiated.bit();
    pub const SET_INPUT_DERIVATIVES: u32 = SET;
    pub const GET_OUTPUT_DERIVATIVES: u32 =
        StepComplete.bit() | StepFailed.bit() | StepCanceled.bit() | Terminated.bit() | Error.bit();
    pub const DO_STEP: u32 = StepComplete.bit();
    pub const CANCEL_STEP: u32 = StepInProgress.bit();
    pub const GET_STATUS: u32 = StepComplete.bit()
        | StepInProgress.bit()
        | StepFailed.bit()
        | StepCanceled.bit()
        | Terminated.bit();
}

/// Outcome of an instance operation, mapped to fmi2Status by the exports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    Ok,
    Warning,
    Discard,
    Error,
    Fatal,
}

/// The model-specific half of an instance, behind a trait object so one library can hold
/// several models and pick one by GUID.
pub trait SlaveOps {
    fn info(&self) -> &'static ModelInfo;
    fn store(&self) -> &Store;
    fn store_mut(&mut self) -> &mut Store;
    fn initialize(&mut self, log: &mut dyn Log) -> Result<(), String>;
    fn update_outputs(&mut self, log: &mut dyn Log);
    fn max_internal_step_s(&self) -> f64;
    fn step(&mut self, time_s: f64, dt_s: f64, log: &mut dyn Log) -> Result<(), StepError>;
    fn step_n(
        &mut self,
        time_s: f64,
        dt_s: f64,
        n: u64,
        log: &mut dyn Log,
    ) -> Result<(), (u64, StepError)>;
    fn reset(&mut self);
    fn snapshot(&self) -> Box<dyn Any>;
    fn restore(&mut self, snapshot: &dyn Any) -> bool;
    fn serialize(&self) -> Result<Vec<u8>, String>;
    fn deserialize(&mut self, bytes: &[u8]) -> Result<(), String>;
}

pub struct Slave<M: Model> {
    model: M,
    store: Store,
    pristine: M,
}

impl<M: Model> Slave<M> {
    pub fn new(model: M) -> Slave<M> {
        Slave {
            store: Store::with_start_values(M::info()),
            pristine: model.clone(),
            model,
        }
    }
    pub fn model(&self) -> &M {
        &self.model
    }
}

#[derive(Deserialize)]
struct SerializedSlave<M> {
    model: M,
    store: Store,
}

#[derive(Serialize)]
struct SerializedSlaveRef<'a, M> {
    model: &'a M,
    store: &'a Store,
}

impl<M: Model> SlaveOps for Slave<M> {
    fn info(&self) -> &'static ModelInfo {
        M::info()
    }
    fn store(&self) -> &Store {
        &self.store
    }
    fn store_mut(&mut self) -> &mut Store {
        &mut self.store
    }
    fn initialize(&mut self, log: &mut dyn Log) -> Result<(), String> {
        self.model.initialize(&mut self.store, log)
    }
    fn update_outputs(&mut self, log: &mut dyn Log) {
        self.model.update_outputs(&mut self.store, log)
    }
    fn max_internal_step_s(&self) -> f64 {
        self.model.max_internal_step_s(&self.store)
    }
    fn step(&mut self, time_s: f64, dt_s: f64, log: &mut dyn Log) -> Result<(), StepError> {
        self.model.step(&mut self.store, time_s, dt_s, log)
    }
    fn step_n(
        &mut self,
        time_s: f64,
        dt_s: f64,
        n: u64,
        log: &mut dyn Log,
    ) -> Result<(), (u64, StepError)> {
        self.model.step_n(&mut self.store, time_s, dt_s, n, log)
    }
    fn reset(&mut self) {
        self.model = self.pristine.clone();
        self.store = Store::with_start_values(M::info());
    }
    fn snapshot(&self) -> Box<dyn Any> {
        Box::new((self.model.clone(), self.store.clone()))
    }
    fn restore(&mut self, snapshot: &dyn Any) -> bool {
        match snapshot.downcast_ref::<(M, Store)>() {
            Some((m, s)) => {
                self.model = m.clone();
                self.store = s.clone();
                true
            }
            None => false,
        }
    }
    fn serialize(&self) -> Result<Vec<u8>, String> {
        bincode::serialize(&SerializedSlaveRef {
            model: &self.model,
            store: &self.store,
        })
        .map_err(|e| format!("cannot serialize the model state: {e}"))
    }
    fn deserialize(&mut self, bytes: &[u8]) -> Result<(), String> {
        let s: SerializedSlave<M> = bincode::deserialize(bytes)
            .map_err(|e| format!("the serialized model state does not decode: {e}"))?;
        let info = M::info();
        if s.store.real.len() != info.n_real
            || s.store.integer.len() != info.n_integer
            || s.store.boolean.len() != info.n_boolean
            || s.store.string.len() != info.n_string
        {
            return Err("the serialized state has the wrong number of variables".into());
        }
        // fmi2DoStep scans only the computed variables for NaN and infinity: parameters and
        // inputs are checked where they enter, which for a deserialized state is here.
        if !all_finite(&s.store.real[info.n_computed_real..]) {
            return Err("the serialized state holds a non-finite parameter or input".into());
        }
        self.model = s.model;
        self.store = s.store;
        Ok(())
    }
}

/// A snapshot taken by fmi2GetFMUstate.
pub struct FmuState {
    pub guid: &'static str,
    pub time: f64,
    pub state: State,
    pub last_successful_time: f64,
    pub slave: Box<dyn Any>,
}

pub const STATE_MAGIC: &[u8; 8] = b"HEVFMUST";
pub const STATE_FORMAT_VERSION: u32 = 1;

pub struct Instance {
    pub name: String,
    /// The model's variable table (kept here: asking the boxed slave costs a virtual call
    /// per value in every get and set).
    info: &'static ModelInfo,
    pub state: State,
    pub logger: Logger,
    pub slave: Box<dyn SlaveOps>,
    pub time: f64,
    pub start_time: f64,
    pub stop_time: Option<f64>,
    pub last_successful_time: f64,
    /// Inputs or parameters changed since the outputs were last computed.
    pub dirty: bool,
    /// Keeps the strings returned by fmi2GetString alive until the next call.
    pub string_buffers: Vec<std::ffi::CString>,
    /// Per kind (Real, Integer, Boolean): the last batch of references `set_values` accepted.
    accepted: [AcceptedBatch; 3],
    /// The last fmi2DoStep's split: (step size, internal step, number of internal steps, their size).
    last_split: Option<(f64, f64, u64, f64)>,
}

/// A batch of value references that `set_values` accepted, and the state it accepted them in.
/// Hosts set the same references every step, and whether a reference exists, has the kind and
/// may be set depends on the reference and the state only: the same batch in the same state
/// needs only the checks of the values (finite). Batches with a parameter (which has a range)
/// are not remembered.
#[derive(Default)]
struct AcceptedBatch {
    state: Option<State>,
    vrs: Vec<u32>,
    slots: Vec<usize>,
}

impl AcceptedBatch {
    /// The slots of `vrs` if they are the batch accepted in `state`.
    #[inline]
    fn slots_for(&self, state: State, vrs: &[u32]) -> Option<&[usize]> {
        // Compared element by element: the slices are short, a call to `bcmp` costs more.
        let same = self.state == Some(state)
            && self.vrs.len() == vrs.len()
            && self.vrs.iter().zip(vrs).all(|(a, b)| a == b);
        same.then_some(self.slots.as_slice())
    }
}

/// No NaN or infinity in `xs`. `x * 0` is 0 for a finite `x` and NaN otherwise, and NaN
/// survives addition: two independent sums without an early exit make a loop of one SSE2
/// multiply-add per pair. (Four sums unrolled to eight values per pass, with scalar tails,
/// cost more on the 6 to 44 computed Reals an FMU here scans.)
fn all_finite(xs: &[f64]) -> bool {
    let mut acc = [0.0f64; 2];
    let pairs = xs.chunks_exact(2);
    let rest = pairs.remainder();
    for c in pairs {
        acc[0] += c[0] * 0.0;
        acc[1] += c[1] * 0.0;
    }
    for &x in rest {
        acc[0] += x * 0.0;
    }
    acc[0] + acc[1] == 0.0
}

/// `v` may be set in `state` to `x` (finite, and within the range of a parameter); the checks
/// of `Instance::check_settable` and `check_range` without their messages.
#[inline]
fn settable_fast(state: State, v: &VariableInfo, x: f64) -> bool {
    let settable = match state {
        State::Instantiated | State::InitializationMode => v.settable_before_init(),
        State::StepComplete => v.settable_between_steps(),
        _ => false,
    };
    let in_range = v.causality != Causality::Parameter
        || !(v.min.map(|m| x < m).unwrap_or(false) || v.max.map(|m| x > m).unwrap_or(false));
    settable && x.is_finite() && in_range
}

/// Relative tolerance on `currentCommunicationPoint`: a host that accumulates `t += h` drifts by
/// a few ulps per step, which must not count as a wrong time.
const TIME_TOLERANCE: f64 = 1e-8;
/// Guard against a communication step that would need absurdly many internal steps.
const MAX_INTERNAL_STEPS_PER_CALL: f64 = 1e8;

impl Instance {
    pub fn new(name: &str, logger: Logger, slave: Box<dyn SlaveOps>) -> Instance {
        Instance {
            name: name.to_string(),
            info: slave.info(),
            state: State::Instantiated,
            logger,
            slave,
            time: 0.0,
            start_time: 0.0,
            stop_time: None,
            last_successful_time: 0.0,
            dirty: true,
            string_buffers: Vec::new(),
            accepted: Default::default(),
            last_split: None,
        }
    }

    pub fn info(&self) -> &'static ModelInfo {
        self.info
    }

    fn fail(&mut self, fname: &str, msg: &str) -> Status {
        self.logger.error(&format!("{fname}: {msg}"));
        Status::Error
    }

    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Status {
        if !start.is_finite() || stop.map(|s| !s.is_finite() || s < start).unwrap_or(false) {
            return self.fail(
                "fmi2SetupExperiment",
                &format!("invalid time interval start={start} stop={stop:?}"),
            );
        }
        self.start_time = start;
        self.time = start;
        self.last_successful_time = start;
        self.stop_time = stop;
        Status::Ok
    }

    pub fn enter_initialization_mode(&mut self) -> Status {
        self.state = State::InitializationMode;
        self.time = self.start_time;
        self.dirty = true;
        Status::Ok
    }

    /// Inlined test, out-of-line work: between steps the outputs are current (fmi2DoStep
    /// computed them), and every get asks.
    #[inline(always)]
    fn ensure_initialized_values(&mut self, fname: &str) -> Status {
        if !self.dirty {
            return Status::Ok;
        }
        self.compute_values(fname)
    }

    #[inline(never)]
    fn compute_values(&mut self, fname: &str) -> Status {
        let result = if self.state == State::InitializationMode {
            self.slave.initialize(&mut self.logger)
        } else {
            self.slave.update_outputs(&mut self.logger);
            Ok(())
        };
        match result {
            Ok(()) => {
                self.dirty = false;
                Status::Ok
            }
            Err(e) => self.fail(fname, &e),
        }
    }

    pub fn exit_initialization_mode(&mut self) -> Status {
        match self.slave.initialize(&mut self.logger) {
            Ok(()) => {
                self.dirty = false;
                self.state = State::StepComplete;
                self.last_successful_time = self.time;
                Status::Ok
            }
            Err(e) => self.fail("fmi2ExitInitializationMode", &e),
        }
    }

    pub fn terminate(&mut self) -> Status {
        self.state = State::Terminated;
        Status::Ok
    }

    pub fn reset(&mut self) -> Status {
        self.slave.reset();
        self.logger.clear_warned();
        self.state = State::Instantiated;
        self.time = 0.0;
        self.start_time = 0.0;
        self.stop_time = None;
        self.last_successful_time = 0.0;
        self.dirty = true;
        Status::Ok
    }

    fn lookup(
        &mut self,
        fname: &str,
        vr: u32,
        kind: Kind,
    ) -> Result<&'static VariableInfo, Status> {
        match self.info().variable_by_vr(vr) {
            Some(v) if v.kind == kind => Ok(v),
            Some(v) => Err(self.fail(
                fname,
                &format!(
                    "value reference {vr} is `{}` of type {:?}, not {kind:?}",
                    v.name, v.kind
                ),
            )),
            None => Err(self.fail(
                fname,
                &format!(
                    "unknown value reference {vr} for {}",
                    self.info().model_name
                ),
            )),
        }
    }

    /// Check the FMI rules for setting `v` in the current state.
    fn check_settable(&mut self, fname: &str, v: &VariableInfo) -> Result<(), Status> {
        let ok = match self.state {
            State::Instantiated | State::InitializationMode => v.settable_before_init(),
            State::StepComplete => v.settable_between_steps(),
            _ => false,
        };
        if ok {
            return Ok(());
        }
        let why = if v.variability == Variability::Constant {
            "is a constant and can never be set".to_string()
        } else if matches!(
            v.causality,
            Causality::Output | Causality::Local | Causality::CalculatedParameter
        ) {
            format!("is a calculated {:?} and cannot be set", v.causality).to_lowercase()
        } else if v.causality == Causality::Parameter && v.variability == Variability::Fixed {
            "is a fixed parameter and can only be set before fmi2ExitInitializationMode".to_string()
        } else {
            format!("cannot be set in state {:?}", self.state)
        };
        Err(self.fail(
            fname,
            &format!("`{}` (vr {}) {why}", v.name, v.value_reference),
        ))
    }

    fn check_range(&mut self, fname: &str, v: &VariableInfo, x: f64) -> Result<(), Status> {
        if v.causality != Causality::Parameter {
            return Ok(()); // inputs are clamped by the model, with a warning
        }
        let below = v.min.map(|m| x < m).unwrap_or(false);
        let above = v.max.map(|m| x > m).unwrap_or(false);
        if below || above {
            return Err(self.fail(
                fname,
                &format!(
                    "`{}` = {x}{} is outside its range [{}, {}]",
                    v.name,
                    // A dimensionless "1" after the value reads as a second number.
                    match v.unit {
                        Some(u) if u != "1" => format!(" {u}"),
                        _ => String::new(),
                    },
                    v.min.map(|m| m.to_string()).unwrap_or("-inf".into()),
                    v.max.map(|m| m.to_string()).unwrap_or("inf".into())
                ),
            ));
        }
        Ok(())
    }

    /// Set `values` at `vrs` through `write`. The values are checked and written in one pass
    /// that formats nothing; from the first one that fails on, each is checked again by
    /// `lookup`, `check_settable` and `check_range`, which report why.
    fn set_values<T: Copy>(
        &mut self,
        fname: &str,
        kind: Kind,
        vrs: &[u32],
        values: &[T],
        as_f64: impl Fn(T) -> f64,
        write: impl Fn(&mut Store, usize, T),
    ) -> Status {
        let n = vrs.len().min(values.len());
        let (vrs, values) = (&vrs[..n], &values[..n]);
        let info = self.info;
        let state = self.state;
        let memo = &mut self.accepted[kind as usize];
        if let Some(slots) = memo.slots_for(state, vrs) {
            if values.iter().all(|&x| as_f64(x).is_finite()) {
                let store = self.slave.store_mut();
                for (&slot, &x) in slots.iter().zip(values) {
                    write(store, slot, x);
                }
                self.dirty = true;
                return Status::Ok;
            }
        }
        memo.state = None;
        memo.vrs.clear();
        memo.slots.clear();
        let mut done = 0;
        let mut parameters = false;
        {
            let store = self.slave.store_mut();
            while done < n {
                let x = values[done];
                match info.variable_by_vr(vrs[done]) {
                    Some(v) if v.kind == kind && settable_fast(state, v, as_f64(x)) => {
                        write(store, v.slot, x);
                        memo.slots.push(v.slot);
                        parameters |= v.causality == Causality::Parameter;
                    }
                    _ => break,
                }
                done += 1;
            }
        }
        if done == n && !parameters {
            memo.state = Some(state);
            memo.vrs.extend_from_slice(vrs);
        }
        for k in done..n {
            let (vr, x) = (vrs[k], values[k]);
            let xf = as_f64(x);
            let v = match self.lookup(fname, vr, kind) {
                Ok(v) => v,
                Err(s) => return s,
            };
            if let Err(s) = self.check_settable(fname, v) {
                return s;
            }
            if !xf.is_finite() {
                return self.fail(
                    fname,
                    &format!("`{}` = {xf} is not a finite number", v.name),
                );
            }
            if let Err(s) = self.check_range(fname, v, xf) {
                return s;
            }
            write(self.slave.store_mut(), v.slot, x);
        }
        self.dirty = true;
        Status::Ok
    }

    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Status {
        self.set_values(
            "fmi2SetReal",
            Kind::Real,
            vrs,
            values,
            |x| x,
            |st, slot, x| st.real[slot] = x,
        )
    }

    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Status {
        self.set_values(
            "fmi2SetInteger",
            Kind::Integer,
            vrs,
            values,
            |x| x as f64,
            |st, slot, x| st.integer[slot] = x,
        )
    }

    pub fn set_boolean(&mut self, vrs: &[u32], values: &[i32]) -> Status {
        // Booleans have no range; 0.0 keeps the shared check's range test out of the way.
        self.set_values(
            "fmi2SetBoolean",
            Kind::Boolean,
            vrs,
            values,
            |_| 0.0,
            |st, slot, x| st.boolean[slot] = x != 0,
        )
    }

    pub fn set_string(&mut self, vrs: &[u32], values: &[Option<String>]) -> Status {
        const F: &str = "fmi2SetString";
        for (&vr, x) in vrs.iter().zip(values) {
            let v = match self.lookup(F, vr, Kind::String) {
                Ok(v) => v,
                Err(s) => return s,
            };
            if let Err(s) = self.check_settable(F, v) {
                return s;
            }
            match x {
                Some(x) => self.slave.store_mut().string[v.slot] = x.clone(),
                None => return self.fail(F, &format!("`{}`: NULL or non-UTF-8 string", v.name)),
            }
        }
        self.dirty = true;
        Status::Ok
    }

    /// Copy the values at `vrs` out through `read`, after bringing the outputs up to date; an
    /// unknown or wrongly typed reference is reported by `lookup`.
    fn get_values<T>(
        &mut self,
        fname: &str,
        kind: Kind,
        vrs: &[u32],
        out: &mut [T],
        read: impl Fn(&Store, usize) -> T,
    ) -> Status {
        let s = self.ensure_initialized_values(fname);
        if s != Status::Ok {
            return s;
        }
        let info = self.info;
        let store = self.slave.store();
        for (&vr, o) in vrs.iter().zip(out.iter_mut()) {
            match info.variable_by_vr(vr) {
                Some(v) if v.kind == kind => *o = read(store, v.slot),
                _ => return self.lookup(fname, vr, kind).err().unwrap_or(Status::Error),
            }
        }
        Status::Ok
    }

    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Status {
        self.get_values("fmi2GetReal", Kind::Real, vrs, out, |st, slot| {
            st.real[slot]
        })
    }

    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Status {
        self.get_values("fmi2GetInteger", Kind::Integer, vrs, out, |st, slot| {
            st.integer[slot]
        })
    }

    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [i32]) -> Status {
        self.get_values("fmi2GetBoolean", Kind::Boolean, vrs, out, |st, slot| {
            st.boolean[slot] as i32
        })
    }

    pub fn get_string(&mut self, vrs: &[u32]) -> Result<Vec<String>, Status> {
        const F: &str = "fmi2GetString";
        let s = self.ensure_initialized_values(F);
        if s != Status::Ok {
            return Err(s);
        }
        let mut out = Vec::with_capacity(vrs.len());
        for &vr in vrs {
            let v = self.lookup(F, vr, Kind::String)?;
            out.push(self.slave.store().string[v.slot].clone());
        }
        Ok(out)
    }

    pub fn do_step(&mut self, t: f64, h: f64) -> Status {
        const F: &str = "fmi2DoStep";
        if !t.is_finite() || !h.is_finite() {
            return self.fail(F, &format!("non-finite arguments t={t} h={h}"));
        }
        if h <= 0.0 {
            return self.fail(F, &format!("communicationStepSize must be > 0, got {h}"));
        }
        let tol = TIME_TOLERANCE * self.time.abs().max(1.0);
        if (t - self.time).abs() > tol {
            return self.fail(
                F,
                &format!(
                    "currentCommunicationPoint {t} is not the model time {}",
                    self.time
                ),
            );
        }
        if let Some(stop) = self.stop_time {
            if t + h > stop + TIME_TOLERANCE * stop.abs().max(1.0) {
                return self.fail(
                    F,
                    &format!("the step to {} goes beyond the stop time {stop}", t + h),
                );
            }
        }
        let hmax = self.slave.max_internal_step_s();
        if !(hmax.is_finite() && hmax > 0.0) {
            return self.fail(F, &format!("invalid internal step {hmax} s"));
        }
        // A host steps with the same size every time: the split of the last step is reused
        // (the same arithmetic on the same operands, so the same n and dt).
        let (n, dt) = match self.last_split {
            Some((h0, hmax0, n, dt)) if h0 == h && hmax0 == hmax => (n, dt),
            _ => {
                let n = (h / hmax - 1e-9).ceil().max(1.0);
                if n > MAX_INTERNAL_STEPS_PER_CALL {
                    return self.fail(
                        F,
                        &format!("a step of {h} s would need {n:e} internal steps of {hmax} s"),
                    );
                }
                let n = n as u64;
                let dt = h / n as f64;
                self.last_split = Some((h, hmax, n, dt));
                (n, dt)
            }
        };
        self.logger.warned_in_call = false;
        // One call for the whole communication step: the model reads its inputs once, not
        // once per internal step (the time of step i is `t + dt * i` either way).
        if let Err((i, err)) = self.slave.step_n(t, dt, n, &mut self.logger) {
            let ti = t + dt * i as f64;
            match err {
                StepError::Discard(msg) => {
                    self.last_successful_time = ti;
                    self.time = ti;
                    self.state = State::StepFailed;
                    self.logger.log(
                        fmi_sys::fmi2::fmi2Status_fmi2Discard,
                        super::logger::CAT_WARNING,
                        &format!("{F}: step discarded at t = {ti} s: {msg}"),
                    );
                    return Status::Discard;
                }
                StepError::Error(msg) => {
                    return self.fail(F, &format!("at t = {ti} s: {msg}"));
                }
            }
        }
        self.time = t + h;
        self.slave.update_outputs(&mut self.logger);
        self.dirty = false;
        if let Some(v) = self.first_non_finite() {
            self.last_successful_time = t;
            self.state = State::StepFailed;
            self.logger.log(
                fmi_sys::fmi2::fmi2Status_fmi2Discard,
                super::logger::CAT_WARNING,
                &format!(
                    "{F}: `{}` became non-finite during the step to {} s",
                    v,
                    t + h
                ),
            );
            return Status::Discard;
        }
        self.last_successful_time = self.time;
        if self.logger.warned_in_call {
            Status::Warning
        } else {
            Status::Ok
        }
    }

    /// The first Real the model computes (output, local, calculated parameter) that is NaN or
    /// infinite. Parameters and inputs are not scanned: fmi2SetReal refused non-finite values
    /// for them, start values are finite, and a model only writes the variables it computes
    /// (`every_xml_variable_is_handled_by_its_model` checks that it never writes a parameter
    /// or input). The computed ones hold the first slots, so this is one pass over a slice.
    fn first_non_finite(&self) -> Option<&'static str> {
        let store = self.slave.store();
        let info = self.info();
        // Every slot of the slice belongs to a computed Real variable: one pass over the
        // values settles the common case without touching the variable table.
        if all_finite(&store.real[..info.n_computed_real]) {
            return None;
        }
        info.variables
            .iter()
            .find(|v| {
                v.kind == Kind::Real
                    && v.slot < info.n_computed_real
                    && !store.real[v.slot].is_finite()
            })
            .map(|v| v.name)
    }

    pub fn get_fmu_state(&mut self) -> FmuState {
        FmuState {
            guid: self.info().guid,
            time: self.time,
            state: self.state,
            last_successful_time: self.last_successful_time,
            slave: self.slave.snapshot(),
        }
    }

    pub fn set_fmu_state(&mut self, st: &FmuState) -> Status {
        if st.guid != self.info().guid || !self.slave.restore(st.slave.as_ref()) {
            return self.fail("fmi2SetFMUstate", "the FMU state belongs to another model");
        }
        self.time = st.time;
        self.state = st.state;
        self.last_successful_time = st.last_successful_time;
        self.dirty = true;
        Status::Ok
    }

    /// Layout: magic, format version, GUID, time, FMI state, last successful time, payload
    /// length, payload, FNV-1a checksum of everything before it.
    pub fn serialize_state(&mut self, st: &FmuState) -> Result<Vec<u8>, Status> {
        // Serialize the snapshot, not the live instance: restore it into a scratch copy.
        let live = self.slave.snapshot();
        if !self.slave.restore(st.slave.as_ref()) {
            return Err(self.fail(
                "fmi2SerializeFMUstate",
                "the FMU state belongs to another model",
            ));
        }
        let payload = self.slave.serialize();
        self.slave.restore(live.as_ref());
        let payload = match payload {
            Ok(p) => p,
            Err(e) => return Err(self.fail("fmi2SerializeFMUstate", &e)),
        };
        let mut out = Vec::with_capacity(payload.len() + 96);
        out.extend_from_slice(STATE_MAGIC);
        out.extend_from_slice(&STATE_FORMAT_VERSION.to_le_bytes());
        let guid = self.info().guid.as_bytes();
        out.extend_from_slice(&(guid.len() as u32).to_le_bytes());
        out.extend_from_slice(guid);
        out.extend_from_slice(&st.time.to_le_bytes());
        out.push(st.state as u8);
        out.extend_from_slice(&st.last_successful_time.to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&payload);
        let sum = fnv1a(&out);
        out.extend_from_slice(&sum.to_le_bytes());
        Ok(out)
    }

    pub fn deserialize_state(&mut self, bytes: &[u8]) -> Result<FmuState, Status> {
        const F: &str = "fmi2DeSerializeFMUstate";
        let parsed = parse_state_blob(bytes, self.info().guid);
        let (time, state, last, payload) = match parsed {
            Ok(p) => p,
            Err(e) => return Err(self.fail(F, &e)),
        };
        let live = self.slave.snapshot();
        if let Err(e) = self.slave.deserialize(payload) {
            self.slave.restore(live.as_ref());
            return Err(self.fail(F, &e));
        }
        let snap = self.slave.snapshot();
        self.slave.restore(live.as_ref());
        Ok(FmuState {
            guid: self.info().guid,
            time,
            state,
            last_successful_time: last,
            slave: snap,
        })
    }
}

fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or_else(|| format!("truncated FMU state: {} bytes", self.bytes.len()))?;
        let s = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
}

type ParsedState<'a> = (f64, State, f64, &'a [u8]);

fn parse_state_blob<'a>(bytes: &'a [u8], guid: &str) -> Result<ParsedState<'a>, String> {
    let mut r = Reader { bytes, pos: 0 };
    if r.take(8)? != STATE_MAGIC {
        return Err("not an hevfmu FMU state (bad magic)".into());
    }
    let version = r.u32()?;
    if version != STATE_FORMAT_VERSION {
        return Err(format!(
            "FMU state format version {version} is not supported (expected {STATE_FORMAT_VERSION})"
        ));
    }
    let glen = r.u32()? as usize;
    if glen > 256 {
        return Err("corrupt FMU state (GUID length)".into());
    }
    let g = r.take(glen)?;
    if g != guid.as_bytes() {
        return Err(format!(
            "the FMU state was saved by a different model (GUID {}), this is {guid}",
            String::from_utf8_lossy(g)
        ));
    }
    let time = r.f64()?;
    let state = match r.take(1)?[0] {
        0 => State::Instantiated,
        1 => State::InitializationMode,
        2 => State::StepComplete,
        4 => State::StepFailed,
        5 => State::StepCanceled,
        6 => State::Terminated,
        7 => State::Error,
        s => return Err(format!("corrupt FMU state (FMI state {s})")),
    };
    let last = r.f64()?;
    let plen = usize::try_from(r.u64()?).map_err(|_| "corrupt FMU state (length)".to_string())?;
    let payload = r.take(plen)?;
    let body_end = r.pos;
    let sum = r.u64()?;
    if r.pos != bytes.len() {
        return Err(format!(
            "FMU state has {} trailing bytes",
            bytes.len() - r.pos
        ));
    }
    if fnv1a(&bytes[..body_end]) != sum {
        return Err("FMU state checksum mismatch (corrupt data)".into());
    }
    Ok((time, state, last, payload))
}

/// Build an instance of model `M` (used by the exports and by Rust tests).
pub fn new_slave<M: Model>(resources: &Resources) -> Result<Box<dyn SlaveOps>, String> {
    Ok(Box::new(Slave::new(M::instantiate(resources)?)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::driver::Driver;
    use std::cell::Cell;
    use std::rc::Rc;

    /// The driver FMU, with one output overwritten by `bad` in every output update once
    /// `armed` is set: a model that computes a NaN or an infinity.
    struct Corrupting {
        inner: Box<dyn SlaveOps>,
        output: &'static str,
        bad: f64,
        armed: Rc<Cell<bool>>,
    }

    impl SlaveOps for Corrupting {
        fn info(&self) -> &'static ModelInfo {
            self.inner.info()
        }
        fn store(&self) -> &Store {
            self.inner.store()
        }
        fn store_mut(&mut self) -> &mut Store {
            self.inner.store_mut()
        }
        fn initialize(&mut self, log: &mut dyn Log) -> Result<(), String> {
            self.inner.initialize(log)
        }
        fn update_outputs(&mut self, log: &mut dyn Log) {
            self.inner.update_outputs(log);
            if self.armed.get() {
                let slot = self.info().variable_by_name(self.output).unwrap().slot;
                self.inner.store_mut().real[slot] = self.bad;
            }
        }
        fn max_internal_step_s(&self) -> f64 {
            self.inner.max_internal_step_s()
        }
        fn step(&mut self, t: f64, dt: f64, log: &mut dyn Log) -> Result<(), StepError> {
            self.inner.step(t, dt, log)
        }
        fn step_n(
            &mut self,
            t: f64,
            dt: f64,
            n: u64,
            log: &mut dyn Log,
        ) -> Result<(), (u64, StepError)> {
            self.inner.step_n(t, dt, n, log)
        }
        fn reset(&mut self) {
            self.inner.reset()
        }
        fn snapshot(&self) -> Box<dyn Any> {
            self.inner.snapshot()
        }
        fn restore(&mut self, snapshot: &dyn Any) -> bool {
            self.inner.restore(snapshot)
        }
        fn serialize(&self) -> Result<Vec<u8>, String> {
            self.inner.serialize()
        }
        fn deserialize(&mut self, bytes: &[u8]) -> Result<(), String> {
            self.inner.deserialize(bytes)
        }
    }

    /// fmi2DoStep does not scan parameters and inputs, so a serialized state that would bring
    /// a NaN or infinity into one is refused when it is deserialized.
    #[test]
    fn a_deserialized_non_finite_parameter_or_input_is_refused() {
        let res = Resources::embedded(&Driver::resource_files());
        let info = <Driver as Model>::info();
        for v in info.variables.iter().filter(|v| v.kind == Kind::Real) {
            let mut slave = Slave::new(Driver::instantiate(&res).unwrap());
            let mut store = slave.store.clone();
            store.real[v.slot] = f64::NAN;
            let bytes = bincode::serialize(&SerializedSlaveRef {
                model: &slave.model,
                store: &store,
            })
            .unwrap();
            let r = slave.deserialize(&bytes);
            assert_eq!(r.is_err(), v.is_model_input(), "{}: {r:?}", v.name);
        }
    }

    /// fmi2DoStep scans only the computed variables; a NaN or infinity in any of them is
    /// still reported (fmi2Discard, a logger message naming it) on the step that produced it.
    #[test]
    fn a_non_finite_output_discards_the_step_that_produced_it() {
        let info = <Driver as Model>::info();
        let outputs: Vec<&str> = info
            .variables
            .iter()
            .filter(|v| v.kind == Kind::Real && v.causality == Causality::Output)
            .map(|v| v.name)
            .collect();
        assert!(!outputs.is_empty());
        for &output in &outputs {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let res = Resources::embedded(&Driver::resource_files());
                let armed = Rc::new(Cell::new(false));
                let slave = Corrupting {
                    inner: new_slave::<Driver>(&res).unwrap(),
                    output,
                    bad,
                    armed: armed.clone(),
                };
                let logger = Logger::new(None, std::ptr::null_mut(), "t", true);
                let mut inst = Instance::new("t", logger, Box::new(slave));
                assert_eq!(inst.setup_experiment(0.0, None), Status::Ok);
                assert_eq!(inst.enter_initialization_mode(), Status::Ok);
                assert_eq!(inst.exit_initialization_mode(), Status::Ok);
                let h = 0.01;
                for k in 0..3 {
                    assert_eq!(inst.do_step(k as f64 * h, h), Status::Ok, "{output}");
                }
                armed.set(true);
                assert_eq!(
                    inst.do_step(3.0 * h, h),
                    Status::Discard,
                    "{output} = {bad}"
                );
                assert_eq!(inst.state, State::StepFailed);
                let (_, msg) = inst.logger.history.last().unwrap();
                assert!(
                    msg.contains(&format!("`{output}` became non-finite")),
                    "{output}: {msg}"
                );
            }
        }
    }

    #[test]
    fn all_finite_finds_any_nan_or_infinity_at_any_position() {
        for n in 0..11 {
            let mut xs: Vec<f64> = (0..n).map(|k| k as f64 - 3.5).collect();
            xs.iter_mut().take(1).for_each(|x| *x = -0.0);
            assert!(all_finite(&xs), "{xs:?}");
            for k in 0..n {
                for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let mut ys = xs.clone();
                    ys[k] = bad;
                    assert!(!all_finite(&ys), "{ys:?}");
                }
            }
        }
        assert!(all_finite(&[f64::MAX, f64::MIN_POSITIVE, -f64::MAX]));
    }
}
