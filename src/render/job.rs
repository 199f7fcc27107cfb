//! A render job as the commands run it: build the acceleration structures, bake or load what
//! the frame needs, then render frames tile by tile. `prepare` is done once and serves any
//! number of frames (sun animations) and any split of the image into tiles.

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use super::camera::{Camera, Tile};
use super::frame::{Renderer, Timing};
use super::global::{coarse_blend, coarse_buffers, uploaded_slots};
use super::ground::GroundMap;
use super::layout::{RtFrame, FRAME_BAKED, FRAME_GLOBAL, FRAME_GROUND};
use super::lighting::{bake_set, instance_lights, BakeSet};
use super::pixels::Pixels;
pub use super::spec::FrameSpec;
use super::tracer::TraceCounts;
use crate::accel::{build, Accel};
use crate::bake::jobs::{JobRunner, LocalRunner};
use crate::cl::Runtime;
use crate::decision::Decision;
use crate::error::Result;
use crate::global::{GlobalGrid, GlobalReason};
use crate::lattice::sun::sun_direction;
use crate::pipeline::{scene_bakes, Cache, CachedBake, CompressionOutcome, Reach, SceneBakes};
use crate::scene::Scene;

/// The frame's sun (direction toward it, w = 1 above the horizon; colour times intensity), sky
/// colour and ground albedo (w = the ambient scale), without baked light or the global grid.
pub fn frame_lights(scene: &Scene, f: &FrameSpec) -> RtFrame {
    let c = &scene.config;
    let to_sun = sun_direction(f.sun_azimuth, f.sun_elevation);
    let sun_up = f.sun_elevation > 0.0;
    let sun_rgb = c.sun.colour.map(|v| (v * c.sun.intensity) as f32);
    let g = if c.ground.enabled {
        c.ground.albedo
    } else {
        [0.0; 3]
    };
    let rgb = |v: [f64; 3], w: f32| [v[0] as f32, v[1] as f32, v[2] as f32, w];
    RtFrame {
        sun_dir: rgb(to_sun.to_array(), sun_up as u32 as f32),
        sun_rgb: [sun_rgb[0], sun_rgb[1], sun_rgb[2], 0.0],
        sky_rgb: rgb(c.sky.colour, 0.0),
        ground_rgb: rgb(g, c.lighting.ambient as f32),
        ..Default::default()
    }
}

/// A scene ready to render: acceleration structures and bakes on the device.
pub struct Prepared {
    scene: Scene,
    accel: Accel,
    baked: SceneBakes,
    set: BakeSet,
    renderer: Renderer,
    camera: Camera,
    /// The coarse solutions on the device, in slot order (Reach::coarse).
    coarse_keep: Vec<usize>,
    /// Frames use the global grid when it exists and this is true (default).
    global_enabled: bool,
    /// The ground map's place in the frame (RtFrame::gmap, gmap_dims); None: no plant's
    /// lattice lies on the ground, which then sees the open sky.
    ground: Option<([f32; 4], [u32; 4])>,
    build_seconds: f64,
    /// Bake tables and data, coarse grid and kernels set up on the device.
    upload_seconds: f64,
    /// A finished frame's image handed back (`recycle`) for the next frame of its size:
    /// a fresh 17 MB image per 512 x 512 frame costs page faults and clearing.
    spare: Option<Pixels>,
}

/// Builds everything a frame needs, baking what is missing on this process.
/// `on_bake(label, done, total)` reports bake progress ("global grid" for the coarse solves).
pub fn prepare(
    rt: &Arc<Runtime>,
    scene: Scene,
    cache: &Path,
    mut on_bake: impl FnMut(&str, usize, usize),
) -> Result<Prepared> {
    prepare_with(
        rt,
        scene,
        &Cache::at(cache),
        &mut LocalRunner::new(rt),
        &mut on_bake,
    )
}

