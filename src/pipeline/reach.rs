//! Which base solutions a scene's frames can reach. A sun above the horizon sends photons
//! downward; an instance relights with the three base solutions of the basis face its sun
//! direction falls in, taken in the instance's own frame (section 3.1). So an upright forest
//! under any sky path selects only faces pointing down or sideways, and the rest of the 18
//! beam solutions need never be solved. Per model, the union over its instances' orientations
//! and every sun of the command is baked, plus B_0 where ambient light is used; a later command
//! whose sun needs a face not yet baked bakes it then and the cache keeps both
//! (bake::jobs::Job::complete).

use std::collections::BTreeSet;

use glam::DVec3;

use crate::accel::world_to_object_rows;
use crate::lattice::basis::select;
use crate::lattice::d3q19::Q;
use crate::lattice::sun::{model_travel, sun_direction};
use crate::scene::Scene;

/// The suns (azimuth, elevation in degrees) whose light a command's frames use.
#[derive(Clone, Debug, PartialEq)]
pub enum Reach {
    /// Everything the scene can produce: its `[sun]` and every frame of its `[animation]` path
    /// (the paper's 24 positions unless keyframed). What `bake SCENE` and the reports bake.
    Scene,
    /// These suns only: `render` (its one frame), `animate` (its frames).
    Suns(Vec<(f64, f64)>),
    /// Every beam solution whatever the suns, and B_0 where ambient light is used (a full
    /// bake; for comparisons).
    All,
}

/// Why a base solution is baked or left out, for `scene check`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Why {
    /// B_0: the scene has ambient light.
    Ambient,
    /// B_0 left out: `[lighting] ambient = 0` or `[bake] ambient = false`.
    NoAmbient,
    /// A beam solution some instance selects for some sun.
    Selected,
    /// A beam solution no instance selects for any sun of the reach.
    NotSelected,
    /// Left out: `[lighting] indirect = 0`, or every sun is below the horizon.
    NoSunlight,
    /// Kept: a full bake (every beam solution) was asked for.
    Full,
}

/// One model's base solutions: kept (to bake) and left out, each with its reason.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ModelReach {
    pub kept: Vec<(usize, Why)>,
    pub left_out: Vec<(usize, Why)>,
}

impl ModelReach {
    pub fn solutions(&self) -> Vec<usize> {
        self.kept.iter().map(|&(j, _)| j).collect()
    }
}

impl Reach {
    /// The suns of this reach for `scene` (None: all solutions).
    pub fn suns(&self, scene: &Scene) -> Option<Vec<(f64, f64)>> {
        let c = &scene.config;
        match self {
            Reach::All => None,
            Reach::Suns(s) => Some(s.clone()),
            Reach::Scene => {
                let mut s = vec![(c.sun.azimuth, c.sun.elevation)];
                s.extend((1..=c.animation.frames).map(|n| c.animation.sun_at(n)));
                Some(s)
            }
        }
    }

    /// The global grid's coarse solutions (world frame) that this reach's frames sample: B_0
    /// (the sky term) and those each sun above the horizon selects, in ascending order: what
    /// the grid solves and uploads.
    pub fn coarse(&self, scene: &Scene) -> Vec<usize> {
        let Some(suns) = self.suns(scene) else {
            return (0..Q).collect();
        };
        let mut keep = BTreeSet::from([0]);
        for (az, el) in suns.into_iter().filter(|&(_, el)| el > 0.0) {
            if let Ok(b) = select((-sun_direction(az, el)).to_array()) {
                keep.extend(b.indices);
            }
        }
        keep.into_iter().collect()
    }

    /// Per model of `scene`, the base solutions its bake needs.
    pub fn per_model(&self, scene: &Scene) -> Vec<ModelReach> {
        let lighting = &scene.config.lighting;
        let suns = self.suns(scene);
        // Photons travel away from the sun; only suns above the horizon light anything.
        let travels: Vec<DVec3> = suns
            .iter()
            .flatten()
            .filter(|&&(_, el)| el > 0.0)
            .map(|&(az, el)| -sun_direction(az, el))
            .collect();
        let mut selected: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); scene.models.len()];
        if lighting.indirect > 0.0 {
            for p in &scene.instances {
                let rows = world_to_object_rows(p);
                for t in &travels {
                    if let Ok(b) = select(model_travel(&rows, *t).to_array()) {
                        selected[p.model].extend(b.indices);
                    }
                }
            }
        }
        scene
            .models
            .iter()
            .zip(selected)
            .map(|(m, sel)| {
                let (mut kept, mut left_out) = (Vec::new(), Vec::new());
                let ambient = lighting.ambient > 0.0 && m.bake.ambient;
                match ambient {
                    true => kept.push((0, Why::Ambient)),
                    false => left_out.push((0, Why::NoAmbient)),
                }
                for j in 1..Q {
                    if suns.is_none() {
                        kept.push((j, Why::Full));
                    } else if sel.contains(&j) {
                        kept.push((j, Why::Selected));
                    } else if lighting.indirect > 0.0 && !travels.is_empty() {
                        left_out.push((j, Why::NotSelected));
                    } else {
                        left_out.push((j, Why::NoSunlight));
                    }
                }
                ModelReach { kept, left_out }
            })
            .collect()
    }
}
