//! The command line: one struct per subcommand (clap derive).

use std::path::PathBuf;

use crate::env::Simulator;
use clap::{Args, Parser, Subcommand};

/// hsg: hierarchical reinforcement learning from demonstrations.
///
/// A few demonstrations go in; Transition State Clustering finds the subgoals hidden in them.
/// Every stage reads files and writes files, so stages chain in shell scripts; a stage that
/// writes one file writes it to stdout without -o (or with -o -), and `-` reads stdin:
///
///   hsg segment demos/room/*.csv | hsg build - --env room > amdp.json
///
///   hsg extract demos/room/*.csv --features x,y,has_key -o features/
///
///   hsg train --config configs/room.toml     (then: hsg eval runs/room)
#[derive(Debug, Parser)]
#[command(name = "hsg", version, propagate_version = true)]
pub struct Cli {
    /// Print nothing but errors.
    #[arg(long, short, global = true)]
    pub quiet: bool,
    /// The stage to run.
    #[command(subcommand)]
    pub command: Command,
}

/// The stages.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Select feature columns and identify factors (features whose changes co-occur).
    ///
    /// Writes one features CSV per demonstration (the column `t` and the selected features) and
    /// factors.json into DIR. Two features belong to one factor when the Jaccard index of their
    /// activity (steps within --cooccur-window of a change) is at least --cooccur-threshold.
    /// Without --features or --factors the features are chosen as `hsg segment --help` says.
    Extract(ExtractArgs),
    /// Find subgoals with Transition State Clustering, per factor, and write subgoals.json.
    ///
    /// For each factor: windows of --window steps are clustered into regimes by a variational
    /// Dirichlet-process Gaussian mixture; regime changes are transitions; transition states are
    /// clustered again; clusters reached by fewer than --rho of the demos are dropped, and so are
    /// rare visit times. A switch time of one factor also becomes a transition of the others
    /// (the paper's cross-factor step). Output: each subgoal's centre, radius, support and mean
    /// time, and each demo's transitions (time, factor, subgoal id).
    ///
    /// Without --features or --factors the features are chosen from the demos, and stderr says
    /// which, and why each other column was dropped (a line each). A column goes by the first
    /// of these rules it meets:
    ///
    /// 1. constant: it never changes;
    ///
    /// 2. moves on its own: on 90% or more of the steps where some demo changes it, every demo
    ///    has the same value (within 5% of its range): a rolling enemy, a clock;
    ///
    /// 3. moves back and forth: its range in a demo is below 10% of the path it travels (summed
    ///    over the demos): a joint angle, a velocity, a posture flag that flips to and fro;
    ///
    /// 4. a flag without pay (where the demos have a `reward` column): it changes on fewer than
    ///    5% of the steps and fewer than half its changes come within 2 steps of a nonzero
    ///    reward: a key that pays stays, a life counter or a death flag goes;
    ///
    /// 5. determined by others: taken most directed first (range / path), a column that the
    ///    ones before it predict with R^2 >= 0.85 (nearest step of another demo) goes: a flag for
    ///    being on a ladder, given the position.
    ///
    /// The shipped demos give x, y, has_key (room, real game, waypoints) and x, y (maze).
    Segment(SegmentArgs),
    /// Build the abstract MDP (amdp.json) of a subgoals.json over a simulator.
    ///
    /// Abstract states: per factor, the subgoal last reached (or the factor's start). One option
    /// per subgoal: it may start wherever its subgoal does not hold, ends within --threshold of
    /// the subgoal's centre, and is rewarded by --distance-scale times the distance gained per
    /// step plus --bonus on arrival. Also each demo's option sequence and the binding of the
    /// simulator's observation to the factors' features.
    Build(BuildArgs),
    /// Train a meta-controller and one DQN per option (Algorithm 1), or a flat DQN.
    ///
    /// The TOML config names the simulator, the amdp.json, the meta-controller (q_learning,
    /// policy_reuse, fixed, or flat for the baseline), the step budget, the seed and the run_dir,
    /// which gets config.toml, metrics.csv, meta.json, options/*.safetensors and TensorBoard's
    /// events.out.tfevents.hsg (written as it trains: `tensorboard --logdir runs/`). Ctrl-C stops
    /// at the end of the episode with a checkpoint (exit 130); `--resume RUN` continues it
    /// exactly. `--set KEY=VALUE` overrides a config key.
    Train(TrainArgs),
    /// Evaluate a trained run with greedy (small-epsilon) episodes.
    ///
    /// Writes RUN/eval.json with mean_return, stderr_return, success_rate, mean_length, how
    /// often each subgoal was reached and how each option's calls ended (`-o -`: stdout).
    Eval(EvalArgs),
    /// Write demonstrations from a built-in generator or scripted expert.
    ///
    /// `--env room`: the scripted expert plays Montezuma's first room along the human route
    /// (ladder, rope, right ladder, over the skull, left ladder, key, back up, a door); writes
    /// demo_NN.csv with the room's features, the `action` taken and the `reward` of every step.
    /// `--env antmaze`: the ant trots along the maze's corners to the goal (gait frequency and
    /// corners varied per demo); writes demo_NN.csv with t, the 33 observation values,
    /// action_0..action_7 and reward, every `--every` control steps (default 5).
    /// `--env waypoints`: a point moving at constant speed through five waypoints, with a binary
    /// `has_key` that flips at the second; writes demo_NN.csv (columns t, x, y, has_key) and
    /// truth.json (each demo's true switch times and waypoints).
    Demos(DemosArgs),
    /// Replay a demonstration's actions in a simulator and write the trajectory.
    ///
    /// Reads the `action` column of a CSV; writes t, the simulator's features before each
    /// action, the action and the reward of every step.
    Replay(ReplayArgs),
    /// Draw a simulator: the room or the maze with trajectories and subgoals, or an episode's frames.
    ///
    /// With DEMOS (and --subgoals): one PNG of the room with each demo's x/y path and the
    /// position subgoals. With --actions: the episode those actions play, as PNG frames.
    Render(RenderArgs),
    /// Summarise finished runs: a table per run and per config (runs named CONFIG-seedS).
    ///
    /// Reads each RUN's metrics.csv and eval.json (and evals.csv, and the demos its config
    /// names, for their return); writes DIR/table.md and DIR/table.csv (steps, episodes, the
    /// first successful episode's step, the success rate in training, the eval return, the step
    /// of the first evaluation while training at 99% success, the best-eval snapshot's return
    /// (RUN/best-eval/eval.json, `hsg eval --best-eval`), and per config its mean, spread
    /// and range over the seeds) and DIR/curves.png, curves.svg (training return against steps,
    /// a line per config with a band over its seeds, the demos' return dashed), and
    /// eval-curves.png, .svg the same of evals.csv for the runs that evaluated while training.
    Report(ReportArgs),
    /// Print the `hsg train` commands of a sweep over configs and seeds, one per line.
    ///
    /// Each job trains one config with one seed into RUNS/CONFIG-seedS (through `--set`). Run
    /// them with the engines you have: `hsg sweep ... > jobs.txt; parallel -j 2 < jobs.txt` on one
    /// machine, or `hsg sweep ... --emit slurm > sweep.sbatch; sbatch sweep.sbatch` on a cluster.
    Sweep(SweepArgs),
    /// Print a shell completion script: `hsg completions bash > ~/.local/share/bash-completion/completions/hsg`.
    Completions(CompletionsArgs),
    /// Print the man page (roff): `hsg man > ~/.local/share/man/man1/hsg.1`.
    Man,
}

