//! The command line's own parts: its grammar (`args`), the flags turned into the library's typed
//! requests, the progress display and the one-line messages.

pub mod args;

use std::path::Path;
use std::process::ExitCode;
use std::time::Duration;

use args::{FrameArgs, ModelArgs, WorkArgs, wanted_aovs};
use clap::error::{ContextKind, ContextValue, ErrorFormatter, ErrorKind};
use impasto::budget::Budget;
use impasto::render::FrameOutputs;
use impasto::scene::{Input, Overrides};
use impasto::{Error, Scene};

impl ModelArgs {
    /// The scene or mesh `input` with these overrides, `flags` (scene keys a command's own flags
    /// set: the `KEY=VALUE` and the flag) and the image size.
    pub fn scene(
        &self,
        input: &Path,
        mut flags: Vec<(String, String)>,
        size: (Option<u32>, Option<u32>),
    ) -> Result<Scene, Error> {
        if let Some(p) = &self.palette {
            flags.push((format!("palette={p}"), format!("--palette {p}")));
        }
        let overrides = Overrides {
            sets: self.sets.clone(),
            flags,
            width: size.0,
            height: size.1,
            seed: self.seed,
            up: self.up,
        };
        match Input::of(input)? {
            Input::Mesh => Scene::for_mesh(input, &overrides),
            Input::Scene => Scene::load_with(input, &overrides),
        }
    }

    /// The budget `--max-particles` sets, with the memory this machine has.
    pub fn budget(&self) -> Budget {
        Budget::new(self.max_particles)
    }
}

impl FrameArgs {
    /// How the frames are written, as the flags say.
    pub fn outputs(&self) -> FrameOutputs {
        FrameOutputs {
            depth: self.depth.into(),
            aovs: wanted_aovs(&self.aov),
            aov_file: self.aov_file,
            linear: self.linear,
        }
    }
}

impl WorkArgs {
    /// The worker threads `--threads` asks for (0 or absent: every core).
    pub fn pool(&self) -> Result<rayon::ThreadPool, Error> {
        rayon::ThreadPoolBuilder::new()
            .num_threads(self.threads.unwrap_or(0))
            .build()
            .map_err(|e| Error::Usage(format!("--threads: {e}")))
    }
}

/// The progress display on stderr: a spinner naming the stage, hidden with `-q` (and by
/// indicatif when stderr is not a terminal).
pub fn spinner(quiet: bool) -> indicatif::ProgressBar {
    if quiet {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new_spinner();
    bar.enable_steady_tick(Duration::from_millis(120));
    bar
}

/// A progress bar of `length` units named by `unit` (`frames`, `texel rows`), hidden with `-q`.
pub fn bar(quiet: bool, length: u64, unit: &str) -> indicatif::ProgressBar {
    if quiet {
        return indicatif::ProgressBar::hidden();
    }
    let template = format!("{{bar:30}} {{pos}}/{{len}} {unit}, {{msg}}{{eta}} left");
    indicatif::ProgressBar::new(length)
        .with_style(indicatif::ProgressStyle::with_template(&template).expect("a valid template"))
}

/// Stage times for a summary line: `load 1.20s, bvh 0.30s, …`.
pub fn stage_times(timings: &[(&'static str, Duration)]) -> String {
    timings
        .iter()
        .map(|(name, d)| format!("{name} {:.2}s", d.as_secs_f32()))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Formats a parse error as one line in words, from clap's own record of it (the flag, the
/// value, what was expected), with no usage block: every bad input ends the same way.
pub struct OneLine;

impl ErrorFormatter for OneLine {
    fn format_error(error: &clap::error::Error<Self>) -> clap::builder::StyledStr {
        let text = |kind| match error.get(kind) {
            Some(ContextValue::String(s)) => Some(s.clone()),
            Some(ContextValue::Strings(v)) => Some(v.join(", ")),
            _ => None,
        };
        // clap names an argument `--frames <FRAMES>`; the flag alone reads better in a sentence.
        let arg = text(ContextKind::InvalidArg).map(|a| a.split(' ').next().unwrap_or_default().to_string());
        let arg = arg.unwrap_or_default();
        let value = text(ContextKind::InvalidValue).unwrap_or_default();
        let suggestion = text(ContextKind::SuggestedArg)
            .or_else(|| text(ContextKind::SuggestedValue))
            .or_else(|| text(ContextKind::SuggestedSubcommand))
            .map_or_else(String::new, |s| format!(" (did you mean {s}?)"));
        let message = match error.kind() {
            ErrorKind::ValueValidation => {
                let why = std::error::Error::source(error).map_or_else(String::new, |e| e.to_string());
                format!("{arg} {value}: {why}")
            }
            ErrorKind::InvalidValue => match text(ContextKind::ValidValue) {
                Some(valid) if value.is_empty() => format!("{arg} needs a value: one of {valid}"),
                Some(valid) => format!("{arg} {value}: expected one of {valid}{suggestion}"),
                None => format!("{arg} needs a value"),
            },
            ErrorKind::UnknownArgument => format!("unexpected argument {arg}{suggestion}"),
            ErrorKind::InvalidSubcommand => {
                let name = text(ContextKind::InvalidSubcommand).unwrap_or_default();
                format!("{name}: no such command{suggestion}; `impasto --help` lists them")
            }
            ErrorKind::MissingRequiredArgument => format!("{arg} is required; `--help` shows how to give it"),
            ErrorKind::ArgumentConflict => {
                let prior = text(ContextKind::PriorArg).unwrap_or_default();
                format!("{arg} cannot be used with {prior}")
            }
            kind => {
                let what = kind.as_str().unwrap_or("bad arguments");
                match arg.is_empty() {
                    true => what.to_string(),
                    false => format!("{arg}: {what}"),
                }
            }
        };
        format!("error: {}\n", impasto::error::one_line(&message)).into()
    }
}

/// Prints `--help` and `--version` (and the help of a bare `impasto`) on stdout with exit 0; any
/// other parse error is one `error: …` line with exit 1, as every other bad input.
pub fn parse_error(error: clap::Error) -> ExitCode {
    if matches!(
        error.kind(),
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        print!("{}", error.render());
        return ExitCode::SUCCESS;
    }
    eprint!("{}", error.apply::<OneLine>().render());
    ExitCode::FAILURE
}
