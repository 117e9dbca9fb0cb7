//! Occupancy grid inflated by a radius, geodesic distance and reachability.
//!
//! A cell is free when its centre lies on a room floor and is more than `inflate` (+1 cm) from every
//! solid lower than the robot. Paths use 16 neighbours (see `successors`); costs are integer
//! millimetres so searches order them exactly.
//!
//! The searches run on flat per-cell arrays ([`NavGrid::search`]): the `pathfinding` crate's
//! generic Dijkstra / A* key their nodes by hash map, which made them most of an episode reset
//! and of the per-step reach labels. `pathfinding` stays, as a dev-dependency, the reference the
//! tests compare with.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::geom::{Rect, Vec2};
use super::scene::Scene;

pub const UNREACHABLE: f32 = f32::INFINITY;

/// Extra clearance of free cell centres, so episodes and pedestrians never start in contact.
pub const CLEARANCE: f32 = 0.01;

pub struct NavGrid {
    pub origin: Vec2,
    pub res: f32,
    pub w: usize,
    pub h: usize,
    pub inflate: f32,
    free: Vec<bool>,
    /// Cells blocked by moving obstacles when `blocked[i] == stamp`.
    blocked: Vec<u32>,
    stamp: u32,
    /// Per cell, a bit per entry of `steps` whose move the static grid allows.
    moves: Vec<u16>,
    steps: [Step; 16],
    /// Per free cell, the id of its connected component (`u32::MAX` for occupied cells).
    component_of: Vec<u32>,
    /// The least cost (mm) of a move per metre it covers: paths cost at least this much per
    /// metre of straight line between their ends.
    min_mm_per_m: f32,
}

/// A cell offset `(dx, dy)`.
type Offset = (i64, i64);

/// The 16 moves of a search (side, diagonal, knight): the target's offset, and the other
/// cells the move crosses, which must be free too.
const MOVES: [(Offset, &[Offset]); 16] = [
    ((1, 0), &[]),
    ((-1, 0), &[]),
    ((0, 1), &[]),
    ((0, -1), &[]),
    ((1, 1), &[(1, 0), (0, 1)]),
    ((1, -1), &[(1, 0), (0, -1)]),
    ((-1, 1), &[(-1, 0), (0, 1)]),
    ((-1, -1), &[(-1, 0), (0, -1)]),
    ((2, 1), &[(1, 0), (0, 1), (1, 1)]),
    ((1, 2), &[(1, 0), (0, 1), (1, 1)]),
    ((2, -1), &[(1, 0), (0, -1), (1, -1)]),
    ((1, -2), &[(1, 0), (0, -1), (1, -1)]),
    ((-2, 1), &[(-1, 0), (0, 1), (-1, 1)]),
    ((-1, 2), &[(-1, 0), (0, 1), (-1, 1)]),
    ((-2, -1), &[(-1, 0), (0, -1), (-1, -1)]),
    ((-1, -2), &[(-1, 0), (0, -1), (-1, -1)]),
];

/// One of `MOVES` on a grid of a given width: cell offsets and cost (mm).
#[derive(Clone, Copy, Default)]
struct Step {
    crosses: [i64; 4],
    len: usize,
    cost: u32,
}

/// A search's heap key: ordered by estimated total cost, then cost so far, then cell, as the
/// tuple `(f, g, cell)` would be, in one integer.
fn key(f: u32, g: u32, cell: u32) -> u128 {
    (f as u128) << 64 | (g as u128) << 32 | cell as u128
}

/// The parents a search settled, to walk a path back from its target.
struct Parents {
    parent: Vec<u32>,
    source: u32,
}

impl Parents {
    fn get(&self, c: &u32) -> Option<&u32> {
        (*c != self.source).then(|| &self.parent[*c as usize])
    }
}

/// Geodesic distance (m) from every free cell to one goal.
pub struct DistanceField {
    dist: Vec<f32>,
}

