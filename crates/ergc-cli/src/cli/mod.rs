//! Argument parsing and the commands. Exit status: 0 clean (warnings allowed), 1 errors in the
//! input, 2 usage errors, 3 a run that completed but is unsafe or violates its spec (and, for
//! `ergc monitor`, a trace that violates the spec).

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

mod compare;
mod editor;
mod output;
mod run;
mod sweep;
mod tune;

use ergc::check::CheckOptions;
use ergc::diagnostics::{Code, Diagnostic, Files, MessageFormat};
use ergc::pipeline::{front_end_bytes, FrontEnd};

/// Largest input file accepted (bytes).
pub const MAX_INPUT_BYTES: u64 = 64 * 1024 * 1024;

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
        /// Override a `param`: NAME=VALUE (repeatable).
        #[arg(long = "param", value_parser = parse_override)]
        params: Vec<(String, f64)>,
    },
    /// Compile a mission to its time-varying CBFs and controller configuration.
    Compile {
        /// The mission file.
        file: PathBuf,
        /// Output form of the program.
        #[arg(long, value_enum, default_value_t = Emit::Text)]
        emit: Emit,
        /// Override a `param`: NAME=VALUE (repeatable).
        #[arg(long = "param", value_parser = parse_override)]
        params: Vec<(String, f64)>,
    },
    /// Simulate the ERG-guided CBF closed loop and report satisfaction and safety.
    Simulate {
        /// The mission file.
        file: PathBuf,
        /// Output directory (default `runs/<mission>/`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite existing outputs.
        #[arg(long)]
        force: bool,
        /// Do not write any file; print the report only.
        #[arg(long)]
        no_write: bool,
        /// Report format on standard output.
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
        /// Override a `param`: NAME=VALUE (repeatable).
        #[arg(long = "param", value_parser = parse_override)]
        params: Vec<(String, f64)>,
        /// The controller to run (default: the file's `simulate { controller }`, else erg).
        #[arg(long, value_enum)]
        controller: Option<ControllerArg>,
    },
    /// Run every controller the file declares (ERG, and HOCBF with a `hocbf` block) side by side.
    Compare {
        /// The mission file.
        file: PathBuf,
        /// Output directory (default `runs/<mission>/`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite existing outputs.
        #[arg(long)]
        force: bool,
        /// Do not write any file; print the table only.
        #[arg(long)]
        no_write: bool,
        /// Override a `param`: NAME=VALUE (repeatable).
        #[arg(long = "param", value_parser = parse_override)]
        params: Vec<(String, f64)>,
    },
    /// Run a mission over a grid of `param` values, in parallel; write sweep.csv and sweep.svg.
    Sweep {
        /// The mission file.
        file: PathBuf,
        /// A swept param: NAME=LO:HI:STEPS or NAME=V1,V2,… (repeatable: a grid, first outermost).
        #[arg(long = "param", value_parser = sweep::parse_param_grid, required = true)]
        params: Vec<sweep::ParamGrid>,
        /// Which controllers to run.
        #[arg(long, value_enum, default_value_t = sweep::ControllerSet::Both)]
        controller: sweep::ControllerSet,
        /// HOCBF gains to try, e.g. 0.5,1,2,4: every (alpha1, alpha2) pair of the list.
        #[arg(long, value_parser = sweep::parse_alpha_grid)]
        alpha_grid: Option<sweep::AlphaGrid>,
        /// Run only slice i of N (contiguous; shard 0 writes the CSV header).
        #[arg(long, value_parser = sweep::parse_shard)]
        shard: Option<(usize, usize)>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Output directory (default `runs/<mission>_sweep/`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite existing outputs.
        #[arg(long)]
        force: bool,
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
        /// Output directory (default `runs/<mission>/tune/`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite existing outputs.
        #[arg(long)]
        force: bool,
        /// Do not write any file.
        #[arg(long)]
        no_write: bool,
        /// Override a `param`: NAME=VALUE (repeatable).
        #[arg(long = "param", value_parser = parse_override)]
        params: Vec<(String, f64)>,
    },
    /// Evaluate a spec's robustness and satisfaction on a recorded trace (CSV).
    Monitor {
        /// The spec (a monitor file with `signal`s, or a mission).
        file: PathBuf,
        /// The trace: a header row with `t` or `time` and one column per signal.
        #[arg(long)]
        trace: PathBuf,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
        /// Also print the spec's robustness signal over time.
        #[arg(long)]
        signal: bool,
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

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ControllerArg {
    /// The ERG-guided CBF.
    Erg,
    /// The HOCBF baseline.
    Hocbf,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Format {
    /// Human-readable.
    Text,
    /// JSON.
    Json,
}

#[derive(Clone, Copy, ValueEnum)]
enum DebugWhat {
    /// The parsed syntax tree.
    Ast,
    /// The checked mission.
    Typed,
}

fn parse_override(s: &str) -> Result<(String, f64), String> {
    let (name, value) = s.split_once('=').ok_or_else(|| format!("expected NAME=VALUE, found `{s}`"))?;
    let v: f64 = value.trim().parse().map_err(|_| format!("`{value}` is not a number"))?;
    if !v.is_finite() {
        return Err(format!("`{value}` is not finite"));
    }
    Ok((name.trim().to_string(), v))
}

/// Shared state of a command: the files read and how to print.
pub(crate) struct Session {
    pub(crate) files: Files,
    pub(crate) format: MessageFormat,
    pub(crate) color: bool,
    pub(crate) errors: usize,
}

impl Session {
    pub(crate) fn emit(&mut self, diagnostics: &[Diagnostic]) {
        self.errors += diagnostics.iter().filter(|d| d.severity == ergc::diagnostics::Severity::Error).count();
        let text = self.files.render(diagnostics, self.format, self.color);
        eprint!("{text}");
    }

    /// Reads a mission file (size limit, regular file), adding it to `files`.
    pub(crate) fn read(&mut self, path: &Path) -> Result<(u32, Vec<u8>), Diagnostic> {
        let problem = |what: String| Diagnostic::error(Code::E0105, format!("cannot use `{}`: {what}", path.display()));
        let meta = std::fs::metadata(path).map_err(|e| problem(e.to_string()))?;
        if !meta.is_file() {
            return Err(problem("not a regular file".into()));
        }
        if meta.len() > MAX_INPUT_BYTES {
            return Err(problem(format!("{} bytes is over the {} MiB input limit", meta.len(), MAX_INPUT_BYTES >> 20)));
        }
        let bytes = std::fs::read(path).map_err(|e| problem(e.to_string()))?;
        // Valid UTF-8 (the common case) is checked by the fast validator and copied once; the
        // lossy decoder, several times slower on a 50 MB trace, only runs on invalid input.
        let text = match std::str::from_utf8(&bytes) {
            Ok(text) => text.to_owned(),
            Err(_) => String::from_utf8_lossy(&bytes).into_owned(),
        };
        let id = self.files.add(path.display().to_string(), text);
        Ok((id, bytes))
    }

    /// Reads and checks one file, printing its diagnostics.
    pub(crate) fn front_end(&mut self, path: &Path, overrides: &[(String, f64)]) -> Option<(FrontEnd, u32)> {
        let (id, bytes) = match self.read(path) {
            Ok(x) => x,
            Err(d) => {
                self.emit(&[d]);
                return None;
            }
        };
        let name = path.file_stem().map_or_else(|| "mission".to_string(), |s| s.to_string_lossy().into_owned());
        let fe = front_end_bytes(id, &bytes, &CheckOptions { name, overrides: overrides.to_vec() });
        self.emit(&fe.diagnostics);
        Some((fe, id))
    }

    pub(crate) fn status(&self) -> ExitCode {
        if self.errors > 0 {
            ExitCode::from(1)
        } else {
            ExitCode::SUCCESS
        }
    }
}

/// Runs the command line.
pub fn run() -> ExitCode {
    let cli = Cli::parse();
    let color = match cli.color {
        Color::Always => true,
        Color::Never => false,
        Color::Auto => std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none(),
    };
    let mut session = Session { files: Files::default(), format: cli.message_format.into(), color, errors: 0 };
    match cli.command {
        Command::Check { files, params } => {
            for path in &files {
                if let Some((fe, _)) = session.front_end(path, &params) {
                    if !fe.has_errors() && session.format == MessageFormat::Human {
                        println!("{}: ok", path.display());
                    }
                }
            }
            session.status()
        }
        Command::Compile { file, emit, params } => run::compile(&mut session, &file, emit, &params),
        Command::Simulate { file, out, force, no_write, format, params, controller } => {
            let controller = controller.map(|c| match c {
                ControllerArg::Erg => ergc::check::typed::Controller::Erg,
                ControllerArg::Hocbf => ergc::check::typed::Controller::Hocbf,
            });
            run::simulate(
                &mut session,
                &file,
                run::SimulateArgs { out, force, no_write, json: format == Format::Json, controller },
                &params,
            )
        }
        Command::Tune { file, iterations, step, check_gradient, horizon, fd_step, out, force, no_write, params } => tune::tune(
            &mut session,
            &file,
            tune::TuneArgs { iterations, step, check_gradient, horizon, fd_step, out, force, no_write },
            &params,
        ),
        Command::Compare { file, out, force, no_write, params } => {
            compare::compare(&mut session, &file, compare::CompareArgs { out, force, no_write }, &params)
        }
        Command::Sweep { file, params, controller, alpha_grid, shard, jobs, out, force } => sweep::sweep(
            &mut session,
            &file,
            sweep::SweepArgs { params, controllers: controller, alpha_grid: alpha_grid.map(|a| a.0), shard, jobs, out, force },
        ),
        Command::Monitor { file, trace, format, signal } => run::monitor(&mut session, &file, &trace, format == Format::Json, signal),
        Command::Fmt { files, check } => editor::fmt(&mut session, &files, check),
        Command::Lsp => editor::lsp(),
        Command::Explain { code } => match code.parse::<Code>() {
            Ok(c) => {
                print!("{}", c.explanation());
                ExitCode::SUCCESS
            }
            Err(()) => {
                eprintln!("error: `{code}` is not an ergc diagnostic code (see docs/errors/README.md)");
                ExitCode::from(2)
            }
        },
        Command::Debug { what, file } => {
            let Some((fe, _)) = session.front_end(&file, &[]) else {
                return session.status();
            };
            let json = match what {
                DebugWhat::Ast => fe.ast.as_ref().map(serde_json::to_string_pretty),
                DebugWhat::Typed => fe.mission.as_ref().map(serde_json::to_string_pretty),
            };
            if let Some(Ok(text)) = json {
                println!("{text}");
            }
            session.status()
        }
    }
}
