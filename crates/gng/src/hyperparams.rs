//! Hyperparameters of the Growing Neural Gas (Fritzke 1995), checked before training.

use serde::{Deserialize, Serialize};

use crate::errors::GngParamsError;

/// Validated hyperparameters; obtained from [`GngParams::check`], consumed by `fit`.
///
/// Names follow Fritzke (1995): `eps_b`, `eps_n`, `lambda`, `alpha`, `d` (here `error_decay`),
/// `a_max` (here `max_edge_age`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GngValidParams {
    pub(crate) max_nodes: usize,
    pub(crate) lambda: usize,
    pub(crate) eps_b: f32,
    pub(crate) eps_n: f32,
    pub(crate) max_edge_age: u32,
    pub(crate) alpha: f32,
    pub(crate) error_decay: f32,
    pub(crate) max_epochs: usize,
    pub(crate) target_quantisation_error: Option<f32>,
}

impl Default for GngValidParams {
    /// Defaults tuned for 32-D normalised range data (the paper's observations): a network of
    /// up to 600 units (the paper reports 593), learning rates a quarter (winner) and a tenth
    /// (neighbours) of Fritzke's 2-D values, because in 32-D a sample is far from most units and
    /// large steps make units oscillate; Fritzke's `lambda`, `alpha`, `d` and `a_max = 50`.
    fn default() -> Self {
        Self {
            max_nodes: 600,
            lambda: 100,
            eps_b: 0.05,
            eps_n: 0.0006,
            max_edge_age: 50,
            alpha: 0.5,
            error_decay: 0.995,
            max_epochs: 10,
            target_quantisation_error: None,
        }
    }
}

impl GngValidParams {
    /// Maximum number of units; insertion stops there, adaptation goes on.
    pub fn max_nodes(&self) -> usize {
        self.max_nodes
    }
    /// Samples between two unit insertions.
    pub fn lambda(&self) -> usize {
        self.lambda
    }
    /// Learning rate of the winning unit.
    pub fn eps_b(&self) -> f32 {
        self.eps_b
    }
    /// Learning rate of the winner's topological neighbours.
    pub fn eps_n(&self) -> f32 {
        self.eps_n
    }
    /// Edges older than this are removed.
    pub fn max_edge_age(&self) -> u32 {
        self.max_edge_age
    }
    /// Factor applied to the errors of the two units between which a unit is inserted.
    pub fn alpha(&self) -> f32 {
        self.alpha
    }
    /// Factor `d` applied to every unit's error after every sample.
    pub fn error_decay(&self) -> f32 {
        self.error_decay
    }
    /// Number of passes over the data (each in a fresh seeded shuffled order).
    pub fn max_epochs(&self) -> usize {
        self.max_epochs
    }
    /// Stop after the first epoch whose running quantisation error (mean Euclidean distance of
    /// each sample to its winner, measured before adaptation) is at most this.
    pub fn target_quantisation_error(&self) -> Option<f32> {
        self.target_quantisation_error
    }
}

/// Unchecked hyperparameters with chained setters; call [`GngParams::check`] to validate.
///
/// ```
/// let params = gng::GngParams::new().max_nodes(100).lambda(50).check().unwrap();
/// assert_eq!(params.max_nodes(), 100);
/// ```
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub struct GngParams(GngValidParams);

