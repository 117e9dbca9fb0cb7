//! Evaluation of a run's latest checkpoint, reproducible for a seed: greedy actions (SB3's
//! `deterministic=True`) or actions sampled from the policy with an RNG seeded from the eval
//! seed (habitat-baselines' evaluation), `episodes` episodes spread evenly over the envs (as
//! SB3's `evaluate_policy`, so short episodes are not favoured).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use hwmrl_agents::{ActMode, Agent, Memory, Phase, Spaces, WithAgent};
use hwmrl_envs::{Action, VecEnv};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::checkpoint;
use crate::config::{EnvConfig, Experiment};
use crate::env_factory::make_vec_env;
use crate::stats::{std_population, summarize, Summary};
use crate::trainer::TrainError;

/// How evaluation picks actions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EvalPolicy {
    /// The most probable action of every head.
    #[default]
    Greedy,
    /// Actions sampled from the policy.
    Sample,
}

/// What to evaluate: how many episodes, the seed of the envs (and of sampling), the policy
/// mode and an optional JSONL trace file.
#[derive(Clone, Copy, Debug)]
pub struct EvalOptions<'a> {
    pub episodes: usize,
    pub seed: u64,
    pub policy: EvalPolicy,
    pub trace: Option<&'a Path>,
}

impl EvalOptions<'_> {
    /// `episodes` greedy episodes from `seed`, no trace.
    pub fn greedy(episodes: usize, seed: u64) -> Self {
        Self {
            episodes,
            seed,
            policy: EvalPolicy::Greedy,
            trace: None,
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct EvalReport {
    pub episodes: usize,
    pub seed: u64,
    pub policy: EvalPolicy,
    pub mean_return: f64,
    pub std_return: f64,
    pub mean_length: f64,
    /// Navigation: success rate, SPL, collision rate (share of episodes with a contact with a
    /// moving obstacle) and PSC, when the env reports them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sr: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spl: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cr: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub psc: Option<f64>,
    /// The mean of each episode metric the env reports (success, spl, …).
    pub metrics: BTreeMap<String, f64>,
    /// Mean, sd and 95% CI of the return, the length and every metric.
    pub summary: BTreeMap<String, Summary>,
    pub checkpoint: String,
}

/// Evaluate `run_dir`'s latest checkpoint of `exp` on the env `env` (the run's env, possibly
/// with evaluation overrides such as another split or scenario). With a trace file, every step
/// of every counted episode is written there as one JSON line: `env`, `episode` (per env),
/// `step` and the agent's record of the step (for `hwm`: sub-goal, Q_h, r̂, q̂, S, α, β, graph).
pub fn evaluate(
    exp: &Experiment,
    env: &EnvConfig,
    run_dir: &Path,
    opts: EvalOptions,
) -> Result<EvalReport, TrainError> {
    let ckpt = checkpoint::latest(run_dir)?;
    evaluate_from(exp, env, Some(&ckpt), opts)
}

/// Evaluate the agent of `exp` as built from its seed, without training (`hwmrl eval --config`):
/// what a planner (`oracle`, `semantic_map_astar`) achieves, or an untrained network.
pub fn evaluate_untrained(
    exp: &Experiment,
    env: &EnvConfig,
    opts: EvalOptions,
) -> Result<EvalReport, TrainError> {
    evaluate_from(exp, env, None, opts)
}

fn evaluate_from(
    exp: &Experiment,
    env: &EnvConfig,
    ckpt: Option<&Path>,
    opts: EvalOptions,
) -> Result<EvalReport, TrainError> {
    let venv = make_vec_env(env)?;
    let spaces = Spaces {
        obs: venv.observation_space().clone(),
        action: venv.action_space().clone(),
        info: venv.info_space().clone(),
    };
    let device = exp.device.open()?;
    // Without a checkpoint the parameters are drawn from the seed, as training would start.
    let seed = ckpt.is_none().then_some(exp.seed);
    let results = exp
        .agent
        .build(&spaces, &device, seed, Episodes { venv, opts, ckpt })??;
    let checkpoint = ckpt.map_or(format!("none (untrained, seed {})", exp.seed), |c| {
        c.display().to_string()
    });
    Ok(EvalReport::new(results, opts, checkpoint))
}

impl EvalReport {
    /// The report of `episodes`' results (`checkpoint`: what was evaluated).
    pub fn new(episodes: Results, opts: EvalOptions, checkpoint: String) -> Self {
        let (returns, lengths, metrics) = episodes;
        let mut summary = BTreeMap::new();
        summary.insert("return".to_string(), summarize(&returns));
        summary.insert("length".to_string(), summarize(&lengths));
        let mut means = BTreeMap::new();
        for (k, v) in &metrics {
            let s = summarize(v);
            means.insert(k.clone(), s.mean);
            summary.insert(k.clone(), s);
        }
        EvalReport {
            episodes: returns.len(),
            seed: opts.seed,
            policy: opts.policy,
            mean_return: summary["return"].mean,
            std_return: std_population(&returns),
            mean_length: summary["length"].mean,
            sr: means.get("success").copied(),
            spl: means.get("spl").copied(),
            cr: means.get("collision").copied(),
            psc: means.get("psc").copied(),
            metrics: means,
            summary,
            checkpoint,
        }
    }
}

/// Per counted episode: returns, lengths, and each episode metric.
pub type Results = (Vec<f64>, Vec<f64>, BTreeMap<String, Vec<f64>>);

struct Episodes<'a> {
    venv: VecEnv,
    opts: EvalOptions<'a>,
    ckpt: Option<&'a Path>,
}

/// JSON lines written to a temporary file, renamed into place when complete.
struct TraceFile {
    path: PathBuf,
    tmp: PathBuf,
    out: BufWriter<File>,
}

impl TraceFile {
    fn create(path: &Path) -> Result<Self, TrainError> {
        let tmp = path.with_extension("jsonl.tmp");
        let file = File::create(&tmp).map_err(|e| TrainError::io(&tmp, e))?;
        Ok(Self {
            path: path.to_path_buf(),
            tmp,
            out: BufWriter::new(file),
        })
    }

    fn write(&mut self, line: &serde_json::Value) -> Result<(), TrainError> {
        writeln!(self.out, "{line}").map_err(|e| TrainError::io(&self.tmp, e))
    }

    fn finish(mut self) -> Result<(), TrainError> {
        self.out.flush().map_err(|e| TrainError::io(&self.tmp, e))?;
        std::fs::rename(&self.tmp, &self.path).map_err(|e| TrainError::io(&self.path, e))
    }
}

impl WithAgent for Episodes<'_> {
    type Output = Result<Results, TrainError>;

    fn run<A: Agent>(mut self, agent: A) -> Self::Output {
        let agent = match self.ckpt {
            Some(c) => checkpoint::load_model(c, agent)?,
            None => agent,
        };
        play(&agent, &mut self.venv, self.opts)
    }
}

