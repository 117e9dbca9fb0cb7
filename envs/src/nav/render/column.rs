//! The 2.5-D column renderer. Every image column is one 2-D ray; the ray collects every box
//! (walls, lintels, furniture) and pedestrian cylinder it crosses, as intervals of planar depth,
//! and each row then picks the nearest surface by its elevation: a box's side, top or underside,
//! a cylinder, the floor or the ceiling. Rays are walked through a uniform grid of boxes and stop
//! behind the first full-height wall, which hides everything further away.
//!
//! Geometry is exact for a pinhole camera: with the column direction scaled to unit forward
//! component, the ray parameter *is* the planar depth, and a row with image-plane height `y`
//! reaches height `h + y·s` at depth `s`.

use super::encode_depth;
use super::grid::{BoxGrid, RoomMap};
use crate::nav::geom::{from_heading, Vec2};
use crate::nav::scene::{Category, Scene};

/// A pedestrian as the renderer sees it.
#[derive(Clone, Copy, Debug)]
pub struct PedView {
    pub pos: Vec2,
    pub radius: f32,
    pub height: f32,
    pub shirt: [u8; 3],
}

/// Output images (each optional): `rgb` `[3, H, W]` planar, `depth` `[H, W]`, `semantic` `[H, W]`.
pub struct Frame<'a> {
    pub rgb: Option<&'a mut [u8]>,
    pub depth: Option<&'a mut [u16]>,
    pub semantic: Option<&'a mut [u8]>,
}

struct RBox {
    min: Vec2,
    max: Vec2,
    z0: f32,
    z1: f32,
    sem: u8,
    color: [f32; 3],
    wall: bool,
    full: bool,
}

#[derive(Clone, Copy)]
struct Span {
    s_in: f32,
    s_out: f32,
    z0: f32,
    z1: f32,
    sem: u8,
    color: [f32; 3],
    /// Brightness of the side face.
    shade: f32,
}

const FLOOR: u16 = u16::MAX;
const CEILING: u16 = u16::MAX - 1;
const SIDE: u8 = 0;
const TOP: u8 = 1;
const BOTTOM: u8 = 2;
const ACCEL_CELL: f32 = 1.0;
const SKIN_COLOR: [f32; 3] = [224.0, 172.0, 135.0];
const HEAD_FRACTION: f32 = 0.16;

pub struct Renderer {
    w: usize,
    h: usize,
    ty: f32,
    col_x: Vec<f32>,
    row_y: Vec<f32>,
    row_inv: Vec<f32>,
    cam_h: f32,
    ceiling: f32,
    depth_min: f32,
    depth_max: f32,
    boxes: Vec<RBox>,
    grid: BoxGrid,
    rooms: RoomMap,
    floor_colors: Vec<[f32; 3]>,
    wall_colors: Vec<[f32; 3]>,
    // Scratch reused across columns and frames.
    spans: Vec<Span>,
    zbuf: Vec<f32>,
    src: Vec<u16>,
    face: Vec<u8>,
    seen: Vec<u32>,
    stamp: u32,
}

fn rgbf(c: [u8; 3]) -> [f32; 3] {
    c.map(|v| v as f32)
}

impl Renderer {
    /// A square `size`² camera with horizontal field of view `hfov` (radians) at `cam_h` metres.
    pub fn new(scene: &Scene, size: usize, hfov: f32, cam_h: f32, depth_range: (f32, f32)) -> Self {
        let (w, h) = (size, size);
        let tx = (hfov / 2.0).tan();
        let ty = tx * h as f32 / w as f32;
        let col_x = (0..w)
            .map(|c| (2.0 * (c as f32 + 0.5) / w as f32 - 1.0) * tx)
            .collect();
        let row_y: Vec<f32> = (0..h)
            .map(|r| (1.0 - 2.0 * (r as f32 + 0.5) / h as f32) * ty)
            .collect();
        let row_inv = row_y.iter().map(|y| 1.0 / y).collect();
        let boxes: Vec<RBox> = scene
            .solids()
            .iter()
            .map(|s| RBox {
                min: Vec2::new(s.rect.min[0], s.rect.min[1]),
                max: Vec2::new(s.rect.max[0], s.rect.max[1]),
                z0: s.z[0],
                z1: s.z[1],
                sem: s.category.id(),
                color: rgbf(s.color),
                wall: s.category == Category::Wall,
                full: s.z[0] <= 0.0 && s.z[1] >= scene.ceiling_height,
            })
            .collect();
        let bounds = scene.bounds();
        let rects: Vec<_> = scene.solids().iter().map(|s| s.rect).collect();
        let rooms: Vec<_> = scene.rooms.iter().map(|r| r.rect).collect();
        Self {
            w,
            h,
            ty,
            col_x,
            row_y,
            row_inv,
            cam_h,
            ceiling: scene.ceiling_height,
            depth_min: depth_range.0,
            depth_max: depth_range.1,
            seen: vec![0; boxes.len()],
            boxes,
            grid: BoxGrid::new(bounds, ACCEL_CELL, &rects),
            rooms: RoomMap::new(bounds, 0.1, &rooms),
            floor_colors: scene.rooms.iter().map(|r| rgbf(r.floor_color)).collect(),
            wall_colors: scene.rooms.iter().map(|r| rgbf(r.wall_color)).collect(),
            spans: Vec::with_capacity(64),
            zbuf: vec![0.0; h],
            src: vec![0; h],
            face: vec![0; h],
            stamp: 0,
        }
    }

