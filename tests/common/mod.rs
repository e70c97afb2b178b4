//! Helpers for driving the exported C API of the library directly from Rust.
#![allow(dead_code)]

use fmi_sys::fmi2::*;
use hevfmu::fmi2::exports::*;
use hevfmu::fmi2::instance::Instance;
use hevfmu::models::{find_by_name, Entry};
use std::ffi::{CStr, CString};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

pub const OK: fmi2Status = fmi2Status_fmi2OK;
pub const WARNING: fmi2Status = fmi2Status_fmi2Warning;
pub const DISCARD: fmi2Status = fmi2Status_fmi2Discard;
pub const ERROR: fmi2Status = fmi2Status_fmi2Error;

static COUNTER: AtomicUsize = AtomicUsize::new(0);

pub fn entry(model: &str) -> &'static Entry {
    find_by_name(model).unwrap_or_else(|| panic!("model {model} not registered"))
}

/// Unpack what the packager would put into `resources/` into a fresh folder (whose name has a
/// space, to exercise percent-encoding) and return that folder.
pub fn unpack_resources(model: &str) -> PathBuf {
    let n = COUNTER.fetch_add(1, Ordering::SeqCst);
    let root = std::env::temp_dir().join(format!("hevfmu test {}-{model}-{n}", std::process::id()));
    let files = hevfmu::packaging::fmu_files(entry(model), b"not a library");
    for (name, bytes) in files {
        if let Some(rel) = name.strip_prefix("resources/") {
            let p = root.join("resources").join(rel);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(p, bytes).unwrap();
        }
    }
    root.join("resources")
}

pub fn file_uri(path: &Path) -> String {
    let mut s = String::from("file://");
    for b in path.to_string_lossy().bytes() {
        match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'/' | b'-' | b'_' | b'.' | b'~' => {
                s.push(b as char)
            }
            _ => s.push_str(&format!("%{b:02X}")),
        }
    }
    s
}

pub fn callbacks() -> fmi2CallbackFunctions {
    fmi2CallbackFunctions {
        logger: Some(fmi_sys::fmi2::logger::callback_logger_handler),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: std::ptr::null_mut(),
    }
}

pub fn instantiate_at(
    model: &str,
    guid: &str,
    resource_uri: Option<&str>,
    kind: fmi2Type,
) -> fmi2Component {
    let name = CString::new(format!("{model}-test")).unwrap();
    let guid = CString::new(guid).unwrap();
    let uri = resource_uri.map(|u| CString::new(u).unwrap());
    let cb = callbacks();
    unsafe {
        fmi2Instantiate(
            name.as_ptr(),
            kind,
            guid.as_ptr(),
            uri.as_ref().map(|u| u.as_ptr()).unwrap_or(std::ptr::null()),
            &cb,
            0,
            0,
        )
    }
}

pub fn instantiate(model: &str) -> fmi2Component {
    let dir = unpack_resources(model);
    let c = instantiate_at(
        model,
        (entry(model).info)().guid,
        Some(&file_uri(&dir)),
        fmi2Type_fmi2CoSimulation,
    );
    assert!(!c.is_null(), "instantiate {model}");
    c
}

pub fn vr(model: &str, name: &str) -> u32 {
    (entry(model).info)()
        .variable_by_name(name)
        .unwrap_or_else(|| panic!("{model} has no variable {name}"))
        .value_reference
}

pub fn set_real(c: fmi2Component, vr: u32, x: f64) -> fmi2Status {
    unsafe { fmi2SetReal(c, &vr, 1, &x) }
}

pub fn get_real(c: fmi2Component, vr: u32) -> (fmi2Status, f64) {
    let mut x = f64::NAN;
    let s = unsafe { fmi2GetReal(c, &vr, 1, &mut x) };
    (s, x)
}

pub fn get_reals(c: fmi2Component, vrs: &[u32]) -> Vec<f64> {
    let mut out = vec![0.0; vrs.len()];
    let s = unsafe { fmi2GetReal(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
    assert_eq!(s, OK);
    out
}

pub fn init(c: fmi2Component, start: f64) {
    unsafe {
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, start, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(c), OK);
        assert_eq!(fmi2ExitInitializationMode(c), OK);
    }
}

/// Messages the instance has logged (the layer keeps a bounded copy for diagnostics).
pub fn log_history(c: fmi2Component) -> Vec<String> {
    let inst = unsafe { &*(c as *const Instance) };
    inst.logger.history.iter().map(|(_, m)| m.clone()).collect()
}

pub fn clear_log(c: fmi2Component) {
    let inst = unsafe { &mut *(c as *mut Instance) };
    inst.logger.history.clear();
}

pub fn state_name(c: fmi2Component) -> String {
    let inst = unsafe { &*(c as *const Instance) };
    format!("{:?}", inst.state)
}

pub fn c_str(p: *const std::ffi::c_char) -> String {
    unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
}

/// VehicleBody unpacked (as `Fmu::load` takes it) around the cdylib of this very build, so it
/// matches the code under test and no 50 MB debug archive is zipped and unzipped; else
/// dist/VehicleBody.fmu.
pub fn vehicle_body_fmu(dir: &Path) -> PathBuf {
    lone_fmu(dir, "VehicleBody")
}

/// The FMU of `model` (as [`vehicle_body_fmu`]): unpacked in `dir` around this build's cdylib,
/// else `dist/<model>.fmu`.
pub fn lone_fmu(dir: &Path, model: &str) -> PathBuf {
    let lib = this_build_cdylib();
    if lib.exists() {
        let entry = hevfmu::models::find_by_name(model).unwrap();
        let root = dir.join(model);
        for (name, bytes) in hevfmu::packaging::fmu_files(entry, b"") {
            let p = root.join(&name);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            if name.starts_with("binaries/") {
                std::fs::copy(&lib, &p).unwrap();
            } else {
                std::fs::write(&p, bytes).unwrap();
            }
        }
        return root;
    }
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("dist/{model}.fmu"));
    assert!(
        p.exists(),
        "neither {} nor {} exists",
        lib.display(),
        p.display()
    );
    p
}

