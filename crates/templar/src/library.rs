//! The versioned capability library file: everything an agent needs to act in a fresh world
//! (contexts with their symmetry group, capabilities, the complex, transition likelihoods) and
//! the provenance that produced it.
//!
//! The file is pretty-printed JSON with `schema_version` first and, last, `kind` ("library") and
//! `checksum`: the SHA-256 of the canonical payload (the library serialised as compact JSON,
//! without those two fields), so a bit flip that still parses is detected. Loading reads the
//! header before anything else, so a file of another kind or schema is reported as such even if
//! the rest of it no longer parses, then checks the checksum and every index and count across
//! the parts ([`CapabilityLibrary::validate`]): a file that loads is safe to use without further
//! checks. Files are written atomically ([`write_atomic`]) and never overwritten without `force`.
//!
//! Schema history: version 1 had no `kind` and no `checksum`; version 2 requires both (a
//! version 1 file is refused as such: retrain it). Within version 2, `extensions` (what a
//! domain learns beside the capabilities, by name) is optional: a file without it loads, and
//! is written back without it, byte for byte.

use std::collections::BTreeMap;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use thiserror::Error;

use crate::capability::CapabilitySet;
use crate::complex::{JointEvidence, JointRule, SimplicialComplex, TransitionModel};
use crate::context::ContextSet;

/// The schema this code reads and writes.
pub const SCHEMA_VERSION: u32 = 2;

/// The `kind` field of a library file (a contexts file says "contexts").
pub const KIND: &str = "library";

/// `sha256:` and the hex SHA-256 of `payload`: the checksum format of templar's files.
pub fn checksum(payload: &[u8]) -> String {
    let digest = Sha256::digest(payload);
    let mut out = String::with_capacity(7 + 64);
    out.push_str("sha256:");
    for byte in digest {
        out.push(char::from(b"0123456789abcdef"[usize::from(byte >> 4)]));
        out.push(char::from(b"0123456789abcdef"[usize::from(byte & 15)]));
    }
    out
}