/// `hsg report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// Run directories `hsg train` wrote.
    #[arg(required = true, value_name = "RUN")]
    pub runs: Vec<PathBuf>,
    /// Output folder for the tables and the curves.
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
}

/// `hsg sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// The configs to sweep (TOML, as `hsg train --config` takes them).
    #[arg(long, required = true, num_args = 1.., value_name = "FILE")]
    pub config: Vec<PathBuf>,
    /// Seeds: `0-4`, `1,3,8`, `0-2,7`.
    #[arg(long, default_value = "0-4")]
    pub seeds: String,
    /// Overrides for every job, `KEY=VALUE` (dotted keys: `dqn.learning_rate=5e-4`).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Folder of the runs (each RUNS/CONFIG-seedS).
    #[arg(long, default_value = "runs", value_name = "DIR")]
    pub runs: PathBuf,
    /// `lines` (one command per line) or `slurm` (an sbatch array script).
    #[arg(long, value_enum, default_value = "lines")]
    pub emit: SweepEmit,
    /// The hsg the jobs run [default: this one].
    #[arg(long, value_name = "PATH")]
    pub hsg: Option<String>,
    /// Output file [default: stdout].
    #[arg(short, long, value_name = "FILE", default_value = "-", hide_default_value = true)]
    pub output: PathBuf,
}

