//! Loading an FMI 2.0 co-simulation FMU (any vendor's) from its unpacked folder with libloading.

use fmi_sys::fmi2::*;
use std::collections::HashMap;
use std::ffi::CString;
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarType {
    Real,
    Integer,
    Boolean,
    String,
}

#[derive(Clone, Debug)]
pub struct VarDesc {
    pub name: String,
    pub vr: u32,
    pub ty: VarType,
    pub causality: String,
    pub variability: String,
    pub unit: Option<String>,
    pub start: Option<String>,
    /// The `min` and `max` attributes of a Real or Integer variable.
    pub min: Option<f64>,
    pub max: Option<f64>,
}

/// One effect of the plant's catalogue, declared in the modelDescription under
/// `VendorAnnotations/Tool[@name="hevfmu"]/Effects/Effect`: switched on by the Boolean parameter
/// `flag`, with physical Real `parameters`, acting on `signals`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct EffectDesc {
    pub name: String,
    pub flag: String,
    pub parameters: Vec<String>,
    /// Parameters whose change is exactly this effect (the model uses only their sum with the
    /// effect's parameter), from the optional `same_physics_as` attribute.
    pub same_physics_as: Vec<String>,
    pub signals: Vec<String>,
    pub description: String,
    /// Causes outside the catalogue that leave the same trace in the signals (the optional
    /// `resembles` attribute): what a finding of this effect cannot rule out.
    pub resembles: String,
}

/// A named set of effects (`Presets/Preset`).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct PresetDesc {
    pub name: String,
    pub effects: Vec<String>,
}

#[derive(Clone, Debug)]
pub struct ModelDescription {
    pub model_name: String,
    pub guid: String,
    pub model_identifier: String,
    pub variables: Vec<VarDesc>,
    pub by_name: HashMap<String, usize>,
    pub default_stop_time: Option<f64>,
    pub default_step: Option<f64>,
    /// The effect catalogue (empty when the FMU declares none).
    pub effects: Vec<EffectDesc>,
    pub presets: Vec<PresetDesc>,
}

impl ModelDescription {
    pub fn var(&self, name: &str) -> Option<&VarDesc> {
        self.by_name.get(name).map(|&i| &self.variables[i])
    }
}

pub fn parse_model_description(text: &str, file: &str) -> Result<ModelDescription, String> {
    let doc = roxmltree::Document::parse(text).map_err(|e| format!("{file}: {e}"))?;
    let root = doc.root_element();
    if root.tag_name().name() != "fmiModelDescription"
        || root.attribute("fmiVersion") != Some("2.0")
    {
        return Err(format!("{file}: not an FMI 2.0 modelDescription"));
    }
    let cs = root
        .children()
        .find(|n| n.has_tag_name("CoSimulation"))
        .ok_or_else(|| format!("{file}: the FMU does not support co-simulation"))?;
    let mut variables = Vec::new();
    let mut by_name = HashMap::new();
    if let Some(mv) = root.children().find(|n| n.has_tag_name("ModelVariables")) {
        for sv in mv.children().filter(|n| n.has_tag_name("ScalarVariable")) {
            let name = sv.attribute("name").unwrap_or_default().to_string();
            let vr = sv
                .attribute("valueReference")
                .and_then(|s| s.parse().ok())
                .ok_or_else(|| format!("{file}: variable {name} has no valid valueReference"))?;
            let Some(t) = sv.children().find(|n| n.is_element()) else {
                continue;
            };
            let ty = match t.tag_name().name() {
                "Real" => VarType::Real,
                "Integer" | "Enumeration" => VarType::Integer,
                "Boolean" => VarType::Boolean,
                "String" => VarType::String,
                _ => continue,
            };
            by_name.insert(name.clone(), variables.len());
            variables.push(VarDesc {
                name,
                vr,
                ty,
                causality: sv.attribute("causality").unwrap_or("local").to_string(),
                variability: sv
                    .attribute("variability")
                    .unwrap_or("continuous")
                    .to_string(),
                unit: t.attribute("unit").map(str::to_string),
                start: t.attribute("start").map(str::to_string),
                min: t.attribute("min").and_then(|x| x.trim().parse().ok()),
                max: t.attribute("max").and_then(|x| x.trim().parse().ok()),
            });
        }
    }
    let de = root
        .children()
        .find(|n| n.has_tag_name("DefaultExperiment"));
    let num = |a: &str| de.and_then(|d| d.attribute(a)).and_then(|s| s.parse().ok());
    let (effects, presets) = parse_effects(&root);
    Ok(ModelDescription {
        model_name: root.attribute("modelName").unwrap_or_default().to_string(),
        guid: root.attribute("guid").unwrap_or_default().to_string(),
        model_identifier: cs
            .attribute("modelIdentifier")
            .ok_or_else(|| format!("{file}: CoSimulation has no modelIdentifier"))?
            .to_string(),
        variables,
        by_name,
        default_stop_time: num("stopTime"),
        default_step: num("stepSize"),
        effects,
        presets,
    })
}

