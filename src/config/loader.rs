//! YAML experiment-config loader.
//!
//! An experiment file may name other files under a top-level `include:` key
//! (a string or a list of strings, relative to the including file). Includes
//! are loaded recursively and deep-merged in list order, then the file's own
//! keys are merged on top: maps merge key by key, a null removes an inherited key (back to
//! its default), anything else replaces.
//! `--set a.b.c=VALUE` overrides (VALUE parsed as YAML) apply after all files.
//! The merged tree is deserialised strictly into the caller's type and then
//! validated; every error is one message `file:line: key.path: message`.
//!
//! Values come from `serde_yaml`; line numbers come from a second pass with
//! `saphyr-parser`'s marked events, because `serde_yaml::Value` has none.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use saphyr_parser::{Event, Parser};
use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_yaml::{Mapping, Value};

/// A config problem, located at the file (or `--set ARG`) and line that set
/// the offending key.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConfigError {
    /// File path as given (or as joined for includes), or `--set ARG`.
    pub origin: String,
    /// 1-based line in `origin`, when known.
    pub line: Option<usize>,
    /// Dotted key path; list indices are segments (`curriculum.stages.1`).
    pub key: Option<String>,
    pub message: String,
}

impl fmt::Display for ConfigError {
    /// One line, whatever the input: line breaks in a `--set` argument or a message show as `\n`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let one_line = |text: &str| text.replace('\r', "\\r").replace('\n', "\\n");
        f.write_str(&one_line(&self.origin))?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        if let Some(key) = &self.key {
            write!(f, ": {}", one_line(key))?;
        }
        write!(f, ": {}", one_line(&self.message))
    }
}

impl std::error::Error for ConfigError {}

pub use hwmrl_envs::check::Invalid;

/// Checks a deserialised config beyond what its types express.
pub trait Validate {
    fn validate(&self) -> Result<(), Invalid>;
}

/// A loaded config together with the tree it came from.
#[derive(Debug, Clone)]
pub struct Loaded<T> {
    pub config: T,
    /// The merged tree after `--set`, before serde defaults are filled in.
    pub resolved: Value,
    origin: String,
    provenance: Provenance,
}

impl<T> Loaded<T> {
    /// A problem found after loading (e.g. by building what the config describes), placed at
    /// the file and line that set its key, as the loader's own errors are.
    pub fn locate(&self, invalid: Invalid) -> ConfigError {
        error_at(
            &self.provenance,
            &self.origin,
            &invalid.key,
            invalid.message,
        )
    }
}

/// Load `path`, apply its includes and then `sets` (`"a.b=v"`), deserialise
/// strictly into `T`, then run `T::validate()`.
pub fn load<T: DeserializeOwned + Validate>(
    path: &Path,
    sets: &[String],
) -> Result<Loaded<T>, ConfigError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ConfigError {
        origin: origin.clone(),
        line: None,
        key: None,
        message: format!("cannot read: {e}"),
    })?;
    let top = Link {
        canonical: path.canonicalize().ok(),
        shown: origin.clone(),
    };
    let dir = path.parent().unwrap_or(Path::new(""));
    finish(top, &text, dir, sets)
}

/// Like [`load`] for in-memory text: `origin` names it in errors and
/// includes resolve relative to `base_dir`.
pub fn load_str<T: DeserializeOwned + Validate>(
    origin: &str,
    text: &str,
    base_dir: &Path,
    sets: &[String],
) -> Result<Loaded<T>, ConfigError> {
    let top = Link {
        canonical: None,
        shown: origin.to_owned(),
    };
    finish(top, text, base_dir, sets)
}

/// Render any serialisable config as YAML.
///
/// # Panics
/// If `serde_yaml` cannot represent the value, which plain config structs
/// (structs, enums, numbers, strings, lists, string-keyed maps) never hit.
pub fn to_yaml<T: Serialize>(value: &T) -> String {
    serde_yaml::to_string(value).expect("config value is representable as YAML")
}

fn finish<T: DeserializeOwned + Validate>(
    top: Link,
    text: &str,
    dir: &Path,
    sets: &[String],
) -> Result<Loaded<T>, ConfigError> {
    let origin = top.shown.clone();
    let mut tree = Loader { chain: vec![top] }.load_text(&origin, text, dir)?;
    for arg in sets {
        apply_set(&mut tree, arg)?;
    }
    let resolved = Value::Mapping(tree.value);
    let provenance = tree.provenance;
    let config: T = from_section(&resolved)
        .and_then(|config: T| config.validate().map(|()| config))
        .map_err(|inv| error_at(&provenance, &origin, &inv.key, inv.message))?;
    Ok(Loaded {
        config,
        resolved,
        origin,
        provenance,
    })
}

// ---------------------------------------------------------------------------
// The merged tree and its provenance

/// Where a key was last set: a file and line, or a `--set` argument.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Source {
    origin: String,
    line: Option<usize>,
}

impl Source {
    fn error(&self, key: Option<&str>, message: impl Into<String>) -> ConfigError {
        ConfigError {
            origin: self.origin.clone(),
            line: self.line,
            key: key.filter(|k| !k.is_empty()).map(str::to_owned),
            message: message.into(),
        }
    }
}

/// Dotted key path -> where it was last set.
type Provenance = BTreeMap<String, Source>;

/// A top-level map plus the provenance of every key in it.
#[derive(Debug, Default)]
struct Tree {
    value: Mapping,
    provenance: Provenance,
}

impl Tree {
    /// Deep-merge `over` on top of `self`.
    fn merge(&mut self, over: Tree) {
        merge_maps(
            &mut self.value,
            &mut self.provenance,
            over.value,
            &over.provenance,
            "",
        );
    }
}

