//! The scene file's tables, with their defaults. World space is metres, z up; azimuths are
//! compass bearings (0 = +y "north", 90 = +x "east").

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// `[[model]]`: a plant model from an OBJ file or a procedural preset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelDef {
    /// Name instances and forests refer to.
    pub name: String,
    /// Wavefront OBJ, relative to the scene file (MTL and textures beside it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub obj: Option<PathBuf>,
    /// Procedural preset: catalpa, conifer, shrub, sapling or small.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// Seed of a preset. Default 1.
    #[serde(default = "one_u64")]
    pub seed: u64,
    /// Up axis of an OBJ (presets are z-up). Default y, the common OBJ convention.
    #[serde(default = "default_up")]
    pub up: UpAxis,
    /// Model units to metres. Default 1.
    #[serde(default = "one")]
    pub scale: f64,
    /// Material name -> leaf or wood, overriding the name rule (leaf, leaves, needle,
    /// foliage, frond, petal are leaves).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub materials: BTreeMap<String, MaterialKind>,
    /// Leaf optics of the model's leaf materials, a built-in set: prospect-d, prospect-5,
    /// birch, birch-senesced, goldenrod (scene::optics::LEAF_OPTICS). Default: `[bake] bands`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub optics: Option<String>,
    /// Leaf optics per leaf material, overriding `optics`. A model's leaf materials share one
    /// medium on the lattice: their optics are averaged, weighted by opaque leaf area.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub material_optics: BTreeMap<String, String>,
    /// Lattice nodes on the model's longest edge. Default: `[bake] size`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lattice: Option<usize>,
    /// Where leaves' direct-light colour comes from: "optics" (the default: the leaf optics'
    /// reflectance and transmittance per band, as the bake scatters them, with a faint
    /// specular) or "mtl" (the MTL's Kd, Ks and Ns as written).
    #[serde(default)]
    pub leaf_colour: LeafColour,
    /// Per material: colour, specular and shininess overriding the MTL's and the optics'.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub shading: BTreeMap<String, ShadingDef>,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LeafColour {
    #[default]
    Optics,
    Mtl,
}

/// A material's shading, set by the scene; each key is optional.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShadingDef {
    /// Diffuse colour in [0, 1] (multiplies a colour texture).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub colour: Option<[f64; 3]>,
    /// Specular colour in [0, 1].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub specular: Option<[f64; 3]>,
    /// Phong exponent, >= 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shininess: Option<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MaterialKind {
    Leaf,
    Wood,
}

/// A rotation about an axis through the model's origin.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisAngle {
    pub axis: [f64; 3],
    /// Degrees, counter-clockwise looking down the axis.
    pub angle: f64,
}

/// `[[instance]]`: one placed copy of a model. World = translate(position) * yaw * rotation *
/// scale * model. Scale is uniform: the bake's lattice directions must stay a D3Q19 set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InstanceDef {
    pub model: String,
    /// Where the model's origin (a plant's base) goes. Default the world origin.
    #[serde(default)]
    pub position: [f64; 3],
    /// Degrees about +z, counter-clockwise seen from above. Default 0.
    #[serde(default)]
    pub yaw: f64,
    /// Any further rotation, applied before the yaw.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation: Option<AxisAngle>,
    /// Default 1.
    #[serde(default = "one")]
    pub scale: f64,
}

/// `[[forest]]`: many instances, from a stem map or a Poisson-disk layout. Every instance gets
/// a random yaw from the forest's seed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForestDef {
    /// Models to draw from (each stem picks one at random), unless a species column maps it.
    pub models: Vec<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stem_map: Option<StemMapDef>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub poisson: Option<PoissonDef>,
    /// Seed for model choice, yaw and the Poisson layout. Default 1.
    #[serde(default = "one_u64")]
    pub seed: u64,
    /// Added to every stem position (metres). Default [0, 0].
    #[serde(default)]
    pub offset: [f64; 2],
}

/// How a stem map sets each instance's scale.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ScaleBy {
    /// The height column over the model's height.
    Height,
    /// The dbh column over `reference_dbh_cm`.
    Dbh,
    /// Scale 1.
    None,
}

/// A stem-map CSV with a header row. Columns not named here are found by common names:
/// x, x_m; y, y_m; species, sp, spp; dbh, dbh_cm, diameter_cm; height, height_m, h.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StemMapDef {
    /// CSV path, relative to the scene file.
    pub file: PathBuf,
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub columns: BTreeMap<StemColumn, String>,
    /// Species value -> model name; stems of unmapped species draw from `models`.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub species: BTreeMap<String, String>,
    /// Default: height if the map has a height column, else dbh if it has one, else none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale_by: Option<ScaleBy>,
    /// The dbh (cm) at which a model has scale 1. Default 30.
    #[serde(default = "default_dbh")]
    pub reference_dbh_cm: f64,
    /// Units of the x and y columns: m (the default), cm, mm, ft or yd. Or give `scale`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub units: Option<CoordUnits>,
    /// Metres per coordinate unit, e.g. 50 for a map of a 50 m plot in [0, 1]. Default 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<f64>,
    /// Added to every stem after scaling, metres (on top of the forest's `offset`). Default
    /// [0, 0].
    #[serde(default)]
    pub offset: [f64; 2],
    /// The species column's header (shorthand for `columns.species`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub species_column: Option<String>,
}

