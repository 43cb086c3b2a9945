//! The configuration file: TOML text -> raw [`NavSpec`] -> validated spec, with errors that
//! name the file, the field and the accepted range on one line.

use std::path::{Path, PathBuf};

use templar_nav::experiment::{ExperimentError, ExperimentSpec};
use templar_nav::spec::{NavSpec, SpecError};

/// Why a configuration could not be loaded: always a usage error (exit code 2).
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read config file {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The file is not valid TOML, has a value of the wrong type, or names an unknown field.
    #[error("config file {}, line {line}, column {column}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line of the offending text.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The parser's message, on one line.
        message: String,
    },
    /// A field is outside its accepted range.
    #[error("config file {}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The field, its value and the accepted range.
        #[source]
        source: SpecError,
    },
    /// A field of the pipeline part (`[explore]`, `[gng]`, `[contexts]`, ...) is out of range.
    #[error("config file {}", path.display())]
    InvalidExperiment {
        /// The file.
        path: PathBuf,
        /// The field, its value and the accepted range.
        #[source]
        source: ExperimentError,
    },
}

/// A spec that passed validation; nothing downstream re-checks it.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidSpec(NavSpec, ExperimentSpec);

impl ValidSpec {
    /// The paper's defaults.
    pub fn paper() -> Self {
        Self(NavSpec::default(), ExperimentSpec::default())
    }

    /// The validated spec.
    pub fn spec(&self) -> &NavSpec {
        &self.0
    }

    /// The whole validated experiment spec (its domain part is [`ValidSpec::spec`]).
    pub fn experiment(&self) -> &ExperimentSpec {
        &self.1
    }
}

/// 1-based line and column of a byte offset.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = text.get(..offset).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// Parses and validates config `text`, read from `path` (used in messages only).
pub fn parse(path: &Path, text: &str) -> Result<ValidSpec, ConfigError> {
    // The file may hold the whole experiment; the domain part is what most commands use.
    let experiment: ExperimentSpec = toml::from_str(text).map_err(|e| {
        let (line, column) = e
            .span()
            .map_or((1, 1), |span| line_column(text, span.start));
        ConfigError::Parse {
            path: path.to_owned(),
            line,
            column,
            message: e.message().split_whitespace().collect::<Vec<_>>().join(" "),
        }
    })?;
    let spec = experiment.nav();
    spec.validate().map_err(|source| ConfigError::Invalid {
        path: path.to_owned(),
        source,
    })?;
    experiment
        .validate()
        .map_err(|source| ConfigError::InvalidExperiment {
            path: path.to_owned(),
            source,
        })?;
    Ok(ValidSpec(spec, experiment))
}

/// Loads the spec from `path`, or the paper's defaults without one.
pub fn load(path: Option<&Path>) -> Result<ValidSpec, ConfigError> {
    let Some(path) = path else {
        return Ok(ValidSpec::paper());
    };
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
        path: path.to_owned(),
        source,
    })?;
    parse(path, &text)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chain(err: ConfigError) -> String {
        format!("{:#}", anyhow::Error::from(err))
    }

    #[test]
    fn empty_file_gives_the_paper_defaults() {
        let spec = parse(Path::new("c.toml"), "").unwrap();
        assert_eq!(spec, ValidSpec::paper());
        assert_eq!(spec.spec().sensors.rays, 32);
    }

    #[test]
    fn a_set_field_overrides_only_itself() {
        let spec = parse(Path::new("c.toml"), "[world]\nobstacles_min = 11\n").unwrap();
        assert_eq!(spec.spec().world.obstacles_min, 11);
        assert_eq!(spec.spec().world.obstacles_max, 15);
    }

    #[test]
    fn out_of_range_field_names_file_field_and_range() {
        let err = parse(Path::new("bad.toml"), "[sensors]\nrays = 30\n").unwrap_err();
        assert!(matches!(err, ConfigError::Invalid { .. }));
        let msg = chain(err);
        assert!(msg.contains("bad.toml"), "{msg}");
        assert!(msg.contains("sensors.rays"), "{msg}");
        assert!(msg.contains("multiple of 8"), "{msg}");
        assert!(!msg.contains('\n'), "{msg}");
    }

    #[test]
    fn unknown_field_names_the_field_and_the_line() {
        let err = parse(Path::new("c.toml"), "[world]\nsides_min = 5\nsidez = 3\n").unwrap_err();
        assert!(matches!(err, ConfigError::Parse { line: 3, .. }), "{err}");
        let msg = chain(err);
        assert!(msg.contains("sidez"), "{msg}");
        assert!(!msg.contains('\n'), "{msg}");
    }

    #[test]
    fn pipeline_tables_are_accepted_and_checked() {
        let spec = parse(Path::new("c.toml"), "seed = 7\n[explore]\nworlds = 3\n").unwrap();
        assert_eq!(spec.experiment().explore.worlds, 3);
        assert_eq!(spec.experiment().seed, 7);
        let err = parse(Path::new("c.toml"), "[contexts]\ntau_percentile = 2.0\n").unwrap_err();
        assert!(matches!(err, ConfigError::InvalidExperiment { .. }));
        assert!(chain(err).contains("contexts.tau_percentile"));
    }

    #[test]
    fn wrong_type_is_a_parse_error() {
        let err = parse(Path::new("c.toml"), "[agent]\nradius = \"big\"\n").unwrap_err();
        assert!(matches!(err, ConfigError::Parse { line: 2, .. }), "{err}");
    }

    #[test]
    fn missing_file_names_it() {
        let err = load(Some(Path::new("/no/such/templar.toml"))).unwrap_err();
        assert!(matches!(err, ConfigError::Read { .. }));
        assert!(chain(err).contains("/no/such/templar.toml"));
    }

    #[test]
    fn line_and_column_are_one_based() {
        assert_eq!(line_column("ab\ncd", 0), (1, 1));
        assert_eq!(line_column("ab\ncd", 4), (2, 2));
        assert_eq!(line_column("ab", 99), (1, 3));
    }
}