/// [`prepare`] with the missing bakes run by `runner` (e.g. spread over MPI ranks). Bakes
/// every base solution ([`Reach::All`]), so any sun renders; `render` and `animate` bake only
/// what their suns reach ([`prepare_for`]).
pub fn prepare_with(
    rt: &Arc<Runtime>,
    scene: Scene,
    cache: &Cache,
    runner: &mut dyn JobRunner,
    on_bake: &mut dyn FnMut(&str, usize, usize),
) -> Result<Prepared> {
    prepare_for(rt, scene, &Reach::All, cache, runner, on_bake)
}

/// [`prepare_with`] for the suns of `reach` only: base solutions no instance selects under
/// them are not baked (a frame with another sun may then need a new bake).
pub fn prepare_for(
    rt: &Arc<Runtime>,
    scene: Scene,
    reach: &Reach,
    cache: &Cache,
    runner: &mut dyn JobRunner,
    on_bake: &mut dyn FnMut(&str, usize, usize),
) -> Result<Prepared> {
    let t = Instant::now();
    let accel = build(&scene)?;
    let build_seconds = t.elapsed().as_secs_f64();
    let mut baked = scene_bakes(&scene, reach, cache, runner, on_bake)?;
    let t = Instant::now();
    let set = bake_set(
        &baked
            .bakes
            .iter()
            .map(|b| b.as_ref().map(|c| &c.bake))
            .collect::<Vec<_>>(),
    )?;
    // Of the coarse grid, only the solutions the reach's suns sample go to the device.
    let coarse_keep = reach.coarse(&scene);
    let coarse = match &baked.global {
        Some(g) => coarse_buffers(g, &accel, &coarse_keep)?,
        None => Default::default(),
    };
    let ground = if scene.config.ground.enabled {
        GroundMap::build(&accel.instances, &set.table)?
    } else {
        GroundMap::default()
    };
    let renderer = Renderer::new(rt, &accel, &set, (&coarse.0, &coarse.1), &ground)?;
    drop(coarse);
    // The device holds the bake data now; the host keeps only the tables and headers.
    let set = set.tables_only();
    if let Some(g) = baked.global.as_mut() {
        g.release_payloads();
    }
    let camera = Camera::for_scene(&scene);
    let upload_seconds = t.elapsed().as_secs_f64();
    Ok(Prepared {
        scene,
        accel,
        baked,
        set,
        renderer,
        camera,
        coarse_keep,
        global_enabled: true,
        ground: ground.frame(),
        build_seconds,
        upload_seconds,
        spare: None,
    })
}

/// The default tile edge of a `w x h` frame whose tiles `ranks` share: the largest of 256, 128
/// and 64 pixels that still gives every rank at least 4 tiles to balance, else 64. Each tile
/// costs its launches and read-back, and the device's threads drain at every kernel's end; a
/// single tree's 512 x 512 traced frame took 0.062-0.077 s in tiles of 64, 0.053-0.059 in 128,
/// 0.048-0.050 in 256 (docs/renderer.md).
pub fn default_tile(w: u32, h: u32, ranks: usize) -> u32 {
    let count = |t: u32| (w.div_ceil(t) * h.div_ceil(t)) as usize;
    [256, 128]
        .into_iter()
        .find(|&t| count(t) >= 4 * ranks.max(1))
        .unwrap_or(64)
}

/// The tiles of a `w x h` frame one process renders whole, at the default edge.
pub fn default_tiles(w: u32, h: u32) -> Vec<Tile> {
    tiles(w, h, default_tile(w, h, 1))
}

/// Tiles of `tile x tile` pixels covering the image, row by row.
pub fn tiles(w: u32, h: u32, tile: u32) -> Vec<Tile> {
    let mut v = Vec::new();
    for y0 in (0..h).step_by(tile as usize) {
        for x0 in (0..w).step_by(tile as usize) {
            v.push(Tile {
                x0,
                y0,
                w: tile.min(w - x0),
                h: tile.min(h - y0),
            });
        }
    }
    v
}