/// Where `key` (or its nearest ancestor that has a source) was set, else the top file's first
/// line (a key no file names, e.g. a tagged YAML key, or one on a line the line scan could not
/// read).
fn source_of(provenance: &Provenance, top: &str, key: &str) -> Source {
    let mut path = key;
    loop {
        if let Some(source) = provenance.get(path) {
            return source.clone();
        }
        match path.rfind('.') {
            Some(dot) => path = &path[..dot],
            None => {
                return Source {
                    origin: top.to_owned(),
                    line: Some(1),
                }
            }
        }
    }
}

/// An error about `key`, placed by [`source_of`].
fn error_at(provenance: &Provenance, top: &str, key: &str, message: String) -> ConfigError {
    source_of(provenance, top, key).error(Some(key), message)
}

/// Deep-merge `over` onto `base` by the include rules (maps merge key by key, anything else
/// replaces), for trees that carry no provenance (e.g. a curriculum stage's env override).
pub fn merge(base: &mut Value, over: &Value) {
    match (base, over) {
        (Value::Mapping(base), Value::Mapping(over)) => merge_maps(
            base,
            &mut Provenance::default(),
            over.clone(),
            &Provenance::default(),
            "",
        ),
        (base, over) => *base = over.clone(),
    }
}

fn merge_maps(
    base: &mut Mapping,
    provenance: &mut Provenance,
    over: Mapping,
    over_provenance: &Provenance,
    prefix: &str,
) {
    for (key, value) in over {
        let path = join(prefix, &key_text(&key));
        match (base.get_mut(&key), value) {
            // A null over an inherited key removes it, back to its default.
            (Some(_), Value::Null) => {
                provenance.retain(|k, _| !in_subtree(k, &path));
                base.remove(&key);
            }
            (Some(Value::Mapping(inner)), Value::Mapping(value)) => {
                if let Some(source) = over_provenance.get(&path) {
                    provenance.insert(path.clone(), source.clone());
                }
                merge_maps(inner, provenance, value, over_provenance, &path);
            }
            (_, value) => {
                provenance.retain(|k, _| !in_subtree(k, &path));
                provenance.extend(
                    over_provenance
                        .iter()
                        .filter(|(k, _)| in_subtree(k, &path))
                        .map(|(k, s)| (k.clone(), s.clone())),
                );
                base.insert(key, value);
            }
        }
    }
}

/// Whether dotted `key` is `path` or lies below it.
fn in_subtree(key: &str, path: &str) -> bool {
    key.strip_prefix(path)
        .is_some_and(|rest| rest.is_empty() || rest.starts_with('.'))
}

fn join(prefix: &str, segment: &str) -> String {
    if prefix.is_empty() {
        segment.to_owned()
    } else {
        format!("{prefix}.{segment}")
    }
}

/// A map key as a path segment.
fn key_text(key: &Value) -> String {
    match key {
        Value::String(s) => s.clone(),
        Value::Number(n) => n.to_string(),
        Value::Bool(b) => b.to_string(),
        Value::Null => "null".to_owned(),
        // A complex key (a map or list as a key) has no dotted path; name it as best we can
        // (serde_yaml cannot emit every such value).
        other => serde_yaml::to_string(other)
            .map(|text| text.trim_end().replace('\n', " "))
            .unwrap_or_else(|_| format!("<{} key>", kind(other))),
    }
}

/// "a string", "a list", ... for messages.
fn kind(value: &Value) -> &'static str {
    match value {
        Value::Null => "null",
        Value::Bool(_) => "a bool",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Sequence(_) => "a list",
        Value::Mapping(_) => "a map",
        Value::Tagged(_) => "a tagged value",
    }
}

/// The node at dotted `path` below `node` (map keys and list indices); `node` itself for `""`.
pub fn lookup<'a>(node: &'a Value, path: &str) -> Option<&'a Value> {
    let mut node = node;
    for segment in path.split('.').filter(|s| !s.is_empty()) {
        node = match node {
            Value::Mapping(map) => map_child(map, segment)?,
            Value::Sequence(items) => items.get(segment.parse::<usize>().ok()?)?,
            _ => return None,
        };
    }
    Some(node)
}

fn map_child<'a>(map: &'a Mapping, segment: &str) -> Option<&'a Value> {
    map.iter()
        .find(|(k, _)| key_text(k) == segment)
        .map(|(_, v)| v)
}

// ---------------------------------------------------------------------------
// Files and includes

/// One file on the current include chain.
struct Link {
    canonical: Option<PathBuf>,
    shown: String,
}

struct Loader {
    chain: Vec<Link>,
}

impl Loader {
    /// Parse one file's text and resolve its includes into one tree.
    fn load_text(&mut self, origin: &str, text: &str, dir: &Path) -> Result<Tree, ConfigError> {
        let mut own = parse_file(origin, text)?;
        let mut merged = Tree::default();
        for (name, at) in take_includes(&mut own, origin)? {
            merged.merge(self.load_include(&name, &at, dir)?);
        }
        merged.merge(own);
        Ok(merged)
    }

    fn load_include(&mut self, name: &str, at: &Source, dir: &Path) -> Result<Tree, ConfigError> {
        let path = dir.join(name);
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(&path)
            .map_err(|e| at.error(Some("include"), format!("cannot read `{shown}`: {e}")))?;
        let canonical = path.canonicalize().ok();
        if canonical.is_some() && self.chain.iter().any(|l| l.canonical == canonical) {
            let names: Vec<&str> = self.chain.iter().map(|l| l.shown.as_str()).collect();
            let message = format!("include cycle: {} -> {shown}", names.join(" -> "));
            return Err(at.error(Some("include"), message));
        }
        self.chain.push(Link {
            canonical,
            shown: shown.clone(),
        });
        let result = self.load_text(&shown, &text, path.parent().unwrap_or(Path::new("")));
        self.chain.pop();
        result
    }
}

