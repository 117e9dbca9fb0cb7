//! Config checks shared by every crate of the workspace: an [`Invalid`] names the offending key
//! by its dotted path, and the helpers below are the range checks configs use.
//!
//! ```
//! use hwmrl_envs::check::{at_least_one, Invalid};
//! let err = at_least_one("num_envs", 0).unwrap_err();
//! assert_eq!(err.key, "num_envs");
//! assert_eq!(err.under("env").key, "env.num_envs");
//! ```

use std::fmt;

/// One out-of-range or inconsistent value.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Invalid {
    /// Dotted path of the offending key, relative to whoever checked it (`obstacles.count`).
    pub key: String,
    pub message: String,
}

impl Invalid {
    pub fn new(key: impl Into<String>, message: impl Into<String>) -> Self {
        Invalid {
            key: key.into(),
            message: message.into(),
        }
    }

    /// The same error seen from the section `prefix` (`env.nav` + `count` → `env.nav.count`).
    pub fn under(self, prefix: &str) -> Self {
        let key = if self.key.is_empty() {
            prefix.to_owned()
        } else {
            format!("{prefix}.{}", self.key)
        };
        Invalid { key, ..self }
    }
}

impl fmt::Display for Invalid {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.key, self.message)
    }
}

impl std::error::Error for Invalid {}

/// `Ok` when `ok`, else the error `message()` at `key`.
pub fn check(ok: bool, key: &str, message: impl FnOnce() -> String) -> Result<(), Invalid> {
    if ok {
        Ok(())
    } else {
        Err(Invalid::new(key, message()))
    }
}

pub fn positive(key: &str, v: f64) -> Result<(), Invalid> {
    check(v > 0.0 && v.is_finite(), key, || {
        format!("must be > 0, got {v}")
    })
}

pub fn non_negative(key: &str, v: f64) -> Result<(), Invalid> {
    check(v >= 0.0 && v.is_finite(), key, || {
        format!("must be >= 0, got {v}")
    })
}

pub fn unit(key: &str, v: f64) -> Result<(), Invalid> {
    check((0.0..=1.0).contains(&v), key, || {
        format!("must be in [0, 1], got {v}")
    })
}

pub fn at_least_one(key: &str, v: usize) -> Result<(), Invalid> {
    check(v >= 1, key, || format!("must be >= 1, got {v}"))
}

/// `lo <= v <= hi` for counts and sizes whose upper end keeps memory bounded.
pub fn within(key: &str, v: usize, lo: usize, hi: usize) -> Result<(), Invalid> {
    check((lo..=hi).contains(&v), key, || {
        format!("must be in {lo}..={hi}, got {v}")
    })
}

/// A finite `v` in the closed range `[lo, hi]`.
pub fn in_range(key: &str, v: f64, lo: f64, hi: f64) -> Result<(), Invalid> {
    check((lo..=hi).contains(&v), key, || {
        format!("must be in [{lo}, {hi}], got {v}")
    })
}

/// Deserialising internally tagged config sections (`env: {id: nav, …}`, `agent: {name: hwm,
/// …}`) without losing where an error is: serde's derive buffers such a map and reports any
/// error inside a variant at the section itself. Here the tag is read first and the rest is
/// deserialised as the variant's struct, so an error names its key below the section, as
/// `at \`nav.max_steps\`: invalid type …`, which the config loader turns into the key path.
pub mod tagged {
    use serde::de::{DeserializeOwned, Deserializer, Error};
    use serde::Deserialize;
    use serde_yaml::{Mapping, Value};

    /// The section's map without its tag, and the tag's value. A key set to null is left out
    /// (it takes its default): that is how a config that includes another unsets a key the
    /// other one set, e.g. `hwm`'s `encoder` under an agent that has none.
    pub fn split<'de, D: Deserializer<'de>>(
        deserializer: D,
        tag: &'static str,
        variants: &'static [&'static str],
    ) -> Result<(String, Value), D::Error> {
        let mut map = Mapping::deserialize(deserializer)?;
        map.retain(|_, v| !v.is_null());
        let name = match map.remove(tag) {
            Some(Value::String(name)) => name,
            Some(other) => {
                let shown = serde_yaml::to_string(&other).unwrap_or_default();
                return Err(D::Error::custom(format!(
                    "at `{tag}`: expected a string, got {}",
                    shown.trim_end()
                )));
            }
            None => return Err(D::Error::missing_field(tag)),
        };
        if !variants.contains(&name.as_str()) {
            return Err(D::Error::unknown_variant(&name, variants));
        }
        Ok((name, Value::Mapping(map)))
    }

    /// The variant's settings from the section's other keys.
    pub fn variant<E: Error, V: DeserializeOwned>(rest: Value) -> Result<V, E> {
        serde_path_to_error::deserialize(rest).map_err(|e| {
            let path = dotted(e.path());
            let inner = e.into_inner();
            if path.is_empty() {
                E::custom(inner)
            } else {
                E::custom(format!("at `{path}`: {inner}"))
            }
        })
    }

    /// A serde path as the config's dotted key (list indices are segments: `hidden.1`).
    pub fn dotted(path: &serde_path_to_error::Path) -> String {
        use serde_path_to_error::Segment;
        let mut segments = Vec::new();
        for segment in path.iter() {
            match segment {
                Segment::Seq { index } => segments.push(index.to_string()),
                Segment::Map { key } => segments.push(key.clone()),
                Segment::Enum { .. } => {}
                Segment::Unknown => break,
            }
        }
        segments.join(".")
    }
}
