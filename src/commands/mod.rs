//! The subcommands of the `hsg` binary as library functions: each takes its parsed arguments
//! ([`crate::cli`]) and returns an [`Outcome`], the lines the binary prints. Nothing here draws or
//! prints: the binary shows progress (the [`Progress`] and [`TrainProgress`] it hands in) and
//! the outcome, and maps errors to exit codes.
//!
//! - [`pipeline`]: the stages from demonstrations to an abstract MDP (`demos`, `extract`,
//!   `segment`, `build`).
//! - [`runs`]: training and what comes after it (`train`, `eval`, `report`, `sweep`).
//! - [`simulate`]: playing recorded actions in a simulator (`replay`, `render`).

pub mod pipeline;
pub mod runs;
pub mod simulate;

use std::path::Path;

use clap::CommandFactory;

use crate::cli::{Cli, Command};
use crate::error::{Error, Result};
use crate::progress::Progress;
use crate::train::TrainProgress;

/// What a command has to say when it is done.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Outcome {
    /// The one-line summary for stderr (what was written where), left out with `--quiet`.
    pub summary: Option<String>,
    /// Notes for stderr that `--quiet` does not hide.
    pub notes: Vec<String>,
    /// Text for stdout (`--json`).
    pub stdout: Option<String>,
    /// Stopped on request before the end (Ctrl-C in `hsg train`): exit 130.
    pub interrupted: bool,
}

impl Outcome {
    /// A command that wrote what `summary` says.
    pub fn summary(summary: String) -> Self {
        Outcome { summary: Some(summary), ..Outcome::default() }
    }
}

/// Runs `command`, reporting stages to `progress` and training to `training`.
pub fn run(command: Command, progress: &dyn Progress, training: &dyn TrainProgress) -> Result<Outcome> {
    match command {
        Command::Extract(args) => pipeline::extract(args),
        Command::Segment(args) => pipeline::segment(args, progress),
        Command::Build(args) => pipeline::build(args),
        Command::Demos(args) => pipeline::demos(args),
        Command::Train(args) => runs::train(args, training),
        Command::Eval(args) => runs::eval(args),
        Command::Report(args) => runs::report(args),
        Command::Sweep(args) => runs::sweep(args),
        Command::Replay(args) => simulate::replay(args),
        Command::Render(args) => simulate::render(args),
        Command::Completions(args) => completions(args.shell),
        Command::Man => man(),
    }
}

/// The completion script for `shell`, generated from the clap definitions, on stdout.
fn completions(shell: clap_complete::Shell) -> Result<Outcome> {
    let mut script = Vec::new();
    clap_complete::generate(shell, &mut Cli::command(), "hsg", &mut script);
    crate::io::write_atomic(Path::new("-"), &script)?;
    Ok(Outcome::default())
}

/// The man page, generated from the clap definitions, on stdout.
fn man() -> Result<Outcome> {
    let mut page = Vec::new();
    clap_mangen::Man::new(Cli::command())
        .render(&mut page)
        .map_err(|source| Error::Write { path: "<stdout>".into(), source })?;
    crate::io::write_atomic(Path::new("-"), &page)?;
    Ok(Outcome::default())
}

/// How a summary names an output: `-` is stdout.
fn output_name(path: &Path) -> String {
    if crate::io::is_stdio(path) {
        "stdout".to_owned()
    } else {
        path.display().to_string()
    }
}