/// The hevfmu effect catalogue and presets from `VendorAnnotations` (empty when absent).
fn parse_effects(root: &roxmltree::Node) -> (Vec<EffectDesc>, Vec<PresetDesc>) {
    let words = |s: Option<&str>| -> Vec<String> {
        s.unwrap_or_default()
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|w| !w.is_empty())
            .map(str::to_string)
            .collect()
    };
    let mut effects = Vec::new();
    let mut presets = Vec::new();
    let tools = root
        .children()
        .filter(|n| n.has_tag_name("VendorAnnotations"))
        .flat_map(|v| v.children())
        .filter(|n| n.has_tag_name("Tool") && n.attribute("name") == Some("hevfmu"));
    for tool in tools {
        for group in tool.children().filter(|n| n.is_element()) {
            for e in group.children().filter(|n| n.is_element()) {
                match (group.tag_name().name(), e.tag_name().name()) {
                    ("Effects", "Effect") => {
                        let name = e.attribute("name").unwrap_or_default().to_string();
                        effects.push(EffectDesc {
                            flag: e
                                .attribute("flag")
                                .map(str::to_string)
                                .unwrap_or_else(|| format!("effect_{name}")),
                            name,
                            parameters: words(e.attribute("parameters")),
                            same_physics_as: words(e.attribute("same_physics_as")),
                            signals: words(e.attribute("signals")),
                            description: e.attribute("description").unwrap_or_default().to_string(),
                            resembles: e.attribute("resembles").unwrap_or_default().to_string(),
                        })
                    }
                    ("Presets", "Preset") => presets.push(PresetDesc {
                        name: e.attribute("name").unwrap_or_default().to_string(),
                        effects: words(e.attribute("effects")),
                    }),
                    _ => {}
                }
            }
        }
    }
    (effects, presets)
}

/// The FMI functions the runner calls, resolved once.
struct Api {
    instantiate: unsafe extern "C" fn(
        fmi2String,
        fmi2Type,
        fmi2String,
        fmi2String,
        *const fmi2CallbackFunctions,
        fmi2Boolean,
        fmi2Boolean,
    ) -> fmi2Component,
    free_instance: unsafe extern "C" fn(fmi2Component),
    setup_experiment: unsafe extern "C" fn(
        fmi2Component,
        fmi2Boolean,
        fmi2Real,
        fmi2Real,
        fmi2Boolean,
        fmi2Real,
    ) -> fmi2Status,
    enter_init: unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    exit_init: unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    terminate: unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    reset: unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    get_real: unsafe extern "C" fn(
        fmi2Component,
        *const fmi2ValueReference,
        usize,
        *mut fmi2Real,
    ) -> fmi2Status,
    get_integer: unsafe extern "C" fn(
        fmi2Component,
        *const fmi2ValueReference,
        usize,
        *mut fmi2Integer,
    ) -> fmi2Status,
    get_boolean: unsafe extern "C" fn(
        fmi2Component,
        *const fmi2ValueReference,
        usize,
        *mut fmi2Boolean,
    ) -> fmi2Status,
    set_real: unsafe extern "C" fn(
        fmi2Component,
        *const fmi2ValueReference,
        usize,
        *const fmi2Real,
    ) -> fmi2Status,
    set_integer: unsafe extern "C" fn(
        fmi2Component,
        *const fmi2ValueReference,
        usize,
        *const fmi2Integer,
    ) -> fmi2Status,
    set_boolean: unsafe extern "C" fn(
        fmi2Component,
        *const fmi2ValueReference,
        usize,
        *const fmi2Boolean,
    ) -> fmi2Status,
    set_string: unsafe extern "C" fn(
        fmi2Component,
        *const fmi2ValueReference,
        usize,
        *const fmi2String,
    ) -> fmi2Status,
    do_step: unsafe extern "C" fn(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean) -> fmi2Status,
}

