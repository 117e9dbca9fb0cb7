//! Floor plans: room rectangles (corridor layout or binary space partition), doors on shared
//! edges chosen as a random spanning tree plus loops, and walls as the union of room edges
//! minus door gaps.

use std::collections::BTreeMap;

use rand::seq::{IndexedRandom, SliceRandom};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{Door, Family, Room, Scene, Wall};
use crate::nav::geom::Rect;
use crate::splitmix64;

pub const WALL_THICKNESS: f32 = 0.12;
/// Clearance kept between a door and the end of the shared edge.
const DOOR_MARGIN: f32 = 0.3;

/// A wall line: vertical (x = c) or horizontal (y = c), spanning `lo..hi`.
#[derive(Clone, Copy, Debug)]
struct Edge {
    vertical: bool,
    c: f32,
    lo: f32,
    hi: f32,
}

struct Params {
    door_width: (f32, f32),
    open_door_p: f64,
    extra_door_p: f64,
}

fn snap(v: f32) -> f32 {
    (v * 20.0).round() / 20.0
}

pub fn generate(family: Family, seed: u64) -> Scene {
    let mut rng = ChaCha8Rng::seed_from_u64(splitmix64(seed ^ 0xF100_9A1A));
    let params = match family {
        Family::Apartment => Params {
            door_width: (0.9, 1.05),
            open_door_p: 0.0,
            extra_door_p: 0.15,
        },
        Family::Hm3d => Params {
            door_width: (0.85, 1.0),
            open_door_p: 0.2,
            extra_door_p: 0.35,
        },
    };
    loop {
        let (rects, corridor) = match family {
            Family::Apartment => apartment_rooms(&mut rng),
            Family::Hm3d => (hm3d_rooms(&mut rng), None),
        };
        let Some(mut doors) = connect(&rects, corridor, &params, &mut rng) else {
            continue;
        };
        let merged = match family {
            Family::Apartment => Vec::new(),
            Family::Hm3d => merge_into_l_shapes(&rects, &mut doors, &mut rng),
        };
        let mut kinds = assign_kinds(&rects, corridor, family);
        let mut colors: Vec<_> = kinds.iter().map(|k| room_colors(k, &mut rng)).collect();
        // The two halves of an L-shaped room look like one room.
        for &(a, b) in &merged {
            kinds[b] = kinds[a];
            colors[b] = colors[a];
        }
        let rooms = rects
            .iter()
            .zip(kinds.iter().zip(colors))
            .map(|(r, (kind, (floor_color, wall_color)))| Room {
                kind: kind.to_string(),
                rect: *r,
                floor_color,
                wall_color,
            })
            .collect();
        let walls = walls(&rects, &doors);
        let doors = doors
            .iter()
            .map(|(e, open)| Door {
                rect: edge_rect(e),
                open: *open,
            })
            .collect();
        return Scene {
            family,
            seed,
            ceiling_height: 2.5,
            door_height: 2.05,
            rooms,
            walls,
            doors,
            furniture: Vec::new(),
            episode: None,
        };
    }
}

/// Rooms on both sides of a corridor (4–8 rooms), or a 3-room partition.
fn apartment_rooms(rng: &mut ChaCha8Rng) -> (Vec<Rect>, Option<usize>) {
    let n: usize = rng.random_range(3..=8);
    if n == 3 {
        loop {
            let (w, h) = (
                snap(rng.random_range(6.5..9.0)),
                snap(rng.random_range(5.0..7.0)),
            );
            let rooms = bsp(Rect::new(0.0, 0.0, w, h), 3, 2.4, (0.35, 0.65), rng);
            if rooms.len() == 3 {
                return (rooms, None);
            }
        }
    }
    let (k_top, k_bottom) = (n.div_ceil(2), n / 2);
    let d_top = snap(rng.random_range(3.0..4.5));
    let d_bottom = snap(rng.random_range(3.0..4.5));
    let cw = snap(rng.random_range(1.3..1.7));
    let widths = |k: usize, rng: &mut ChaCha8Rng| {
        (0..k)
            .map(|_| rng.random_range(2.8..4.5))
            .collect::<Vec<f32>>()
    };
    let (top, bottom) = (widths(k_top, rng), widths(k_bottom, rng));
    let len = snap(top.iter().sum::<f32>().max(bottom.iter().sum()));
    let mut rects = Vec::new();
    let row = |ws: &[f32], y0: f32, y1: f32, rects: &mut Vec<Rect>| {
        let total: f32 = ws.iter().sum();
        let mut x = 0.0;
        for (i, w) in ws.iter().enumerate() {
            let x1 = if i + 1 == ws.len() {
                len
            } else {
                snap(x + w * len / total)
            };
            rects.push(Rect::new(x, y0, x1, y1));
            x = x1;
        }
    };
    row(&bottom, 0.0, d_bottom, &mut rects);
    row(&top, d_bottom + cw, d_bottom + cw + d_top, &mut rects);
    rects.push(Rect::new(0.0, d_bottom, len, d_bottom + cw));
    let corridor = rects.len() - 1;
    (rects, Some(corridor))
}

