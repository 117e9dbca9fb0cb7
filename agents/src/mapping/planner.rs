//! A* on a grid of per-cell costs (the `pathfinding` crate's, on cell indices: its FxHash-keyed
//! open set is fast enough for grids of a few hundred cells a side replanned every step), with
//! the map agents' fallback when the goal cannot be reached: the path to the nearest frontier
//! (a seen-free cell next to unknown ones, by Dijkstra), and when there is none, no path (the
//! follower then turns on the spot, which scans). No search panics or loops: every search is
//! bounded by the grid.

use pathfinding::directed::{astar::astar, dijkstra::dijkstra};

use super::grid::Cell;

/// The cost of entering a cell of a seen-free kind: the unit of [`CostGrid::cost`].
pub const FREE: u32 = 10;
/// Cost of entering an impassable cell near the start (the robot standing too near a wall
/// must be able to leave it).
const ESCAPE: u32 = 50 * FREE;

/// What A* needs of a map: its size and the cost of entering each cell.
pub trait CostGrid {
    /// Cells per side (square grids).
    fn side(&self) -> usize;
    /// The cost of entering `c` in units of [`FREE`]; `None` when it may not be entered.
    fn cost(&self, c: Cell) -> Option<u32>;
    /// A cell worth exploring towards (none by default).
    fn is_frontier(&self, _c: Cell) -> bool {
        false
    }
}

/// What a plan leads to.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanKind {
    Goal,
    Frontier,
    /// Nothing reachable: no path.
    #[default]
    None,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Plan {
    /// From the start cell to the last cell.
    pub cells: Vec<Cell>,
    pub kind: PlanKind,
    /// The path's cost in the successors' units (10 · [`FREE`] per free cell side).
    pub cost: u32,
}

struct Search<'a, G: CostGrid> {
    grid: &'a G,
    side: i64,
    start: (i64, i64),
    /// Blocked cells within this many cells of the start may be crossed at [`ESCAPE`].
    escape: i64,
}

impl<G: CostGrid> Search<'_, G> {
    fn xy(&self, c: Cell) -> (i64, i64) {
        (c as i64 % self.side, c as i64 / self.side)
    }

    fn cost(&self, x: i64, y: i64) -> Option<u32> {
        if x < 0 || y < 0 || x >= self.side || y >= self.side {
            return None;
        }
        let c = (y * self.side + x) as Cell;
        let near_start = (x - self.start.0).abs().max((y - self.start.1).abs()) <= self.escape;
        self.grid.cost(c).or_else(|| near_start.then_some(ESCAPE))
    }

    /// 8-neighbours with the move's cost (×10 along a side, ×14 diagonally); a diagonal
    /// needs both side cells passable, so paths do not cut corners.
    fn successors(&self, c: Cell) -> Vec<(Cell, u32)> {
        let (x, y) = self.xy(c);
        let mut out = Vec::with_capacity(8);
        for (dx, dy) in [
            (1, 0),
            (-1, 0),
            (0, 1),
            (0, -1),
            (1, 1),
            (1, -1),
            (-1, 1),
            (-1, -1),
        ] {
            let Some(k) = self.cost(x + dx, y + dy) else {
                continue;
            };
            let diagonal = dx != 0 && dy != 0;
            if diagonal && (self.cost(x + dx, y).is_none() || self.cost(x, y + dy).is_none()) {
                continue;
            }
            let n = ((y + dy) * self.side + x + dx) as Cell;
            out.push((n, k * if diagonal { 14 } else { 10 }));
        }
        out
    }
}

/// Octile distance in the successors' units at the least cost, `FREE`: admissible.
fn octile(a: (i64, i64), b: (i64, i64)) -> u32 {
    let (dx, dy) = ((a.0 - b.0).unsigned_abs(), (a.1 - b.1).unsigned_abs());
    (FREE as u64 * (10 * dx.max(dy) + 4 * dx.min(dy))) as u32
}

