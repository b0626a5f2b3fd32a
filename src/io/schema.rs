//! The trajectory log's columns: canonical names, `--column NAME=SOURCE` renaming, and the
//! check of a file's Arrow schema against what a computation needs.
//!
//! The format itself is documented in `schemas/trajectory.md`.

use std::fmt;
use std::path::Path;
use std::str::FromStr;

use arrow_schema::{DataType, Schema};

use crate::error::{Error, Location, Result};

/// A canonical column of the trajectory log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Column {
    /// Trajectory id (int64, int32 accepted).
    Episode,
    /// Time step t within the episode, from 0 and contiguous (int32 or int64).
    Step,
    /// S_t: int64 state id, or a list of float64.
    State,
    /// A_t: int64 action id, or a list of float64 (a float64 scalar is a 1-D action).
    Action,
    /// R_t (float64, float32 accepted).
    Reward,
    /// π_b(A_t | S_t): a probability for discrete actions, a density for continuous ones.
    BehaviorProb,
    /// π_e(A_t | S_t), when the user computed it already.
    EvalProb,
    /// True on the step whose transition ends the episode.
    Terminal,
}

impl Column {
    /// Every column, in the order of the format's table.
    pub const ALL: [Column; 8] = [
        Column::Episode,
        Column::Step,
        Column::State,
        Column::Action,
        Column::Reward,
        Column::BehaviorProb,
        Column::EvalProb,
        Column::Terminal,
    ];

    /// The canonical name.
    pub fn name(self) -> &'static str {
        match self {
            Column::Episode => "episode",
            Column::Step => "step",
            Column::State => "state",
            Column::Action => "action",
            Column::Reward => "reward",
            Column::BehaviorProb => "behavior_prob",
            Column::EvalProb => "eval_prob",
            Column::Terminal => "terminal",
        }
    }

    fn index(self) -> usize {
        Column::ALL.iter().position(|c| *c == self).unwrap_or(0)
    }

    fn expected_types(self) -> &'static str {
        match self {
            Column::Episode => "int64 or int32",
            Column::Step => "int32 or int64",
            Column::State | Column::Action => {
                "int64 (a discrete id) or a list / fixed-size list of float64 (a vector)"
            }
            Column::Reward | Column::BehaviorProb | Column::EvalProb => "float64 or float32",
            Column::Terminal => "bool",
        }
    }
}

impl fmt::Display for Column {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Column {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        Column::ALL
            .into_iter()
            .find(|c| c.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Column::ALL.iter().map(|c| c.name()).collect();
                Error::usage(format!(
                    "unknown column name {s:?}: expected one of {}",
                    names.join(", ")
                ))
            })
    }
}

/// Maps canonical column names onto the names another tool used
/// (`--column behavior_prob=pscore`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ColumnMap {
    sources: [Option<String>; 8],
}

impl ColumnMap {
    /// The identity map: every column under its canonical name.
    pub fn new() -> Self {
        ColumnMap::default()
    }

    /// Reads `column` from the file's column `source`.
    pub fn with(mut self, column: Column, source: impl Into<String>) -> Self {
        self.sources[column.index()] = Some(source.into());
        self
    }

    /// Parses `NAME=SOURCE` pairs as given to `--column`.
    ///
    /// # Errors
    /// A usage error for a pair without `=`, an unknown canonical name, or a name given twice.
    pub fn parse<S: AsRef<str>>(pairs: &[S]) -> Result<Self> {
        let mut map = ColumnMap::new();
        for pair in pairs {
            let pair = pair.as_ref();
            let (name, source) = pair.split_once('=').ok_or_else(|| {
                Error::usage(format!(
                    "--column {pair:?}: expected NAME=SOURCE, e.g. behavior_prob=pscore"
                ))
            })?;
            let column: Column = name.trim().parse()?;
            if map.sources[column.index()].is_some() {
                return Err(Error::usage(format!("--column {name} is given twice")));
            }
            map.sources[column.index()] = Some(source.trim().to_string());
        }
        Ok(map)
    }

    /// The name of `column` in the file.
    pub fn source(&self, column: Column) -> &str {
        self.sources[column.index()]
            .as_deref()
            .unwrap_or(column.name())
    }

    /// How to name `column` in a message: `behavior_prob`, or `behavior_prob (pscore)`.
    pub fn label(&self, column: Column) -> String {
        match &self.sources[column.index()] {
            Some(source) if source != column.name() => format!("{} ({source})", column.name()),
            _ => column.name().to_string(),
        }
    }
}