/// A large, unevenly partitioned plan with a few border rooms removed (irregular outline).
fn hm3d_rooms(rng: &mut ChaCha8Rng) -> Vec<Rect> {
    let b = Rect::new(
        0.0,
        0.0,
        snap(rng.random_range(11.0..18.0)),
        snap(rng.random_range(8.0..13.0)),
    );
    let n = rng.random_range(7..=13);
    let mut rects = bsp(b, n, 2.4, (0.25, 0.75), rng);
    for _ in 0..rng.random_range(0..=2) {
        if rects.len() <= 6 {
            break;
        }
        let border: Vec<usize> = (0..rects.len())
            .filter(|&i| {
                let r = rects[i];
                r.min[0] == b.min[0]
                    || r.min[1] == b.min[1]
                    || r.max[0] == b.max[0]
                    || r.max[1] == b.max[1]
            })
            .collect();
        let Some(&drop) = border.choose(rng) else {
            break;
        };
        let mut rest = rects.clone();
        rest.remove(drop);
        if connected(&rest) {
            rects = rest;
        }
    }
    rects
}

fn bsp(bounds: Rect, n: usize, min_dim: f32, ratio: (f32, f32), rng: &mut ChaCha8Rng) -> Vec<Rect> {
    let mut leaves = vec![bounds];
    while leaves.len() < n {
        let splittable = |r: &Rect| r.w() >= 2.0 * min_dim + 0.05 || r.h() >= 2.0 * min_dim + 0.05;
        let Some(i) = (0..leaves.len())
            .filter(|&i| splittable(&leaves[i]))
            .max_by(|&a, &b| leaves[a].area().total_cmp(&leaves[b].area()))
        else {
            break;
        };
        let r = leaves[i];
        // Split the long side of elongated rooms, either side of squarish ones.
        let (can_x, can_y) = (r.w() >= 2.0 * min_dim + 0.05, r.h() >= 2.0 * min_dim + 0.05);
        let split_x = if can_x && (!can_y || r.w() > 1.25 * r.h()) {
            true
        } else if !can_x || r.h() > 1.25 * r.w() {
            false
        } else {
            rng.random_bool(0.5)
        };
        let (lo, hi) = if split_x {
            (r.min[0], r.max[0])
        } else {
            (r.min[1], r.max[1])
        };
        let cut = snap(lo + rng.random_range(ratio.0..ratio.1) * (hi - lo))
            .max(lo + min_dim)
            .min(hi - min_dim);
        let (a, b) = if split_x {
            (
                Rect::new(r.min[0], r.min[1], cut, r.max[1]),
                Rect::new(cut, r.min[1], r.max[0], r.max[1]),
            )
        } else {
            (
                Rect::new(r.min[0], r.min[1], r.max[0], cut),
                Rect::new(r.min[0], cut, r.max[0], r.max[1]),
            )
        };
        leaves[i] = a;
        leaves.push(b);
    }
    leaves
}

/// The edge two rooms share, if any.
fn shared_edge(a: &Rect, b: &Rect) -> Option<Edge> {
    let close = |u: f32, v: f32| (u - v).abs() < 1e-3;
    let vertical = if close(a.max[0], b.min[0]) {
        Some(a.max[0])
    } else if close(b.max[0], a.min[0]) {
        Some(a.min[0])
    } else {
        None
    };
    if let Some(c) = vertical {
        let (lo, hi) = (a.min[1].max(b.min[1]), a.max[1].min(b.max[1]));
        return (hi > lo).then_some(Edge {
            vertical: true,
            c,
            lo,
            hi,
        });
    }
    let horizontal = if close(a.max[1], b.min[1]) {
        Some(a.max[1])
    } else if close(b.max[1], a.min[1]) {
        Some(a.min[1])
    } else {
        None
    };
    let c = horizontal?;
    let (lo, hi) = (a.min[0].max(b.min[0]), a.max[0].min(b.max[0]));
    (hi > lo).then_some(Edge {
        vertical: false,
        c,
        lo,
        hi,
    })
}

