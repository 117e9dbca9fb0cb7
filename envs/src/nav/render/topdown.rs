//! Top-down map: rooms, walls, doors, furniture, goal, robot, pedestrians and trajectory.

use image::{Rgb, RgbImage};

use crate::nav::geom::{from_heading, Rect, Vec2};
use crate::nav::scene::{Category, Scene};

/// What to draw on top of the scene.
pub struct MapView<'a> {
    pub robot: (Vec2, f32),
    pub robot_radius: f32,
    pub start: Vec2,
    pub goal: Vec2,
    pub success_distance: f32,
    /// (position, radius, velocity).
    pub pedestrians: &'a [(Vec2, f32, Vec2)],
    pub trajectory: &'a [Vec2],
    /// An agent's annotations (the replay of an episode).
    pub overlay: Option<&'a Overlay>,
}

/// An agent's annotations of an episode, in world coordinates.
#[derive(Clone, Debug, Default)]
pub struct Overlay {
    /// The robot's positions, each with the risk predicted there in [0, 1] (colours the path
    /// from green to red).
    pub path: Vec<(Vec2, f32)>,
    /// Graph nodes at the end of the episode, with their colour.
    pub nodes: Vec<(Vec2, [u8; 3])>,
    /// Sub-goal decisions: where the robot was and the node it chose.
    pub subgoals: Vec<(Vec2, Vec2)>,
}

struct Canvas {
    img: RgbImage,
    origin: Vec2,
    scale: f32,
}

impl Canvas {
    fn px(&self, p: Vec2) -> (f32, f32) {
        (
            (p.x - self.origin.x) * self.scale,
            self.img.height() as f32 - (p.y - self.origin.y) * self.scale,
        )
    }

    fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as u32) < self.img.width() && (y as u32) < self.img.height() {
            self.img.put_pixel(x as u32, y as u32, Rgb(c));
        }
    }

    fn rect(&mut self, r: &Rect, c: [u8; 3]) {
        let (x0, y1) = self.px(Vec2::new(r.min[0], r.min[1]));
        let (x1, y0) = self.px(Vec2::new(r.max[0], r.max[1]));
        for y in y0.floor() as i64..y1.ceil() as i64 {
            for x in x0.floor() as i64..x1.ceil() as i64 {
                self.put(x, y, c);
            }
        }
    }

    fn disc(&mut self, p: Vec2, radius: f32, c: [u8; 3]) {
        let (cx, cy) = self.px(p);
        let r = (radius * self.scale).max(1.5);
        for y in (cy - r).floor() as i64..=(cy + r).ceil() as i64 {
            for x in (cx - r).floor() as i64..=(cx + r).ceil() as i64 {
                let (dx, dy) = (x as f32 + 0.5 - cx, y as f32 + 0.5 - cy);
                if dx * dx + dy * dy <= r * r {
                    self.put(x, y, c);
                }
            }
        }
    }

    fn line(&mut self, a: Vec2, b: Vec2, width: f32, c: [u8; 3]) {
        let n = ((a.distance(b) * self.scale) as usize).max(1);
        for k in 0..=n {
            self.disc(a.lerp(b, k as f32 / n as f32), width / self.scale / 2.0, c);
        }
    }
}

fn darker(c: [u8; 3]) -> [u8; 3] {
    c.map(|v| (v as f32 * 0.6) as u8)
}

/// Render the map at `scale` pixels per metre.
pub fn draw_map(scene: &Scene, view: &MapView, scale: f32) -> RgbImage {
    let b = scene.bounds();
    let margin = 0.3;
    let (w, h) = (
        ((b.w() + 2.0 * margin) * scale) as u32,
        ((b.h() + 2.0 * margin) * scale) as u32,
    );
    let mut cv = Canvas {
        img: RgbImage::from_pixel(w.max(1), h.max(1), Rgb([40, 40, 44])),
        origin: Vec2::new(b.min[0] - margin, b.min[1] - margin),
        scale,
    };
    for room in &scene.rooms {
        cv.rect(&room.rect, room.floor_color);
    }
    let mut solids = scene.solids();
    // Low boxes first so table tops cover their legs.
    solids.sort_by(|a, b| a.z[1].total_cmp(&b.z[1]));
    for s in solids
        .iter()
        .filter(|s| s.category != Category::Wall && s.category != Category::Door)
    {
        cv.rect(&s.rect.shrink(-0.01), darker(s.color));
        cv.rect(&s.rect.shrink(0.02), s.color);
    }
    for wall in &scene.walls {
        cv.rect(&wall.rect, [25, 25, 28]);
    }
    for d in &scene.doors {
        cv.rect(
            &d.rect,
            if d.open {
                [200, 200, 200]
            } else {
                Category::Door.color()
            },
        );
    }
    match view.overlay {
        None => {
            for pair in view.trajectory.windows(2) {
                cv.line(pair[0], pair[1], 2.0, [255, 150, 20]);
            }
        }
        Some(o) => {
            for &(from, node) in &o.subgoals {
                cv.line(from, node, 1.0, [240, 220, 60]);
                cv.disc(node, 0.09, [240, 220, 60]);
            }
            for &(p, c) in &o.nodes {
                cv.disc(p, 0.06, c);
            }
            for pair in o.path.windows(2) {
                let r = pair[1].1.clamp(0.0, 1.0);
                let c = [(255.0 * r) as u8, (255.0 * (1.0 - r)) as u8, 40];
                cv.line(pair[0].0, pair[1].0, 3.0, c);
            }
        }
    }
    cv.disc(view.goal, view.success_distance, [30, 200, 60]);
    cv.disc(view.goal, 0.08, [10, 90, 20]);
    cv.disc(view.start, 0.1, [60, 60, 230]);
    for &(p, r, v) in view.pedestrians {
        cv.disc(p, r, [220, 30, 160]);
        cv.line(p, p + v, 2.0, [120, 0, 80]);
    }
    let (p, heading) = view.robot;
    cv.disc(p, view.robot_radius, [30, 90, 255]);
    cv.line(
        p,
        p + from_heading(heading) * (view.robot_radius + 0.25),
        3.0,
        [255, 255, 255],
    );
    cv.img
}
