//! `[compression]`: Haar compression of the bakes on the device (src/compress).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// When the bakes are compressed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum CompressMode {
    /// Only when the scene's bakes would exceed `budget_mb` (the default).
    #[default]
    Auto,
    /// Always.
    On,
    /// Never.
    Off,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CompressionDef {
    /// "auto" (default), "on" or "off".
    pub mode: CompressMode,
    /// Device memory the scene's bakes may take, MiB. In auto mode the largest bakes are
    /// compressed, one by one, until the rest fit. Default 1024.
    pub budget_mb: f64,
    /// Haar coefficients below this fraction of their field's largest value are dropped
    /// (src/compress/bake.rs). Default 0.02.
    pub threshold: f64,
    /// Kept coefficients as "f16" (default) or "f32".
    pub precision: Precision,
}

impl Default for CompressionDef {
    fn default() -> Self {
        CompressionDef {
            mode: CompressMode::Auto,
            budget_mb: 1024.0,
            threshold: 0.02,
            precision: Precision::F16,
        }
    }
}

impl CompressionDef {
    pub fn validate(&self) -> Result<()> {
        if !(self.budget_mb >= 0.0 && self.budget_mb.is_finite()) {
            return Err(Error::invalid(
                "compression.budget_mb",
                self.budget_mb,
                "must be a number >= 0",
            ));
        }
        if !(self.threshold >= 0.0 && self.threshold < 1.0) {
            return Err(Error::invalid(
                "compression.threshold",
                self.threshold,
                "must be in [0, 1)",
            ));
        }
        Ok(())
    }

    pub fn codec(&self) -> Codec {
        Codec {
            threshold: self.threshold as f32,
            precision: self.precision,
        }
    }

    pub fn budget_bytes(&self) -> usize {
        (self.budget_mb * 1024.0 * 1024.0) as usize
    }
}

/// How kept coefficients are stored.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// IEEE half: 2 bytes, 11 significant bits (relative error <= 2^-11); magnitudes below
    /// 6.1e-5 (subnormal in f16) are stored as 0.
    #[default]
    F16,
    /// IEEE single: exact, for checking.
    F32,
}

impl Precision {
    /// Coefficients per 32-bit word.
    pub fn per_word(self) -> usize {
        match self {
            Precision::F16 => 2,
            Precision::F32 => 1,
        }
    }
}

/// The lossy part of compression: what is dropped and how the rest is rounded.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Codec {
    /// Relative to each field's largest magnitude; 0 keeps every non-zero coefficient.
    pub threshold: f32,
    pub precision: Precision,
}
