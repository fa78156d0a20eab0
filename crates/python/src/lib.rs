//! `mdgsim._core`: thin pyo3 bindings over `mdgsim-env` and `mdgsim-policy`.
//!
//! Arguments are converted while attached to the interpreter, the Rust work
//! runs with the GIL released (`py.detach`), and arrays are handed to NumPy
//! without copying. Errors map onto the exception tree of `mdgsim.errors`.

use pyo3::prelude::*;

/// mimalloc for every Rust allocation of the extension: training and
/// sampling allocate and free a fresh buffer per tensor operation, and
/// glibc's allocator returns large ones to the kernel each time, so a
/// quarter of a training step went to page faults. Its settings come from
/// the environment that `mdgsim/__init__.py` prepares before loading the
/// extension (`MIMALLOC_PURGE_DELAY`, `MIMALLOC_RESERVE_OS_MEMORY`).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

mod actor;
mod arrays;
mod bench;
mod config;
mod env;
mod errors;
mod loading;
mod names;
mod policy;
mod render;
mod runs;
mod scenario;
mod threads;
mod traffic;
mod vector;
mod wosac;

/// The native module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add(
        "BUILTIN_MAX_TRACKS_TO_PREDICT",
        mdgsim_env::builtin::recorder::MAX_TRACKS_TO_PREDICT,
    )?;
    m.add_class::<scenario::Scenario>()?;
    m.add_class::<loading::ScenarioReader>()?;
    m.add_class::<loading::ScenarioDataset>()?;
    m.add_function(wrap_pyfunction!(loading::load_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(loading::save_scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(loading::embedded, m)?)?;
    m.add_class::<env::Env>()?;
    m.add_class::<vector::VecEnv>()?;
    m.add_function(wrap_pyfunction!(render::render_rollout, m)?)?;
    m.add_function(wrap_pyfunction!(env::controlled_count, m)?)?;
    m.add_function(wrap_pyfunction!(names::limits, m)?)?;
    m.add_function(wrap_pyfunction!(names::names, m)?)?;
    m.add_function(wrap_pyfunction!(config::check_selectors, m)?)?;
    m.add_function(wrap_pyfunction!(threads::available_threads, m)?)?;
    m.add_class::<policy::MdgPolicy>()?;
    m.add_class::<traffic::MdgTraffic>()?;
    m.add_class::<actor::MdgActor>()?;
    m.add_function(wrap_pyfunction!(bench::bench_run, m)?)?;
    m.add_function(wrap_pyfunction!(bench::bench_summarise, m)?)?;
    m.add_function(wrap_pyfunction!(bench::bench_plots, m)?)?;
    m.add_function(wrap_pyfunction!(bench::bench_row, m)?)?;
    m.add_function(wrap_pyfunction!(bench::replan_suffix, m)?)?;
    m.add_function(wrap_pyfunction!(wosac::wosac_score, m)?)?;
    m.add_function(wrap_pyfunction!(wosac::wosac_simulate, m)?)?;
    m.add_function(wrap_pyfunction!(wosac::wosac_aggregate, m)?)?;
    m.add_function(wrap_pyfunction!(wosac::wosac_write_submission, m)?)?;
    m.add_function(wrap_pyfunction!(wosac::wosac_joint_scene, m)?)?;
    m.add_function(wrap_pyfunction!(wosac::wosac_score_joint_scenes, m)?)?;
    m.add_function(wrap_pyfunction!(runs::train, m)?)?;
    m.add_function(wrap_pyfunction!(runs::eval_openloop, m)?)?;
    m.add_function(wrap_pyfunction!(runs::eval_guidance, m)?)?;
    m.add_function(wrap_pyfunction!(runs::eval_closedloop, m)?)?;
    Ok(())
}
