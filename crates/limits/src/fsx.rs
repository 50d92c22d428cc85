//! Outputs written so that a reader never sees half a file, and the folder they go to.
//!
//! - [`write_atomic`] and [`write_atomic_with`]: the content goes to a temporary file in the same
//!   folder (`.STEM.tmpPID-N.EXT`, unique per process and call), is fsynced and renamed over
//!   the target; on any failure the temporary file is removed and the target is untouched.
//! - [`clean_stale_temps`]: removes the temporary files of processes that no longer run (a
//!   killed run leaves its half-written checkpoint behind).
//! - [`Lock`]: `DIR/.squeeze.lock`, holding the pid of the process that writes into DIR.

use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// The name of the lock file in an output folder.
pub const LOCK: &str = ".squeeze.lock";

/// A fresh temporary path next to `path`, keeping its extension (so that writers that pick the
/// format from it, such as the plot backends, still do).
pub fn temp_path(path: &Path) -> PathBuf {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let stem = path.file_stem().and_then(|n| n.to_str()).unwrap_or("out");
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let pid = std::process::id();
    let name = match path.extension().and_then(|e| e.to_str()) {
        Some(ext) => format!(".{stem}.tmp{pid}-{n}.{ext}"),
        None => format!(".{stem}.tmp{pid}-{n}"),
    };
    dir.join(name)
}

fn sync_dir(path: &Path) {
    if let Some(d) = path.parent() {
        let d = if d.as_os_str().is_empty() {
            Path::new(".")
        } else {
            d
        };
        if let Ok(f) = std::fs::File::open(d) {
            let _ = f.sync_all();
        }
    }
}

/// Writes `contents` to `path` atomically (temporary file, fsync, rename).
pub fn write_atomic(path: &Path, contents: &[u8]) -> io::Result<()> {
    write_atomic_with(path, |tmp| {
        let mut f = std::fs::File::create(tmp)?;
        f.write_all(contents)?;
        f.sync_all()
    })
}

/// Lets `write` produce the file at a temporary path, then fsyncs it and renames it to `path`.
/// On failure the temporary file is removed and `path` keeps what it held.
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&Path) -> io::Result<()>,
) -> io::Result<()> {
    let tmp = temp_path(path);
    let r = write(&tmp)
        .and_then(|_| std::fs::File::open(&tmp)?.sync_all())
        .and_then(|_| std::fs::rename(&tmp, path));
    match r {
        Ok(()) => {
            sync_dir(path);
            Ok(())
        }
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// The pid in a temporary file name written by [`temp_path`] (`.NAME.tmpPID-N[.EXT]`) or by
/// earlier versions (`.NAME.tmpPID`).
pub fn temp_owner(name: &str) -> Option<u32> {
    if !name.starts_with('.') {
        return None;
    }
    let at = name.rfind(".tmp")?;
    let rest = &name[at + 4..];
    let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
    if digits.is_empty() {
        return None;
    }
    let after = &rest[digits.len()..];
    if !(after.is_empty() || after.starts_with('-') || after.starts_with('.')) {
        return None;
    }
    digits.parse().ok()
}

/// Whether a process with this pid runs (a pid that cannot be checked counts as running).
pub fn pid_alive(pid: u32) -> bool {
    #[cfg(unix)]
    {
        if pid == 0 || pid > i32::MAX as u32 {
            return false;
        }
        // SAFETY: kill with signal 0 only checks that the process exists.
        let r = unsafe { libc::kill(pid as libc::pid_t, 0) };
        r == 0 || io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        true
    }
}

/// Removes the temporary files in `dir` whose writer no longer runs; returns their names.
pub fn clean_stale_temps(dir: &Path) -> Vec<String> {
    let mut removed = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return removed;
    };
    for e in entries.flatten() {
        let Some(name) = e.file_name().to_str().map(str::to_string) else {
            continue;
        };
        let Some(pid) = temp_owner(&name) else {
            continue;
        };
        if pid == std::process::id() || pid_alive(pid) {
            continue;
        }
        if e.file_type().map(|t| t.is_file()).unwrap_or(false)
            && std::fs::remove_file(e.path()).is_ok()
        {
            removed.push(name);
        }
    }
    removed
}

/// The output folder is being written by another process.
#[derive(Debug)]
pub enum LockError {
    Held {
        dir: PathBuf,
        pid: u32,
        what: String,
    },
    Io {
        path: PathBuf,
        error: io::Error,
    },
}

impl std::fmt::Display for LockError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LockError::Held { dir, pid, what } => write!(
                f,
                "{} is in use by another squeeze ({what}, pid {pid}); wait for it to end or stop it \
                 (a lock left by a process that no longer runs is taken over by itself; if pid \
                 {pid} is no squeeze, remove {})",
                dir.display(),
                dir.join(LOCK).display()
            ),
            LockError::Io { path, error } => write!(f, "{}: {error}", path.display()),
        }
    }
}

