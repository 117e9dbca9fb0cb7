//! Rollout storage: what the envs and the agent produced over `n_steps` steps of every env,
//! the advantages computed from it, and the minibatches the PPO update draws.

use hwmrl_agents::{Act, HeadAct, RolloutView, TrainBatch};
use hwmrl_envs::{gather_rows, ObsBatch};
use rand::seq::SliceRandom;
use rand::Rng;

use crate::gae::gae;

/// One head's data, step-major (`t * envs + e`).
#[derive(Default)]
pub struct HeadData {
    pub actions: Vec<usize>,
    pub log_probs: Vec<f32>,
    pub values: Vec<f32>,
    pub acted: Vec<bool>,
    /// Env rewards plus γ·V(final observation) where an episode was truncated.
    pub rewards: Vec<f32>,
    pub advantages: Vec<f32>,
    pub returns: Vec<f32>,
}

pub struct Rollout {
    pub envs: usize,
    pub obs: Vec<ObsBatch>,
    pub info: Vec<ObsBatch>,
    pub extras: Vec<ObsBatch>,
    pub labels: Vec<ObsBatch>,
    pub episode_start: Vec<Vec<bool>>,
    pub heads: Vec<HeadData>,
}

impl Rollout {
    pub fn new(envs: usize, heads: usize) -> Self {
        Self {
            envs,
            obs: Vec::new(),
            info: Vec::new(),
            extras: Vec::new(),
            labels: Vec::new(),
            episode_start: Vec::new(),
            heads: (0..heads).map(|_| HeadData::default()).collect(),
        }
    }

    pub fn steps(&self) -> usize {
        self.obs.len()
    }

    /// Store one step: the observation acted on, whether it began an episode, the agent's
    /// decisions, then what the envs returned.
    pub fn push(
        &mut self,
        obs: ObsBatch,
        starts: Vec<bool>,
        act: Act,
        info: &ObsBatch,
        rewards: &[f32],
    ) {
        self.obs.push(obs);
        self.episode_start.push(starts);
        self.extras.push(act.extras);
        self.info.push(info.clone());
        for (data, head) in self.heads.iter_mut().zip(act.heads) {
            let HeadAct {
                action,
                log_prob,
                value,
                acted,
            } = head;
            data.actions.extend(action);
            data.log_probs.extend(log_prob);
            data.values.extend(value);
            data.acted.extend(acted);
            data.rewards.extend(rewards);
        }
    }

    /// Add γ·V(final observation) to the last reward of the given envs (truncated episodes).
    pub fn bootstrap_truncated(&mut self, envs: &[usize], values: &[Vec<f32>], gamma: f32) {
        let t = self.steps() - 1;
        for (data, v) in self.heads.iter_mut().zip(values) {
            for (&e, &v) in envs.iter().zip(v) {
                data.rewards[t * self.envs + e] += gamma * v;
            }
        }
    }