    pub fn size(&self) -> (usize, usize) {
        (self.h, self.w)
    }

    /// Render the view from `pos` looking along `heading`.
    pub fn render(&mut self, pos: Vec2, heading: f32, peds: &[PedView], mut out: Frame) {
        let fwd = from_heading(heading);
        let left = Vec2::new(-fwd.y, fwd.x);
        for c in 0..self.w {
            // Unit forward component: the ray parameter is planar depth.
            let d = fwd - left * self.col_x[c];
            let best_full = self.collect(pos, d);
            self.add_pedestrians(pos, d, peds, best_full);
            self.resolve(best_full);
            self.write(c, pos, d, &mut out);
        }
    }

    /// Gather box spans along the ray; returns the depth of the nearest full-height box.
    fn collect(&mut self, o: Vec2, d: Vec2) -> f32 {
        self.spans.clear();
        self.stamp = self.stamp.wrapping_add(1);
        let inv = Vec2::new(1.0 / d.x, 1.0 / d.y);
        let g = &self.grid;
        let gx = (o.x - g.origin.x) / g.cell;
        let gy = (o.y - g.origin.y) / g.cell;
        let mut ix = (gx.floor().max(0.0) as usize).min(g.w - 1) as isize;
        let mut iy = (gy.floor().max(0.0) as usize).min(g.h - 1) as isize;
        let (sx, sy) = (
            if d.x > 0.0 { 1 } else { -1 },
            if d.y > 0.0 { 1 } else { -1 },
        );
        let next_x = |ix: isize| g.origin.x + (ix + (sx > 0) as isize) as f32 * g.cell;
        let next_y = |iy: isize| g.origin.y + (iy + (sy > 0) as isize) as f32 * g.cell;
        let mut t_max_x = if d.x != 0.0 {
            (next_x(ix) - o.x) * inv.x
        } else {
            f32::INFINITY
        };
        let mut t_max_y = if d.y != 0.0 {
            (next_y(iy) - o.y) * inv.y
        } else {
            f32::INFINITY
        };
        let t_dx = (g.cell * inv.x).abs();
        let t_dy = (g.cell * inv.y).abs();
        let mut best_full = f32::INFINITY;
        loop {
            for &bi in self.grid.cell_items(ix as usize, iy as usize) {
                let b = &self.boxes[bi as usize];
                if self.seen[bi as usize] == self.stamp {
                    continue;
                }
                self.seen[bi as usize] = self.stamp;
                let (x1, x2) = ((b.min.x - o.x) * inv.x, (b.max.x - o.x) * inv.x);
                let (y1, y2) = ((b.min.y - o.y) * inv.y, (b.max.y - o.y) * inv.y);
                let (tminx, tmaxx) = (x1.min(x2), x1.max(x2));
                let (tminy, tmaxy) = (y1.min(y2), y1.max(y2));
                let s_in = tminx.max(tminy);
                let s_out = tmaxx.min(tmaxy);
                if !(s_out > s_in && s_in > 1e-4) {
                    continue;
                }
                let color = if b.wall {
                    let p = o + d * (s_in - 0.03);
                    match self.rooms.at(p.x, p.y) {
                        RoomMap::NONE => b.color,
                        r => self.wall_colors[r as usize],
                    }
                } else {
                    b.color
                };
                let shade = if tminx > tminy { 0.8 } else { 0.95 };
                self.spans.push(Span {
                    s_in,
                    s_out,
                    z0: b.z0,
                    z1: b.z1,
                    sem: b.sem,
                    color,
                    shade,
                });
                if b.full && s_in < best_full {
                    best_full = s_in;
                }
            }
            let t_next = t_max_x.min(t_max_y);
            if t_next > best_full {
                break;
            }
            if t_max_x < t_max_y {
                ix += sx;
                t_max_x += t_dx;
                if ix < 0 || ix >= self.grid.w as isize {
                    break;
                }
            } else {
                iy += sy;
                t_max_y += t_dy;
                if iy < 0 || iy >= self.grid.h as isize {
                    break;
                }
            }
        }
        best_full
    }