/// What `hsg sweep` writes.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum SweepEmit {
    /// One `hsg train` command per line.
    Lines,
    /// An sbatch script running the commands as a SLURM array.
    Slurm,
}

/// `hsg completions`.
#[derive(Debug, Args)]
pub struct CompletionsArgs {
    /// The shell.
    #[arg(value_enum)]
    pub shell: clap_complete::Shell,
}

/// How features are chosen and grouped into factors.
#[derive(Debug, Args)]
pub struct FactorArgs {
    /// Feature columns, comma-separated [default: chosen from the demos, see `hsg segment --help`;
    /// never t, episode, action*, reward].
    #[arg(long, value_delimiter = ',', value_name = "A,B,...")]
    pub features: Option<Vec<String>>,
    /// Use the factors in this factors.json (`-`: stdin) instead of identifying them.
    #[arg(long, value_name = "FILE", conflicts_with = "features")]
    pub factors: Option<PathBuf>,
    /// Half-width in steps of a feature's activity around each change.
    #[arg(long, default_value_t = 5, value_name = "STEPS")]
    pub cooccur_window: usize,
    /// Least Jaccard index of activities that puts two features in one factor.
    #[arg(long, default_value_t = 0.5, value_name = "SCORE")]
    pub cooccur_threshold: f64,
}

/// `hsg extract`.
#[derive(Debug, Args)]
pub struct ExtractArgs {
    /// Demonstration CSV files (a file with an `episode` column holds several).
    #[arg(required = true, value_name = "DEMOS")]
    pub demos: Vec<PathBuf>,
    /// Which features, in which factors.
    #[command(flatten)]
    pub factors: FactorArgs,
    /// Output folder for the features CSVs and factors.json.
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
}

/// `hsg segment`.
#[derive(Debug, Args)]
pub struct SegmentArgs {
    /// Demonstration or features CSV files.
    #[arg(required = true, value_name = "DEMOS")]
    pub demos: Vec<PathBuf>,
    /// Which features, in which factors.
    #[command(flatten)]
    pub factors: FactorArgs,
    /// Output subgoals.json [default: stdout].
    #[arg(short, long, value_name = "FILE", default_value = "-", hide_default_value = true)]
    pub output: PathBuf,
    /// Least fraction of demonstrations that must reach a subgoal.
    #[arg(long, default_value_t = 0.8)]
    pub rho: f64,
    /// Window length of the augmentation, in steps.
    #[arg(long, default_value_t = 2)]
    pub window: usize,
    /// Copies of each demonstration in the mixtures (the paper uses 10 on Montezuma).
    #[arg(long, default_value_t = 1)]
    pub copies: usize,
    /// Seed of every random choice.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Truncation (most components) of the regime mixture.
    #[arg(long, default_value_t = 20, value_name = "K")]
    pub regime_components: usize,
    /// Truncation of the transition-state mixture.
    #[arg(long, default_value_t = 20, value_name = "K")]
    pub state_components: usize,
    /// Truncation of the transition-time mixtures.
    #[arg(long, default_value_t = 5, value_name = "K")]
    pub time_components: usize,
    /// Smallest variance of a regime, added to every covariance (in squared feature units).
    #[arg(long, default_value_t = 1e-6)]
    pub reg_covar: f64,
    /// Convergence of each mixture: change of the lower bound per point (times copies).
    #[arg(long, default_value_t = 1e-4)]
    pub tol: f64,
    /// Most iterations of each mixture fit.
    #[arg(long, default_value_t = 200)]
    pub max_iter: usize,
    /// Do not propagate one factor's switch times to the other factors.
    #[arg(long)]
    pub no_cross_factor: bool,
    /// Do not make the demonstrations' final states (where the task is done) subgoals.
    #[arg(long)]
    pub no_goals: bool,
    /// Print the subgoals as JSON on stdout as well (when -o names a file).
    #[arg(long)]
    pub json: bool,
}