/// Pairs of rooms whose shared edge can hold a door.
fn door_pairs(rects: &[Rect]) -> Vec<(usize, usize, Edge)> {
    let mut pairs = Vec::new();
    for i in 0..rects.len() {
        for j in i + 1..rects.len() {
            if let Some(e) = shared_edge(&rects[i], &rects[j]) {
                if e.hi - e.lo >= 0.8 + 2.0 * DOOR_MARGIN {
                    pairs.push((i, j, e));
                }
            }
        }
    }
    pairs
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

fn connected(rects: &[Rect]) -> bool {
    let mut parent: Vec<usize> = (0..rects.len()).collect();
    for (i, j, _) in door_pairs(rects) {
        let (a, b) = (find(&mut parent, i), find(&mut parent, j));
        parent[a] = b;
    }
    (0..rects.len()).all(|i| find(&mut parent, i) == find(&mut parent, 0))
}

/// Doors: a random spanning tree (corridor edges first), then loops with some probability.
fn connect(
    rects: &[Rect],
    corridor: Option<usize>,
    p: &Params,
    rng: &mut ChaCha8Rng,
) -> Option<Vec<(Edge, bool)>> {
    let mut pairs = door_pairs(rects);
    pairs.shuffle(rng);
    if let Some(c) = corridor {
        pairs.sort_by_key(|(i, j, _)| !(*i == c || *j == c));
    }
    let mut parent: Vec<usize> = (0..rects.len()).collect();
    let mut doors = Vec::new();
    for (i, j, e) in pairs {
        let (a, b) = (find(&mut parent, i), find(&mut parent, j));
        if a == b && !rng.random_bool(p.extra_door_p) {
            continue;
        }
        parent[a] = b;
        let len = e.hi - e.lo;
        let open = rng.random_bool(p.open_door_p) && len > 2.2;
        let width = if open {
            rng.random_range(1.4..(len - 2.0 * DOOR_MARGIN).min(2.4))
        } else {
            rng.random_range(p.door_width.0..p.door_width.1)
                .min(len - 2.0 * DOOR_MARGIN)
        };
        let lo = e.lo + DOOR_MARGIN + rng.random_range(0.0..=(len - 2.0 * DOOR_MARGIN - width));
        doors.push((
            Edge {
                lo: snap(lo),
                hi: snap(lo) + snap(width),
                ..e
            },
            open,
        ));
    }
    let root = find(&mut parent, 0);
    (0..rects.len())
        .all(|i| find(&mut parent, i) == root)
        .then_some(doors)
}

/// Irregular rooms: up to two pairs of rooms whose shared edge is shorter than both lose the
/// wall between them (an opening over the whole edge), forming L- and T-shaped rooms.
fn merge_into_l_shapes(
    rects: &[Rect],
    doors: &mut Vec<(Edge, bool)>,
    rng: &mut ChaCha8Rng,
) -> Vec<(usize, usize)> {
    let side = |r: &Rect, vertical: bool| if vertical { r.h() } else { r.w() };
    let mut candidates: Vec<(usize, usize, Edge)> = door_pairs(rects)
        .into_iter()
        .filter(|(i, j, e)| {
            let len = e.hi - e.lo;
            len < side(&rects[*i], e.vertical) - 0.5 && len < side(&rects[*j], e.vertical) - 0.5
        })
        .collect();
    candidates.shuffle(rng);
    let mut used = Vec::new();
    let mut merged = Vec::new();
    for (i, j, e) in candidates {
        if merged.len() == 2 || used.contains(&i) || used.contains(&j) {
            continue;
        }
        let on_edge = |d: &Edge| {
            d.vertical == e.vertical && (d.c - e.c).abs() < 1e-3 && d.hi > e.lo && d.lo < e.hi
        };
        doors.retain(|(d, _)| !on_edge(d));
        doors.push((e, true));
        used.extend([i, j]);
        merged.push((i, j));
    }
    merged
}

fn edge_rect(e: &Edge) -> Rect {
    let t = WALL_THICKNESS / 2.0;
    if e.vertical {
        Rect::new(e.c - t, e.lo, e.c + t, e.hi)
    } else {
        Rect::new(e.lo, e.c - t, e.hi, e.c + t)
    }
}

/// Union of all room edges per line, minus the door gaps. Ends not at a door are extended by
/// half a thickness so corners close.
fn walls(rects: &[Rect], doors: &[(Edge, bool)]) -> Vec<Wall> {
    let key = |vertical: bool, c: f32| (vertical, (c * 1000.0).round() as i64);
    // (vertical, coordinate in mm) -> (coordinate, spans along the line)
    type Lines = BTreeMap<(bool, i64), (f32, Vec<(f32, f32)>)>;
    let mut lines: Lines = BTreeMap::new();
    for r in rects {
        let edges = [
            (false, r.min[1], r.min[0], r.max[0]),
            (false, r.max[1], r.min[0], r.max[0]),
            (true, r.min[0], r.min[1], r.max[1]),
            (true, r.max[0], r.min[1], r.max[1]),
        ];
        for (v, c, lo, hi) in edges {
            lines
                .entry(key(v, c))
                .or_insert((c, Vec::new()))
                .1
                .push((lo, hi));
        }
    }
    let mut out = Vec::new();
    let t = WALL_THICKNESS / 2.0;
    for ((vertical, k), (c, mut spans)) in lines {
        spans.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut merged: Vec<(f32, f32)> = Vec::new();
        for (lo, hi) in spans {
            match merged.last_mut() {
                Some(last) if lo <= last.1 + 1e-4 => last.1 = last.1.max(hi),
                _ => merged.push((lo, hi)),
            }
        }
        let gaps: Vec<(f32, f32)> = doors
            .iter()
            .filter(|(d, _)| key(d.vertical, d.c) == (vertical, k))
            .map(|(d, _)| (d.lo, d.hi))
            .collect();
        for (lo, hi) in merged {
            // (position, true when that end touches a door)
            let mut pieces = vec![((lo, false), (hi, false))];
            for &(g0, g1) in &gaps {
                pieces = pieces
                    .into_iter()
                    .flat_map(|(a, b)| {
                        if g1 <= a.0 || g0 >= b.0 {
                            vec![(a, b)]
                        } else {
                            vec![(a, (g0, true)), ((g1, true), b)]
                        }
                    })
                    .filter(|(a, b)| b.0 - a.0 > 1e-3)
                    .collect();
            }
            for ((a, a_door), (b, b_door)) in pieces {
                let a = if a_door { a } else { a - t };
                let b = if b_door { b } else { b + t };
                out.push(Wall {
                    rect: edge_rect(&Edge {
                        vertical,
                        c,
                        lo: a,
                        hi: b,
                    }),
                });
            }
        }
    }
    out
}

fn assign_kinds(rects: &[Rect], corridor: Option<usize>, family: Family) -> Vec<&'static str> {
    let mut order: Vec<usize> = (0..rects.len()).filter(|&i| Some(i) != corridor).collect();
    order.sort_by(|&a, &b| rects[b].area().total_cmp(&rects[a].area()));
    let middle: &[&str] = match family {
        Family::Apartment => &[
            "kitchen",
            "bedroom",
            "office",
            "bedroom",
            "dining_room",
            "bedroom",
        ],
        Family::Hm3d => &[
            "hall",
            "kitchen",
            "bedroom",
            "dining_room",
            "office",
            "bedroom",
            "storage",
            "bathroom",
            "bedroom",
        ],
    };
    let mut kinds = vec!["corridor"; rects.len()];
    let n = order.len();
    for (rank, &i) in order.iter().enumerate() {
        kinds[i] = if rank == 0 {
            "living_room"
        } else if rank == n - 1 {
            "bathroom"
        } else {
            middle[(rank - 1) % middle.len()]
        };
    }
    kinds
}