    pub fn view(&self) -> RolloutView<'_> {
        RolloutView {
            steps: self.steps(),
            envs: self.envs,
            info: &self.info,
            extras: &self.extras,
            episode_start: &self.episode_start,
        }
    }

    /// Advantages and returns of every head, over the steps where it acted.
    pub fn compute_advantages(
        &mut self,
        last_values: &[Vec<f32>],
        last_dones: &[bool],
        gamma: f32,
        lambda: f32,
    ) {
        let starts: Vec<bool> = self.episode_start.concat();
        for (data, last) in self.heads.iter_mut().zip(last_values) {
            (data.advantages, data.returns) = gae(
                &data.rewards,
                &data.values,
                &data.acted,
                &starts,
                last,
                last_dones,
                gamma,
                lambda,
            );
        }
    }

    /// Shuffled minibatches of about `batch_size` samples. Feed-forward agents get single
    /// samples; recurrent ones get whole chunks of `seq_len` steps of one env, so that BPTT sees
    /// the states the rollout saw. Each minibatch is a list of (step, env) in time-major order.
    pub fn minibatches(
        &self,
        batch_size: usize,
        seq_len: Option<usize>,
        rng: &mut impl Rng,
    ) -> Vec<Minibatch> {
        let steps = self.steps();
        let len = seq_len.unwrap_or(steps).min(steps);
        let mut chunks: Vec<(usize, usize)> = (0..self.envs)
            .flat_map(|e| (0..steps / len).map(move |c| (c * len, e)))
            .collect();
        chunks.shuffle(rng);
        let per_batch = (batch_size / len).max(1);
        chunks
            .chunks(per_batch)
            .map(|group| Minibatch {
                seq_len: len,
                rows: (0..len)
                    .flat_map(|t| group.iter().map(move |&(s, e)| (s + t, e)))
                    .collect(),
            })
            .collect()
    }

    /// Feed-forward minibatches: single (step, env) samples, shuffled.
    pub fn sample_minibatches(&self, batch_size: usize, rng: &mut impl Rng) -> Vec<Minibatch> {
        let mut rows: Vec<(usize, usize)> = (0..self.steps())
            .flat_map(|t| (0..self.envs).map(move |e| (t, e)))
            .collect();
        rows.shuffle(rng);
        rows.chunks(batch_size)
            .map(|c| Minibatch {
                seq_len: 1,
                rows: c.to_vec(),
            })
            .collect()
    }

    /// The agent's view of a minibatch.
    pub fn train_batch(&self, mb: &Minibatch) -> TrainBatch {
        let rows = || mb.rows.iter().copied();
        let flat = |(t, e): (usize, usize)| t * self.envs + e;
        TrainBatch {
            seq_len: mb.seq_len,
            batch: mb.rows.len() / mb.seq_len,
            obs: gather_rows(&self.obs, rows()),
            info: gather_rows(&self.info, rows()),
            extras: gather_rows(&self.extras, rows()),
            labels: gather_rows(&self.labels, rows()),
            episode_start: rows().map(|(t, e)| self.episode_start[t][e]).collect(),
            actions: self
                .heads
                .iter()
                .map(|h| rows().map(|r| h.actions[flat(r)]).collect())
                .collect(),
            acted: self
                .heads
                .iter()
                .map(|h| rows().map(|r| h.acted[flat(r)]).collect())
                .collect(),
        }
    }

    /// What PPO needs of one head for a minibatch.
    pub fn head_batch(&self, mb: &Minibatch, head: usize) -> HeadBatch {
        let h = &self.heads[head];
        let idx: Vec<usize> = mb.rows.iter().map(|&(t, e)| t * self.envs + e).collect();
        HeadBatch::gather(
            [&h.log_probs, &h.values, &h.advantages, &h.returns],
            &h.acted,
            &idx,
        )
    }
}

/// One head's stored data for the samples of a minibatch.
pub struct HeadBatch {
    pub old_log_prob: Vec<f32>,
    pub old_value: Vec<f32>,
    pub advantage: Vec<f32>,
    pub ret: Vec<f32>,
    pub acted: Vec<bool>,
}

impl HeadBatch {
    /// The samples at `rows` (indices into this batch).
    pub fn only(&self, rows: &[usize]) -> HeadBatch {
        Self::gather(
            [
                &self.old_log_prob,
                &self.old_value,
                &self.advantage,
                &self.ret,
            ],
            &self.acted,
            rows,
        )
    }

    /// Entries `idx` of (log-prob, value, advantage, return) arrays and the acted flags.
    fn gather(data: [&[f32]; 4], acted: &[bool], idx: &[usize]) -> HeadBatch {
        let [old_log_prob, old_value, advantage, ret] =
            data.map(|v| idx.iter().map(|&i| v[i]).collect());
        HeadBatch {
            old_log_prob,
            old_value,
            advantage,
            ret,
            acted: idx.iter().map(|&i| acted[i]).collect(),
        }
    }
}

/// (step, env) rows of one minibatch, time-major within sequences of `seq_len`.
pub struct Minibatch {
    pub seq_len: usize,
    pub rows: Vec<(usize, usize)>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn rollout(steps: usize, envs: usize) -> Rollout {
        let mut r = Rollout::new(envs, 1);
        for _ in 0..steps {
            r.obs.push(ObsBatch {
                batch: envs,
                row_lens: vec![],
                fields: vec![],
            });
        }
        r
    }

    #[test]
    fn sequence_minibatches_cover_every_sample_once_in_time_order() {
        let r = rollout(8, 4);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let mbs = r.minibatches(16, Some(4), &mut rng);
        let mut all: Vec<_> = mbs.iter().flat_map(|m| m.rows.clone()).collect();
        assert_eq!(mbs.len(), 2);
        for mb in &mbs {
            let b = mb.rows.len() / mb.seq_len;
            for t in 1..mb.seq_len {
                for j in 0..b {
                    let (prev, cur) = (mb.rows[(t - 1) * b + j], mb.rows[t * b + j]);
                    assert_eq!((prev.0 + 1, prev.1), cur, "consecutive steps of one env");
                }
            }
        }
        all.sort();
        all.dedup();
        assert_eq!(all.len(), 32);
    }

    #[test]
    fn sample_minibatches_partition_the_rollout() {
        let r = rollout(32, 8);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let mbs = r.sample_minibatches(64, &mut rng);
        assert_eq!(mbs.len(), 4);
        let mut all: Vec<_> = mbs.iter().flat_map(|m| m.rows.clone()).collect();
        all.sort();
        all.dedup();
        assert_eq!(all.len(), 256);
    }
}
