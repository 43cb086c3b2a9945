//! `templar show FILE`: the summary of a result file, dispatched on its `kind`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;

use super::{Env, contexts};

/// Options of `templar show`.
#[derive(Debug, Clone, Args)]
pub struct ShowArgs {
    /// A file written by templar (`contexts`, ...).
    pub file: PathBuf,
}

/// The kinds `show` understands, with the schema version of each.
pub const KINDS: &[(&str, u32)] = &[
    (contexts::KIND, contexts::SCHEMA_VERSION),
    (templar::library::KIND, templar::library::SCHEMA_VERSION),
];

/// The `kind` and `schema_version` of a templar result file, checked against [`KINDS`].
pub fn header(value: &serde_json::Value, path: &Path) -> Result<(String, u32)> {
    let kind = value
        .get("kind")
        .and_then(|k| k.as_str())
        .with_context(|| format!("{}: no \"kind\" field: not a templar file", path.display()))?;
    let version = value
        .get("schema_version")
        .and_then(serde_json::Value::as_u64)
        .with_context(|| format!("{}: no \"schema_version\" field", path.display()))?;
    let Some(&(_, supported)) = KINDS.iter().find(|(k, _)| *k == kind) else {
        let known: Vec<&str> = KINDS.iter().map(|(k, _)| *k).collect();
        bail!(
            "{}: unknown kind {kind:?} (known: {})",
            path.display(),
            known.join(", ")
        );
    };
    if version != u64::from(supported) {
        bail!(
            "{}: {kind} file of schema version {version}, this templar reads version {supported}",
            path.display()
        );
    }
    Ok((kind.to_owned(), supported))
}

/// Runs `templar show`.
pub fn run(env: &Env, args: &ShowArgs) -> Result<()> {
    let path = &args.file;
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let value: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
    let (kind, _) = header(&value, path)?;
    match kind.as_str() {
        contexts::KIND => contexts::print(env, &contexts::from_json(value, path)?),
        templar::library::KIND => super::train::show(env, path),
        other => bail!("{}: no viewer for kind {other:?}", path.display()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_kind_and_version_are_named() {
        let path = Path::new("x.json");
        let err = header(
            &serde_json::json!({"kind": "frob", "schema_version": 1}),
            path,
        )
        .unwrap_err();
        assert!(
            format!("{err:#}").contains("unknown kind \"frob\""),
            "{err:#}"
        );
        let err = header(
            &serde_json::json!({"kind": "contexts", "schema_version": 9}),
            path,
        )
        .unwrap_err();
        assert!(format!("{err:#}").contains("version 9"), "{err:#}");
        let err = header(&serde_json::json!({"schema_version": 1}), path).unwrap_err();
        assert!(format!("{err:#}").contains("kind"), "{err:#}");
        assert_eq!(
            header(
                &serde_json::json!({"kind": "contexts", "schema_version": 2}),
                path
            )
            .unwrap(),
            ("contexts".to_owned(), 2)
        );
    }
}