impl std::error::Error for LockError {}

/// `DIR/.squeeze.lock` while held; removed on drop.
#[derive(Debug)]
pub struct Lock {
    path: PathBuf,
}

impl Lock {
    /// Takes the lock of `dir` (created if missing) for `what` (e.g. `squeeze sweep`). A lock
    /// whose pid no longer runs is stale and taken over.
    pub fn acquire(dir: &Path, what: &str) -> Result<Lock, LockError> {
        std::fs::create_dir_all(dir).map_err(|error| LockError::Io {
            path: dir.to_path_buf(),
            error,
        })?;
        let path = dir.join(LOCK);
        let io_err = |error| LockError::Io {
            path: path.clone(),
            error,
        };
        for _ in 0..5 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    writeln!(f, "{}\n{what}", std::process::id()).map_err(io_err)?;
                    f.sync_all().map_err(io_err)?;
                    return Ok(Lock { path });
                }
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {
                    let text = std::fs::read_to_string(&path).unwrap_or_default();
                    let mut lines = text.lines();
                    let pid = lines.next().and_then(|l| l.trim().parse::<u32>().ok());
                    let holder = lines.next().unwrap_or("squeeze").to_string();
                    match pid {
                        Some(pid) if pid != std::process::id() && pid_alive(pid) => {
                            return Err(LockError::Held {
                                dir: dir.to_path_buf(),
                                pid,
                                what: holder,
                            });
                        }
                        None if recently_modified(&path) => {
                            // Being written by a process that has just created it.
                            std::thread::sleep(std::time::Duration::from_millis(50));
                            continue;
                        }
                        _ => {
                            let _ = std::fs::remove_file(&path);
                        }
                    }
                }
                Err(e) => return Err(io_err(e)),
            }
        }
        Err(LockError::Io {
            path: path.clone(),
            error: io::Error::other("could not take the lock (another process keeps taking it)"),
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

fn recently_modified(path: &Path) -> bool {
    std::fs::metadata(path)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.elapsed().ok())
        .is_some_and(|d| d.as_secs() < 5)
}

impl Drop for Lock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmpdir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("squeeze-limits-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn temp_names_keep_the_extension_and_name_their_owner() {
        let t = temp_path(Path::new("/x/trajectory.png"));
        let name = t.file_name().unwrap().to_str().unwrap();
        assert!(
            name.starts_with(".trajectory.tmp") && name.ends_with(".png"),
            "{name}"
        );
        assert_eq!(temp_owner(name), Some(std::process::id()));
        assert_eq!(temp_owner(".checkpoint.bin.tmp1234"), Some(1234));
        assert_eq!(temp_owner("checkpoint.bin"), None);
        assert_eq!(temp_owner(".x.tmpfoo"), None);
    }

    #[test]
    fn atomic_writes_leave_no_temporary_on_failure() {
        let d = tmpdir("atomic");
        let p = d.join("a.json");
        write_atomic(&p, b"one").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"one");
        let e = write_atomic_with(&p, |tmp| {
            std::fs::write(tmp, b"half")?;
            Err(io::Error::other("disk full"))
        });
        assert!(e.is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"one");
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn stale_temps_and_locks_are_recovered() {
        let d = tmpdir("stale");
        // A pid far above any pid_max names no running process.
        std::fs::write(d.join(".checkpoint.bin.tmp2000000000"), b"x").unwrap();
        std::fs::write(d.join(".keep.tmp1"), b"x").unwrap(); // pid 1 runs
        let removed = clean_stale_temps(&d);
        assert_eq!(removed, vec![".checkpoint.bin.tmp2000000000".to_string()]);
        std::fs::write(d.join(LOCK), "2000000000\nsqueeze run\n").unwrap();
        let l = Lock::acquire(&d, "squeeze run").unwrap();
        let text = std::fs::read_to_string(d.join(LOCK)).unwrap();
        assert!(text.starts_with(&std::process::id().to_string()));
        drop(l);
        assert!(!d.join(LOCK).exists());
        std::fs::write(d.join(LOCK), "1\nsqueeze sweep\n").unwrap();
        let e = Lock::acquire(&d, "squeeze run").unwrap_err().to_string();
        assert!(e.contains("pid 1") && e.contains("squeeze sweep"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