/// Length units of a stem map's coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CoordUnits {
    M,
    Cm,
    Mm,
    Ft,
    Yd,
}

impl CoordUnits {
    pub fn metres(self) -> f64 {
        match self {
            CoordUnits::M => 1.0,
            CoordUnits::Cm => 0.01,
            CoordUnits::Mm => 0.001,
            CoordUnits::Ft => 0.3048,
            CoordUnits::Yd => 0.9144,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StemColumn {
    X,
    Y,
    Species,
    Dbh,
    Height,
}

/// A seeded Poisson-disk layout (Bridson's algorithm): no two stems closer than
/// `min_distance`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoissonDef {
    /// Corners [[x0, y0], [x1, y1]] of the area, metres.
    pub area: [[f64; 2]; 2],
    pub min_distance: f64,
    /// Uniform random scale range. Default [0.8, 1.2].
    #[serde(default = "default_scale_range")]
    pub scale: [f64; 2],
    /// At most this many stems. Default: as many as fit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_count: Option<usize>,
}

/// `[ground]`: the plane z = 0.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundDef {
    pub enabled: bool,
    /// Linear RGB albedo. Default [0.12, 0.10, 0.07], leaf litter and soil.
    pub albedo: [f64; 3],
}

impl Default for GroundDef {
    fn default() -> Self {
        GroundDef {
            enabled: true,
            albedo: [0.12, 0.10, 0.07],
        }
    }
}

/// `[camera]`: a pinhole. Without the table the renderer frames the whole scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraDef {
    pub position: [f64; 3],
    pub look_at: [f64; 3],
    /// Default [0, 0, 1].
    #[serde(default = "z_up")]
    pub up: [f64; 3],
    /// Vertical field of view, degrees. Default 40.
    #[serde(default = "default_fov")]
    pub fov: f64,
}

/// `[sun]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SunDef {
    /// Compass bearing toward the sun, degrees. Default 135 (south-east).
    pub azimuth: f64,
    /// Degrees above the horizon; at or below 0 there is no direct light. Default 45.
    pub elevation: f64,
    /// Linear RGB. Default [1.0, 0.96, 0.90].
    pub colour: [f64; 3],
    /// Irradiance scale: a white Lambertian plane facing the sun shades to `colour *
    /// intensity`. Default 1.
    pub intensity: f64,
}

impl Default for SunDef {
    fn default() -> Self {
        SunDef {
            azimuth: 135.0,
            elevation: 45.0,
            colour: [1.0, 0.96, 0.90],
            intensity: 1.0,
        }
    }
}

/// `[sky]`: what escaped rays see, and the colour of ambient (sky) light.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SkyDef {
    /// Linear RGB. Default [0.45, 0.62, 0.90].
    pub colour: [f64; 3],
}

impl Default for SkyDef {
    fn default() -> Self {
        SkyDef {
            colour: [0.45, 0.62, 0.90],
        }
    }
}

/// `[lighting]`: scales of the baked terms in shading. A zero scale leaves its term out.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LightingDef {
    /// Ambient (sky) light from B_0, times the sky colour. Default 0.3.
    pub ambient: f64,
    /// Indirect sunlight from the three blended base solutions, times the sun. Default 1.
    pub indirect: f64,
    /// The coarse global grid for plant-plant occlusion (the paper's section 3.2): true or
    /// false; omitted, it is used when instances are close enough to shade each other.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub global: Option<bool>,
    /// Cell edge of the global grid, metres. Default: an eighth of the median instance height
    /// (1 m for an 8 m tree), or the forest's longest edge / 256 if that is larger.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub grid_cell: Option<f64>,
    /// Instances of one model whose yaw, scale and position within a coarse cell agree to the
    /// steps below share one "alone" coarse solve (docs/global.md). false: every instance
    /// gets its own window, exact but one solve per instance. Default false.
    pub share_windows: bool,
    /// Yaw step of window sharing, degrees. Default 15.
    pub share_yaw_step: f64,
    /// Scale step of window sharing, relative (0.1: bins of 10 %). Default 0.1.
    pub share_scale_step: f64,
    /// Bins per axis of an instance's position within a coarse cell. Default 2.
    pub share_phase_bins: u32,
}