/// One instantiated FMU. Dropping it terminates and frees the instance, then unloads the library.
pub struct Fmu {
    pub name: String,
    pub md: ModelDescription,
    pub dir: PathBuf,
    api: Api,
    c: fmi2Component,
    // Kept alive while `c` lives; dropped last.
    _lib: libloading::Library,
    initialized: bool,
    terminated: bool,
    /// Time every get and set call (see [`Fmu::time_calls`]); their ticks add up here.
    time_calls: bool,
    call_ticks: std::cell::Cell<u64>,
}

pub fn status_name(s: fmi2Status) -> &'static str {
    match s {
        0 => "fmi2OK",
        1 => "fmi2Warning",
        2 => "fmi2Discard",
        3 => "fmi2Error",
        4 => "fmi2Fatal",
        5 => "fmi2Pending",
        _ => "unknown status",
    }
}

/// A failed FMI call, with what the host needs to report it.
#[derive(Debug)]
pub struct CallError {
    pub function: &'static str,
    pub status: fmi2Status,
}

fn check(function: &'static str, status: fmi2Status) -> Result<(), CallError> {
    if status <= fmi2Status_fmi2Warning {
        Ok(())
    } else {
        Err(CallError { function, status })
    }
}

impl Fmu {
    /// Load and instantiate the FMU unpacked in `dir` as instance `name`.
    pub fn load(dir: &Path, name: &str, logging_on: bool) -> Result<Fmu, String> {
        let md_path = dir.join("modelDescription.xml");
        let text = std::fs::read_to_string(&md_path)
            .map_err(|e| format!("cannot read {}: {e}", md_path.display()))?;
        let md = parse_model_description(&text, &md_path.display().to_string())?;
        let lib_path = dir
            .join("binaries")
            .join("linux64")
            .join(format!("{}.so", md.model_identifier));
        let lib = load_library(&lib_path)?;
        macro_rules! sym {
            ($n:literal) => {
                *unsafe { lib.get($n) }.map_err(|e| {
                    format!(
                        "{}: missing FMI function {}: {e}",
                        lib_path.display(),
                        String::from_utf8_lossy(&$n[..$n.len() - 1])
                    )
                })?
            };
        }
        let api = Api {
            instantiate: sym!(b"fmi2Instantiate\0"),
            free_instance: sym!(b"fmi2FreeInstance\0"),
            setup_experiment: sym!(b"fmi2SetupExperiment\0"),
            enter_init: sym!(b"fmi2EnterInitializationMode\0"),
            exit_init: sym!(b"fmi2ExitInitializationMode\0"),
            terminate: sym!(b"fmi2Terminate\0"),
            reset: sym!(b"fmi2Reset\0"),
            get_real: sym!(b"fmi2GetReal\0"),
            get_integer: sym!(b"fmi2GetInteger\0"),
            get_boolean: sym!(b"fmi2GetBoolean\0"),
            set_real: sym!(b"fmi2SetReal\0"),
            set_integer: sym!(b"fmi2SetInteger\0"),
            set_boolean: sym!(b"fmi2SetBoolean\0"),
            set_string: sym!(b"fmi2SetString\0"),
            do_step: sym!(b"fmi2DoStep\0"),
        };
        let resources = dir.join("resources");
        let uri = path_to_uri(&resources);
        let c_name = CString::new(name).map_err(|_| "instance name contains NUL".to_string())?;
        let c_guid = CString::new(md.guid.clone()).map_err(|_| "GUID contains NUL".to_string())?;
        let c_uri = CString::new(uri).map_err(|_| "path contains NUL".to_string())?;
        let callbacks = Box::new(fmi2CallbackFunctions {
            logger: Some(fmi_sys::fmi2::logger::callback_logger_handler),
            allocateMemory: Some(alloc_cb),
            freeMemory: Some(free_cb),
            stepFinished: None,
            componentEnvironment: std::ptr::null_mut(),
        });
        // Older FMUs keep the pointer to the callbacks: leak one small struct per instance.
        let callbacks: &'static fmi2CallbackFunctions = Box::leak(callbacks);
        let c = unsafe {
            (api.instantiate)(
                c_name.as_ptr(),
                fmi2Type_fmi2CoSimulation,
                c_guid.as_ptr(),
                c_uri.as_ptr(),
                callbacks,
                0,
                logging_on as fmi2Boolean,
            )
        };
        if c.is_null() {
            return Err(format!(
                "{name}: fmi2Instantiate of {} returned NULL (see the FMU's log messages above)",
                md.model_name
            ));
        }
        Ok(Fmu {
            name: name.to_string(),
            md,
            dir: dir.to_path_buf(),
            api,
            c,
            _lib: lib,
            initialized: false,
            terminated: false,
            time_calls: false,
            call_ticks: std::cell::Cell::new(0),
        })
    }

