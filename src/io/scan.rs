//! The streaming scan: every row group of every file decoded in parallel, rows checked for
//! order, cut into complete episodes, and handed to a [`Visitor`] whose per-row-group states
//! are merged in file order.
//!
//! Episodes may span batches and row groups. Inside a row group, an episode that runs past a
//! batch is carried as a small owned buffer; the rows before a row group's first `step == 0`
//! and after its last one are stitched to their neighbours in order once the row group is
//! done. Memory is bounded by the batch size, the horizon and the number of row groups in
//! flight (twice the thread count), never by the log size. The merge order is fixed by the
//! file layout, so results do not depend on the thread count.

use rayon::prelude::*;

use super::decode::DecodeContext;
use super::schema::{Column, Needs};
use super::source::LogSet;
use super::steps::{Episodes, Steps, StepsView};
use crate::error::{Error, Location, Result};

/// Rows per decoded batch unless told otherwise.
pub const DEFAULT_BATCH_SIZE: usize = 8192;

/// What a scan reads and checks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanOptions {
    /// The columns to decode.
    pub needs: Needs,
    /// Rows per decoded batch.
    pub batch_size: usize,
    /// When known, an episode longer than this is an error.
    pub horizon: Option<usize>,
}

impl ScanOptions {
    /// Options reading `needs` in batches of [`DEFAULT_BATCH_SIZE`] rows.
    pub fn new(needs: Needs) -> Self {
        ScanOptions {
            needs,
            batch_size: DEFAULT_BATCH_SIZE,
            horizon: None,
        }
    }
}

/// Counts every scan gathers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ScanStats {
    /// Episodes.
    pub episodes: u64,
    /// Steps (rows).
    pub steps: u64,
    /// Length of the longest episode.
    pub longest: usize,
    /// Length of the shortest episode.
    pub shortest: usize,
    /// Episodes whose last step is flagged terminal.
    pub terminal_episodes: u64,
}

impl ScanStats {
    fn add(&mut self, episodes: &Episodes<'_>) {
        for (i, r) in episodes.ranges().enumerate() {
            self.add_episode(r.len(), episodes.ends_terminal(i));
        }
        self.steps += episodes.steps.len() as u64;
    }

    /// Counts one episode of `len` steps (its steps are counted separately).
    fn add_episode(&mut self, len: usize, terminal: bool) {
        self.shortest = if self.episodes == 0 {
            len
        } else {
            self.shortest.min(len)
        };
        self.longest = self.longest.max(len);
        self.episodes += 1;
        self.terminal_episodes += u64::from(terminal);
    }

    /// Combines the counts of two disjoint parts of a log.
    pub fn merge(&mut self, other: &ScanStats) {
        if other.episodes == 0 {
            return;
        }
        self.shortest = if self.episodes == 0 {
            other.shortest
        } else {
            self.shortest.min(other.shortest)
        };
        self.longest = self.longest.max(other.longest);
        self.episodes += other.episodes;
        self.steps += other.steps;
        self.terminal_episodes += other.terminal_episodes;
    }
}

