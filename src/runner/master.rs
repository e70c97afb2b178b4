//! The co-simulation master: FMUs connected as an SSD says, stepped at a fixed communication
//! step, Gauss-Seidel (in connection order) or Jacobi.

use super::archive::{extract, Limits, TempDir};
use super::exchange::{Exchange, LinkSpec};
use super::fmu::{status_name, ticks, CallError, Fmu, VarType};
use super::ssd::{parse_ssd, reader_for_dir, SystemDecl, Value};
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Algorithm {
    GaussSeidel,
    Jacobi,
}

impl Algorithm {
    /// The name for people (reports); JSON has `gauss-seidel` / `jacobi`.
    pub fn label(self) -> &'static str {
        match self {
            Algorithm::GaussSeidel => "Gauss-Seidel",
            Algorithm::Jacobi => "Jacobi",
        }
    }
}

#[derive(Clone, Debug)]
pub struct Options {
    pub start_time: Option<f64>,
    pub stop_time: Option<f64>,
    pub step_size: f64,
    pub algorithm: Algorithm,
    /// Extra `component.variable` values to apply before initialization (after the .ssv).
    pub overrides: Vec<(String, String)>,
    /// Extra variables to record besides the connected outputs (`component.variable`).
    pub record: Vec<String>,
    pub progress: bool,
    /// Measure the time spent inside the FMUs' fmi2DoStep (for `hevfmu bench`).
    pub profile: bool,
    /// Also measure the time inside every get and set call (with `profile`): the exchange split
    /// into the FMUs' interface and the runner's own code. Costs two counter reads per call.
    pub profile_calls: bool,
    /// Format the results as CSV rows. Off, the values are still recorded every step but no
    /// text is made (`hevfmu bench` measures the simulation, not float formatting).
    pub format_results: bool,
    pub logging_on: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            start_time: None,
            stop_time: None,
            step_size: 0.01,
            algorithm: Algorithm::GaussSeidel,
            overrides: Vec::new(),
            record: Vec::new(),
            progress: true,
            profile: false,
            profile_calls: false,
            format_results: true,
            logging_on: false,
        }
    }
}

/// A connection resolved to value references, with one value buffer.
#[derive(Clone, Debug)]
struct Link {
    from: usize,
    from_vr: u32,
    to: usize,
    to_vr: u32,
    ty: VarType,
}

/// A loaded system ready to run.
pub struct System {
    pub decl: SystemDecl,
    pub fmus: Vec<Fmu>,
    links: Vec<Link>,
    /// Step order (indices into fmus).
    order: Vec<usize>,
    /// Recorded columns: (fmu, vr, type, header).
    columns: Vec<(usize, u32, VarType, String)>,
    // Unpacked archives live as long as the system.
    _dirs: Vec<TempDir>,
}

/// What went wrong during a run, with enough context to act on it.
#[derive(Debug)]
pub struct RunError {
    pub message: String,
    /// Time up to which results were written.
    pub last_time: Option<f64>,
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "{}", self.message)
    }
}

fn call_err(fmu: &Fmu, t: f64, e: CallError) -> String {
    format!(
        "FMU '{}' ({}) returned {} from {} at t = {t} s",
        fmu.name,
        fmu.md.model_name,
        status_name(e.status),
        e.function
    )
}

