//! A tiny synthetic navigation rollout with the nav env's field names, for the agent tests:
//! the robot drives straight along x; every 7th step is a moving-obstacle contact.

use hwmrl_envs::{
    gather_rows, ActionSpace, Buffer, DType, FieldSpec, InfoRead, ObsBatch, ObsSpace,
};
use rand::SeedableRng;

use hwmrl_agents::agent::{ActMode, Agent, RolloutView, TrainBatch};
use hwmrl_agents::Spaces;

/// Two rings of 8 targets, at 0.5 and 1 m.
pub const TARGETS: usize = 16;

pub fn spaces(side: usize) -> Spaces {
    let f = |n: &str, s: &[usize], d| FieldSpec::new(n, s, d);
    Spaces {
        obs: ObsSpace::new(vec![
            f("rgb", &[3, side, side], DType::U8),
            f("depth", &[1, side, side], DType::U16),
            f("pose", &[3], DType::F32),
            f("prev_action", &[4], DType::F32),
            f("goal", &[3], DType::F32),
            f("alert", &[1], DType::F32),
            f("obstacles", &[2, 5], DType::F32),
        ]),
        action: ActionSpace::Discrete(4),
        info: ObsSpace::new(vec![
            f("semantic", &[side, side], DType::U8),
            f("contact_moving", &[1], DType::F32),
            f("contact_static", &[1], DType::F32),
            f("d_obs", &[1], DType::F32),
            f("reach", &[8], DType::F32),
            f("geo_dist", &[1], DType::F32),
            f("target_reach", &[TARGETS], DType::F32),
            f("target_risk", &[TARGETS], DType::F32),
            f("target_xy", &[TARGETS, 2], DType::F32),
        ]),
    }
}

fn set(batch: &mut ObsBatch, space: &ObsSpace, name: &str, row: usize, values: &[f32]) {
    let i = space.index_of(name).expect("synthetic field");
    let n = batch.row_lens[i];
    match &mut batch.fields[i] {
        Buffer::F32(v) => v[row * n..(row + 1) * n].copy_from_slice(values),
        Buffer::U8(v) => v[row * n..(row + 1) * n]
            .iter_mut()
            .zip(values.iter().cycle())
            .for_each(|(d, &s)| *d = s as u8),
        Buffer::U16(v) => v[row * n..(row + 1) * n]
            .iter_mut()
            .zip(values.iter().cycle())
            .for_each(|(d, &s)| *d = s as u16),
    }
}

/// Observation and info of every env at step `t`.
pub fn step(spaces: &Spaces, envs: usize, t: usize) -> (ObsBatch, ObsBatch) {
    let (mut obs, mut info) = (
        ObsBatch::zeros(&spaces.obs, envs),
        ObsBatch::zeros(&spaces.info, envs),
    );
    for e in 0..envs {
        let x = 0.3 * t as f32 + e as f32;
        let shade = ((t * 37 + e * 11) % 255) as f32;
        set(
            &mut obs,
            &spaces.obs,
            "rgb",
            e,
            &[shade, 255.0 - shade, 40.0],
        );
        set(
            &mut obs,
            &spaces.obs,
            "depth",
            e,
            &[(t * 900 % 65535) as f32, 30000.0],
        );
        set(
            &mut obs,
            &spaces.obs,
            "pose",
            e,
            &[x, 0.1 * e as f32, 0.05 * t as f32],
        );
        let mut prev = [0.0; 4];
        prev[(t + e) % 4] = 1.0;
        set(&mut obs, &spaces.obs, "prev_action", e, &prev);
        set(
            &mut obs,
            &spaces.obs,
            "goal",
            e,
            &[5.0 - 0.1 * t as f32, 0.8, 0.6],
        );
        set(
            &mut obs,
            &spaces.obs,
            "alert",
            e,
            &[t.is_multiple_of(5) as u8 as f32],
        );
        set(
            &mut info,
            &spaces.info,
            "semantic",
            e,
            &[(t % 3) as f32, 1.0, 2.0, 7.0],
        );
        let contact = (t + e) % 7 == 6;
        set(
            &mut info,
            &spaces.info,
            "contact_moving",
            e,
            &[contact as u8 as f32],
        );
        set(
            &mut info,
            &spaces.info,
            "d_obs",
            e,
            &[if contact { 0.1 } else { 2.0 }],
        );
        let reach: Vec<f32> = (0..8)
            .map(|k| !(k + t).is_multiple_of(3) as u8 as f32)
            .collect();
        set(&mut info, &spaces.info, "reach", e, &reach);
        let ring = |v: &[f32]| [v, v].concat();
        set(&mut info, &spaces.info, "target_reach", e, &ring(&reach));
        let risk: Vec<f32> = (0..TARGETS)
            .map(|k| (k + t + e).is_multiple_of(5) as u8 as f32)
            .collect();
        set(&mut info, &spaces.info, "target_risk", e, &risk);
        let xy: Vec<f32> = (0..TARGETS)
            .flat_map(|k| {
                let (d, a) = (
                    0.5 * (1 + k / 8) as f32,
                    (k % 8) as f32 * std::f32::consts::FRAC_PI_4,
                );
                [d * a.cos(), d * a.sin()]
            })
            .collect();
        set(&mut info, &spaces.info, "target_xy", e, &xy);
    }
    (obs, info)
}

