//! Output files written all or nothing: a failed or interrupted run never leaves a
//! truncated file behind that could be mistaken for a result, and the paths a long run
//! will write are checked before its work starts.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard, PoisonError};

use crate::base::error::{Error, Result};

/// Write the file at `path` all or nothing.
///
/// `write` gets a buffered writer to a temporary file in the same directory; on success the
/// temporary is flushed and renamed over `path` (atomic on POSIX file systems), on failure it
/// is removed and `path` is left as it was. A missing directory is an input error (the user
/// named it), reported before anything is written. While it is written, the temporary file
/// is listed for [`abandon_writes`], so a process stopped by a signal leaves none behind.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    write_atomic_in(&IN_FLIGHT, path, write)
}

/// Remove every temporary file that [`write_atomic`] is writing now, and make every later
/// call fail: for a handler of SIGINT or SIGTERM that is about to end the process, so that
/// it leaves no partial file (a file already renamed into place is complete and stays).
/// Returns the number of files removed.
pub fn abandon_writes() -> usize {
    IN_FLIGHT.abandon()
}

/// Write every output of `work` all or nothing: each [`write_atomic`] inside it leaves its
/// finished temporary file in place, and only when `work` succeeds are they all renamed
/// into place; if it fails, none is. So a run whose third output fails leaves neither of
/// the first two (nor a stale mix of old and new results). Nested calls join the outer
/// group. The group is the calling thread's: writes must be made on it.
pub fn write_group<T, E: From<Error>>(
    work: impl FnOnce() -> std::result::Result<T, E>,
) -> std::result::Result<T, E> {
    let outer = GROUP.with_borrow_mut(|group| {
        let outer = group.is_some();
        if !outer {
            *group = Some(Vec::new());
        }
        outer
    });
    let result = work();
    if outer {
        return result;
    }
    let pending = GROUP.with_borrow_mut(Option::take).unwrap_or_default();
    match result {
        Ok(value) => {
            for (temp, path) in pending {
                IN_FLIGHT.commit(temp, &path)?;
            }
            Ok(value)
        }
        // Dropping the temporary paths deletes them.
        Err(e) => {
            for (temp, _) in &pending {
                IN_FLIGHT.lock().1.retain(|p| p != &**temp);
            }
            drop(pending);
            Err(e)
        }
    }
}

/// The finished temporary files of the open [`write_group`], and their targets. Per
/// thread: a group holds the writes its own code makes, not those of other threads.
type Pending = Vec<(tempfile::TempPath, PathBuf)>;
thread_local! {
    static GROUP: std::cell::RefCell<Option<Pending>> = const { std::cell::RefCell::new(None) };
}

/// The temporary files being written, and whether writing has been stopped.
struct InFlight(Mutex<(bool, Vec<PathBuf>)>);

static IN_FLIGHT: InFlight = InFlight(Mutex::new((false, Vec::new())));

impl InFlight {
    fn lock(&self) -> MutexGuard<'_, (bool, Vec<PathBuf>)> {
        // A writer that panicked leaves a valid list: the lock's poison carries no meaning.
        self.0.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn abandon(&self) -> usize {
        let mut guard = self.lock();
        guard.0 = true;
        guard
            .1
            .drain(..)
            .filter(|p| std::fs::remove_file(p).is_ok())
            .count()
    }

    /// Rename a finished temporary file into place, unless the run was stopped.
    fn commit(&self, temp: tempfile::TempPath, path: &Path) -> Result<()> {
        let mut guard = self.lock();
        if guard.0 {
            return Err(InFlight::stopped(path));
        }
        let listed = temp.to_path_buf();
        let result = temp.persist(path).map_err(|e| Error::io(path, e.error));
        guard.1.retain(|p| *p != listed);
        result
    }

    fn stopped(path: &Path) -> Error {
        Error::Other(format!(
            "{}: not written: the run was stopped",
            path.display()
        ))
    }
}

/// Takes a temporary file off the list when its writer is done with it, on any path.
struct Listed<'a>(&'a InFlight, PathBuf);

impl Drop for Listed<'_> {
    fn drop(&mut self) {
        self.0.lock().1.retain(|p| *p != self.1);
    }
}

fn write_atomic_in(
    in_flight: &InFlight,
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let dir = check_output_path(path)?;
    let mut builder = tempfile::Builder::new();
    builder.prefix(".voxrad-").suffix(".tmp");
    #[cfg(unix)]
    {
        // NamedTempFile defaults to 0600; outputs are ordinary files, readable by others.
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o644));
    }
    let io_err = |e| Error::io(path, e);
    // Created and listed under one lock: a signal handler either sees the file or runs
    // before it exists (and then it is never created).
    let (temp, _listed) = {
        let mut guard = in_flight.lock();
        if guard.0 {
            return Err(InFlight::stopped(path));
        }
        let temp = builder.tempfile_in(dir).map_err(io_err)?;
        guard.1.push(temp.path().to_path_buf());
        let listed = Listed(in_flight, temp.path().to_path_buf());
        (temp, listed)
    };
    let mut out = BufWriter::new(temp);
    write(&mut out).map_err(io_err)?;
    // Dropping `temp` on any error below deletes the temporary file.
    let temp = out.into_inner().map_err(|e| io_err(e.into_error()))?;
    temp.as_file().sync_all().map_err(io_err)?;
    let temp = temp.into_temp_path();
    let temp = if std::ptr::eq(in_flight, &IN_FLIGHT) {
        GROUP.with_borrow_mut(|group| match group.as_mut() {
            Some(pending) => {
                // Renamed with the rest of its group; listed for a signal until then.
                std::mem::forget(_listed);
                pending.push((temp, path.to_path_buf()));
                None
            }
            None => Some(temp),
        })
    } else {
        Some(temp)
    };
    let Some(temp) = temp else {
        return Ok(());
    };
    // Renamed under the lock, so a handler never removes a file that is no longer ours.
    in_flight.commit(temp, path)
}