impl Prepared {
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The scene back, when the device's copy is no longer wanted.
    pub fn into_scene(self) -> Scene {
        self.scene
    }

    pub fn accel(&self) -> &Accel {
        &self.accel
    }

    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// Per model, its bake; None when the frames need no baked light.
    pub fn bakes(&self) -> &[Option<CachedBake>] {
        &self.baked.bakes
    }

    /// The coarse global grid, when used.
    pub fn global(&self) -> Option<&GlobalGrid> {
        self.baked.global.as_ref()
    }

    /// The coarse solutions held on the device, in the kernels' slot order.
    pub fn coarse_solutions(&self) -> &[usize] {
        &self.coarse_keep
    }

    /// Whether the scene uses the global grid, and why.
    pub fn global_decision(&self) -> &Decision<GlobalReason> {
        &self.baked.global_decision
    }

    /// Whether frames keep their camera rays' hits for the next frame of the same camera, size,
    /// samples and seed (render::primary; default on). Off also drops what was kept.
    pub fn set_keep_camera_hits(&mut self, on: bool) {
        self.renderer.primary.set_enabled(on);
    }

    /// The next frames' light scales: `[lighting] ambient` and `indirect`, and the sun's
    /// intensity (direct light). The bakes do not depend on them, so one preparation serves a
    /// scene lit by the sun alone, the sky alone, or both; a term the scene had at zero when it
    /// was prepared stays out (nothing was baked for it).
    pub fn set_light_scales(&mut self, ambient: f64, indirect: f64, sun_intensity: f64) {
        self.scene
            .config
            .set_light_scales(ambient, indirect, sun_intensity);
    }

    /// Traces the next frames in `shape` instead of the runtime's choice (cl::shape; tests
    /// render both shapes on one device). Kept camera hits are dropped.
    pub fn set_trace_shape(&mut self, shape: crate::cl::shape::TraceShape) {
        self.renderer.tracer.set_shape(shape);
        self.renderer.primary.forget();
    }

    /// Frames use the global grid (when it exists) unless this is set false.
    pub fn set_global_enabled(&mut self, on: bool) {
        self.global_enabled = on;
    }

    /// Everything baked that the frames read, with the decisions taken and the solves that
    /// stopped short (see pipeline::unconverged).
    pub fn baked(&self) -> &SceneBakes {
        &self.baked
    }

    /// What compression of the bakes did and why (None: the frames use no baked light).
    pub fn compression(&self) -> Option<&CompressionOutcome> {
        self.baked.compression.as_ref()
    }

    /// Seconds spent building the acceleration structures, and finding or baking the bakes.
    pub fn seconds(&self) -> (f64, f64) {
        (self.build_seconds, self.baked.seconds)
    }

    /// Seconds spent setting up the device (bake data, coarse grid, kernels).
    pub fn upload_seconds(&self) -> f64 {
        self.upload_seconds
    }

    /// Replaces the bakes on the device (same models, e.g. compressed differently); frames
    /// read the device's, so the host's stay as they are.
    pub fn upload_bakes(&mut self, set: &BakeSet) -> Result<()> {
        self.renderer.set_bakes(set)
    }

    /// The bakes, held aside (e.g. while a report renders variants of them); give them back
    /// with [`Prepared::restore_bakes`].
    pub(crate) fn take_bakes(&mut self) -> Vec<Option<CachedBake>> {
        std::mem::take(&mut self.baked.bakes)
    }

    pub(crate) fn restore_bakes(&mut self, bakes: Vec<Option<CachedBake>>) {
        self.baked.bakes = bakes;
    }

    /// Instanced triangles in the scene.
    pub fn instanced_triangles(&self) -> u64 {
        self.scene
            .instances
            .iter()
            .map(|i| self.scene.models[i.model].geometry.mesh.triangles.len() as u64)
            .sum()
    }

