//! The all-or-nothing write of an import's output folder.
//!
//! Every file is first written into a staging folder beside the output
//! folder (same parent, so on the same file system), where the import is
//! checked again; then the staging folder is renamed into place when the
//! output folder does not exist yet, or its files are moved in one by one,
//! each file it replaces set aside and put back if a later move fails. A
//! staging folder, and any parent folder made for it, is removed whatever
//! happens.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use super::ImportError;

fn unique_suffix() -> String {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.subsec_nanos()).unwrap_or(0);
    format!("{}-{}-{nanos}", std::process::id(), COUNTER.fetch_add(1, Ordering::Relaxed))
}

fn write_error(path: &Path) -> impl FnOnce(std::io::Error) -> ImportError + '_ {
    move |source| ImportError::Write { path: path.to_path_buf(), source }
}

/// A folder under the system's temporary folder, removed when dropped.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new() -> Result<TempDir, ImportError> {
        let path = std::env::temp_dir().join(format!("stepstack-urdf-{}", unique_suffix()));
        std::fs::create_dir_all(&path).map_err(write_error(&path))?;
        Ok(TempDir(path))
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Writes `files` (paths relative to `dir`) into `dir`, making folders as needed.
pub fn write_files(dir: &Path, files: &[(String, &[u8])]) -> Result<(), ImportError> {
    for (relative, bytes) in files {
        let target = dir.join(relative);
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent).map_err(write_error(parent))?;
        }
        std::fs::write(&target, bytes).map_err(write_error(&target))?;
    }
    Ok(())
}

/// The files of an output folder, staged beside it.
pub struct Staged {
    dir: PathBuf,
    files: Vec<String>,
    /// Folders made above the output folder for the staging, outermost first.
    made: Vec<PathBuf>,
    committed: bool,
}

impl Staged {
    /// Stages `files` for the output folder `out`.
    pub fn new(out: &Path, files: &[(String, &[u8])]) -> Result<Staged, ImportError> {
        if out.exists() && !out.is_dir() {
            return Err(ImportError::Output(format!("the output {} exists and is not a folder", out.display())));
        }
        let name = out.file_name().map(|n| n.to_string_lossy().into_owned()).ok_or_else(|| {
            ImportError::Output(format!("the output folder {} needs a name (not `..` or a root)", out.display()))
        })?;
        let parent = out.parent().map(Path::to_path_buf).filter(|p| !p.as_os_str().is_empty()).unwrap_or_else(|| PathBuf::from("."));
        let made = missing_folders(&parent);
        let mut staged = Staged { dir: parent.join(format!(".{name}.staging-{}", unique_suffix())), files: Vec::new(), made, committed: false };
        std::fs::create_dir_all(&staged.dir).map_err(write_error(&staged.dir))?;
        write_files(&staged.dir, files)?;
        staged.files = files.iter().map(|(f, _)| f.clone()).collect();
        Ok(staged)
    }

    /// The staging folder (where the files can be checked before committing).
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// Moves the files into `out`; returns their paths there.
    pub fn commit(mut self, out: &Path) -> Result<Vec<PathBuf>, ImportError> {
        let targets: Vec<PathBuf> = self.files.iter().map(|f| out.join(f)).collect();
        if !out.exists() {
            std::fs::rename(&self.dir, out).map_err(write_error(out))?;
        } else {
            self.move_into(out)?;
        }
        self.committed = true;
        Ok(targets)
    }

    /// Moves each staged file over its target in an existing folder; on a
    /// failure, moves back what was moved and restores what was replaced.
    fn move_into(&self, out: &Path) -> Result<(), ImportError> {
        let aside = self.dir.join(".replaced");
        let mut done: Vec<(PathBuf, PathBuf, Option<PathBuf>)> = Vec::new();
        let mut made_inside: Vec<PathBuf> = Vec::new();
        let mut result = Ok(());
        for (k, relative) in self.files.iter().enumerate() {
            let staged = self.dir.join(relative);
            let target = out.join(relative);
            let step = (|| -> Result<Option<PathBuf>, ImportError> {
                if let Some(parent) = target.parent() {
                    let missing = missing_folders(parent);
                    std::fs::create_dir_all(parent).map_err(write_error(parent))?;
                    made_inside.extend(missing);
                }
                let replaced = if target.symlink_metadata().is_ok() {
                    let keep = aside.join(k.to_string());
                    std::fs::create_dir_all(&aside).map_err(write_error(&aside))?;
                    std::fs::rename(&target, &keep).map_err(write_error(&target))?;
                    Some(keep)
                } else {
                    None
                };
                if let Err(e) = std::fs::rename(&staged, &target) {
                    if let Some(keep) = &replaced {
                        let _ = std::fs::rename(keep, &target);
                    }
                    return Err(write_error(&target)(e));
                }
                Ok(replaced)
            })();
            match step {
                Ok(replaced) => done.push((staged, target, replaced)),
                Err(e) => {
                    result = Err(e);
                    break;
                }
            }
        }
        if result.is_err() {
            for (staged, target, replaced) in done.iter().rev() {
                let _ = std::fs::rename(target, staged);
                if let Some(keep) = replaced {
                    let _ = std::fs::rename(keep, target);
                }
            }
            for dir in made_inside.iter().rev() {
                let _ = std::fs::remove_dir(dir);
            }
        }
        result
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
        if !self.committed {
            for dir in self.made.iter().rev() {
                let _ = std::fs::remove_dir(dir);
            }
        }
    }
}

/// The folders of `path` that do not exist yet, outermost first.
fn missing_folders(path: &Path) -> Vec<PathBuf> {
    let mut missing: Vec<PathBuf> = path.ancestors().take_while(|p| !p.as_os_str().is_empty() && !p.exists()).map(Path::to_path_buf).collect();
    missing.reverse();
    missing
}