/// Play `opts.episodes` episodes of `agent` on `venv`, spread evenly over its envs, from a
/// reset at `opts.seed` (the envs told which info fields acting reads, so they skip the
/// other labels) and fresh agent memory.
pub fn play<A: Agent>(
    agent: &A,
    venv: &mut VecEnv,
    opts: EvalOptions,
) -> Result<Results, TrainError> {
    venv.select_info(&agent.info_read(Phase::Acting));
    venv.reset(opts.seed)?;
    let n = venv.num_envs();
    let targets: Vec<usize> = (0..n).map(|i| (opts.episodes + i) / n).collect();
    let mut counts = vec![0usize; n];
    let mut memory = agent.new_memory(n);
    let mut starts = vec![true; n];
    let (mut returns, mut lengths, mut metrics) =
        (Vec::new(), Vec::new(), BTreeMap::<String, Vec<f64>>::new());
    let mut trace = opts.trace.map(TraceFile::create).transpose()?;
    let mut rng = ChaCha8Rng::seed_from_u64(hwmrl_envs::splitmix64(opts.seed ^ 0xe7a1));
    memory.set_tracing(trace.is_some());
    let mut steps = vec![0usize; n];
    while counts.iter().zip(&targets).any(|(c, t)| c < t) {
        let mode = match opts.policy {
            EvalPolicy::Greedy => ActMode::Greedy,
            EvalPolicy::Sample => ActMode::Sample(&mut rng),
        };
        let act = agent.act(venv.obs(), &starts, &mut memory, mode);
        // Agents without a record of their own (`ppo_e2e`) still trace each step's outcome.
        let records = trace.is_some().then(|| {
            let mut records = memory.trace();
            records.resize(n, serde_json::Value::Null);
            records
        });
        // An env that has played its share waits: its next episodes would not be counted.
        let active: Vec<bool> = counts.iter().zip(&targets).map(|(c, t)| c < t).collect();
        venv.step_active(&act.env_actions, &active)?;
        if let (Some(file), Some(records)) = (trace.as_mut(), records) {
            let events = scalar_info(venv);
            for (e, record) in records.into_iter().enumerate() {
                if counts[e] < targets[e] {
                    let mut line = trace_line(e, counts[e], steps[e], record);
                    add_outcome(&mut line, act.env_actions.get(e), &events, e);
                    file.write(&line)?;
                }
            }
        }
        agent.observe(venv.info(), &mut memory);
        for ep in venv.finished() {
            if counts[ep.env] < targets[ep.env] {
                counts[ep.env] += 1;
                returns.push(ep.ret);
                lengths.push(ep.len as f64);
                for (k, v) in &ep.metrics {
                    metrics.entry(k.to_string()).or_default().push(*v);
                }
            }
        }
        starts = (0..n)
            .map(|i| venv.terminated()[i] || venv.truncated()[i])
            .collect();
        for (s, &done) in steps.iter_mut().zip(&starts) {
            *s = if done { 0 } else { *s + 1 };
        }
    }
    if let Some(file) = trace {
        file.finish()?;
    }
    Ok((returns, lengths, metrics))
}