    /// Renders one tile of the frame last set by [`Prepared::set_frame`].
    pub fn render_tile(&self, f: &FrameSpec, tile: Tile, sun_up: bool) -> Result<(Pixels, Timing)> {
        self.renderer.render_tile(&self.camera, tile, f, sun_up)
    }

    /// The counting build's traversal statistics of frame `f`'s camera rays and their shadow
    /// rays over the whole image (for benchmarks: the rays `render` traces, counted).
    pub fn count(&mut self, f: &FrameSpec) -> Result<(TraceCounts, TraceCounts)> {
        self.set_frame(f)?;
        let tile = Tile::whole(f.width, f.height);
        self.renderer.count_tile(&self.camera, tile, f)
    }

    /// Frame `f`'s sun occlusion over the whole image, fused as rendering traces it and
    /// through written-out shadow rays (tests).
    pub fn sun_occlusion_both(&mut self, f: &FrameSpec) -> Result<(Vec<u32>, Vec<u32>)> {
        self.set_frame(f)?;
        let tile = Tile::whole(f.width, f.height);
        self.renderer.sun_occlusion_both(&self.camera, tile, f)
    }

    /// Frames from now on are seen by `camera` (another view of the same prepared scene).
    pub fn set_camera(&mut self, camera: Camera) {
        self.camera = camera;
    }

    /// Loads the frame's sun and per-instance lighting.
    pub fn set_frame(&mut self, f: &FrameSpec) -> Result<bool> {
        let c = &self.scene.config;
        let to_sun = sun_direction(f.sun_azimuth, f.sun_elevation);
        let sun_up = f.sun_elevation > 0.0;
        let lights = instance_lights(&self.accel, &self.set, to_sun, sun_up, &c.lighting)?;
        let (gslot, gw) = coarse_blend(to_sun, sun_up)?;
        let gslot = if self.baked.global.is_some() {
            uploaded_slots(gslot, &self.coarse_keep)?
        } else {
            gslot
        };
        let frame = RtFrame {
            flags: if self.set.solutions.iter().any(|s| !s.is_empty()) {
                FRAME_BAKED
            } else {
                0
            } | if self.baked.global.is_some() && self.global_enabled {
                FRAME_GLOBAL
            } else {
                0
            } | if self.ground.is_some() {
                FRAME_GROUND
            } else {
                0
            },
            gslot,
            gw,
            gmap: self.ground.map_or([0.0; 4], |g| g.0),
            gmap_dims: self.ground.map_or([0; 4], |g| g.1),
            ..frame_lights(&self.scene, f)
        };
        self.renderer.set_frame(&frame, &lights)?;
        Ok(sun_up)
    }

    /// Hands a frame's image back for the next frame of the same size to fill (every pixel
    /// the next frame's tiles cover is overwritten; the rest is cleared).
    pub fn recycle(&mut self, img: Pixels) {
        self.spare = Some(img);
    }

    /// Renders the given tiles of frame `f` into a full-size image (other pixels stay 0).
    pub fn render(
        &mut self,
        f: &FrameSpec,
        tiles: &[Tile],
        mut on_tile: impl FnMut(usize),
    ) -> Result<(Pixels, Timing)> {
        let sun_up = self.set_frame(f)?;
        let mut img = match self.spare.take() {
            Some(mut p) if (p.w, p.h) == (f.width, f.height) => {
                // Tiles never overlap: unless they cover the image, clear what they leave.
                let area: u64 = tiles.iter().map(|t| t.w as u64 * t.h as u64).sum();
                if area != f.width as u64 * f.height as u64 {
                    p.data.fill(0.0);
                }
                p
            }
            _ => Pixels::new(f.width, f.height),
        };
        let mut timing = Timing::default();
        for (k, t) in tiles.iter().enumerate() {
            let at = (t.x0, t.y0);
            timing += self
                .renderer
                .render_tile_into(&self.camera, *t, f, sun_up, &mut img, at)?;
            on_tile(k);
        }
        Ok((img, timing))
    }
}
