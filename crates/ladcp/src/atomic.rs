//! Atomic file output and the output-folder guard.
//!
//! Every product file is written to a temporary file in the folder of its
//! final path, flushed to disk and renamed over the final path, so that a
//! reader (or a crash) never sees a half-written product. On failure the
//! temporary file is removed and the final path is left as it was.
//!
//! Inside an output folder held by an [`OutputDir`], the flush to disk of
//! each file is deferred to [`OutputDir::finish`], which flushes every file
//! the run wrote and their folders, many at once (the file system then
//! commits them together: one flush per file in turn cost about 10 ms
//! each, most of a cruise run's writing), before it writes
//! [`COMPLETE_FILE`]. A killed process still leaves every product whole or
//! absent (the rename is after the last write); after a power loss, only a
//! folder without [`COMPLETE_FILE`] can hold a file cut short, and the
//! next run into it says the earlier one did not finish.

use std::fs::{self, File, OpenOptions};
use std::io;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

/// The folders held by an [`OutputDir`] of this process, each with the
/// files written into it whose flush to disk is deferred to its
/// [`OutputDir::finish`].
static HELD: Mutex<Vec<(PathBuf, Vec<PathBuf>)>> = Mutex::new(Vec::new());

/// Defers the flush of `path` when it is in a held folder (true), else
/// leaves it to the caller (false).
fn defer_sync(path: &Path) -> bool {
    let mut held = HELD.lock().unwrap_or_else(|e| e.into_inner());
    match held.iter_mut().find(|(root, _)| path.starts_with(root)) {
        Some((_, pending)) => {
            pending.push(path.to_path_buf());
            true
        }
        None => false,
    }
}

/// Flushes `paths` (files, then their folders) to disk, several at once.
fn sync_all(paths: Vec<PathBuf>) -> Result<(), OutputError> {
    let mut folders: Vec<PathBuf> = paths
        .iter()
        .filter_map(|p| p.parent().map(Path::to_path_buf))
        .collect();
    folders.sort();
    folders.dedup();
    for batch in [paths, folders] {
        let next = AtomicU64::new(0);
        let threads = 16.min(batch.len());
        std::thread::scope(|scope| {
            let workers: Vec<_> = (0..threads)
                .map(|_| {
                    scope.spawn(|| -> Result<(), OutputError> {
                        loop {
                            let k = next.fetch_add(1, Ordering::Relaxed) as usize;
                            let Some(p) = batch.get(k) else {
                                return Ok(());
                            };
                            // A folder may not open for syncing everywhere
                            // (Windows): as in `write_atomic`, not an error;
                            // nor is a file removed since (nothing to flush).
                            match File::open(p) {
                                Ok(f) => f.sync_all().map_err(|e| io_error(p, e))?,
                                Err(e) if p.is_dir() || e.kind() == io::ErrorKind::NotFound => {
                                    drop(e)
                                }
                                Err(e) => return Err(io_error(p, e)),
                            }
                        }
                    })
                })
                .collect();
            // A worker that panicked flushed nothing it was given after
            // that: an error, never a silent success.
            workers.into_iter().try_for_each(|w| {
                w.join().unwrap_or_else(|_| {
                    Err(io_error(
                        batch.first().map_or(Path::new("."), PathBuf::as_path),
                        io::Error::other("a thread flushing the outputs to disk panicked"),
                    ))
                })
            })
        })?;
    }
    Ok(())
}

/// Why a product could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The file system refused, or the writer failed.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The file or folder concerned.
        path: PathBuf,
        /// The underlying error.
        source: io::Error,
    },
    /// The output folder exists, holds files, and `force` was not given.
    #[error("output folder {} is not empty (use --force to write into it)", path.display())]
    NotEmpty {
        /// The output folder.
        path: PathBuf,
    },
    /// The output path exists and is not a folder.
    #[error("output path {} exists and is not a folder", path.display())]
    NotAFolder {
        /// The output path.
        path: PathBuf,
    },
    /// A name from the configuration would not be one file name inside the
    /// output folder (see [`crate::layout`]).
    #[error("refusing to write outside {}: name '{}' {why}", root.display(), name.escape_debug())]
    UnsafeName {
        /// The output folder.
        root: PathBuf,
        /// The offending name.
        name: String,
        /// What is wrong with it.
        why: &'static str,
    },
    /// Another run holds the output folder's lock.
    #[error("output folder {} is in use by another ladcp run (lock {} held{holder})", path.display(), lock.display())]
    Locked {
        /// The output folder.
        path: PathBuf,
        /// The lock file.
        lock: PathBuf,
        /// What the lock file says about its holder (`: pid ...`), or empty.
        holder: String,
    },
    /// A NetCDF data set could not be defined or written.
    #[error("netcdf {}: {message}", path.display())]
    NetCdf {
        /// The NetCDF file.
        path: PathBuf,
        /// What the NetCDF writer reported.
        message: String,
    },
    /// A NetCDF data set could not be defined (the dimension, variable or
    /// attribute is named by the source).
    #[error("netcdf {}: {source}", path.display())]
    NetCdfDefinition {
        /// The NetCDF file.
        path: PathBuf,
        /// What could not be defined.
        source: Box<crate::netcdf::NetCdfError>,
    },
    /// A figure could not be drawn.
    #[error("figure {name}: {message}")]
    Plot {
        /// The figure's name.
        name: String,
        /// What the drawing backend reported.
        message: String,
    },
}