/// The cheapest path from `start` to a cell within `reach` cells of `goal`; failing that, to
/// the nearest frontier more than `reach` cells away; failing that, no path. Impassable cells
/// within `escape` cells of the start may be crossed at a high cost.
pub fn plan(grid: &impl CostGrid, start: Cell, goal: Cell, reach: usize, escape: usize) -> Plan {
    let side = grid.side() as i64;
    let s = Search {
        grid,
        side,
        start: (start as i64 % side, start as i64 / side),
        escape: escape as i64,
    };
    let g = s.xy(goal);
    let r2 = (reach * reach) as i64;
    let near = |c: &Cell, t: (i64, i64)| {
        let (x, y) = s.xy(*c);
        (x - t.0).pow(2) + (y - t.1).pow(2) <= r2
    };
    if let Some((cells, cost)) = astar(
        &start,
        |&c| s.successors(c),
        |&c| octile(s.xy(c), g).saturating_sub(FREE * 10 * reach as u32),
        |c| near(c, g),
    ) {
        return Plan {
            cells,
            kind: PlanKind::Goal,
            cost,
        };
    }
    match dijkstra(
        &start,
        |&c| s.successors(c),
        |c| grid.is_frontier(*c) && !near(c, s.start),
    ) {
        Some((cells, cost)) => Plan {
            cells,
            kind: PlanKind::Frontier,
            cost,
        },
        None => Plan::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grid from text: `#` impassable, `.` free, `?` frontier (free).
    struct Text {
        side: usize,
        cells: Vec<u8>,
    }

    impl Text {
        fn new(rows: &[&str]) -> Self {
            // Row 0 of the text is the top, y = side − 1.
            let side = rows.len();
            let cells = rows.iter().rev().flat_map(|r| r.bytes()).collect();
            Self { side, cells }
        }
    }

    impl CostGrid for Text {
        fn side(&self) -> usize {
            self.side
        }
        fn cost(&self, c: Cell) -> Option<u32> {
            (self.cells[c as usize] != b'#').then_some(FREE)
        }
        fn is_frontier(&self, c: Cell) -> bool {
            self.cells[c as usize] == b'?'
        }
    }

    fn at(g: &Text, x: usize, y: usize) -> Cell {
        (y * g.side + x) as Cell
    }

    /// A* with its octile heuristic finds paths as cheap as Dijkstra's (the heuristic is
    /// admissible), on random grids with costly cells.
    #[test]
    fn astar_costs_match_dijkstra_on_random_grids() {
        struct Costs(usize, Vec<Option<u32>>);
        impl CostGrid for Costs {
            fn side(&self) -> usize {
                self.0
            }
            fn cost(&self, c: Cell) -> Option<u32> {
                self.1[c as usize]
            }
        }
        let mut state = 12345u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) % 100
        };
        let mut found = 0;
        for _ in 0..40 {
            let side = 30;
            let cells = (0..side * side)
                .map(|_| match next() {
                    0..=24 => None,
                    25..=39 => Some(3 * FREE),
                    _ => Some(FREE),
                })
                .collect();
            let g = Costs(side, cells);
            let (a, b) = (next() as Cell * 9, 899 - next() as Cell * 9);
            let p = plan(&g, a, b, 0, 0);
            let s = Search {
                grid: &g,
                side: side as i64,
                start: (a as i64 % 30, a as i64 / 30),
                escape: 0,
            };
            let reference = dijkstra(&a, |&c| s.successors(c), |&c| c == b);
            match reference {
                Some((_, cost)) => {
                    found += 1;
                    assert_eq!((p.kind, p.cost), (PlanKind::Goal, cost));
                }
                None => assert_ne!(p.kind, PlanKind::Goal),
            }
        }
        assert!(found >= 10, "only {found} connected pairs");
    }

    #[test]
    fn an_unreachable_goal_falls_back_to_a_frontier_then_to_nothing() {
        let g = Text::new(&[
            "?....", //
            ".....", //
            "..###", //
            "..#..", //
            "..#..", //
        ]);
        let p = plan(&g, at(&g, 0, 2), at(&g, 4, 0), 0, 0);
        assert_eq!(p.kind, PlanKind::Frontier);
        assert_eq!(*p.cells.last().unwrap(), at(&g, 0, 4));
        let g = Text::new(&["...", "###", "..."]);
        let p = plan(&g, at(&g, 0, 0), at(&g, 2, 2), 0, 0);
        assert_eq!(p, Plan::default());
    }

    #[test]
    fn a_start_inside_an_obstacle_can_leave_it() {
        let g = Text::new(&["....", "....", "##..", "##.."]);
        let p = plan(&g, at(&g, 0, 0), at(&g, 3, 3), 0, 1);
        assert_eq!(p.kind, PlanKind::Goal);
        assert_eq!(
            plan(&g, at(&g, 0, 0), at(&g, 3, 3), 0, 0).kind,
            PlanKind::None
        );
    }
}
