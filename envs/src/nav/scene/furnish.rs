//! Furniture: per room kind, items against walls, in corners or free-standing, kept clear of
//! doors; items that cut the floor plan's connectivity are removed again.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::category::Category::{self, *};
use super::floorplan::WALL_THICKNESS;
use super::{Family, Furniture, Scene};
use crate::nav::geom::{Rect, Vec2};
use crate::nav::planner::NavGrid;
use crate::splitmix64;

#[derive(Clone, Copy, PartialEq)]
enum Place {
    Wall,
    Corner,
    Center,
    /// Next to the room's first table.
    AtTable,
}

fn recipe(kind: &str) -> &'static [(Category, u32, u32, Place)] {
    use Place::*;
    match kind {
        "living_room" => &[
            (Sofa, 1, 1, Wall),
            (Tv, 1, 1, Wall),
            (Table, 1, 1, Center),
            (Chair, 0, 2, AtTable),
            (Plant, 1, 2, Corner),
            (Shelf, 0, 1, Wall),
        ],
        "bedroom" => &[
            (Bed, 1, 1, Wall),
            (Cabinet, 1, 2, Wall),
            (Chair, 0, 1, Center),
            (Plant, 0, 1, Corner),
            (Shelf, 0, 1, Wall),
        ],
        "kitchen" => &[
            (Counter, 1, 2, Wall),
            (Refrigerator, 1, 1, Corner),
            (Sink, 0, 1, Wall),
            (Table, 0, 1, Center),
            (Chair, 0, 3, AtTable),
            (Plant, 0, 1, Corner),
        ],
        "bathroom" => &[
            (Toilet, 1, 1, Wall),
            (Sink, 1, 1, Wall),
            (Bathtub, 0, 1, Wall),
            (Cabinet, 0, 1, Wall),
        ],
        "office" => &[
            (Table, 1, 1, Wall),
            (Chair, 1, 2, AtTable),
            (Shelf, 1, 2, Wall),
            (Cabinet, 0, 1, Wall),
            (Plant, 0, 1, Corner),
        ],
        "dining_room" => &[
            (Table, 1, 1, Center),
            (Chair, 2, 6, AtTable),
            (Cabinet, 0, 1, Wall),
            (Plant, 0, 2, Corner),
        ],
        "storage" => &[
            (Shelf, 2, 4, Wall),
            (Cabinet, 1, 2, Wall),
            (Clutter, 2, 4, Center),
        ],
        "hall" => &[
            (Pillar, 0, 4, Center),
            (Plant, 1, 3, Corner),
            (Sofa, 0, 1, Wall),
            (Chair, 0, 3, Center),
        ],
        "corridor" => &[(Plant, 0, 2, Corner), (Cabinet, 0, 1, Wall)],
        _ => &[(Plant, 0, 1, Corner)],
    }
}

/// An item before it is split into boxes: footprint and the side that faces the room
/// (unit vector from the back to the front).
struct Item {
    category: Category,
    rect: Rect,
    front: Vec2,
    height: f32,
}

pub fn furnish(scene: &mut Scene, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(splitmix64(seed ^ 0xF0F0_1234));
    let clutter = scene.family == Family::Hm3d;
    let keep_clear: Vec<Rect> = scene.doors.iter().map(|d| d.rect.shrink(-0.75)).collect();
    let mut groups: Vec<Vec<Furniture>> = Vec::new();
    for room in scene.rooms.clone() {
        let inner = room.rect.shrink(WALL_THICKNESS / 2.0 + 0.02);
        let mut placed: Vec<Item> = Vec::new();
        let mut list: Vec<(Category, Place)> = Vec::new();
        for &(c, lo, hi, place) in recipe(&room.kind) {
            let hi = if clutter { hi + hi.div_ceil(2) } else { hi };
            list.extend((0..rng.random_range(lo..=hi)).map(|_| (c, place)));
        }
        if clutter && room.kind != "corridor" {
            list.extend((0..rng.random_range(1..=4)).map(|_| (Clutter, Place::Center)));
        }
        for (category, place) in list {
            for _ in 0..25 {
                let Some(item) = propose(category, place, &inner, &placed, &mut rng) else {
                    continue;
                };
                let margin = if place == Place::AtTable { 0.0 } else { 0.12 };
                let fits = item.rect.min[0] >= inner.min[0] - 1e-4
                    && item.rect.min[1] >= inner.min[1] - 1e-4
                    && item.rect.max[0] <= inner.max[0] + 1e-4
                    && item.rect.max[1] <= inner.max[1] + 1e-4
                    && !keep_clear.iter().any(|k| k.intersects(&item.rect, 0.0))
                    && !placed
                        .iter()
                        .any(|p| p.rect.intersects(&item.rect, margin - 1e-3));
                if fits {
                    placed.push(item);
                    break;
                }
            }
        }
        groups.extend(placed.iter().map(parts));
    }
    scene.furniture = groups.concat();
    keep_connected(scene, &mut groups);
}

