//! Indoor scenes: rooms, walls with door gaps, furniture. A generated scene is a pure function
//! of its family and seed; an authored one is loaded from JSON and validated.

mod category;
mod file;
mod floorplan;
mod furnish;
mod split;
mod validate;

pub use category::{known_names, Category, ALL as CATEGORIES};
pub use split::{sample_scene_seed, split_of, Split};

use serde::{Deserialize, Serialize};

use super::error::NavError;
use super::geom::{Rect, Vec2};

/// Scene families: small iGibson-like apartments, or larger, cluttered, irregular HM3D-like
/// homes.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    Apartment,
    Hm3d,
}

#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Room {
    pub kind: String,
    pub rect: Rect,
    pub floor_color: [u8; 3],
    pub wall_color: [u8; 3],
}

/// A full-height wall segment.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Wall {
    pub rect: Rect,
}

/// A door gap in a wall; its lintel spans `door_height..ceiling_height`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Door {
    pub rect: Rect,
    /// Wide openings have no lintel.
    #[serde(default)]
    pub open: bool,
}

/// One box of furniture (a table is a top and four legs).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Furniture {
    pub category: String,
    pub rect: Rect,
    /// Bottom and top height (m).
    pub z: [f32; 2],
}

/// An authored episode: start (x, y, heading) and goal (x, y).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AuthoredEpisode {
    pub start: [f32; 3],
    pub goal: [f32; 2],
}

#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    pub family: Family,
    #[serde(default)]
    pub seed: u64,
    #[serde(default = "default_ceiling")]
    pub ceiling_height: f32,
    #[serde(default = "default_door_height")]
    pub door_height: f32,
    pub rooms: Vec<Room>,
    pub walls: Vec<Wall>,
    #[serde(default)]
    pub doors: Vec<Door>,
    #[serde(default)]
    pub furniture: Vec<Furniture>,
    #[serde(default)]
    pub episode: Option<AuthoredEpisode>,
}

fn default_ceiling() -> f32 {
    2.5
}
fn default_door_height() -> f32 {
    2.05
}

/// A solid box as physics, the planner and the renderer see it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Solid {
    pub rect: Rect,
    pub z: [f32; 2],
    pub category: Category,
    pub color: [u8; 3],
}

impl Scene {
    /// One `width` × `height` room of `kind` with its corner at the origin, enclosed by 0.1 m
    /// walls: a starting point for authored scenes and test fixtures.
    pub fn single_room(kind: &str, width: f32, height: f32) -> Scene {
        let t = 0.1;
        let wall = |x0, y0, x1, y1| Wall {
            rect: Rect::new(x0, y0, x1, y1),
        };
        Scene {
            family: Family::Apartment,
            seed: 0,
            ceiling_height: default_ceiling(),
            door_height: default_door_height(),
            rooms: vec![Room {
                kind: kind.into(),
                rect: Rect::new(0.0, 0.0, width, height),
                floor_color: [120; 3],
                wall_color: [200; 3],
            }],
            walls: vec![
                wall(-t, -t, width + t, 0.0),
                wall(-t, height, width + t, height + t),
                wall(-t, 0.0, 0.0, height),
                wall(width, 0.0, width + t, height),
            ],
            doors: vec![],
            furniture: vec![],
            episode: None,
        }
    }

    /// The scene of a family and seed (deterministic).
    pub fn generate(family: Family, seed: u64) -> Scene {
        let mut scene = floorplan::generate(family, seed);
        furnish::furnish(&mut scene, seed);
        scene
    }

    pub fn bounds(&self) -> Rect {
        let mut b = Rect {
            min: [f32::MAX; 2],
            max: [f32::MIN; 2],
        };
        for r in self
            .rooms
            .iter()
            .map(|r| &r.rect)
            .chain(self.walls.iter().map(|w| &w.rect))
        {
            b.min = [b.min[0].min(r.min[0]), b.min[1].min(r.min[1])];
            b.max = [b.max[0].max(r.max[0]), b.max[1].max(r.max[1])];
        }
        b
    }

    pub fn room_at(&self, p: Vec2) -> Option<usize> {
        self.rooms.iter().position(|r| r.rect.contains(p))
    }

    /// Every solid box: walls, door lintels and furniture (furniture categories must be valid:
    /// see [`Scene::validate`]).
    pub fn solids(&self) -> Vec<Solid> {
        let h = self.ceiling_height;
        let walls = self.walls.iter().map(|w| Solid {
            rect: w.rect,
            z: [0.0, h],
            category: Category::Wall,
            color: Category::Wall.color(),
        });
        let lintels = self.doors.iter().filter(|d| !d.open).map(|d| Solid {
            rect: d.rect,
            z: [self.door_height, h],
            category: Category::Door,
            color: Category::Door.color(),
        });
        let furniture = self.furniture.iter().map(|f| {
            let category = Category::from_name(&f.category).unwrap_or(Category::Clutter);
            Solid {
                rect: f.rect,
                z: f.z,
                category,
                color: category.color(),
            }
        });
        walls.chain(lintels).chain(furniture).collect()
    }

    pub fn load(path: &std::path::Path) -> Result<Scene, NavError> {
        file::load(path)
    }

    pub fn save(&self, path: &std::path::Path) -> Result<(), NavError> {
        file::save(self, path)
    }

    /// Checks an (authored) scene: known categories, no overlapping walls, an authored episode
    /// with its start on free floor and a reachable goal.
    pub fn validate(&self, robot_radius: f32, grid_resolution: f32) -> Result<(), NavError> {
        validate::validate(self, robot_radius, grid_resolution)
    }
}
