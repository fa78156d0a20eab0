//! The thread count rayon's pool takes by default.

use pyo3::prelude::*;

/// The threads this process may run at once (`std::thread::available_parallelism`:
/// the CPU affinity mask and cgroup quota), the size rayon gives its pool
/// when `RAYON_NUM_THREADS` is unset; 1 where it cannot be told.
#[pyfunction]
pub fn available_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}