impl GngParams {
    /// The defaults (see [`GngValidParams::default`]).
    pub fn new() -> Self {
        Self::default()
    }
    /// Maximum number of units.
    pub fn max_nodes(mut self, value: usize) -> Self {
        self.0.max_nodes = value;
        self
    }
    /// Samples between two unit insertions.
    pub fn lambda(mut self, value: usize) -> Self {
        self.0.lambda = value;
        self
    }
    /// Learning rate of the winning unit.
    pub fn eps_b(mut self, value: f32) -> Self {
        self.0.eps_b = value;
        self
    }
    /// Learning rate of the winner's neighbours.
    pub fn eps_n(mut self, value: f32) -> Self {
        self.0.eps_n = value;
        self
    }
    /// Maximum edge age `a_max`.
    pub fn max_edge_age(mut self, value: u32) -> Self {
        self.0.max_edge_age = value;
        self
    }
    /// Error reduction `alpha` at insertion.
    pub fn alpha(mut self, value: f32) -> Self {
        self.0.alpha = value;
        self
    }
    /// Global error decay `d` per sample.
    pub fn error_decay(mut self, value: f32) -> Self {
        self.0.error_decay = value;
        self
    }
    /// Number of passes over the data.
    pub fn max_epochs(mut self, value: usize) -> Self {
        self.0.max_epochs = value;
        self
    }
    /// Optional early stop on the running quantisation error (mean Euclidean distance).
    pub fn target_quantisation_error(mut self, value: Option<f32>) -> Self {
        self.0.target_quantisation_error = value;
        self
    }

    /// Validates every field; the first invalid one is reported.
    pub fn check(self) -> Result<GngValidParams, GngParamsError> {
        let p = &self.0;
        let in_unit = |x: f32| x > 0.0 && x <= 1.0;
        if p.max_nodes < 2 {
            return Err(GngParamsError::MaxNodes);
        }
        if p.lambda == 0 {
            return Err(GngParamsError::Lambda);
        }
        if !in_unit(p.eps_b) {
            return Err(GngParamsError::EpsB);
        }
        if !(p.eps_n >= 0.0 && p.eps_n <= p.eps_b) {
            return Err(GngParamsError::EpsN);
        }
        if p.max_edge_age == 0 {
            return Err(GngParamsError::MaxEdgeAge);
        }
        if !in_unit(p.alpha) {
            return Err(GngParamsError::Alpha);
        }
        if !in_unit(p.error_decay) {
            return Err(GngParamsError::ErrorDecay);
        }
        if p.max_epochs == 0 {
            return Err(GngParamsError::MaxEpochs);
        }
        if let Some(t) = p.target_quantisation_error
            && !(t.is_finite() && t >= 0.0)
        {
            return Err(GngParamsError::TargetQuantisationError);
        }
        Ok(self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        assert_eq!(GngParams::new().check(), Ok(GngValidParams::default()));
    }

    #[test]
    fn each_invalid_field_has_its_variant() {
        let p = GngParams::new;
        assert!(matches!(
            p().max_nodes(1).check(),
            Err(GngParamsError::MaxNodes)
        ));
        assert!(matches!(p().lambda(0).check(), Err(GngParamsError::Lambda)));
        assert!(matches!(p().eps_b(0.0).check(), Err(GngParamsError::EpsB)));
        assert!(matches!(
            p().eps_b(f32::NAN).check(),
            Err(GngParamsError::EpsB)
        ));
        assert!(matches!(p().eps_n(0.5).check(), Err(GngParamsError::EpsN)));
        assert!(matches!(p().eps_n(-0.1).check(), Err(GngParamsError::EpsN)));
        assert!(matches!(
            p().max_edge_age(0).check(),
            Err(GngParamsError::MaxEdgeAge)
        ));
        assert!(matches!(p().alpha(1.5).check(), Err(GngParamsError::Alpha)));
        assert!(matches!(
            p().error_decay(0.0).check(),
            Err(GngParamsError::ErrorDecay)
        ));
        assert!(matches!(
            p().max_epochs(0).check(),
            Err(GngParamsError::MaxEpochs)
        ));
        assert!(matches!(
            p().target_quantisation_error(Some(f32::INFINITY)).check(),
            Err(GngParamsError::TargetQuantisationError)
        ));
    }

    #[test]
    fn params_round_trip_through_json() {
        let p = GngParams::new()
            .lambda(42)
            .target_quantisation_error(Some(0.1));
        let text = serde_json::to_string(&p).unwrap();
        assert!(text.contains("\"lambda\":42"));
        let back: GngParams = serde_json::from_str(&text).unwrap();
        assert_eq!(back, p);
    }
}
