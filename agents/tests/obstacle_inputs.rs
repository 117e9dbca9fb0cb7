//! Eq. 1's dynamic half reaches every navigation agent: the obstacle tracks e_t (in any slot
//! order, empty slots ignored) and the proximity alert c_t change what `ppo_e2e`, `single_wm`
//! and `hwm` compute, and with `encoder.alert` and `encoder.tracks.enabled` off they do not.

use burn::prelude::*;
use hwmrl_agents::encoder::EncoderConfig;
use hwmrl_agents::{Agent, AgentConfig, BuildError, Spaces, WithAgent};
use hwmrl_envs::{Buffer, ObsBatch};

#[path = "support/synthetic.rs"]
#[allow(dead_code)] // the rollouts are for the other tests
mod synthetic;

const EMPTY: [f32; 5] = [0.0, 0.0, 0.0, 0.0, -1.0];
const A: [f32; 5] = [1.2, -0.4, 0.3, 0.9, 0.0];
const B: [f32; 5] = [-0.5, 0.8, -1.1, 0.2, 0.25];

fn encoder(alert: bool, tracks: bool) -> EncoderConfig {
    let mut c = EncoderConfig {
        hidden: 16,
        mlp: 32,
        embed: 8,
        alert,
        ..EncoderConfig::default()
    };
    c.tracks.enabled = tracks;
    c.tracks.hidden = 8;
    c
}

/// The navigation agents with this encoder.
fn agents(enc: EncoderConfig) -> Vec<AgentConfig> {
    let mut out = Vec::new();
    for name in ["ppo_e2e", "single_wm", "hwm"] {
        let mut cfg: AgentConfig =
            serde_json::from_str(&format!(r#"{{"name": "{name}"}}"#)).unwrap();
        match &mut cfg {
            AgentConfig::PpoE2e(c) => c.encoder = enc.clone(),
            AgentConfig::SingleWm(c) => c.encoder = enc.clone(),
            AgentConfig::Hwm(c) => c.encoder = enc.clone(),
            _ => unreachable!(),
        }
        out.push(cfg);
    }
    out
}

/// One env's first step with these tracks and this alert.
fn observation(spaces: &Spaces, tracks: [[f32; 5]; 2], alert: f32) -> ObsBatch {
    let (mut obs, _) = synthetic::step(spaces, 1, 1);
    let set = |obs: &mut ObsBatch, name: &str, v: Vec<f32>| {
        obs.fields[spaces.obs.index_of(name).unwrap()] = Buffer::F32(v);
    };
    set(&mut obs, "obstacles", tracks.concat());
    set(&mut obs, "alert", vec![alert]);
    obs
}

/// The values of each of `observations` (every head), from a fresh memory.
struct ValuesOf<'a>(&'a [ObsBatch]);

impl WithAgent for ValuesOf<'_> {
    type Output = Vec<Vec<f32>>;
    fn run<A: Agent>(self, agent: A) -> Vec<Vec<f32>> {
        let memory = agent.new_memory(1);
        self.0
            .iter()
            .map(|obs| agent.values(obs, &[0], &memory).concat())
            .collect()
    }
}

fn values(cfg: &AgentConfig, spaces: &Spaces, obs: &[ObsBatch]) -> Vec<Vec<f32>> {
    cfg.build(spaces, &Device::flex(), Some(5), ValuesOf(obs))
        .expect("agent fits")
}

/// Whether the agent builds for these spaces.
fn fits(cfg: &AgentConfig, spaces: &Spaces) -> Result<(), BuildError> {
    cfg.build(spaces, &Device::flex(), None, ValuesOf(&[]))
        .map(drop)
}

fn differ(a: &[f32], b: &[f32]) -> bool {
    a.iter().zip(b).any(|(x, y)| (x - y).abs() > 1e-5)
}

#[test]
fn every_agent_reads_the_tracks_in_any_order_and_the_alert() {
    let spaces = synthetic::spaces(16);
    let obs = [
        observation(&spaces, [A, B], 0.0),
        observation(&spaces, [B, A], 0.0),
        observation(&spaces, [A, EMPTY], 0.0),
        observation(&spaces, [A, [9.0, 9.0, 9.0, 9.0, -1.0]], 0.0),
        observation(&spaces, [A, B], 1.0),
    ];
    for cfg in agents(encoder(true, true)) {
        let v = values(&cfg, &spaces, &obs);
        let name = cfg.name();
        assert!(
            !differ(&v[0], &v[1]),
            "{name}: track order {:?} {:?}",
            v[0],
            v[1]
        );
        assert!(!differ(&v[2], &v[3]), "{name}: an empty slot's values");
        assert!(differ(&v[0], &v[2]), "{name}: a track");
        assert!(differ(&v[0], &v[4]), "{name}: the alert");
    }
    // With both off the tracks enter nothing; the alert still tags hwm's graph nodes.
    for cfg in agents(encoder(false, false)) {
        let v = values(&cfg, &spaces, &obs);
        let read = if cfg.name() == "hwm" { 4 } else { 5 };
        for other in &v[1..read] {
            assert_eq!(&v[0], other, "{}: with both off", cfg.name());
        }
    }
}

#[test]
fn an_env_without_the_fields_is_a_build_error_naming_the_switch() {
    let mut spaces = synthetic::spaces(16);
    spaces.obs.fields.retain(|f| f.name != "obstacles");
    for cfg in agents(encoder(true, true)) {
        let err = fits(&cfg, &spaces).unwrap_err();
        assert_eq!(err.key(), "agent.encoder.tracks.enabled", "{}", cfg.name());
        assert!(err.to_string().contains("`obstacles` is missing"), "{err}");
    }
    for cfg in agents(encoder(true, false)) {
        assert!(fits(&cfg, &spaces).is_ok(), "{}", cfg.name());
    }
    spaces.obs.fields.retain(|f| f.name != "alert");
    for cfg in agents(encoder(true, false)) {
        let err = fits(&cfg, &spaces).unwrap_err();
        assert_eq!(err.key(), "agent.encoder.alert", "{}", cfg.name());
    }
}
