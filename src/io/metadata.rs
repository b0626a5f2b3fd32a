//! The optional `ripe.*` key-value metadata of a trajectory log.

use std::collections::HashMap;
use std::path::Path;

use crate::domains::env::EnvInfo;
use crate::error::{Error, Location, Result};

/// Key of the discount factor γ.
pub const GAMMA: &str = "ripe.gamma";
/// Key of the horizon L.
pub const HORIZON: &str = "ripe.horizon";
/// Key of the exact v(π_e), when the generator knows it.
pub const TRUE_VALUE: &str = "ripe.true_value";
/// Key of the domain name.
pub const DOMAIN: &str = "ripe.domain";

/// γ, L = `horizon` and the domain's name of `info`, as a log's metadata entries.
pub fn domain_entries(info: &EnvInfo, horizon: usize) -> [(String, String); 3] {
    [
        (GAMMA.to_string(), info.gamma.to_string()),
        (HORIZON.to_string(), horizon.to_string()),
        (DOMAIN.to_string(), info.name.clone()),
    ]
}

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

    /// The metadata of several files. γ, L and the domain must agree wherever they are
    /// present; any other key whose files disagree (a seed, an episode count, a Monte Carlo
    /// truth) describes no file of the combination and is left out.
    ///
    /// # Errors
    /// A data error naming both files when γ, L or the domain differ.
    pub fn combine(files: &[(&Path, &LogMetadata)]) -> Result<LogMetadata> {
        let Some((first_path, first)) = files.first() else {
            return Ok(LogMetadata::default());
        };
        let mut out = (*first).clone();
        let mut dropped: Vec<String> = Vec::new();
        for (path, meta) in &files[1..] {
            for (key, value) in &meta.all {
                if dropped.contains(key) {
                    continue;
                }
                match out.all.iter().position(|(k, _)| k == key) {
                    Some(i) if out.all[i].1 != *value => {
                        if [GAMMA, HORIZON, DOMAIN].contains(&key.as_str()) {
                            return Err(Error::data(
                                Location::file(*path),
                                format!(
                                    "metadata {key} = {value} differs from {} in {}: the files do not come from one process",
                                    out.all[i].1,
                                    first_path.display()
                                ),
                            ));
                        }
                        out.all.remove(i);
                        dropped.push(key.clone());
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
        if dropped.iter().any(|k| k == TRUE_VALUE) {
            out.true_value = None;
        }
        out.all.sort();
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

    #[test]
    fn combining_keeps_agreeing_keys_and_drops_the_rest() {
        let a = LogMetadata::from_pairs(
            &pairs(&[(GAMMA, "1"), (TRUE_VALUE, "2.5"), ("ripe.seed", "1")]),
            Path::new("a"),
        )
        .unwrap();
        let b = LogMetadata::from_pairs(
            &pairs(&[(GAMMA, "1"), (TRUE_VALUE, "2.25"), ("ripe.seed", "2")]),
            Path::new("b"),
        )
        .unwrap();
        let c = LogMetadata::from_pairs(&pairs(&[("ripe.seed", "1")]), Path::new("c")).unwrap();
        let m = LogMetadata::combine(&[
            (Path::new("a"), &a),
            (Path::new("b"), &b),
            (Path::new("c"), &c),
        ])
        .unwrap();
        assert_eq!(m.gamma, Some(1.0));
        assert_eq!(m.true_value, None);
        assert_eq!(m.all, vec![(GAMMA.to_string(), "1".to_string())]);
        let d = LogMetadata::from_pairs(&pairs(&[(GAMMA, "0.9")]), Path::new("d")).unwrap();
        let err = LogMetadata::combine(&[(Path::new("a"), &a), (Path::new("d"), &d)]).unwrap_err();
        assert!(
            err.to_string().contains("ripe.gamma = 0.9 differs from 1"),
            "{err}"
        );
    }
}