/// A rollout of `steps` × `envs` (episodes restart every `episode` steps) as one TrainBatch
/// of whole env sequences, with the agent's labels.
pub fn train_batch<A: Agent>(
    agent: &A,
    spaces: &Spaces,
    steps: usize,
    envs: usize,
    episode: usize,
) -> TrainBatch {
    rollout(agent, spaces, steps, envs, episode).0
}

/// As [`train_batch`], plus each head's log-probabilities as `act` stored them (time-major),
/// to check that `evaluate` reproduces them.
pub fn rollout<A: Agent>(
    agent: &A,
    spaces: &Spaces,
    steps: usize,
    envs: usize,
    episode: usize,
) -> (TrainBatch, Vec<Vec<f32>>) {
    rollout_reading(agent, spaces, steps, envs, episode, &InfoRead::All)
}

/// Zero the info fields `read` leaves out, as an env that skips their labels does.
pub fn zero_unread(info: &mut ObsBatch, space: &ObsSpace, read: &InfoRead) {
    for (spec, field) in space.fields.iter().zip(&mut info.fields) {
        if !read.reads(&spec.name) {
            match field {
                Buffer::F32(v) => v.fill(0.0),
                Buffer::U8(v) => v.fill(0),
                Buffer::U16(v) => v.fill(0),
            }
        }
    }
}

/// As [`rollout`], the info fields `read` leaves out zeroed.
pub fn rollout_reading<A: Agent>(
    agent: &A,
    spaces: &Spaces,
    steps: usize,
    envs: usize,
    episode: usize,
    read: &InfoRead,
) -> (TrainBatch, Vec<Vec<f32>>) {
    let mut rng = rand_chacha_free_rng();
    let mut memory = agent.new_memory(envs);
    let (mut obs, mut info, mut extras, mut starts) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut actions: Vec<Vec<Vec<usize>>> = vec![Vec::new(); agent.heads().len()];
    let mut log_probs: Vec<Vec<f32>> = vec![Vec::new(); agent.heads().len()];
    let mut acted: Vec<Vec<bool>> = vec![Vec::new(); agent.heads().len()];
    for t in 0..steps {
        let (o, mut i) = step(spaces, envs, t);
        zero_unread(&mut i, &spaces.info, read);
        let s = vec![t % episode == 0; envs];
        let act = agent.act(&o, &s, &mut memory, ActMode::Sample(&mut rng));
        for (h, a) in act.heads.iter().enumerate() {
            actions[h].push(a.action.clone());
            log_probs[h].extend_from_slice(&a.log_prob);
            acted[h].extend_from_slice(&a.acted);
        }
        obs.push(o);
        info.push(i);
        extras.push(act.extras);
        starts.push(s);
    }
    let labels = agent.build_labels(&RolloutView {
        steps,
        envs,
        info: &info,
        extras: &extras,
        episode_start: &starts,
    });
    let rows = || (0..steps).flat_map(move |t| (0..envs).map(move |e| (t, e)));
    let gather = |b: &[ObsBatch]| gather_rows(b, rows().collect::<Vec<_>>().into_iter());
    let batch = TrainBatch {
        seq_len: steps,
        batch: envs,
        obs: gather(&obs),
        info: gather(&info),
        extras: gather(&extras),
        labels: gather(&labels),
        episode_start: starts.concat(),
        actions: actions.into_iter().map(|a| a.concat()).collect(),
        acted,
    };
    (batch, log_probs)
}

/// A seeded RNG from `rand` itself: the generator the tests' expected values were drawn with.
fn rand_chacha_free_rng() -> rand::rngs::StdRng {
    rand::rngs::StdRng::seed_from_u64(7)
}