impl NavGrid {
    /// The grid of `scene` for a disc of radius `inflate` whose top is at `height`.
    pub fn new(scene: &Scene, inflate: f32, height: f32, res: f32) -> Self {
        let b = scene.bounds();
        let origin = Vec2::new(b.min[0], b.min[1]);
        let (w, h) = (
            ((b.w() / res).ceil() as usize).max(1),
            ((b.h() / res).ceil() as usize).max(1),
        );
        let mut g = NavGrid {
            origin,
            res,
            w,
            h,
            inflate,
            free: vec![false; w * h],
            blocked: vec![0; w * h],
            stamp: 1,
            moves: Vec::new(),
            steps: [Step::default(); 16],
            min_mm_per_m: 0.0,
            component_of: Vec::new(),
        };
        for room in &scene.rooms {
            g.for_cells_near(&room.rect, 0.0, |g, i, c| {
                if room.rect.contains(c) {
                    g.free[i] = true;
                }
            });
        }
        for s in scene.solids().iter().filter(|s| s.z[0] < height) {
            g.for_cells_near(&s.rect, inflate, |g, i, c| {
                if s.rect.distance(c) < inflate + CLEARANCE || s.rect.contains(c) {
                    g.free[i] = false;
                }
            });
        }
        g.plan_moves();
        g.label_components();
        g
    }

    /// Fill `component_of` by a flood fill along the static moves.
    fn label_components(&mut self) {
        let mut component = vec![u32::MAX; self.free.len()];
        let mut stack = Vec::new();
        let mut next = 0;
        for start in self.free_cells() {
            if component[start as usize] != u32::MAX {
                continue;
            }
            component[start as usize] = next;
            stack.push(start);
            while let Some(i) = stack.pop() {
                for (j, _) in self.successors(i, false) {
                    if component[j as usize] == u32::MAX {
                        component[j as usize] = next;
                        stack.push(j);
                    }
                }
            }
            next += 1;
        }
        self.component_of = component;
    }

    /// Whether [`NavGrid::path`] finds a path, without searching for it.
    pub fn connected(&self, from: Vec2, to: Vec2) -> bool {
        match (self.snap(from, false), self.snap(to, false)) {
            (Some(a), Some(b)) => self.component_of[a as usize] == self.component_of[b as usize],
            _ => false,
        }
    }

    /// Fill `steps` and `moves` from `MOVES` and the static grid.
    fn plan_moves(&mut self) {
        let w = self.w as i64;
        self.min_mm_per_m = f32::INFINITY;
        for (step, &((dx, dy), via)) in self.steps.iter_mut().zip(&MOVES) {
            let len = ((dx * dx + dy * dy) as f32).sqrt();
            step.cost = (self.res * 1000.0 * len).round() as u32;
            self.min_mm_per_m = self.min_mm_per_m.min(step.cost as f32 / (self.res * len));
            step.len = 1 + via.len();
            for (k, &(x, y)) in std::iter::once(&(dx, dy)).chain(via).enumerate() {
                step.crosses[k] = y * w + x;
            }
        }
        let free_at = |x: i64, y: i64| {
            x >= 0 && y >= 0 && x < w && y < self.h as i64 && self.free[(y * w + x) as usize]
        };
        self.moves = (0..self.w * self.h)
            .map(|i| {
                let (x, y) = ((i % self.w) as i64, (i / self.w) as i64);
                MOVES
                    .iter()
                    .enumerate()
                    .filter(|(_, ((dx, dy), via))| {
                        free_at(x + dx, y + dy)
                            && via.iter().all(|(vx, vy)| free_at(x + vx, y + vy))
                    })
                    .fold(0u16, |mask, (m, _)| mask | 1 << m)
            })
            .collect();
    }

