//! grasp6d._core: thin PyO3 bindings of grasp6d-core.
use pyo3::prelude::*;

#[pymodule]
fn _core(_m: &Bound<'_, PyModule>) -> PyResult<()> {
    Ok(())
}