/// Parse one file into a top-level map with per-key lines.
fn parse_file(origin: &str, text: &str) -> Result<Tree, ConfigError> {
    let lines = scan_lines(text);
    let mut value: Value =
        serde_yaml::from_str(text).map_err(|e| syntax_error(origin, &e, &lines))?;
    value
        .apply_merge()
        .map_err(|e| syntax_error(origin, &e, &lines))?;
    let value = match value {
        Value::Mapping(map) => map,
        Value::Null => Mapping::new(), // an empty file
        other => {
            return Err(ConfigError {
                origin: origin.to_owned(),
                line: lines.root.or(Some(1)),
                key: None,
                message: format!("the top level must be a map of keys, got {}", kind(&other)),
            })
        }
    };
    let provenance = lines
        .keys
        .into_iter()
        .map(|(key, line)| {
            let source = Source {
                origin: origin.to_owned(),
                line: Some(line),
            };
            (key, source)
        })
        .collect();
    Ok(Tree { value, provenance })
}

fn syntax_error(origin: &str, error: &serde_yaml::Error, lines: &Lines) -> ConfigError {
    let mut message = error.to_string();
    let location = error.location();
    if let Some(loc) = &location {
        // The line is already in the prefix.
        let at = format!(" at line {} column {}", loc.line(), loc.column());
        message = message.replacen(&at, "", 1);
    }
    let mut line = location.map(|l| l.line()).or(lines.stop).or(Some(1));
    let mut key = None;
    // serde_yaml places a duplicate key at its map; point at the repeat.
    if let (Some(start), Some((path, at))) = (message.find("duplicate entry"), &lines.duplicate) {
        message.drain(..start); // drop serde_yaml's own "parent: " prefix
        line = Some(*at);
        key = Some(path.clone());
    }
    ConfigError {
        origin: origin.to_owned(),
        line,
        key,
        message: format!("invalid YAML: {message}"),
    }
}

/// Remove the top-level `include` key; return each named file with the
/// source of the line that named it.
fn take_includes(tree: &mut Tree, origin: &str) -> Result<Vec<(String, Source)>, ConfigError> {
    let Some(value) = tree.value.shift_remove("include") else {
        return Ok(Vec::new());
    };
    let source_of = |key: &str| source_of(&tree.provenance, origin, key);
    let bad = |key: &str, got: &Value| {
        let message = format!(
            "must be a file name or a list of file names, got {}",
            kind(got)
        );
        source_of(key).error(Some(key), message)
    };
    let includes = match &value {
        Value::String(name) => vec![(name.clone(), source_of("include"))],
        Value::Sequence(items) => items
            .iter()
            .enumerate()
            .map(|(i, item)| {
                let key = format!("include.{i}");
                match item {
                    Value::String(name) => Ok((name.clone(), source_of(&key))),
                    other => Err(bad(&key, other)),
                }
            })
            .collect::<Result<_, _>>()?,
        other => return Err(bad("include", other)),
    };
    tree.provenance.retain(|k, _| !in_subtree(k, "include"));
    Ok(includes)
}

// ---------------------------------------------------------------------------
// Line numbers

/// Lines of one file's nodes: the root and every dotted key path.
#[derive(Debug, Default)]
struct Lines {
    root: Option<usize>,
    keys: BTreeMap<String, usize>,
    /// The first key path that repeats, at its second line.
    duplicate: Option<(String, usize)>,
    /// Where a second document starts, or where saphyr stopped on a syntax error: the line
    /// for errors serde_yaml reports without one.
    stop: Option<usize>,
}

impl Lines {
    fn note(&mut self, path: &str, line: usize) {
        if self.keys.contains_key(path) {
            self.duplicate
                .get_or_insert_with(|| (path.to_owned(), line));
        } else {
            self.keys.insert(path.to_owned(), line);
        }
    }
}

/// An open collection while walking events; `path` is `None` below a
/// complex (non-scalar) map key, which has no dotted path.
struct Frame {
    path: Option<String>,
    state: FrameState,
}

enum FrameState {
    /// In a map, expecting a key (`None`) or the value of a key.
    Map {
        key: Option<Option<String>>,
    },
    Seq {
        next: usize,
    },
}

impl Frame {
    /// Path of the next node inside this frame, recording its line; `None`
    /// for map keys themselves and untracked nodes.
    fn child(&mut self, event: &Event, line: usize, lines: &mut Lines) -> Option<String> {
        match &mut self.state {
            FrameState::Seq { next } => {
                let path = self.path.as_deref().map(|p| join(p, &next.to_string()));
                *next += 1;
                if let Some(path) = &path {
                    lines.note(path, line);
                }
                path
            }
            FrameState::Map { key: key @ None } => {
                let path = match (event, &self.path) {
                    (Event::Scalar(text, ..), Some(parent)) => Some(join(parent, text)),
                    _ => None,
                };
                if let Some(path) = &path {
                    lines.note(path, line);
                }
                *key = Some(path);
                None
            }
            FrameState::Map { key } => key.take().flatten(),
        }
    }
}

/// Walk the first document's events and note the line of every key and list
/// item. Syntax errors were already reported by serde_yaml, so stop at one.
fn scan_lines(text: &str) -> Lines {
    let mut lines = Lines::default();
    let mut stack: Vec<Frame> = Vec::new();
    for event in Parser::new_from_str(text) {
        let (event, span) = match event {
            Ok(event) => event,
            Err(e) => {
                lines.stop = Some(e.marker().line());
                break;
            }
        };
        let line = span.start.line();
        match &event {
            Event::Scalar(..)
            | Event::Alias(_)
            | Event::MappingStart(..)
            | Event::SequenceStart(..) => {
                let path = match stack.last_mut() {
                    Some(frame) => frame.child(&event, line, &mut lines),
                    None if lines.root.is_some() => {
                        lines.stop = Some(line); // a second document
                        break;
                    }
                    None => {
                        lines.root = Some(line);
                        Some(String::new())
                    }
                };
                let state = match event {
                    Event::MappingStart(..) => FrameState::Map { key: None },
                    Event::SequenceStart(..) => FrameState::Seq { next: 0 },
                    _ => continue,
                };
                stack.push(Frame { path, state });
            }
            Event::MappingEnd | Event::SequenceEnd => {
                stack.pop();
            }
            _ => {}
        }
    }
    lines
}

