//! Episode sampling: goal and start on free floor, the start reachable with a geodesic distance
//! in the configured range.

use rand::Rng;
use rand_distr::{Distribution, Uniform};

use super::geom::Vec2;
use super::planner::{DistanceField, NavGrid};

pub struct EpisodeSpec {
    pub start: Vec2,
    pub heading: f32,
    pub goal: Vec2,
    pub field: DistanceField,
    pub geodesic: f32,
}

/// Start headings, uniform on [-π, π): the same draws as `random_range(-π..π)`
/// (`tests/rand_distr_streams.rs`). Cells stay `random_range`: an integer `Uniform` would shift
/// the stream.
fn heading() -> Uniform<f32> {
    use std::f32::consts::PI;
    Uniform::new(-PI, PI).expect("a non-empty range")
}

/// Draw a goal, then a start among the cells whose geodesic distance lies in `range`.
pub fn sample(
    grid: &NavGrid,
    range: (f32, f32),
    rng: &mut impl Rng,
    tries: usize,
) -> Option<EpisodeSpec> {
    let free: Vec<u32> = grid.free_cells().collect();
    if free.is_empty() {
        return None;
    }
    for _ in 0..tries {
        let goal = grid.center(free[rng.random_range(0..free.len())]);
        let field = grid.distance_field(goal);
        let starts: Vec<u32> = free
            .iter()
            .copied()
            .filter(|&c| (range.0..=range.1).contains(&field.cell(c)))
            .collect();
        if starts.is_empty() {
            continue;
        }
        let start = grid.center(starts[rng.random_range(0..starts.len())]);
        let heading = heading().sample(rng);
        let geodesic = field.at(grid, start);
        return Some(EpisodeSpec {
            start,
            heading,
            goal,
            field,
            geodesic,
        });
    }
    None
}

/// The episode of an authored scene.
pub fn authored(grid: &NavGrid, start: [f32; 3], goal: [f32; 2]) -> EpisodeSpec {
    let goal = Vec2::new(goal[0], goal[1]);
    let field = grid.distance_field(goal);
    let s = Vec2::new(start[0], start[1]);
    EpisodeSpec {
        start: s,
        heading: start[2],
        goal,
        geodesic: field.at(grid, s),
        field,
    }
}