/// What a state or action column holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ValueKind {
    /// Integer ids.
    Discrete,
    /// Vectors of float64 (`dim` is known up front for fixed-size lists and scalars).
    Vector {
        /// The length of every vector, when the type fixes it.
        dim: Option<usize>,
    },
}

/// The physical type of a resolved column, as the decoder needs it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Physical {
    Int64,
    Int32,
    Float64,
    Float32,
    Bool,
    List,
    LargeList,
    FixedSizeList(usize),
}

/// A canonical column found in a file.
#[derive(Debug, Clone, PartialEq)]
pub struct ResolvedColumn {
    /// The column's name in the file.
    pub source: String,
    /// Position in the file's Arrow schema.
    pub index: usize,
    pub(crate) physical: Physical,
}

/// Which columns a computation reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Needs {
    /// Needs `state`.
    pub state: bool,
    /// Needs `action`.
    pub action: bool,
    /// Needs `behavior_prob`.
    pub behavior_prob: bool,
    /// Reads `eval_prob` when present.
    pub eval_prob: bool,
    /// Reads `terminal` when present.
    pub terminal: bool,
}

impl Needs {
    /// Every column.
    pub fn all() -> Self {
        Needs {
            state: true,
            action: true,
            behavior_prob: true,
            eval_prob: true,
            terminal: true,
        }
    }
}

/// A file's schema checked against the format: which canonical columns it has, where, and
/// of which kind.
#[derive(Debug, Clone, PartialEq)]
pub struct LogSchema {
    columns: [Option<ResolvedColumn>; 8],
    /// The state column's kind, when present.
    pub state_kind: Option<ValueKind>,
    /// The action column's kind, when present.
    pub action_kind: Option<ValueKind>,
}

impl LogSchema {
    /// Checks `schema` (from `file`) against the format, renaming through `map`.
    ///
    /// Required columns: `episode`, `step`, `reward`; `state`, `action` and `behavior_prob`
    /// when `needs` says so. Optional columns are checked for their type when present.
    ///
    /// # Errors
    /// A data error naming the file and column for a missing required column or a column of
    /// the wrong type; the message lists the file's columns.
    pub fn resolve(schema: &Schema, map: &ColumnMap, needs: Needs, file: &Path) -> Result<Self> {
        let mut columns: [Option<ResolvedColumn>; 8] = Default::default();
        let mut state_kind = None;
        let mut action_kind = None;
        for column in Column::ALL {
            let source = map.source(column);
            let required = match column {
                Column::Episode | Column::Step | Column::Reward => true,
                Column::State => needs.state,
                Column::Action => needs.action,
                Column::BehaviorProb => needs.behavior_prob,
                Column::EvalProb | Column::Terminal => false,
            };
            let Ok(index) = schema.index_of(source) else {
                if required {
                    let have: Vec<_> = schema.fields().iter().map(|f| f.name().as_str()).collect();
                    return Err(Error::data(
                        Location::file(file).column(map.label(column)),
                        format!(
                            "missing required column {} ({}); the file has: {}{}",
                            source,
                            column.expected_types(),
                            have.join(", "),
                            if source == column.name() {
                                ". Use --column NAME=SOURCE if it is named differently"
                            } else {
                                ""
                            }
                        ),
                    ));
                }
                continue;
            };
            let field = schema.field(index);
            let mismatch = || {
                Error::data(
                    Location::file(file).column(map.label(column)),
                    format!(
                        "expected {}, found {}",
                        column.expected_types(),
                        field.data_type()
                    ),
                )
            };
            let physical = physical_type(column, field.data_type()).ok_or_else(mismatch)?;
            let kind = match physical {
                Physical::Int64 | Physical::Int32 => Some(ValueKind::Discrete),
                Physical::Float64 => Some(ValueKind::Vector { dim: Some(1) }),
                Physical::List | Physical::LargeList => Some(ValueKind::Vector { dim: None }),
                Physical::FixedSizeList(n) => Some(ValueKind::Vector { dim: Some(n) }),
                _ => None,
            };
            match column {
                Column::State => state_kind = kind,
                Column::Action => action_kind = kind,
                _ => {}
            }
            columns[column.index()] = Some(ResolvedColumn {
                source: source.to_string(),
                index,
                physical,
            });
        }
        Ok(LogSchema {
            columns,
            state_kind,
            action_kind,
        })
    }

    /// The resolved column, when the file has it.
    pub fn get(&self, column: Column) -> Option<&ResolvedColumn> {
        self.columns[column.index()].as_ref()
    }

    /// True when the file has `column`.
    pub fn has(&self, column: Column) -> bool {
        self.get(column).is_some()
    }

