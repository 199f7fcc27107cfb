//! The library's error type: one enum, each variant carrying the context a user needs.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A parameter outside its valid range.
    #[error("invalid {name} = {value}: {why}")]
    Invalid {
        name: String,
        value: String,
        why: String,
    },

    /// Parameters for which the explicit LB update would lose positivity.
    #[error("unstable lattice parameters: {detail}")]
    Unstable { detail: String },

    /// No OpenCL platform or device could be used.
    #[error("no usable OpenCL device: {detail}")]
    NoDevice { detail: String },

    /// An OpenCL call failed.
    #[error("OpenCL error in {context}: {code} ({name})")]
    OpenCl {
        context: String,
        code: i32,
        name: String,
    },

    /// A kernel program failed to build; `log` is the compiler's build log.
    #[error("OpenCL program build failed for {files}:\n{log}")]
    KernelBuild { files: String, log: String },

    /// Host and kernel disagree about a kernel signature or a shared struct layout.
    #[error("host/kernel mismatch in {kernel}: {detail}")]
    KernelMismatch { kernel: String, detail: String },

    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },

    /// A file exists but its contents are unusable (truncated, corrupt, wrong version...).
    #[error("{path}: {detail}")]
    BadFile { path: PathBuf, detail: String },

    /// Values that are not finite numbers (NaN, infinity), found before they were written or
    /// after they were read: an output is never written from them.
    #[error("{path}: {detail}")]
    NotFinite { path: PathBuf, detail: String },

    /// A request this scene or command cannot serve (not a bad value: a mismatch of the two).
    #[error("{detail}")]
    Unsupported { detail: String },

    /// MPI could not start, or the ranks of a job disagree.
    #[error("MPI: {detail}")]
    Mpi { detail: String },

    /// One rank of a distributed job failed or disagreed with the others.
    #[error("rank {rank}: {detail}")]
    Rank { rank: usize, detail: String },

    /// A computation was refused before it started: its estimated size exceeds a budget.
    #[error("{what} needs about {needed}, more than the {budget} budget{hint}")]
    OverBudget {
        what: String,
        needed: String,
        budget: String,
        hint: String,
    },

    /// A configuration file that does not parse or has unknown keys.
    #[error("{path}: {detail}")]
    Config { path: PathBuf, detail: String },
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub fn invalid(name: &str, value: impl std::fmt::Display, why: &str) -> Self {
        Error::Invalid {
            name: name.into(),
            value: value.to_string(),
            why: why.into(),
        }
    }

    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }

    pub fn bad_file(path: impl Into<PathBuf>, detail: impl Into<String>) -> Self {
        Error::BadFile {
            path: path.into(),
            detail: detail.into(),
        }
    }
}