/// A library that does not serialise to JSON (a map with keys JSON cannot hold: a bug,
/// reported rather than written or hashed as an empty buffer).
#[derive(Debug, Error)]
#[error("the library does not serialise: {0}")]
pub struct SerialiseError(#[from] serde_json::Error);

/// Errors of reading and writing library files; each names the file.
#[derive(Debug, Error)]
pub enum LibraryError {
    /// The operating system refused a read, write or rename.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file exists and `force` was not given.
    #[error("{path}: already exists (use --force to overwrite)")]
    Exists {
        /// The file.
        path: PathBuf,
    },
    /// The file ends early.
    #[error("{path}: truncated at line {line}, column {column}")]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Line where input ended (1-based).
        line: usize,
        /// Column where input ended (1-based).
        column: usize,
    },
    /// The file is not valid JSON, or a field has the wrong type or an invalid value.
    #[error("{path}: line {line}, column {column}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// Line of the error (1-based).
        line: usize,
        /// Column of the error (1-based).
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// There is no `schema_version` field.
    #[error("{path}: no schema_version field; not a capability library")]
    MissingVersion {
        /// The file.
        path: PathBuf,
    },
    /// The file is another kind of templar file (a contexts file, ...).
    #[error("{path}: a {found} file, not a capability library")]
    WrongKind {
        /// The file.
        path: PathBuf,
        /// Its `kind` field.
        found: String,
    },
    /// The stored checksum is missing or does not match the content: the file was damaged or
    /// edited after it was written.
    #[error(
        "{path}: checksum mismatch: the file says {stored}, its content hashes to {actual} (damaged or edited; retrain it)"
    )]
    Checksum {
        /// The file.
        path: PathBuf,
        /// The `checksum` field ("none" without one).
        stored: String,
        /// The checksum of the content.
        actual: String,
    },
    /// The file has another schema version.
    #[error("{path}: schema version {found}, this program reads version {expected}")]
    WrongVersion {
        /// The file.
        path: PathBuf,
        /// The version in the file.
        found: u64,
        /// [`SCHEMA_VERSION`].
        expected: u32,
    },
    /// The library could not be turned into bytes.
    #[error("{path}: {source}")]
    Serialise {
        /// The file.
        path: PathBuf,
        /// Why.
        source: SerialiseError,
    },
    /// The parts of the file do not fit together, or a count or value is impossible; `what`
    /// names the field path.
    #[error("{path}: inconsistent library: {what}")]
    Inconsistent {
        /// The file.
        path: PathBuf,
        /// Which index or size is wrong.
        what: String,
    },
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> LibraryError + '_ {
    move |source| LibraryError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `bytes` to `path` atomically: a temporary file in the same directory (so the rename
/// does not cross file systems), flushed to disk, then renamed over `path`. Readers see the old
/// file or the new one, never a half-written one; on any failure the temporary file is removed.
/// Without `force`, an existing `path` is an error ([`LibraryError::Exists`]), checked by the
/// rename itself so two writers cannot both win.
pub fn write_atomic(path: &Path, bytes: &[u8], force: bool) -> Result<(), LibraryError> {
    let exists = || LibraryError::Exists {
        path: path.to_path_buf(),
    };
    if !force && path.exists() {
        return Err(exists());
    }
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    // The writer's pid in the name lets a later run tell a temporary file left by a killed
    // process from one being written right now ([`remove_stale_temporaries`]).
    let prefix = format!("{TEMP_PREFIX}{}-", std::process::id());
    builder.prefix(&prefix).suffix(TEMP_SUFFIX);
    // tempfile creates 0600 files; results are meant to be shared, so give them the usual 0644.
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o644));
    let mut temp = builder.tempfile_in(dir).map_err(io_error(path))?;
    temp.write_all(bytes).map_err(io_error(path))?;
    temp.as_file().sync_all().map_err(io_error(path))?;
    let persisted = if force {
        temp.persist(path)
    } else {
        temp.persist_noclobber(path)
    };
    // On failure `PersistError` hands back the temporary file; dropping it deletes it.
    if let Err(e) = persisted {
        if !force && e.error.kind() == std::io::ErrorKind::AlreadyExists {
            return Err(exists());
        }
        return Err(io_error(path)(e.error));
    }
    // Make the rename itself durable; not all platforms can open a directory, and the data is
    // already safe, so a failure here is not an error.
    if let Ok(d) = fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

const TEMP_PREFIX: &str = ".templar-";
const TEMP_SUFFIX: &str = ".tmp";

/// Removes the temporary files [`write_atomic`] left in `dir` when its process was killed
/// between creating and renaming them: those whose writer (the pid in the name) is no longer
/// running. Without `/proc` to ask, only files older than a day go. Returns how many were
/// removed; a directory that cannot be listed has none.
pub fn remove_stale_temporaries(dir: &Path) -> usize {
    let Ok(entries) = fs::read_dir(dir) else {
        return 0;
    };
    let proc_fs = Path::new("/proc/self").exists();
    let mut removed = 0;
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(rest) = name
            .to_str()
            .and_then(|n| n.strip_prefix(TEMP_PREFIX))
            .filter(|n| n.ends_with(TEMP_SUFFIX))
        else {
            continue;
        };
        let pid = rest.split('-').next().and_then(|p| p.parse::<u32>().ok());
        let stale = match pid {
            Some(pid) if proc_fs => {
                pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists()
            }
            _ => entry
                .metadata()
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| t.elapsed().ok())
                .is_some_and(|age| age.as_secs() > 24 * 3600),
        };
        if stale && fs::remove_file(entry.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

/// Everything learned, in one file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CapabilityLibrary {
    /// [`SCHEMA_VERSION`] when written by this code.
    pub schema_version: u32,
    /// What produced the library (the full spec, seeds, counts), filled by the domain.
    pub provenance: serde_json::Value,
    /// The landmark contexts and the symmetry group.
    pub contexts: ContextSet,
    /// Names of the predicates of the bag of goals, by index.
    pub predicates: Vec<String>,
    /// Number of actions of the domain.
    pub actions: usize,
    /// The capabilities (vertex ids of the complex) and the infeasible (context, predicate)
    /// pairs.
    pub capabilities: CapabilitySet,
    /// The capability complex.
    pub complex: SimplicialComplex,
    /// The joint evidence the complex was learned from.
    pub joint: JointEvidence,
    /// The rule that turned `joint` into `complex`.
    pub joint_rule: JointRule,
    /// Context transitions under capabilities and simplices.
    pub transitions: TransitionModel,
    /// What the domain learned beside the capabilities, by name (the core neither reads nor
    /// checks it: the domain does); absent from the file when empty.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub extensions: BTreeMap<String, serde_json::Value>,
}