    pub fn setup_and_enter_init(&mut self, start: f64, stop: Option<f64>) -> Result<(), CallError> {
        unsafe {
            check(
                "fmi2SetupExperiment",
                (self.api.setup_experiment)(
                    self.c,
                    0,
                    0.0,
                    start,
                    stop.is_some() as i32,
                    stop.unwrap_or(0.0),
                ),
            )?;
            check("fmi2EnterInitializationMode", (self.api.enter_init)(self.c))
        }
    }
    pub fn exit_init(&mut self) -> Result<(), CallError> {
        unsafe { check("fmi2ExitInitializationMode", (self.api.exit_init)(self.c))? };
        self.initialized = true;
        Ok(())
    }
    #[inline]
    pub fn get_real(&self, vrs: &[u32], out: &mut [f64]) -> Result<(), CallError> {
        debug_assert_eq!(vrs.len(), out.len());
        self.timed(|| unsafe {
            check(
                "fmi2GetReal",
                (self.api.get_real)(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()),
            )
        })
    }
    #[inline]
    pub fn get_integer(&self, vrs: &[u32], out: &mut [i32]) -> Result<(), CallError> {
        self.timed(|| unsafe {
            check(
                "fmi2GetInteger",
                (self.api.get_integer)(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()),
            )
        })
    }
    #[inline]
    pub fn get_boolean(&self, vrs: &[u32], out: &mut [i32]) -> Result<(), CallError> {
        self.timed(|| unsafe {
            check(
                "fmi2GetBoolean",
                (self.api.get_boolean)(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()),
            )
        })
    }
    #[inline]
    pub fn set_real(&mut self, vrs: &[u32], v: &[f64]) -> Result<(), CallError> {
        self.timed(|| unsafe {
            check(
                "fmi2SetReal",
                (self.api.set_real)(self.c, vrs.as_ptr(), vrs.len(), v.as_ptr()),
            )
        })
    }
    #[inline]
    pub fn set_integer(&mut self, vrs: &[u32], v: &[i32]) -> Result<(), CallError> {
        self.timed(|| unsafe {
            check(
                "fmi2SetInteger",
                (self.api.set_integer)(self.c, vrs.as_ptr(), vrs.len(), v.as_ptr()),
            )
        })
    }
    #[inline]
    pub fn set_boolean(&mut self, vrs: &[u32], v: &[i32]) -> Result<(), CallError> {
        self.timed(|| unsafe {
            check(
                "fmi2SetBoolean",
                (self.api.set_boolean)(self.c, vrs.as_ptr(), vrs.len(), v.as_ptr()),
            )
        })
    }
    pub fn set_string(&mut self, vr: u32, v: &str) -> Result<(), CallError> {
        let s = CString::new(v).map_err(|_| CallError {
            function: "fmi2SetString",
            status: fmi2Status_fmi2Error,
        })?;
        let p = s.as_ptr();
        unsafe { check("fmi2SetString", (self.api.set_string)(self.c, &vr, 1, &p)) }
    }
    /// Count the time-stamp-counter ticks spent inside every get and set call from now on
    /// (`hevfmu bench`'s split of the exchange: the FMUs' interface against the runner's own
    /// code). fmi2DoStep is timed by the master, not here.
    pub fn time_calls(&mut self, on: bool) {
        self.time_calls = on;
        self.call_ticks.set(0);
    }

