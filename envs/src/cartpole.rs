//! CartPole-v1, step for step as gymnasium 1.4 (`gymnasium/envs/classic_control/cartpole.py`
//! wrapped in a 500-step `TimeLimit`): f64 state, f32 observations, Euler integration.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::env::{Action, Env, EnvError, SnapshotError, Step};
use crate::space::{ActionSpace, DType, FieldSpec, ObsMut, ObsSpace};

const GRAVITY: f64 = 9.8;
const MASS_CART: f64 = 1.0;
const MASS_POLE: f64 = 0.1;
const TOTAL_MASS: f64 = MASS_CART + MASS_POLE;
const HALF_LENGTH: f64 = 0.5;
const POLE_MASS_LENGTH: f64 = MASS_POLE * HALF_LENGTH;
const FORCE_MAG: f64 = 10.0;
const TAU: f64 = 0.02;
const THETA_THRESHOLD: f64 = 12.0 * 2.0 * std::f64::consts::PI / 360.0;
const X_THRESHOLD: f64 = 2.4;
pub const MAX_EPISODE_STEPS: usize = 500;

/// CartPole-v1. With `mask_velocity` the observation is only (x, θ), so a policy needs memory.
pub struct CartPole {
    state: [f64; 4],
    steps: usize,
    steps_beyond_terminated: Option<usize>,
    mask_velocity: bool,
    rng: ChaCha8Rng,
    obs_space: ObsSpace,
    info_space: ObsSpace,
    action_space: ActionSpace,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct Snapshot {
    state: [f64; 4],
    steps: usize,
    steps_beyond_terminated: Option<usize>,
    rng: ChaCha8Rng,
}

impl Default for CartPole {
    fn default() -> Self {
        Self::new(false)
    }
}

impl CartPole {
    pub fn new(mask_velocity: bool) -> Self {
        let dim = if mask_velocity { 2 } else { 4 };
        Self {
            state: [0.0; 4],
            steps: 0,
            steps_beyond_terminated: None,
            mask_velocity,
            rng: ChaCha8Rng::seed_from_u64(0),
            obs_space: ObsSpace::new(vec![FieldSpec::new("obs", &[dim], DType::F32)]),
            info_space: ObsSpace::default(),
            action_space: ActionSpace::Discrete(2),
        }
    }

    /// Start an episode from a given state (to replay reference trajectories).
    pub fn set_state(&mut self, state: [f64; 4], obs: &mut ObsMut) {
        self.state = state;
        self.steps = 0;
        self.steps_beyond_terminated = None;
        self.write_obs(obs);
    }

    pub fn state(&self) -> [f64; 4] {
        self.state
    }

    fn write_obs(&self, obs: &mut ObsMut) {
        let out = obs.field(0).f32();
        if self.mask_velocity {
            out[0] = self.state[0] as f32;
            out[1] = self.state[2] as f32;
        } else {
            for (o, s) in out.iter_mut().zip(self.state) {
                *o = s as f32;
            }
        }
    }
}

impl Env for CartPole {
    fn observation_space(&self) -> &ObsSpace {
        &self.obs_space
    }
    fn action_space(&self) -> &ActionSpace {
        &self.action_space
    }
    fn info_space(&self) -> &ObsSpace {
        &self.info_space
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut ObsMut) -> Result<(), EnvError> {
        if let Some(seed) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(seed);
        }
        let state = std::array::from_fn(|_| self.rng.random_range(-0.05..0.05));
        self.set_state(state, obs);
        Ok(())
    }

    fn snapshot(&self) -> Option<serde_json::Value> {
        let state = Snapshot {
            state: self.state,
            steps: self.steps,
            steps_beyond_terminated: self.steps_beyond_terminated,
            rng: self.rng.clone(),
        };
        serde_json::to_value(state).ok()
    }

    fn restore(&mut self, state: &serde_json::Value) -> Result<(), SnapshotError> {
        let s: Snapshot = serde_json::from_value(state.clone())?;
        (
            self.state,
            self.steps,
            self.steps_beyond_terminated,
            self.rng,
        ) = (s.state, s.steps, s.steps_beyond_terminated, s.rng);
        Ok(())
    }

    fn step(&mut self, action: Action, obs: &mut ObsMut, _info: &mut ObsMut) -> Step {
        let Action::Discrete(a) = action else {
            panic!("CartPole takes a discrete action")
        };
        assert!(a < 2, "CartPole action must be 0 or 1, got {a}");
        let [x, x_dot, theta, theta_dot] = self.state;
        let force = if a == 1 { FORCE_MAG } else { -FORCE_MAG };
        // Separate sin and cos: `sin_cos` may round differently from numpy's calls.
        let (sin, cos) = (theta.sin(), theta.cos());
        // Products grouped as gymnasium writes them (np.square), so rounding matches bit for bit.
        let temp = (force + POLE_MASS_LENGTH * (theta_dot * theta_dot) * sin) / TOTAL_MASS;
        let theta_acc = (GRAVITY * sin - cos * temp)
            / (HALF_LENGTH * (4.0 / 3.0 - MASS_POLE * (cos * cos) / TOTAL_MASS));
        let x_acc = temp - POLE_MASS_LENGTH * theta_acc * cos / TOTAL_MASS;
        self.state = [
            x + TAU * x_dot,
            x_dot + TAU * x_acc,
            theta + TAU * theta_dot,
            theta_dot + TAU * theta_acc,
        ];
        self.steps += 1;

        let [x, _, theta, _] = self.state;
        let terminated = !(-X_THRESHOLD..=X_THRESHOLD).contains(&x)
            || !(-THETA_THRESHOLD..=THETA_THRESHOLD).contains(&theta);
        let reward = if !terminated {
            1.0
        } else if self.steps_beyond_terminated.is_none() {
            self.steps_beyond_terminated = Some(0);
            1.0
        } else {
            0.0
        };
        self.write_obs(obs);
        // As gymnasium's TimeLimit: truncation is independent of termination.
        Step {
            reward,
            terminated,
            truncated: self.steps >= MAX_EPISODE_STEPS,
        }
    }
}
