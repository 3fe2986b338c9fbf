//! Safe file output. Every result file of a run is written through here so a kill
//! at any moment leaves either the old file or the new one, never half of one; and
//! every folder the tool may later delete (`--force`, stale temporary folders) is
//! created and removed through here, so it only ever deletes folders it made.

mod lock;

pub use lock::{OutputLock, remove_abandoned_temps};

use std::fs;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// Marker file in every output folder this tool creates; its text names the kind of
/// output. Only folders holding it (or empty ones) are ever deleted.
pub const OUTPUT_MARKER: &str = ".ipp-output";

/// Why an output folder was not removed.
#[derive(Debug, thiserror::Error)]
pub enum OutputDirError {
    /// A non-empty folder without the [`OUTPUT_MARKER`]: possibly a user's data.
    #[error(
        "refusing to delete {}: it is not empty and holds no {OUTPUT_MARKER} file, so this tool did not create it (move its contents away or choose another folder)",
        path.display()
    )]
    NotOurs {
        /// The folder.
        path: PathBuf,
    },
    /// A non-empty output folder given without `--force`.
    #[error(
        "{} is not empty: choose another folder, or pass --force to replace an earlier output of this tool there",
        path.display()
    )]
    NotEmpty {
        /// The folder.
        path: PathBuf,
    },
    /// An existing output file given without `--force`.
    #[error(
        "{} already exists: choose another path, or pass --force to replace an earlier output of this tool",
        path.display()
    )]
    FileExists {
        /// The file.
        path: PathBuf,
    },
    /// An existing file given with `--force` that this tool did not write.
    #[error("refusing to replace {}: {what}, so this tool did not write it", path.display())]
    FileNotOurs {
        /// The file.
        path: PathBuf,
        /// What the file is instead, as the caller's check found.
        what: String,
    },
    /// An output file path that names a folder.
    #[error("{} is a folder: give the path of a file", path.display())]
    NotAFile {
        /// The folder.
        path: PathBuf,
    },
    /// Reading, creating or removing the output failed.
    #[error("cannot read, create or remove output {}: {cause}", path.display())]
    Io {
        /// The path that failed.
        path: PathBuf,
        /// The I/O error.
        cause: io::Error,
    },
}

impl OutputDirError {
    fn io(path: &Path) -> impl FnOnce(io::Error) -> Self + '_ {
        move |cause| Self::Io {
            path: path.to_owned(),
            cause,
        }
    }
}

/// Creates `dir` (and its parents) when missing and marks it as an output folder of
/// this tool holding `kind` (e.g. `run`, `dataset`), so a later `--force` may replace it.
pub fn create_output_dir(dir: &Path, kind: &str) -> Result<(), OutputDirError> {
    fs::create_dir_all(dir).map_err(OutputDirError::io(dir))?;
    let marker = dir.join(OUTPUT_MARKER);
    fs::write(&marker, format!("{kind}\n")).map_err(OutputDirError::io(&marker))
}

/// Whether `dir` is a folder this tool created ([`create_output_dir`]).
#[must_use]
pub fn is_output_dir(dir: &Path) -> bool {
    dir.join(OUTPUT_MARKER).is_file()
}

/// Whether [`remove_output_dir`] would delete `dir`: `Ok(true)` when it is an empty
/// or marked folder, `Ok(false)` when it is absent, an error for anything else.
/// Lets a command refuse before any long work.
pub fn check_removable(dir: &Path) -> Result<bool, OutputDirError> {
    let meta = match fs::symlink_metadata(dir) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(false),
        other => other.map_err(OutputDirError::io(dir))?,
    };
    let empty = meta.is_dir()
        && fs::read_dir(dir)
            .map_err(OutputDirError::io(dir))?
            .next()
            .is_none();
    if empty || (meta.is_dir() && is_output_dir(dir)) {
        Ok(true)
    } else {
        Err(OutputDirError::NotOurs {
            path: dir.to_owned(),
        })
    }
}