    /// Ticks inside the get and set calls since [`Fmu::time_calls`] switched timing on.
    pub fn call_ticks(&self) -> u64 {
        self.call_ticks.get()
    }

    #[inline(always)]
    fn timed<R>(&self, call: impl FnOnce() -> R) -> R {
        if !self.time_calls {
            return call();
        }
        let t0 = ticks();
        let r = call();
        self.call_ticks
            .set(self.call_ticks.get() + ticks().wrapping_sub(t0));
        r
    }

    #[inline]
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), CallError> {
        unsafe { check("fmi2DoStep", (self.api.do_step)(self.c, t, h, 1)) }
    }
    pub fn terminate(&mut self) -> Result<(), CallError> {
        self.terminated = true;
        unsafe { check("fmi2Terminate", (self.api.terminate)(self.c)) }
    }
    /// fmi2Reset: back to the state after instantiation (start values, not initialised), so one
    /// instance can be set up and run again without unpacking and instantiating anew.
    pub fn reset(&mut self) -> Result<(), CallError> {
        unsafe { check("fmi2Reset", (self.api.reset)(self.c))? };
        self.initialized = false;
        self.terminated = false;
        Ok(())
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe {
            if self.initialized && !self.terminated {
                (self.api.terminate)(self.c);
            }
            (self.api.free_instance)(self.c);
        }
    }
}

unsafe extern "C" fn alloc_cb(n: usize, size: usize) -> *mut std::ffi::c_void {
    libc_calloc(n, size)
}
unsafe extern "C" fn free_cb(p: *mut std::ffi::c_void) {
    libc_free(p)
}
extern "C" {
    #[link_name = "calloc"]
    fn libc_calloc(n: usize, size: usize) -> *mut std::ffi::c_void;
    #[link_name = "free"]
    fn libc_free(p: *mut std::ffi::c_void);
}

/// Load an FMU binary. FMUs made by pythonfmu expect the host process to provide libpython's
/// symbols; when the binary asks for them, load the Python 3 shared library globally and retry.
fn load_library(path: &Path) -> Result<libloading::Library, String> {
    // SAFETY: loading an FMU runs its initialisers; that is what hosting an FMU means.
    match unsafe { libloading::Library::new(path) } {
        Ok(l) => Ok(l),
        Err(e)
            if e.to_string().contains("undefined symbol: _Py")
                || e.to_string().contains("undefined symbol: Py") =>
        {
            let py = find_libpython().ok_or_else(|| {
                format!(
                    "cannot load {}: it needs libpython (an FMU made with pythonfmu?) and no Python 3 shared library was found; set HEVFMU_LIBPYTHON",
                    path.display()
                )
            })?;
            // SAFETY: as above; RTLD_GLOBAL makes libpython's symbols visible to the FMU.
            let lib = unsafe {
                libloading::os::unix::Library::open(
                    Some(&py),
                    libloading::os::unix::RTLD_NOW | libloading::os::unix::RTLD_GLOBAL,
                )
            }
            .map_err(|e| {
                format!(
                    "cannot load {} (needed by {}): {e}",
                    py.display(),
                    path.display()
                )
            })?;
            // Stays loaded for the life of the process, as the Python interpreter must.
            std::mem::forget(lib);
            unsafe { libloading::Library::new(path) }
                .map_err(|e| format!("cannot load {}: {e}", path.display()))
        }
        Err(e) => Err(format!("cannot load {}: {e}", path.display())),
    }
}

