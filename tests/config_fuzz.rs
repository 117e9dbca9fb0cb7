//! No panic is reachable from config input. Mutated versions of every shipped config (keys
//! deleted, values of another type, out-of-range numbers, unknown keys, deep `--set` paths) and
//! random YAML text either load, validate and build their envs and agent
//! ([`hwmrl::preflight::load`], what `train`, `eval` and `config` run first), or fail with one
//! error line located at a file and line or at a `--set` argument.
//!
//! CI runs `HWMRL_FUZZ_CASES` cases (default 3,000) of a fixed stream; the long run, on
//! another stream: `HWMRL_FUZZ_CASES=100000 HWMRL_FUZZ_SEED=1 cargo test --release --test
//! config_fuzz -- --nocapture`.

mod common;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::OnceLock;
use std::time::Instant;

use hwmrl::config::loader::children;
use proptest::prelude::*;
use proptest::sample::{select, Index};
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use serde_yaml::{Mapping, Value};

/// A shipped config as `hwmrl config` resolves it (every key, defaults filled in), and the
/// dotted paths of all its nodes.
struct Shipped {
    name: String,
    tree: Value,
    paths: Vec<String>,
}

fn shipped() -> &'static [Shipped] {
    static SHIPPED: OnceLock<Vec<Shipped>> = OnceLock::new();
    SHIPPED.get_or_init(|| {
        common::shipped_configs()
            .into_iter()
            .map(|path| {
                let loaded = hwmrl::preflight::load(&path, &[]).expect("shipped configs load");
                let tree = serde_yaml::to_value(&loaded.config).expect("config serialises");
                let mut paths = Vec::new();
                collect_paths(&tree, "", &mut paths);
                Shipped {
                    name: path.display().to_string(),
                    tree,
                    paths,
                }
            })
            .collect()
    })
}

fn collect_paths(node: &Value, path: &str, out: &mut Vec<String>) {
    for (segment, child) in children(node) {
        let child_path = if path.is_empty() {
            segment
        } else {
            format!("{path}.{segment}")
        };
        out.push(child_path.clone());
        collect_paths(child, &child_path, out);
    }
}

#[derive(Clone, Debug)]
enum Mutation {
    Delete(Index),
    Replace(Index, Value),
    /// A number times a factor plus an offset (out-of-range and boundary values).
    Scale(Index, f64, f64),
    /// An unknown key in the map at (or holding) the node.
    Unknown(Index, String),
    /// `--set PATH[.EXTRA…]=VALUE`: an existing path, maybe made deeper.
    Set(Index, Vec<String>, Value),
}

#[derive(Clone, Debug)]
enum Case {
    Mutated {
        config: Index,
        mutations: Vec<Mutation>,
    },
    Text(String),
}

fn value() -> impl Strategy<Value = Value> {
    let words = select(vec![
        "static",
        "mild",
        "dense",
        "nav",
        "CartPole-v1",
        "hwm",
        "mlp",
        "gru",
        "ppo_e2e",
        "single_wm",
        "apartment",
        "hm3d",
        "train",
        "val",
        "test",
        "linear",
        "constant",
        "small_cnn",
        "resnet18_trunc",
        "tanh",
        "relu",
        "auto",
        "lines",
        "bar",
    ]);
    prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        prop_oneof![
            Just(0i64),
            Just(-1),
            Just(1),
            Just(2),
            Just(i64::MAX),
            Just(i64::MIN),
            -1000i64..1000
        ]
        .prop_map(|n| Value::Number(n.into())),
        Just(Value::Number(u64::MAX.into())),
        prop_oneof![
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(1e12),
            Just(-0.5),
            Just(1e-9),
            -100.0..100.0f64
        ]
        .prop_map(|x| Value::Number(x.into())),
        "[a-z_]{0,8}".prop_map(Value::String),
        words.prop_map(|w| Value::String(w.into())),
        prop::collection::vec(-10i64..10, 0..4)
            .prop_map(|v| Value::Sequence(v.into_iter().map(|n| n.into()).collect())),
        Just(Value::Mapping(Mapping::new())),
    ]
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let factor = select(vec![0.0, -1.0, 0.5, 2.0, 10.0, 1e6, 1.0]);
    let offset = select(vec![0.0, 1.0, -1.0, 0.01, -0.01]);
    prop_oneof![
        any::<Index>().prop_map(Mutation::Delete),
        (any::<Index>(), value()).prop_map(|(i, v)| Mutation::Replace(i, v)),
        (any::<Index>(), factor, offset).prop_map(|(i, f, o)| Mutation::Scale(i, f, o)),
        (any::<Index>(), "[a-z]{1,6}").prop_map(|(i, k)| Mutation::Unknown(i, k)),
        (
            any::<Index>(),
            prop::collection::vec("[a-z0-9_]{1,5}", 0..3),
            value()
        )
            .prop_map(|(i, extra, v)| Mutation::Set(i, extra, v)),
    ]
}

