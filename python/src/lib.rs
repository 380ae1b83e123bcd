//! `wirecal._wirecal`, the native half of the Python package `wirecal`:
//! thin bindings over the wirecal crate's public API (no maths of its own).
//! Arrays cross as numpy arrays (float64, C order), errors as the
//! exceptions of `wirecal.errors`, carrying wirecal's message. The long
//! calls (identification, a scenario run, reading a log) release the GIL.

mod arrays;
mod errors;
mod identify;
mod model;
mod study;

use pyo3::prelude::*;

/// The native module; `wirecal/__init__.py` re-exports it.
#[pymodule]
fn _wirecal(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<model::PyRobot>()?;
    m.add_class::<model::PyRig>()?;
    m.add_class::<model::PyModel>()?;
    m.add_class::<identify::PyAnalysis>()?;
    m.add_class::<identify::PySummary>()?;
    m.add_class::<identify::PyIdentification>()?;
    m.add_class::<identify::PyPrediction>()?;
    m.add_class::<study::PyLog>()?;
    m.add_class::<study::PyScenario>()?;
    m.add_function(wrap_pyfunction!(identify::identifiability, m)?)?;
    m.add_function(wrap_pyfunction!(identify::identify, m)?)?;
    m.add_function(wrap_pyfunction!(identify::predict, m)?)?;
    m.add_function(wrap_pyfunction!(model::draw_truth, m)?)?;
    m.add_function(wrap_pyfunction!(study::run, m)?)?;
    m.add_function(wrap_pyfunction!(study::read_log, m)?)?;
    m.add_function(wrap_pyfunction!(study::load_scenario, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
