//! Library error type: every input error names the file, row, column and value.

use std::path::PathBuf;

// Here rather than in `gpu`: `Error` holds it, and `gpu` imports this module,
// so a `gpu` module would close an import circle (tests/modules.rs).
pub mod gpu;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A value in a data file that is missing, malformed or out of range.
    #[error("{file}: row {row}, column '{column}': value '{value}': {reason}")]
    Input {
        file: PathBuf,
        /// 1-based data row (the header is row 0); 0 for file-level problems.
        row: usize,
        column: String,
        value: String,
        reason: String,
    },
    /// A configuration field out of range.
    #[error("config {source_name}: field '{field}': value '{value}': {reason}")]
    Config {
        source_name: String,
        field: String,
        value: String,
        reason: String,
    },
    /// The cause is in the message, not the error chain: printed once.
    #[error("{path}: {cause}")]
    Io {
        path: PathBuf,
        cause: std::io::Error,
    },
    /// An output folder, shard or checkpoint that cannot be used as asked.
    #[error("{path}: {reason}")]
    Output { path: PathBuf, reason: String },
    /// The GPU backend failed; the cause is shown once (no `#[source]`, so a
    /// cause-chain printer does not repeat it).
    #[error("GPU: {0}")]
    Gpu(gpu::GpuError),
    /// A run larger than the documented size (lane-steps), refused before it starts.
    #[error("{what}: value '{value}': {reason}")]
    Size {
        what: String,
        value: String,
        reason: String,
    },
    /// An environment variable the program reads, with a value it cannot use.
    #[error("environment variable {var}: value '{value}': {reason}")]
    Env {
        var: String,
        value: String,
        reason: String,
    },
    /// Cycles that cannot be combined into a mix (time shares, operation names).
    #[error("cycle mix: {reason} ({value})")]
    Mix { value: String, reason: String },
    /// A run that cannot go ahead as asked: a setting (named as its flag),
    /// a checkpoint of another run, shards that are not of one sweep.
    #[error("{what}: {reason}")]
    Run { what: String, reason: String },
    /// Shard folders that do not make one sweep (`merge`), each problem on a line.
    #[error("{reason}; nothing was written:\n  {}", problems.join("\n  "))]
    Shards {
        reason: String,
        problems: Vec<String>,
    },
    /// What was being done when `source` happened (shown once, then the cause).
    #[error("{doing}")]
    During {
        doing: String,
        #[source]
        source: Box<Error>,
    },
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

/// `.during(|| "writing …")` on a result: the error with what was being done.
pub trait During<T> {
    fn during(self, doing: impl FnOnce() -> String) -> Result<T>;
}

impl<T> During<T> for Result<T> {
    fn during(self, doing: impl FnOnce() -> String) -> Result<T> {
        self.map_err(|source| Error::During {
            doing: doing(),
            source: Box::new(source),
        })
    }
}

impl Error {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            cause: source,
        }
    }
    pub fn output(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        Error::Output {
            path: path.into(),
            reason: reason.into(),
        }
    }
    pub fn run(what: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::Run {
            what: what.into(),
            reason: reason.into(),
        }
    }
    pub fn input(
        file: impl Into<PathBuf>,
        row: usize,
        column: impl Into<String>,
        value: impl ToString,
        reason: impl Into<String>,
    ) -> Self {
        Error::Input {
            file: file.into(),
            row,
            column: column.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}

/// 1-based line of a byte offset in a text (an offset at a line's start is on
/// that line, not the one before).
pub fn line_of_offset(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// The text of a file that must be UTF-8; otherwise an `Input` error with the
/// byte offset and line of the first bad byte. `csv_header`: the first line
/// names the columns, so the row is the data row (line − 1) and the column is
/// the one the bad byte sits in.
pub fn utf8_text(path: &std::path::Path, bytes: Vec<u8>, csv_header: bool) -> Result<String> {
    let e = match String::from_utf8(bytes) {
        Ok(text) => return Ok(text),
        Err(e) => e,
    };
    let offset = e.utf8_error().valid_up_to();
    let bytes = e.as_bytes();
    let good = std::str::from_utf8(&bytes[..offset]).unwrap_or_default();
    let line = line_of_offset(good, offset);
    let line_start = good.rfind('\n').map_or(0, |i| i + 1);
    let bad_len = e.utf8_error().error_len().unwrap_or(bytes.len() - offset);
    let shown: Vec<String> = bytes[offset..offset + bad_len.min(4)]
        .iter()
        .map(|b| format!("\\x{b:02x}"))
        .collect();
    let reason = format!("not valid UTF-8 at byte offset {offset} (line {line})");
    let (row, column) = if csv_header {
        let field = good[line_start..].matches(',').count();
        let column = if line == 1 {
            "header".to_string()
        } else {
            good.lines()
                .next()
                .and_then(|h| h.split(',').nth(field))
                .map_or_else(|| format!("field {}", field + 1), |c| c.trim().to_string())
        };
        (line - 1, column)
    } else {
        (line, "(file)".to_string())
    };
    Err(Error::input(path, row, column, shown.concat(), reason))
}

/// A number for a message: plain where short, in exponent form where huge or
/// tiny (1e300, 1e-7), not three hundred digits.
pub fn fmt_num(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && a.is_finite() && !(1e-4..1e15).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}
