//! Errors of the scenario layer: bad scenario files, invalid runs, report I/O.

/// What can go wrong building, running or reporting scenarios.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// A scenario file that does not parse (the message names the line, column and key).
    #[error("{file}: {message}")]
    Parse {
        /// The file (or `<built-in>`).
        file: String,
        /// The parser's message, with the line and the field.
        message: String,
    },
    /// A scenario file whose grids would expand to more runs than a cap
    /// ([`crate::config::MAX_SCENARIO_RUNS`] per scenario, [`crate::config::MAX_FILE_RUNS`]
    /// per file), refused before anything is expanded.
    #[error(
        "{file}: line {line}: scenario `{scenario}`: {what} {runs} runs, more than the cap of {cap}"
    )]
    TooManyRuns {
        /// The file (or `<built-in>`).
        file: String,
        /// The 1-based line of the scenario's `[[scenario]]` header.
        line: usize,
        /// The scenario.
        scenario: String,
        /// What was counted: the scenario's own runs, or the file's up to it.
        what: &'static str,
        /// The count (saturating at `u128::MAX`).
        runs: u128,
        /// The cap it exceeds.
        cap: u64,
    },
    /// A value outside its range.
    #[error("scenario `{scenario}`: {field} = {value} is invalid: must be {rule}")]
    Invalid {
        /// The scenario.
        scenario: String,
        /// The field.
        field: &'static str,
        /// The value as written.
        value: String,
        /// The rule it breaks.
        rule: &'static str,
    },
    /// A run could not be built (a component rejected its config).
    #[error("building run `{scenario}` #{index}: {message}")]
    Build {
        /// The scenario.
        scenario: String,
        /// The run index.
        index: u32,
        /// What failed.
        message: String,
    },
    /// A bad `--shard i/n` or `--filter`.
    #[error("{0}")]
    Usage(String),
    /// Reading or writing a report file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// Inputs of a merge that are not the shards of one selection, each once, complete
    /// (`cargo xtask merge`; see [`crate::manifest`]).
    #[error("{folder}: {message}")]
    Shard {
        /// The shard's folder or file.
        folder: String,
        /// What is wrong.
        message: String,
    },
    /// A `runs.jsonl` line that does not parse.
    #[error("{path}:{line}: {message}")]
    Record {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
}

/// Result with [`ScenarioError`].
pub type Result<T> = core::result::Result<T, ScenarioError>;

impl ScenarioError {
    /// An I/O error on `path`.
    pub fn io(path: impl AsRef<std::path::Path>, source: std::io::Error) -> Self {
        ScenarioError::Io {
            path: path.as_ref().display().to_string(),
            source,
        }
    }
}
