//! The reference for `bench/python_env.py`: the same steps as `NavigationEnv.step`, timed
//! inside Rust, so the benchmark can tell the cost of crossing into Python from the step itself.

use std::time::Instant;

use pyo3::prelude::*;

use super::spec::spec_from;
use super::world_error;
use crate::driver::{Driver, discrete_action};
use crate::episode::Reward;
use crate::worlds::WorldSource;

/// Seconds that `steps` steps take in Rust in world `world` (actions `k % 17`, a reset when an
/// episode ends, each step followed by the scan): what `NavigationEnv.step` runs per call.
#[pyfunction]
#[pyo3(signature = (world, steps, spec = None))]
pub fn rust_step_seconds(
    py: Python<'_>,
    world: u64,
    steps: usize,
    spec: Option<&Bound<'_, PyAny>>,
) -> PyResult<f64> {
    let nav = spec_from(spec)?.nav();
    let mut driver = Driver::new(nav.clone(), Reward::default(), None);
    let source = WorldSource::Seed(world);
    driver
        .reset(source.clone())
        .map_err(|e| world_error(py, &e))?;
    let mut ranges = vec![0.0; nav.sensors.rays];
    let clock = Instant::now();
    for k in 0..steps {
        let action = discrete_action((k % 17) as i64).unwrap_or(templar_nav::actions::Action {
            heading: 0.0,
            speed: 0.0,
        });
        let over = match driver.step(action) {
            Ok(t) => t.terminated || t.truncated,
            Err(_) => true,
        };
        if let Some(e) = driver.episode() {
            e.observe(&mut ranges);
        }
        if over {
            driver
                .reset(source.clone())
                .map_err(|e| world_error(py, &e))?;
        }
    }
    std::hint::black_box(&ranges);
    Ok(clock.elapsed().as_secs_f64())
}
