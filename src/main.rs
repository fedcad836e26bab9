//! The `hsg` binary: parse the command line, run the command ([`hsg::commands`]), draw its
//! progress on a terminal, print its outcome, and map errors to exit codes (2 for bad input or
//! usage, 1 for failures at run time, 130 for a training run stopped by Ctrl-C).

use std::cell::{Cell, RefCell};
use std::collections::VecDeque;
use std::io::IsTerminal;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use clap::Parser;
use hsg::cli::Cli;
use hsg::progress::Progress;
use hsg::train::{EpisodeRecord, TrainProgress};
use hsg::Error;

/// mimalloc, for Rust and (cargo feature `override`) for libtorch's malloc calls too. Why: a
/// training run keeps millions of observation vectors alive in the replay buffers and frees
/// them oldest first; with glibc's malloc that churn fragmented the heap libtorch allocates its
/// tensors from, and malloc's bin searches took a fifth of a run (perf). Same results, byte for
/// byte; 100k hierarchical room steps (configs/room.toml) 13.0 s -> 7.6 s.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let terminal = !cli.quiet && std::io::stderr().is_terminal();
    let stages = StageReporter { show: terminal };
    let training = TrainReport::new(cli.quiet, terminal);
    match hsg::commands::run(cli.command, &stages, &training) {
        Ok(outcome) => {
            if let Some(bar) = &*training.bar.borrow() {
                bar.finish_and_clear();
            }
            if let Some(text) = outcome.stdout {
                print!("{text}");
            }
            match outcome.summary {
                Some(summary) if !cli.quiet => eprintln!("{summary}"),
                _ => {}
            }
            for note in outcome.notes {
                eprintln!("{note}");
            }
            ExitCode::from(if outcome.interrupted { 130 } else { 0 })
        }
        // A reader that closed the pipe (`hsg segment ... | head`) wants no more: end quietly.
        Err(Error::Write { source, .. }) if source.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hsg: error: {e}");
            ExitCode::from(if e.is_bad_input() { 2 } else { 1 })
        }
    }
}

/// Prints each stage on a terminal's stderr.
struct StageReporter {
    show: bool,
}

impl Progress for StageReporter {
    fn stage(&self, name: &str) {
        if self.show {
            eprintln!("  {name}");
        }
    }
}

/// Training's progress: a bar on a terminal, otherwise a line every tenth of the budget; and
/// Ctrl-C, which asks the run to stop at the next episode's end with a checkpoint (a second one
/// kills).
struct TrainReport {
    quiet: bool,
    terminal: bool,
    bar: RefCell<Option<indicatif::ProgressBar>>,
    total: Cell<u64>,
    started: Instant,
    recent: RefCell<VecDeque<f64>>,
    next_line: Cell<u64>,
    interrupted: Arc<AtomicBool>,
    /// The step this process started from (not 0 after --resume), for steps per second.
    first_step: Cell<Option<u64>>,
}

impl TrainReport {
    fn new(quiet: bool, terminal: bool) -> Self {
        TrainReport {
            quiet,
            terminal,
            bar: RefCell::new(None),
            total: Cell::new(0),
            started: Instant::now(),
            recent: RefCell::default(),
            next_line: Cell::new(0),
            interrupted: Arc::new(AtomicBool::new(false)),
            first_step: Cell::new(None),
        }
    }
}

impl TrainProgress for TrainReport {
    fn start(&self, budget: u64) {
        let flag = self.interrupted.clone();
        let _ = ctrlc::set_handler(move || {
            if flag.swap(true, Ordering::Relaxed) {
                std::process::exit(130);
            }
        });
        self.total.set(budget);
        if self.terminal {
            let bar = indicatif::ProgressBar::new(budget);
            bar.set_style(
                indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} steps  {msg}").expect("a valid template"),
            );
            *self.bar.borrow_mut() = Some(bar);
        }
    }

    fn stop_requested(&self) -> bool {
        self.interrupted.load(Ordering::Relaxed)
    }

    fn episode(&self, r: &EpisodeRecord) {
        let mut recent = self.recent.borrow_mut();
        recent.push_back(r.ret);
        if recent.len() > 20 {
            recent.pop_front();
        }
        let mean = recent.iter().sum::<f64>() / recent.len() as f64;
        let first = self.first_step.get().unwrap_or(r.step - r.length);
        self.first_step.set(Some(first));
        let rate = (r.step - first) as f64 / self.started.elapsed().as_secs_f64().max(1e-9);
        let line = format!("episode {}  recent return {mean:.1}  {rate:.0} steps/s", r.episode);
        if let Some(bar) = &*self.bar.borrow() {
            bar.set_position(r.step);
            bar.set_message(line);
        } else if !self.quiet && r.step >= self.next_line.get() {
            eprintln!("step {}/{}  {line}", r.step, self.total.get());
            self.next_line.set(self.next_line.get() + self.total.get() / 10);
        }
    }
}
