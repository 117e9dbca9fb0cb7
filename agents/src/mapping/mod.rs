//! What the map-based agents (`semantic_map_astar`, `oracle`) share: the robot's body and
//! camera as the env configures them ([`Body`]), an allocentric occupancy / explored / semantic
//! grid built from depth and pose ([`MapGrid`], [`project`]), A* on a cost grid with an
//! exploration fallback ([`planner`]) and a path follower over the four actions ([`follow`]).
//!
//! The map lives in the episode's start frame (the frame of the `pose` observation), centred on
//! the start, with a side sized from the episode's extent: twice the goal's distance at the
//! first step plus a margin ([`MapConfig::margin`]) on each side, so the straight line to the
//! goal and a detour around it fit. What falls outside is not mapped.

pub mod body;
pub mod config;
pub mod follower;
pub mod grid;
pub mod memory;
pub mod navigate;
pub mod planner;
pub mod projection;

pub use body::Body;
pub use config::MapConfig;
pub use follower::{follow, Pose};
pub use grid::{Cell, GridFrame, MapGrid};
pub use memory::{EnvState, MapMemory};
pub use navigate::{goal_position, navigate, Decision, KeptPlan};
pub use planner::{plan, CostGrid, Plan, PlanKind};
pub use projection::project;