impl CapabilityLibrary {
    /// A library with the given contexts and predicate names and nothing learned yet; the
    /// number of actions comes from the contexts' group.
    pub fn new(
        provenance: serde_json::Value,
        contexts: ContextSet,
        predicates: Vec<String>,
    ) -> Self {
        let actions = contexts.group().actions();
        let outcomes = contexts.len() + 1;
        Self {
            schema_version: SCHEMA_VERSION,
            provenance,
            contexts,
            predicates,
            actions,
            capabilities: CapabilitySet::default(),
            complex: SimplicialComplex::default(),
            joint: JointEvidence::default(),
            joint_rule: JointRule::default(),
            transitions: TransitionModel::new(outcomes, 0.0),
            extensions: BTreeMap::new(),
        }
    }

    /// Checks every index and size across the parts; the error says which.
    pub fn validate(&self) -> Result<(), String> {
        if self.schema_version != SCHEMA_VERSION {
            return Err(format!(
                "schema_version {} != {SCHEMA_VERSION}",
                self.schema_version
            ));
        }
        let group = self.contexts.group();
        let landmarks = self.contexts.landmarks();
        if self.actions != group.actions() {
            return Err(format!(
                "actions = {} but the symmetry group acts on {} actions",
                self.actions,
                group.actions()
            ));
        }
        if self.predicates.len() != group.predicates() {
            return Err(format!(
                "{} predicate names but the symmetry group acts on {} predicates",
                self.predicates.len(),
                group.predicates()
            ));
        }
        let capabilities = self.capabilities.capabilities();
        for (id, c) in capabilities.iter().enumerate() {
            if c.context >= landmarks.len() {
                return Err(format!(
                    "capability {id}: context {} >= {} landmarks",
                    c.context,
                    landmarks.len()
                ));
            }
            if c.predicate >= self.predicates.len() {
                return Err(format!(
                    "capability {id}: predicate {} >= {} predicates",
                    c.predicate,
                    self.predicates.len()
                ));
            }
            // The domain decides a landmark's fine state space (units, units x motion
            // classes, blocked neighbours): the same for all of the landmark's capabilities.
            let states = c.policy.states();
            let first = capabilities
                .iter()
                .find(|other| other.context == c.context)
                .map_or(states, |other| other.policy.states());
            if states == 0 || states != first {
                return Err(format!(
                    "capability {id}: policy has {states} fine states, the first capability of landmark {} has {first}",
                    c.context
                ));
            }
            if c.policy.actions() != self.actions {
                return Err(format!(
                    "capability {id}: policy has {} actions, the library {}",
                    c.policy.actions(),
                    self.actions
                ));
            }
            if self.capabilities.find(c.context, c.predicate) != Some(id) {
                return Err(format!(
                    "capability {id}: duplicate of (context {}, predicate {})",
                    c.context, c.predicate
                ));
            }
        }
        for (i, f) in self.capabilities.infeasible().iter().enumerate() {
            if f.context >= landmarks.len() || f.predicate >= self.predicates.len() {
                return Err(format!(
                    "infeasible pair {i}: (context {}, predicate {}) out of range",
                    f.context, f.predicate
                ));
            }
            counts(&format!("capabilities.infeasible[{i}].success"), &f.success)?;
        }
        for (id, c) in capabilities.iter().enumerate() {
            let at = |field: &str| format!("capabilities.entries[{id}].{field}");
            counts(&at("robustness"), &c.robustness)?;
            // Feasibility is decided on the learned policy's measured success (which needs
            // trials); robustness rollouts may find no fresh start in a rare landmark.
            if c.evaluation.learned.trials == 0 && c.robustness.trials == 0 {
                return Err(format!(
                    "{}: 0 trials (and 0 in robustness), yet the capability is stored as feasible",
                    at("evaluation.learned.trials")
                ));
            }
            counts(&at("evaluation.learned"), &c.evaluation.learned)?;
            counts(&at("evaluation.random"), &c.evaluation.random)?;
            counts(&at("evaluation.straight"), &c.evaluation.straight)?;
            counts(&at("training.late"), &c.training.late)?;
            if c.training.successes > c.training.episodes {
                return Err(format!(
                    "{}: {} successes in {} episodes",
                    at("training.successes"),
                    c.training.successes,
                    c.training.episodes
                ));
            }
        }
        for (simplex, evidence) in self.joint.iter() {
            counts(&format!("joint (simplex {simplex:?})"), evidence)?;
        }
        let n = capabilities.len();
        if let Some(v) = self.complex.max_vertex().filter(|&v| v >= n) {
            return Err(format!("complex vertex {v} >= {n} capabilities"));
        }
        if let Some(v) = self.joint.max_vertex().filter(|&v| v >= n) {
            return Err(format!("joint evidence names capability {v} >= {n}"));
        }
        let (context, capability) = self.transitions.max_ids();
        if let Some(v) = capability.filter(|&v| v >= n) {
            return Err(format!("transition option names capability {v} >= {n}"));
        }
        if let Some(c) = context.filter(|&c| c >= self.transitions.outcomes) {
            return Err(format!(
                "transition names context {c} >= {} outcomes",
                self.transitions.outcomes
            ));
        }
        if !(self.joint_rule.z.is_finite() && self.joint_rule.min_lower_bound.is_finite()) {
            return Err("joint_rule holds a non-finite number".to_string());
        }
        Ok(())
    }