impl System {
    /// Load `path`: an `.ssp` archive or a bare `.ssd` file (FMUs relative to it).
    pub fn load(path: &Path, opts: &Options) -> Result<System, String> {
        let mut dirs = Vec::new();
        let is_ssd = path.extension().map(|e| e == "ssd").unwrap_or(false);
        let root: PathBuf = if is_ssd {
            path.parent()
                .map(Path::to_path_buf)
                .unwrap_or_else(|| PathBuf::from("."))
        } else {
            let d = TempDir::new("ssp")?;
            extract(path, &d.path, Limits::default())?;
            let p = d.path.clone();
            dirs.push(d);
            p
        };
        let ssd_path = if is_ssd {
            path.to_path_buf()
        } else {
            root.join("SystemStructure.ssd")
        };
        let text = std::fs::read_to_string(&ssd_path).map_err(|e| {
            format!(
                "cannot read {} ({e}); an SSP must contain SystemStructure.ssd",
                ssd_path.display()
            )
        })?;
        let read = reader_for_dir(&root);
        let label = if is_ssd {
            path.display().to_string()
        } else {
            format!("{}!SystemStructure.ssd", path.display())
        };
        let decl = parse_ssd(&text, &label, &read)?;
        let mut fmus = Vec::new();
        for c in &decl.components {
            let rel = super::archive::safe_relative(&c.source).ok_or_else(|| {
                format!(
                    "component {}: source '{}' escapes the system folder",
                    c.name, c.source
                )
            })?;
            let fmu_path = root.join(rel);
            let d = TempDir::new(&format!("fmu-{}", c.name))?;
            extract(&fmu_path, &d.path, Limits::default())
                .map_err(|e| format!("component {}: {e}", c.name))?;
            let fmu = Fmu::load(&d.path, &c.name, opts.logging_on)?;
            dirs.push(d);
            fmus.push(fmu);
        }
        let index = |name: &str| decl.components.iter().position(|c| c.name == name);
        let mut links = Vec::new();
        for conn in &decl.connections {
            let (a, b) = (
                index(&conn.start_element).unwrap(),
                index(&conn.end_element).unwrap(),
            );
            let va = fmus[a].md.var(&conn.start_connector).ok_or_else(|| {
                format!(
                    "connection: {} has no variable '{}'",
                    conn.start_element, conn.start_connector
                )
            })?;
            let vb = fmus[b].md.var(&conn.end_connector).ok_or_else(|| {
                format!(
                    "connection: {} has no variable '{}'",
                    conn.end_element, conn.end_connector
                )
            })?;
            if va.ty != vb.ty {
                return Err(format!(
                    "connection {}.{} -> {}.{} joins a {:?} to a {:?}",
                    conn.start_element,
                    conn.start_connector,
                    conn.end_element,
                    conn.end_connector,
                    va.ty,
                    vb.ty
                ));
            }
            if vb.causality != "input" {
                return Err(format!(
                    "connection target {}.{} is not an input",
                    conn.end_element, conn.end_connector
                ));
            }
            links.push(Link {
                from: a,
                from_vr: va.vr,
                to: b,
                to_vr: vb.vr,
                ty: va.ty,
            });
        }
        // Gauss-Seidel order: components in the order they first start a connection, then the rest.
        let mut order = Vec::new();
        for l in &links {
            if !order.contains(&l.from) {
                order.push(l.from);
            }
        }
        for i in 0..fmus.len() {
            if !order.contains(&i) {
                order.push(i);
            }
        }
        // Record every connected output once, in declaration order, plus what was asked for.
        let mut columns: Vec<(usize, u32, VarType, String)> = Vec::new();
        for l in &links {
            let h = format!(
                "{}.{}",
                fmus[l.from].name,
                var_name(&fmus[l.from], l.from_vr)
            );
            if !columns.iter().any(|c| c.3 == h) {
                columns.push((l.from, l.from_vr, l.ty, h));
            }
        }
        for r in &opts.record {
            let (comp, var) = r
                .split_once('.')
                .ok_or_else(|| format!("--output {r}: expected component.variable"))?;
            let i = index(comp).ok_or_else(|| format!("--output {r}: no component '{comp}'"))?;
            let v = fmus[i]
                .md
                .var(var)
                .ok_or_else(|| format!("--output {r}: {comp} has no variable '{var}'"))?;
            if v.ty == VarType::String {
                return Err(format!("--output {r}: String variables cannot be recorded"));
            }
            if !columns.iter().any(|c| &c.3 == r) {
                columns.push((i, v.vr, v.ty, r.clone()));
            }
        }
        Ok(System {
            decl,
            fmus,
            links,
            order,
            columns,
            _dirs: dirs,
        })
    }

    pub fn column_names(&self) -> Vec<String> {
        self.columns.iter().map(|c| c.3.clone()).collect()
    }

