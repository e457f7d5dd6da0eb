//! Library error type: every input error names the file, row, column and value.

use std::path::PathBuf;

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
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("GPU: {0}")]
    Gpu(String),
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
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