    fn for_cells_near(&mut self, r: &Rect, margin: f32, mut f: impl FnMut(&mut Self, usize, Vec2)) {
        let lo = self.cell_coords(Vec2::new(r.min[0] - margin, r.min[1] - margin));
        let hi = self.cell_coords(Vec2::new(r.max[0] + margin, r.max[1] + margin));
        for y in lo.1..=hi.1 {
            for x in lo.0..=hi.0 {
                let i = y * self.w + x;
                let c = self.center(i as u32);
                f(self, i, c);
            }
        }
    }

    /// Clamped cell coordinates of a point.
    fn cell_coords(&self, p: Vec2) -> (usize, usize) {
        let q = (p - self.origin) / self.res;
        (
            (q.x.max(0.0) as usize).min(self.w - 1),
            (q.y.max(0.0) as usize).min(self.h - 1),
        )
    }

    pub fn cell(&self, p: Vec2) -> Option<u32> {
        let q = (p - self.origin) / self.res;
        (q.x >= 0.0 && q.y >= 0.0 && (q.x as usize) < self.w && (q.y as usize) < self.h)
            .then(|| (q.y as usize * self.w + q.x as usize) as u32)
    }

    pub fn center(&self, i: u32) -> Vec2 {
        let (x, y) = (i as usize % self.w, i as usize / self.w);
        self.origin + Vec2::new((x as f32 + 0.5) * self.res, (y as f32 + 0.5) * self.res)
    }

    pub fn is_free(&self, i: u32, with_obstacles: bool) -> bool {
        self.free[i as usize] && !(with_obstacles && self.blocked[i as usize] == self.stamp)
    }

