//! `ripe weights LOG... -o OUT`: the log with `ratio`, `rho` and `log_rho` added.

use std::path::PathBuf;

use clap::Args;
use ripe::io::write::{Codec, WriteOptions};
use ripe::weights_stage::{WeightsOptions, needs, write_weights};

use super::{LogArgs, load_policy};

/// Arguments of `ripe weights`.
#[derive(Debug, Args)]
pub struct WeightsArgs {
    #[command(flatten)]
    pub log: LogArgs,

    /// π_e as a policy file of any kind, evaluated at every logged step; without it the log's
    /// eval_prob column is used.
    #[arg(long, value_name = "FILE")]
    pub eval_policy: Option<PathBuf>,

    /// Horizon L: a longer episode is an error (default: the log's ripe.horizon).
    #[arg(long, value_name = "L")]
    pub horizon: Option<usize>,

    /// Output Parquet file, or - for an Arrow IPC stream on standard output.
    #[arg(short, long, value_name = "OUT")]
    pub output: PathBuf,

    /// Parquet compression.
    #[arg(long, value_enum, default_value_t = Codec::Snappy)]
    pub compression: Codec,
}

/// Runs `ripe weights`.
pub fn run(args: WeightsArgs) -> anyhow::Result<()> {
    let eval_policy = load_policy(args.eval_policy.as_ref())?;
    let log = args.log.open(needs(eval_policy.is_some()))?;
    let options = WeightsOptions {
        eval_policy,
        horizon: args.horizon,
        batch_size: args.log.batch_size,
    };
    let write = WriteOptions {
        codec: args.compression,
        ..WriteOptions::default()
    };
    let summary = write_weights(&log, &options, &args.output, &write)?;
    if args.output.as_os_str() != "-" {
        super::say(format!(
            "wrote {} rows ({} episodes) to {}",
            summary.rows,
            summary.episodes,
            args.output.display()
        ))?;
    }
    Ok(())
}
