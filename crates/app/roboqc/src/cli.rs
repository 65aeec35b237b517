//! The command line: `roboqc check`, `spec init`, `config show`, `checks`, `explain`.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

const ABOUT: &str = "Data quality checks for robot-learning datasets.";

const LONG_ABOUT: &str = "\
Data quality checks for robot-learning datasets.

roboqc reads LeRobot (v2.0, v2.1, v3.0: parquet + mp4), HDF5 (robomimic, raw robosuite demos,
ALOHA/ACT, or any layout described in roboqc.toml), ROS bags (rosbag2 with MCAP or SQLite
storage, bare MCAP, ROS 1 .bag) and RLDS/TFDS (TFRecord shards), and runs per-episode checks:
frame completeness, frame indices, timestamps, topic rates and latency, camera/action sync,
NaN/Inf, joint limits, saturation, jerk, gripper actuation, idle time, duration, annotations,
metadata, and on decoded camera frames blur, exposure, black or frozen cameras. Each episode
gets PASS / WARN / FAIL, a composite score in [0, 1], and findings that say what to do.
Results are stored in a quality database (SQLite by default, or PostgreSQL) for `roboqc
history` and `roboqc show`; `roboqc watch` checks episodes as a recorder writes them.

Thresholds live in a quality spec (roboqc.toml) you version with the dataset: `roboqc spec init`
prints every key with its default.

Exit codes: 0 = nothing at or above --fail-on, 1 = something is, 2 = roboqc could not run.";

const AFTER_HELP: &str = "\
Examples:
  roboqc check path/to/dataset                    progress bar, summary table, exit 0/1/2
  roboqc check path/to/dataset --format json      the machine-readable report
  roboqc check path/to/dataset -o report.html     a report to open in a browser
  roboqc check path/to/dataset --no-media         numeric checks only, videos left alone
  roboqc check lerobot/pusht                      a Hugging Face dataset in the local cache
  roboqc check ds --episodes 3,7-9 --select T --ignore T004 --fail-on warn
  roboqc spec init > roboqc.toml                  every threshold and weight, commented
  roboqc checks                                   every check: code, name, category, one line
  roboqc explain T001                             one check's full documentation
  roboqc watch recordings/                        check each new episode as it lands
  roboqc history --by operator                    pass rates from the quality database
  roboqc show episode_000003                      every finding of one episode";

/// `roboqc`.
#[derive(Debug, Parser)]
#[command(name = "roboqc", version = env!("ROBOQC_LONG_VERSION"), about = ABOUT, long_about = LONG_ABOUT, after_help = AFTER_HELP)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Check a dataset's episodes and report PASS / WARN / FAIL per episode.
    Check(CheckArgs),
    /// The quality spec (roboqc.toml).
    #[command(subcommand)]
    Spec(SpecCommand),
    /// The resolved settings.
    #[command(subcommand)]
    Config(ConfigCommand),
    /// List every check: code, name, category, one line.
    Checks {
        /// Output format.
        #[arg(long, value_enum, default_value_t = ListFormat::Table)]
        format: ListFormat,
    },
    /// Watch a recording folder: check each new episode as soon as it is complete, print PASS /
    /// WARN / FAIL with the reasons, store the result.
    Watch(WatchArgs),
    /// Recent runs and pass rates over time, per operator, task, session or dataset, from the
    /// quality database.
    History(HistoryArgs),
    /// Every finding of one episode, and its earlier results, from the quality database.
    Show(ShowArgs),
    /// Print a shell completion script: `roboqc completions bash > ~/.local/share/bash-completion/completions/roboqc`
    /// (scripts/quickstart.sh installs it).
    #[command(hide = true)]
    Completions {
        /// The shell.
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
    /// Print the man page (roff), generated from these definitions: `roboqc man | man -l -`.
    #[command(hide = true)]
    Man,
    /// Show one check's full documentation (by code or name).
    Explain {
        /// A code such as `T001`, or a name such as `dropped_frames`.
        check: String,
        /// The spec whose settings to show (default: `$ROBOQC_SPEC`, else `./roboqc.toml`,
        /// else the built-in defaults).
        #[command(flatten)]
        spec: SpecArgs,
    },
}