    pub fn free_cells(&self) -> impl Iterator<Item = u32> + '_ {
        (0..self.free.len() as u32).filter(|&i| self.free[i as usize])
    }

    pub fn free_area(&self) -> f32 {
        self.free.iter().filter(|f| **f).count() as f32 * self.res * self.res
    }

    /// Moving obstacles `(centre, radius)` block cells within `radius + inflate` of the centre,
    /// for searches run `with_obstacles`.
    pub fn set_obstacles(&mut self, discs: &[(Vec2, f32)]) {
        self.stamp = self.stamp.wrapping_add(1).max(1);
        for &(c, r) in discs {
            let reach = r + self.inflate;
            let rect = Rect::new(c.x, c.y, c.x, c.y);
            let stamp = self.stamp;
            self.for_cells_near(&rect, reach, |g, i, p| {
                if p.distance(c) < reach {
                    g.blocked[i] = stamp;
                }
            });
        }
    }

    /// Free neighbours with their cost in mm: 8 neighbours plus the 8 knight moves, which cuts
    /// the grid's overestimate of Euclidean length from 8 % to under 3 %. A diagonal needs both
    /// side cells free, a knight move the two cells its segment crosses. The static part is
    /// read from `moves`; `with_obstacles` also needs the cells a move crosses unblocked.
    fn successors(&self, i: u32, with_obstacles: bool) -> impl Iterator<Item = (u32, u32)> {
        let mut mask = self.moves[i as usize];
        let mut out = [(0u32, 0u32); 16];
        let mut n = 0;
        while mask != 0 {
            let m = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            let step = &self.steps[m];
            let cell = |k: usize| (i as i64 + step.crosses[k]) as u32;
            let open = !with_obstacles
                || (0..step.len).all(|k| self.blocked[cell(k) as usize] != self.stamp);
            if open {
                out[n] = (cell(0), step.cost);
                n += 1;
            }
        }
        out.into_iter().take(n)
    }

    /// The free cell nearest to `p` within two cells (a robot touching a wall may stand on a
    /// cell the conservative inflation marks occupied).
    pub fn snap(&self, p: Vec2, with_obstacles: bool) -> Option<u32> {
        let (cx, cy) = self.cell_coords(p);
        let mut best: Option<(f32, u32)> = None;
        for y in cy.saturating_sub(2)..=(cy + 2).min(self.h - 1) {
            for x in cx.saturating_sub(2)..=(cx + 2).min(self.w - 1) {
                let i = (y * self.w + x) as u32;
                let d = self.center(i).distance(p);
                if self.is_free(i, with_obstacles) && best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, i));
                }
            }
        }
        best.map(|(_, i)| i)
    }

    /// Geodesic distances to `goal` over the static grid.
    pub fn distance_field(&self, goal: Vec2) -> DistanceField {
        let mut dist = vec![UNREACHABLE; self.free.len()];
        if let Some(g) = self.snap(goal, false) {
            self.search(
                g,
                None,
                false,
                |_, _| true,
                |i, cost| {
                    dist[i as usize] = cost as f32 / 1000.0;
                    true
                },
            );
        }
        DistanceField { dist }
    }

    /// The free cells connected to the free cell `from` (itself included), in index order.
    pub fn component(&self, from: u32) -> Vec<u32> {
        let id = self.component_of[from as usize];
        self.free_cells()
            .filter(|&i| self.component_of[i as usize] == id)
            .collect()
    }

    /// Shortest static path as cell centres (first = `from`'s cell).
    pub fn path(&self, from: Vec2, to: Vec2) -> Option<Vec<Vec2>> {
        let (s, t) = (self.snap(from, false)?, self.snap(to, false)?);
        let parents = self.search(s, Some(t), false, |_, _| true, |i, _| i != t)?;
        let mut cells = vec![t];
        while let Some(&p) = cells.last().and_then(|&c| parents.get(&c)) {
            cells.push(p);
        }
        Some(cells.into_iter().rev().map(|i| self.center(i)).collect())
    }

    /// Best-first search from `source` in order of cost (Dijkstra; A* towards `target` when
    /// given), calling `visit(cell, cost_mm)` once per settled cell until it returns false.
    /// Only cells `admit(cell, cost_mm)` are reached. Returns, when the search stopped at
    /// `target`, its chain of parents.
    fn search(
        &self,
        source: u32,
        target: Option<u32>,
        with_obstacles: bool,
        admit: impl Fn(u32, u32) -> bool,
        mut visit: impl FnMut(u32, u32) -> bool,
    ) -> Option<Parents> {
        let h = |i: u32| target.map_or(0, |t| self.heuristic(i, t));
        let mut cost = vec![u32::MAX; self.free.len()];
        // Parents only for a path (a target); the per-step searches need none.
        let mut parent = target.map(|_| vec![u32::MAX; self.free.len()]);
        let mut heap = BinaryHeap::new();
        cost[source as usize] = 0;
        heap.push(Reverse(key(h(source), 0, source)));
        // A cell is pushed only with a lower cost than before, so the entry that matches its
        // cost is its one settling pop; the others are stale.
        while let Some(Reverse(k)) = heap.pop() {
            let (g, i) = ((k >> 32) as u32, k as u32);
            if g > cost[i as usize] {
                continue;
            }
            if !visit(i, g) {
                let parent = parent.filter(|_| Some(i) == target)?;
                return Some(Parents { parent, source });
            }
            for (j, c) in self.successors(i, with_obstacles) {
                let n = g + c;
                if n < cost[j as usize] && admit(j, n) {
                    cost[j as usize] = n;
                    if let Some(p) = parent.as_mut() {
                        p[j as usize] = i;
                    }
                    heap.push(Reverse(key(n + h(j), n, j)));
                }
            }
        }
        None
    }

    /// Euclidean distance in mm, shaded by 0.1 % to stay below the rounded move costs.
    fn heuristic(&self, i: u32, t: u32) -> u32 {
        (self.center(i).distance(self.center(t)) * 999.0) as u32
    }
}

