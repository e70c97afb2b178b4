//! `fmuResourceLocation` URIs and the integrity manifest of `resources/`.

use crate::model::Resources;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub const MANIFEST_NAME: &str = "manifest.json";
pub const MANIFEST_SCHEMA: &str = "hevfmu.resources/1";

/// Written by the packager into every FMU's `resources/`: which model the folder belongs to and
/// the SHA-256 of every file, so a missing, truncated or foreign file is caught at instantiation.
#[derive(Debug, Serialize, Deserialize)]
pub struct Manifest {
    pub schema: String,
    pub model: String,
    pub guid: String,
    pub files: BTreeMap<String, String>,
}

pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Turn an RFC 3986 `file` URI (`file:///a/b`, `file://localhost/a/b`, `file:/a/b`, percent
/// encoded) into a local path. A bare absolute path is accepted too, as some hosts pass one.
pub fn uri_to_path(uri: &str) -> Result<PathBuf, String> {
    let uri = uri.trim();
    if uri.starts_with('/') {
        return Ok(PathBuf::from(percent_decode(uri)?));
    }
    let lower = uri.to_ascii_lowercase();
    let rest = lower
        .strip_prefix("file:")
        .map(|_| &uri[5..])
        .ok_or_else(|| format!("fmuResourceLocation '{uri}' is not a file: URI"))?;
    let path = if let Some(after) = rest.strip_prefix("//") {
        // authority form: file://host/path
        let slash = after.find('/').unwrap_or(after.len());
        let host = &after[..slash];
        if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
            return Err(format!(
                "fmuResourceLocation '{uri}' names the remote host '{host}'; only local files are supported"
            ));
        }
        &after[slash..]
    } else {
        rest
    };
    if !path.starts_with('/') {
        return Err(format!("fmuResourceLocation '{uri}' has no absolute path"));
    }
    Ok(PathBuf::from(percent_decode(path)?))
}

fn percent_decode(s: &str) -> Result<String, String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = s
                .get(i + 1..i + 3)
                .and_then(|h| u8::from_str_radix(h, 16).ok())
                .ok_or_else(|| format!("bad percent-encoding at byte {i} of '{s}'"))?;
            out.push(hex);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).map_err(|_| format!("percent-decoded path '{s}' is not UTF-8"))
}

/// Open and verify the resources folder of an FMU of `model` with `guid`.
pub fn open_resources(dir: &Path, model: &str, guid: &str) -> Result<Resources, String> {
    let manifest_path = dir.join(MANIFEST_NAME);
    let text = std::fs::read_to_string(&manifest_path).map_err(|e| {
        format!(
            "cannot read {} ({e}); the FMU's resources/ folder is missing or incomplete",
            manifest_path.display()
        )
    })?;
    let manifest: Manifest = serde_json::from_str(&text)
        .map_err(|e| format!("{}: corrupt manifest: {e}", manifest_path.display()))?;
    if manifest.schema != MANIFEST_SCHEMA {
        return Err(format!(
            "{}: schema '{}' is not {MANIFEST_SCHEMA}",
            manifest_path.display(),
            manifest.schema
        ));
    }
    if manifest.model != model || manifest.guid != guid {
        return Err(format!(
            "{}: resources belong to {} {}, not to {model} {guid}",
            manifest_path.display(),
            manifest.model,
            manifest.guid
        ));
    }
    for (name, expected) in &manifest.files {
        let path = dir.join(name);
        let bytes = std::fs::read(&path)
            .map_err(|e| format!("resource {} is missing: {e}", path.display()))?;
        if &sha256_hex(&bytes) != expected {
            return Err(format!(
                "resource {} is corrupt (SHA-256 differs from the manifest)",
                path.display()
            ));
        }
    }
    Ok(Resources {
        dir: Some(dir.to_path_buf()),
        embedded: Default::default(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_uris_in_all_forms() {
        assert_eq!(
            uri_to_path("file:///tmp/a/resources").unwrap(),
            PathBuf::from("/tmp/a/resources")
        );
        assert_eq!(
            uri_to_path("file:/tmp/a/").unwrap(),
            PathBuf::from("/tmp/a/")
        );
        assert_eq!(
            uri_to_path("file://localhost/tmp/x").unwrap(),
            PathBuf::from("/tmp/x")
        );
        assert_eq!(
            uri_to_path("FILE:///tmp/x").unwrap(),
            PathBuf::from("/tmp/x")
        );
        assert_eq!(
            uri_to_path("file:///tmp/my%20fmu/r%C3%A9s").unwrap(),
            PathBuf::from("/tmp/my fmu/rés")
        );
        assert_eq!(
            uri_to_path("/plain/path").unwrap(),
            PathBuf::from("/plain/path")
        );
        assert!(uri_to_path("http://x/y").is_err());
        assert!(uri_to_path("file://server/share").is_err());
        assert!(uri_to_path("file:///bad%zzescape").is_err());
        assert!(uri_to_path("file:relative").is_err());
    }

    #[test]
    fn manifest_catches_missing_corrupt_and_foreign_files() {
        let dir = std::env::temp_dir().join(format!("hevfmu-res-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("data.txt"), b"hello").unwrap();
        let m = Manifest {
            schema: MANIFEST_SCHEMA.into(),
            model: "M".into(),
            guid: "{g}".into(),
            files: [("data.txt".to_string(), sha256_hex(b"hello"))].into(),
        };
        std::fs::write(dir.join(MANIFEST_NAME), serde_json::to_string(&m).unwrap()).unwrap();
        assert!(open_resources(&dir, "M", "{g}").is_ok());
        assert!(open_resources(&dir, "M", "{other}")
            .unwrap_err()
            .contains("belong"));
        std::fs::write(dir.join("data.txt"), b"hellO").unwrap();
        assert!(open_resources(&dir, "M", "{g}")
            .unwrap_err()
            .contains("corrupt"));
        std::fs::remove_file(dir.join("data.txt")).unwrap();
        assert!(open_resources(&dir, "M", "{g}")
            .unwrap_err()
            .contains("missing"));
        std::fs::write(dir.join(MANIFEST_NAME), b"{not json").unwrap();
        assert!(open_resources(&dir, "M", "{g}")
            .unwrap_err()
            .contains("corrupt manifest"));
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(open_resources(&dir, "M", "{g}")
            .unwrap_err()
            .contains("missing or incomplete"));
    }
}
