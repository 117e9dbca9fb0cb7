//! Rapier3d world: walls, lintels and furniture are static colliders; the robot is a kinematic
//! cylinder moved by shape casting (a swept test cannot tunnel), stopping a skin short of the
//! first static collider or moving obstacle.
//!
//! Rapier is y-up: floor point (x, y) at height z is rapier (x, z, y).

use rapier3d::parry::query::{cast_shapes, ShapeCastOptions};
use rapier3d::parry::shape::Cylinder;
use rapier3d::prelude::{
    ColliderBuilder, PhysicsWorld, Pose, QueryFilter, RigidBodyBuilder, Vector,
};

use super::geom::Vec2;
use super::scene::Scene;

/// Gap kept between the robot and what stopped it, so the next cast starts separated.
pub const SKIN: f32 = 0.005;

/// Gap between the floor and the bottom of robot and pedestrian cylinders (m).
pub const GROUND_CLEARANCE: f32 = 0.02;

/// An upright cylinder standing on the floor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disc {
    pub pos: Vec2,
    pub radius: f32,
    pub height: f32,
}

impl Disc {
    // The cylinder floats GROUND_CLEARANCE above the floor: a bottom face coplanar with the
    // bottom of a box makes parry's shape cast miss side impacts.
    fn pose(&self) -> Pose {
        let mid = (self.height + GROUND_CLEARANCE) / 2.0;
        Pose::from_translation(Vector::new(self.pos.x, mid, self.pos.y))
    }
    fn shape(&self) -> Cylinder {
        Cylinder::new((self.height - GROUND_CLEARANCE) / 2.0, self.radius)
    }
    /// Surface-to-surface distance on the floor plane.
    pub fn gap(&self, o: &Disc) -> f32 {
        self.pos.distance(o.pos) - self.radius - o.radius
    }
}

/// The outcome of one swept move.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motion {
    pub pos: Vec2,
    pub hit_static: bool,
    /// Index of the moving obstacle that stopped the move.
    pub hit_moving: Option<usize>,
}

pub struct Physics {
    world: PhysicsWorld,
}

fn options(max: f32) -> ShapeCastOptions {
    ShapeCastOptions {
        max_time_of_impact: max,
        // Stopping at a small gap (rather than at contact) keeps grazing and starting-in-contact
        // casts robust.
        target_distance: SKIN,
        // Moving away from a touching collider is allowed.
        stop_at_penetration: false,
        // Valid normals when starting in contact, for sliding.
        compute_impact_geometry_on_penetration: true,
    }
}

impl Physics {
    pub fn new(scene: &Scene) -> Self {
        let mut world = PhysicsWorld::new();
        let ground = world.insert_body(RigidBodyBuilder::fixed());
        for s in scene.solids() {
            let c = s.rect.center();
            let collider = ColliderBuilder::cuboid(
                s.rect.w() / 2.0,
                (s.z[1] - s.z[0]) / 2.0,
                s.rect.h() / 2.0,
            )
            .translation(Vector::new(c.x, (s.z[0] + s.z[1]) / 2.0, c.y));
            world.insert_collider(collider, Some(ground));
        }
        // Builds the broad-phase tree the queries use.
        world.detect_collisions(&(), &());
        Self { world }
    }

    /// Time of impact (m along `dir`) of `body` moving up to `len` against static geometry, and
    /// the floor-plane normal of what it hits.
    fn static_hit(&self, body: &Disc, dir: Vec2, len: f32) -> Option<(f32, Vec2)> {
        let vel = Vector::new(dir.x, 0.0, dir.y);
        self.world
            .cast_shape(
                &body.pose(),
                vel,
                &body.shape(),
                options(len),
                QueryFilter::default(),
            )
            .map(|(_, hit)| {
                (
                    hit.time_of_impact,
                    Vec2::new(hit.normal1.x, hit.normal1.z).normalize_or_zero(),
                )
            })
    }

    /// Time of impact of `body` moving along `dir` against a static `other`.
    pub fn disc_toi(body: &Disc, dir: Vec2, len: f32, other: &Disc) -> Option<f32> {
        let vel = Vector::new(dir.x, 0.0, dir.y);
        cast_shapes(
            &body.pose(),
            vel,
            &body.shape(),
            &other.pose(),
            Vector::ZERO,
            &other.shape(),
            options(len),
        )
        .ok()
        .flatten()
        .map(|hit| hit.time_of_impact)
    }

    /// Sweep `body` by `delta`, stopping at static geometry and at any of `others`. With
    /// `slide`, what is left of a move stopped by static geometry continues along the surface
    /// (habitat-sim's sliding), once.
    pub fn sweep(&self, body: &Disc, delta: Vec2, others: &[Disc], slide: bool) -> Motion {
        let (first, normal, left) = self.sweep_once(body, delta, others);
        let first = self.guarded(body, first, body.pos);
        if !(slide && first.hit_static) {
            return first;
        }
        // Along the surface, tilted slightly away from it so the cast sees a separating motion.
        let tangent = left - normal * left.dot(normal) + normal * (0.01 * left.length());
        let slid = Disc {
            pos: first.pos,
            ..*body
        };
        let second = self.sweep_once(&slid, tangent, others).0;
        let hit_moving = first.hit_moving.or(second.hit_moving);
        let out = Motion {
            pos: second.pos,
            hit_static: true,
            hit_moving,
        };
        self.guarded(body, out, first.pos)
    }

