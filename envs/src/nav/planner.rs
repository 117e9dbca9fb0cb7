//! Occupancy grid inflated by a radius, geodesic distance and reachability.
//!
//! A cell is free when its centre lies on a room floor and is more than `inflate` (+1 cm) from every
//! solid lower than the robot. Paths use 16 neighbours (see `successors`); costs are integer
//! millimetres so searches order them exactly.
//!
//! The searches run on flat per-cell arrays ([`NavGrid::search`]): the `pathfinding` crate's
//! generic Dijkstra / A* key their nodes by hash map, which made them most of an episode reset
//! and of the per-step reach labels. `pathfinding` stays as the reference the tests compare with.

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
    straight: u32,
    diagonal: u32,
    knight: u32,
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
            straight: (res * 1000.0).round() as u32,
            diagonal: (res * 1000.0 * std::f32::consts::SQRT_2).round() as u32,
            knight: (res * 1000.0 * 5f32.sqrt()).round() as u32,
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
        g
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
    /// side cells free, a knight move the two cells its segment crosses.
    fn successors(&self, i: u32, with_obstacles: bool) -> impl Iterator<Item = (u32, u32)> {
        let (x, y) = ((i as usize % self.w) as i64, (i as usize / self.w) as i64);
        let ok = |dx: i64, dy: i64| {
            let (nx, ny) = (x + dx, y + dy);
            (nx >= 0 && ny >= 0 && nx < self.w as i64 && ny < self.h as i64)
                .then(|| (ny as usize * self.w + nx as usize) as u32)
                .filter(|&j| self.is_free(j, with_obstacles))
        };
        let mut out = [(0u32, 0u32); 16];
        let mut n = 0;
        let mut push = |j: Option<u32>, cost: u32| {
            if let Some(j) = j {
                out[n] = (j, cost);
                n += 1;
            }
        };
        let side = [ok(1, 0), ok(-1, 0), ok(0, 1), ok(0, -1)];
        for s in side {
            push(s, self.straight);
        }
        let mut diag = [None; 4];
        for (k, (dx, dy, a, b)) in [(1, 1, 0, 2), (1, -1, 0, 3), (-1, 1, 1, 2), (-1, -1, 1, 3)]
            .into_iter()
            .enumerate()
        {
            if side[a].is_some() && side[b].is_some() {
                diag[k] = ok(dx, dy);
                push(diag[k], self.diagonal);
            }
        }
        // Knight moves: (2·sx, sy) crosses the side cell (sx, 0) and the diagonal (sx, sy).
        for (k, (sx, sy)) in [(1i64, 1i64), (1, -1), (-1, 1), (-1, -1)]
            .into_iter()
            .enumerate()
        {
            if diag[k].is_none() {
                continue;
            }
            let (xs, ys) = (if sx > 0 { 0 } else { 1 }, if sy > 0 { 2 } else { 3 });
            if side[xs].is_some() {
                push(ok(2 * sx, sy), self.knight);
            }
            if side[ys].is_some() {
                push(ok(sx, 2 * sy), self.knight);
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
            self.search(g, None, false, u32::MAX, |i, cost| {
                dist[i as usize] = cost as f32 / 1000.0;
                true
            });
        }
        DistanceField { dist }
    }

    /// Free cells connected to `from`.
    pub fn component(&self, from: u32) -> Vec<u32> {
        let mut cells = Vec::new();
        self.search(from, None, false, u32::MAX, |i, _| {
            cells.push(i);
            true
        });
        cells
    }

    /// Shortest static path as cell centres (first = `from`'s cell).
    pub fn path(&self, from: Vec2, to: Vec2) -> Option<Vec<Vec2>> {
        let (s, t) = (self.snap(from, false)?, self.snap(to, false)?);
        let parents = self.search(s, Some(t), false, u32::MAX, |i, _| i != t)?;
        let mut cells = vec![t];
        while let Some(&p) = cells.last().and_then(|&c| parents.get(&c)) {
            cells.push(p);
        }
        Some(cells.into_iter().rev().map(|i| self.center(i)).collect())
    }

    /// Best-first search from `source` in order of cost (Dijkstra; A* towards `target` when
    /// given), calling `visit(cell, cost_mm)` once per settled cell until it returns false or
    /// the cost passes `limit`. Returns, when the search stopped at `target`, its chain of
    /// parents.
    fn search(
        &self,
        source: u32,
        target: Option<u32>,
        with_obstacles: bool,
        limit: u32,
        mut visit: impl FnMut(u32, u32) -> bool,
    ) -> Option<Parents> {
        let h = |i: u32| target.map_or(0, |t| self.heuristic(i, t));
        let mut cost = vec![u32::MAX; self.free.len()];
        // Parents only for a path (a target); the per-step searches need none.
        let mut parent = target.map(|_| vec![u32::MAX; self.free.len()]);
        let mut heap = BinaryHeap::new();
        cost[source as usize] = 0;
        heap.push(Reverse((h(source), 0u32, source)));
        // A cell is pushed only with a lower cost than before, so the entry that matches its
        // cost is its one settling pop; the others are stale.
        while let Some(Reverse((_, g, i))) = heap.pop() {
            if g > cost[i as usize] {
                continue;
            }
            if g > limit {
                break;
            }
            if !visit(i, g) {
                let parent = parent.filter(|_| Some(i) == target)?;
                return Some(Parents { parent, source });
            }
            for (j, c) in self.successors(i, with_obstacles) {
                let n = g + c;
                if n < cost[j as usize] {
                    cost[j as usize] = n;
                    if let Some(p) = parent.as_mut() {
                        p[j as usize] = i;
                    }
                    heap.push(Reverse((n + h(j), n, j)));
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

/// Whether `to` can be reached from `from` by a grid path of length <= `budget` (m), on the
/// static grid or also avoiding the moving obstacles last passed to [`NavGrid::set_obstacles`].
/// One A* by `pathfinding`, the independent reference for [`reachable_many`].
pub fn reachable(grid: &NavGrid, from: Vec2, to: Vec2, budget: f32, with_obstacles: bool) -> bool {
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

/// Reachability of `targets` from `from` within `budget` metres, with one bounded Dijkstra.
pub fn reachable_many(
    grid: &NavGrid,
    from: Vec2,
    targets: &[Vec2],
    budget: f32,
    with_obstacles: bool,
    out: &mut [f32],
) {
    out.fill(0.0);
    let Some(s) = grid.snap(from, false) else {
        return;
    };
    let cells: Vec<Option<u32>> = targets
        .iter()
        .map(|&p| grid.cell(p).filter(|&c| grid.is_free(c, with_obstacles)))
        .collect();
    let mut left = cells.iter().flatten().count();
    let limit = (budget * 1000.0).round() as u32;
    if left == 0 {
        return;
    }
    grid.search(s, None, with_obstacles, limit, |node, _| {
        for (k, c) in cells.iter().enumerate() {
            if *c == Some(node) && out[k] == 0.0 {
                out[k] = 1.0;
                left -= 1;
            }
        }
        left > 0
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nav::scene::{Family, Scene, Wall};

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

    #[test]
    fn batch_reach_agrees_with_reachable() {
        use rand::{Rng, SeedableRng};
        let scene = Scene::generate(Family::Hm3d, 5);
        let mut g = NavGrid::new(&scene, 0.18, 0.88, 0.1);
        let free: Vec<u32> = g.free_cells().collect();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let discs: Vec<(Vec2, f32)> = (0..8)
            .map(|_| (g.center(free[rng.random_range(0..free.len())]), 0.25))
            .collect();
        g.set_obstacles(&discs);
        for _ in 0..40 {
            let from = g.center(free[rng.random_range(0..free.len())]);
            let targets: Vec<Vec2> = (0..8)
                .map(|k| from + Vec2::from_angle(k as f32 * 0.785) * 1.0)
                .collect();
            for with in [false, true] {
                let mut out = [0.0; 8];
                reachable_many(&g, from, &targets, 2.0, with, &mut out);
                for (t, o) in targets.iter().zip(out) {
                    assert_eq!(reachable(&g, from, *t, 2.0, with), o == 1.0);
                }
            }
        }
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
