//! The allocentric grid: per cell an occupancy evidence (a clamped count in log-odds style),
//! whether it was ever seen, and the semantic category last seen there; plus, kept up to date
//! as cells change, how many occupied cells lie within the robot's clearance of each cell (the
//! inflation the planner needs, without re-dilating the grid every step).
//!
//! Moving obstacles enter like any obstacle: a cell where a pedestrian stood is occupied until
//! it has been seen free a few times ([`MISS`] against [`MAX_EVIDENCE`]), which is the whole of
//! its decay.

use hwmrl_envs::nav::geom::Vec2;

/// A cell index, `y * side + x`.
pub type Cell = u32;

/// Evidence added by a frame that sees a surface in the cell, and removed by one that sees
/// through it.
pub const HIT: i8 = 2;
pub const MISS: i8 = 1;
/// Clamps: a wall seen many times clears after at most `MAX / MISS` frames that see through.
pub const MAX_EVIDENCE: i8 = 6;
pub const MIN_EVIDENCE: i8 = -4;
/// The largest side in cells (a 1024² grid is 1 MB per byte of state).
pub const MAX_SIDE: usize = 1024;

/// Offsets `(dx, dy)` of the cells whose centres lie within `radius` cells of a centre.
fn disc_offsets(radius: f32) -> Vec<(i32, i32)> {
    let r = radius.ceil() as i32;
    let mut v = Vec::new();
    for dy in -r..=r {
        for dx in -r..=r {
            if ((dx * dx + dy * dy) as f32).sqrt() <= radius {
                v.push((dx, dy));
            }
        }
    }
    v
}

/// Where a square grid's cells lie: its lower-left corner, cell side and cells per side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridFrame {
    pub origin: Vec2,
    pub cell: f32,
    pub side: usize,
}

impl GridFrame {
    pub fn cell_of(&self, p: Vec2) -> Option<Cell> {
        let q = (p - self.origin) / self.cell;
        let s = self.side as f32;
        (q.x >= 0.0 && q.y >= 0.0 && q.x < s && q.y < s)
            .then(|| (q.y as usize * self.side + q.x as usize) as Cell)
    }

    /// The cell of `p`, or the nearest cell on the border when `p` lies outside.
    pub fn clamped_cell(&self, p: Vec2) -> Cell {
        let q = (p - self.origin) / self.cell;
        let m = (self.side - 1) as f32;
        (q.y.clamp(0.0, m) as usize * self.side + q.x.clamp(0.0, m) as usize) as Cell
    }

    pub fn xy(&self, c: Cell) -> (usize, usize) {
        (c as usize % self.side, c as usize / self.side)
    }

    pub fn at(&self, x: usize, y: usize) -> Cell {
        (y * self.side + x) as Cell
    }

    pub fn center(&self, c: Cell) -> Vec2 {
        let (x, y) = self.xy(c);
        self.origin + Vec2::new(x as f32 + 0.5, y as f32 + 0.5) * self.cell
    }

    /// Calls `f` for each cell of the grid whose centre lies within `radius` of `p`.
    pub fn cells_within(&self, p: Vec2, radius: f32, mut f: impl FnMut(Cell)) {
        let Some(centre) = self.cell_of(p) else {
            return;
        };
        let (r, (cx, cy)) = ((radius / self.cell).ceil() as i64, self.xy(centre));
        for dy in -r..=r {
            for dx in -r..=r {
                let (x, y) = (cx as i64 + dx, cy as i64 + dy);
                if x < 0 || y < 0 || x as usize >= self.side || y as usize >= self.side {
                    continue;
                }
                let c = self.at(x as usize, y as usize);
                if self.center(c).distance(p) <= radius {
                    f(c);
                }
            }
        }
    }
}

pub struct MapGrid {
    pub frame: GridFrame,
    pub cell: f32,
    pub side: usize,
    evidence: Vec<i8>,
    explored: Vec<bool>,
    semantic: Vec<u8>,
    /// Occupied cells within the hard (impassable) and soft (costly) radii.
    hard: Vec<u16>,
    soft: Vec<u16>,
    hard_kernel: Vec<(i32, i32)>,
    soft_kernel: Vec<(i32, i32)>,
    /// The cells this frame observed, each once (`mark[c] == stamp`); `surface[c]`: a
    /// surface was seen in it (else only seen through).
    seen: Vec<Cell>,
    surface: Vec<bool>,
    mark: Vec<u32>,
    stamp: u32,
}

impl MapGrid {
    /// A grid of cells of `cell` metres covering `half` metres on each side of `center`; cells
    /// nearer than `hard` metres to an occupied cell are impassable, nearer than `soft` costly.
    pub fn new(center: Vec2, half: f32, cell: f32, hard: f32, soft: f32) -> Self {
        let side = ((2.0 * half / cell).ceil() as usize).clamp(1, MAX_SIDE);
        let n = side * side;
        let extent = side as f32 * cell / 2.0;
        Self {
            frame: GridFrame {
                origin: center - Vec2::new(extent, extent),
                cell,
                side,
            },
            cell,
            side,
            evidence: vec![0; n],
            explored: vec![false; n],
            semantic: vec![0; n],
            hard: vec![0; n],
            soft: vec![0; n],
            hard_kernel: disc_offsets(hard / cell),
            soft_kernel: disc_offsets(soft.max(hard) / cell),
            seen: Vec::new(),
            surface: vec![false; n],
            mark: vec![0; n],
            stamp: 1,
        }
    }

    pub fn len(&self) -> usize {
        self.side * self.side
    }

    pub fn is_empty(&self) -> bool {
        self.side == 0
    }

    pub fn cell_of(&self, p: Vec2) -> Option<Cell> {
        self.frame.cell_of(p)
    }

