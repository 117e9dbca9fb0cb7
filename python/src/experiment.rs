//! Configs for Python: a YAML file, YAML text (a Python dict, dumped as JSON) or one of the env
//! presets, with `--set` overrides, loaded by the CLI's loader and checked by its preflight, so
//! includes, presets and every located `file:line: key: message` error are the CLI's own; the
//! errors reach Python as `ValueError`.

use std::path::Path;

use hwmrl::config::{self, ConfigError, EnvConfig, Experiment, Loaded};
use hwmrl::env_factory::EnvBuildError;
use hwmrl::preflight;
use hwmrl_envs::check::Invalid;
use hwmrl_envs::nav::{NavConfig, NavError};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// The env presets of `configs/envs/`, the CLI's files compiled in (an installed package has no
/// checkout to read them from), named by the path the CLI would show in errors.
const PRESETS: [(&str, &str, &str); 3] = [
    (
        "static",
        "configs/envs/nav_static.yaml",
        include_str!("../../configs/envs/nav_static.yaml"),
    ),
    (
        "mild",
        "configs/envs/nav_mild.yaml",
        include_str!("../../configs/envs/nav_mild.yaml"),
    ),
    (
        "dense",
        "configs/envs/nav_dense.yaml",
        include_str!("../../configs/envs/nav_dense.yaml"),
    ),
];

/// The preset names, in order of difficulty.
#[pyfunction]
pub fn presets() -> Vec<&'static str> {
    PRESETS.iter().map(|p| p.0).collect()
}

/// The resolved experiment (what `hwmrl config` prints) as YAML.
#[pyfunction]
pub fn resolved_config(kind: &str, value: &str, sets: Vec<String>) -> PyResult<String> {
    Ok(config::to_yaml(&load(kind, value, &sets)?.config))
}

/// A config problem as Python sees it.
pub fn value_error(e: ConfigError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Load and check an experiment. `kind` is `path` (a YAML file), `yaml` (YAML text; includes
/// resolve from the working directory) or `preset` (a name of [`presets`]).
pub fn load(kind: &str, value: &str, sets: &[String]) -> PyResult<Loaded<Experiment>> {
    let loaded = match kind {
        "path" => return preflight::load(Path::new(value), sets).map_err(value_error),
        "yaml" => config::load_str("<dict>", value, Path::new("."), sets),
        "preset" => {
            let (_, origin, text) = PRESETS.iter().find(|p| p.0 == value).ok_or_else(|| {
                PyValueError::new_err(format!(
                    "preset: `{value}` is not one of {}",
                    presets().join(", ")
                ))
            })?;
            config::load_str(origin, text, Path::new("configs/envs"), sets)
        }
        _ => {
            return Err(PyValueError::new_err(format!(
                "unknown config kind `{kind}`"
            )))
        }
    }
    .map_err(value_error)?;
    // What `preflight::load` does after loading a file.
    preflight::check(&loaded.config).map_err(|e| value_error(loaded.locate(e)))?;
    Ok(loaded)
}

/// The navigation world's settings; another env is a located error at `env.id`.
pub fn nav_config(loaded: &Loaded<Experiment>) -> PyResult<&NavConfig> {
    match &loaded.config.env {
        EnvConfig::Nav(c) => Ok(&c.nav),
        other => Err(value_error(loaded.locate(Invalid::new(
            "env.id",
            format!(
                "the Python bindings serve the navigation env (`nav`), got `{}`",
                other.id()
            ),
        )))),
    }
}

/// An env that the preflight accepted but could not be built after all, placed like the
/// preflight's own errors.
pub fn build_error(loaded: &Loaded<Experiment>, e: EnvBuildError) -> PyErr {
    value_error(loaded.locate(e.invalid().under("env")))
}

/// A navigation env error as a located config error.
pub fn nav_error(loaded: &Loaded<Experiment>, e: NavError) -> PyErr {
    build_error(loaded, EnvBuildError::Nav(e))
}
