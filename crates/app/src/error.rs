//! What a job reports when it stops: the kind (which the CLI maps to its exit code and Python to
//! its exception) and one message that names the file, line, key or argument at fault.

/// Why a job did not finish.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// What was asked for cannot be done as asked: a bad argument, file or configuration (the
    /// CLI's exit code 2).
    #[error("{0}")]
    Usage(String),
    /// One argument of the job is not allowed: `name` is the job's field (a front end shows it
    /// in its own spelling: `--cue-type` on the command line), `why` says what is allowed.
    #[error("{name}: {why}")]
    Argument { name: &'static str, why: String },
    /// A file or folder named by the user is not there (exit code 2; `FileNotFoundError` in
    /// Python).
    #[error("{0}")]
    NotFound(String),
    /// The job was well asked for but failed: a difference found by a replay, a write that
    /// failed, a stopped session (exit code 1).
    #[error("{0}")]
    Failed(String),
    /// A session log that verifies but is incomplete (exit code 3).
    #[error("{0}")]
    Incomplete(String),
    /// The caller cancelled the job (Ctrl-C through `cancel` flags).
    #[error("{0}")]
    Interrupted(String),
    /// Writing what the job prints (tables, traces) to the caller's stream.
    #[error("{0}")]
    Output(#[from] std::io::Error),
}

impl Error {
    pub fn usage(message: impl Into<String>) -> Self {
        Self::Usage(message.into())
    }

    pub fn argument(name: &'static str, why: impl Into<String>) -> Self {
        Self::Argument { name, why: why.into() }
    }

    /// The message with an argument named as a command-line option (`--name-with-dashes`).
    pub fn cli_message(&self) -> String {
        match self {
            Self::Argument { name, why } => format!("--{}: {why}", name.replace('_', "-")),
            other => other.to_string(),
        }
    }

    pub fn failed(message: impl Into<String>) -> Self {
        Self::Failed(message.into())
    }

    /// The same error with `context: ` before its message.
    pub fn context(self, context: impl std::fmt::Display) -> Self {
        match self {
            Self::Usage(m) => Self::Usage(format!("{context}: {m}")),
            Self::Argument { name, why } => Self::Usage(format!("{context}: {name}: {why}")),
            Self::Failed(m) => Self::Failed(format!("{context}: {m}")),
            Self::NotFound(m) => Self::NotFound(format!("{context}: {m}")),
            Self::Incomplete(m) => Self::Incomplete(format!("{context}: {m}")),
            Self::Interrupted(m) => Self::Interrupted(format!("{context}: {m}")),
            Self::Output(e) => Self::Output(std::io::Error::new(e.kind(), format!("{context}: {e}"))),
        }
    }

    /// The exit code of the `uee` binary for this error.
    pub fn exit_code(&self) -> u8 {
        match self {
            Self::Usage(_) | Self::Argument { .. } | Self::NotFound(_) => 2,
            Self::Incomplete(_) => 3,
            Self::Failed(_) | Self::Interrupted(_) | Self::Output(_) => 1,
        }
    }

    /// A write to a reader that went away (`uee simulate | head`): the reader's choice.
    pub fn is_broken_pipe(&self) -> bool {
        matches!(self, Self::Output(e) if e.kind() == std::io::ErrorKind::BrokenPipe)
    }
}

impl From<uee_report::OutputError> for Error {
    fn from(e: uee_report::OutputError) -> Self {
        Self::Failed(e.to_string())
    }
}

impl From<uee_report::files::FilesError> for Error {
    fn from(e: uee_report::files::FilesError) -> Self {
        match e {
            uee_report::files::FilesError::Print(io) => Self::Output(io),
            other => Self::Failed(other.to_string()),
        }
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