/// Random YAML: tokens of the config language and of YAML's syntax.
fn text() -> impl Strategy<Value = String> {
    let tokens = select(vec![
        "env:",
        "id:",
        " nav",
        " CartPole-v1",
        "agent:",
        "name:",
        " hwm",
        "trainer:",
        "n_steps:",
        "curriculum:",
        "stages:",
        "- ",
        "{",
        "}",
        "[",
        "]",
        ",",
        ":",
        " ",
        "  ",
        "\n",
        "&a ",
        "*a",
        "<<: ",
        "!tag ",
        "'",
        "\"",
        "# c",
        "include:",
        " x.yaml",
        "seed: 1",
        "1e400",
        "~",
        "null",
        "-7",
        "0.5",
        ".nan",
        "nav:",
        "resolution:",
        "? ",
        "|",
        ">",
        "\t",
        "%YAML 1.2",
        "---",
        "...",
    ]);
    prop_oneof![
        prop::collection::vec(tokens, 0..40).prop_map(|t| t.concat()),
        "[ -~\n]{0,80}",
    ]
}

fn case() -> impl Strategy<Value = Case> {
    prop_oneof![
        4 => (any::<Index>(), prop::collection::vec(mutation(), 1..4))
            .prop_map(|(config, mutations)| Case::Mutated { config, mutations }),
        1 => text().prop_map(Case::Text),
    ]
}

/// The node at `path` and whether it exists.
fn node_mut<'a>(root: &'a mut Value, path: &str) -> Option<&'a mut Value> {
    let mut node = root;
    for segment in path.split('.') {
        node = match node {
            Value::Mapping(m) => m.get_mut(segment)?,
            Value::Sequence(s) => s.get_mut(segment.parse::<usize>().ok()?)?,
            _ => return None,
        };
    }
    Some(node)
}

fn parent_and_key(path: &str) -> (&str, &str) {
    path.rsplit_once('.').unwrap_or(("", path))
}

/// Apply `mutations` to `tree`; returns the `--set` arguments they make.
fn apply(tree: &mut Value, paths: &[String], mutations: &[Mutation]) -> Vec<String> {
    let mut sets = Vec::new();
    for m in mutations {
        match m {
            Mutation::Delete(i) => {
                let (parent, key) = parent_and_key(i.get::<String>(paths));
                let holder = if parent.is_empty() {
                    Some(&mut *tree)
                } else {
                    node_mut(tree, parent)
                };
                match holder {
                    Some(Value::Mapping(map)) => {
                        map.remove(key);
                    }
                    Some(Value::Sequence(items)) => {
                        if let Some(k) = key.parse::<usize>().ok().filter(|&k| k < items.len()) {
                            items.remove(k);
                        }
                    }
                    _ => {}
                }
            }
            Mutation::Replace(i, v) => {
                if let Some(node) = node_mut(tree, i.get::<String>(paths)) {
                    *node = v.clone();
                }
            }
            Mutation::Scale(i, f, o) => {
                if let Some(node) = node_mut(tree, i.get::<String>(paths)) {
                    if let Some(x) = node.as_f64() {
                        let y = x * f + o;
                        *node = if node.is_i64() || node.is_u64() {
                            Value::Number((y.round() as i64).into())
                        } else {
                            Value::Number(y.into())
                        };
                    }
                }
            }
            Mutation::Unknown(i, key) => {
                let (parent, _) = parent_and_key(i.get::<String>(paths));
                let holder = if parent.is_empty() {
                    Some(&mut *tree)
                } else {
                    node_mut(tree, parent)
                };
                if let Some(Value::Mapping(map)) = holder {
                    map.insert(Value::String(key.clone()), Value::Number(1.into()));
                }
            }
            Mutation::Set(i, extra, v) => {
                let mut key = i.get::<String>(paths).clone();
                for e in extra {
                    key = format!("{key}.{e}");
                }
                sets.push(format!("{key}={}", flow(v)));
            }
        }
    }
    sets
}

