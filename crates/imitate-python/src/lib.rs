//! The native module of the `imitate` Python package (`imitate._native`; the package's
//! `__init__.py` re-exports it, and `python/imitate/_native.pyi` types it): demonstrations,
//! policies, training and evaluation, on native environments or any Gymnasium environment
//! stepped through the bridge ([`gym_env`]). Every error reaches Python as an exception naming
//! the argument or field ([`errors`]).

mod arrays;
mod demos;
mod env_arg;
mod errors;
mod evaluation;
mod gym_env;
mod overrides;
mod policy;
mod progress;
mod resume;
mod spaces;
mod training;

use pyo3::prelude::*;

/// The environment ids implemented natively (stepped without Python).
#[pyfunction]
fn native_env_ids() -> Vec<&'static str> {
    imitate_envs::registered_ids()
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", imitate::VERSION)?;
    m.add_class::<demos::Demonstrations>()?;
    m.add_class::<policy::Policy>()?;
    m.add_function(wrap_pyfunction!(training::train, m)?)?;
    m.add_function(wrap_pyfunction!(training::record_demos, m)?)?;
    m.add_function(wrap_pyfunction!(evaluation::evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(native_env_ids, m)?)?;
    Ok(())
}