/// Check that a file can be written in `path`'s directory by creating (and removing) a
/// temporary file there: a directory that exists but refuses files (read-only, `/proc`)
/// fails before the work rather than after it.
pub fn check_writable(path: &Path) -> Result<()> {
    let dir = check_output_path(path)?;
    tempfile::Builder::new()
        .prefix(".voxrad-probe-")
        .tempfile_in(dir)
        .map(drop)
        .map_err(|e| {
            Error::input(format!(
                "{}: cannot write in {}: {e}",
                path.display(),
                dir.display()
            ))
        })
}

/// Check that a file can be created at `path`: its directory exists and `path` is not
/// itself a directory. Returns the directory.
///
/// Both are input errors (the user named the path). Callers with a long computation ahead
/// check their outputs first, so that a typo fails at once rather than after the work.
pub fn check_output_path(path: &Path) -> Result<&Path> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(Error::input(format!(
            "{}: directory {} does not exist",
            path.display(),
            dir.display()
        )));
    }
    if path.is_dir() {
        return Err(Error::input(format!("{}: is a directory", path.display())));
    }
    Ok(dir)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression: a run whose last output failed left the earlier ones in place.
    #[test]
    fn a_group_writes_all_or_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.txt"), dir.path().join("b.txt"));
        let missing = dir.path().join("no/such/dir/c.txt");
        let failed: Result<()> = write_group(|| {
            write_atomic(&a, |w| w.write_all(b"a"))?;
            write_atomic(&b, |w| w.write_all(b"b"))?;
            // Until the group succeeds, nothing is in place.
            assert!(!a.exists() && !b.exists());
            write_atomic(&missing, |w| w.write_all(b"c"))
        });
        assert!(failed.is_err());
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert!(names.is_empty(), "left behind: {names:?}");
        let ours = |list: &[PathBuf]| list.iter().any(|p| p.starts_with(dir.path()));
        assert!(!ours(&IN_FLIGHT.lock().1), "temporaries still listed");
        let done: Result<()> = write_group(|| {
            write_atomic(&a, |w| w.write_all(b"a"))?;
            write_atomic(&b, |w| w.write_all(b"b"))
        });
        done.unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"a");
        assert_eq!(std::fs::read(&b).unwrap(), b"b");
        assert!(!ours(&IN_FLIGHT.lock().1));
    }

    #[test]
    fn atomic_write_leaves_nothing_on_failure() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.bin");
        let err = write_atomic(&path, |w| {
            w.write_all(&[0; 100_000])?;
            Err(std::io::Error::other("boom"))
        })
        .unwrap_err();
        assert!(
            err.to_string().contains("boom") && err.to_string().contains("out.bin"),
            "{err}"
        );
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            0,
            "temp file left behind"
        );

        // An existing file is left untouched by a failed write, replaced by a good one.
        std::fs::write(&path, b"old").unwrap();
        write_atomic(&path, |_| Err(std::io::Error::other("boom"))).unwrap_err();
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        write_atomic(&path, |w| w.write_all(b"new")).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn abandoned_writes_leave_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.bin");
        let in_flight = InFlight(Mutex::new((false, Vec::new())));
        let (started, start) = std::sync::mpsc::channel();
        let (release, released) = std::sync::mpsc::channel::<()>();
        std::thread::scope(|s| {
            let (list, target) = (&in_flight, &path);
            let writer = s.spawn(move || {
                write_atomic_in(list, target, |w| {
                    w.write_all(&[1; 100_000])?;
                    w.flush()?;
                    started.send(()).unwrap();
                    released.recv().unwrap();
                    w.write_all(b"more")
                })
            });
            // The writer is inside its write: its temporary file exists and is listed.
            start.recv().unwrap();
            assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
            assert_eq!(in_flight.abandon(), 1);
            assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
            release.send(()).unwrap();
            let err = writer.join().unwrap().unwrap_err();
            assert!(err.to_string().contains("stopped"), "{err}");
        });
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        // Nothing new is started once stopped.
        let err = write_atomic_in(&in_flight, &path, |w| w.write_all(b"x")).unwrap_err();
        assert!(err.to_string().contains("stopped"), "{err}");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        assert!(in_flight.lock().1.is_empty());
    }

    #[test]
    fn finished_writes_are_not_listed() {
        let dir = tempfile::tempdir().unwrap();
        let in_flight = InFlight(Mutex::new((false, Vec::new())));
        write_atomic_in(&in_flight, &dir.path().join("a"), |w| w.write_all(b"a")).unwrap();
        write_atomic_in(&in_flight, &dir.path().join("b"), |_| {
            Err(std::io::Error::other("no"))
        })
        .unwrap_err();
        assert!(in_flight.lock().1.is_empty());
        assert_eq!(in_flight.abandon(), 0);
        assert_eq!(std::fs::read(dir.path().join("a")).unwrap(), b"a");
    }

    #[test]
    fn atomic_write_missing_directory_is_input_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("nope").join("out.png");
        let err = write_atomic(&path, |w| w.write_all(b"x")).unwrap_err();
        assert!(err.is_input());
        assert!(err.to_string().contains("nope"), "{err}");
    }
}