fn propose(
    c: Category,
    place: Place,
    inner: &Rect,
    placed: &[Item],
    rng: &mut ChaCha8Rng,
) -> Option<Item> {
    let size = c.size();
    let long = rng.random_range(size.long.0..=size.long.1);
    let short = rng.random_range(size.short.0..=size.short.1);
    let height = rng.random_range(size.height.0..=size.height.1);
    let side = rng.random_range(0..4);
    let at = |lo: f32, hi: f32, len: f32, rng: &mut ChaCha8Rng| {
        (hi - lo > len).then(|| rng.random_range(lo..hi - len))
    };
    let (rect, front) = match place {
        Place::Wall | Place::Corner => {
            // Long side along the wall; corners push the item to one end.
            let along_x = side < 2;
            let span = if along_x {
                (inner.min[0], inner.max[0])
            } else {
                (inner.min[1], inner.max[1])
            };
            let s = if place == Place::Corner {
                if rng.random_bool(0.5) {
                    span.0
                } else {
                    span.1 - long
                }
            } else {
                at(span.0, span.1, long, rng)?
            };
            match side {
                0 => (
                    Rect::new(s, inner.min[1], s + long, inner.min[1] + short),
                    Vec2::Y,
                ),
                1 => (
                    Rect::new(s, inner.max[1] - short, s + long, inner.max[1]),
                    -Vec2::Y,
                ),
                2 => (
                    Rect::new(inner.min[0], s, inner.min[0] + short, s + long),
                    Vec2::X,
                ),
                _ => (
                    Rect::new(inner.max[0] - short, s, inner.max[0], s + long),
                    -Vec2::X,
                ),
            }
        }
        Place::Center => {
            let (lx, ly) = if rng.random_bool(0.5) {
                (long, short)
            } else {
                (short, long)
            };
            let m = 0.7;
            let x = at(inner.min[0] + m, inner.max[0] - m, lx, rng)?;
            let y = at(inner.min[1] + m, inner.max[1] - m, ly, rng)?;
            let front = [Vec2::X, -Vec2::X, Vec2::Y, -Vec2::Y][side];
            (Rect::new(x, y, x + lx, y + ly), front)
        }
        Place::AtTable => {
            let t = placed.iter().find(|p| p.category == Table)?;
            let r = t.rect;
            let gap = 0.03;
            let (cx, cy) = (r.center().x, r.center().y);
            let jit = |rng: &mut ChaCha8Rng, half: f32| rng.random_range(-half..=half);
            let s = short;
            let (x, y, front) = match side {
                0 => (
                    cx + jit(rng, (r.w() - s).max(0.0) / 2.0),
                    r.min[1] - gap - s / 2.0,
                    Vec2::Y,
                ),
                1 => (
                    cx + jit(rng, (r.w() - s).max(0.0) / 2.0),
                    r.max[1] + gap + s / 2.0,
                    -Vec2::Y,
                ),
                2 => (
                    r.min[0] - gap - s / 2.0,
                    cy + jit(rng, (r.h() - s).max(0.0) / 2.0),
                    Vec2::X,
                ),
                _ => (
                    r.max[0] + gap + s / 2.0,
                    cy + jit(rng, (r.h() - s).max(0.0) / 2.0),
                    -Vec2::X,
                ),
            };
            (
                Rect::new(x - s / 2.0, y - s / 2.0, x + s / 2.0, y + s / 2.0),
                front,
            )
        }
    };
    Some(Item {
        category: c,
        rect,
        front,
        height,
    })
}