/// `hsg demos`.
#[derive(Debug, Args)]
pub struct DemosArgs {
    /// The generator.
    #[arg(long, value_enum)]
    pub env: DemoEnv,
    /// Number of demonstrations.
    #[arg(long, default_value_t = 10)]
    pub n: usize,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Standard deviation of the position noise (waypoints only; default 0.1).
    #[arg(long)]
    pub noise: Option<f64>,
    /// Range of the speed per demo, in units per step (waypoints only; default 1.6,2.4).
    #[arg(long, value_delimiter = ',', value_name = "MIN,MAX")]
    pub speed: Option<Vec<f64>>,
    /// Write every K-th control step (antmaze only; default 5, keeping the shipped files
    /// small; 1 writes every step, which `hsg replay` and `hsg render --actions` need).
    #[arg(long, value_name = "K")]
    pub every: Option<usize>,
    /// The Montezuma's Revenge ROM (ale:montezuma_revenge only; default: $HSG_ROM, the installed
    /// ale_py package, or ~/.cache/hsg/roms/).
    #[arg(long, value_name = "FILE")]
    pub rom: Option<PathBuf>,
    /// Output folder.
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
}

/// Built-in demonstration generators: a simulator's scripted expert, or the waypoint generator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DemoEnv {
    /// The scripted expert of a simulator.
    Expert(Simulator),
    /// Switched-linear motion through waypoints, with a binary factor (ground truth included).
    Waypoints,
}

impl clap::ValueEnum for DemoEnv {
    fn value_variants<'a>() -> &'a [Self] {
        &[
            DemoEnv::Expert(Simulator::Room),
            DemoEnv::Expert(Simulator::AntMaze),
            DemoEnv::Expert(Simulator::Ale),
            DemoEnv::Expert(Simulator::Chain),
            DemoEnv::Waypoints,
        ]
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        let (name, help) = match self {
            DemoEnv::Expert(Simulator::Room) => {
                ("room", "The scripted expert of the `room` simulator (Montezuma's first room)")
            }
            DemoEnv::Expert(Simulator::AntMaze) => {
                ("antmaze", "The trotting, waypoint-following expert of the `antmaze` simulator")
            }
            DemoEnv::Expert(Simulator::Ale) => (
                Simulator::Ale.name(),
                "The room's expert played in the real game, closed loop on its RAM (feature `ale`)",
            ),
            DemoEnv::Expert(Simulator::Chain) => {
                ("chain", "RIGHT to the sixth state of h-DQN's chain, then LEFT home (its successful episodes)")
            }
            DemoEnv::Waypoints => {
                ("waypoints", "Switched-linear motion through waypoints, with a binary factor (ground truth included)")
            }
        };
        Some(clap::builder::PossibleValue::new(name).help(help))
    }
}

