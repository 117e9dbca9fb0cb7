//! Experiment configuration: the schema ([`schema`]) and the YAML loader with includes,
//! `--set` overrides and located errors ([`loader`]).

pub mod loader;
mod schema;

pub use loader::{load, load_str, merge, to_yaml, ConfigError, Invalid, Loaded, Validate};
pub use schema::*;