    pub fn xy(&self, c: Cell) -> (usize, usize) {
        self.frame.xy(c)
    }

    pub fn at(&self, x: usize, y: usize) -> Cell {
        self.frame.at(x, y)
    }

    pub fn center(&self, c: Cell) -> Vec2 {
        self.frame.center(c)
    }

    pub fn is_occupied(&self, c: Cell) -> bool {
        self.evidence[c as usize] > 0
    }

    pub fn is_explored(&self, c: Cell) -> bool {
        self.explored[c as usize]
    }

    /// Too near an occupied cell to enter.
    pub fn is_blocked(&self, c: Cell) -> bool {
        self.hard[c as usize] > 0
    }

    /// Near enough to an occupied cell to cost more.
    pub fn is_near_obstacle(&self, c: Cell) -> bool {
        self.soft[c as usize] > 0
    }

    pub fn semantic(&self, c: Cell) -> u8 {
        self.semantic[c as usize]
    }

    /// The 4-neighbours inside the grid.
    pub fn neighbours4(&self, c: Cell) -> impl Iterator<Item = Cell> + '_ {
        let (x, y) = self.xy(c);
        let s = self.side;
        [(0i64, 1i64), (0, -1), (1, 0), (-1, 0)]
            .into_iter()
            .map(move |(dx, dy)| (x as i64 + dx, y as i64 + dy))
            .filter(move |&(x, y)| x >= 0 && y >= 0 && (x as usize) < s && (y as usize) < s)
            .map(move |(x, y)| (y as usize * s + x as usize) as Cell)
    }

    /// A seen-free cell next to an unknown one: where exploring continues.
    pub fn is_frontier(&self, c: Cell) -> bool {
        self.is_explored(c)
            && !self.is_occupied(c)
            && self.neighbours4(c).any(|n| !self.is_explored(n))
    }

    /// Record that this frame saw through `c` (free).
    pub fn see_free(&mut self, c: Cell) {
        self.see(c, false);
    }

    /// Record that this frame saw a surface of category `semantic` in `c`.
    pub fn see_surface(&mut self, c: Cell, semantic: u8) {
        self.semantic[c as usize] = semantic;
        self.see(c, true);
    }

    fn see(&mut self, c: Cell, surface: bool) {
        let i = c as usize;
        if self.mark[i] != self.stamp {
            self.mark[i] = self.stamp;
            self.seen.push(c);
        }
        // A surface seen in a cell some ray also crossed: the surface wins.
        self.surface[i] |= surface;
    }

    /// Apply the frame's observations: each cell seen once, however many rays crossed it.
    pub fn end_frame(&mut self) {
        let seen = std::mem::take(&mut self.seen);
        for &c in &seen {
            let surface = std::mem::take(&mut self.surface[c as usize]);
            self.add_evidence(c, if surface { HIT } else { -MISS });
            self.explored[c as usize] = true;
        }
        self.seen = seen;
        self.seen.clear();
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.mark.fill(0);
            self.stamp = 1;
        }
    }

    /// Mark `c` occupied at once (the robot bumped into something it did not see).
    pub fn set_occupied(&mut self, c: Cell) {
        let now = self.evidence[c as usize];
        self.add_evidence(c, MAX_EVIDENCE - now);
        self.explored[c as usize] = true;
    }

    /// Mark `c` free and explored (the robot's own footprint).
    pub fn set_free(&mut self, c: Cell) {
        let now = self.evidence[c as usize];
        self.add_evidence(c, MIN_EVIDENCE - now);
        self.explored[c as usize] = true;
    }

    fn add_evidence(&mut self, c: Cell, delta: i8) {
        let i = c as usize;
        let was = self.evidence[i] > 0;
        self.evidence[i] =
            (self.evidence[i].saturating_add(delta)).clamp(MIN_EVIDENCE, MAX_EVIDENCE);
        let is = self.evidence[i] > 0;
        if was != is {
            self.inflate(c, if is { 1 } else { -1 });
        }
    }

    /// Add `sign` to the hard and soft counts around `c`.
    fn inflate(&mut self, c: Cell, sign: i32) {
        let (x, y) = self.xy(c);
        let s = self.side as i32;
        for (kernel, counts) in [
            (&self.hard_kernel, &mut self.hard),
            (&self.soft_kernel, &mut self.soft),
        ] {
            for &(dx, dy) in kernel.iter() {
                let (nx, ny) = (x as i32 + dx, y as i32 + dy);
                if nx >= 0 && ny >= 0 && nx < s && ny < s {
                    let v = &mut counts[(ny * s + nx) as usize];
                    *v = (*v as i32 + sign).max(0) as u16;
                }
            }
        }
    }
}

/// The grid as A* sees it: blocked cells impassable, unknown ones at `unknown` times a free
/// cell's cost, cells near obstacles at twice their cost.
pub struct MapCosts<'a> {
    pub map: &'a MapGrid,
    pub unknown: u32,
}

impl MapGrid {
    pub fn costs(&self, unknown_cost: f32) -> MapCosts<'_> {
        MapCosts {
            map: self,
            unknown: (super::planner::FREE as f32 * unknown_cost).round() as u32,
        }
    }
}

impl super::planner::CostGrid for MapCosts<'_> {
    fn side(&self) -> usize {
        self.map.side
    }

    fn cost(&self, c: Cell) -> Option<u32> {
        if self.map.is_blocked(c) {
            return None;
        }
        let base = if self.map.is_explored(c) {
            super::planner::FREE
        } else {
            self.unknown
        };
        Some(if self.map.is_near_obstacle(c) {
            2 * base
        } else {
            base
        })
    }

    fn is_frontier(&self, c: Cell) -> bool {
        self.map.is_frontier(c)
    }
}