/// A computation over complete episodes with a mergeable state.
pub trait Visitor: Sync {
    /// The running state.
    type State: Send;
    /// A fresh, empty state.
    fn init(&self) -> Self::State;
    /// Folds complete episodes into `state`.
    ///
    /// # Errors
    /// Whatever the computation finds wrong with the data (e.g. a state id outside a policy).
    fn visit(&self, state: &mut Self::State, episodes: &Episodes<'_>) -> Result<()>;
    /// Folds `other`, the state of rows that come after `into`'s, into `into`.
    fn merge(&self, into: &mut Self::State, other: Self::State);
}

/// Scans `log`, feeding every episode to `visitor` exactly once.
///
/// # Errors
/// The first error in file order: an unreadable row group, a value the format forbids (see
/// the decoder), rows out of order, repeated or with gaps, an episode longer than the horizon,
/// a terminal flag before an episode's last step, or an error of the visitor.
pub fn scan<V: Visitor>(
    log: &LogSet,
    options: &ScanOptions,
    visitor: &V,
) -> Result<(V::State, ScanStats)> {
    let units: Vec<(usize, usize)> = log
        .files
        .iter()
        .enumerate()
        .flat_map(|(f, file)| {
            file.row_groups
                .iter()
                .enumerate()
                .filter(|(_, (_, n))| *n > 0)
                .map(move |(g, _)| (f, g))
        })
        .collect();
    let wave = (2 * rayon::current_num_threads()).max(2);
    let mut fold = Fold {
        log,
        options,
        visitor,
        acc: visitor.init(),
        stats: ScanStats::default(),
        pending: None,
        last_key: None,
        dims: None,
    };
    for chunk in units.chunks(wave) {
        let outputs: Vec<Result<UnitOutput<V::State>>> = chunk
            .par_iter()
            .map(|&(f, g)| scan_row_group(log, f, g, options, visitor))
            .collect();
        for output in outputs {
            fold.push(output?)?;
        }
    }
    fold.close_pending()?;
    Ok((fold.acc, fold.stats))
}

/// (file, episode, step) of a row.
type Key = (usize, i64, i64);

struct UnitOutput<S> {
    file: usize,
    state: S,
    stats: ScanStats,
    /// Rows before the row group's first episode start.
    head: Option<Steps>,
    /// The row group's last episode, which may continue in the next row group.
    tail: Option<Steps>,
    has_start: bool,
    first: Option<(Key, u64)>,
    last: Option<Key>,
    dims: Option<(usize, usize)>,
}

struct Fold<'a, V: Visitor> {
    log: &'a LogSet,
    options: &'a ScanOptions,
    visitor: &'a V,
    acc: V::State,
    stats: ScanStats,
    pending: Option<Steps>,
    last_key: Option<Key>,
    dims: Option<(usize, usize)>,
}

impl<V: Visitor> Fold<'_, V> {
    fn push(&mut self, out: UnitOutput<V::State>) -> Result<()> {
        let path = &self.log.files[out.file].path;
        if let (Some(a), Some(b)) = (self.dims, out.dims)
            && a != b
        {
            return Err(Error::data(
                Location::file(path),
                format!(
                    "state/action vectors have lengths {b:?} here but {a:?} earlier; every vector must have the same length"
                ),
            ));
        }
        self.dims = self.dims.or(out.dims);
        if self.last_key.is_some_and(|k| k.0 != out.file) {
            self.close_pending()?;
            self.last_key = None;
        }
        if let Some(((_, episode, step), row)) = out.first {
            let location = Location::file(path)
                .row(row)
                .episode(episode)
                .column(self.log.map.label(Column::Step));
            match self.last_key {
                Some((_, pe, ps)) => {
                    check_order((pe, ps), (episode, step)).map_err(|m| Error::data(location, m))?;
                }
                None if step != 0 => {
                    return Err(Error::data(
                        location,
                        format!("the file's first episode starts at step {step}; steps start at 0"),
                    ));
                }
                None => {}
            }
        }
        if let Some(head) = out.head {
            match self.pending.as_mut() {
                Some(p) => {
                    if !p.append(head.as_view()) {
                        return Err(Error::Internal(
                            "row groups decoded different columns".into(),
                        ));
                    }
                    check_length(self.log, self.options, p, 0)?;
                }
                None => {
                    return Err(Error::Internal(
                        "rows continue an episode that never started".into(),
                    ));
                }
            }
        }
        if out.has_start {
            self.close_pending()?;
            self.pending = out.tail;
        }
        self.visitor.merge(&mut self.acc, out.state);
        self.stats.merge(&out.stats);
        self.last_key = out.last.or(self.last_key);
        Ok(())
    }

    fn close_pending(&mut self) -> Result<()> {
        if let Some(p) = self.pending.take() {
            let episodes = Episodes {
                steps: p.as_view(),
                offsets: vec![0, p.len()],
            };
            visit_checked(
                self.log,
                self.options,
                self.visitor,
                &mut self.acc,
                &mut self.stats,
                &episodes,
            )?;
        }
        Ok(())
    }
}