    fn apply(&mut self, comp: usize, var: &str, value: &Value, what: &str) -> Result<(), String> {
        let fmu = &mut self.fmus[comp];
        let v = fmu
            .md
            .var(var)
            .ok_or_else(|| format!("{what}: {} has no variable '{var}'", fmu.name))?
            .clone();
        let fname = fmu.name.clone();
        let bad = |e: CallError| {
            format!(
                "{what}: setting {fname}.{var} failed with {}",
                status_name(e.status)
            )
        };
        let mismatch = || {
            format!(
                "{what}: {fname}.{var} is {:?}; the value {value:?} does not fit",
                v.ty
            )
        };
        match (v.ty, value) {
            (VarType::Real, Value::Real(x)) => fmu.set_real(&[v.vr], &[*x]).map_err(bad),
            (VarType::Real, Value::Integer(x)) => fmu.set_real(&[v.vr], &[*x as f64]).map_err(bad),
            (VarType::Integer, Value::Integer(x)) => {
                let x = i32::try_from(*x).map_err(|_| mismatch())?;
                fmu.set_integer(&[v.vr], &[x]).map_err(bad)
            }
            (VarType::Boolean, Value::Boolean(b)) => {
                fmu.set_boolean(&[v.vr], &[*b as i32]).map_err(bad)
            }
            (VarType::String, Value::String(s)) => fmu.set_string(v.vr, s).map_err(bad),
            _ => Err(mismatch()),
        }
    }

    /// Parse a `--set` text value for variable `comp.var` by its type.
    fn parse_override(&self, name: &str, text: &str) -> Result<(usize, String, Value), String> {
        let (comp, var) = name
            .split_once('.')
            .ok_or_else(|| format!("--set {name}: expected component.variable"))?;
        let i = self
            .decl
            .components
            .iter()
            .position(|c| c.name == comp)
            .ok_or_else(|| format!("--set {name}: no component '{comp}'"))?;
        let v = self.fmus[i]
            .md
            .var(var)
            .ok_or_else(|| format!("--set {name}: {comp} has no variable '{var}'"))?;
        let bad = || format!("--set {name}={text}: not a valid {:?}", v.ty);
        let value = match v.ty {
            VarType::Real => Value::Real(text.parse().map_err(|_| bad())?),
            VarType::Integer => Value::Integer(text.parse().map_err(|_| bad())?),
            VarType::Boolean => Value::Boolean(match text {
                "true" | "1" => true,
                "false" | "0" => false,
                _ => return Err(bad()),
            }),
            VarType::String => Value::String(text.to_string()),
        };
        Ok((i, var.to_string(), value))
    }

