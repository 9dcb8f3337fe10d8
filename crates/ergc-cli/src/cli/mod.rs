//! Argument parsing and the commands. Exit status: 0 clean (warnings allowed), 1 errors in the
//! input, 2 usage errors, 3 a run that completed but is unsafe or violates its spec (and, for
//! `ergc monitor`, a trace that violates the spec).

//!
//! Each command is one file that parses nothing itself and imports no other command: it calls
//! the library ([`ergc::pipeline`]) and prints or writes what comes back. Shared plumbing:
//! [`session`] (files, diagnostics, exit status), [`output`] (safe writes), [`args`] (the
//! argument groups several commands flatten in).

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

#[macro_use]
mod print;
mod args;
mod check;
mod compare;
mod compile;
mod editor;
mod interrupt;
mod monitor;
mod output;
mod session;
pub(crate) use session::MAX_INPUT_BYTES;
mod simulate;
mod sweep;
mod tune;

use args::{Destination, Outputs, Params};
use ergc::check::typed::Controller;
use ergc::diagnostics::{Files, MessageFormat};
use session::Session;

#[derive(Parser)]
#[command(name = "ergc", version, about = "Safety-critical robot missions in Signal Temporal Logic: check, compile, simulate, monitor.")]
struct Cli {
    /// How to print diagnostics.
    #[arg(long, global = true, value_enum, default_value_t = MessageFormatArg::Human)]
    message_format: MessageFormatArg,
    /// When to colour diagnostics.
    #[arg(long, global = true, value_enum, default_value_t = Color::Auto)]
    color: Color,
    #[command(subcommand)]
    command: Command,
}

/// `--message-format`: the library's [`MessageFormat`] as a command-line value.
#[derive(Clone, Copy, ValueEnum)]
enum MessageFormatArg {
    /// rustc-style with source excerpts.
    Human,
    /// `file:line:col: error[CODE]: message`.
    Short,
    /// One JSON object per line (schema in `docs/schema/diagnostic.schema.json`).
    Json,
}

