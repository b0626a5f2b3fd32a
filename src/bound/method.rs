//! The names of the bound methods: `FAMILY:EST`, e.g. `bootstrap:pdis`, `bca:wis`,
//! `hoeffding:is`; a concentration family alone means its IS form (`student-t` =
//! `student-t:is`).

use std::fmt;
use std::str::FromStr;

use crate::error::{Error, Result};
use crate::estimators::EstimatorKind;

/// How a bound is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Family {
    /// The percentile bootstrap (Algorithm 6).
    Bootstrap,
    /// The bias-corrected and accelerated bootstrap (Efron 1987).
    Bca,
    /// Student's t on the per-episode terms.
    StudentT,
    /// Hoeffding's inequality on the per-episode terms.
    Hoeffding,
    /// The empirical Bernstein bound of Maurer & Pontil (2009).
    Bernstein,
}

impl Family {
    const ALL: [Family; 5] = [
        Family::Bootstrap,
        Family::Bca,
        Family::StudentT,
        Family::Hoeffding,
        Family::Bernstein,
    ];

    /// The name before the colon.
    pub fn name(self) -> &'static str {
        match self {
            Family::Bootstrap => "bootstrap",
            Family::Bca => "bca",
            Family::StudentT => "student-t",
            Family::Hoeffding => "hoeffding",
            Family::Bernstein => "bernstein",
        }
    }

    /// True for the bootstrap families.
    pub fn resamples(self) -> bool {
        matches!(self, Family::Bootstrap | Family::Bca)
    }

    /// True for the bounds that need the range of the terms.
    pub fn needs_range(self) -> bool {
        matches!(self, Family::Hoeffding | Family::Bernstein)
    }

    /// The estimators it works with.
    fn estimators(self) -> &'static [EstimatorKind] {
        use EstimatorKind::*;
        if self.resamples() {
            &[Is, Wis, Pdis, Pdwis, Dr, Wdr, Mb]
        } else {
            &[Is, Pdis, Dr]
        }
    }
}

/// A bound method: a family and the estimator it bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Method {
    /// How.
    pub family: Family,
    /// Which estimator's resamples, or whose per-episode terms.
    pub estimator: EstimatorKind,
}

impl Method {
    /// Parses a comma-separated list such as `bootstrap:pdis,bca:is`.
    ///
    /// # Errors
    /// A usage error for an unknown name or an empty list.
    pub fn parse_list(list: &str) -> Result<Vec<Method>> {
        crate::estimators::parse_comma_list(list, "--methods")
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.family.name(), self.estimator)
    }
}

impl FromStr for Method {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        let lower = s.trim().to_ascii_lowercase().replace('_', "-");
        // The names of Algorithms 7 and 8.
        let lower = match lower.as_str() {
            "mb-bootstrap" => "bootstrap:mb".to_string(),
            "wdr-bootstrap" => "bootstrap:wdr".to_string(),
            _ => lower,
        };
        let (family, est) = match lower.split_once(':') {
            Some((f, e)) => (f.to_string(), Some(e.to_string())),
            None => (lower.clone(), None),
        };
        let family = match family.as_str() {
            "t" | "student" => "student-t",
            other => other,
        };
        let Some(family) = Family::ALL.into_iter().find(|f| f.name() == family) else {
            let names: Vec<_> = Family::ALL.iter().map(|f| f.name()).collect();
            return Err(Error::usage(format!(
                "unknown bound method {s:?}: expected FAMILY:EST with FAMILY one of {}",
                names.join(", ")
            )));
        };
        let estimator = match (est, family.resamples()) {
            (Some(e), _) => e.parse::<EstimatorKind>()?,
            (None, false) => EstimatorKind::Is,
            (None, true) => {
                return Err(Error::usage(format!(
                    "{s:?}: name the estimator to resample, e.g. {}:pdis",
                    family.name()
                )));
            }
        };
        if !family.estimators().contains(&estimator) {
            let names: Vec<_> = family.estimators().iter().map(|k| k.name()).collect();
            return Err(Error::usage(format!(
                "{s:?}: {} works with {}, not {estimator}",
                family.name(),
                names.join(", ")
            )));
        }
        Ok(Method { family, estimator })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for name in [
            "bootstrap:pdwis",
            "bca:is",
            "student-t:dr",
            "hoeffding:pdis",
        ] {
            assert_eq!(name.parse::<Method>().unwrap().to_string(), name);
        }
        assert_eq!("t".parse::<Method>().unwrap().to_string(), "student-t:is");
        assert_eq!(
            "Bernstein".parse::<Method>().unwrap().to_string(),
            "bernstein:is"
        );
    }

    #[test]
    fn bad_names_are_usage_errors() {
        for bad in [
            "bootstrap",
            "student-t:mb",
            "hoeffding:wis",
            "jackknife:is",
            "bca:nope",
        ] {
            assert!(bad.parse::<Method>().unwrap_err().is_usage(), "{bad}");
        }
        assert!(Method::parse_list(" , ").unwrap_err().is_usage());
        // Algorithms 7 and 8 by their names.
        let mb: Method = "mb-bootstrap".parse().unwrap();
        assert_eq!(mb.to_string(), "bootstrap:mb");
        let wdr: Method = "WDR_bootstrap".parse().unwrap();
        assert_eq!(wdr.to_string(), "bootstrap:wdr");
    }
}
