//! What an agent is built for: the env's observation, action and info spaces.

use hwmrl_envs::{ActionSpace, DType, ObsSpace};

#[derive(Clone, Debug, PartialEq)]
pub struct Spaces {
    pub obs: ObsSpace,
    pub action: ActionSpace,
    pub info: ObsSpace,
}

impl Spaces {
    /// Total length of the f32 observation fields (the input of flat agents).
    pub fn f32_obs_len(&self) -> usize {
        self.obs
            .fields
            .iter()
            .filter(|f| f.dtype == DType::F32)
            .map(|f| f.len())
            .sum()
    }

    pub fn num_actions(&self) -> usize {
        match self.action {
            ActionSpace::Discrete(n) => n,
            ActionSpace::Box { .. } => panic!("hwmrl's agents take discrete action spaces"),
        }
    }
}