impl From<MessageFormatArg> for MessageFormat {
    fn from(f: MessageFormatArg) -> Self {
        match f {
            MessageFormatArg::Human => MessageFormat::Human,
            MessageFormatArg::Short => MessageFormat::Short,
            MessageFormatArg::Json => MessageFormat::Json,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum Color {
    Auto,
    Always,
    Never,
}

#[derive(Subcommand)]
enum Command {
    /// Parse and check mission files.
    Check {
        /// The files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        #[command(flatten)]
        params: Params,
    },
    /// Compile a mission to its time-varying CBFs and controller configuration.
    Compile {
        /// The mission file.
        file: PathBuf,
        /// Output form of the program.
        #[arg(long, value_enum, default_value_t = Emit::Text)]
        emit: Emit,
        #[command(flatten)]
        params: Params,
    },
    /// Simulate the ERG-guided CBF closed loop and report satisfaction and safety.
    Simulate {
        /// The mission file.
        file: PathBuf,
        #[command(flatten)]
        outputs: Outputs,
        /// Report format on standard output.
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
        #[command(flatten)]
        params: Params,
        /// The controller to run (default: the file's `simulate { controller }`, else erg).
        #[arg(long, value_parser = controller_parser())]
        controller: Option<Controller>,
        /// Write every N-th sample to trace.csv (and vehicle.csv), and the last; the report, its
        /// numbers and report.html use every sample.
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..), conflicts_with_all = ["trace_dt", "perturb"])]
        trace_every: Option<u64>,
        /// Write trace.csv's samples S seconds apart: the first at or after each multiple of S
        /// (from the first sample), and the last; the report and report.html use every sample.
        #[arg(long, value_name = "S", value_parser = args::parse_trace_dt, conflicts_with = "perturb")]
        trace_dt: Option<f64>,
        #[command(flatten)]
        perturb: args::PerturbArgs,
        /// Draw the SVG figures for print at this width: millimetres (`88`, `88mm`) or inches
        /// (`3.5in`), 60–400 mm; fonts print at 7 pt or more, lines at 0.5 pt or more
        /// (docs/reports.md#figures-for-a-paper). Default: sized for the screen. A perturbed
        /// run draws no figures.
        #[arg(long, value_name = "WIDTH", value_parser = args::parse_figure_width, conflicts_with = "perturb")]
        figure_width: Option<f64>,
    },
    /// Run every controller the file declares (ERG, and HOCBF with a `hocbf` block) side by side.
    Compare {
        /// The mission file.
        file: PathBuf,
        #[command(flatten)]
        outputs: Outputs,
        #[command(flatten)]
        params: Params,
        #[command(flatten)]
        figure: args::FigureArgs,
    },
    /// Run a mission over a grid of `param` values, in parallel; write sweep.csv and sweep.svg.
    /// `ergc sweep merge DIR…` joins the shards of one sweep into its sweep.csv.
    #[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
    Sweep {
        #[command(subcommand)]
        action: Option<SweepAction>,
        /// The mission file.
        #[arg(required = true)]
        file: Option<PathBuf>,
        /// A swept param: NAME=LO:HI:STEPS or NAME=V1,V2,… (repeatable: a grid, first outermost).
        #[arg(long = "param", value_parser = args::parse_param_grid, required = true)]
        params: Vec<ergc::pipeline::ParamGrid>,
        /// Which controllers to run.
        #[arg(long, value_parser = sweep::controller_set_parser(), default_value = "both")]
        controller: ergc::pipeline::ControllerSet,
        /// HOCBF gains to try, e.g. 0.5,1,2,4: every (alpha1, alpha2) pair of the list.
        #[arg(long, value_parser = args::parse_alpha_grid)]
        alpha_grid: Option<args::AlphaGrid>,
        /// Run only slice i of N (contiguous), or `auto`: the Slurm array task's slice. A shard's
        /// sweep.csv starts with a line naming the shard and the grid; `ergc sweep merge` joins them.
        #[arg(long, value_parser = args::parse_shard)]
        shard: Option<args::ShardArg>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        jobs: Option<usize>,
        #[command(flatten)]
        destination: Destination,
    },
    /// Tune the feedback gains by gradient descent on the tracking loss (the paper's DiffTune).
    Tune {
        /// The mission file.
        file: PathBuf,
        /// Gradient steps (default: the `tune` block's, else 20).
        #[arg(long)]
        iterations: Option<usize>,
        /// Relative step length (default: the `tune` block's, else 0.05).
        #[arg(long)]
        step: Option<f64>,
        /// Compare the sensitivity gradient with central finite differences and stop.
        #[arg(long)]
        check_gradient: bool,
        /// With --check-gradient: truncate the mission to this horizon (s) and sum the whole run.
        #[arg(long, requires = "check_gradient")]
        horizon: Option<f64>,
        /// With --check-gradient: relative finite-difference step h/max(|θ_i|, 1).
        #[arg(long, requires = "check_gradient", default_value_t = 1e-6)]
        fd_step: f64,
        /// Tune even when the run at the mission's own gains is not safe (refused otherwise).
        #[arg(long)]
        from_unsafe: bool,
        /// Tune even when the gradient check at the start finds the sensitivities disagreeing
        /// with the loss's central differences (refused otherwise, E0429; then warned, W0429).
        #[arg(long)]
        force_gradient: bool,
        /// Plain normalised gradient descent, the paper's iteration: take every stable step, even
        /// one that raises the loss (by default a step is halved until the true loss falls;
        /// docs/method.md#tuning).
        #[arg(long)]
        no_line_search: bool,
        /// Write the mission with the best iterate's gains to this file (formatted, comments
        /// kept; an existing file only with --force).
        #[arg(long, value_name = "FILE")]
        write: Option<PathBuf>,
        #[command(flatten)]
        outputs: Outputs,
        #[command(flatten)]
        params: Params,
    },
    /// Evaluate a spec's robustness and satisfaction on a recorded trace (CSV).
    Monitor {
        /// The spec (a monitor file with `signal`s, or a mission); omitted with `--formula`.
        #[arg(required_unless_present = "formula", conflicts_with = "formula")]
        file: Option<PathBuf>,
        /// A formula to monitor instead of a file's spec, over the trace's columns (every one but
        /// `t`/`time`), e.g. 'G[0:5] (x > 0)'.
        #[arg(long)]
        formula: Option<String>,
        /// The trace: a header row with `t` or `time` and one column per signal (`-`: standard
        /// input, the default with `--follow`).
        #[arg(long, required_unless_present = "follow")]
        trace: Option<PathBuf>,
        /// Output format (with `--follow`: always JSON lines).
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
        /// Also print the spec's robustness signal over time.
        #[arg(long)]
        signal: bool,
        /// The discrete-time semantics: ergc's, or rtamt 0.4's half-open until/since and
        /// |a − b| iff/xor (docs/semantics.md#the-rtamt-semantics).
        #[arg(long, value_enum, default_value_t = SemanticsArg::Ergc)]
        semantics: SemanticsArg,
        /// Read the samples as they arrive (standard input, or a growing file) and print the
        /// spec's verdict at each sample as a JSON line as soon as it is final.
        #[arg(long)]
        follow: bool,
        /// With `--follow` on a file: end the trace after this many seconds without a new line
        /// (default: follow until interrupted; standard input ends at end of file).
        #[arg(long, requires = "follow")]
        idle_timeout: Option<f64>,
    },
    /// Rewrite mission files in the canonical layout (comments kept), or check that they are.
    Fmt {
        /// The files to rewrite in place (`-`: standard input to standard output).
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Write nothing; print a diff for each file that is not formatted and exit with 1.
        #[arg(long)]
        check: bool,
    },
    /// Run the language server (LSP over standard input and output) for editors.
    Lsp,
    /// Print the long explanation of a diagnostic code.
    Explain {
        /// A code such as E0301.
        code: String,
    },
    /// Show an intermediate representation.
    Debug {
        /// Which one.
        #[arg(value_enum)]
        what: DebugWhat,
        /// The file.
        file: PathBuf,
    },
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum Emit {
    /// A readable summary.
    Text,
    /// JSON.
    Json,
    /// YAML.
    Yaml,
}

/// `--controller NAME`: the names and descriptions of [`Controller::ALL`], read by
/// `Controller`'s one parser (`FromStr`).
fn controller_parser() -> impl clap::builder::TypedValueParser<Value = Controller> {
    use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
    PossibleValuesParser::new(Controller::ALL.map(|c| PossibleValue::new(c.name()).help(c.description())))
        .try_map(|s| s.parse::<Controller>())
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum SemanticsArg {
    /// ergc's (docs/semantics.md).
    Ergc,
    /// rtamt 0.4's discrete-time semantics.
    Rtamt,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Format {
    /// Human-readable.
    Text,
    /// JSON.
    Json,
}

/// The subcommands of `ergc sweep`.
#[derive(Subcommand)]
enum SweepAction {
    /// Join the shards of one sweep (`ergc sweep --shard i/N`, one output directory each) into
    /// the sweep.csv the sweep writes without `--shard`; refuses missing, repeated or foreign shards.
    Merge {
        /// The shards' output directories (or their sweep.csv files), in any order.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        #[command(flatten)]
        destination: Destination,
    },
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum DebugWhat {
    /// The parsed syntax tree.
    Ast,
    /// The checked mission.
    Typed,
}

/// Runs the command line.
pub fn run() -> ExitCode {
    let cli = Cli::parse();
    interrupt::install();
    let color = match cli.color {
        Color::Always => true,
        Color::Never => false,
        Color::Auto => std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none(),
    };
    let mut session = Session { files: Files::default(), format: cli.message_format.into(), color, errors: 0 };
    match cli.command {
        Command::Check { files, params } => check::check(&mut session, &files, &params.params),
        Command::Compile { file, emit, params } => compile::compile(&mut session, &file, emit, &params.params),
        Command::Simulate { file, outputs, format, params, controller, trace_every, trace_dt, perturb, figure_width } => {
            let trace = match (trace_every, trace_dt) {
                (Some(n), _) => ergc::report::csv::Thinning::Every(usize::try_from(n).unwrap_or(usize::MAX)),
                (None, Some(s)) => ergc::report::csv::Thinning::Dt(s),
                (None, None) => ergc::report::csv::Thinning::All,
            };
            let args = simulate::SimulateArgs {
                outputs,
                json: format == Format::Json,
                controller,
                trace,
                figure: args::FigureArgs { figure_width }.size(),
            };
            match perturb.perturb {
                Some(_) => simulate::perturb(&mut session, &file, args, perturb, &params.params),
                None => simulate::simulate(&mut session, &file, args, &params.params),
            }
        }
        Command::Tune {
            file,
            iterations,
            step,
            check_gradient,
            horizon,
            fd_step,
            from_unsafe,
            force_gradient,
            no_line_search,
            write,
            outputs,
            params,
        } => tune::tune(
            &mut session,
            &file,
            tune::TuneArgs {
                iterations,
                step,
                check_gradient,
                horizon,
                fd_step,
                from_unsafe,
                force_gradient,
                no_line_search,
                write,
                outputs,
            },
            &params.params,
        ),
        Command::Compare { file, outputs, params, figure } => compare::compare(&mut session, &file, outputs, &params.params, figure.size()),
        Command::Sweep { action: Some(SweepAction::Merge { dirs, destination }), .. } => sweep::merge(&mut session, &dirs, destination),
        Command::Sweep { action: None, file, params, controller, alpha_grid, shard, jobs, destination } => sweep::sweep(
            &mut session,
            file.as_deref().unwrap_or(std::path::Path::new("")),
            sweep::SweepArgs { params, controllers: controller, alpha_grid: alpha_grid.map(|a| a.0), shard, jobs, destination },
        ),
        Command::Monitor { file, formula, trace, format, signal, semantics, follow, idle_timeout } => {
            let semantics = match semantics {
                SemanticsArg::Ergc => ergc::monitor::Semantics::Ergc,
                SemanticsArg::Rtamt => ergc::monitor::Semantics::Rtamt,
            };
            let args = monitor::MonitorArgs { file, formula, trace, json: format == Format::Json, signal, semantics, follow, idle_timeout };
            monitor::monitor(&mut session, &args)
        }
        Command::Fmt { files, check } => editor::fmt(&mut session, &files, check),
        Command::Lsp => editor::lsp(),
        Command::Explain { code } => check::explain(&code),
        Command::Debug { what, file } => check::debug(&mut session, what, &file),
    }
}
