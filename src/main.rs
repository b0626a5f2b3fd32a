//! The `ripe` binary: parse, dispatch, report errors.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    keep_freed_memory();
    let cli = cli::Cli::parse();
    // Ctrl-C: long loops stop at their next check and nothing half-done is written; a second
    // Ctrl-C exits at once.
    let _ = ctrlc::set_handler(|| {
        if ripe::progress::interrupt() {
            std::process::exit(130);
        }
    });
    match cli::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => exit_for(&err),
    }
}

/// Asks glibc's allocator to keep freed memory for the next allocation instead of returning
/// it to the system at once: generation fills and frees column buffers of megabytes per
/// chunk on several threads, and by default each comes back from the kernel as fresh zeroed
/// pages (about a tenth of `ripe generate acrobot`'s time went to those page faults; other
/// commands that stream chunks allocate the same way, but were not measured). Allocations of up to 64 MiB come from the heap, which is trimmed only when more
/// than 512 MiB of it is free.
fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes two tuning parameters of the allocator, before any thread
    // is started.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 64 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 512 << 20);
    }
}

/// The error and its causes, joined by ": ", leaving out a cause that the text before it
/// already ends with (an I/O error names its file and the system's reason, which is also its
/// cause).
fn message(err: &anyhow::Error) -> String {
    let mut text = err.to_string();
    for cause in err.chain().skip(1) {
        let cause = cause.to_string();
        if !text.ends_with(&cause) {
            text.push_str(": ");
            text.push_str(&cause);
        }
    }
    text
}

/// Exit 0 on a closed pipe, 130 when interrupted, 2 on a usage error, 1 on anything else; the
/// message goes to stderr.
fn exit_for(err: &anyhow::Error) -> ExitCode {
    let ripe_error = err.chain().find_map(|e| e.downcast_ref::<ripe::Error>());
    let broken_pipe = ripe_error.is_some_and(ripe::Error::is_broken_pipe)
        || err
            .chain()
            .filter_map(|e| e.downcast_ref::<std::io::Error>())
            .any(|e| e.kind() == std::io::ErrorKind::BrokenPipe);
    if broken_pipe {
        return ExitCode::SUCCESS;
    }
    if ripe_error.is_some_and(ripe::Error::is_interrupted) {
        eprintln!("ripe: interrupted");
        return ExitCode::from(130);
    }
    eprintln!("ripe: error: {}", message(err));
    if ripe_error.is_some_and(ripe::Error::is_usage) {
        ExitCode::from(2)
    } else {
        ExitCode::from(1)
    }
}