    /// The checksum of the library's canonical payload (compact JSON of its fields), as the
    /// file stores it and `templar show` prints it.
    pub fn checksum(&self) -> Result<String, SerialiseError> {
        Ok(checksum(&serde_json::to_vec(self)?))
    }

    /// The file's bytes: pretty JSON (so parse errors point to a meaningful line), newline at
    /// the end.
    pub fn to_bytes(&self) -> Result<Vec<u8>, SerialiseError> {
        let stored = Stored {
            library: self,
            kind: KIND,
            checksum: self.checksum()?,
        };
        let mut bytes = serde_json::to_vec_pretty(&stored)?;
        bytes.push(b'\n');
        Ok(bytes)
    }

    /// Validates, then writes to `path` atomically; refuses to overwrite unless `force`.
    pub fn save(&self, path: &Path, force: bool) -> Result<(), LibraryError> {
        self.validate().map_err(|what| LibraryError::Inconsistent {
            path: path.to_path_buf(),
            what,
        })?;
        let bytes = self.to_bytes().map_err(|source| LibraryError::Serialise {
            path: path.to_path_buf(),
            source,
        })?;
        write_atomic(path, &bytes, force)
    }

    /// Reads and validates a library file.
    pub fn load(path: &Path) -> Result<Self, LibraryError> {
        let bytes = fs::read(path).map_err(io_error(path))?;
        Self::from_bytes(&bytes, path)
    }