    fn add_pedestrians(&mut self, o: Vec2, d: Vec2, peds: &[PedView], best_full: f32) {
        let a = d.length_squared();
        for p in peds {
            let head_r = p.radius * 0.5;
            let neck = p.height * (1.0 - HEAD_FRACTION);
            for (r, z0, z1, color, sem) in [
                (p.radius, 0.0, neck, rgbf(p.shirt), Category::Person.id()),
                (head_r, neck, p.height, SKIN_COLOR, Category::Person.id()),
            ] {
                let oc = o - p.pos;
                let b = oc.dot(d);
                let disc = b * b - a * (oc.length_squared() - r * r);
                if disc <= 0.0 {
                    continue;
                }
                let sq = disc.sqrt();
                let (s_in, s_out) = ((-b - sq) / a, (-b + sq) / a);
                if s_in <= 1e-4 || s_in > best_full {
                    continue;
                }
                let n = (o + d * s_in - p.pos) / r;
                let shade = 0.45 + 0.55 * (-n.dot(d) / a.sqrt()).max(0.0);
                self.spans.push(Span {
                    s_in,
                    s_out,
                    z0,
                    z1,
                    sem,
                    color,
                    shade,
                });
            }
        }
    }

    /// Per row: nearest of floor / ceiling and every span (a z-buffer over one column).
    fn resolve(&mut self, best_full: f32) {
        let h = self.cam_h;
        for r in 0..self.h {
            let y = self.row_y[r];
            if y < 0.0 {
                self.zbuf[r] = -h * self.row_inv[r];
                self.src[r] = FLOOR;
            } else {
                self.zbuf[r] = (self.ceiling - h) * self.row_inv[r];
                self.src[r] = CEILING;
            }
        }
        let half = self.h as f32 / 2.0;
        for (si, sp) in self.spans.iter().enumerate() {
            if sp.s_in > best_full {
                continue;
            }
            let (lo, hi) = (sp.z0 - h, sp.z1 - h);
            let y_lo = lo / if sp.z0 > h { sp.s_out } else { sp.s_in };
            let y_hi = hi / if sp.z1 < h { sp.s_out } else { sp.s_in };
            let r0 = ((1.0 - y_hi / self.ty) * half - 0.5).ceil().max(0.0) as usize;
            let r1f = ((1.0 - y_lo / self.ty) * half - 0.5).floor();
            if r1f < 0.0 {
                continue;
            }
            let r1 = (r1f as usize).min(self.h - 1);
            for r in r0..=r1 {
                let y = self.row_y[r];
                let ys = y * sp.s_in;
                let (s, f) = if ys >= lo && ys <= hi {
                    (sp.s_in, SIDE)
                } else if ys > hi {
                    (hi * self.row_inv[r], TOP)
                } else {
                    (lo * self.row_inv[r], BOTTOM)
                };
                if s < self.zbuf[r] {
                    self.zbuf[r] = s;
                    self.src[r] = si as u16;
                    self.face[r] = f;
                }
            }
        }
    }

    fn write(&self, c: usize, o: Vec2, d: Vec2, out: &mut Frame) {
        let (w, n) = (self.w, self.w * self.h);
        if let Some(depth) = out.depth.as_deref_mut() {
            for r in 0..self.h {
                depth[r * w + c] = encode_depth(self.zbuf[r], self.depth_min, self.depth_max);
            }
        }
        if let Some(sem) = out.semantic.as_deref_mut() {
            for r in 0..self.h {
                sem[r * w + c] = match self.src[r] {
                    FLOOR => Category::Floor.id(),
                    CEILING => Category::Ceiling.id(),
                    i => self.spans[i as usize].sem,
                };
            }
        }
        let Some(rgb) = out.rgb.as_deref_mut() else {
            return;
        };
        const CEIL_COLOR: [f32; 3] = [236.0, 236.0, 230.0];
        for r in 0..self.h {
            let s = self.zbuf[r];
            let (base, shade) = match self.src[r] {
                FLOOR => {
                    let p = o + d * s;
                    let base = match self.rooms.at(p.x, p.y) {
                        RoomMap::NONE => CEIL_COLOR,
                        id => self.floor_colors[id as usize],
                    };
                    // Tiles / boards: a 0.5 m checker gives texture for motion cues.
                    let tile = (((p.x * 2.0).floor() + (p.y * 2.0).floor()) as i32 & 1) as f32;
                    (base, 1.0 - 0.07 * tile)
                }
                CEILING => (CEIL_COLOR, 1.0),
                i => {
                    let sp = &self.spans[i as usize];
                    let shade = match self.face[r] {
                        SIDE => sp.shade,
                        TOP => 1.1,
                        _ => 0.6,
                    };
                    (sp.color, shade)
                }
            };
            let light = shade * (1.0 - 0.035 * s.min(10.0));
            let i = r * w + c;
            rgb[i] = (base[0] * light).min(255.0) as u8;
            rgb[n + i] = (base[1] * light).min(255.0) as u8;
            rgb[2 * n + i] = (base[2] * light).min(255.0) as u8;
        }
    }
}
