//! Writing results: atomic file writes and progress bars that stay out of scripts' way.

use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Whether an existing file may be replaced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Overwrite {
    /// Replace it (figures, exports: regenerated at will).
    Allow,
    /// Refuse with an error that names the file (valuable outputs, unless `--force`).
    Refuse,
}

/// Writes `bytes` to `path` atomically: a temporary file in the same directory, then a rename,
/// so a reader never sees a half-written file and a crash leaves the old one intact.
///
/// In a folder being staged ([`StagedDir`]) the file is written plainly: nobody sees the folder
/// before it is swapped in whole, and it is synced once, whole, before that. A temporary file
/// and two fsyncs per file made `reproduce`'s ~200 viewer pages wait on the disk (448 fsyncs,
/// 5.5 ms each on this machine's disk, for `reproduce --quick`).
pub fn write_atomic(path: &Path, bytes: &[u8], overwrite: Overwrite) -> Result<()> {
    if in_staging(path) {
        if overwrite == Overwrite::Refuse && path.exists() {
            bail!(
                "{} exists already; not overwriting it (pass --force to replace it)",
                path.display()
            );
        }
        return std::fs::write(path, bytes)
            .with_context(|| format!("cannot write {}", path.display()));
    }
    match templar::library::write_atomic(path, bytes, overwrite == Overwrite::Allow) {
        Err(templar::library::LibraryError::Exists { .. }) => bail!(
            "{} exists already; not overwriting it (pass --force to replace it)",
            path.display()
        ),
        other => other.with_context(|| format!("cannot write {}", path.display())),
    }
}

/// Makes `dir` ready for a command's outputs before any work starts: creates it, proves it is
/// writable (a probe file created and removed), and removes temporary files a killed run left
/// there. A directory that cannot be written fails here, not after the work.
pub fn prepare_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    tempfile::Builder::new()
        .prefix(".templar-probe-")
        .tempfile_in(dir)
        .with_context(|| format!("cannot write into {}", dir.display()))?;
    templar::library::remove_stale_temporaries(dir);
    Ok(())
}

/// The staging folders being written ([`StagedDir::begin`] to its drop).
static STAGING: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

/// Whether `path` is inside a staging folder being written.
fn in_staging(path: &Path) -> bool {
    STAGING
        .lock()
        .is_ok_and(|folders| folders.iter().any(|folder| path.starts_with(folder)))
}

/// An output folder replaced whole (`reproduce`): the run writes into a staging folder beside
/// `target`, and [`StagedDir::commit`] exchanges the two in one `renameat2(RENAME_EXCHANGE)`,
/// so a kill at any moment leaves at `target` the old folder or the new one, never a mix of
/// two runs' files. The old folder (then at the staging path) is removed after the exchange; a
/// staging folder left by a killed run is removed by the next [`StagedDir::begin`].
///
/// A folder holding anything but a previous run's outputs (no `summary.json`, not empty) is
/// not the run's to replace: it is written in place, as every other command writes.
#[derive(Debug)]
pub struct StagedDir {
    target: PathBuf,
    /// Where the run writes: the staging folder, or `target` itself when written in place.
    path: PathBuf,
}

impl StagedDir {
    /// Prepares `target` ([`prepare_dir`]) and a fresh staging folder beside it.
    pub fn begin(target: &Path) -> Result<Self> {
        prepare_dir(target)?;
        let parent = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let in_place = Self {
            target: target.to_path_buf(),
            path: target.to_path_buf(),
        };
        // `.`, `..` or `/` name no folder a sibling could replace.
        let Some(name) = target.file_name().map(|n| n.to_string_lossy().into_owned()) else {
            return Ok(in_place);
        };
        let prefix = format!(".{name}.templar-staging-");
        remove_stale_stagings(&parent, &prefix);
        let ours = std::fs::read_dir(target)
            .with_context(|| format!("cannot list {}", target.display()))?
            .flatten()
            .all(|e| e.file_name().to_string_lossy().starts_with('.'))
            || target.join("summary.json").is_file();
        if !ours {
            return Ok(in_place);
        }
        let path = parent.join(format!("{prefix}{}", std::process::id()));
        if path.exists() {
            std::fs::remove_dir_all(&path)
                .with_context(|| format!("cannot remove {}", path.display()))?;
        }
        std::fs::create_dir(&path).with_context(|| format!("cannot create {}", path.display()))?;
        if let Ok(mut folders) = STAGING.lock() {
            folders.push(path.clone());
        }
        Ok(Self {
            target: target.to_path_buf(),
            path,
        })
    }

    /// The folder to write the outputs into.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether the outputs go straight into the target (see the type's doc).
    pub fn in_place(&self) -> bool {
        self.path == self.target
    }

