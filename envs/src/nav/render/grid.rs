//! Uniform 2-D grids over the scene: box lists per cell (ray acceleration) and room ids per
//! cell (floor and wall colours).

use crate::nav::geom::{Rect, Vec2};

/// Boxes overlapping each cell, stored compactly (CSR).
pub struct BoxGrid {
    pub origin: Vec2,
    pub cell: f32,
    pub w: usize,
    pub h: usize,
    pub start: Vec<u32>,
    pub items: Vec<u32>,
}

impl BoxGrid {
    pub fn new(bounds: Rect, cell: f32, boxes: &[Rect]) -> Self {
        let origin = Vec2::new(bounds.min[0], bounds.min[1]);
        let w = ((bounds.w() / cell).ceil() as usize).max(1);
        let h = ((bounds.h() / cell).ceil() as usize).max(1);
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); w * h];
        for (i, b) in boxes.iter().enumerate() {
            let x0 = (((b.min[0] - origin.x) / cell).floor().max(0.0) as usize).min(w - 1);
            let x1 = (((b.max[0] - origin.x) / cell).floor().max(0.0) as usize).min(w - 1);
            let y0 = (((b.min[1] - origin.y) / cell).floor().max(0.0) as usize).min(h - 1);
            let y1 = (((b.max[1] - origin.y) / cell).floor().max(0.0) as usize).min(h - 1);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    lists[y * w + x].push(i as u32);
                }
            }
        }
        let mut start = Vec::with_capacity(w * h + 1);
        let mut items = Vec::new();
        for l in &lists {
            start.push(items.len() as u32);
            items.extend_from_slice(l);
        }
        start.push(items.len() as u32);
        Self {
            origin,
            cell,
            w,
            h,
            start,
            items,
        }
    }

    #[inline]
    pub fn cell_items(&self, x: usize, y: usize) -> &[u32] {
        let i = y * self.w + x;
        &self.items[self.start[i] as usize..self.start[i + 1] as usize]
    }
}

/// Room index per cell (`NONE` outside rooms).
pub struct RoomMap {
    origin: Vec2,
    inv_res: f32,
    w: usize,
    h: usize,
    ids: Vec<u8>,
}

impl RoomMap {
    pub const NONE: u8 = u8::MAX;

    pub fn new(bounds: Rect, res: f32, rooms: &[Rect]) -> Self {
        let origin = Vec2::new(bounds.min[0], bounds.min[1]);
        let w = ((bounds.w() / res).ceil() as usize).max(1);
        let h = ((bounds.h() / res).ceil() as usize).max(1);
        let mut ids = vec![Self::NONE; w * h];
        for y in 0..h {
            for x in 0..w {
                let p = origin + Vec2::new((x as f32 + 0.5) * res, (y as f32 + 0.5) * res);
                if let Some(r) = rooms.iter().position(|r| r.contains(p)) {
                    ids[y * w + x] = r.min(254) as u8;
                }
            }
        }
        Self {
            origin,
            inv_res: 1.0 / res,
            w,
            h,
            ids,
        }
    }

    #[inline]
    pub fn at(&self, x: f32, y: f32) -> u8 {
        let gx = ((x - self.origin.x) * self.inv_res) as isize;
        let gy = ((y - self.origin.y) * self.inv_res) as isize;
        if gx < 0 || gy < 0 || gx as usize >= self.w || gy as usize >= self.h {
            return Self::NONE;
        }
        self.ids[gy as usize * self.w + gx as usize]
    }
}