fn io_error(path: &Path, source: io::Error) -> OutputError {
    OutputError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `path` atomically: `write` fills a temporary file in the same
/// folder, which is then synced to disk and renamed to `path`.
///
/// If `write` (or syncing, or renaming) fails, the temporary file is removed
/// and `path` is untouched.
///
/// # Example
///
/// ```
/// use std::io::Write;
/// let dir = std::env::temp_dir().join(format!("ladcp-atomic-doc-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// let path = dir.join("hello.txt");
/// ladcp::atomic::write_atomic(&path, |f| f.write_all(b"hello")).unwrap();
/// assert_eq!(std::fs::read(&path).unwrap(), b"hello");
/// # std::fs::remove_dir_all(&dir).unwrap();
/// ```
pub fn write_atomic<F>(path: &Path, write: F) -> Result<(), OutputError>
where
    F: FnOnce(&mut File) -> io::Result<()>,
{
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path
        .file_name()
        .ok_or_else(|| io_error(path, io::Error::other("path has no file name")))?;
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let tmp = folder.join(format!(
        ".{}.tmp-{}-{}",
        name.to_string_lossy(),
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let mut file = OpenOptions::new()
        .write(true)
        .read(true)
        .create_new(true)
        .open(&tmp)
        .map_err(|e| io_error(&tmp, e))?;
    let deferred = defer_sync(path);
    let result = write(&mut file)
        .and_then(|()| if deferred { Ok(()) } else { file.sync_all() })
        .and_then(|()| {
            drop(file);
            fs::rename(&tmp, path)
        });
    if let Err(e) = result {
        // The file handle is closed by now; removing may fail only if the
        // temporary is already gone, which is what we want anyway.
        let _ = fs::remove_file(&tmp);
        return Err(io_error(path, e));
    }
    // Make the rename durable. Opening a folder for syncing is not possible
    // everywhere (Windows); a failure here does not undo a completed rename.
    if deferred {
        return Ok(());
    }
    if let Ok(dir) = File::open(folder) {
        let _ = dir.sync_all();
    }
    Ok(())
}

/// A file's bytes assembled in memory: a handle that can be cloned, with
/// `Write` and `Seek`, for writers that take their output by value and
/// write a value at a time (the NetCDF writer: one system call per value
/// on a `File`). See [`write_atomic_buffered`].
#[derive(Clone, Default)]
pub struct MemFile(std::rc::Rc<std::cell::RefCell<io::Cursor<Vec<u8>>>>);

impl io::Write for MemFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.0.borrow_mut().write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl io::Seek for MemFile {
    fn seek(&mut self, pos: io::SeekFrom) -> io::Result<u64> {
        self.0.borrow_mut().seek(pos)
    }
}

/// Writes `path` atomically (see [`write_atomic`]) from what `write` wrote
/// into a [`MemFile`], in one piece.
///
/// ```
/// use std::io::{Seek, SeekFrom, Write};
/// let dir = std::env::temp_dir().join(format!("ladcp-atomic-mem-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// let path = dir.join("hello.txt");
/// ladcp::atomic::write_atomic_buffered(&path, |mut f| {
///     f.write_all(b"jello")?;
///     f.seek(SeekFrom::Start(0))?;
///     f.write_all(b"h")
/// })
/// .unwrap();
/// assert_eq!(std::fs::read(&path).unwrap(), b"hello");
/// # std::fs::remove_dir_all(&dir).unwrap();
/// ```
pub fn write_atomic_buffered<F>(path: &Path, write: F) -> Result<(), OutputError>
where
    F: FnOnce(MemFile) -> io::Result<()>,
{
    let buf = MemFile::default();
    write(buf.clone()).map_err(|e| io_error(path, e))?;
    let bytes = std::mem::take(buf.0.borrow_mut().get_mut());
    write_bytes_atomic(path, &bytes)
}

/// Writes `bytes` to `path` atomically (see [`write_atomic`]).
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    use std::io::Write;
    write_atomic(path, |f| f.write_all(bytes))
}

/// The lock file that marks an output folder in use (held with an exclusive
/// advisory lock, so a killed run's lock is released with its process).
pub const LOCK_FILE: &str = ".ladcp.lock";

/// Written last by a run that finished: its absence in a folder with
/// products means the run that wrote them stopped before the end.
pub const COMPLETE_FILE: &str = "COMPLETE";

/// An output folder held by this run: created if needed, locked against
/// other `ladcp` runs, and emptied of a killed run's temporaries.
///
/// [`OutputDir::finish`] writes [`COMPLETE_FILE`] last; dropping the guard
/// without it (an error) leaves the folder marked incomplete. Either way
/// the lock file is removed.
#[derive(Debug)]
pub struct OutputDir {
    dir: PathBuf,
    lock: Option<File>,
    /// The folder held products but no [`COMPLETE_FILE`]: an earlier run
    /// into it stopped before the end (the caller should say so).
    pub earlier_run_incomplete: bool,
}

fn open_locked(dir: &Path) -> Result<File, OutputError> {
    let lock_path = dir.join(LOCK_FILE);
    for _ in 0..8 {
        let file = OpenOptions::new()
            .create(true)
            .truncate(false)
            .read(true)
            .write(true)
            .open(&lock_path)
            .map_err(|e| io_error(&lock_path, e))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(fs::TryLockError::WouldBlock) => {
                let holder = fs::read_to_string(&lock_path)
                    .ok()
                    .map(|t| t.split_whitespace().collect::<Vec<_>>().join(" "))
                    .filter(|t| !t.is_empty())
                    .map_or(String::new(), |t| format!(": {t}"));
                return Err(OutputError::Locked {
                    path: dir.to_path_buf(),
                    lock: lock_path,
                    holder,
                });
            }
            Err(fs::TryLockError::Error(e)) => return Err(io_error(&lock_path, e)),
        }
        // A run that finished removes its lock file; if that happened
        // between our open and our lock, we hold a lock on a deleted file:
        // open the path again.
        if same_file(&file, &lock_path) {
            return Ok(file);
        }
    }
    Err(io_error(
        &lock_path,
        io::Error::other("the lock file keeps being replaced"),
    ))
}

#[cfg(unix)]
fn same_file(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_file(_file: &File, path: &Path) -> bool {
    path.exists()
}

impl OutputDir {
    /// Makes `dir` ready to receive outputs: creates it (and its parents)
    /// when missing, takes its lock (refused with [`OutputError::Locked`]
    /// while another run holds it), and refuses a folder that holds
    /// anything else unless `force` is true.
    ///
    /// With `force`, existing files are kept and overwritten one by one as
    /// the new products are written, and the temporary files a killed run
    /// left (`.<name>.tmp-<pid>-<n>`, never complete products) are removed.
    pub fn prepare(dir: &Path, force: bool) -> Result<Self, OutputError> {
        match fs::metadata(dir) {
            Ok(meta) if !meta.is_dir() => {
                return Err(OutputError::NotAFolder {
                    path: dir.to_path_buf(),
                });
            }
            Ok(_) => {}
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                fs::create_dir_all(dir).map_err(|e| io_error(dir, e))?
            }
            Err(e) => return Err(io_error(dir, e)),
        }
        let mut lock = open_locked(dir)?;
        let mut others = false;
        let mut complete = false;
        for entry in fs::read_dir(dir).map_err(|e| io_error(dir, e))? {
            let name = entry.map_err(|e| io_error(dir, e))?.file_name();
            match name.to_str() {
                Some(LOCK_FILE) => {}
                Some(COMPLETE_FILE) => complete = true,
                _ => others = true,
            }
        }
        if !force && (others || complete) {
            return Err(OutputError::NotEmpty {
                path: dir.to_path_buf(),
            });
        }
        let marker = dir.join(COMPLETE_FILE);
        if complete {
            fs::remove_file(&marker).map_err(|e| io_error(&marker, e))?;
        }
        remove_temporaries(dir)?;
        let lock_path = dir.join(LOCK_FILE);
        use std::io::Write;
        lock.set_len(0)
            .and_then(|()| {
                writeln!(
                    lock,
                    "pid {} started {:.0} s after 1970 UTC",
                    std::process::id(),
                    std::time::SystemTime::now()
                        .duration_since(std::time::UNIX_EPOCH)
                        .map_or(0.0, |d| d.as_secs_f64())
                )
            })
            .map_err(|e| io_error(&lock_path, e))?;
        HELD.lock()
            .unwrap_or_else(|e| e.into_inner())
            .push((dir.to_path_buf(), Vec::new()));
        Ok(OutputDir {
            dir: dir.to_path_buf(),
            lock: Some(lock),
            earlier_run_incomplete: others && !complete,
        })
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// Marks the run complete: flushes every file written into the folder
    /// to disk, writes [`COMPLETE_FILE`] (with `summary`, e.g. the command
    /// and the casts' counts) last, then releases the lock.
    pub fn finish(mut self, summary: &str) -> Result<(), OutputError> {
        sync_all(self.unhold())?;
        write_bytes_atomic(&self.dir.join(COMPLETE_FILE), summary.as_bytes())?;
        self.release();
        Ok(())
    }

    /// Stops deferring the flush of files written into the folder; the
    /// files whose flush was deferred.
    fn unhold(&self) -> Vec<PathBuf> {
        let mut held = HELD.lock().unwrap_or_else(|e| e.into_inner());
        match held.iter().position(|(root, _)| *root == self.dir) {
            Some(k) => held.remove(k).1,
            None => Vec::new(),
        }
    }

    fn release(&mut self) {
        self.unhold();
        if let Some(lock) = self.lock.take() {
            // Removed while still held, so no other run can take a lock
            // on it in between (a run that opened it before sees the
            // replacement check in `open_locked`).
            let _ = fs::remove_file(self.dir.join(LOCK_FILE));
            drop(lock);
        }
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        self.release();
    }
}

/// Makes `dir` ready to receive outputs without holding it (see
/// [`OutputDir::prepare`], whose guard is dropped at once).
pub fn prepare_output_dir(dir: &Path, force: bool) -> Result<(), OutputError> {
    OutputDir::prepare(dir, force).map(drop)
}

/// Removes, under `dir`, the temporary files of [`write_atomic`] that a
/// killed process left behind.
fn remove_temporaries(dir: &Path) -> Result<(), OutputError> {
    for entry in fs::read_dir(dir).map_err(|e| io_error(dir, e))? {
        let path = entry.map_err(|e| io_error(dir, e))?.path();
        let name = path.file_name().unwrap_or_default().to_string_lossy();
        if path.is_dir() {
            remove_temporaries(&path)?;
        } else if is_temporary(&name) {
            fs::remove_file(&path).map_err(|e| io_error(&path, e))?;
        }
    }
    Ok(())
}

/// `.<name>.tmp-<pid>-<n>`, as [`write_atomic`] names its temporaries.
fn is_temporary(name: &str) -> bool {
    let Some((head, tail)) = name.rsplit_once(".tmp-") else {
        return false;
    };
    let mut numbers = tail.split('-');
    head.starts_with('.')
        && head.len() > 1
        && numbers
            .next()
            .is_some_and(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()))
        && numbers
            .next()
            .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
        && numbers.next().is_none()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("ladcp-atomic-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// Inside a held folder the flush is deferred to `finish`, which flushes
    /// every such file and forgets them; outside it, nothing is deferred.
    #[test]
    fn flushes_in_a_held_folder_wait_for_finish() {
        let dir = scratch("deferred");
        let out = OutputDir::prepare(&dir.join("held"), false).unwrap();
        let inside = dir.join("held/sub/a.txt");
        fs::create_dir_all(inside.parent().unwrap()).unwrap();
        write_bytes_atomic(&inside, b"a").unwrap();
        write_bytes_atomic(&dir.join("b.txt"), b"b").unwrap();
        let pending = |root: &Path| {
            HELD.lock()
                .unwrap()
                .iter()
                .find(|(r, _)| r == root)
                .map(|(_, p)| p.clone())
        };
        // Whole before the flush: the rename came after the last write.
        assert_eq!(fs::read(&inside).unwrap(), b"a");
        assert_eq!(pending(&dir.join("held")), Some(vec![inside.clone()]));
        assert_eq!(pending(&dir), None);
        out.finish("done\n").unwrap();
        assert_eq!(pending(&dir.join("held")), None);
        assert_eq!(fs::read(dir.join("held/COMPLETE")).unwrap(), b"done\n");
        let _ = fs::remove_dir_all(&dir);
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn failing_writer_leaves_no_file_and_no_temporary() {
        let dir = scratch("fail");
        let path = dir.join("out.nc");
        let err = write_atomic(&path, |f| {
            f.write_all(b"partial")?;
            Err(io::Error::other("disk on fire"))
        })
        .unwrap_err();
        assert!(err.to_string().contains("disk on fire"), "{err}");
        assert!(names(&dir).is_empty(), "left behind: {:?}", names(&dir));
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn failing_writer_keeps_the_previous_file() {
        let dir = scratch("keep");
        let path = dir.join("out.csv");
        write_atomic(&path, |f| f.write_all(b"old")).unwrap();
        let _ = write_atomic(&path, |f| {
            f.write_all(b"new but broken")?;
            Err(io::Error::other("no"))
        });
        assert_eq!(fs::read(&path).unwrap(), b"old");
        assert_eq!(names(&dir), vec!["out.csv".to_string()]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn success_replaces_the_file_and_leaves_only_it() {
        let dir = scratch("ok");
        let path = dir.join("a.txt");
        write_atomic(&path, |f| f.write_all(b"first")).unwrap();
        write_bytes_atomic(&path, b"second").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"second");
        assert_eq!(names(&dir), vec!["a.txt".to_string()]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn missing_folder_is_an_error_naming_the_path() {
        let dir = scratch("missing");
        let path = dir.join("no/such/folder/x.txt");
        let err = write_atomic(&path, |f| f.write_all(b"x")).unwrap_err();
        assert!(err.to_string().contains("no/such/folder"), "{err}");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn output_folder_guard() {
        let dir = scratch("guard");
        let out = dir.join("out");
        // Missing: created.
        prepare_output_dir(&out, false).unwrap();
        assert!(out.is_dir());
        // Existing and empty: accepted.
        prepare_output_dir(&out, false).unwrap();
        // Non-empty: refused without force, accepted with it, file kept.
        fs::write(out.join("summary.csv"), b"x").unwrap();
        let err = prepare_output_dir(&out, false).unwrap_err();
        assert!(matches!(err, OutputError::NotEmpty { .. }), "{err}");
        assert!(err.to_string().contains("--force"));
        // A killed run's temporary, in a subfolder: removed with force.
        fs::create_dir_all(out.join("nc")).unwrap();
        fs::write(out.join("nc").join(".1.nc.tmp-99-0"), b"half").unwrap();
        prepare_output_dir(&out, true).unwrap();
        assert!(out.join("summary.csv").exists());
        assert!(names(&out.join("nc")).is_empty());
        // A file in the way: refused even with force.
        let err = prepare_output_dir(&out.join("summary.csv"), true).unwrap_err();
        assert!(matches!(err, OutputError::NotAFolder { .. }), "{err}");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn one_writer_per_folder_and_a_marker_written_last() {
        let dir = scratch("lock");
        let out = dir.join("out");
        let first = OutputDir::prepare(&out, false).unwrap();
        assert!(!first.earlier_run_incomplete);
        // A second run into the same folder, while the first holds it:
        // refused, naming the holder's pid, with or without force.
        for force in [false, true] {
            let err = OutputDir::prepare(&out, force).unwrap_err();
            assert!(matches!(err, OutputError::Locked { .. }), "{err}");
            assert!(
                err.to_string()
                    .contains(&format!("pid {}", std::process::id())),
                "{err}"
            );
        }
        fs::write(out.join("summary.csv"), b"x").unwrap();
        // The first run stops without finishing (an error): lock released,
        // no marker, and the next run is told.
        drop(first);
        assert!(!out.join(LOCK_FILE).exists());
        let second = OutputDir::prepare(&out, true).unwrap();
        assert!(second.earlier_run_incomplete);
        second.finish("done\n").unwrap();
        assert_eq!(fs::read(out.join(COMPLETE_FILE)).unwrap(), b"done\n");
        assert!(!out.join(LOCK_FILE).exists());
        // A finished folder: not empty without force; with force the old
        // marker goes at once, so a run that dies leaves none.
        let err = OutputDir::prepare(&out, false).unwrap_err();
        assert!(matches!(err, OutputError::NotEmpty { .. }), "{err}");
        let third = OutputDir::prepare(&out, true).unwrap();
        assert!(!third.earlier_run_incomplete);
        assert!(!out.join(COMPLETE_FILE).exists());
        drop(third);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_product_named_like_a_temporary_is_not_one() {
        assert!(is_temporary(".004.csv.tmp-123-0"));
        assert!(!is_temporary(".a.tmp-1-2.csv"));
        assert!(!is_temporary("a.tmp-1-2"));
        assert!(!is_temporary(".x.tmp-1"));
        assert!(!is_temporary(".x.tmp-1-2-3"));
    }
}
