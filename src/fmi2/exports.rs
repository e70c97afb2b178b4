//! The exported `fmi2*` C functions: the only place that touches raw pointers.
//!
//! Every entry point: looks the instance up in the registry of live instances (so a stale or
//! foreign pointer, or a double free, is refused instead of dereferenced), checks the call
//! against the allowed-state mask, checks pointers and array sizes, runs the call inside
//! `catch_unwind` (no panic crosses the FFI boundary) and maps the outcome to `fmi2Status`.

// Every exported function has the same safety contract, stated once here: pointer arguments
// are either NULL (refused with an error) or valid for the sizes the FMI 2.0 standard gives them.
#![allow(clippy::missing_safety_doc)]

use super::instance::{mask, FmuState, Instance, State, Status};
use super::logger::Logger;
use super::resources::{open_resources, uri_to_path};
use fmi_sys::fmi2::*;
use std::collections::HashSet;
use std::ffi::{c_char, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

static LIVE_INSTANCES: Mutex<Option<HashSet<usize>>> = Mutex::new(None);
static LIVE_STATES: Mutex<Option<HashSet<usize>>> = Mutex::new(None);

fn registry_insert(reg: &Mutex<Option<HashSet<usize>>>, p: usize) {
    let mut g = reg.lock().unwrap_or_else(|e| e.into_inner());
    g.get_or_insert_with(HashSet::new).insert(p);
}
fn registry_contains(reg: &Mutex<Option<HashSet<usize>>>, p: usize) -> bool {
    let g = reg.lock().unwrap_or_else(|e| e.into_inner());
    g.as_ref().map(|s| s.contains(&p)).unwrap_or(false)
}
fn registry_remove(reg: &Mutex<Option<HashSet<usize>>>, p: usize) -> bool {
    let mut g = reg.lock().unwrap_or_else(|e| e.into_inner());
    if std::ptr::eq(reg, &LIVE_INSTANCES) {
        // Forget the remembered instance under the same lock that frees it (see LAST_LIVE).
        let _ = LAST_LIVE.compare_exchange(p, 0, Ordering::SeqCst, Ordering::SeqCst);
    }
    g.as_mut().map(|s| s.remove(&p)).unwrap_or(false)
}

/// The instance most recently found in the registry, so that the many calls a host makes on
/// the same instance per step need neither the registry lock nor a hash look-up. It is only
/// set while holding the registry lock after the pointer was found there, and cleared under
/// that lock when the pointer is freed, so it never names a freed instance. (A thread-local
/// cache cost a `__tls_get_addr` call per FMI call in a dynamically loaded library.)
static LAST_LIVE: AtomicUsize = AtomicUsize::new(0);

/// Inlined: the remembered-instance test is a load and a compare, cheaper than the call to it
/// (every get, set and step goes through here); the registry look-up stays out of line.
#[inline(always)]
fn instance_is_live(p: usize) -> bool {
    (p != 0 && LAST_LIVE.load(Ordering::Acquire) == p) || instance_is_registered(p)
}

#[inline(never)]
fn instance_is_registered(p: usize) -> bool {
    let g = LIVE_INSTANCES.lock().unwrap_or_else(|e| e.into_inner());
    let live = g.as_ref().map(|s| s.contains(&p)).unwrap_or(false);
    if live {
        LAST_LIVE.store(p, Ordering::Release);
    }
    live
}

fn to_fmi(s: Status) -> fmi2Status {
    match s {
        Status::Ok => fmi2Status_fmi2OK,
        Status::Warning => fmi2Status_fmi2Warning,
        Status::Discard => fmi2Status_fmi2Discard,
        Status::Error => fmi2Status_fmi2Error,
        Status::Fatal => fmi2Status_fmi2Fatal,
    }
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".into()
    }
}

/// Run `f` on the live instance `c` if the current state allows `fname`.
fn with_instance(
    c: fmi2Component,
    fname: &str,
    allowed: u32,
    f: impl FnOnce(&mut Instance) -> Status,
) -> fmi2Status {
    if c.is_null() || !instance_is_live(c as usize) {
        return unknown_instance(c, fname);
    }
    // SAFETY: the pointer was created by Box::into_raw in fmi2Instantiate and is still registered.
    let inst = unsafe { &mut *(c as *mut Instance) };
    if allowed & inst.state.bit() == 0 {
        return illegal_call_sequence(inst, fname);
    }
    let result = catch_unwind(AssertUnwindSafe(|| f(inst)));
    let status = match result {
        Ok(s) => s,
        Err(p) => {
            let msg = panic_message(p.as_ref());
            inst.logger
                .error(&format!("{fname}: internal error (panic caught): {msg}"));
            Status::Error
        }
    };
    match status {
        Status::Error => inst.state = State::Error,
        Status::Fatal => inst.state = State::Fatal,
        _ => {}
    }
    to_fmi(status)
}