/// The last step's info fields of one value per env (e.g. the navigation world's
/// `contact_moving`, `d_obs`): name and the value of every env.
fn scalar_info(venv: &VecEnv) -> Vec<(&str, Vec<f32>)> {
    let info = venv.info();
    venv.info_space()
        .fields
        .iter()
        .zip(&info.fields)
        .filter(|(spec, _)| spec.len() == 1)
        .map(|(spec, values)| (spec.name.as_str(), values.to_f32()))
        .collect()
}

/// What env `e`'s step did, added to its trace line: the action it took and its
/// [`scalar_info`], so a trace says which decision led to which event.
fn add_outcome(
    line: &mut serde_json::Value,
    action: Action,
    events: &[(&str, Vec<f32>)],
    e: usize,
) {
    let Some(line) = line.as_object_mut() else {
        return;
    };
    let action = match action {
        Action::Discrete(a) => serde_json::json!(a),
        Action::Continuous(x) => serde_json::json!(x),
    };
    line.insert("action".into(), action);
    for (name, values) in events {
        line.insert(name.to_string(), serde_json::json!(values[e]));
    }
}

/// One trace line: where it belongs, then the agent's record.
fn trace_line(
    env: usize,
    episode: usize,
    step: usize,
    record: serde_json::Value,
) -> serde_json::Value {
    let mut line = serde_json::json!({"env": env, "episode": episode, "step": step});
    if let (Some(l), serde_json::Value::Object(r)) = (line.as_object_mut(), record) {
        for (k, v) in r {
            l.entry(k).or_insert(v);
        }
    }
    line
}