fn find_libpython() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("HEVFMU_LIBPYTHON") {
        return Some(PathBuf::from(p));
    }
    let out = std::process::Command::new("python3")
        .args([
            "-c",
            "import sysconfig,os;print(os.path.join(sysconfig.get_config_var('LIBDIR') or '', sysconfig.get_config_var('LDLIBRARY') or ''))",
        ])
        .output()
        .ok()?;
    let p = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
    p.is_file().then_some(p)
}

pub fn path_to_uri(path: &Path) -> String {
    let abs = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    let mut s = String::from("file://");
    for b in abs.to_string_lossy().bytes() {
        match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'/' | b'-' | b'_' | b'.' | b'~' => {
                s.push(b as char)
            }
            _ => s.push_str(&format!("%{b:02X}")),
        }
    }
    s
}

/// Messages of hosted FMUs arrive through fmi-sys' C shim as `log` records; print them.
pub struct StderrLogger {
    pub verbose: bool,
}

impl log::Log for StderrLogger {
    fn enabled(&self, m: &log::Metadata) -> bool {
        self.verbose || m.level() <= log::Level::Warn
    }
    fn log(&self, r: &log::Record) {
        if self.enabled(r.metadata()) {
            eprintln!("[{}] {}: {}", r.target(), r.level(), r.args());
        }
    }
    fn flush(&self) {}
}

/// A cheap monotonic counter for the profiles. Reading the clock (`Instant::now`, a vDSO
/// clock_gettime) around each of the three fmi2DoStep calls of a communication step cost
/// about as much as the exchange it was measuring; the x86-64 time-stamp counter (constant
/// rate on every CPU this runs on) reads in a few nanoseconds. Only ratios of ticks are used.
#[inline(always)]
pub fn ticks() -> u64 {
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: RDTSC has no preconditions; it only reads the counter.
        #[allow(unused_unsafe)]
        unsafe {
            core::arch::x86_64::_rdtsc()
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        static START: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
        START
            .get_or_init(std::time::Instant::now)
            .elapsed()
            .as_nanos() as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn effect_catalogue_is_parsed_and_empty_when_absent() {
        let xml = r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="g">
          <CoSimulation modelIdentifier="M"/>
          <VendorAnnotations><Tool name="other"><Effects><Effect name="x"/></Effects></Tool>
          <Tool name="hevfmu"><Effects>
            <Effect name="driveline_compliance" flag="effect_driveline_compliance"
              parameters="driveline_stiffness driveline_damping" signals="acceleration jerk speed"
              description="half-shaft torsion"/>
          </Effects><Presets><Preset name="paper" effects="aero_drag rolling_speed_dependence"/>
          </Presets></Tool></VendorAnnotations>
          <ModelVariables>
            <ScalarVariable name="k" valueReference="1" causality="parameter" variability="fixed">
              <Real unit="N.m/rad" min="100" max="1e6" start="2e4"/></ScalarVariable>
          </ModelVariables></fmiModelDescription>"#;
        let md = parse_model_description(xml, "m.xml").unwrap();
        assert_eq!(md.effects.len(), 1);
        let e = &md.effects[0];
        assert_eq!(e.name, "driveline_compliance");
        assert_eq!(e.flag, "effect_driveline_compliance");
        assert_eq!(e.parameters, ["driveline_stiffness", "driveline_damping"]);
        assert_eq!(e.signals, ["acceleration", "jerk", "speed"]);
        assert_eq!(
            md.presets[0].effects,
            ["aero_drag", "rolling_speed_dependence"]
        );
        let k = md.var("k").unwrap();
        assert_eq!((k.min, k.max), (Some(100.0), Some(1e6)));
        let bare = xml.replace("hevfmu", "nobody");
        assert!(parse_model_description(&bare, "m.xml")
            .unwrap()
            .effects
            .is_empty());
    }
}