/// `v` as one line of YAML (JSON is YAML's flow style; it has no non-finite numbers).
fn flow(v: &Value) -> String {
    match v.as_f64() {
        Some(x) if x.is_nan() => ".nan".into(),
        Some(x) if x.is_infinite() => if x > 0.0 { ".inf" } else { "-.inf" }.into(),
        _ => serde_json::to_string(v).expect("value serialises"),
    }
}

/// How many cases loaded, validated and built.
static VALID: AtomicUsize = AtomicUsize::new(0);

/// One case: write the config, load it the way the CLI does, check the outcome.
fn run_case(dir: &Path, case: &Case) -> Result<(), TestCaseError> {
    let path: PathBuf = dir.join("exp.yaml");
    let (text, sets) = match case {
        Case::Mutated { config, mutations } => {
            let base = config.get(shipped());
            let mut tree = base.tree.clone();
            let sets = apply(&mut tree, &base.paths, mutations);
            (serde_yaml::to_string(&tree).expect("tree serialises"), sets)
        }
        Case::Text(text) => (text.clone(), Vec::new()),
    };
    std::fs::write(&path, &text).expect("write config");
    let result = hwmrl::preflight::load(&path, &sets);
    VALID.fetch_add(usize::from(result.is_ok()), Ordering::Relaxed);
    if let Err(e) = result {
        let shown = e.to_string();
        prop_assert!(
            !shown.contains('\n'),
            "one line: {shown}\n--- config:\n{text}"
        );
        let at_set = e.origin.starts_with("--set ");
        prop_assert!(
            at_set || (e.origin == path.display().to_string() && e.line.is_some()),
            "located at the file and a line, or at a --set: {shown}\n--- sets {sets:?}\n--- config:\n{text}"
        );
    }
    Ok(())
}

#[test]
fn mutated_configs_validate_or_fail_located() {
    let cases: u32 = common::env_or("HWMRL_FUZZ_CASES", 3_000);
    let names: Vec<&str> = shipped().iter().map(|s| s.name.as_str()).collect();
    assert!(names.len() >= 5, "shipped configs: {names:?}");
    // A fixed stream by default, so CI never fails on a draw of its own; HWMRL_FUZZ_SEED
    // explores other streams.
    let seed: u64 = common::env_or("HWMRL_FUZZ_SEED", 0);
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    let config = Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    };
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &key);
    let mut runner = TestRunner::new_with_rng(config, rng);
    let dir = common::tempdir();
    let start = Instant::now();
    runner
        .run(&case(), |c| run_case(dir.path(), &c))
        .unwrap_or_else(|e| panic!("{e}"));
    let valid = VALID.load(Ordering::Relaxed);
    eprintln!(
        "config_fuzz: {cases} cases ({valid} valid and built) in {:.1} s over {} shipped configs",
        start.elapsed().as_secs_f64(),
        names.len()
    );
    // Both outcomes must be exercised, or the mutations have stopped reaching one of them.
    assert!(
        valid > cases as usize / 20 && valid < cases as usize,
        "{valid} of {cases} valid"
    );
}
