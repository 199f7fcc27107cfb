//! Writes go to a temporary name in the target's folder and are renamed when complete, so a
//! reader never sees half a file and an existing file is never left corrupted. A command's
//! several outputs (an EXR and its PNG, an OBJ and its MTL) are staged together and committed
//! together ([`Outputs`]), and temporaries a killed process left behind are removed when the
//! next one starts ([`clean_stale`]).

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// This machine's name, so that processes on other nodes sharing a folder are left alone.
fn host() -> String {
    let h = fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_default();
    h.trim()
        .chars()
        .filter(|c| c.is_ascii_alphanumeric() || *c == '-')
        .collect()
}

/// The temporary name used while writing `path`: `.NAME.tmpPID-HOST`.
pub fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp{}-{}", std::process::id(), host()))
}

/// The writing process of a temporary name, and its host ("" for names without one).
fn owner(file_name: &str) -> Option<(u32, &str)> {
    let rest = file_name.strip_prefix('.')?;
    let (_, tail) = rest.rsplit_once(".tmp")?;
    let (pid, host) = tail.split_once('-').unwrap_or((tail, ""));
    if pid.is_empty() || !pid.chars().all(|c| c.is_ascii_digit()) {
        return None;
    }
    Some((pid.parse().ok()?, host))
}

fn alive(pid: u32) -> bool {
    if !Path::new("/proc/self").exists() {
        return true;
    }
    // A killed writer can linger as a zombie until it is reaped (a container's init may be
    // slow to): it writes nothing more, so it counts as gone. The state follows the last ')'
    // of /proc/PID/stat (the command name may hold spaces and parentheses).
    match fs::read_to_string(Path::new("/proc").join(pid.to_string()).join("stat")) {
        Ok(stat) => !matches!(
            stat.rsplit_once(')')
                .and_then(|(_, rest)| rest.trim_start().chars().next()),
            Some('Z' | 'X')
        ),
        Err(_) => false,
    }
}

/// Removes the temporaries in `dir` whose writer was a process of this host that is no longer
/// running (killed mid-write); returns how many. Other hosts' temporaries are kept: their
/// process may still be writing.
pub fn clean_stale(dir: &Path) -> usize {
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let Ok(entries) = fs::read_dir(dir) else {
        return 0;
    };
    let me = host();
    let mut removed = 0;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some((pid, h)) = owner(&name) else {
            continue;
        };
        let ours = h.is_empty() || h == me;
        if ours && pid != std::process::id() && !alive(pid) && e.path().is_file() {
            removed += fs::remove_file(e.path()).is_ok() as usize;
        }
    }
    removed
}

/// Writes `bytes` to `path` atomically, creating parent folders.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Streams into `path` atomically through `fill`.
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let mut out = Outputs::default();
    out.stage_with(path, fill)?;
    out.commit()
}

/// Files written together: each is staged under its temporary name, and [`Outputs::commit`]
/// renames them all once every one is complete and every target can take it. Dropped without a
/// commit (an error on the way), the staged files are removed and nothing is replaced.
#[derive(Default)]
pub struct Outputs {
    staged: Vec<(PathBuf, PathBuf)>,
    unsynced: bool,
}

impl Outputs {
    /// Outputs renamed into place without a sync to disk first: for scratch files that a later
    /// step consumes and that carry a checksum, so one torn by a crash is refused and made
    /// again rather than used.
    pub fn unsynced() -> Self {
        Outputs {
            staged: Vec::new(),
            unsynced: true,
        }
    }

    pub fn stage(&mut self, path: &Path, bytes: &[u8]) -> Result<()> {
        self.stage_with(path, |w| w.write_all(bytes))
    }

    pub fn stage_with(
        &mut self,
        path: &Path,
        fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
    ) -> Result<()> {
        if self.staged.iter().any(|(_, t)| t == path) {
            return Err(Error::io(
                path,
                std::io::Error::other("two outputs of this command have this one name"),
            ));
        }
        if path.is_dir() {
            return Err(Error::io(
                path,
                std::io::Error::other("is a folder, not a file that can be written"),
            ));
        }
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
        let tmp = temp_path(path);
        let result = (|| {
            let file = fs::File::create(&tmp)?;
            let mut w = std::io::BufWriter::new(file);
            fill(&mut w)?;
            let file = w.into_inner().map_err(|e| e.into_error())?;
            if self.unsynced {
                Ok(())
            } else {
                file.sync_all()
            }
        })();
        if let Err(e) = result {
            let _ = fs::remove_file(&tmp);
            return Err(Error::io(path, e));
        }
        self.staged.push((tmp, path.to_path_buf()));
        Ok(())
    }

    /// Renames every staged file onto its target. Targets are checked first (a folder in the
    /// way refuses the whole set), so a failure leaves no output half-replaced.
    pub fn commit(mut self) -> Result<()> {
        if let Some((_, t)) = self.staged.iter().find(|(_, t)| t.is_dir()) {
            return Err(Error::io(
                t,
                std::io::Error::other("is a folder, not a file that can be written"),
            ));
        }
        for (tmp, target) in std::mem::take(&mut self.staged) {
            if let Err(e) = fs::rename(&tmp, &target) {
                let _ = fs::remove_file(&tmp);
                return Err(Error::io(target, e));
            }
        }
        Ok(())
    }
}

impl Drop for Outputs {
    fn drop(&mut self) {
        for (tmp, _) in &self.staged {
            let _ = fs::remove_file(tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_finished_writer_not_yet_reaped_counts_as_gone() {
        assert!(alive(std::process::id()));
        // Not waited for, the child stays a zombie after it exits.
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let pid = child.id();
        let t = std::time::Instant::now();
        while fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|s| !s.contains(") Z")) {
            assert!(t.elapsed().as_secs() < 10, "the child never exited");
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        assert!(
            Path::new(&format!("/proc/{pid}")).exists(),
            "a zombie is still listed"
        );
        assert!(!alive(pid));
        child.wait().unwrap();
        assert!(!alive(pid));
    }

    #[test]
    fn temporaries_name_their_writer() {
        let t = temp_path(Path::new("/x/frame.0001.exr"));
        let name = t.file_name().unwrap().to_str().unwrap();
        assert_eq!(owner(name).map(|o| o.0), Some(std::process::id()));
        assert_eq!(owner(".a.bake.tmp123"), Some((123, "")));
        assert_eq!(owner(".a.bake.tmp123-node7"), Some((123, "node7")));
        assert_eq!(owner("a.tmp12"), None);
        assert_eq!(owner(".a.tmpx"), None);
    }

    #[test]
    fn outputs_commit_together_or_not_at_all() {
        let dir = std::env::temp_dir().join(format!("forestcl-atomic-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(dir.join("b.png")).unwrap();
        let mut o = Outputs::default();
        o.stage(&dir.join("a.exr"), b"exr").unwrap();
        assert!(o.stage(&dir.join("b.png"), b"png").is_err());
        drop(o);
        let left: Vec<_> = fs::read_dir(&dir).unwrap().flatten().collect();
        assert_eq!(left.len(), 1, "only the folder in the way is left");
        // A dead process's temporary is removed, a live one's (ours) kept.
        fs::write(dir.join(".x.exr.tmp4000000000"), b"").unwrap();
        fs::write(temp_path(&dir.join("y.exr")), b"").unwrap();
        assert_eq!(clean_stale(&dir), 1);
        assert!(temp_path(&dir.join("y.exr")).exists());
        fs::remove_dir_all(&dir).unwrap();
    }
}
