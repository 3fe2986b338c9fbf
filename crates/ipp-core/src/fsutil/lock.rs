//! One writer per output: an advisory lock beside the output, keyed on the output's
//! canonical path so that a symbolic link or a `..` detour names the same lock, and
//! the clean-up of what a killed writer left behind.

use fs4::fs_std::FileExt;
use std::fs;
use std::io;
use std::path::{Path, PathBuf};

/// The exclusive lock on an output (a run folder, a cache entry), held until dropped:
/// the hidden sibling file `.<name>.lock` of the output's canonical path. The lock
/// file stays after the drop; removing it would let a waiting process lock a file
/// that a third one no longer sees.
#[derive(Debug)]
pub struct OutputLock {
    _file: fs::File,
}

impl OutputLock {
    /// Takes the lock of `target` without waiting; `Ok(None)` while another process
    /// holds it. Creates `target`'s parent folder when missing.
    pub fn try_acquire(target: &Path) -> io::Result<Option<Self>> {
        let file = open_lock_file(target)?;
        match file.try_lock_exclusive() {
            Ok(true) => Ok(Some(Self { _file: file })),
            Ok(false) => Ok(None),
            Err(e) => Err(e),
        }
    }

    /// Takes the lock of `target`, waiting while another process holds it.
    pub fn acquire(target: &Path) -> io::Result<Self> {
        let file = open_lock_file(target)?;
        file.lock_exclusive()?;
        Ok(Self { _file: file })
    }
}

/// `target`'s lock file path, from its canonical path: the target's own when it
/// exists, else its (created) parent's joined with its name.
fn lock_path(target: &Path) -> io::Result<PathBuf> {
    let canonical = match fs::canonicalize(target) {
        Ok(path) => path,
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            let parent = match target.parent() {
                Some(p) if !p.as_os_str().is_empty() => p,
                _ => Path::new("."),
            };
            let name = target.file_name().ok_or_else(|| no_name(target))?;
            fs::create_dir_all(parent)?;
            fs::canonicalize(parent)?.join(name)
        }
        Err(e) => return Err(e),
    };
    let name = canonical.file_name().ok_or_else(|| no_name(target))?;
    Ok(canonical.with_file_name(format!(".{}.lock", name.to_string_lossy())))
}

fn no_name(target: &Path) -> io::Error {
    io::Error::new(
        io::ErrorKind::InvalidInput,
        format!(
            "{} names no file or folder of its own (give a path that ends in a name)",
            target.display()
        ),
    )
}

fn open_lock_file(target: &Path) -> io::Result<fs::File> {
    let path = lock_path(target)?;
    fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", path.display())))
}

/// Whether `name` is a temporary file of [`super::write_atomic`]: `.<file>.tmp<pid>`.
fn is_atomic_temp(name: &str) -> bool {
    name.strip_prefix('.')
        .and_then(|rest| rest.rsplit_once(".tmp"))
        .is_some_and(|(file, pid)| {
            !file.is_empty() && !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit())
        })
}

/// Removes, anywhere under `dir`, the temporary files of [`super::write_atomic`] that
/// a killed writer left; returns how many. Call it only while holding `dir`'s
/// [`OutputLock`]: then no live writer of this tool can own one.
pub fn remove_abandoned_temps(dir: &Path) -> io::Result<usize> {
    let mut removed = 0;
    let mut pending = vec![dir.to_path_buf()];
    while let Some(folder) = pending.pop() {
        for entry in fs::read_dir(&folder)? {
            let entry = entry?;
            let kind = entry.file_type()?;
            if kind.is_dir() {
                pending.push(entry.path());
            } else if kind.is_file() && entry.file_name().to_str().is_some_and(is_atomic_temp) {
                fs::remove_file(entry.path())?;
                removed += 1;
            }
        }
    }
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_link_and_a_detour_name_the_same_lock() {
        let tmp = tempfile::tempdir().unwrap();
        let run = tmp.path().join("r");
        fs::create_dir_all(&run).unwrap();
        let link = tmp.path().join("l");
        std::os::unix::fs::symlink(&run, &link).unwrap();
        let held = OutputLock::try_acquire(&run).unwrap().expect("free");
        assert!(OutputLock::try_acquire(&link).unwrap().is_none());
        let detour = tmp.path().join("r/../r");
        assert!(OutputLock::try_acquire(&detour).unwrap().is_none());
        drop(held);
        assert!(OutputLock::try_acquire(&link).unwrap().is_some());
        assert!(tmp.path().join(".r.lock").is_file() && !tmp.path().join(".l.lock").exists());
        // An absent target locks through its canonical parent.
        let absent = link.join("inner");
        let _inner = OutputLock::try_acquire(&absent).unwrap().unwrap();
        assert!(
            OutputLock::try_acquire(&run.join("inner"))
                .unwrap()
                .is_none()
        );
        let err = OutputLock::try_acquire(Path::new("/")).unwrap_err();
        assert!(err.to_string().contains("names no file"), "{err}");
    }

    #[test]
    fn only_atomic_temporaries_are_abandoned() {
        for (name, temp) in [
            (".state.json.tmp4242", true),
            (".mission_00.safetensors.tmp7", true),
            ("state.json.tmp42", false),
            (".state.json.tmp", false),
            (".state.json.tmpfoo", false),
            ("..tmp12", false),
            (".hidden", false),
        ] {
            assert_eq!(is_atomic_temp(name), temp, "{name}");
        }
        let tmp = tempfile::tempdir().unwrap();
        let deep = tmp.path().join("missions/mission_00");
        fs::create_dir_all(&deep).unwrap();
        for f in [".state.json.tmp99", "missions/mission_00/.poses.npy.tmp12"] {
            fs::write(tmp.path().join(f), "half").unwrap();
        }
        fs::write(tmp.path().join("state.json"), "{}").unwrap();
        fs::write(deep.join("notes.tmp12"), "user's").unwrap();
        assert_eq!(remove_abandoned_temps(tmp.path()).unwrap(), 2);
        assert!(tmp.path().join("state.json").is_file() && deep.join("notes.tmp12").is_file());
        assert!(!deep.join(".poses.npy.tmp12").exists());
    }
}