/// How instances' alone windows are shared ([`LightingDef::alone_windows`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AloneWindows {
    /// One window per instance.
    Exact,
    Shared {
        yaw_step: f64,
        scale_step: f64,
        phase_bins: u32,
    },
}

impl LightingDef {
    pub fn alone_windows(&self) -> AloneWindows {
        if self.share_windows {
            AloneWindows::Shared {
                yaw_step: self.share_yaw_step,
                scale_step: self.share_scale_step,
                phase_bins: self.share_phase_bins,
            }
        } else {
            AloneWindows::Exact
        }
    }
}

impl Default for LightingDef {
    fn default() -> Self {
        LightingDef {
            ambient: 0.3,
            indirect: 1.0,
            global: None,
            grid_cell: None,
            share_windows: false,
            share_yaw_step: 15.0,
            share_scale_step: 0.1,
            share_phase_bins: 2,
        }
    }
}

/// `[animation]`: the sun path of `forestcl animate`. Without keyframes, the paper's path:
/// `frames` positions spanning 90 degrees about the zenith, in the vertical plane through
/// compass bearing `azimuth` (from 45 degrees above the opposite horizon, over the zenith, to
/// 45 degrees above `azimuth`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AnimationDef {
    /// Frames in the animation (numbered from 1). Default 24.
    pub frames: u32,
    /// Bearing of the paper's arc. Default 90 (east).
    pub azimuth: f64,
    /// Sun keyframes, interpolated linearly in azimuth (the short way) and elevation.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub keyframes: Vec<SunKey>,
}

impl Default for AnimationDef {
    fn default() -> Self {
        AnimationDef {
            frames: 24,
            azimuth: 90.0,
            keyframes: Vec::new(),
        }
    }
}

impl AnimationDef {
    /// Sun (azimuth, elevation) in degrees at frame `n` (from 1).
    pub fn sun_at(&self, n: u32) -> (f64, f64) {
        let a = self;
        if a.keyframes.is_empty() {
            // The paper's 24 positions spanning 90 degrees about the zenith.
            let t = if a.frames > 1 {
                (n.clamp(1, a.frames) - 1) as f64 / (a.frames - 1) as f64
            } else {
                0.5
            };
            let theta = -45.0 + 90.0 * t; // signed zenith angle toward `azimuth`
            let az = if theta >= 0.0 {
                a.azimuth
            } else {
                a.azimuth + 180.0
            };
            return (az.rem_euclid(360.0), 90.0 - theta.abs());
        }
        let k = &a.keyframes;
        if n <= k[0].frame {
            return (k[0].azimuth, k[0].elevation);
        }
        for w in k.windows(2) {
            if n <= w[1].frame {
                let t = (n - w[0].frame) as f64 / (w[1].frame - w[0].frame) as f64;
                let d = (w[1].azimuth - w[0].azimuth + 540.0).rem_euclid(360.0) - 180.0;
                return (
                    (w[0].azimuth + t * d).rem_euclid(360.0),
                    w[0].elevation + t * (w[1].elevation - w[0].elevation),
                );
            }
        }
        let last = k.last().unwrap();
        (last.azimuth, last.elevation)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SunKey {
    pub frame: u32,
    pub azimuth: f64,
    pub elevation: f64,
}

/// `[output]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputDef {
    /// Width and height in pixels. Default [960, 540].
    pub size: [u32; 2],
    /// Samples per pixel, stratified: 1 or 4. Default 1.
    pub spp: u32,
    /// EXR path, relative to the scene file. Default "forestcl.exr".
    pub path: PathBuf,
    /// Extra EXR layers: direct, indirect, depth, normal. Default none.
    pub layers: Vec<Layer>,
}

/// An extra EXR layer beside the beauty RGBA.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Layer {
    /// Sunlight at the first hit (`direct.RGB`, half).
    Direct,
    /// Baked indirect light (`indirect.RGB`, half).
    Indirect,
    /// Distance along the ray (`depth.Z`, f32).
    Depth,
    /// World-space normal (`normal.XYZ`, f32).
    Normal,
}

impl Default for OutputDef {
    fn default() -> Self {
        OutputDef {
            size: [960, 540],
            spp: 1,
            path: PathBuf::from("forestcl.exr"),
            layers: Vec::new(),
        }
    }
}

fn one() -> f64 {
    1.0
}
fn one_u64() -> u64 {
    1
}
fn default_up() -> UpAxis {
    UpAxis::Y
}
fn default_dbh() -> f64 {
    30.0
}
fn default_scale_range() -> [f64; 2] {
    [0.8, 1.2]
}
fn z_up() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}
fn default_fov() -> f64 {
    40.0
}

/// Which model axis points up; lattices and scenes are z-up.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum UpAxis {
    Y,
    Z,
}