    /// Puts the new folder at the target in one atomic exchange, then removes the old one.
    pub fn commit(self) -> Result<()> {
        if self.in_place() {
            return Ok(());
        }
        use rustix::fs::{CWD, RenameFlags, renameat_with, syncfs};
        // Every file of the folder durable before it becomes the target (the files were
        // written without their own fsync, see `write_atomic`): one sync of the file system.
        let folder = std::fs::File::open(&self.path)
            .with_context(|| format!("cannot open {}", self.path.display()))?;
        syncfs(&folder).with_context(|| format!("cannot sync {}", self.path.display()))?;
        renameat_with(CWD, &self.path, CWD, &self.target, RenameFlags::EXCHANGE).with_context(
            || {
                format!(
                    "cannot swap {} into {}",
                    self.path.display(),
                    self.target.display()
                )
            },
        )?;
        // The exchange itself durable; the data is already safe, so a failure is not an error.
        if let Some(parent) = self.target.parent()
            && let Ok(d) = std::fs::File::open(if parent.as_os_str().is_empty() {
                Path::new(".")
            } else {
                parent
            })
        {
            let _ = d.sync_all();
        }
        std::fs::remove_dir_all(&self.path)
            .with_context(|| format!("cannot remove the old {}", self.path.display()))
    }
}

impl Drop for StagedDir {
    fn drop(&mut self) {
        if let Ok(mut folders) = STAGING.lock() {
            folders.retain(|folder| *folder != self.path);
        }
    }
}

/// Removes the staging folders (`prefix` + pid) of processes that are gone.
fn remove_stale_stagings(parent: &Path, prefix: &str) {
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name
            .to_str()
            .and_then(|n| n.strip_prefix(prefix))
            .and_then(|p| p.parse::<u32>().ok())
        else {
            continue;
        };
        if pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists() {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
}

/// [`prepare_dir`] for the directory an output file goes into (its parent, or `.`).
pub fn prepare_parent(file: &Path) -> Result<()> {
    match file.parent() {
        Some(p) if !p.as_os_str().is_empty() => prepare_dir(p),
        _ => prepare_dir(Path::new(".")),
    }
}

/// A progress bar on stderr, hidden with `--quiet` or when stderr is not a terminal (so logs
/// and pipes get no control characters).
pub fn progress(len: u64, message: &str, quiet: bool) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    // One set of lines for every bar: `reproduce` trains its libraries side by side.
    static BARS: std::sync::OnceLock<MultiProgress> = std::sync::OnceLock::new();
    let bars = BARS.get_or_init(|| MultiProgress::with_draw_target(ProgressDrawTarget::stderr()));
    let bar = bars.add(ProgressBar::new(len));
    if let Ok(style) =
        ProgressStyle::with_template("{msg:>12} [{bar:40}] {pos}/{len} {elapsed_precise} eta {eta}")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(message.to_owned());
    bar
}

/// One progress bar per pipeline stage (exploration and training), named
/// `{prefix}{stage}`; hidden like [`progress`].
pub struct StageBars {
    quiet: bool,
    prefix: String,
    bar: std::sync::Mutex<Option<ProgressBar>>,
}

impl StageBars {
    /// Bars whose names start with `prefix` (an ablation's name, or nothing).
    pub fn new(quiet: bool, prefix: &str) -> Self {
        Self {
            quiet,
            prefix: prefix.to_owned(),
            bar: std::sync::Mutex::new(None),
        }
    }

    /// Clears the current bar.
    pub fn finish(&self) {
        if let Ok(mut bar) = self.bar.lock()
            && let Some(b) = bar.take()
        {
            b.finish_and_clear();
        }
    }
}

impl templar::progress::Progress for StageBars {
    fn stage(&self, stage: templar::progress::Stage, total: u64) {
        self.finish();
        let name = format!("{}{}", self.prefix, stage_name(stage));
        if let Ok(mut bar) = self.bar.lock() {
            *bar = Some(progress(total, &name, self.quiet));
        }
    }

    fn tick(&self) {
        if let Ok(bar) = self.bar.lock()
            && let Some(b) = bar.as_ref()
        {
            b.inc(1);
        }
    }
}