/// `hsg build`.
#[derive(Debug, Args)]
pub struct BuildArgs {
    /// The subgoals.json written by `hsg segment` (`-`: stdin).
    #[arg(value_name = "SUBGOALS")]
    pub subgoals: PathBuf,
    /// The simulator the options will act in.
    #[arg(long, value_enum)]
    pub env: Simulator,
    /// Largest reach threshold of an option (at most half the distance to the nearest other
    /// subgoal of its factor or to the factor's start, unless the start is within the subgoal's
    /// radius) [default: 6 for room, 0.5 for antmaze].
    #[arg(long)]
    pub threshold: Option<f64>,
    /// Intrinsic reward per unit of distance gained toward the subgoal [default: 0.1 for room,
    /// 1 for antmaze].
    #[arg(long)]
    pub distance_scale: Option<f64>,
    /// Intrinsic reward on reaching the subgoal [default: 10].
    #[arg(long)]
    pub bonus: Option<f64>,
    /// Keep TSC's centres for the demos' last subgoals even where they lie on the edge of the
    /// simulator's goal (the maze's goal disc, the room's and the game's doors): by default
    /// such an option targets the goal itself.
    #[arg(long)]
    pub no_goal_snap: bool,
    /// Keep TSC's centre for a subgoal in the air just over a floor (room, ale): by default its
    /// option targets the floor under it, where the jumps through that point start and land.
    #[arg(long)]
    pub no_ground_snap: bool,
    /// The Montezuma's Revenge ROM (ale:montezuma_revenge).
    #[arg(long, value_name = "FILE")]
    pub rom: Option<PathBuf>,
    /// Output amdp.json [default: stdout].
    #[arg(short, long, value_name = "FILE", default_value = "-", hide_default_value = true)]
    pub output: PathBuf,
}

/// `hsg train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// The run's TOML config (see configs/room.toml).
    #[arg(long, value_name = "FILE", required_unless_present = "resume", conflicts_with = "resume")]
    pub config: Option<PathBuf>,
    /// Continue the stopped run in this directory from its checkpoint (Ctrl-C stops a run
    /// with one; one is also written every `checkpoint_every` steps).
    #[arg(long, value_name = "RUN")]
    pub resume: Option<PathBuf>,
    /// Override a config key, `KEY=VALUE` (dotted keys into tables: `seed=3`,
    /// `dqn.learning_rate=5e-4`); repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE", conflicts_with = "resume")]
    pub set: Vec<String>,
    /// Train into the config's `run_dir` even when it holds files (they are removed first);
    /// without it a non-empty `run_dir` is refused, so an old run's networks never mix in.
    #[arg(long, conflicts_with = "resume")]
    pub force: bool,
    /// Print the resolved config (its bases merged, --set applied, every default filled in:
    /// what the run's config.toml records) on stdout, and train nothing.
    #[arg(long)]
    pub print_config: bool,
}

/// `hsg eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// The run directory `hsg train` wrote.
    #[arg(value_name = "RUN")]
    pub run: PathBuf,
    /// Episodes to play (at least 1).
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    pub episodes: u64,
    /// Seed of the episodes.
    #[arg(long, default_value_t = crate::train::EVAL_SEED)]
    pub seed: u64,
    /// Exploration of the options' DQN policies (0.05, as DQN's Atari evaluations use: a greedy
    /// policy can stand still forever where training's exploration moved it on). PPO options
    /// play their mean action.
    #[arg(long, default_value_t = crate::train::EVAL_EPSILON, value_parser = unit_interval)]
    pub epsilon: f64,
    /// Instead of --epsilon, each option explores as it did at the end of training (DQN: its
    /// epsilon then; PPO: actions sampled from its Gaussian).
    #[arg(long, conflicts_with = "epsilon")]
    pub as_trained: bool,
    /// Exploration of a learning meta-controller (Q-learning, policy reuse, h-DQN): a random
    /// allowed option with this probability, else its greedy one (0: greedy). Training's own
    /// (`meta_params.epsilon`, 0.1) tells a greedy loop from bad values.
    #[arg(long, default_value_t = 0.0, value_parser = unit_interval)]
    pub meta_epsilon: f64,
    /// Each option's best network by its success rate over 100 calls in training
    /// (RUN/options/best/), instead of the networks the run ended with.
    #[arg(long)]
    pub best: bool,
    /// The agent at the run's best evaluation while training (`eval_every`; the highest mean
    /// return, the later on a tie), meta-controller and options together (RUN/best-eval/),
    /// instead of the networks the run ended with; the summary goes to RUN/best-eval/eval.json
    /// unless -o. Those evaluations play other episodes than eval's (`--seed`'s), so this
    /// measures the snapshot on episodes it was not chosen by.
    #[arg(long, conflicts_with_all = ["best", "as_trained"])]
    pub best_eval: bool,
    /// Where to write the summary (`-`: stdout) [default: RUN/eval.json; RUN/best-eval/eval.json
    /// with --best-eval].
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Play the run in another simulator than it trained in: options trained in the built-in
    /// room in the real game (`ale:montezuma_revenge`, feature `ale`), zero shot, or the game's in
    /// the room. The networks read their inputs by name; a network that sees a feature the
    /// target lacks (the room's door flags, the game's skull_y and room) is refused, so such
    /// options are trained with `[dqn] ignore_features` set to those
    #[arg(long, value_name = "ENV")]
    pub env: Option<Simulator>,
    /// Also write each episode to DIR/episode_NNN.csv, as `hsg replay` writes a demo, plus the
    /// `option` (its index in amdp.json; -1: flat) that took each action: `hsg render --env
    /// antmaze DIR/*.csv` draws the agent's paths, `hsg replay --seed <seed + NNN>` replays one.
    #[arg(long, value_name = "DIR")]
    pub trajectories: Option<PathBuf>,
    /// Print the meta-controller's greedy route too: from the start, per abstract state, the
    /// option it picks, its value, and how that option's calls from there ended in training
    /// and in this eval (eval.json holds it as `route` either way).
    #[arg(long)]
    pub route: bool,
    /// Print eval.json on stdout too.
    #[arg(long)]
    pub json: bool,
}

