//! Arrow record batches to plain [`Steps`] columns, with every per-value check of the format:
//! no nulls, finite rewards, probabilities in range, vectors of one length.

use std::path::Path;

use arrow_array::cast::AsArray;
use arrow_array::types::{Float32Type, Float64Type, Int32Type, Int64Type};
use arrow_array::{Array, ArrayRef, RecordBatch};

use super::schema::{Column, ColumnMap, LogSchema, Physical, ResolvedColumn};
use super::steps::{Steps, Values};
use crate::error::{Error, Location, Result};

/// What the decoder needs to know to check and name values.
pub(crate) struct DecodeContext<'a> {
    pub schema: &'a LogSchema,
    pub map: &'a ColumnMap,
    pub path: &'a Path,
    pub file: usize,
}

impl DecodeContext<'_> {
    fn error(&self, column: Column, row: u64, episode: Option<i64>, message: String) -> Error {
        let mut location = Location::file(self.path)
            .row(row)
            .column(self.map.label(column));
        location.episode = episode;
        Error::data(location, message)
    }

    /// Decodes `batch`, whose first row is row `first_row` of the file.
    pub fn decode(&self, batch: &RecordBatch, first_row: u64) -> Result<Steps> {
        let column = |c: Column| -> Option<(&ResolvedColumn, &ArrayRef)> {
            let resolved = self.schema.get(c)?;
            batch
                .column_by_name(&resolved.source)
                .map(|a| (resolved, a))
        };
        let required = |c: Column| {
            column(c).ok_or_else(|| Error::Internal(format!("column {c} was not decoded")))
        };
        let (episode, step) = self.decode_keys(batch, first_row)?;
        let ep = |i: usize| episode.get(i).copied();
        let (r, a) = required(Column::Reward)?;
        let reward = self.floats(Column::Reward, r, a, first_row, &episode)?;
        if let Some(i) = reward
            .iter()
            .fold(false, |acc, x| acc | !x.is_finite())
            .then(|| reward.iter().position(|x| !x.is_finite()))
            .flatten()
        {
            return Err(self.error(
                Column::Reward,
                first_row + i as u64,
                ep(i),
                format!("reward is {}; expected a finite number", reward[i]),
            ));
        }
        let discrete = self.schema.discrete_actions();
        let behavior_prob = match column(Column::BehaviorProb) {
            Some((r, a)) => {
                let p = self.floats(Column::BehaviorProb, r, a, first_row, &episode)?;
                self.check_probabilities(
                    Column::BehaviorProb,
                    &p,
                    discrete,
                    false,
                    first_row,
                    &episode,
                )?;
                Some(p)
            }
            None => None,
        };
        let eval_prob = match column(Column::EvalProb) {
            Some((r, a)) => {
                let p = self.floats(Column::EvalProb, r, a, first_row, &episode)?;
                self.check_probabilities(
                    Column::EvalProb,
                    &p,
                    discrete,
                    true,
                    first_row,
                    &episode,
                )?;
                Some(p)
            }
            None => None,
        };
        let state = match column(Column::State) {
            Some((r, a)) => Some(self.values(Column::State, r, a, first_row, &episode)?),
            None => None,
        };
        let action = match column(Column::Action) {
            Some((r, a)) => Some(self.values(Column::Action, r, a, first_row, &episode)?),
            None => None,
        };
        let terminal = match column(Column::Terminal) {
            Some((_, a)) => {
                self.no_nulls(Column::Terminal, a.as_ref(), first_row, &episode)?;
                let b = a
                    .as_boolean_opt()
                    .ok_or_else(|| Error::Internal("terminal column is not boolean".into()))?;
                Some(b.values().iter().collect())
            }
            None => None,
        };
        Ok(Steps {
            file: self.file,
            first_row,
            episode,
            step,
            reward,
            state,
            action,
            behavior_prob,
            eval_prob,
            terminal,
        })
    }

    /// Decodes only the `episode` and `step` columns (checked for nulls and negative steps).
    pub fn decode_keys(&self, batch: &RecordBatch, first_row: u64) -> Result<(Vec<i64>, Vec<i64>)> {
        let get = |c: Column| -> Result<(&ResolvedColumn, &ArrayRef)> {
            let resolved = self
                .schema
                .get(c)
                .ok_or_else(|| Error::Internal(format!("column {c} is not resolved")))?;
            let array = batch
                .column_by_name(&resolved.source)
                .ok_or_else(|| Error::Internal(format!("column {c} was not decoded")))?;
            Ok((resolved, array))
        };
        let (r, a) = get(Column::Episode)?;
        let episode = self.ints(Column::Episode, r, a, first_row, None)?;
        let (r, a) = get(Column::Step)?;
        let step = self.ints(Column::Step, r, a, first_row, Some(&episode))?;
        if step.iter().fold(false, |acc, &s| acc | (s < 0)) {
            let i = step.iter().position(|&s| s < 0).unwrap_or(0);
            return Err(self.error(
                Column::Step,
                first_row + i as u64,
                episode.get(i).copied(),
                format!("step {} is negative; steps start at 0", step[i]),
            ));
        }
        Ok((episode, step))
    }

    fn no_nulls(
        &self,
        column: Column,
        array: &dyn Array,
        first_row: u64,
        episode: &[i64],
    ) -> Result<()> {
        if array.null_count() == 0 {
            return Ok(());
        }
        let i = (0..array.len()).find(|&i| array.is_null(i)).unwrap_or(0);
        Err(self.error(
            column,
            first_row + i as u64,
            episode.get(i).copied(),
            "null value; every row needs a value".to_string(),
        ))
    }

    fn ints(
        &self,
        column: Column,
        resolved: &ResolvedColumn,
        array: &ArrayRef,
        first_row: u64,
        episode: Option<&[i64]>,
    ) -> Result<Vec<i64>> {
        self.no_nulls(column, array.as_ref(), first_row, episode.unwrap_or(&[]))?;
        match resolved.physical {
            Physical::Int64 => Ok(array.as_primitive::<Int64Type>().values().to_vec()),
            Physical::Int32 => Ok(array
                .as_primitive::<Int32Type>()
                .values()
                .iter()
                .map(|&v| i64::from(v))
                .collect()),
            _ => Err(Error::Internal(format!(
                "column {column} is not an integer"
            ))),
        }
    }

    fn floats(
        &self,
        column: Column,
        resolved: &ResolvedColumn,
        array: &ArrayRef,
        first_row: u64,
        episode: &[i64],
    ) -> Result<Vec<f64>> {
        self.no_nulls(column, array.as_ref(), first_row, episode)?;
        match resolved.physical {
            Physical::Float64 => Ok(array.as_primitive::<Float64Type>().values().to_vec()),
            Physical::Float32 => Ok(array
                .as_primitive::<Float32Type>()
                .values()
                .iter()
                .map(|&v| f64::from(v))
                .collect()),
            _ => Err(Error::Internal(format!("column {column} is not a float"))),
        }
    }

    fn check_probabilities(
        &self,
        column: Column,
        p: &[f64],
        discrete: bool,
        zero_ok: bool,
        first_row: u64,
        episode: &[i64],
    ) -> Result<()> {
        let (low, high) = (
            if zero_ok { 0.0 } else { f64::MIN_POSITIVE },
            if discrete { 1.0 } else { f64::MAX },
        );
        // Branch-free scan first (the common case: everything valid), then find the culprit.
        let bad = |x: f64| !(x >= low && x <= high);
        if !p.iter().fold(false, |acc, &x| acc | bad(x)) {
            return Ok(());
        }
        let i = p.iter().position(|&x| bad(x)).unwrap_or(0);
        let expected = match (discrete, zero_ok) {
            (true, false) => {
                "a probability in (0, 1]: a logged action must have positive probability under the behavior policy"
            }
            (true, true) => "a probability in [0, 1]",
            (false, false) => "a finite positive density",
            (false, true) => "a finite non-negative density",
        };
        Err(self.error(
            column,
            first_row + i as u64,
            episode.get(i).copied(),
            format!("value {} is not {expected}", p[i]),
        ))
    }

    fn values(
        &self,
        column: Column,
        resolved: &ResolvedColumn,
        array: &ArrayRef,
        first_row: u64,
        episode: &[i64],
    ) -> Result<Values> {
        self.no_nulls(column, array.as_ref(), first_row, episode)?;
        let finite = |data: &[f64], dim: usize| -> Result<()> {
            match data.iter().position(|x| !x.is_finite()) {
                None => Ok(()),
                Some(k) => Err(self.error(
                    column,
                    first_row + (k / dim.max(1)) as u64,
                    episode.get(k / dim.max(1)).copied(),
                    format!(
                        "vector element {} is {}; expected a finite number",
                        k % dim.max(1),
                        data[k]
                    ),
                )),
            }
        };
        match resolved.physical {
            Physical::Int64 | Physical::Int32 => Ok(Values::Discrete(self.ints(
                column,
                resolved,
                array,
                first_row,
                Some(episode),
            )?)),
            Physical::Float64 => {
                let data = array.as_primitive::<Float64Type>().values().to_vec();
                finite(&data, 1)?;
                Ok(Values::Vector { dim: 1, data })
            }
            Physical::FixedSizeList(dim) => {
                let list = array.as_fixed_size_list();
                let inner = list.values();
                if inner.null_count() > 0 {
                    return Err(self.error(
                        column,
                        first_row,
                        episode.first().copied(),
                        "null vector element".into(),
                    ));
                }
                let start = list.offset() * dim;
                let data = inner.as_primitive::<Float64Type>().values()
                    [start..start + list.len() * dim]
                    .to_vec();
                finite(&data, dim)?;
                Ok(Values::Vector { dim, data })
            }
            Physical::List | Physical::LargeList => {
                let (offsets, inner): (Vec<usize>, &ArrayRef) =
                    if resolved.physical == Physical::List {
                        let l = array.as_list::<i32>();
                        (
                            l.value_offsets().iter().map(|&o| o as usize).collect(),
                            l.values(),
                        )
                    } else {
                        let l = array.as_list::<i64>();
                        (
                            l.value_offsets().iter().map(|&o| o as usize).collect(),
                            l.values(),
                        )
                    };
                let dim = offsets
                    .get(1)
                    .zip(offsets.first())
                    .map(|(b, a)| b - a)
                    .unwrap_or(0);
                if let Some(i) = offsets.windows(2).position(|w| w[1] - w[0] != dim) {
                    return Err(self.error(
                        column,
                        first_row + i as u64,
                        episode.get(i).copied(),
                        format!(
                            "vector has {} elements but the first row of this batch has {dim}; every vector must have the same length",
                            offsets[i + 1] - offsets[i]
                        ),
                    ));
                }
                if inner.null_count() > 0 {
                    return Err(self.error(
                        column,
                        first_row,
                        episode.first().copied(),
                        "null vector element".into(),
                    ));
                }
                let (lo, hi) = (offsets[0], *offsets.last().unwrap_or(&0));
                let data = inner.as_primitive::<Float64Type>().values()[lo..hi].to_vec();
                finite(&data, dim)?;
                Ok(Values::Vector { dim, data })
            }
            _ => Err(Error::Internal(format!(
                "column {column} has no value type"
            ))),
        }
    }
}