fn jitter(c: [u8; 3], rng: &mut ChaCha8Rng, amount: i32) -> [u8; 3] {
    let d = rng.random_range(-amount..=amount);
    c.map(|v| (v as i32 + d + rng.random_range(-3..=3)).clamp(0, 255) as u8)
}

fn room_colors(kind: &str, rng: &mut ChaCha8Rng) -> ([u8; 3], [u8; 3]) {
    const WOOD: [[u8; 3]; 3] = [[150, 108, 68], [172, 132, 88], [118, 84, 54]];
    const TILE: [[u8; 3]; 3] = [[205, 205, 198], [178, 190, 202], [190, 180, 168]];
    const WALLS: [[u8; 3]; 7] = [
        [226, 220, 204],
        [198, 214, 226],
        [228, 204, 198],
        [208, 226, 204],
        [232, 226, 182],
        [214, 204, 228],
        [236, 236, 236],
    ];
    let floor = match kind {
        "kitchen" | "bathroom" => TILE[rng.random_range(0..3)],
        "corridor" | "hall" => [168, 150, 128],
        "storage" => [128, 128, 126],
        _ => WOOD[rng.random_range(0..3)],
    };
    (
        jitter(floor, rng, 8),
        jitter(WALLS[rng.random_range(0..WALLS.len())], rng, 6),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plans_have_the_right_room_counts_and_doors() {
        for seed in 0..40 {
            let a = generate(Family::Apartment, seed);
            let rooms = a.rooms.iter().filter(|r| r.kind != "corridor").count();
            assert!((3..=8).contains(&rooms), "apartment {seed}: {rooms} rooms");
            assert!(a.doors.len() >= a.rooms.len() - 1);
            let h = generate(Family::Hm3d, seed);
            assert!(h.rooms.len() >= 6 && h.bounds().area() > a.bounds().area() * 0.5);
        }
    }
}