    /// Run from start to stop, writing one CSV row per communication point to `out`.
    pub fn run(&mut self, opts: &Options, out: &mut dyn Write) -> Result<RunStats, RunError> {
        let start = opts.start_time.or(self.decl.start_time).unwrap_or(0.0);
        let stop = opts
            .stop_time
            .or(self.decl.stop_time)
            .ok_or_else(|| RunError {
                message: "no stop time: give --stop or a DefaultExperiment".into(),
                last_time: None,
            })?;
        let h = opts.step_size;
        if !(h > 0.0 && h.is_finite() && stop > start) {
            return Err(RunError {
                message: format!("invalid experiment: start {start}, stop {stop}, step {h}"),
                last_time: None,
            });
        }
        let e = |m: String| RunError {
            message: m,
            last_time: None,
        };
        for f in self.fmus.iter_mut() {
            let name = f.name.clone();
            f.setup_and_enter_init(start, Some(stop)).map_err(|err| {
                e(format!(
                    "initializing '{name}': {}",
                    call_err(f, start, err)
                ))
            })?;
        }
        // Parameters: system-level set, then component-level sets, then overrides.
        let params = self.decl.parameters.clone();
        for p in &params {
            let (comp, var) = p.name.split_once('.').ok_or_else(|| {
                e(format!(
                    "system parameter '{}' must be component.variable",
                    p.name
                ))
            })?;
            let i = self
                .decl
                .components
                .iter()
                .position(|c| c.name == comp)
                .ok_or_else(|| {
                    e(format!(
                        "system parameter '{}': no component '{comp}'",
                        p.name
                    ))
                })?;
            self.apply(i, var, &p.value, "parameter set").map_err(e)?;
        }
        for i in 0..self.fmus.len() {
            for p in self.decl.components[i].parameters.clone() {
                self.apply(i, &p.name, &p.value, "component parameter set")
                    .map_err(e)?;
            }
        }
        for (name, text) in opts.overrides.clone() {
            let (i, var, value) = self.parse_override(&name, &text).map_err(e)?;
            self.apply(i, &var, &value, "--set").map_err(e)?;
        }
        for f in self.fmus.iter_mut() {
            let name = f.name.clone();
            f.exit_init().map_err(|err| {
                e(format!(
                    "initializing '{name}': {}",
                    call_err(f, start, err)
                ))
            })?;
        }
        let header: Vec<String> = std::iter::once("time".to_string())
            .chain(self.column_names())
            .collect();
        if opts.format_results {
            writeln!(out, "{}", header.join(","))
                .map_err(|x| e(format!("cannot write results: {x}")))?;
        }

        let n_steps = ((stop - start) / h - 1e-9).ceil() as u64;
        let bar = if opts.progress {
            let b = indicatif::ProgressBar::new(n_steps);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{spinner} {msg} [{bar:40}] {percent}% ({eta})",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b.set_message(self.decl.name.clone());
            Some(b)
        } else {
            None
        };
        let specs: Vec<LinkSpec> = self
            .links
            .iter()
            .map(|l| LinkSpec {
                from: l.from,
                from_vr: l.from_vr,
                to: l.to,
                to_vr: l.to_vr,
                ty: l.ty,
            })
            .collect();
        let cols: Vec<(usize, u32, VarType)> =
            self.columns.iter().map(|c| (c.0, c.1, c.2)).collect();
        let mut x = Exchange::new(self.fmus.len(), &specs, &cols);
        let mut row = String::with_capacity(24 * (self.columns.len() + 1));
        let mut stats = RunStats::default();
        let time_calls = opts.profile && opts.profile_calls;
        for f in self.fmus.iter_mut() {
            f.time_calls(time_calls);
        }
        let run_start = ticks();
        let exchange_err =
            |fmus: &[Fmu], i: usize, t: f64, err: CallError| call_err(&fmus[i], t, err);
        if opts.algorithm == Algorithm::GaussSeidel {
            // Initial exchange: inputs see the outputs of initialization. (Jacobi, as
            // fmpy.ssp.simulate_ssp: connected inputs start from zero.)
            for i in 0..self.fmus.len() {
                x.read_from(&self.fmus, i)
                    .map_err(|err| e(exchange_err(&self.fmus, i, start, err)))?;
            }
        }
        x.record_all(&self.fmus).map_err(|err| {
            e(format!(
                "recording at t = {start} s: {}",
                status_name(err.status)
            ))
        })?;
        if opts.format_results {
            write_row(start, &x.row, &mut row, out).map_err(e)?;
        }
        let mut last_written = start;
        for step in 0..n_steps {
            let t = start + step as f64 * h;
            let hh = h.min(stop - t);
            let fail = |m: String| RunError {
                message: m,
                last_time: Some(last_written),
            };
            match opts.algorithm {
                Algorithm::GaussSeidel => {
                    for oi in 0..self.order.len() {
                        let i = self.order[oi];
                        x.write_to(&mut self.fmus, i)
                            .map_err(|err| fail(exchange_err(&self.fmus, i, t, err)))?;
                        let r = timed_step(&mut self.fmus[i], t, hh, opts.profile, &mut stats);
                        if let Err(err) = r {
                            return Err(fail(call_err(&self.fmus[i], t, err)));
                        }
                        x.read_from(&self.fmus, i)
                            .map_err(|err| fail(exchange_err(&self.fmus, i, t, err)))?;
                    }
                }
                Algorithm::Jacobi => {
                    for j in 0..self.fmus.len() {
                        x.write_to(&mut self.fmus, j)
                            .map_err(|err| fail(exchange_err(&self.fmus, j, t, err)))?;
                    }
                    for i in 0..self.fmus.len() {
                        let r = timed_step(&mut self.fmus[i], t, hh, opts.profile, &mut stats);
                        if let Err(err) = r {
                            return Err(fail(call_err(&self.fmus[i], t, err)));
                        }
                    }
                    for i in 0..self.fmus.len() {
                        x.read_from(&self.fmus, i)
                            .map_err(|err| fail(exchange_err(&self.fmus, i, t, err)))?;
                    }
                }
            }
            stats.steps += 1;
            let t_next = t + hh;
            x.record(&self.fmus).map_err(|err| {
                fail(format!(
                    "recording at t = {t_next} s: {}",
                    status_name(err.status)
                ))
            })?;
            if opts.format_results {
                write_row(t_next, &x.row, &mut row, out).map_err(fail)?;
            }
            last_written = t_next;
            if let Some(b) = &bar {
                if step % 256 == 0 {
                    b.set_position(step);
                }
            }
        }
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        out.flush()
            .map_err(|x| e(format!("cannot write results: {x}")))?;
        stats.run_ticks = ticks().wrapping_sub(run_start);
        stats.fmu_call_ticks = self.fmus.iter().map(Fmu::call_ticks).sum();
        for f in self.fmus.iter_mut() {
            f.time_calls(false);
            let _ = f.terminate();
        }
        stats.stop_time = last_written;
        Ok(stats)
    }
}

