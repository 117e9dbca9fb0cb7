//! Scene JSON load / save.

use std::path::Path;

use super::Scene;
use crate::nav::error::NavError;

pub fn load(path: &Path) -> Result<Scene, NavError> {
    let text = std::fs::read_to_string(path).map_err(|source| NavError::Io {
        path: path.into(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|source| NavError::Json {
        path: path.into(),
        source,
    })
}

pub fn save(scene: &Scene, path: &Path) -> Result<(), NavError> {
    let text = serde_json::to_string_pretty(scene).expect("a scene always serialises");
    std::fs::write(path, text).map_err(|source| NavError::Io {
        path: path.into(),
        source,
    })
}