// ---------------------------------------------------------------------------
// --set overrides

/// Apply one `--set a.b.c=VALUE`: VALUE is YAML; missing maps are created.
fn apply_set(tree: &mut Tree, arg: &str) -> Result<(), ConfigError> {
    let source = Source {
        origin: format!("--set {arg}"),
        line: None,
    };
    let Some((key, raw)) = arg.split_once('=') else {
        return Err(source.error(None, "expected KEY=VALUE, e.g. trainer.lr=0.001"));
    };
    let key = key.trim();
    if key.split('.').any(str::is_empty) {
        return Err(source.error(Some(key), "empty key segment"));
    }
    let value: Value = serde_yaml::from_str(raw)
        .map_err(|e| source.error(Some(key), format!("VALUE is not valid YAML: {e}")))?;

    let mut root = Value::Mapping(std::mem::take(&mut tree.value));
    let result = assign(&mut root, key, value, &mut |path| {
        tree.provenance.insert(path.to_owned(), source.clone());
    });
    let Value::Mapping(map) = root else {
        unreachable!("the root stays a map")
    };
    tree.value = map;
    result.map_err(|message| source.error(Some(key), message))?;

    tree.provenance.retain(|k, _| !in_subtree(k, key));
    tree.provenance.insert(key.to_owned(), source);
    Ok(())
}

/// Set `root[key] = value`, creating missing maps (reported to `created`).
fn assign(
    root: &mut Value,
    key: &str,
    value: Value,
    created: &mut dyn FnMut(&str),
) -> Result<(), String> {
    let mut node = root;
    let mut path = String::new();
    for segment in key.split('.') {
        let (child, is_new) = slot(node, segment).map_err(|what| {
            let shown = if path.is_empty() {
                "the top level"
            } else {
                &path
            };
            format!("cannot set: `{shown}` is {what}, not a map")
        })?;
        path = join(&path, segment);
        if is_new {
            created(&path);
        }
        node = child;
    }
    *node = value;
    Ok(())
}

/// The child `segment` of `node`, inserting `null` into a map (or a null
/// node, which becomes a map); lists are indexed by existing positions.
fn slot<'a>(node: &'a mut Value, segment: &str) -> Result<(&'a mut Value, bool), String> {
    if node.is_null() {
        *node = Value::Mapping(Mapping::new());
    }
    match node {
        Value::Mapping(map) => {
            let key = Value::String(segment.to_owned());
            let is_new = !map.contains_key(&key);
            Ok((map.entry(key).or_insert(Value::Null), is_new))
        }
        Value::Sequence(items) => {
            let len = items.len();
            match segment.parse::<usize>() {
                Ok(i) if i < len => Ok((&mut items[i], false)),
                _ => Err(format!("a list of {len} items (no item `{segment}`)")),
            }
        }
        other => Err(kind(other).to_owned()),
    }
}

// ---------------------------------------------------------------------------
// Typed deserialisation

/// Deserialise a config section strictly; an error names the key below the section that
/// caused it (`nav.resolution` for an env section).
pub fn from_section<T: DeserializeOwned>(section: &Value) -> Result<T, Invalid> {
    serde_path_to_error::deserialize(section).map_err(|e| {
        let parent = hwmrl_envs::check::tagged::dotted(e.path());
        let (key, message) = describe(section, parent, e.into_inner().to_string());
        Invalid::new(key, message)
    })
}

/// Turn serde's message at `parent` into the full key it is about.
fn describe(root: &Value, mut parent: String, mut message: String) -> (String, String) {
    // Inside a tagged section the error comes as "at `path`: message" (`check::tagged`).
    while let Some((path, rest)) = quoted_after(&message, "at ") {
        let Some(rest) = rest.strip_prefix(": ") else {
            break;
        };
        (parent, message) = (join(&parent, path), rest.to_owned());
    }
    if let Some((field, rest)) = quoted_after(&message, "unknown field ") {
        // The path usually ends at the unknown key already.
        let at_key = parent == field || parent.ends_with(&format!(".{field}"));
        let key = if at_key {
            parent
        } else {
            find_key(root, &parent, field)
        };
        return (key, format!("unknown key{rest}"));
    }
    if let Some((field, _)) = quoted_after(&message, "missing field ") {
        return (join(&parent, field), "missing required key".to_owned());
    }
    if let Some((variant, _)) = quoted_after(&message, "unknown variant ") {
        if let Some(tag) = tag_key(root, &parent, variant) {
            return (join(&parent, &tag), message);
        }
    }
    (parent, message)
}

/// For "prefix`name`rest", the name and rest.
fn quoted_after<'a>(message: &'a str, prefix: &str) -> Option<(&'a str, &'a str)> {
    message
        .strip_prefix(prefix)?
        .strip_prefix('`')?
        .split_once('`')
}

/// The path of unknown key `field` reported at `parent`. serde loses the
/// path inside internally tagged enums (it buffers them), so when `field`
/// is not a direct child, look for a unique key of that name below.
fn find_key(root: &Value, parent: &str, field: &str) -> String {
    let direct = join(parent, field);
    if lookup(root, &direct).is_some() {
        return direct;
    }
    let mut found = Vec::new();
    if let Some(node) = lookup(root, parent) {
        entries_where(node, parent, &|key, _| key == field, &mut found);
    }
    match found.as_slice() {
        [only] => only.clone(),
        _ => direct,
    }
}

