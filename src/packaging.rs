//! Writes `dist/<Model>.fmu` archives: modelDescription.xml, the shared library under
//! `binaries/linux64/<modelIdentifier>.so`, `resources/` with an integrity manifest, and
//! `documentation/index.html`. Same sources give the same bytes: entries are sorted and carry a
//! fixed timestamp and permissions.

use crate::fmi2::resources::{sha256_hex, Manifest, MANIFEST_NAME, MANIFEST_SCHEMA};
use crate::fmi2::vars::{Kind, ModelInfo, Start};
use crate::models::{Entry, REGISTRY};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

pub fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn fmt_num(x: Option<f64>) -> String {
    x.map(|v| format!("{v}")).unwrap_or_default()
}

/// The documentation page of one model: variables with units, then the model's own text.
pub fn documentation_html(info: &ModelInfo, model_text: &str) -> String {
    let mut rows = String::new();
    for v in info.variables {
        let start = match v.start {
            Start::None => String::new(),
            Start::Real(x) => format!("{x}"),
            Start::Integer(x) => format!("{x}"),
            Start::Boolean(x) => format!("{x}"),
            Start::String(x) => html_escape(x),
        };
        let ty = match (v.kind, v.is_enumeration) {
            (Kind::Integer, true) => "Enumeration",
            (Kind::Real, _) => "Real",
            (Kind::Integer, _) => "Integer",
            (Kind::Boolean, _) => "Boolean",
            (Kind::String, _) => "String",
        };
        rows.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{:?}</td><td>{:?}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            html_escape(v.name),
            v.value_reference,
            v.causality,
            v.variability,
            ty,
            html_escape(v.unit.unwrap_or("")),
            start,
            fmt_num(v.min),
            fmt_num(v.max),
            html_escape(v.description)
        ));
    }
    format!(
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{name}</title>
<style>body{{font-family:sans-serif;max-width:70em;margin:2em auto;line-height:1.4}}
table{{border-collapse:collapse;font-size:90%}}td,th{{border:1px solid #bbb;padding:2px 6px;vertical-align:top}}
th{{background:#eee}}pre{{background:#f6f6f6;padding:.5em;overflow-x:auto}}</style></head><body>
<h1>{name}</h1>
<p>FMI 2.0 co-simulation FMU built by hevfmu. GUID <code>{guid}</code>.</p>
{model_text}
<h2>Variables</h2>
<p>All values are in SI units (the unit column). Parameters outside [min, max] are refused with
fmi2Error; inputs outside their range are clamped and a warning is logged once per cause.</p>
<table><tr><th>name</th><th>vr</th><th>causality</th><th>variability</th><th>type</th><th>unit</th><th>start</th><th>min</th><th>max</th><th>description</th></tr>
{rows}</table>
<h2>FMI behaviour</h2>
<ul>
<li>Capabilities: variable communication step size, get/set and serialize FMU state; no
directional derivatives, no input interpolation, no asynchronous steps.</li>
<li>An internal fixed step splits each communication step into equal sub-steps.</li>
<li>Log categories: logEvents, logStatusWarning, logStatusError, logAll. Errors are always sent
to the logger; the other categories only when enabled by <code>loggingOn</code> or
<code>fmi2SetDebugLogging</code>.</li>
<li>Illegal call sequences, unknown value references, NULL pointers, NaN/inf values, setting a
constant, a calculated variable or a fixed parameter after initialization return fmi2Error with a
logged reason; after fmi2Error the instance can be recovered with fmi2SetFMUstate or fmi2Reset.</li>
<li><code>resources/manifest.json</code> holds the SHA-256 of every resource file; a missing or
corrupt file makes fmi2Instantiate return NULL with a message.</li>
</ul>
</body></html>
"#,
        name = html_escape(info.model_name),
        guid = html_escape(info.guid),
    )
}

/// All files of one FMU archive, by archive path.
pub fn fmu_files(entry: &Entry, library: &[u8]) -> BTreeMap<String, Vec<u8>> {
    let info = (entry.info)();
    let mut files = BTreeMap::new();
    files.insert(
        "modelDescription.xml".to_string(),
        info.model_description_xml.as_bytes().to_vec(),
    );
    files.insert(
        format!("binaries/linux64/{}.so", info.model_identifier),
        library.to_vec(),
    );
    let mut manifest = Manifest {
        schema: MANIFEST_SCHEMA.into(),
        model: info.model_name.into(),
        guid: info.guid.into(),
        files: BTreeMap::new(),
    };
    for (name, bytes) in (entry.resource_files)() {
        manifest.files.insert(name.to_string(), sha256_hex(bytes));
        files.insert(format!("resources/{name}"), bytes.to_vec());
    }
    let manifest_text = serde_json::to_string_pretty(&manifest).expect("manifest serializes");
    files.insert(
        format!("resources/{MANIFEST_NAME}"),
        manifest_text.into_bytes(),
    );
    files.insert(
        "documentation/index.html".to_string(),
        documentation_html(info, (entry.documentation)()).into_bytes(),
    );
    files
}

pub fn write_zip(path: &Path, files: &BTreeMap<String, Vec<u8>>) -> Result<(), String> {
    let file = std::fs::File::create(path)
        .map_err(|e| format!("cannot create {}: {e}", path.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .last_modified_time(zip::DateTime::default())
        .unix_permissions(0o644);
    for (name, bytes) in files {
        zip.start_file(name.as_str(), opts)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        zip.write_all(bytes)
            .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    zip.finish()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(())
}

/// Package every model (or the named ones) with `library` as binary into `out_dir`.
pub fn package_all(
    library: &Path,
    out_dir: &Path,
    only: &[String],
) -> Result<Vec<PathBuf>, String> {
    let lib = std::fs::read(library)
        .map_err(|e| format!("cannot read the shared library {}: {e}", library.display()))?;
    std::fs::create_dir_all(out_dir)
        .map_err(|e| format!("cannot create {}: {e}", out_dir.display()))?;
    let mut written = Vec::new();
    for entry in REGISTRY {
        let info = (entry.info)();
        if !only.is_empty() && !only.iter().any(|n| n == info.model_name) {
            continue;
        }
        let path = out_dir.join(format!("{}.fmu", info.model_name));
        write_zip(&path, &fmu_files(entry, &lib))?;
        written.push(path);
    }
    if let Some(unknown) = only
        .iter()
        .find(|n| !REGISTRY.iter().any(|e| (e.info)().model_name == n.as_str()))
    {
        return Err(format!("unknown model {unknown}"));
    }
    Ok(written)
}

/// Pack a system folder (`SystemStructure.ssd` plus any `.ssv` files) into an `.ssp`, taking each
/// component's FMU (`source="resources/X.fmu"`) from `fmu_dir/X.fmu`.
pub fn pack_ssp(system_dir: &Path, fmu_dir: &Path, out: &Path) -> Result<(), String> {
    let ssd_path = system_dir.join("SystemStructure.ssd");
    let text = std::fs::read_to_string(&ssd_path)
        .map_err(|e| format!("cannot read {}: {e}", ssd_path.display()))?;
    let read = crate::runner::ssd::reader_for_dir(system_dir);
    let decl = crate::runner::ssd::parse_ssd(&text, &ssd_path.display().to_string(), &read)?;
    let mut files = BTreeMap::new();
    files.insert("SystemStructure.ssd".to_string(), text.into_bytes());
    for c in &decl.components {
        let file_name = Path::new(&c.source)
            .file_name()
            .ok_or_else(|| format!("component {}: bad source {}", c.name, c.source))?;
        let src = fmu_dir.join(file_name);
        let bytes = std::fs::read(&src).map_err(|e| {
            format!(
                "component {}: cannot read {} ({e}); build the FMUs first",
                c.name,
                src.display()
            )
        })?;
        files.insert(c.source.clone(), bytes);
    }
    let mut extra = vec![system_dir.to_path_buf()];
    while let Some(dir) = extra.pop() {
        let entries =
            std::fs::read_dir(&dir).map_err(|e| format!("cannot list {}: {e}", dir.display()))?;
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                extra.push(p);
            } else if p
                .extension()
                .map(|x| x == "ssv" || x == "csv")
                .unwrap_or(false)
            {
                let rel = p
                    .strip_prefix(system_dir)
                    .map_err(|_| "path outside the system folder".to_string())?
                    .to_string_lossy()
                    .replace('\\', "/");
                let bytes =
                    std::fs::read(&p).map_err(|e| format!("cannot read {}: {e}", p.display()))?;
                files.insert(rel, bytes);
            }
        }
    }
    if let Some(parent) = out.parent() {
        std::fs::create_dir_all(parent)
            .map_err(|e| format!("cannot create {}: {e}", parent.display()))?;
    }
    write_zip(out, &files)
}
