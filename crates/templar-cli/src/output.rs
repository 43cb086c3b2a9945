//! Writing results: atomic file writes and progress bars that stay out of scripts' way.

use std::io::IsTerminal as _;
use std::path::Path;

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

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
pub fn write_atomic(path: &Path, bytes: &[u8], overwrite: Overwrite) -> Result<()> {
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
    let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    if let Ok(style) =
        ProgressStyle::with_template("{msg:>12} [{bar:40}] {pos}/{len} {elapsed_precise} eta {eta}")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(message.to_owned());
    bar
}

/// One progress bar per training stage (`templar train`, `templar reproduce`), named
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

impl templar_nav::training::Progress for StageBars {
    fn stage(&self, stage: templar_nav::training::Stage, total: u64) {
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

/// The name a training stage has in progress bars and stage times.
pub fn stage_name(stage: templar_nav::training::Stage) -> &'static str {
    use templar_nav::training::Stage;
    match stage {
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

    #[test]
    fn quiet_progress_is_hidden() {
        assert!(progress(10, "test", true).is_hidden());
    }
}