/// The boxes of one item: tables are a top on four legs, sofas and beds have a back, a tv stands
/// on a low cabinet.
fn parts(item: &Item) -> Vec<Furniture> {
    let r = item.rect;
    let h = item.height;
    let f = |c: Category, rect: Rect, z0: f32, z1: f32| Furniture {
        category: c.name().into(),
        rect,
        z: [z0, z1],
    };
    // The strip of depth `d` along the back side.
    let back = |d: f32| {
        let f = item.front;
        if f.y > 0.5 {
            Rect::new(r.min[0], r.min[1], r.max[0], r.min[1] + d)
        } else if f.y < -0.5 {
            Rect::new(r.min[0], r.max[1] - d, r.max[0], r.max[1])
        } else if f.x > 0.5 {
            Rect::new(r.min[0], r.min[1], r.min[0] + d, r.max[1])
        } else {
            Rect::new(r.max[0] - d, r.min[1], r.max[0], r.max[1])
        }
    };
    match item.category {
        Table => {
            let l = 0.06;
            let mut v = vec![f(Table, r, h - 0.05, h)];
            for (x, y) in [
                (r.min[0], r.min[1]),
                (r.max[0] - l, r.min[1]),
                (r.min[0], r.max[1] - l),
                (r.max[0] - l, r.max[1] - l),
            ] {
                v.push(f(Table, Rect::new(x, y, x + l, y + l), 0.0, h - 0.05));
            }
            v
        }
        Sofa => vec![f(Sofa, r, 0.0, 0.45), f(Sofa, back(0.22), 0.45, h)],
        Bed => vec![f(Bed, r, 0.0, h), f(Bed, back(0.08), h, h + 0.45)],
        Chair => vec![f(Chair, r, 0.0, 0.46), f(Chair, back(0.06), 0.46, h)],
        Tv => vec![
            f(Cabinet, r, 0.0, 0.5),
            f(Tv, back(0.08).shrink(0.02), 0.55, h),
        ],
        c => vec![f(c, r, 0.0, h)],
    }
}

/// Remove items (most recent first) until the two sides of every door are connected on a grid
/// inflated by a generous robot radius.
fn keep_connected(scene: &mut Scene, groups: &mut Vec<Vec<Furniture>>) {
    let keys: Vec<Vec2> = scene
        .doors
        .iter()
        .flat_map(|d| {
            let c = d.rect.center();
            let n = if d.rect.w() < d.rect.h() {
                Vec2::X
            } else {
                Vec2::Y
            };
            [c + 0.45 * n, c - 0.45 * n]
        })
        .collect();
    loop {
        let grid = NavGrid::new(scene, 0.26, 1.0, 0.1);
        let cells: Vec<Option<u32>> = keys.iter().map(|&k| grid.snap(k, false)).collect();
        let comp: std::collections::HashSet<u32> = match cells.first().copied().flatten() {
            Some(start) => grid.component(start).into_iter().collect(),
            None => Default::default(),
        };
        let bad: Vec<Vec2> = keys
            .iter()
            .zip(&cells)
            .filter(|(_, c)| !c.is_some_and(|c| comp.contains(&c)))
            .map(|(k, _)| *k)
            .collect();
        if bad.is_empty() || groups.is_empty() {
            return;
        }
        // Drop the item nearest to a disconnected door side.
        let nearest = (0..groups.len())
            .min_by(|&a, &b| {
                let d = |g: &Vec<Furniture>| {
                    bad.iter()
                        .map(|k| g[0].rect.distance(*k))
                        .fold(f32::MAX, f32::min)
                };
                d(&groups[a]).total_cmp(&d(&groups[b]))
            })
            .expect("groups is not empty");
        groups.remove(nearest);
        scene.furniture = groups.concat();
    }
}