fn write_row(t: f64, values: &[f64], row: &mut String, out: &mut dyn Write) -> Result<(), String> {
    // ryu: shortest round-trip formatting, several times faster than core::fmt for floats.
    let mut buf = ryu::Buffer::new();
    row.clear();
    row.push_str(fmt_num(&mut buf, t));
    for &v in values {
        row.push(',');
        row.push_str(fmt_num(&mut buf, v));
    }
    row.push('\n');
    out.write_all(row.as_bytes())
        .map_err(|e| format!("cannot write results: {e}"))
}

/// Integers print without a fraction; other finite values in shortest round-trip form.
fn fmt_num(buf: &mut ryu::Buffer, v: f64) -> &str {
    if v.is_finite() {
        let s = buf.format_finite(v);
        s.strip_suffix(".0").unwrap_or(s)
    } else if v.is_nan() {
        "NaN"
    } else if v > 0.0 {
        "inf"
    } else {
        "-inf"
    }
}

fn var_name(f: &Fmu, vr: u32) -> String {
    f.md.variables
        .iter()
        .find(|v| v.vr == vr)
        .map(|v| v.name.clone())
        .unwrap_or_default()
}

#[derive(Clone, Debug, Default)]
pub struct RunStats {
    pub steps: u64,
    /// Ticks of `ticks()` inside fmi2DoStep over the run (only with `Options::profile`).
    pub fmu_step_ticks: u64,
    /// Ticks of `ticks()` inside the FMUs' get and set calls (only with
    /// `Options::profile_calls`).
    pub fmu_call_ticks: u64,
    /// Ticks of `ticks()` over the whole of `System::run`.
    pub run_ticks: u64,
    pub stop_time: f64,
}

impl RunStats {
    /// Share of the run spent outside the FMUs' fmi2DoStep: exchange, recording, the loop
    /// (needs `Options::profile`).
    pub fn runner_share(&self) -> f64 {
        self.share_outside(self.fmu_step_ticks)
    }

    /// Share of the run spent in the runner's own code, outside every FMU call (fmi2DoStep,
    /// get and set alike; needs `Options::profile_calls`).
    pub fn runner_own_share(&self) -> f64 {
        self.share_outside(self.fmu_step_ticks + self.fmu_call_ticks)
    }

    /// Share of the run outside `inside` ticks of it.
    fn share_outside(&self, inside: u64) -> f64 {
        if self.run_ticks == 0 {
            return 0.0;
        }
        (1.0 - inside as f64 / self.run_ticks as f64).clamp(0.0, 1.0)
    }
}

/// One fmi2DoStep, its time-stamp-counter ticks added to `stats` when profiling.
fn timed_step(
    fmu: &mut Fmu,
    t: f64,
    h: f64,
    profile: bool,
    stats: &mut RunStats,
) -> Result<(), CallError> {
    if !profile {
        return fmu.do_step(t, h);
    }
    let t0 = ticks();
    let r = fmu.do_step(t, h);
    stats.fmu_step_ticks += ticks().wrapping_sub(t0);
    r
}