// The two refusals of `with_instance` stay out of line: formatting their messages inline made
// every get, set and step save more registers and spill its arguments on entry.
#[cold]
#[inline(never)]
fn unknown_instance(c: fmi2Component, fname: &str) -> fmi2Status {
    eprintln!("hevfmu: {fname} called with an unknown or freed instance pointer {c:p}");
    fmi2Status_fmi2Error
}

#[cold]
#[inline(never)]
fn illegal_call_sequence(inst: &mut Instance, fname: &str) -> fmi2Status {
    inst.logger.error(&format!(
        "{fname}: illegal call sequence: not allowed in state {:?}",
        inst.state
    ));
    // FMI 2.0 section 2.1.3: after fmi2Error only get, reset, set-state and free remain.
    if inst.state != State::Fatal {
        inst.state = State::Error;
    }
    fmi2Status_fmi2Error
}

/// Slices from C arrays, refusing NULL where the length is non-zero.
unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts(p, n))
    }
}
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts_mut(p, n))
    }
}

#[cold]
#[inline(never)]
fn null_arg(inst: &mut Instance, fname: &str, what: &str) -> Status {
    inst.logger
        .error(&format!("{fname}: argument {what} is NULL"));
    Status::Error
}

unsafe fn c_str(p: fmi2String) -> Option<String> {
    if p.is_null() {
        None
    } else {
        CStr::from_ptr(p).to_str().ok().map(|s| s.to_string())
    }
}

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    logging_on: fmi2Boolean,
    n_categories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    with_instance(c, "fmi2SetDebugLogging", mask::SET_DEBUG_LOGGING, |inst| {
        let Some(cats) = slice(categories, n_categories) else {
            return null_arg(inst, "fmi2SetDebugLogging", "categories");
        };
        let mut names = Vec::with_capacity(cats.len());
        for &p in cats {
            match c_str(p) {
                Some(s) => names.push(s),
                None => return null_arg(inst, "fmi2SetDebugLogging", "categories[i]"),
            }
        }
        match inst.logger.set_debug_logging(logging_on != 0, &names) {
            Ok(()) => Status::Ok,
            Err(e) => {
                inst.logger.error(&format!("fmi2SetDebugLogging: {e}"));
                Status::Error
            }
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: fmi2String,
    fmu_type: fmi2Type,
    fmu_guid: fmi2String,
    fmu_resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    logging_on: fmi2Boolean,
) -> fmi2Component {
    let r = catch_unwind(AssertUnwindSafe(|| {
        instantiate(
            instance_name,
            fmu_type,
            fmu_guid,
            fmu_resource_location,
            functions,
            logging_on,
        )
    }));
    match r {
        Ok(p) => p,
        Err(p) => {
            eprintln!(
                "hevfmu: fmi2Instantiate: internal error (panic caught): {}",
                panic_message(p.as_ref())
            );
            std::ptr::null_mut()
        }
    }
}

unsafe fn instantiate(
    instance_name: fmi2String,
    fmu_type: fmi2Type,
    fmu_guid: fmi2String,
    fmu_resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    logging_on: fmi2Boolean,
) -> fmi2Component {
    if functions.is_null() {
        eprintln!("hevfmu: fmi2Instantiate: functions is NULL");
        return std::ptr::null_mut();
    }
    // FMI 2.0.1+: the callback struct need not outlive this call, so copy what we use.
    let cb = &*functions;
    let name = c_str(instance_name).unwrap_or_default();
    let mut logger = Logger::new(cb.logger, cb.componentEnvironment, &name, logging_on != 0);
    if instance_name.is_null() || name.is_empty() {
        logger.error("fmi2Instantiate: instanceName must be a non-empty string");
        return std::ptr::null_mut();
    }
    if fmu_type != fmi2Type_fmi2CoSimulation {
        logger.error("fmi2Instantiate: this FMU supports co-simulation only (fmuType must be fmi2CoSimulation)");
        return std::ptr::null_mut();
    }
    let Some(guid) = c_str(fmu_guid) else {
        logger.error("fmi2Instantiate: fmuGUID is NULL");
        return std::ptr::null_mut();
    };
    let Some(entry) = crate::models::find_by_guid(&guid) else {
        let known: Vec<String> = crate::models::REGISTRY
            .iter()
            .map(|e| format!("{} {}", (e.info)().model_name, (e.info)().guid))
            .collect();
        logger.error(&format!(
            "fmi2Instantiate: unknown GUID {guid}; this library provides {}",
            known.join(", ")
        ));
        return std::ptr::null_mut();
    };
    let info = (entry.info)();
    let Some(location) = c_str(fmu_resource_location) else {
        logger.error(&format!(
            "fmi2Instantiate: fmuResourceLocation is NULL; {} needs its resources/ folder",
            info.model_name
        ));
        return std::ptr::null_mut();
    };
    let resources = match uri_to_path(&location)
        .and_then(|dir| open_resources(&dir, info.model_name, info.guid))
    {
        Ok(r) => r,
        Err(e) => {
            logger.error(&format!("fmi2Instantiate: {e}"));
            return std::ptr::null_mut();
        }
    };
    let slave = match (entry.new_slave)(&resources) {
        Ok(s) => s,
        Err(e) => {
            logger.error(&format!(
                "fmi2Instantiate: {} could not be built: {e}",
                info.model_name
            ));
            return std::ptr::null_mut();
        }
    };
    let inst = Box::new(Instance::new(&name, logger, slave));
    let p = Box::into_raw(inst);
    registry_insert(&LIVE_INSTANCES, p as usize);
    p as fmi2Component
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        if c.is_null() {
            return;
        }
        if !registry_remove(&LIVE_INSTANCES, c as usize) {
            eprintln!("hevfmu: fmi2FreeInstance: unknown or already freed instance {c:p}; ignored");
            return;
        }
        drop(Box::from_raw(c as *mut Instance));
    }));
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    _tolerance_defined: fmi2Boolean,
    _tolerance: fmi2Real,
    start_time: fmi2Real,
    stop_time_defined: fmi2Boolean,
    stop_time: fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2SetupExperiment", mask::SETUP_EXPERIMENT, |inst| {
        inst.setup_experiment(start_time, (stop_time_defined != 0).then_some(stop_time))
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    with_instance(
        c,
        "fmi2EnterInitializationMode",
        mask::ENTER_INITIALIZATION_MODE,
        |inst| inst.enter_initialization_mode(),
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    with_instance(
        c,
        "fmi2ExitInitializationMode",
        mask::EXIT_INITIALIZATION_MODE,
        |inst| inst.exit_initialization_mode(),
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2Terminate", mask::TERMINATE, |inst| inst.terminate())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2Reset", mask::RESET, |inst| inst.reset())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2GetReal", mask::GET, |inst| {
        match (slice(vr, nvr), slice_mut(value, nvr)) {
            (Some(v), Some(out)) => inst.get_real(v, out),
            _ => null_arg(inst, "fmi2GetReal", "vr or value"),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    with_instance(c, "fmi2GetInteger", mask::GET, |inst| {
        match (slice(vr, nvr), slice_mut(value, nvr)) {
            (Some(v), Some(out)) => inst.get_integer(v, out),
            _ => null_arg(inst, "fmi2GetInteger", "vr or value"),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    with_instance(c, "fmi2GetBoolean", mask::GET, |inst| {
        match (slice(vr, nvr), slice_mut(value, nvr)) {
            (Some(v), Some(out)) => inst.get_boolean(v, out),
            _ => null_arg(inst, "fmi2GetBoolean", "vr or value"),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    with_instance(c, "fmi2GetString", mask::GET, |inst| {
        let Some(vrs) = slice(vr, nvr) else {
            return null_arg(inst, "fmi2GetString", "vr");
        };
        let Some(out) = slice_mut(value, nvr) else {
            return null_arg(inst, "fmi2GetString", "value");
        };
        match inst.get_string(vrs) {
            Ok(strings) => {
                inst.string_buffers = strings
                    .into_iter()
                    .map(|s| CString::new(s.replace('\0', " ")).unwrap_or_default())
                    .collect();
                for (o, s) in out.iter_mut().zip(&inst.string_buffers) {
                    *o = s.as_ptr();
                }
                Status::Ok
            }
            Err(s) => s,
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2SetReal", mask::SET, |inst| {
        match (slice(vr, nvr), slice(value, nvr)) {
            (Some(v), Some(x)) => inst.set_real(v, x),
            _ => null_arg(inst, "fmi2SetReal", "vr or value"),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    with_instance(c, "fmi2SetInteger", mask::SET, |inst| {
        match (slice(vr, nvr), slice(value, nvr)) {
            (Some(v), Some(x)) => inst.set_integer(v, x),
            _ => null_arg(inst, "fmi2SetInteger", "vr or value"),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    with_instance(c, "fmi2SetBoolean", mask::SET, |inst| {
        match (slice(vr, nvr), slice(value, nvr)) {
            (Some(v), Some(x)) => inst.set_boolean(v, x),
            _ => null_arg(inst, "fmi2SetBoolean", "vr or value"),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    with_instance(c, "fmi2SetString", mask::SET, |inst| {
        match (slice(vr, nvr), slice(value, nvr)) {
            (Some(v), Some(x)) => {
                let s: Vec<Option<String>> = x.iter().map(|&p| c_str(p)).collect();
                inst.set_string(v, &s)
            }
            _ => null_arg(inst, "fmi2SetString", "vr or value"),
        }
    })
}

fn state_from_ptr<'a>(inst: &mut Instance, fname: &str, p: fmi2FMUstate) -> Option<&'a FmuState> {
    if p.is_null() || !registry_contains(&LIVE_STATES, p as usize) {
        inst.logger.error(&format!(
            "{fname}: unknown or freed FMU state pointer {p:p}"
        ));
        return None;
    }
    // SAFETY: registered pointers come from Box::into_raw below and are live.
    Some(unsafe { &*(p as *const FmuState) })
}

fn register_state(st: FmuState) -> fmi2FMUstate {
    let p = Box::into_raw(Box::new(st));
    registry_insert(&LIVE_STATES, p as usize);
    p as fmi2FMUstate
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    with_instance(c, "fmi2GetFMUstate", mask::FMU_STATE, |inst| {
        if state.is_null() {
            return null_arg(inst, "fmi2GetFMUstate", "FMUstate");
        }
        let snap = inst.get_fmu_state();
        let existing = *state;
        if !existing.is_null() && registry_contains(&LIVE_STATES, existing as usize) {
            // FMI: a non-NULL *FMUstate is overwritten in place.
            let slot = &mut *(existing as *mut FmuState);
            *slot = snap;
        } else {
            *state = register_state(snap);
        }
        Status::Ok
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    with_instance(
        c,
        "fmi2SetFMUstate",
        mask::FMU_STATE,
        |inst| match state_from_ptr(inst, "fmi2SetFMUstate", state) {
            Some(st) => inst.set_fmu_state(st),
            None => Status::Error,
        },
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: fmi2Component,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    with_instance(c, "fmi2FreeFMUstate", mask::FMU_STATE, |inst| {
        if state.is_null() {
            return null_arg(inst, "fmi2FreeFMUstate", "FMUstate");
        }
        let p = *state;
        if p.is_null() {
            return Status::Ok;
        }
        if !registry_remove(&LIVE_STATES, p as usize) {
            inst.logger.error(&format!(
                "fmi2FreeFMUstate: unknown or already freed FMU state {p:p}"
            ));
            return Status::Error;
        }
        drop(Box::from_raw(p as *mut FmuState));
        *state = std::ptr::null_mut();
        Status::Ok
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    with_instance(c, "fmi2SerializedFMUstateSize", mask::FMU_STATE, |inst| {
        if size.is_null() {
            return null_arg(inst, "fmi2SerializedFMUstateSize", "size");
        }
        let Some(st) = state_from_ptr(inst, "fmi2SerializedFMUstateSize", state) else {
            return Status::Error;
        };
        match inst.serialize_state(st) {
            Ok(bytes) => {
                *size = bytes.len();
                Status::Ok
            }
            Err(s) => s,
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    state: fmi2FMUstate,
    serialized: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    with_instance(c, "fmi2SerializeFMUstate", mask::FMU_STATE, |inst| {
        let Some(st) = state_from_ptr(inst, "fmi2SerializeFMUstate", state) else {
            return Status::Error;
        };
        let bytes = match inst.serialize_state(st) {
            Ok(b) => b,
            Err(s) => return s,
        };
        if bytes.len() != size {
            inst.logger.error(&format!(
                "fmi2SerializeFMUstate: buffer size {size} differs from fmi2SerializedFMUstateSize {}",
                bytes.len()
            ));
            return Status::Error;
        }
        let Some(out) = slice_mut(serialized as *mut u8, size) else {
            return null_arg(inst, "fmi2SerializeFMUstate", "serializedState");
        };
        out.copy_from_slice(&bytes);
        Status::Ok
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    serialized: *const fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    with_instance(c, "fmi2DeSerializeFMUstate", mask::FMU_STATE, |inst| {
        if state.is_null() {
            return null_arg(inst, "fmi2DeSerializeFMUstate", "FMUstate");
        }
        let Some(bytes) = slice(serialized as *const u8, size) else {
            return null_arg(inst, "fmi2DeSerializeFMUstate", "serializedState");
        };
        match inst.deserialize_state(bytes) {
            Ok(st) => {
                *state = register_state(st);
                Status::Ok
            }
            Err(s) => s,
        }
    })
}

fn unsupported(inst: &mut Instance, fname: &str, why: &str) -> Status {
    inst.logger
        .error(&format!("{fname}: not supported ({why})"));
    Status::Error
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    _v_unknown: *const fmi2ValueReference,
    _n_unknown: usize,
    _v_known: *const fmi2ValueReference,
    _n_known: usize,
    _dv_known: *const fmi2Real,
    _dv_unknown: *mut fmi2Real,
) -> fmi2Status {
    with_instance(
        c,
        "fmi2GetDirectionalDerivative",
        mask::DIRECTIONAL_DERIVATIVE,
        |inst| {
            unsupported(
                inst,
                "fmi2GetDirectionalDerivative",
                "providesDirectionalDerivative=false",
            )
        },
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    with_instance(
        c,
        "fmi2SetRealInputDerivatives",
        mask::SET_INPUT_DERIVATIVES,
        |inst| {
            unsupported(
                inst,
                "fmi2SetRealInputDerivatives",
                "canInterpolateInputs=false",
            )
        },
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    with_instance(
        c,
        "fmi2GetRealOutputDerivatives",
        mask::GET_OUTPUT_DERIVATIVES,
        |inst| {
            unsupported(
                inst,
                "fmi2GetRealOutputDerivatives",
                "maxOutputDerivativeOrder=0",
            )
        },
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    current_communication_point: fmi2Real,
    communication_step_size: fmi2Real,
    _no_set_fmu_state_prior: fmi2Boolean,
) -> fmi2Status {
    with_instance(c, "fmi2DoStep", mask::DO_STEP, |inst| {
        inst.do_step(current_communication_point, communication_step_size)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2CancelStep", mask::CANCEL_STEP, |inst| {
        unsupported(inst, "fmi2CancelStep", "canRunAsynchronuously=false")
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(
    c: fmi2Component,
    _kind: fmi2StatusKind,
    _value: *mut fmi2Status,
) -> fmi2Status {
    with_instance(c, "fmi2GetStatus", mask::GET_STATUS, |inst| {
        unsupported(inst, "fmi2GetStatus", "doStep never returns fmi2Pending")
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2GetRealStatus", mask::GET_STATUS, |inst| {
        if value.is_null() {
            return null_arg(inst, "fmi2GetRealStatus", "value");
        }
        if kind == fmi2StatusKind_fmi2LastSuccessfulTime {
            *value = inst.last_successful_time;
            Status::Ok
        } else {
            unsupported(
                inst,
                "fmi2GetRealStatus",
                "only fmi2LastSuccessfulTime is available",
            )
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    _kind: fmi2StatusKind,
    _value: *mut fmi2Integer,
) -> fmi2Status {
    with_instance(c, "fmi2GetIntegerStatus", mask::GET_STATUS, |inst| {
        unsupported(inst, "fmi2GetIntegerStatus", "no integer status is defined")
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    with_instance(c, "fmi2GetBooleanStatus", mask::GET_STATUS, |inst| {
        if value.is_null() {
            return null_arg(inst, "fmi2GetBooleanStatus", "value");
        }
        if kind == fmi2StatusKind_fmi2Terminated {
            // The models never ask the master to stop early.
            *value = fmi2False as fmi2Boolean;
            Status::Ok
        } else {
            unsupported(
                inst,
                "fmi2GetBooleanStatus",
                "only fmi2Terminated is available",
            )
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: fmi2Component,
    _kind: fmi2StatusKind,
    _value: *mut fmi2String,
) -> fmi2Status {
    with_instance(c, "fmi2GetStringStatus", mask::GET_STATUS, |inst| {
        unsupported(inst, "fmi2GetStringStatus", "no pending step")
    })
}