impl DistanceField {
    /// Geodesic distance from point `p`: the best reached cell around `p` plus the straight hop
    /// to its centre, so the value varies smoothly below the cell size. The neighbourhood grows
    /// (up to 2 m) when the robot squeezed into a spot the conservative grid does not connect.
    pub fn at(&self, grid: &NavGrid, p: Vec2) -> f32 {
        let (cx, cy) = grid.cell_coords(p);
        let max_radius = ((2.0 / grid.res) as usize).max(1);
        for radius in 1..=max_radius {
            let mut best = UNREACHABLE;
            for y in cy.saturating_sub(radius)..=(cy + radius).min(grid.h - 1) {
                for x in cx.saturating_sub(radius)..=(cx + radius).min(grid.w - 1) {
                    let i = y * grid.w + x;
                    let d = self.dist[i];
                    if d.is_finite() {
                        best = best.min(d + grid.center(i as u32).distance(p));
                    }
                }
            }
            if best.is_finite() {
                return best;
            }
        }
        UNREACHABLE
    }

    pub fn cell(&self, i: u32) -> f32 {
        self.dist[i as usize]
    }
}

/// Reachability of `targets` from `from` within `budget` metres, with one bounded Dijkstra
/// ([`reachable_within`] with one budget for all).
pub fn reachable_many(
    grid: &NavGrid,
    from: Vec2,
    targets: &[Vec2],
    budget: f32,
    with_obstacles: bool,
    out: &mut [f32],
) {
    let targets: Vec<(Vec2, f32)> = targets.iter().map(|&t| (t, budget)).collect();
    reachable_within(grid, from, &targets, with_obstacles, out);
}

