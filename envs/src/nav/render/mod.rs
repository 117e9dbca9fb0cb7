//! Rendering: the column renderer (RGB, depth, semantics) and the top-down map.

mod column;
mod grid;
mod topdown;

pub use column::{Frame, PedView, Renderer};
pub use topdown::{draw_map, MapView, Overlay};

/// Encode a planar depth (m) as u16: `depth_min` → 0, `depth_max` → 65535, clipped.
#[inline]
pub fn encode_depth(d: f32, min: f32, max: f32) -> u16 {
    (((d - min) / (max - min)).clamp(0.0, 1.0) * 65535.0 + 0.5) as u16
}

/// Inverse of [`encode_depth`].
pub fn decode_depth(v: u16, min: f32, max: f32) -> f32 {
    min + v as f32 / 65535.0 * (max - min)
}