/// `hsg replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The simulator.
    #[arg(long, value_enum)]
    pub env: Simulator,
    /// A CSV with an `action` column (a demonstration; `-`: stdin).
    #[arg(long, value_name = "FILE")]
    pub actions: PathBuf,
    /// Seed of the simulator's reset.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The Montezuma's Revenge ROM (ale:montezuma_revenge; default: $HSG_ROM, the installed
    /// ale_py package, or ~/.cache/hsg/roms/).
    #[arg(long, value_name = "FILE")]
    pub rom: Option<PathBuf>,
    /// Output trajectory CSV [default: stdout].
    #[arg(short, long, value_name = "OUT.csv", default_value = "-", hide_default_value = true)]
    pub output: PathBuf,
}

/// `hsg render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// The simulator.
    #[arg(long, value_enum)]
    pub env: Simulator,
    /// Demonstration CSVs whose `x`, `y` trajectories to draw.
    #[arg(value_name = "DEMOS")]
    pub demos: Vec<PathBuf>,
    /// Draw the subgoals of this subgoals.json (those of factors over `x` and `y`).
    #[arg(long, value_name = "FILE")]
    pub subgoals: Option<PathBuf>,
    /// Instead, replay the actions of this CSV (`action`, or `action_0..` for antmaze) and write
    /// its frames into --output (a folder).
    #[arg(long, value_name = "FILE")]
    pub actions: Option<PathBuf>,
    /// With --actions: write every K-th frame.
    #[arg(long, default_value_t = 1, value_name = "K")]
    pub every: usize,
    /// With --actions: the episode's reset seed (antmaze demo i of `hsg demos --seed S` was
    /// reset with S * 1000 + i).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Pixels per frame pixel (room), or the picture's size in units of 80 x 60 (antmaze frames)
    /// and pixels per 0.25 m (antmaze maze).
    #[arg(long, default_value_t = 4)]
    pub scale: usize,
    /// The Montezuma's Revenge ROM (ale:montezuma_revenge).
    #[arg(long, value_name = "FILE")]
    pub rom: Option<PathBuf>,
    /// Output PNG (or folder of PNG frames with --actions).
    #[arg(short, long, value_name = "OUT")]
    pub output: PathBuf,
}

/// Parses a probability: a number in [0, 1].
fn unit_interval(text: &str) -> Result<f64, String> {
    let x: f64 = text.parse().map_err(|_| format!("\"{text}\" is not a number"))?;
    if (0.0..=1.0).contains(&x) {
        Ok(x)
    } else {
        Err(format!("{x} is outside [0, 1]"))
    }
}
