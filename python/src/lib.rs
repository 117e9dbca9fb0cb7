//! `hwmrl._hwmrl`: the navigation world for Python. The pure-Python package `hwmrl` wraps these
//! cores as gymnasium's `Env` and `VectorEnv`; everything here speaks numpy and plain types.
//!
//! - [`experiment`]: configs through the CLI's own loader and preflight checks (`ValueError`
//!   with the `file:line: key: message` line).
//! - [`fields`]: the env's `ObsSpace`s as Python sees them, and buffers to numpy arrays (one
//!   copy per field, in Rust).
//! - [`single`], [`vector`]: one `NavEnv`; a `VecEnv` stepped with the GIL released.
//! - [`reference`]: the Rust env's trajectory as JSON, the reference the Python tests compare with.

use std::sync::{Mutex, MutexGuard};

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

// Rust's allocations in this module (Python's own are unaffected), as in the `hwmrl` binary.
#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// mimalloc v3's `mi_option_purge_delay` (the sys crate names no constant for it).
const MI_OPTION_PURGE_DELAY: libmimalloc_sys::mi_option_t = 15;

mod experiment;
mod fields;
mod reference;
mod single;
mod vector;

/// The seed `VecEnv::reset(seed)` gives env `index` (so a single env can replay one of a vector's).
#[pyfunction]
fn env_seed(seed: u64, index: usize) -> u64 {
    hwmrl_envs::env_seed(seed, index)
}

/// An env core's state (behind a `Mutex`: Python may call from any thread).
fn lock<T>(m: &Mutex<T>) -> PyResult<MutexGuard<'_, T>> {
    m.lock()
        .map_err(|_| PyRuntimeError::new_err("the env failed earlier; build a new one"))
}

/// An env failure (a reset that found no valid episode, a map before any episode).
fn runtime(e: impl std::fmt::Display) -> PyErr {
    PyRuntimeError::new_err(e.to_string())
}

#[pymodule]
fn _hwmrl(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // As the `hwmrl` binary: keep freed pages instead of returning them to the kernel, which
    // re-faults and zeroes them on the next step's allocations (src/main.rs measures it).
    // SAFETY: sets a plain option, before this module's own threads exist.
    unsafe { libmimalloc_sys::mi_option_set(MI_OPTION_PURGE_DELAY, -1) };
    m.add_class::<single::NavCore>()?;
    m.add_class::<vector::VecCore>()?;
    m.add_function(wrap_pyfunction!(env_seed, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::presets, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::resolved_config, m)?)?;
    m.add_function(wrap_pyfunction!(reference::reference_trajectory, m)?)?;
    Ok(())
}
