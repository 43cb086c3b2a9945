//! Specs from Python dicts: the schema of the TOML file (`ExperimentSpec`), read from JSON text
//! with the path of every field kept, so an error names `explore.worlds` as the CLI does.

use templar_nav::experiment::{ExperimentError, ExperimentSpec};
use templar_nav::spec::SpecError;

/// A spec that does not parse or does not validate, with the dotted path of the field at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct SpecFieldError {
    /// Dotted path of the field (`world.sides_min`); empty when the document as a whole is bad.
    pub field: String,
    /// The message, as the CLI prints it for the same value in a TOML file.
    pub message: String,
}

/// Parses `json` (an object of the TOML file's schema; absent fields keep the paper's
/// defaults) and validates it.
pub fn parse_spec(json: &str) -> Result<ExperimentSpec, SpecFieldError> {
    let mut deserializer = serde_json::Deserializer::from_str(json);
    let spec: ExperimentSpec =
        serde_path_to_error::deserialize(&mut deserializer).map_err(|e| SpecFieldError {
            field: path_of(e.path()),
            message: format!("invalid spec: {}", e.inner()),
        })?;
    check_spec(&spec)?;
    Ok(spec)
}

/// Validates `spec` with the CLI's rules and messages.
pub fn check_spec(spec: &ExperimentSpec) -> Result<(), SpecFieldError> {
    spec.validate().map_err(|e| SpecFieldError {
        field: field_of(&e),
        message: e.to_string(),
    })
}

fn path_of(path: &serde_path_to_error::Path) -> String {
    let text = path.to_string();
    // The root is printed as ".".
    if text == "." { String::new() } else { text }
}

fn field_of(error: &ExperimentError) -> String {
    match error {
        ExperimentError::Domain(SpecError::Field { field, .. })
        | ExperimentError::Field { field, .. } => (*field).to_owned(),
        ExperimentError::Gng(_) => "gng".to_owned(),
        ExperimentError::Domain(SpecError::Toml(_)) | ExperimentError::Toml(_) => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_object_is_the_papers_spec() {
        assert_eq!(parse_spec("{}").unwrap(), ExperimentSpec::default());
    }

    #[test]
    fn an_unknown_field_is_named_with_its_path() {
        let err = parse_spec(r#"{"explore": {"wrolds": 3}}"#).unwrap_err();
        assert_eq!(err.field, "explore.wrolds");
        assert!(err.message.contains("unknown field `wrolds`"), "{err}");
    }

    #[test]
    fn a_wrong_type_is_named_with_its_path() {
        let err = parse_spec(r#"{"world": {"sides_min": "four"}}"#).unwrap_err();
        assert_eq!(err.field, "world.sides_min");
    }

    #[test]
    fn an_out_of_range_value_has_the_toml_message() {
        let err = parse_spec(r#"{"sensors": {"rays": 30}}"#).unwrap_err();
        assert_eq!(err.field, "sensors.rays");
        let toml = ExperimentSpec::from_toml_str("[sensors]\nrays = 30\n").unwrap_err();
        assert_eq!(err.message, toml.to_string());
        let err = parse_spec(r#"{"goals": {"cone_degrees": 120.0}}"#).unwrap_err();
        assert_eq!(err.field, "goals.cone_degrees");
    }

    #[test]
    fn a_field_of_the_training_section_is_named_with_its_path() {
        let err = parse_spec(r#"{"training": {"step_budget": "six"}}"#).unwrap_err();
        assert_eq!(err.field, "training.step_budget");
        let err = parse_spec(r#"{"complex": {"joint_rollouts": 10}}"#).unwrap_err();
        assert_eq!(err.field, "complex.joint_rollouts");
        assert!(
            err.message.contains("moved to training.joint_rollouts"),
            "{err}"
        );
    }
}