/// `roboqc spec …`.
#[derive(Debug, Subcommand)]
pub enum SpecCommand {
    /// Print a commented roboqc.toml with every threshold and weight at its default.
    Init,
}

/// `roboqc config …`.
#[derive(Debug, Subcommand)]
pub enum ConfigCommand {
    /// Print the settings in force: the spec file found (or the defaults) with every value resolved.
    Show {
        /// The spec options.
        #[command(flatten)]
        spec: SpecArgs,
        /// A dataset path, to find the roboqc.toml beside it as `check` would.
        #[arg(long)]
        dataset: Option<PathBuf>,
        /// Output format.
        #[arg(long, value_enum, default_value_t = ConfigFormat::Toml)]
        format: ConfigFormat,
    },
}

/// Where the spec comes from.
#[derive(Debug, Args, Clone)]
pub struct SpecArgs {
    /// The quality spec. Default: `$ROBOQC_SPEC`, else roboqc.toml in the dataset folder, else in
    /// the current folder, else the built-in defaults.
    #[arg(long, value_name = "FILE")]
    pub spec: Option<PathBuf>,
    /// A URDF whose joint limits to check against (overrides `[dataset] urdf`).
    #[arg(long, value_name = "FILE")]
    pub urdf: Option<PathBuf>,
}

/// Which checks run and how the dataset is read: shared by `check` and `watch`.
#[derive(Debug, Args, Clone)]
pub struct SelectionArgs {
    /// Run only these checks: codes, prefixes or names, comma-separated (`T`, `T001`, `dropped_frames`).
    #[arg(long, value_delimiter = ',', value_name = "CHECKS")]
    pub select: Vec<String>,
    /// Do not run these checks (same forms as --select).
    #[arg(long, value_delimiter = ',', value_name = "CHECKS")]
    pub ignore: Vec<String>,
    /// Lowest severity that makes the exit code 1 (default: the spec's, which defaults to fail).
    #[arg(long, value_enum)]
    pub fail_on: Option<FailOn>,
    /// Read the dataset as this format instead of detecting it (detection also finds RLDS and ROS bags: rosbag2, MCAP, ROS 1 `.bag`; `[dataset] format = "rosbag"` forces those).
    #[arg(long, value_enum, default_value_t = DatasetFormat::Auto)]
    pub dataset_format: DatasetFormat,
    /// The spec options.
    #[command(flatten)]
    pub spec: SpecArgs,
}

/// `roboqc check`.
#[derive(Debug, Args)]
#[expect(
    clippy::struct_excessive_bools,
    reason = "each bool is one independent command-line flag"
)]
pub struct CheckArgs {
    /// The dataset: a LeRobot root folder (holding meta/), an HDF5 file or a folder of them, a
    /// rosbag2 folder, an .mcap or .bag file (or a folder of recordings), an RLDS folder, or a
    /// Hugging Face dataset id (`lerobot/pusht`) already in the local cache (`$HF_LEROBOT_HOME`,
    /// then the `huggingface_hub` cache; nothing is downloaded).
    pub path: PathBuf,
    /// Report format. Default: from the extension of the `-o` file (.json, .md, .html), else
    /// the table.
    #[arg(long, value_enum)]
    pub format: Option<OutputFormat>,
    /// Write the report to FILE instead of stdout (`-` is stdout); missing folders are created.
    /// `-o report.html` writes the HTML report, `-o qc.json` the JSON, `-o qc.md` Markdown.
    #[arg(long, short, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Only these episodes, by index: `3,7-9`.
    #[arg(long, value_name = "LIST")]
    pub episodes: Option<String>,
    /// Which checks run, how the dataset is read.
    #[command(flatten)]
    pub selection: SelectionArgs,
    /// Worker threads (default: one per core).
    #[arg(long, short)]
    pub jobs: Option<usize>,
    /// Never draw the progress bar.
    #[arg(long)]
    pub no_progress: bool,
    /// Decode and judge every camera frame (default: `[pixels] frames_per_camera` sampled frames
    /// per camera, in bursts of 4 spread over the episode).
    #[arg(long)]
    pub all_frames: bool,
    /// Write one thumbnail PNG per episode (first, middle and last frame of every camera) into
    /// this folder. The HTML report embeds the thumbnails without it.
    #[arg(long, value_name = "DIR")]
    pub thumbnails: Option<PathBuf>,
    /// Metadata and numeric streams only: no video is opened for decoding, and missing or
    /// damaged videos are not findings. Every other check and read problem is reported as usual
    /// (a dataset copied without its videos, a quick numeric pass).
    #[arg(long, conflicts_with_all = ["all_frames", "thumbnails"])]
    pub no_media: bool,
    /// The quality database the results are stored in.
    #[command(flatten)]
    pub db: DbArgs,
    /// Do not store the results in the quality database.
    #[arg(long, conflicts_with = "db")]
    pub no_db: bool,
}