/// Refuses `dir` as the output folder of a command unless it is absent or empty, or,
/// with `force`, a folder [`remove_output_dir`] may replace: the rule of every command
/// that writes a folder, checked before any work. Creates nothing.
pub fn claim_output_dir(dir: &Path, force: bool) -> Result<(), OutputDirError> {
    if force {
        check_removable(dir)?;
        return Ok(());
    }
    let non_empty = dir.is_dir()
        && fs::read_dir(dir)
            .map_err(OutputDirError::io(dir))?
            .next()
            .is_some();
    if non_empty || (dir.exists() && !dir.is_dir()) {
        return Err(OutputDirError::NotEmpty {
            path: dir.to_owned(),
        });
    }
    Ok(())
}

/// [`claim_output_dir`], then makes `dir` a fresh, empty output folder of `kind`
/// (an earlier output of this tool there is deleted).
pub fn open_output_dir(dir: &Path, kind: &str, force: bool) -> Result<(), OutputDirError> {
    claim_output_dir(dir, force)?;
    remove_output_dir(dir)?;
    create_output_dir(dir, kind)
}

/// Refuses `path` as an output file unless it is absent or, with `force`, a file
/// this tool wrote: `written_here` says why it is not one (`Err(what it is)`), e.g.
/// by the header a checkpoint or an imported YAML of this tool carries. Checked
/// before any work; the file is then written with [`write_atomic`].
pub fn claim_output_file(
    path: &Path,
    force: bool,
    written_here: impl FnOnce(&Path) -> Result<(), String>,
) -> Result<(), OutputDirError> {
    let meta = match fs::symlink_metadata(path) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(()),
        other => other.map_err(OutputDirError::io(path))?,
    };
    if meta.is_dir() {
        return Err(OutputDirError::NotAFile {
            path: path.to_owned(),
        });
    }
    if !force {
        return Err(OutputDirError::FileExists {
            path: path.to_owned(),
        });
    }
    written_here(path).map_err(|what| OutputDirError::FileNotOurs {
        path: path.to_owned(),
        what,
    })
}

/// Deletes `dir` with everything in it, but only when it is empty or marked by
/// [`create_output_dir`] (absent: nothing to do): anything else may be a user's data.
pub fn remove_output_dir(dir: &Path) -> Result<(), OutputDirError> {
    if check_removable(dir)? {
        fs::remove_dir_all(dir).map_err(OutputDirError::io(dir))?;
    }
    Ok(())
}

/// Writes `path` by letting `fill` stream into a sibling temporary file, syncing it
/// and renaming it over `path`. The parent folder is created when missing.
pub fn write_atomic<F>(path: &Path, fill: F) -> io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    write_atomic_with(path, |w| fill(w), |e| e)
}

