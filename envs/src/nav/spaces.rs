//! Observation and info spaces of the navigation env, from the config's toggles.

use super::config::NavConfig;
use crate::{DType, FieldSpec, ObsSpace};

/// Index of each optional observation field in the observation space.
#[derive(Clone, Copy, Debug, Default)]
pub struct ObsIndex {
    pub rgb: Option<usize>,
    pub depth: Option<usize>,
    pub pose: Option<usize>,
    pub prev_action: Option<usize>,
    pub goal: Option<usize>,
    pub alert: Option<usize>,
    pub obstacles: Option<usize>,
    pub privileged_map: Option<usize>,
    pub privileged_frame: Option<usize>,
    pub privileged_peds: Option<usize>,
}

/// Info fields, always present, in this order; `target_reach`, `target_risk` and `target_xy`
/// (where the targets lie: robot-frame x, y per target, the same every step) follow when the
/// config has `target_rings`, then `local_map` when it has `local_map.cells`.
pub const INFO_SEMANTIC: usize = 0;
pub const INFO_CONTACT_MOVING: usize = 1;
pub const INFO_CONTACT_STATIC: usize = 2;
pub const INFO_D_OBS: usize = 3;
pub const INFO_REACH: usize = 4;
pub const INFO_GEO_DIST: usize = 5;
pub const INFO_TARGET_REACH: usize = 6;
pub const INFO_TARGET_RISK: usize = 7;
pub const INFO_TARGET_XY: usize = 8;

pub fn observation_space(cfg: &NavConfig) -> (ObsSpace, ObsIndex) {
    let n = cfg.resolution;
    let t = &cfg.observations;
    let mut fields = Vec::new();
    let mut idx = ObsIndex::default();
    let mut add = |on: bool, slot: &mut Option<usize>, spec: FieldSpec| {
        if on {
            *slot = Some(fields.len());
            fields.push(spec);
        }
    };
    add(
        t.rgb,
        &mut idx.rgb,
        FieldSpec::new("rgb", &[3, n, n], DType::U8).bounded(0.0, 255.0),
    );
    add(
        t.depth,
        &mut idx.depth,
        FieldSpec::new("depth", &[1, n, n], DType::U16).bounded(0.0, 65535.0),
    );
    add(
        t.pose,
        &mut idx.pose,
        FieldSpec::new("pose", &[3], DType::F32),
    );
    add(
        t.prev_action,
        &mut idx.prev_action,
        FieldSpec::new("prev_action", &[4], DType::F32).bounded(0.0, 1.0),
    );
    add(
        t.goal,
        &mut idx.goal,
        FieldSpec::new("goal", &[3], DType::F32),
    );
    add(
        t.alert,
        &mut idx.alert,
        FieldSpec::new("alert", &[1], DType::F32).bounded(0.0, 1.0),
    );
    add(
        t.obstacles,
        &mut idx.obstacles,
        FieldSpec::new("obstacles", &[cfg.k_nearest, 5], DType::F32),
    );
    let side = super::privileged::window_side(cfg);
    for (slot, spec) in [
        (
            &mut idx.privileged_map,
            FieldSpec::new("privileged_map", &[side, side], DType::U8).bounded(0.0, 1.0),
        ),
        (
            &mut idx.privileged_frame,
            FieldSpec::new("privileged_frame", &[6], DType::F32),
        ),
        (
            &mut idx.privileged_peds,
            FieldSpec::new("privileged_peds", &[super::privileged::PEDS, 5], DType::F32),
        ),
    ] {
        add(t.privileged, slot, spec);
    }
    (ObsSpace::new(fields), idx)
}

pub fn info_space(cfg: &NavConfig) -> ObsSpace {
    let n = cfg.resolution;
    let mut fields = vec![
        FieldSpec::new("semantic", &[n, n], DType::U8),
        FieldSpec::new("contact_moving", &[1], DType::F32).bounded(0.0, 1.0),
        FieldSpec::new("contact_static", &[1], DType::F32).bounded(0.0, 1.0),
        FieldSpec::new("d_obs", &[1], DType::F32).bounded(0.0, cfg.sensing_range),
        FieldSpec::new("reach", &[8], DType::F32).bounded(0.0, 1.0),
        FieldSpec::new("geo_dist", &[1], DType::F32),
    ];
    let targets = 8 * cfg.target_rings.len();
    if targets > 0 {
        for name in ["target_reach", "target_risk"] {
            fields.push(FieldSpec::new(name, &[targets], DType::F32).bounded(0.0, 1.0));
        }
        fields.push(FieldSpec::new("target_xy", &[targets, 2], DType::F32));
    }
    let p = cfg.local_map.cells;
    if p > 0 {
        fields.push(FieldSpec::new("local_map", &[2, p, p], DType::U8).bounded(0.0, 1.0));
    }
    ObsSpace::new(fields)
}