/// Checks that row `next` may follow row `prev`; `Ok(true)` when `next` starts an episode.
fn check_order(prev: (i64, i64), next: (i64, i64)) -> std::result::Result<bool, String> {
    let ((pe, ps), (e, s)) = (prev, next);
    if e == pe {
        if s == ps + 1 {
            Ok(false)
        } else if s <= ps {
            Err(format!(
                "step {s} repeats or goes back (the previous row of episode {e} has step {ps}); rows must be sorted by (episode, step)"
            ))
        } else {
            Err(format!(
                "step {s} follows step {ps}: steps {}..={} are missing",
                ps + 1,
                s - 1
            ))
        }
    } else if e < pe {
        Err(format!(
            "episode {e} follows episode {pe}: rows must be sorted by (episode, step) and each episode's rows must be contiguous"
        ))
    } else if s != 0 {
        Err(format!("episode {e} starts at step {s}; steps start at 0"))
    } else {
        Ok(true)
    }
}

/// Finds the episode starts of `steps`, checking the order of every row against the one
/// before it (`prev` for the first row; with no `prev`, a row with step 0 is a start).
fn episode_starts(steps: &Steps, mut prev: Option<(i64, i64)>, log: &LogSet) -> Result<Vec<usize>> {
    let mut starts = Vec::new();
    for i in 0..steps.len() {
        let key = (steps.episode[i], steps.step[i]);
        let is_start = match prev {
            Some(p) if p.0 == key.0 && key.1 == p.1 + 1 => false,
            Some(p) => check_order(p, key).map_err(|m| {
                Error::data(
                    Location::file(&log.files[steps.file].path)
                        .row(steps.first_row + i as u64)
                        .episode(key.0)
                        .column(log.map.label(Column::Step)),
                    m,
                )
            })?,
            None => key.1 == 0,
        };
        if is_start {
            starts.push(i);
        }
        prev = Some(key);
    }
    Ok(starts)
}

/// Decodes `batch` (first row `row`) and finds its episode starts, reporting the first problem
/// in row order: a row-order error before the first bad value wins over it.
fn decode_in_order(
    ctx: &DecodeContext<'_>,
    batch: &arrow_array::RecordBatch,
    row: u64,
    prev: Option<(i64, i64)>,
    log: &LogSet,
) -> Result<(Steps, Vec<usize>)> {
    match ctx.decode(batch, row) {
        Ok(steps) => {
            let starts = episode_starts(&steps, prev, log)?;
            Ok((steps, starts))
        }
        Err(value_error) => {
            let bad_row = match &value_error {
                Error::Data { location, .. } => location.row,
                _ => None,
            };
            if let (Some(bad_row), Ok((episode, step))) = (bad_row, ctx.decode_keys(batch, row)) {
                let keys = Steps {
                    file: ctx.file,
                    first_row: row,
                    episode,
                    step,
                    ..Steps::default()
                };
                if let Err(order_error) = episode_starts(&keys, prev, log) {
                    let order_row = match &order_error {
                        Error::Data { location, .. } => location.row,
                        _ => None,
                    };
                    if order_row.is_some_and(|r| r < bad_row) {
                        return Err(order_error);
                    }
                }
            }
            Err(value_error)
        }
    }
}

fn check_length(log: &LogSet, options: &ScanOptions, steps: &Steps, from: usize) -> Result<()> {
    if let Some(horizon) = options.horizon
        && steps.len() - from > horizon
    {
        let row = from + horizon;
        return Err(Error::data(
            Location::file(&log.files[steps.file].path)
                .row(steps.first_row + row as u64)
                .episode(steps.episode[row])
                .column(log.map.label(Column::Step)),
            format!("episode is longer than the horizon L = {horizon}"),
        ));
    }
    Ok(())
}

