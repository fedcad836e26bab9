//! One writer per run folder: an exclusive OS lock on RUN/.lock for as long as a process
//! trains, resumes or writes eval.json there. The lock dies with its process (flock), so a
//! killed run never blocks the next; the file keeps the last holder's process id, for the
//! message a second process gets.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// The lock's file in a run folder.
pub const LOCK_FILE: &str = ".lock";

/// The held lock of a run folder; dropping it releases the folder.
#[derive(Debug)]
pub struct RunLock {
    _file: File,
    path: PathBuf,
    /// The folder was made for the lock: [`Self::release_unused`] takes it away again.
    created: bool,
}

impl RunLock {
    /// Locks `run_dir` (made if missing) for this process, or fails at once (exit 2) naming the
    /// process that holds it.
    pub fn acquire(run_dir: &Path) -> Result<RunLock> {
        let write_err = |source| Error::Write { path: run_dir.to_path_buf(), source };
        let created = !run_dir.exists();
        std::fs::create_dir_all(run_dir).map_err(write_err)?;
        let path = run_dir.join(LOCK_FILE);
        let lock_err = |source| Error::Write { path: path.clone(), source };
        let mut file =
            OpenOptions::new().read(true).write(true).create(true).truncate(false).open(&path).map_err(lock_err)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                // The holder writes its id just after it locks: give it a moment.
                let mut holder = String::new();
                for _ in 0..50 {
                    holder.clear();
                    let _ = file.rewind().and_then(|()| file.read_to_string(&mut holder));
                    if !holder.trim().is_empty() {
                        break;
                    }
                    std::thread::sleep(std::time::Duration::from_millis(2));
                }
                let holder = match holder.trim() {
                    "" => "another hsg process".to_owned(),
                    pid => format!("another hsg process (pid {pid})"),
                };
                return Err(Error::unusable(
                    run_dir,
                    format!("{holder} is writing this run; wait for it to end, or choose another run_dir"),
                ));
            }
            Err(TryLockError::Error(source)) => return Err(lock_err(source)),
        }
        file.set_len(0).and_then(|()| file.rewind()).map_err(lock_err)?;
        writeln!(file, "{}", std::process::id()).and_then(|()| file.flush()).map_err(lock_err)?;
        Ok(RunLock { _file: file, path, created })
    }

    /// Releases the lock, and removes the run folder when the lock made it and nothing else
    /// was written there (a run that failed before its first file leaves no folder behind).
    pub fn release_unused(self) {
        let Some(dir) = self.path.parent().map(Path::to_path_buf) else { return };
        let only_the_lock = std::fs::read_dir(&dir)
            .map(|entries| entries.filter_map(|e| e.ok()).all(|e| e.file_name() == LOCK_FILE))
            .unwrap_or(false);
        if self.created && only_the_lock {
            let _ = std::fs::remove_file(&self.path);
            let _ = std::fs::remove_dir(&dir);
        }
    }

    /// The lock's file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_on_a_run_is_refused_naming_the_holder_and_granted_once_released() {
        let dir = tempfile::tempdir().unwrap();
        let run = dir.path().join("run");
        let first = RunLock::acquire(&run).unwrap();
        let e = RunLock::acquire(&run).unwrap_err();
        assert!(e.is_bad_input(), "{e}");
        let pid = std::process::id().to_string();
        assert!(e.to_string().contains(&format!("pid {pid}")) && e.to_string().contains("is writing this run"), "{e}");
        assert_eq!(std::fs::read_to_string(first.path()).unwrap().trim(), pid);
        drop(first);
        let again = RunLock::acquire(&run).expect("free again once the holder let go");
        // The lock made no folder this time (it was there): released, the folder stays.
        again.release_unused();
        assert!(run.join(LOCK_FILE).exists());
        std::fs::remove_dir_all(&run).unwrap();
        RunLock::acquire(&run).unwrap().release_unused();
        assert!(!run.exists(), "a folder made for the lock alone is taken away again");
    }
}
