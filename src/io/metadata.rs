//! The optional `ripe.*` key-value metadata of a trajectory log.

use std::collections::HashMap;
use std::path::Path;

use crate::error::{Error, Location, Result};

/// Key of the discount factor γ.
pub const GAMMA: &str = "ripe.gamma";
/// Key of the horizon L.
pub const HORIZON: &str = "ripe.horizon";
/// Key of the exact v(π_e), when the generator knows it.
pub const TRUE_VALUE: &str = "ripe.true_value";
/// Key of the domain name.
pub const DOMAIN: &str = "ripe.domain";

/// The `ripe.*` metadata of one file (absent keys are `None`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LogMetadata {
    /// γ.
    pub gamma: Option<f64>,
    /// L.
    pub horizon: Option<usize>,
    /// The exact v(π_e) of the policy the generator wrote beside the log.
    pub true_value: Option<f64>,
    /// The generating domain.
    pub domain: Option<String>,
    /// Every key-value pair of the file, `ripe.*` or not.
    pub all: Vec<(String, String)>,
}

impl LogMetadata {
    /// Reads the `ripe.*` keys from a file's key-value pairs.
    ///
    /// # Errors
    /// A data error for a `ripe.*` value that does not parse.
    pub fn from_pairs(pairs: &[(String, Option<String>)], path: &Path) -> Result<Self> {
        let map: HashMap<&str, &str> = pairs
            .iter()
            .filter_map(|(k, v)| v.as_deref().map(|v| (k.as_str(), v)))
            .collect();
        let bad = |key: &str, value: &str, expected: &str| {
            Error::data(
                Location::file(path),
                format!("metadata {key} = {value:?} is not {expected}"),
            )
        };
        let gamma = match map.get(GAMMA) {
            Some(v) => {
                let g: f64 = v.parse().map_err(|_| bad(GAMMA, v, "a number"))?;
                if !(0.0..=1.0).contains(&g) {
                    return Err(bad(GAMMA, v, "in [0, 1]"));
                }
                Some(g)
            }
            None => None,
        };
        let horizon = match map.get(HORIZON) {
            Some(v) => Some(
                v.parse::<usize>()
                    .ok()
                    .filter(|&l| l > 0)
                    .ok_or_else(|| bad(HORIZON, v, "a positive integer"))?,
            ),
            None => None,
        };
        let true_value = match map.get(TRUE_VALUE) {
            Some(v) => Some(v.parse().map_err(|_| bad(TRUE_VALUE, v, "a number"))?),
            None => None,
        };
        let mut all: Vec<(String, String)> = map
            .iter()
            .filter(|(k, _)| k.starts_with("ripe."))
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        all.sort();
        Ok(LogMetadata {
            gamma,
            horizon,
            true_value,
            domain: map.get(DOMAIN).map(|s| s.to_string()),
            all,
        })
    }

    /// The metadata of several files: each key must agree wherever it is present.
    ///
    /// # Errors
    /// A data error naming both files when a key differs.
    pub fn combine(files: &[(&Path, &LogMetadata)]) -> Result<LogMetadata> {
        let Some((first_path, first)) = files.first() else {
            return Ok(LogMetadata::default());
        };
        let mut out = (*first).clone();
        for (path, meta) in &files[1..] {
            for (key, value) in &meta.all {
                match out.all.iter().find(|(k, _)| k == key) {
                    Some((_, v)) if v != value => {
                        return Err(Error::data(
                            Location::file(*path),
                            format!(
                                "metadata {key} = {value} differs from {} in {}; pass the value as an option (e.g. --gamma) to override",
                                v,
                                first_path.display()
                            ),
                        ));
                    }
                    Some(_) => {}
                    None => out.all.push((key.clone(), value.clone())),
                }
            }
            out.gamma = out.gamma.or(meta.gamma);
            out.horizon = out.horizon.or(meta.horizon);
            out.true_value = out.true_value.or(meta.true_value);
            out.domain = out.domain.clone().or(meta.domain.clone());
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pairs(kv: &[(&str, &str)]) -> Vec<(String, Option<String>)> {
        kv.iter()
            .map(|(k, v)| (k.to_string(), Some(v.to_string())))
            .collect()
    }

    #[test]
    fn parses_keys() {
        let m = LogMetadata::from_pairs(
            &pairs(&[
                (GAMMA, "0.9"),
                (HORIZON, "100"),
                (TRUE_VALUE, "-3.5"),
                (DOMAIN, "gridworld"),
            ]),
            Path::new("a"),
        )
        .unwrap();
        assert_eq!(m.gamma, Some(0.9));
        assert_eq!(m.horizon, Some(100));
        assert_eq!(m.true_value, Some(-3.5));
        assert_eq!(m.domain.as_deref(), Some("gridworld"));
    }

    #[test]
    fn rejects_bad_values() {
        assert!(LogMetadata::from_pairs(&pairs(&[(GAMMA, "1.5")]), Path::new("a")).is_err());
        assert!(LogMetadata::from_pairs(&pairs(&[(HORIZON, "0")]), Path::new("a")).is_err());
    }

    #[test]
    fn conflicting_files_are_an_error() {
        let a = LogMetadata::from_pairs(&pairs(&[(GAMMA, "0.9")]), Path::new("a")).unwrap();
        let b = LogMetadata::from_pairs(&pairs(&[(GAMMA, "1")]), Path::new("b")).unwrap();
        let err = LogMetadata::combine(&[(Path::new("a"), &a), (Path::new("b"), &b)]).unwrap_err();
        assert!(err.to_string().contains("ripe.gamma"));
    }
}