    /// Parses and validates library bytes; `path` only names the source in errors.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, LibraryError> {
        let path_buf = || path.to_path_buf();
        let json_error = |e: serde_json::Error| {
            if e.is_eof() {
                LibraryError::Truncated {
                    path: path_buf(),
                    line: e.line(),
                    column: e.column(),
                }
            } else {
                LibraryError::Parse {
                    path: path_buf(),
                    line: e.line(),
                    column: e.column(),
                    message: e.to_string(),
                }
            }
        };
        let probe = match serde_json::from_slice::<VersionProbe>(bytes) {
            Ok(probe) => probe,
            // The file does not parse as a whole: a version written near the top still tells a
            // file of another schema from a damaged one.
            Err(e) => match scan_version(bytes) {
                Some(v) if v != u64::from(SCHEMA_VERSION) => VersionProbe {
                    schema_version: Some(v),
                    kind: None,
                    checksum: None,
                },
                _ => return Err(json_error(e)),
            },
        };
        if let Some(kind) = probe.kind.as_deref().filter(|&k| k != KIND) {
            return Err(LibraryError::WrongKind {
                path: path_buf(),
                found: kind.to_owned(),
            });
        }
        let found = probe.schema_version;
        let Some(found) = found else {
            return Err(LibraryError::MissingVersion { path: path_buf() });
        };
        if found != u64::from(SCHEMA_VERSION) {
            return Err(LibraryError::WrongVersion {
                path: path_buf(),
                found,
                expected: SCHEMA_VERSION,
            });
        }
        let library: CapabilityLibrary = serde_json::from_slice(bytes).map_err(json_error)?;
        // Validation first: a damaged count or index is named by its field path; the checksum
        // then catches the damage that is still consistent.
        library
            .validate()
            .map_err(|what| LibraryError::Inconsistent {
                path: path_buf(),
                what,
            })?;
        let actual = library
            .checksum()
            .map_err(|source| LibraryError::Serialise {
                path: path_buf(),
                source,
            })?;
        if probe.checksum.as_deref() != Some(actual.as_str()) {
            return Err(LibraryError::Checksum {
                path: path_buf(),
                stored: probe.checksum.unwrap_or_else(|| "none".to_owned()),
                actual,
            });
        }
        Ok(library)
    }
}

/// `successes <= trials`, or an error naming `field`.
fn counts(field: &str, r: &crate::robustness::Robustness) -> Result<(), String> {
    if r.successes > r.trials {
        return Err(format!(
            "{field}: {} successes > {} trials",
            r.successes, r.trials
        ));
    }
    Ok(())
}

/// Reads only the header; every other field is skipped.
#[derive(Deserialize)]
struct VersionProbe {
    schema_version: Option<u64>,
    kind: Option<String>,
    checksum: Option<String>,
}

/// The file as written: the library's fields, then `kind` and `checksum`.
#[derive(Serialize)]
struct Stored<'a> {
    #[serde(flatten)]
    library: &'a CapabilityLibrary,
    kind: &'static str,
    checksum: String,
}

/// The number after the first `"schema_version":` in the first 4 KiB, if any.
fn scan_version(bytes: &[u8]) -> Option<u64> {
    let head = &bytes[..bytes.len().min(4096)];
    let key = b"\"schema_version\"";
    let at = head.windows(key.len()).position(|w| w == key)? + key.len();
    let rest = &head[at..];
    let rest = &rest[rest.iter().position(|b| !b.is_ascii_whitespace())?..];
    let rest = rest.strip_prefix(b":")?;
    let start = rest.iter().position(|b| !b.is_ascii_whitespace())?;
    let digits: Vec<u8> = rest[start..]
        .iter()
        .copied()
        .take_while(u8::is_ascii_digit)
        .collect();
    std::str::from_utf8(&digits).ok()?.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scan_version_finds_the_number_after_the_key() {
        assert_eq!(
            scan_version(b"{\n  \"schema_version\" : 7, \"x\": ["),
            Some(7)
        );
        assert_eq!(scan_version(b"{\"schema_version\":12"), Some(12));
        assert_eq!(scan_version(b"{\"other\": 1}"), None);
        assert_eq!(scan_version(b"{\"schema_version\": \"1\"}"), None);
    }
}