/// `roboqc watch`.
#[derive(Debug, Args)]
pub struct WatchArgs {
    /// The recording folder: a LeRobot dataset root, a folder of HDF5 files, a folder of
    /// rosbag2 recordings. It may not exist yet.
    pub dir: PathBuf,
    /// An episode's files must be unchanged this long before it is checked.
    #[arg(long, default_value_t = 0.3, value_name = "SECS")]
    pub settle_secs: f64,
    /// How long an episode waits for a file it refers to but that is not there yet (videos
    /// encoded after the parquet, a bag's metadata.yaml) before it is checked anyway.
    #[arg(long, default_value_t = 30.0, value_name = "SECS")]
    pub grace_secs: f64,
    /// Rescan the folder at least this often, events or not.
    #[arg(long, default_value_t = 2.0, value_name = "SECS")]
    pub rescan_secs: f64,
    /// Check what is there and complete, then exit (no watching). The exit code is as for
    /// `check`.
    #[arg(long)]
    pub once: bool,
    /// Run this shell command after each failing episode (`$ROBOQC_VERDICT`, `$ROBOQC_EPISODE`,
    /// `$ROBOQC_REASON`, `$ROBOQC_SCORE`, `$ROBOQC_SOURCE`, `$ROBOQC_TASK` are set).
    #[arg(long, value_name = "CMD")]
    pub on_fail: Option<String>,
    /// Run this shell command after each episode with warnings.
    #[arg(long, value_name = "CMD")]
    pub on_warn: Option<String>,
    /// Run this shell command after each passing episode.
    #[arg(long, value_name = "CMD")]
    pub on_pass: Option<String>,
    /// Do not ring the terminal bell on a failing episode.
    #[arg(long)]
    pub no_bell: bool,
    /// How many reasons to print under each verdict.
    #[arg(long, default_value_t = 3, value_name = "N")]
    pub reasons: usize,
    /// Which checks run, how the folder is read (`--fail-on` sets the exit code of `--once`).
    #[command(flatten)]
    pub selection: SelectionArgs,
    /// The quality database.
    #[command(flatten)]
    pub db: DbArgs,
    /// Do not store the results.
    #[arg(long, conflicts_with = "db")]
    pub no_db: bool,
}

/// `roboqc history`.
#[derive(Debug, Args)]
pub struct HistoryArgs {
    /// Only this dataset.
    #[arg(long, value_name = "PATH")]
    pub dataset: Option<PathBuf>,
    /// Only results since: a duration (`7d`, `12h`) or a date (`2026-12-01`).
    #[arg(long, value_name = "WHEN")]
    pub since: Option<String>,
    /// Group the pass rate by this.
    #[arg(long, value_enum, default_value_t = GroupByArg::Day)]
    pub by: GroupByArg,
    /// How many recent runs to list.
    #[arg(long, default_value_t = 10)]
    pub runs: usize,
    /// Output format.
    #[arg(long, value_enum, default_value_t = ListFormat::Table)]
    pub format: ListFormat,
    /// The quality database.
    #[command(flatten)]
    pub db: DbArgs,
}

