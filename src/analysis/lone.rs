//! One component of a closed-loop system, alone, from a record that logs its inputs.
//!
//! A closed loop makes its own decisions: with the model's small errors, a gear shift or an
//! engine start comes a step earlier or later than the vehicle's, and the controllers make up
//! for a missing effect (the driver presses harder against a drag the model lacks). When the
//! record logs the commands the plant received (`plant.throttle`, `plant.gear_request`, ...),
//! the plant can be compared and diagnosed alone with those commands replayed, and none of
//! that blurs the fit. [`prepare`] turns the system's record into the component's: its columns
//! without the `component.` prefix (every other component's dropped, with a warning), the
//! component's FMU, and the `--set` list that gives it the system's configuration.

use super::compare::{classify_var, system_descriptions};
use super::diagnose::component_sets;
use super::measurements::{self, Role, VarClass};
use crate::runner::archive::{extract, safe_relative, Limits, TempDir};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The component's record, FMU and configuration.
#[derive(Clone, Debug)]
pub struct Prepared {
    /// The component's FMU (in the system's folder for a `.ssd`, copied out of a `.ssp`).
    pub fmu: PathBuf,
    /// The component's record: `time`, then its inputs and outputs under their own names.
    pub measurements: PathBuf,
    /// The system's parameter values for the component, then the caller's `component.x` sets.
    pub sets: Vec<(String, String)>,
    /// The columns left out and sets dropped, and what was done.
    pub warnings: Vec<String>,
}

/// The inputs of `component` that the system's connections drive, `component.variable`.
pub(crate) fn connected_inputs(
    decl: &crate::runner::ssd::SystemDecl,
    component: &str,
) -> Vec<String> {
    let mut inputs: Vec<String> = Vec::new();
    for k in decl
        .connections
        .iter()
        .filter(|k| k.end_element == component)
    {
        let n = format!("{component}.{}", k.end_connector);
        if !inputs.contains(&n) {
            inputs.push(n);
        }
    }
    inputs
}

/// The components of the system whose every connected input is a column of the record at
/// `path` (they could be replayed alone; `--replay COMPONENT`).
pub fn replayable_components(decl: &crate::runner::ssd::SystemDecl, path: &Path) -> Vec<String> {
    let header = super::measurements::header_names(path);
    decl.components
        .iter()
        .filter(|c| {
            let inputs = connected_inputs(decl, &c.name);
            !inputs.is_empty() && inputs.iter().all(|i| header.contains(i))
        })
        .map(|c| c.name.clone())
        .collect()
}