/// [`write_atomic`] for writers with their own error type `E` (encoders that report
/// more than I/O errors): `io_error` turns an I/O failure of the file itself into an `E`.
/// `fill` gets the buffered temporary file (`get_ref` gives the file, for writers that
/// need it, e.g. to size it). On any failure the temporary is removed and `path` is
/// left as it was.
pub fn write_atomic_with<E>(
    path: &Path,
    fill: impl FnOnce(&mut BufWriter<fs::File>) -> Result<(), E>,
    io_error: impl FnOnce(io::Error) -> E,
) -> Result<(), E> {
    enum Failure<E> {
        Io(io::Error),
        Fill(E),
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let Some(name) = path.file_name() else {
        return Err(io_error(io::Error::new(
            io::ErrorKind::InvalidInput,
            "path has no file name",
        )));
    };
    let tmp = parent.join(format!(
        ".{}.tmp{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| {
        fs::create_dir_all(parent).map_err(Failure::Io)?;
        let file = fs::File::create(&tmp).map_err(Failure::Io)?;
        // Large outputs (maps, worlds) are streamed: MiB-sized writes.
        let mut writer = BufWriter::with_capacity(1 << 20, file);
        fill(&mut writer).map_err(Failure::Fill)?;
        let file = writer
            .into_inner()
            .map_err(|e| Failure::Io(e.into_error()))?;
        file.sync_all().map_err(Failure::Io)?;
        fs::rename(&tmp, path).map_err(Failure::Io)
    })();
    result.map_err(|failure| {
        let _ = fs::remove_file(&tmp);
        match failure {
            Failure::Io(e) => io_error(e),
            Failure::Fill(e) => e,
        }
    })
}

/// [`write_atomic`] for content already in memory.
pub fn write_atomic_bytes(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_atomic(path, |w| w.write_all(bytes))
}

/// Encodes `image` as PNG in memory and writes it with [`write_atomic`].
pub fn write_png<P>(path: &Path, image: &image::ImageBuffer<P, Vec<P::Subpixel>>) -> io::Result<()>
where
    P: image::Pixel + image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
{
    let mut png = io::Cursor::new(Vec::new());
    image
        .write_to(&mut png, image::ImageFormat::Png)
        .map_err(io::Error::other)?;
    write_atomic_bytes(path, png.get_ref())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_whole_file_and_cleans_up_on_error() {
        let dir = std::env::temp_dir().join(format!("ipp-core-fsutil-{}", std::process::id()));
        let path = dir.join("sub/out.txt");
        write_atomic_bytes(&path, b"first").unwrap();
        write_atomic_bytes(&path, b"second").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"second");
        let err = write_atomic(&path, |w| {
            w.write_all(b"partial")?;
            Err(io::Error::other("boom"))
        });
        assert!(err.is_err());
        assert_eq!(fs::read(&path).unwrap(), b"second");
        let leftovers = fs::read_dir(path.parent().unwrap()).unwrap().count();
        assert_eq!(leftovers, 1, "temporary file left behind");

        // A first write that fails leaves no file at all, with the writer's own error.
        let fresh = dir.join("sub/never.txt");
        let err = write_atomic_with(
            &fresh,
            |w| {
                w.write_all(b"half a file").map_err(|e| e.to_string())?;
                Err("encoder failed".to_owned())
            },
            |e| e.to_string(),
        );
        assert_eq!(err, Err("encoder failed".to_owned()));
        assert!(!fresh.exists());
        assert_eq!(fs::read_dir(fresh.parent().unwrap()).unwrap().count(), 1);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn only_marked_or_empty_folders_are_removed() {
        let tmp = std::env::temp_dir().join(format!("ipp-core-outdir-{}", std::process::id()));
        let _ = fs::remove_dir_all(&tmp);
        let users = tmp.join("thesis");
        fs::create_dir_all(users.join("data")).unwrap();
        fs::write(users.join("thesis.tex"), "years of work").unwrap();
        assert!(check_removable(&users).is_err());
        let err = remove_output_dir(&users).unwrap_err();
        assert!(matches!(err, OutputDirError::NotOurs { .. }), "{err}");
        assert!(err.to_string().contains("thesis") && err.to_string().contains(OUTPUT_MARKER));
        assert!(users.join("thesis.tex").is_file() && users.join("data").is_dir());
        let file = users.join("thesis.tex");
        assert!(matches!(
            remove_output_dir(&file),
            Err(OutputDirError::NotOurs { .. })
        ));

        let ours = tmp.join("run");
        create_output_dir(&ours, "run").unwrap();
        fs::write(ours.join("state.json"), "{}").unwrap();
        assert!(is_output_dir(&ours) && check_removable(&ours).unwrap());
        assert_eq!(
            fs::read_to_string(ours.join(OUTPUT_MARKER)).unwrap(),
            "run\n"
        );
        remove_output_dir(&ours).unwrap();
        assert!(!ours.exists() && !check_removable(&ours).unwrap());
        remove_output_dir(&ours).unwrap();

        let empty = tmp.join("empty");
        fs::create_dir_all(&empty).unwrap();
        remove_output_dir(&empty).unwrap();
        assert!(!empty.exists());
        fs::remove_dir_all(&tmp).unwrap();
    }

    #[test]
    fn png_round_trips() {
        let dir = std::env::temp_dir().join(format!("ipp-core-png-{}", std::process::id()));
        let path = dir.join("x.png");
        let img = image::GrayImage::from_fn(3, 2, |x, y| image::Luma([(x * 10 + y) as u8]));
        write_png(&path, &img).unwrap();
        assert_eq!(image::open(&path).unwrap().to_luma8(), img);
        fs::remove_dir_all(&dir).unwrap();
    }
}