/// `--by` values.
#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum GroupByArg {
    /// UTC day of the first check.
    Day,
    /// Operator.
    Operator,
    /// Task.
    Task,
    /// Recording session.
    Session,
    /// Dataset.
    Dataset,
}

/// `roboqc show`.
#[derive(Debug, Args)]
pub struct ShowArgs {
    /// The episode: its id (`episode_000003`, `demo_3`) or its index.
    pub episode: String,
    /// The dataset it belongs to (default: the one that has it and was checked last).
    #[arg(long, value_name = "PATH")]
    pub dataset: Option<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = ListFormat::Table)]
    pub format: ListFormat,
    /// The quality database.
    #[command(flatten)]
    pub db: DbArgs,
}

/// Report formats.
#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum OutputFormat {
    /// Tables for a terminal.
    Table,
    /// The versioned JSON report (docs/report-schema.md).
    Json,
    /// Markdown for CI job summaries.
    Markdown,
    /// One self-contained HTML page: summary, sortable episode table, every finding with its
    /// hint, thumbnails and a plot of the signal around each flagged window.
    Html,
}

/// Formats for `roboqc checks`.
#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum ListFormat {
    /// A table.
    Table,
    /// JSON.
    Json,
}

/// Formats for `roboqc config show`.
#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum ConfigFormat {
    /// TOML, as in roboqc.toml.
    Toml,
    /// JSON.
    Json,
}

/// `--fail-on` values.
#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum FailOn {
    /// Any finding, even info.
    Info,
    /// Warnings and failures.
    Warn,
    /// Failures only.
    Fail,
}

/// `--dataset-format` values.
/// Where results go: `--db URL` (or `$ROBOQC_DB`), or the default SQLite file.
#[derive(Debug, Clone, Args)]
pub struct DbArgs {
    /// The quality database: a SQLite file path, or a `postgres://USER:PASSWORD@HOST/DB` URL.
    /// Default: `$ROBOQC_DB`, else `$XDG_DATA_HOME/roboqc/roboqc.db` (~/.local/share/roboqc/roboqc.db).
    #[arg(long, value_name = "URL")]
    pub db: Option<String>,
}

impl DbArgs {
    /// The pipeline's view of the choice.
    pub fn choice(&self) -> roboqc_pipeline::DbChoice {
        roboqc_pipeline::DbChoice {
            db: self.db.clone(),
        }
    }
}

impl SpecArgs {
    /// The pipeline's view of the choice.
    pub fn choice(&self) -> roboqc_pipeline::SpecChoice {
        roboqc_pipeline::SpecChoice {
            spec: self.spec.clone(),
            urdf: self.urdf.clone(),
        }
    }
}

impl SelectionArgs {
    /// The pipeline's options for these arguments.
    pub fn check_options(&self) -> roboqc_pipeline::CheckOptions {
        use roboqc_checks::Severity;
        use roboqc_formats::FormatChoice;
        roboqc_pipeline::CheckOptions {
            select: self.select.clone(),
            ignore: self.ignore.clone(),
            fail_on: self.fail_on.map(|fail_on| match fail_on {
                FailOn::Info => Severity::Info,
                FailOn::Warn => Severity::Warn,
                FailOn::Fail => Severity::Fail,
            }),
            format: match self.dataset_format {
                DatasetFormat::Auto => FormatChoice::Auto,
                DatasetFormat::Lerobot => FormatChoice::LeRobot,
                DatasetFormat::Hdf5 => FormatChoice::Hdf5,
                DatasetFormat::Rlds => FormatChoice::Rlds,
                DatasetFormat::Rosbag => FormatChoice::Rosbag,
            },
            spec: self.spec.choice(),
        }
    }
}

#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum DatasetFormat {
    /// Detect from the path.
    Auto,
    /// LeRobot.
    Lerobot,
    /// HDF5.
    Hdf5,
    /// RLDS / TFDS (TFRecord shards).
    Rlds,
    /// ROS bags: rosbag2 (MCAP or SQLite), bare MCAP, ROS 1 .bag.
    Rosbag,
}