/// The per-episode checks, then the visitor.
fn visit_checked<V: Visitor>(
    log: &LogSet,
    options: &ScanOptions,
    visitor: &V,
    state: &mut V::State,
    stats: &mut ScanStats,
    episodes: &Episodes<'_>,
) -> Result<()> {
    let path = &log.files[episodes.steps.file].path;
    for (i, r) in episodes.ranges().enumerate() {
        if let Some(horizon) = options.horizon
            && r.len() > horizon
        {
            return Err(Error::data(
                Location::file(path)
                    .row(episodes.first_row_of(i) + horizon as u64)
                    .episode(episodes.episode_id(i))
                    .column(log.map.label(Column::Step)),
                format!(
                    "episode has {} steps, longer than the horizon L = {horizon}",
                    r.len()
                ),
            ));
        }
        if let Some(terminal) = episodes.steps.terminal
            && let Some(k) = terminal[r.start..r.end - 1].iter().position(|&t| t)
        {
            return Err(Error::data(
                Location::file(path)
                    .row(episodes.first_row_of(i) + k as u64)
                    .episode(episodes.episode_id(i))
                    .column(log.map.label(Column::Terminal)),
                "terminal is true but the episode has more steps; only the last step may be terminal",
            ));
        }
    }
    stats.add(episodes);
    visitor.visit(state, episodes)
}

fn dims_of(steps: &StepsView<'_>) -> Option<(usize, usize)> {
    use super::steps::ValuesRef;
    let dim = |v: Option<ValuesRef<'_>>| match v {
        Some(ValuesRef::Vector { dim, .. }) => dim,
        _ => 0,
    };
    Some((dim(steps.state), dim(steps.action)))
}

fn scan_row_group<V: Visitor>(
    log: &LogSet,
    f: usize,
    g: usize,
    options: &ScanOptions,
    visitor: &V,
) -> Result<UnitOutput<V::State>> {
    let file = &log.files[f];
    let path = &file.path;
    let reader = file.row_group_batches(
        g,
        &file.schema.projection(options.needs),
        options.batch_size,
    )?;
    let ctx = DecodeContext {
        schema: &file.schema,
        map: &log.map,
        path,
        file: f,
    };
    let mut out = UnitOutput {
        file: f,
        state: visitor.init(),
        stats: ScanStats::default(),
        head: None,
        tail: None,
        has_start: false,
        first: None,
        last: None,
        dims: None,
    };
    let mut row = file.row_groups[g].0;
    let mut prev: Option<(i64, i64)> = None;
    let mut current: Option<Steps> = None;
    for batch in reader {
        let (steps, starts) = decode_in_order(&ctx, &batch?, row, prev, log)?;
        row += steps.len() as u64;
        if steps.is_empty() {
            continue;
        }
        let view = steps.as_view();
        let dims = dims_of(&view);
        if out.dims.is_some_and(|d| Some(d) != dims) {
            return Err(Error::data(
                Location::file(path).row(steps.first_row),
                "state/action vectors change length; every vector must have the same length",
            ));
        }
        out.dims = dims;
        if out.first.is_none() {
            out.first = Some(((f, steps.episode[0], steps.step[0]), steps.first_row));
        }
        let n = steps.len();
        prev = Some((steps.episode[n - 1], steps.step[n - 1]));
        let first_start = starts.first().copied().unwrap_or(n);
        if first_start > 0 {
            let part = steps.view(0..first_start);
            let target = match (current.as_mut(), out.has_start) {
                (Some(c), _) => c,
                (None, false) => out.head.get_or_insert_with(|| part.empty_like()),
                (None, true) => return Err(Error::Internal("lost the current episode".into())),
            };
            target.append(part);
            if let Some(c) = current.as_ref() {
                check_length(log, options, c, 0)?;
            }
        }
        if let (Some(&first), Some(&last)) = (starts.first(), starts.last()) {
            if let Some(c) = current.take() {
                let episodes = Episodes {
                    steps: c.as_view(),
                    offsets: vec![0, c.len()],
                };
                visit_checked(
                    log,
                    options,
                    visitor,
                    &mut out.state,
                    &mut out.stats,
                    &episodes,
                )?;
            }
            out.has_start = true;
            if starts.len() > 1 {
                let episodes = Episodes {
                    steps: steps.view(first..last),
                    offsets: starts.iter().map(|&s| s - first).collect(),
                };
                visit_checked(
                    log,
                    options,
                    visitor,
                    &mut out.state,
                    &mut out.stats,
                    &episodes,
                )?;
            }
            let tail = steps.view(last..n).to_owned();
            check_length(log, options, &tail, 0)?;
            current = Some(tail);
        }
    }
    out.last = prev.map(|(e, s)| (f, e, s));
    out.tail = current;
    Ok(out)
}

