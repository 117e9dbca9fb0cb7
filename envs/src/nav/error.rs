//! Errors of the navigation world, as values.

use std::path::PathBuf;

/// Everything that can go wrong building, loading or rendering a navigation scene.
#[derive(Debug, thiserror::Error)]
pub enum NavError {
    #[error("invalid config at `{key}`: {message}")]
    Config { key: String, message: String },
    #[error("cannot read or write {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("scene file {path} is not valid scene JSON: {source}")]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error("walls {a} and {b} overlap")]
    OverlappingWalls { a: usize, b: usize },
    #[error("{what} is inside geometry ({hit}) or off the floor")]
    InsideGeometry { what: String, hit: String },
    #[error("the goal at ({x:.2}, {y:.2}) cannot be reached from the start")]
    UnreachableGoal { x: f32, y: f32 },
    #[error("furniture {index} has unknown category `{name}` (known: {known})")]
    UnknownCategory {
        index: usize,
        name: String,
        known: String,
    },
    #[error("invalid scene: {0}")]
    InvalidScene(String),
    #[error(
        "{count} moving obstacles do not fit on {free_area:.1} m² of free floor (at most {max} fit)"
    )]
    ObstacleCountImpossible {
        count: usize,
        max: usize,
        free_area: f32,
    },
    #[error("no valid episode (geodesic distance in [{min}, {max}] m) found in scene {scene}")]
    NoValidEpisode { scene: u64, min: f32, max: f32 },
    #[error("cannot write image {path}: {source}")]
    Image {
        path: PathBuf,
        source: image::ImageError,
    },
}

impl NavError {
    pub fn config(invalid: crate::check::Invalid) -> Self {
        NavError::Config {
            key: invalid.key,
            message: invalid.message,
        }
    }
}