/// The name a stage has in progress bars and stage times.
pub fn stage_name(stage: templar::progress::Stage) -> &'static str {
    use templar::progress::Stage;
    match stage {
        Stage::Explore => "explore",
        Stage::Gng => "gng",
        Stage::Metrics => "metrics",
        Stage::Skeleton => "skeleton",
        Stage::Landmarks => "landmarks",
        Stage::Contexts => "contexts",
        Stage::Starts => "starts",
        Stage::Learning => "capabilities",
        Stage::Robustness => "robustness",
        Stage::Joint => "complex",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_then_replaces_when_allowed() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        write_atomic(&path, b"one", Overwrite::Allow).unwrap();
        write_atomic(&path, b"two", Overwrite::Allow).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"two");
        // No temporary file is left behind.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn refuses_to_overwrite_and_keeps_the_old_content() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("library.json");
        write_atomic(&path, b"old", Overwrite::Refuse).unwrap();
        let err = write_atomic(&path, b"new", Overwrite::Refuse).unwrap_err();
        assert!(format!("{err:#}").contains("library.json"));
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
    }

    #[test]
    fn missing_directory_is_an_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("no/such/dir/x.svg");
        let err = write_atomic(&path, b"x", Overwrite::Allow).unwrap_err();
        assert!(format!("{err:#}").contains("no/such/dir"));
    }

    fn contents(dir: &Path) -> Vec<(String, String)> {
        let mut files: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .flatten()
            .map(|e| {
                let name = e.file_name().to_string_lossy().into_owned();
                (name, std::fs::read_to_string(e.path()).unwrap())
            })
            .collect();
        files.sort();
        files
    }

    #[test]
    fn a_staged_folder_replaces_the_old_one_whole_or_not_at_all() {
        let root = tempfile::tempdir().unwrap();
        let out = root.path().join("run");
        std::fs::create_dir(&out).unwrap();
        for (name, text) in [
            ("summary.json", "old"),
            ("fig.svg", "old"),
            ("gone.svg", "old"),
        ] {
            std::fs::write(out.join(name), text).unwrap();
        }
        let old = contents(&out);
        // A run that dies before its commit leaves the old folder as it was.
        let staged = StagedDir::begin(&out).unwrap();
        assert!(!staged.in_place());
        std::fs::write(staged.path().join("summary.json"), "new").unwrap();
        drop(staged);
        assert_eq!(contents(&out), old);
        // A run that commits leaves exactly its own files: nothing of the old run remains.
        let staged = StagedDir::begin(&out).unwrap();
        for (name, text) in [("summary.json", "new"), ("fig.svg", "new")] {
            std::fs::write(staged.path().join(name), text).unwrap();
        }
        let staging = staged.path().to_path_buf();
        staged.commit().unwrap();
        assert_eq!(
            contents(&out),
            vec![
                ("fig.svg".to_owned(), "new".to_owned()),
                ("summary.json".to_owned(), "new".to_owned())
            ]
        );
        assert!(!staging.exists());
        assert_eq!(
            std::fs::read_dir(root.path()).unwrap().count(),
            1,
            "only run/ is left"
        );
    }

    #[test]
    fn a_stale_staging_folder_is_removed_and_a_foreign_folder_written_in_place() {
        let root = tempfile::tempdir().unwrap();
        let out = root.path().join("mine");
        std::fs::create_dir(&out).unwrap();
        std::fs::write(out.join("notes.txt"), "the user's").unwrap();
        // pid 4194304 is above Linux's pid_max: no such process.
        let stale = root.path().join(".mine.templar-staging-4194304");
        std::fs::create_dir(&stale).unwrap();
        let staged = StagedDir::begin(&out).unwrap();
        assert!(!stale.exists());
        assert!(staged.in_place(), "a folder of other files is not replaced");
        assert_eq!(staged.path(), out);
        staged.commit().unwrap();
        assert_eq!(
            std::fs::read_to_string(out.join("notes.txt")).unwrap(),
            "the user's"
        );
    }

    #[test]
    fn a_staged_folder_is_written_plainly_and_still_refuses_overwrites() {
        let root = tempfile::tempdir().unwrap();
        let out = root.path().join("run");
        let staged = StagedDir::begin(&out).unwrap();
        assert!(!staged.in_place());
        let path = staged.path().join("library.json");
        assert!(in_staging(&path));
        write_atomic(&path, b"one", Overwrite::Refuse).unwrap();
        let err = write_atomic(&path, b"two", Overwrite::Refuse).unwrap_err();
        assert!(format!("{err:#}").contains("library.json"));
        let staging = staged.path().to_path_buf();
        staged.commit().unwrap();
        assert_eq!(std::fs::read(out.join("library.json")).unwrap(), b"one");
        // Once swapped in, the folder is written file by file again.
        assert!(!in_staging(&staging.join("library.json")));
        assert!(!in_staging(&out.join("library.json")));
    }

    #[test]
    fn quiet_progress_is_hidden() {
        assert!(progress(10, "test", true).is_hidden());
    }
}
