//! grasp6d._core: thin PyO3 bindings of grasp6d-core. Each function checks array shapes, releases
//! the GIL around the Rust work, and turns core errors into ValueError and Rust panics into
//! RuntimeError (never an abort). Arrays come in without copies when C-contiguous float64.

use pyo3::prelude::*;

mod convert;
mod depth;
mod geometry;
mod hand;
mod object;
mod observed;
mod planning;
mod sim;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    hand::register(m)?;
    object::register(m)?;
    geometry::register(m)?;
    depth::register(m)?;
    sim::register(m)?;
    planning::register(m)?;
    observed::register(m)?;
    m.add_function(wrap_pyfunction!(_panic_for_tests, m)?)?;
    Ok(())
}

/// Panics inside the Rust core's guard, with the GIL released: lets the tests check that a panic
/// becomes a RuntimeError and never aborts the interpreter.
#[pyfunction]
fn _panic_for_tests(py: Python<'_>) -> PyResult<()> {
    py.detach(|| convert::guard(|| -> Result<(), grasp6d_core::Error> { panic!("deliberate test panic") }))
}