/// The system `systems/NAME` as a bare `.ssd` in `dir` whose component FMUs wrap the cdylib of
/// this very build (so the system matches the code under test); returns the `.ssd` path.
pub fn system_ssd(dir: &Path, name: &str) -> PathBuf {
    let lib_path = this_build_cdylib();
    let lib = std::fs::read(&lib_path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", lib_path.display()));
    let src = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("systems")
        .join(name);
    let root = dir.join(name);
    let text = std::fs::read_to_string(src.join("SystemStructure.ssd")).unwrap();
    let read = hevfmu::runner::ssd::reader_for_dir(&src);
    let decl = hevfmu::runner::ssd::parse_ssd(&text, name, &read).unwrap();
    std::fs::create_dir_all(root.join("resources")).unwrap();
    for c in &decl.components {
        let model = Path::new(&c.source).file_stem().unwrap().to_str().unwrap();
        let entry = hevfmu::models::find_by_name(model).unwrap();
        let out = root.join(&c.source);
        std::fs::create_dir_all(out.parent().unwrap()).unwrap();
        hevfmu::packaging::write_zip(&out, &hevfmu::packaging::fmu_files(entry, &lib)).unwrap();
    }
    for f in std::fs::read_dir(src.join("resources")).unwrap() {
        let f = f.unwrap().path();
        std::fs::copy(&f, root.join("resources").join(f.file_name().unwrap())).unwrap();
    }
    let ssd = root.join("SystemStructure.ssd");
    std::fs::write(&ssd, text).unwrap();
    ssd
}

/// The cdylib of this build (built if `cargo test` did not).
fn this_build_cdylib() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let lib = exe.parent().unwrap().parent().unwrap().join("libhevfmu.so");
    if !lib.exists() {
        // `cargo test` builds the rlib for integration tests but not always the cdylib: build
        // it (cargo releases its lock while tests run).
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let release = exe
            .parent()
            .and_then(|d| d.parent())
            .and_then(|d| d.file_name())
            .is_some_and(|n| n == "release");
        let mut args = vec!["build", "--lib"];
        if release {
            args.push("--release");
        }
        let _ = std::process::Command::new(cargo)
            .args(&args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .status();
    }
    lib
}

/// A hilly route (distance_m:grade_rad) known to truth and nominal model alike, and on in both
/// (the road_grade sets switch it off in the nominal model and scale it in the truth). On a
/// flat road a rotating inertia is exactly a mass mismatch plus a rolling-coefficient
/// mismatch that cancels the mass's rolling force: only slope forces, which scale with the
/// mass and not with the inertia, tell them apart.
pub const GRADE_TABLE: &str = "0:0,150:0.03,400:-0.02,700:0.04,1000:0,1400:-0.03,2000:0.02,4000:0";

/// What the ParallelHev closed-loop sets measure.
pub const PHEV_SIGNALS: [&str; 6] = [
    "plant.vehicle_speed",
    "plant.acceleration",
    "plant.engine_speed",
    "plant.battery_current",
    "plant.battery_voltage",
    "plant.motor1_current",
];

/// Asserts that the fitted estimate's interval holds `truth`, naming `what` and the fit.
pub fn assert_covers(what: &str, e: &hevfmu::analysis::diagnose::Estimate, truth: f64) {
    assert!(
        e.ci_low <= truth && truth <= e.ci_high,
        "{what}: {truth} not in [{}, {}] (fit {})",
        e.ci_low,
        e.ci_high,
        e.value
    );
}

/// Asserts that no warning puts a signal down to a sensor's calibration (the lead `diagnose`
/// gives when nothing in the catalogue explains a record).
pub fn assert_no_calibration_hint(what: &str, warnings: &[String]) {
    assert!(
        !warnings.iter().any(|w| w.contains("check its calibration")),
        "{what}: {warnings:?}"
    );
}
