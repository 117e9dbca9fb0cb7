//! Small 2-D helpers; the floor plane is (x, y), heights are z.

pub use rapier3d::glamx::Vec2;
use serde::{Deserialize, Serialize};

/// Axis-aligned rectangle on the floor plane.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    pub min: [f32; 2],
    pub max: [f32; 2],
}

impl Rect {
    pub fn new(x0: f32, y0: f32, x1: f32, y1: f32) -> Self {
        Self {
            min: [x0.min(x1), y0.min(y1)],
            max: [x0.max(x1), y0.max(y1)],
        }
    }
    pub fn w(&self) -> f32 {
        self.max[0] - self.min[0]
    }
    pub fn h(&self) -> f32 {
        self.max[1] - self.min[1]
    }
    pub fn area(&self) -> f32 {
        self.w() * self.h()
    }
    pub fn center(&self) -> Vec2 {
        Vec2::new(
            0.5 * (self.min[0] + self.max[0]),
            0.5 * (self.min[1] + self.max[1]),
        )
    }
    pub fn contains(&self, p: Vec2) -> bool {
        p.x >= self.min[0] && p.x <= self.max[0] && p.y >= self.min[1] && p.y <= self.max[1]
    }
    pub fn shrink(&self, m: f32) -> Rect {
        Rect {
            min: [self.min[0] + m, self.min[1] + m],
            max: [self.max[0] - m, self.max[1] - m],
        }
    }
    /// Overlap extents (x, y); both positive means the interiors intersect.
    pub fn overlap(&self, o: &Rect) -> (f32, f32) {
        (
            self.max[0].min(o.max[0]) - self.min[0].max(o.min[0]),
            self.max[1].min(o.max[1]) - self.min[1].max(o.min[1]),
        )
    }
    pub fn intersects(&self, o: &Rect, margin: f32) -> bool {
        let (ox, oy) = self.overlap(o);
        ox > -margin && oy > -margin
    }
    /// Distance from a point to the rectangle (0 inside).
    pub fn distance(&self, p: Vec2) -> f32 {
        let dx = (self.min[0] - p.x).max(p.x - self.max[0]).max(0.0);
        let dy = (self.min[1] - p.y).max(p.y - self.max[1]).max(0.0);
        (dx * dx + dy * dy).sqrt()
    }
}

/// Angle wrapped to (-π, π].
pub fn wrap_angle(a: f32) -> f32 {
    let tau = std::f32::consts::TAU;
    let mut a = a % tau;
    if a > std::f32::consts::PI {
        a -= tau;
    } else if a <= -std::f32::consts::PI {
        a += tau;
    }
    a
}

/// `v` (world frame) expressed in a frame rotated by `heading`.
pub fn to_local(v: Vec2, heading: f32) -> Vec2 {
    let (s, c) = heading.sin_cos();
    Vec2::new(c * v.x + s * v.y, -s * v.x + c * v.y)
}

pub fn from_heading(heading: f32) -> Vec2 {
    let (s, c) = heading.sin_cos();
    Vec2::new(c, s)
}