    /// True when actions are discrete ids (so probabilities must lie in (0, 1]).
    pub fn discrete_actions(&self) -> bool {
        matches!(self.action_kind, Some(ValueKind::Discrete) | None)
    }

    /// The columns to decode for `needs`, as positions in the file's schema.
    pub fn projection(&self, needs: Needs) -> Vec<usize> {
        let wanted = |c: Column| match c {
            Column::Episode | Column::Step | Column::Reward => true,
            Column::State => needs.state,
            Column::Action => needs.action,
            Column::BehaviorProb => needs.behavior_prob,
            Column::EvalProb => needs.eval_prob,
            Column::Terminal => needs.terminal,
        };
        let mut indices: Vec<usize> = Column::ALL
            .into_iter()
            .filter(|c| wanted(*c))
            .filter_map(|c| self.get(c).map(|r| r.index))
            .collect();
        indices.sort_unstable();
        indices
    }
}

fn physical_type(column: Column, data_type: &DataType) -> Option<Physical> {
    let list_of_f64 = |field: &arrow_schema::Field| field.data_type() == &DataType::Float64;
    match (column, data_type) {
        (Column::Episode | Column::Step, DataType::Int64) => Some(Physical::Int64),
        (Column::Episode | Column::Step, DataType::Int32) => Some(Physical::Int32),
        (Column::State | Column::Action, DataType::Int64) => Some(Physical::Int64),
        (Column::State | Column::Action, DataType::Int32) => Some(Physical::Int32),
        (Column::State | Column::Action, DataType::Float64) => Some(Physical::Float64),
        (Column::State | Column::Action, DataType::List(f)) if list_of_f64(f) => {
            Some(Physical::List)
        }
        (Column::State | Column::Action, DataType::LargeList(f)) if list_of_f64(f) => {
            Some(Physical::LargeList)
        }
        (Column::State | Column::Action, DataType::FixedSizeList(f, n)) if list_of_f64(f) => {
            Some(Physical::FixedSizeList(usize::try_from(*n).ok()?))
        }
        (Column::Reward | Column::BehaviorProb | Column::EvalProb, DataType::Float64) => {
            Some(Physical::Float64)
        }
        (Column::Reward | Column::BehaviorProb | Column::EvalProb, DataType::Float32) => {
            Some(Physical::Float32)
        }
        (Column::Terminal, DataType::Boolean) => Some(Physical::Bool),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use arrow_schema::Field;

    fn schema() -> Schema {
        Schema::new(vec![
            Field::new("mdp_id", DataType::Int32, false),
            Field::new("sequence_number", DataType::Int64, false),
            Field::new("state", DataType::Int64, false),
            Field::new("action", DataType::Int64, false),
            Field::new("reward", DataType::Float32, false),
            Field::new("pscore", DataType::Float64, false),
        ])
    }

    #[test]
    fn renamed_columns_resolve() {
        let map = ColumnMap::parse(&[
            "episode=mdp_id",
            "step=sequence_number",
            "behavior_prob=pscore",
        ])
        .unwrap();
        let s = LogSchema::resolve(&schema(), &map, Needs::all(), Path::new("x.parquet")).unwrap();
        assert_eq!(s.get(Column::BehaviorProb).unwrap().index, 5);
        assert_eq!(s.state_kind, Some(ValueKind::Discrete));
        assert!(!s.has(Column::EvalProb));
        assert_eq!(map.label(Column::BehaviorProb), "behavior_prob (pscore)");
    }

    #[test]
    fn missing_column_names_file_and_column() {
        let err = LogSchema::resolve(
            &schema(),
            &ColumnMap::new(),
            Needs::all(),
            Path::new("x.parquet"),
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("x.parquet"), "{err}");
        assert!(err.contains("column episode"), "{err}");
        assert!(err.contains("mdp_id"), "{err}");
    }

    #[test]
    fn bad_pairs_are_usage_errors() {
        assert!(ColumnMap::parse(&["behavior_prob"]).unwrap_err().is_usage());
        assert!(ColumnMap::parse(&["propensity=p"]).unwrap_err().is_usage());
        assert!(
            ColumnMap::parse(&["step=a", "step=b"])
                .unwrap_err()
                .is_usage()
        );
    }

    #[test]
    fn wrong_type_is_reported() {
        let schema = Schema::new(vec![
            Field::new("episode", DataType::Int64, false),
            Field::new("step", DataType::Utf8, false),
            Field::new("reward", DataType::Float64, false),
        ]);
        let err = LogSchema::resolve(
            &schema,
            &ColumnMap::new(),
            Needs::default(),
            Path::new("y.parquet"),
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("column step") && err.contains("Utf8"), "{err}");
    }
}