/// The entries of a map or list as (path segment, value); none for a scalar.
pub fn children(node: &Value) -> Vec<(String, &Value)> {
    match node {
        Value::Mapping(map) => map.iter().map(|(k, v)| (key_text(k), v)).collect(),
        Value::Sequence(items) => items
            .iter()
            .enumerate()
            .map(|(i, v)| (i.to_string(), v))
            .collect(),
        _ => Vec::new(),
    }
}

/// The paths below `node` (prefixed by `path`) of every map entry for which `hit(key, value)`
/// holds.
fn entries_where(
    node: &Value,
    path: &str,
    hit: &dyn Fn(&str, &Value) -> bool,
    found: &mut Vec<String>,
) {
    for (segment, child) in children(node) {
        let child_path = join(path, &segment);
        if node.is_mapping() && hit(&segment, child) {
            found.push(child_path.clone());
        }
        entries_where(child, &child_path, hit, found);
    }
}

/// For an unknown variant reported at `parent`, the key holding it: the unique child whose
/// value is the variant name, else the unique such key further below (serde loses the path
/// inside internally tagged enums, as for unknown keys).
fn tag_key(root: &Value, parent: &str, variant: &str) -> Option<String> {
    let node = lookup(root, parent)?;
    let Value::Mapping(map) = node else {
        return None;
    };
    let mut tags = map.iter().filter(|(_, v)| v.as_str() == Some(variant));
    if let (Some((k, _)), None) = (tags.next(), tags.next()) {
        return Some(key_text(k));
    }
    let mut found = Vec::new();
    let holds = |_: &str, v: &Value| v.as_str() == Some(variant);
    entries_where(node, "", &holds, &mut found);
    match found.as_slice() {
        [only] => Some(only.clone()),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    // A small stand-in for the real experiment schema.
    #[derive(Debug, Default, Deserialize, Serialize, PartialEq)]
    #[serde(deny_unknown_fields, default)]
    struct Exp {
        seed: u64,
        env: Env,
        agent: Agent,
        trainer: Trainer,
        curriculum: Curriculum,
        logging: Option<Logging>,
    }

    #[derive(Debug, Default, Deserialize, Serialize, PartialEq)]
    #[serde(deny_unknown_fields, default)]
    struct Env {
        size: u32,
        obstacles: u32,
        speeds: Vec<f64>,
    }

    #[derive(Debug, Deserialize, Serialize, PartialEq)]
    #[serde(tag = "name", rename_all = "snake_case", deny_unknown_fields)]
    enum Agent {
        Mlp {
            hidden: Vec<usize>,
        },
        Cnn {
            channels: Vec<usize>,
            encoder: Encoder,
        },
    }

    impl Default for Agent {
        fn default() -> Self {
            Agent::Mlp {
                hidden: vec![64, 64],
            }
        }
    }

    #[derive(Debug, Default, Deserialize, Serialize, PartialEq)]
    #[serde(deny_unknown_fields, default)]
    struct Encoder {
        depth: u32,
    }

    #[derive(Debug, Deserialize, Serialize, PartialEq)]
    #[serde(deny_unknown_fields, default)]
    struct Trainer {
        lr: f64,
        clip_range: f64,
        total_steps: u64,
        batch: Option<usize>,
        tag: String,
    }

    impl Default for Trainer {
        fn default() -> Self {
            Trainer {
                lr: 3e-4,
                clip_range: 0.2,
                total_steps: 1000,
                batch: None,
                tag: String::new(),
            }
        }
    }

    #[derive(Debug, Default, Deserialize, Serialize, PartialEq)]
    #[serde(deny_unknown_fields, default)]
    struct Curriculum {
        stages: Vec<Stage>,
    }

    #[derive(Debug, Deserialize, Serialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Stage {
        name: String,
        env: Option<Env>,
        until: Until,
    }

    #[derive(Debug, Deserialize, Serialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Until {
        env_steps: u64,
    }

    #[derive(Debug, Deserialize, Serialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Logging {
        dir: String,
        every: u64,
    }

    impl Validate for Exp {
        fn validate(&self) -> Result<(), Invalid> {
            let clip = self.trainer.clip_range;
            if clip <= 0.0 {
                return Err(Invalid::new(
                    "trainer.clip_range",
                    format!("must be > 0, got {clip}"),
                ));
            }
            for (i, stage) in self.curriculum.stages.iter().enumerate() {
                if stage.until.env_steps == 0 {
                    let key = format!("curriculum.stages.{i}.until.env_steps");
                    return Err(Invalid::new(key, "must be > 0"));
                }
            }
            Ok(())
        }
    }

    /// A temp dir with files written from line lists (line N = index N-1).
    struct Files(tempfile::TempDir);

    impl Files {
        fn new(files: &[(&str, &[&str])]) -> Self {
            let dir = tempfile::tempdir().unwrap();
            for (name, lines) in files {
                let path = dir.path().join(name);
                std::fs::create_dir_all(path.parent().unwrap()).unwrap();
                std::fs::write(path, lines.join("\n") + "\n").unwrap();
            }
            Files(dir)
        }

        fn path(&self, name: &str) -> PathBuf {
            self.0.path().join(name)
        }

        /// How the loader shows `name`.
        fn shown(&self, name: &str) -> String {
            self.path(name).display().to_string()
        }

        fn load(&self, name: &str, sets: &[&str]) -> Result<Loaded<Exp>, ConfigError> {
            let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
            load(&self.path(name), &sets)
        }

        fn error(&self, name: &str, sets: &[&str]) -> String {
            self.load(name, sets).unwrap_err().to_string()
        }
    }

    fn one(name: &str, lines: &[&str]) -> Files {
        Files::new(&[(name, lines)])
    }

    #[test]
    fn includes_merge_in_order_then_own_keys() {
        let files = Files::new(&[
            (
                "exp.yaml",
                &["include: [base.yaml, over.yaml]", "trainer:", "  lr: 0.2"],
            ),
            (
                "base.yaml",
                &[
                    "env: {size: 5, obstacles: 3}",
                    "trainer: {lr: 0.1, total_steps: 10}",
                ],
            ),
            ("over.yaml", &["env:", "  size: 7"]),
        ]);
        let loaded = files.load("exp.yaml", &[]).unwrap();
        assert_eq!(loaded.config.env.size, 7);
        assert_eq!(loaded.config.env.obstacles, 3);
        assert_eq!(loaded.config.trainer.lr, 0.2);
        assert_eq!(loaded.config.trainer.total_steps, 10);
        assert!(loaded.resolved.get("include").is_none());
        assert!(
            loaded.resolved["trainer"].get("clip_range").is_none(),
            "defaults are not in `resolved`"
        );
    }

    #[test]
    fn single_string_include_and_nested_include_relative_to_includer() {
        let files = Files::new(&[
            ("exp.yaml", &["include: parts/env.yaml", "seed: 3"]),
            (
                "parts/env.yaml",
                &["include: [deeper/size.yaml]", "env: {obstacles: 2}"],
            ),
            ("parts/deeper/size.yaml", &["env: {size: 9, obstacles: 1}"]),
        ]);
        let config = files.load("exp.yaml", &[]).unwrap().config;
        assert_eq!(
            (config.seed, config.env.size, config.env.obstacles),
            (3, 9, 2)
        );
    }

    #[test]
    fn lists_are_replaced_not_merged() {
        let files = Files::new(&[
            ("exp.yaml", &["include: base.yaml", "env: {speeds: [4]}"]),
            ("base.yaml", &["env: {speeds: [1, 2, 3], size: 2}"]),
        ]);
        let config = files.load("exp.yaml", &[]).unwrap().config;
        assert_eq!(config.env.speeds, vec![4.0]);
        assert_eq!(config.env.size, 2);
    }

    #[test]
    fn a_later_null_replaces_a_map() {
        let files = Files::new(&[
            ("exp.yaml", &["include: [a.yaml, b.yaml]"]),
            ("a.yaml", &["logging: {dir: x, every: 1}"]),
            ("b.yaml", &["logging: null"]),
        ]);
        assert_eq!(files.load("exp.yaml", &[]).unwrap().config.logging, None);
    }

    #[test]
    fn sets_parse_values_as_yaml_and_apply_in_order() {
        let files = one(
            "exp.yaml",
            &[
                "trainer: {lr: 0.1}",
                "agent: {name: mlp}",
                "curriculum:",
                "  stages:",
                "    - {name: a, until: {env_steps: 5}}",
            ],
        );
        let sets = [
            "seed=20000",
            "trainer.lr=0.5",
            "trainer.lr=0.25",
            "agent.hidden=[32, 16]",
            "trainer.tag=foo",
            "trainer.batch=128",
            "curriculum.stages.0.until.env_steps=7",
            "logging.dir=runs",
            "logging.every=10",
        ];
        let config = files.load("exp.yaml", &sets).unwrap().config;
        assert_eq!(config.seed, 20000);
        assert_eq!(config.trainer.lr, 0.25);
        assert_eq!(
            config.agent,
            Agent::Mlp {
                hidden: vec![32, 16]
            }
        );
        assert_eq!(config.trainer.tag, "foo");
        assert_eq!(config.trainer.batch, Some(128));
        assert_eq!(config.curriculum.stages[0].until.env_steps, 7);
        let logging = config.logging.unwrap();
        assert_eq!((logging.dir.as_str(), logging.every), ("runs", 10));
    }

    #[test]
    fn tagged_enums_and_lists_of_structs_deserialize() {
        let files = one(
            "exp.yaml",
            &[
                "agent: {name: cnn, channels: [8], encoder: {depth: 2}}",
                "curriculum:",
                "  stages:",
                "    - name: static",
                "      env: {size: 4}",
                "      until: {env_steps: 100000}",
            ],
        );
        let config = files.load("exp.yaml", &[]).unwrap().config;
        assert!(matches!(config.agent, Agent::Cnn { ref channels, .. } if channels == &[8]));
        assert_eq!(config.curriculum.stages[0].env.as_ref().unwrap().size, 4);
    }

    #[test]
    fn unknown_key_in_an_included_file_names_that_file_and_line() {
        let files = Files::new(&[
            ("exp.yaml", &["include: base.yaml", "seed: 1"]),
            (
                "base.yaml",
                &[
                    "# base",
                    "",
                    "seed: 0",
                    "env:",
                    "  size: 5",
                    "  # obstacles next",
                    "  foo: 1",
                ],
            ),
        ]);
        let error = files.load("exp.yaml", &[]).unwrap_err();
        assert_eq!(error.origin, files.shown("base.yaml"));
        assert_eq!(error.line, Some(7));
        assert_eq!(error.key.as_deref(), Some("env.foo"));
        assert!(
            error
                .message
                .starts_with("unknown key, expected one of `size`"),
            "{error}"
        );
    }

    #[test]
    fn wrong_type_names_file_line_and_key() {
        let files = one("exp.yaml", &["seed: 1", "trainer:", "  total_steps: lots"]);
        let error = files.error("exp.yaml", &[]);
        let want = format!(
            "{}:3: trainer.total_steps: invalid type",
            files.shown("exp.yaml")
        );
        assert!(error.starts_with(&want), "{error}");
    }

    #[test]
    fn out_of_range_value_is_reported_at_the_file_that_last_set_it() {
        let files = Files::new(&[
            (
                "exp.yaml",
                &[
                    "include: base.yaml",
                    "seed: 2",
                    "trainer:",
                    "  lr: 0.1",
                    "  clip_range: -0.2",
                ],
            ),
            ("base.yaml", &["trainer: {clip_range: 0.3}"]),
        ]);
        let want = format!(
            "{}:5: trainer.clip_range: must be > 0, got -0.2",
            files.shown("exp.yaml")
        );
        assert_eq!(files.error("exp.yaml", &[]), want);
    }

    #[test]
    fn errors_in_list_items_use_index_paths_and_item_lines() {
        let files = one(
            "exp.yaml",
            &[
                "curriculum:",
                "  stages:",
                "    - {name: a, until: {env_steps: 5}}",
                "    - name: b",
                "      until:",
                "        env_steps: 0",
            ],
        );
        let want = format!(
            "{}:6: curriculum.stages.1.until.env_steps: must be > 0",
            files.shown("exp.yaml")
        );
        assert_eq!(files.error("exp.yaml", &[]), want);
    }

    #[test]
    fn missing_required_key_uses_nearest_ancestor_line() {
        let files = one("exp.yaml", &["seed: 1", "logging:", "  dir: runs"]);
        let want = format!(
            "{}:2: logging.every: missing required key",
            files.shown("exp.yaml")
        );
        assert_eq!(files.error("exp.yaml", &[]), want);
    }

    #[test]
    fn errors_inside_tagged_enums_find_the_key() {
        let files = one(
            "exp.yaml",
            &[
                "agent:",
                "  name: cnn",
                "  channels: [4]",
                "  encoder:",
                "    depth: 1",
                "    wide: true",
            ],
        );
        let error = files.load("exp.yaml", &[]).unwrap_err();
        assert_eq!(
            (error.line, error.key.as_deref()),
            (Some(6), Some("agent.encoder.wide")),
            "{error}"
        );

        let files = one("exp.yaml", &["seed: 1", "agent:", "  name: rnn"]);
        let error = files.load("exp.yaml", &[]).unwrap_err();
        assert_eq!(
            (error.line, error.key.as_deref()),
            (Some(3), Some("agent.name")),
            "{error}"
        );
        assert!(
            error.message.starts_with("unknown variant `rnn`"),
            "{error}"
        );
    }

    #[test]
    fn missing_include_names_the_include_line() {
        let files = one(
            "exp.yaml",
            &["seed: 1", "include:", "  - ok.yaml", "  - nope.yaml"],
        );
        std::fs::write(files.path("ok.yaml"), "seed: 2\n").unwrap();
        let error = files.error("exp.yaml", &[]);
        let want = format!(
            "{}:4: include: cannot read `{}`",
            files.shown("exp.yaml"),
            files.shown("nope.yaml")
        );
        assert!(error.starts_with(&want), "{error}");
    }

    #[test]
    fn include_cycle_names_the_chain() {
        let files = Files::new(&[
            ("exp.yaml", &["include: a.yaml"]),
            ("a.yaml", &["seed: 1", "include: b.yaml"]),
            ("b.yaml", &["include: [a.yaml]"]),
        ]);
        let (exp, a, b) = (
            files.shown("exp.yaml"),
            files.shown("a.yaml"),
            files.shown("b.yaml"),
        );
        let want = format!("{b}:1: include: include cycle: {exp} -> {a} -> {b} -> {a}");
        assert_eq!(files.error("exp.yaml", &[]), want);
    }

    #[test]
    fn a_file_including_itself_and_a_diamond() {
        let files = one("exp.yaml", &["seed: 1", "include: [exp.yaml]"]);
        let exp = files.shown("exp.yaml");
        let want = format!("{exp}:2: include: include cycle: {exp} -> {exp}");
        assert_eq!(files.error("exp.yaml", &[]), want);

        // Two paths to one file are not a cycle.
        let files = Files::new(&[
            ("exp.yaml", &["include: [a.yaml, b.yaml]"]),
            ("a.yaml", &["include: common.yaml"]),
            ("b.yaml", &["include: common.yaml", "seed: 2"]),
            ("common.yaml", &["seed: 1", "env: {size: 6}"]),
        ]);
        let config = files.load("exp.yaml", &[]).unwrap().config;
        assert_eq!((config.seed, config.env.size), (2, 6));
    }

    #[test]
    fn yaml_anchors_and_merge_keys_resolve() {
        let files = one(
            "exp.yaml",
            &[
                "base: &env {size: 2, obstacles: 1}",
                "env:",
                "  <<: *env",
                "  size: 3",
            ],
        );
        let error = files.load("exp.yaml", &[]).unwrap_err();
        assert_eq!(
            (error.line, error.key.as_deref()),
            (Some(1), Some("base")),
            "{error}"
        );
        let files = one(
            "exp.yaml",
            &["env:", "  <<: {size: 2, obstacles: 1}", "  size: 3"],
        );
        let env = files.load("exp.yaml", &[]).unwrap().config.env;
        assert_eq!((env.size, env.obstacles), (3, 1));
    }

    #[test]
    fn include_of_the_wrong_type_is_an_error() {
        let files = one("exp.yaml", &["seed: 1", "include: [a.yaml, 3]"]);
        let error = files.error("exp.yaml", &[]);
        let want = format!(
            "{}:2: include.1: must be a file name",
            files.shown("exp.yaml")
        );
        assert!(error.starts_with(&want), "{error}");
    }

    #[test]
    fn syntax_error_names_file_and_line() {
        let files = Files::new(&[
            ("exp.yaml", &["include: bad.yaml"]),
            (
                "bad.yaml",
                &["seed: 1", "env:", "  size: [1, 2", "trainer: {}"],
            ),
        ]);
        let error = files.load("exp.yaml", &[]).unwrap_err();
        assert_eq!(error.origin, files.shown("bad.yaml"));
        assert!(error.line.is_some_and(|l| (3..=4).contains(&l)), "{error}");
        assert!(error.message.starts_with("invalid YAML: "), "{error}");
    }

    #[test]
    fn duplicate_keys_are_syntax_errors() {
        let files = one("exp.yaml", &["seed: 1", "env:", "  size: 1", "  size: 2"]);
        let want = format!(
            "{}:4: env.size: invalid YAML: duplicate entry with key \"size\"",
            files.shown("exp.yaml")
        );
        assert_eq!(files.error("exp.yaml", &[]), want);
    }

    #[test]
    fn non_map_top_level_is_an_error() {
        let files = one("exp.yaml", &["# a list", "- 1", "- 2"]);
        let want = format!(
            "{}:2: the top level must be a map of keys, got a list",
            files.shown("exp.yaml")
        );
        assert_eq!(files.error("exp.yaml", &[]), want);
    }

    #[test]
    fn set_without_equals_is_an_error() {
        let files = one("exp.yaml", &["seed: 1"]);
        assert_eq!(
            files.error("exp.yaml", &["trainer.lr"]),
            "--set trainer.lr: expected KEY=VALUE, e.g. trainer.lr=0.001"
        );
    }

    #[test]
    fn set_of_an_unknown_key_quotes_the_argument() {
        let files = one("exp.yaml", &["seed: 1"]);
        let error = files.error("exp.yaml", &["trainer.lr=0.1", "trainer.foo=1"]);
        assert!(
            error.starts_with("--set trainer.foo=1: trainer.foo: unknown key"),
            "{error}"
        );
        let error = files.error("exp.yaml", &["trainer.foo.bar=1"]);
        assert!(
            error.starts_with("--set trainer.foo.bar=1: trainer.foo: unknown key"),
            "{error}"
        );
    }

    #[test]
    fn set_of_a_wrong_type_is_reported_at_the_set() {
        let files = one("exp.yaml", &["trainer: {lr: 0.1}"]);
        let error = files.error("exp.yaml", &["trainer.lr=fast"]);
        assert!(
            error.starts_with("--set trainer.lr=fast: trainer.lr: invalid type"),
            "{error}"
        );
    }

    #[test]
    fn set_through_a_non_map_is_an_error() {
        let files = one(
            "exp.yaml",
            &["trainer: {lr: 0.1}", "curriculum: {stages: []}"],
        );
        assert_eq!(
            files.error("exp.yaml", &["trainer.lr.x=1"]),
            "--set trainer.lr.x=1: trainer.lr.x: cannot set: `trainer.lr` is a number, not a map"
        );
        assert_eq!(
            files.error("exp.yaml", &["curriculum.stages.0.name=a"]),
            "--set curriculum.stages.0.name=a: curriculum.stages.0.name: \
             cannot set: `curriculum.stages` is a list of 0 items (no item `0`), not a map"
        );
        assert_eq!(
            files.error("exp.yaml", &["a..b=1"]),
            "--set a..b=1: a..b: empty key segment"
        );
    }

    #[test]
    fn set_replaces_the_provenance_of_the_subtree() {
        let files = one("exp.yaml", &["trainer:", "  clip_range: 0.1"]);
        let error = files.error("exp.yaml", &["trainer={clip_range: -1}"]);
        assert_eq!(
            error,
            "--set trainer={clip_range: -1}: trainer.clip_range: must be > 0, got -1"
        );
    }

    #[test]
    fn load_str_uses_the_given_origin_and_base_dir() {
        let files = one("base.yaml", &["env: {size: 3}"]);
        let text = "include: base.yaml\nseed: 4\ntrainer: {clip_range: 0}\n";
        let error = load_str::<Exp>("<cli>", text, files.0.path(), &[]).unwrap_err();
        assert_eq!(
            error.to_string(),
            "<cli>:3: trainer.clip_range: must be > 0, got 0"
        );
        let ok = load_str::<Exp>("<cli>", "include: base.yaml\n", files.0.path(), &[]).unwrap();
        assert_eq!(ok.config.env.size, 3);
    }

    #[test]
    fn missing_top_file_and_empty_file() {
        let files = one("empty.yaml", &[""]);
        assert_eq!(
            files.load("empty.yaml", &[]).unwrap().config,
            Exp::default()
        );
        let error = files.load("absent.yaml", &[]).unwrap_err();
        assert_eq!(
            (error.origin, error.line, error.key),
            (files.shown("absent.yaml"), None, None)
        );
    }

    #[test]
    fn display_omits_absent_parts() {
        let error = |line, key: Option<&str>| ConfigError {
            origin: "x.yaml".into(),
            line,
            key: key.map(Into::into),
            message: "bad".into(),
        };
        assert_eq!(
            error(Some(3), Some("a.b")).to_string(),
            "x.yaml:3: a.b: bad"
        );
        assert_eq!(error(None, Some("a.b")).to_string(), "x.yaml: a.b: bad");
        assert_eq!(error(None, None).to_string(), "x.yaml: bad");
    }

    #[test]
    fn to_yaml_round_trips() {
        let files = one("exp.yaml", &["seed: 5", "agent: {name: mlp, hidden: [8]}"]);
        let config = files.load("exp.yaml", &[]).unwrap().config;
        let text = to_yaml(&config);
        let again = load_str::<Exp>("again", &text, Path::new("."), &[])
            .unwrap()
            .config;
        assert_eq!(again, config);
    }

    #[test]
    fn line_scan_tracks_keys_and_list_items() {
        let lines = scan_lines("a:\n  b: 1\n  c:\n    - x\n    - {d: 2}\n? [complex]\n: 3\ne: 4\n");
        let keys: Vec<(&str, usize)> = lines.keys.iter().map(|(k, l)| (k.as_str(), *l)).collect();
        let want = [
            ("a", 1),
            ("a.b", 2),
            ("a.c", 3),
            ("a.c.0", 4),
            ("a.c.1", 5),
            ("a.c.1.d", 5),
            ("e", 8),
        ];
        assert_eq!(keys, want);
    }
}
