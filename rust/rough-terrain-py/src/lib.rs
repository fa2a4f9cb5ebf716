//! `rough_terrain_env._core`: thin PyO3 bindings over `rough-terrain-core`.
//!
//! Each file mirrors one core module and only converts types; no logic lives here.

use pyo3::prelude::*;

mod analysis;
mod cancel;
mod env;
mod errors;
mod maneuvers;
mod outcome_bands;
mod params;
mod studies;
mod terrain;
mod tire;
mod unmodelled;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("DEFAULT_DT", rough_terrain_core::vehicle::DEFAULT_DT)?;
    analysis::register(m)?;
    env::register(m)?;
    errors::register(m)?;
    maneuvers::register(m)?;
    outcome_bands::register(m)?;
    params::register(m)?;
    studies::register(m)?;
    terrain::register(m)?;
    tire::register(m)?;
    unmodelled::register(m)?;
    Ok(())
}