    /// A last line of defence against a missed impact: a move that would end overlapping
    /// static geometry ends at `fallback` instead.
    fn guarded(&self, body: &Disc, m: Motion, fallback: Vec2) -> Motion {
        if self.overlaps_static(&Disc {
            pos: m.pos,
            ..*body
        }) {
            Motion {
                pos: fallback,
                hit_static: true,
                ..m
            }
        } else {
            m
        }
    }

    /// Whether `body`, shrunk by a millimetre so touching does not count, intersects static
    /// geometry.
    pub fn overlaps_static(&self, body: &Disc) -> bool {
        let shape = Disc {
            radius: body.radius - 1e-3,
            ..*body
        }
        .shape();
        let mut hits = self
            .world
            .intersect_shape(body.pose(), &shape, QueryFilter::default());
        hits.next().is_some()
    }

    /// One straight sweep; also returns the static normal hit and the motion left over.
    fn sweep_once(&self, body: &Disc, delta: Vec2, others: &[Disc]) -> (Motion, Vec2, Vec2) {
        let len = delta.length();
        if len < 1e-6 {
            return (
                Motion {
                    pos: body.pos,
                    hit_static: false,
                    hit_moving: None,
                },
                Vec2::ZERO,
                Vec2::ZERO,
            );
        }
        let dir = delta / len;
        let mut t = len;
        let mut normal = Vec2::ZERO;
        let mut hit_static = false;
        if let Some((toi, n)) = self.static_hit(body, dir, len) {
            t = toi;
            normal = n;
            hit_static = true;
        }
        let mut hit_moving = None;
        for (i, o) in others.iter().enumerate() {
            if let Some(toi) = Self::disc_toi(body, dir, t, o) {
                if toi < t || (hit_static && toi <= t) {
                    t = toi;
                    hit_static = false;
                    hit_moving = Some(i);
                }
            }
        }
        let travel = if hit_static || hit_moving.is_some() {
            t
        } else {
            len
        };
        let motion = Motion {
            pos: body.pos + dir * travel,
            hit_static,
            hit_moving,
        };
        (motion, normal, dir * (len - travel))
    }

    /// Sweep `body` by `delta`, stopping only at `other` (pedestrians keep to free paths, so
    /// only the robot can stop them).
    pub fn sweep_against(body: &Disc, delta: Vec2, other: &Disc) -> (Vec2, bool) {
        let len = delta.length();
        if len < 1e-6 {
            return (body.pos, false);
        }
        let dir = delta / len;
        match Self::disc_toi(body, dir, len, other) {
            Some(t) => (body.pos + dir * t, true),
            None => (body.pos + delta, false),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nav::geom::Rect;
    use crate::nav::scene::{Scene, Wall};

    /// A 4 × 2 m corridor with a thin wall across it at x = 3.
    fn corridor() -> Scene {
        let mut s = Scene::single_room("corridor", 4.0, 2.0);
        s.walls.push(Wall {
            rect: Rect::new(3.0, 0.0, 3.02, 2.0),
        });
        s
    }

    #[test]
    fn a_long_move_stops_at_a_thin_wall() {
        let p = Physics::new(&corridor());
        let robot = Disc {
            pos: Vec2::new(1.0, 1.0),
            radius: 0.18,
            height: 0.88,
        };
        let m = p.sweep(&robot, Vec2::new(5.0, 0.0), &[], false);
        assert!(m.hit_static);
        assert!((m.pos.x - (3.0 - 0.18 - SKIN)).abs() < 1e-3, "{:?}", m.pos);
        // Backing away from the contact is free.
        let back = p.sweep(
            &Disc {
                pos: m.pos,
                ..robot
            },
            Vec2::new(-0.25, 0.0),
            &[],
            false,
        );
        assert!(!back.hit_static && (back.pos.x - (m.pos.x - 0.25)).abs() < 1e-5);
    }

    #[test]
    fn a_slanted_move_slides_along_the_wall() {
        let p = Physics::new(&corridor());
        let robot = Disc {
            pos: Vec2::new(2.8, 1.0),
            radius: 0.18,
            height: 0.88,
        };
        let m = p.sweep(&robot, Vec2::new(0.1, 0.2), &[], true);
        assert!(
            m.hit_static && m.pos.y > 1.1 && m.pos.x < 3.0 - 0.18,
            "{:?}",
            m.pos
        );
    }

    #[test]
    fn moving_obstacles_stop_the_robot() {
        let p = Physics::new(&corridor());
        let robot = Disc {
            pos: Vec2::new(0.5, 1.0),
            radius: 0.18,
            height: 0.88,
        };
        let ped = Disc {
            pos: Vec2::new(1.5, 1.0),
            radius: 0.25,
            height: 1.7,
        };
        let m = p.sweep(&robot, Vec2::new(2.0, 0.0), &[ped], true);
        assert_eq!(m.hit_moving, Some(0));
        assert!(
            (Disc {
                pos: m.pos,
                ..robot
            }
            .gap(&ped)
                - SKIN)
                .abs()
                < 1e-3
        );
    }
}