/// The component named `component` of the system, or an error listing the ones it has.
pub(crate) fn find_component<'a>(
    decl: &'a crate::runner::ssd::SystemDecl,
    component: &str,
) -> Result<&'a crate::runner::ssd::ComponentDecl, String> {
    decl.components
        .iter()
        .find(|c| c.name == component)
        .ok_or_else(|| {
            format!(
                "--replay {component}: the system has no component {component} (it has {})",
                decl.components
                    .iter()
                    .map(|c| c.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
}

/// Write the record of `component` alone into `dir` (`DIR/COMPONENT.csv`, and its FMU when
/// the system is an `.ssp`). `sets` are the caller's, named `component.variable` (a sensor
/// map `sensor(component.x).gain` becomes `sensor(x).gain`).
pub fn prepare(
    system: &Path,
    component: &str,
    record: &Path,
    sets: &[(String, String)],
    dir: &Path,
) -> Result<Prepared, String> {
    let (decl, mds) = system_descriptions(system)?;
    let comp = find_component(&decl, component)?;
    let md = &mds.iter().find(|(n, _)| n == component).unwrap().1;
    let prefix = format!("{component}.");
    let classify = |n: &str| -> VarClass {
        match n.split_once('.') {
            Some((c, v)) if c == component => classify_var(md.var(v)),
            Some((c, _)) if mds.iter().any(|(m, _)| m == c) => VarClass::Other(format!(
                "{c}'s, not {component}'s ({component} is replayed alone)"
            )),
            _ => VarClass::Unknown,
        }
    };
    let m = measurements::read(record, &classify)?;
    let inputs = connected_inputs(&decl, component);
    if inputs.is_empty() {
        return Err(format!(
            "--replay {component}: no connection drives {component}; nothing to replay"
        ));
    }
    let missing: Vec<&str> = inputs
        .iter()
        .filter(|i| !m.inputs().any(|c| &&c.name == i))
        .map(String::as_str)
        .collect();
    if !missing.is_empty() {
        return Err(format!(
            "--replay {component}: {} has no column for {} (of the inputs the system connects \
             into {component}: {}); replayed alone, {component} needs every one",
            m.file,
            missing.join(", "),
            inputs.join(", ")
        ));
    }
    if m.compared().next().is_none() {
        return Err(format!(
            "--replay {component}: {} has no column naming an output of {component}; nothing to \
             compare",
            m.file
        ));
    }
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let csv = dir.join(format!("{component}.csv"));
    write_record(&csv, &m, &prefix)?;
    let rel = safe_relative(&comp.source)
        .ok_or_else(|| format!("component {component}: bad source {}", comp.source))?;
    let fmu = if system.extension().is_some_and(|e| e == "ssd") {
        system.parent().unwrap_or(Path::new(".")).join(rel)
    } else {
        let tmp = TempDir::new("replay-ssp")?;
        extract(system, &tmp.path, Limits::default())?;
        let name = rel
            .file_name()
            .ok_or_else(|| format!("component {component}: bad source {}", comp.source))?;
        let to = dir.join(name);
        std::fs::copy(tmp.path.join(&rel), &to).map_err(|e| {
            format!(
                "{}: cannot copy {} out of it to {}: {e}",
                system.display(),
                comp.source,
                to.display()
            )
        })?;
        to
    };
    let mut warnings = m.warnings.clone();
    // A sensor map of one of the component's outputs goes with it, renamed.
    let sensor_sets: Vec<(String, String)> = sets
        .iter()
        .filter_map(|(k, v)| Some((super::sensor::for_component(k, &prefix)?, v.clone())))
        .collect();
    let other: Vec<&str> = sets
        .iter()
        .filter(|(k, _)| {
            !k.starts_with(&prefix) && super::sensor::for_component(k, &prefix).is_none()
        })
        .map(|(k, _)| k.as_str())
        .collect();
    if !other.is_empty() {
        warnings.push(format!(
            "--set {}: not {component}'s; {component} is replayed alone, so dropped",
            other.join(", ")
        ));
    }
    warnings.push(format!(
        "{component} alone ({}), its {} connected inputs replayed from {}; its record is {}",
        fmu.display(),
        inputs.len(),
        m.file,
        csv.display()
    ));
    Ok(Prepared {
        fmu,
        measurements: csv,
        sets: [component_sets(&decl, component, sets), sensor_sets].concat(),
        warnings,
    })
}

/// The record's columns without `prefix`; gaps as empty cells, numbers as they were read
/// (shortest round-trip form).
fn write_record(path: &Path, m: &measurements::Measurements, prefix: &str) -> Result<(), String> {
    let err = |e: std::io::Error| format!("cannot write {}: {e}", path.display());
    let file = std::fs::File::create(path).map_err(err)?;
    let mut w = std::io::BufWriter::new(file);
    let cols: Vec<&measurements::Column> = m
        .columns
        .iter()
        .filter(|c| matches!(c.role, Role::Input | Role::Compared))
        .collect();
    let mut line = String::from("time");
    for c in &cols {
        line.push(',');
        line.push_str(c.name.strip_prefix(prefix).unwrap_or(&c.name));
    }
    writeln!(w, "{line}").map_err(err)?;
    for (k, t) in m.time.iter().enumerate() {
        line.clear();
        line.push_str(&format!("{t:?}"));
        for c in &cols {
            line.push(',');
            let v = c.values[k];
            if v.is_finite() {
                line.push_str(&format!("{v:?}"));
            }
        }
        writeln!(w, "{line}").map_err(err)?;
    }
    w.flush().map_err(err)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_record_keeps_its_numbers_and_gaps_without_the_prefix() {
        let dir = TempDir::new("lone-test").unwrap();
        let m = measurements::Measurements {
            file: "m.csv".into(),
            time: vec![0.0, 0.1, 0.2],
            columns: vec![
                measurements::Column {
                    name: "plant.throttle".into(),
                    role: Role::Input,
                    values: vec![0.1, 0.30000000000000004, 1e-300],
                    si_unit: None,
                },
                measurements::Column {
                    name: "plant.vehicle_speed".into(),
                    role: Role::Compared,
                    values: vec![1.0, f64::NAN, -2.5],
                    si_unit: None,
                },
            ],
            warnings: vec![],
        };
        let p = dir.path.join("r.csv");
        write_record(&p, &m, "plant.").unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert_eq!(
            text,
            "time,throttle,vehicle_speed\n0.0,0.1,1.0\n0.1,0.30000000000000004,\n0.2,1e-300,-2.5\n"
        );
    }
}
