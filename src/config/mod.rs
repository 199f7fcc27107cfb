//! Typed configuration with documented defaults, in one place: the scene file (every table
//! optional) and the bake settings in it. Every struct rejects unknown keys, so a typo in a
//! file is an error naming the file, line and column.

mod bake;
pub mod band;
pub mod compression;
pub mod locate;
mod scene;

use std::path::Path;

use serde::{Deserialize, Serialize};

pub use bake::{BakeSettings, Method, SolverSettings};
pub use compression::{CompressMode, CompressionDef};
pub use scene::*;

use crate::error::{Error, Result};

/// A scene file. `forestcl bake --config` reads the same format and uses only `[bake]`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    pub bake: BakeSettings,
    #[serde(rename = "model", skip_serializing_if = "Vec::is_empty")]
    pub models: Vec<ModelDef>,
    #[serde(rename = "instance", skip_serializing_if = "Vec::is_empty")]
    pub instances: Vec<InstanceDef>,
    #[serde(rename = "forest", skip_serializing_if = "Vec::is_empty")]
    pub forests: Vec<ForestDef>,
    pub ground: GroundDef,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub camera: Option<CameraDef>,
    /// `[views.NAME]`: other cameras of the scene, chosen with `render --view NAME`.
    #[serde(skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub views: std::collections::BTreeMap<String, CameraDef>,
    pub sun: SunDef,
    pub sky: SkyDef,
    pub lighting: LightingDef,
    pub compression: CompressionDef,
    pub output: OutputDef,
    pub animation: AnimationDef,
}

impl Config {
    /// Sets the scales of the three lights: `[lighting] ambient` (skylight), `indirect`
    /// (scattered sunlight) and the sun's intensity (its direct light).
    pub fn set_light_scales(&mut self, ambient: f64, indirect: f64, sun_intensity: f64) {
        self.lighting.ambient = ambient;
        self.lighting.indirect = indirect;
        self.sun.intensity = sun_intensity;
    }

    /// Makes view `name` (`[views.NAME]`) the camera; an unknown name is refused with the
    /// names there are.
    pub fn use_view(&mut self, name: &str) -> Result<()> {
        match self.views.get(name) {
            Some(v) => {
                self.camera = Some(v.clone());
                Ok(())
            }
            None if self.views.is_empty() => Err(Error::invalid(
                "--view",
                name,
                "the scene defines no [views.NAME] tables",
            )),
            None => Err(Error::invalid(
                "--view",
                name,
                &format!(
                    "the scene's views are {}",
                    self.views.keys().cloned().collect::<Vec<_>>().join(", ")
                ),
            )),
        }
    }

    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::parse(&text, path)
    }

    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let cfg: Config = parse_toml(text, path)?;
        cfg.bake
            .validate()
            .map_err(|e| under_key("bake", text, e))
            .and_then(|_| cfg.compression.validate())
            .map_err(|e| {
                let line = match &e {
                    Error::Invalid { name, .. } => locate::line_prefix(text, name),
                    _ => String::new(),
                };
                Error::Config {
                    path: path.into(),
                    detail: format!("{line}{e}"),
                }
            })?;
        Ok(cfg)
    }
}

/// A refusal from `table`'s own checks named by its key in the file ("lattice size" is
/// `bake.size`), where the file sets that key, so that its line is found.
fn under_key(table: &str, text: &str, e: Error) -> Error {
    match e {
        Error::Invalid { name, value, why } => {
            let key = match name.as_str() {
                "lattice size" => format!("{table}.size"),
                n if n.starts_with(&format!("{table}.")) => n.to_string(),
                n => format!("{table}.{n}"),
            };
            let name = match locate::line_of(text, &key) {
                Some(_) => key,
                None => name,
            };
            Error::Invalid { name, value, why }
        }
        e => e,
    }
}

/// Parses TOML into `T`, with errors naming the file, line and column.
pub fn parse_toml<T: serde::de::DeserializeOwned>(text: &str, path: &Path) -> Result<T> {
    toml::from_str(text).map_err(|e| {
        let at = e
            .span()
            .map(|s| line_col(text, s.start))
            .map(|(l, c)| format!("line {l}, column {c}: "));
        Error::Config {
            path: path.into(),
            detail: format!("{}{}", at.unwrap_or_default(), e.message()),
        }
    })
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.len() - before.rfind('\n').map(|p| p + 1).unwrap_or(0) + 1;
    (line, col)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_keys_are_errors_with_line_and_column() {
        let e = Config::parse(
            "[bake]\nsize = 32\nsolver = { tolerence = 1e-4 }\n",
            Path::new("x.toml"),
        )
        .unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("x.toml") && m.contains("line 3") && m.contains("tolerence"),
            "{m}"
        );
    }

    #[test]
    fn defaults_round_trip_and_validate() {
        let c = Config::default();
        let text = toml::to_string(&c).unwrap();
        assert_eq!(Config::parse(&text, Path::new("d.toml")).unwrap(), c);
        assert!(Config::parse("[bake]\nsize = 2\n", Path::new("s.toml")).is_err());
    }
}
