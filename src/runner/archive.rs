//! Safe extraction of SSP and FMU archives: no entry may escape its folder, sizes are bounded,
//! and a broken archive gives an error naming the file.

use std::io::Read;
use std::path::{Component, Path, PathBuf};

/// Limits that keep a hostile or broken archive from filling the disk.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    pub max_entries: usize,
    pub max_total_bytes: u64,
    pub max_entry_bytes: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_entries: 20_000,
            max_total_bytes: 4 << 30,
            max_entry_bytes: 1 << 30,
        }
    }
}

/// A relative path with only normal components (no `..`, no root, no drive prefix).
pub fn safe_relative(name: &str) -> Option<PathBuf> {
    if name.contains('\0') || name.contains('\\') {
        return None;
    }
    let p = Path::new(name);
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::Normal(s) => out.push(s),
            Component::CurDir => {}
            _ => return None,
        }
    }
    if out.as_os_str().is_empty() {
        None
    } else {
        Some(out)
    }
}

/// Extract `archive` into `dest` (created), refusing unsafe entries.
pub fn extract(archive: &Path, dest: &Path, limits: Limits) -> Result<(), String> {
    let name = archive.display();
    let file = std::fs::File::open(archive).map_err(|e| format!("cannot open {name}: {e}"))?;
    let mut zip = zip::ZipArchive::new(file)
        .map_err(|e| format!("{name} is not a valid zip archive: {e}"))?;
    if zip.len() > limits.max_entries {
        return Err(format!(
            "{name} has {} entries, more than the limit of {}",
            zip.len(),
            limits.max_entries
        ));
    }
    std::fs::create_dir_all(dest).map_err(|e| format!("cannot create {}: {e}", dest.display()))?;
    let mut total: u64 = 0;
    for i in 0..zip.len() {
        let mut entry = zip
            .by_index(i)
            .map_err(|e| format!("{name}: entry {i} is broken: {e}"))?;
        let entry_name = entry.name().to_string();
        let rel = safe_relative(&entry_name).ok_or_else(|| {
            format!("{name}: entry '{entry_name}' would escape the extraction folder; refusing the archive")
        })?;
        let target = dest.join(&rel);
        if entry.is_dir() {
            std::fs::create_dir_all(&target)
                .map_err(|e| format!("cannot create {}: {e}", target.display()))?;
            continue;
        }
        if entry.size() > limits.max_entry_bytes {
            return Err(format!(
                "{name}: entry '{entry_name}' is {} bytes, more than the limit of {}",
                entry.size(),
                limits.max_entry_bytes
            ));
        }
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent)
                .map_err(|e| format!("cannot create {}: {e}", parent.display()))?;
        }
        // The declared size can lie: count what is actually inflated.
        let mut buf = Vec::new();
        let read = (&mut entry)
            .take(limits.max_entry_bytes + 1)
            .read_to_end(&mut buf)
            .map_err(|e| format!("{name}: entry '{entry_name}' cannot be read: {e}"))?
            as u64;
        if read > limits.max_entry_bytes {
            return Err(format!(
                "{name}: entry '{entry_name}' inflates beyond the size limit"
            ));
        }
        total += read;
        if total > limits.max_total_bytes {
            return Err(format!(
                "{name}: archive inflates beyond {} bytes",
                limits.max_total_bytes
            ));
        }
        std::fs::write(&target, &buf)
            .map_err(|e| format!("cannot write {}: {e}", target.display()))?;
    }
    Ok(())
}

/// A temporary folder removed on drop.
pub struct TempDir {
    pub path: PathBuf,
}

impl TempDir {
    pub fn new(tag: &str) -> Result<TempDir, String> {
        use std::sync::atomic::{AtomicUsize, Ordering};
        static N: AtomicUsize = AtomicUsize::new(0);
        let n = N.fetch_add(1, Ordering::SeqCst);
        let path = std::env::temp_dir().join(format!("hevfmu-{tag}-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&path);
        std::fs::create_dir_all(&path)
            .map_err(|e| format!("cannot create {}: {e}", path.display()))?;
        Ok(TempDir { path })
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    #[test]
    fn relative_paths_only() {
        assert_eq!(safe_relative("a/b.txt"), Some(PathBuf::from("a/b.txt")));
        assert_eq!(safe_relative("./a"), Some(PathBuf::from("a")));
        assert_eq!(safe_relative("../x"), None);
        assert_eq!(safe_relative("a/../../x"), None);
        assert_eq!(safe_relative("/etc/passwd"), None);
        assert_eq!(safe_relative("a\\..\\b"), None);
        assert_eq!(safe_relative(""), None);
    }

    fn zip_with(entries: &[(&str, &[u8])]) -> (TempDir, PathBuf) {
        let d = TempDir::new("ziptest").unwrap();
        let p = d.path.join("a.zip");
        let f = std::fs::File::create(&p).unwrap();
        let mut z = zip::ZipWriter::new(f);
        for (n, b) in entries {
            z.start_file(*n, zip::write::SimpleFileOptions::default())
                .unwrap();
            z.write_all(b).unwrap();
        }
        z.finish().unwrap();
        (d, p)
    }

    #[test]
    fn extraction_refuses_escapes_oversize_and_garbage() {
        let (d, p) = zip_with(&[("ok/x.txt", b"hello")]);
        extract(&p, &d.path.join("out"), Limits::default()).unwrap();
        assert_eq!(
            std::fs::read(d.path.join("out/ok/x.txt")).unwrap(),
            b"hello"
        );

        let (d, p) = zip_with(&[("../evil.txt", b"x")]);
        let e = extract(&p, &d.path.join("out"), Limits::default()).unwrap_err();
        assert!(e.contains("escape"), "{e}");
        assert!(!d.path.join("evil.txt").exists());

        let (d, p) = zip_with(&[("big.bin", &[0u8; 4096])]);
        let lim = Limits {
            max_entry_bytes: 1000,
            ..Limits::default()
        };
        assert!(extract(&p, &d.path.join("out"), lim)
            .unwrap_err()
            .contains("limit"));

        let d = TempDir::new("ziptest").unwrap();
        let p = d.path.join("broken.zip");
        std::fs::write(&p, b"PK\x03\x04 this is not a zip").unwrap();
        let e = extract(&p, &d.path.join("out"), Limits::default()).unwrap_err();
        assert!(
            e.contains("broken.zip") && e.contains("not a valid zip"),
            "{e}"
        );
    }
}
