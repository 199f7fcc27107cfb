//! The bake cache: one folder, and the one place that names what lies in it. Plain bakes are
//! named by their key (the model's lattice content and the bake settings, bake::key), their
//! compressions by that key plus a hash of the codec and the stored blocks, a scene's global
//! grid by the scene and its world grid (the coarse bakes inside carry their own keys).
//! Nothing else invalidates a plain bake, so moving, rotating or re-lighting instances never
//! re-bakes a model.

use std::path::{Path, PathBuf};

use crate::bake::{key, BakeInput, BakeKey};
use crate::compress::Codec;
use crate::config::BakeSettings;

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Cache {
    pub dir: PathBuf,
}

impl Cache {
    /// The cache in `dir`; temporaries of bakes whose writer was killed are removed.
    pub fn at(dir: impl Into<PathBuf>) -> Self {
        let dir = dir.into();
        crate::io::atomic::clean_stale(&dir);
        Cache { dir }
    }

    /// `explicit`, else $FORESTCL_CACHE, else $XDG_CACHE_HOME/forestcl, else
    /// ~/.cache/forestcl, else .forestcl-cache in the current folder.
    pub fn locate(explicit: Option<&Path>) -> Self {
        if let Some(p) = explicit {
            return Cache::at(p);
        }
        let env = |k: &str| {
            std::env::var_os(k)
                .filter(|v| !v.is_empty())
                .map(PathBuf::from)
        };
        Cache::at(
            env("FORESTCL_CACHE")
                .or_else(|| env("XDG_CACHE_HOME").map(|p| p.join("forestcl")))
                .or_else(|| env("HOME").map(|p| p.join(".cache/forestcl")))
                .unwrap_or_else(|| PathBuf::from(".forestcl-cache")),
        )
    }

    /// Where the plain bake of `input` with `settings` lies.
    pub fn plain(&self, input: &BakeInput, settings: &BakeSettings) -> PathBuf {
        self.dir.join(format!(
            "{}-{}.bake",
            file_stem(input),
            key(input, settings)
        ))
    }

    /// Where the compression with `codec` of blocks `used` of the plain bake `bake_key` lies.
    pub fn compressed(
        &self,
        input: &BakeInput,
        bake_key: BakeKey,
        codec: &Codec,
        used: &[bool],
    ) -> PathBuf {
        let mut h = xxhash_rust::xxh3::Xxh3::new();
        h.update(&serde_json::to_vec(codec).expect("codec serialises"));
        h.update(&crate::compress::file::FORMAT_VERSION.to_le_bytes());
        let bits: Vec<u8> = used.iter().map(|&u| u as u8).collect();
        h.update(&bits);
        self.dir.join(format!(
            "{}-{bake_key}-{:016x}.fclz",
            file_stem(input),
            h.digest()
        ))
    }

    /// Where a scene's global grid lies: one file (global::file) named by `identity` (the
    /// scene and its world grid), holding each coarse problem's bake under its own key, so an
    /// edit to a few instances re-solves only their windows and the forest.
    pub fn grid(&self, identity: &str) -> PathBuf {
        let mut h = xxhash_rust::xxh3::Xxh3::new();
        h.update(identity.as_bytes());
        h.update(&crate::global::file::FORMAT_VERSION.to_le_bytes());
        self.dir
            .join(format!("coarse-grid-{:016x}.fclg", h.digest()))
    }

    /// Where the coarse bake of one problem of a grid (`input` with `settings`) is staged while
    /// the grid is baked, until [`Cache::grid`]'s file takes it in.
    pub fn coarse(&self, input: &BakeInput, settings: &BakeSettings) -> PathBuf {
        self.dir
            .join(format!("coarse-total-{}.bake", key(input, settings)))
    }
}

/// The model's name made safe for a file name.
pub fn file_stem(input: &BakeInput) -> String {
    safe_name(&input.model)
}

/// `name` with every character but ASCII letters, digits, '-' and '_' replaced by '_'.
pub fn safe_name(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}