/// Reads `log` sequentially in file order, every column, checking rows exactly as [`scan`]
/// does, and calls `f` with each raw batch, its decoded steps, and the indices of the rows
/// that start an episode. For pipeline stages whose output keeps the input's row order.
///
/// # Errors
/// As [`scan`], and whatever `f` returns.
pub fn for_each_batch(
    log: &LogSet,
    options: &ScanOptions,
    mut f: impl FnMut(&arrow_array::RecordBatch, &Steps, &[usize]) -> Result<()>,
) -> Result<ScanStats> {
    let mut stats = ScanStats::default();
    for (index, file) in log.files.iter().enumerate() {
        let path = &file.path;
        let reader = file.all_batches(options.batch_size)?;
        let ctx = DecodeContext {
            schema: &file.schema,
            map: &log.map,
            path,
            file: index,
        };
        let mut row = 0u64;
        let mut prev: Option<(i64, i64)> = None;
        let mut prev_terminal = false;
        let mut current_len = 0usize;
        for batch in reader {
            let batch = batch?;
            let (steps, starts) = decode_in_order(&ctx, &batch, row, prev, log)?;
            row += steps.len() as u64;
            if steps.is_empty() {
                continue;
            }
            if prev.is_none() && steps.step[0] != 0 {
                return Err(Error::data(
                    Location::file(path)
                        .row(steps.first_row)
                        .episode(steps.episode[0])
                        .column(log.map.label(Column::Step)),
                    format!(
                        "the file's first episode starts at step {}; steps start at 0",
                        steps.step[0]
                    ),
                ));
            }
            let mut next_start = starts.iter().peekable();
            for i in 0..steps.len() {
                let starts_here = next_start.next_if(|&&s| s == i).is_some();
                if starts_here {
                    if current_len > 0 {
                        stats.add_episode(current_len, prev_terminal);
                    }
                    current_len = 0;
                } else if prev_terminal {
                    return Err(Error::data(
                        Location::file(path)
                            .row(steps.first_row + i as u64 - 1)
                            .episode(steps.episode[i])
                            .column(log.map.label(Column::Terminal)),
                        "terminal is true but the episode has more steps; only the last step may be terminal",
                    ));
                }
                current_len += 1;
                if options.horizon.is_some_and(|l| current_len > l) {
                    return Err(Error::data(
                        Location::file(path)
                            .row(steps.first_row + i as u64)
                            .episode(steps.episode[i])
                            .column(log.map.label(Column::Step)),
                        format!(
                            "episode is longer than the horizon L = {}",
                            options.horizon.unwrap_or(0)
                        ),
                    ));
                }
                prev_terminal = steps.terminal.as_ref().is_some_and(|t| t[i]);
            }
            let n = steps.len();
            prev = Some((steps.episode[n - 1], steps.step[n - 1]));
            stats.steps += n as u64;
            f(&batch, &steps, &starts)?;
        }
        if current_len > 0 {
            stats.add_episode(current_len, prev_terminal);
        }
    }
    Ok(stats)
}