/// `out[i]` = 1 when target `i` = (point, budget in metres) is reachable from `from` by a grid
/// path within its budget, with one bounded Dijkstra for all. It reaches only cells from which
/// a target not yet settled could still be within its budget (by the straight-line bound), so
/// it stops short of the largest budget's disc.
pub fn reachable_within(
    grid: &NavGrid,
    from: Vec2,
    targets: &[(Vec2, f32)],
    with_obstacles: bool,
    out: &mut [f32],
) {
    out.fill(0.0);
    let Some(s) = grid.snap(from, false) else {
        return;
    };
    let mm = |budget: f32| (budget * 1000.0).round() as u32;
    // Targets whose cell is not settled yet: (cell, centre, budget in mm).
    let sought = std::cell::RefCell::new(
        targets
            .iter()
            .filter_map(|&(p, b)| {
                let c = grid.cell(p).filter(|&c| grid.is_free(c, with_obstacles))?;
                Some((c, grid.center(c), mm(b)))
            })
            .collect::<Vec<_>>(),
    );
    let admit = |j: u32, cost: u32| {
        let c = grid.center(j);
        sought.borrow().iter().any(|&(_, t, limit)| {
            limit.checked_sub(cost).is_some_and(|slack| {
                // The cheapest grid path from `j` to a centre is at least `min_mm_per_m` per
                // metre of straight line.
                let reach = (slack as f32 + 1.0) / grid.min_mm_per_m;
                c.distance_squared(t) <= reach * reach
            })
        })
    };
    if sought.borrow().is_empty() {
        return;
    }
    // Each cell is settled once, at its least cost: a target's row is decided then.
    grid.search(s, None, with_obstacles, admit, |node, cost| {
        if sought.borrow().iter().any(|&(c, _, _)| c == node) {
            for (o, &(p, b)) in out.iter_mut().zip(targets) {
                if grid.cell(p) == Some(node) && cost <= mm(b) {
                    *o = 1.0;
                }
            }
            sought.borrow_mut().retain(|&(c, _, _)| c != node);
        }
        !sought.borrow().is_empty()
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nav::scene::{Family, Scene, Wall};

    /// Whether `to` can be reached from `from` by a grid path of length <= `budget` (m), on the
    /// static grid or also avoiding the moving obstacles last passed to [`NavGrid::set_obstacles`].
    /// One A* by `pathfinding`, the independent reference for [`reachable_many`].
    fn reachable(grid: &NavGrid, from: Vec2, to: Vec2, budget: f32, with_obstacles: bool) -> bool {
        let (Some(s), Some(t)) = (grid.snap(from, false), grid.cell(to)) else {
            return false;
        };
        if !grid.is_free(t, with_obstacles) {
            return false;
        }
        let limit = (budget * 1000.0).round() as u32;
        // Only cells inside the ellipse |from-c| + |c-to| <= budget can be on such a path.
        let slack = budget + 2.0 * grid.res;
        let found = pathfinding::prelude::astar(
            &s,
            |&i| {
                grid.successors(i, with_obstacles).filter(move |&(j, _)| {
                    let c = grid.center(j);
                    c.distance(from) + c.distance(to) <= slack
                })
            },
            |&i| grid.heuristic(i, t),
            |&i| i == t,
        );
        found.is_some_and(|(_, cost)| cost <= limit)
    }

    /// A 6 × 4 m room split by a wall at x = 3 with a gap at y ∈ `[3, 4]`.
    pub fn two_rooms() -> Scene {
        let mut s = Scene::single_room("office", 6.0, 4.0);
        s.walls.push(Wall {
            rect: Rect::new(2.95, 0.0, 3.05, 3.0),
        });
        s
    }

    #[test]
    fn geodesic_goes_round_the_wall() {
        let s = two_rooms();
        let g = NavGrid::new(&s, 0.18, 0.9, 0.05);
        let f = g.distance_field(Vec2::new(4.5, 1.0));
        let d = f.at(&g, Vec2::new(1.5, 1.0));
        // Around the wall end plus the robot radius: 5.6 m exactly, under 3 % more on the grid.
        assert!(d > 5.55 && d < 5.8, "{d}");
        assert!(reachable(
            &g,
            Vec2::new(1.5, 1.0),
            Vec2::new(4.5, 1.0),
            6.0,
            false
        ));
        assert!(!reachable(
            &g,
            Vec2::new(1.5, 1.0),
            Vec2::new(4.5, 1.0),
            3.5,
            false
        ));
    }

    #[test]
    fn connected_is_whether_a_path_exists() {
        use rand::{Rng, SeedableRng};
        // The two rooms' wall closed: two components.
        let mut closed = two_rooms();
        closed.walls[0].rect = Rect::new(2.95, 0.0, 3.05, 4.0);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        for (k, scene) in [closed, Scene::generate(Family::Apartment, 2)]
            .iter()
            .enumerate()
        {
            let g = NavGrid::new(scene, 0.25, 1.7, 0.1);
            let free: Vec<u32> = g.free_cells().collect();
            let (mut yes, mut no) = (0, 0);
            for _ in 0..60 {
                let [a, b] = [0, 1].map(|_| g.center(free[rng.random_range(0..free.len())]));
                let connected = g.connected(a, b);
                assert_eq!(connected, g.path(a, b).is_some(), "{a} {b}");
                (yes, no) = (yes + connected as usize, no + !connected as usize);
            }
            assert!(yes > 0 && (k > 0 || no > 0), "{yes} connected, {no} not");
        }
    }

    #[test]
    fn obstacles_block_paths_only_when_asked() {
        let s = two_rooms();
        let mut g = NavGrid::new(&s, 0.18, 0.9, 0.05);
        g.set_obstacles(&[(Vec2::new(3.0, 3.5), 0.3)]);
        let (a, b) = (Vec2::new(1.5, 1.0), Vec2::new(4.5, 1.0));
        assert!(reachable(&g, a, b, 10.0, false));
        assert!(!reachable(&g, a, b, 10.0, true));
        let mut out = [0.0; 2];
        reachable_many(&g, a, &[b, Vec2::new(1.5, 2.0)], 10.0, true, &mut out);
        assert_eq!(out, [0.0, 1.0]);
    }

    /// A robot's grid of a generated scene with `count` obstacles (radius 0.25 m) on random
    /// free cells; its free cells and the random stream after placing them.
    fn with_obstacles(
        family: Family,
        scene: u64,
        count: usize,
        seed: u64,
    ) -> (NavGrid, Vec<u32>, rand_chacha::ChaCha8Rng) {
        use rand::{Rng, SeedableRng};
        let mut g = NavGrid::new(&Scene::generate(family, scene), 0.18, 0.88, 0.1);
        let free: Vec<u32> = g.free_cells().collect();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let discs: Vec<(Vec2, f32)> = (0..count)
            .map(|_| (g.center(free[rng.random_range(0..free.len())]), 0.25))
            .collect();
        g.set_obstacles(&discs);
        (g, free, rng)
    }

    /// Asserts each batched answer `out[i]` against [`reachable`] of target `i` = (point,
    /// budget) and counts the answers: `counts` = [reachable, not].
    fn agree_with_reachable(
        g: &NavGrid,
        from: Vec2,
        targets: &[(Vec2, f32)],
        with: bool,
        out: &[f32],
        counts: &mut [usize; 2],
    ) {
        for (&(t, b), &o) in targets.iter().zip(out) {
            assert_eq!(reachable(g, from, t, b, with), o == 1.0);
            counts[usize::from(o != 1.0)] += 1;
        }
    }

    /// One search with a budget per target decides each as its own bounded search would.
    #[test]
    fn per_target_budgets_agree_with_reachable() {
        use rand::Rng;
        let (g, free, mut rng) = with_obstacles(Family::Apartment, 3, 6, 2);
        let mut counts = [0; 2];
        for _ in 0..100 {
            let from = g.center(free[rng.random_range(0..free.len())]);
            let targets: Vec<(Vec2, f32)> = [0.5f32, 1.0, 2.0]
                .iter()
                .flat_map(|&d| {
                    (0..8).map(move |k| (Vec2::from_angle(k as f32 * 0.785) * d, 2.0 * d))
                })
                .map(|(v, b)| (from + v, b))
                .collect();
            let mut out = [0.0; 24];
            reachable_within(&g, from, &targets, true, &mut out);
            agree_with_reachable(&g, from, &targets, true, &out, &mut counts);
        }
        let [yes, no] = counts;
        assert!(yes > 300 && no > 100, "{yes} reachable, {no} not");
    }

    #[test]
    fn batch_reach_agrees_with_reachable() {
        use rand::Rng;
        let (g, free, mut rng) = with_obstacles(Family::Hm3d, 5, 8, 1);
        let mut counts = [0; 2];
        for q in 0..200 {
            let from = g.center(free[rng.random_range(0..free.len())]);
            let (radius, budget) = [(1.0, 2.0), (0.6, 0.8), (1.5, 4.0)][q % 3];
            let targets: Vec<Vec2> = (0..8)
                .map(|k| from + Vec2::from_angle(k as f32 * 0.785) * radius)
                .collect();
            let budgeted: Vec<(Vec2, f32)> = targets.iter().map(|&t| (t, budget)).collect();
            for with in [false, true] {
                let mut out = [0.0; 8];
                reachable_many(&g, from, &targets, budget, with, &mut out);
                agree_with_reachable(&g, from, &budgeted, with, &out, &mut counts);
            }
        }
        let [yes, no] = counts;
        assert!(yes > 500 && no > 500, "{yes} reachable, {no} not");
    }

    /// `successors` as its rules read: each neighbour checked in place.
    fn successors_by_rule(g: &NavGrid, i: u32, with_obstacles: bool) -> Vec<(u32, u32)> {
        let (x, y) = ((i as usize % g.w) as i64, (i as usize / g.w) as i64);
        let ok = |dx: i64, dy: i64| {
            let (nx, ny) = (x + dx, y + dy);
            (nx >= 0 && ny >= 0 && nx < g.w as i64 && ny < g.h as i64)
                .then(|| (ny as usize * g.w + nx as usize) as u32)
                .filter(|&j| g.is_free(j, with_obstacles))
        };
        let mm = |len: f32| (g.res * 1000.0 * len).round() as u32;
        let (straight, diagonal, knight) = (mm(1.0), mm(2f32.sqrt()), mm(5f32.sqrt()));
        let side = [ok(1, 0), ok(-1, 0), ok(0, 1), ok(0, -1)];
        let mut out: Vec<(u32, u32)> = side.iter().flatten().map(|&j| (j, straight)).collect();
        let corners = [(1, 1, 0, 2), (1, -1, 0, 3), (-1, 1, 1, 2), (-1, -1, 1, 3)];
        let mut diag = [None; 4];
        for (k, &(dx, dy, a, b)) in corners.iter().enumerate() {
            if side[a].is_some() && side[b].is_some() {
                diag[k] = ok(dx, dy);
                out.extend(diag[k].map(|j| (j, diagonal)));
            }
        }
        for (k, &(sx, sy, _, _)) in corners.iter().enumerate() {
            if diag[k].is_some() {
                out.extend(ok(2 * sx, sy).map(|j| (j, knight)));
                out.extend(ok(sx, 2 * sy).map(|j| (j, knight)));
            }
        }
        out
    }

    #[test]
    fn move_masks_follow_the_neighbour_rules() {
        let (g, _, _) = with_obstacles(Family::Apartment, 4, 12, 3);
        let mut blocked_moves = 0;
        for i in 0..(g.w * g.h) as u32 {
            let (all, open) = (g.successors(i, false), g.successors(i, true));
            assert_eq!(
                all.collect::<Vec<_>>(),
                successors_by_rule(&g, i, false),
                "{i}"
            );
            let open: Vec<_> = open.collect();
            assert_eq!(
                open,
                successors_by_rule(&g, i, true),
                "cell {i} with obstacles"
            );
            blocked_moves += g.successors(i, false).count() - open.len();
        }
        assert!(
            blocked_moves > 100,
            "the obstacles block moves: {blocked_moves}"
        );
    }

    #[test]
    fn flat_searches_match_pathfinding() {
        use pathfinding::prelude::{astar, dijkstra_reach};
        use rand::{Rng, SeedableRng};
        let scene = Scene::generate(Family::Apartment, 3);
        let g = NavGrid::new(&scene, 0.18, 0.88, 0.1);
        let free: Vec<u32> = g.free_cells().collect();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        for _ in 0..5 {
            let goal = free[rng.random_range(0..free.len())];
            let field = g.distance_field(g.center(goal));
            let mut reference = vec![UNREACHABLE; free.len().max(g.w * g.h)];
            for item in dijkstra_reach(&goal, |&i| g.successors(i, false)) {
                reference[item.node as usize] = item.total_cost as f32 / 1000.0;
            }
            for c in 0..(g.w * g.h) as u32 {
                assert_eq!(field.cell(c), reference[c as usize], "cell {c}");
            }
            let from = free[rng.random_range(0..free.len())];
            let ours = g.path(g.center(from), g.center(goal));
            let theirs = astar(
                &from,
                |&i| g.successors(i, false),
                |&i| g.heuristic(i, goal),
                |&i| i == goal,
            );
            assert_eq!(ours.is_some(), theirs.is_some());
            if let (Some(p), Some((_, cost))) = (ours, theirs) {
                assert_eq!(p.first().copied(), Some(g.center(from)));
                assert_eq!(p.last().copied(), Some(g.center(goal)));
                let len: f32 = p.windows(2).map(|w| w[0].distance(w[1])).sum();
                assert!((len - cost as f32 / 1000.0).abs() < 0.01, "{len} vs {cost}");
                let back = astar(
                    &goal,
                    |&i| g.successors(i, false),
                    |&i| g.heuristic(i, from),
                    |&i| i == from,
                )
                .map(|r| r.1);
                assert_eq!(
                    Some((field.cell(from) * 1000.0).round() as u32),
                    back,
                    "forward {cost}"
                );
            }
        }
    }
}
