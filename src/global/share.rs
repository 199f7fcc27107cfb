//! Alone windows shared between instances. Instances of one model whose yaw, scale and
//! position within a coarse cell agree to a quantisation step deposit nearly the same leaf
//! area, so they form a class that shares one "alone" coarse solve: that of the member
//! nearest the centre of the class's bins (the representative).
//!
//! Each member reads the window through its own map, world -> its model frame -> the
//! representative's world -> the window, so a fragment samples the alone solution at the same
//! place on the crown. What remains is the quantisation: the forest holds the member as it
//! is, its window holds the representative (a yaw, scale and cell phase up to a step away),
//! and on coarse cells a crown is only a few cells across, so the self-occlusion cancels only
//! approximately (docs/global.md: several per cent on a dense stand). A class of one is
//! exact, and without sharing (the default) every instance is a class of its own.

use std::collections::HashMap;

use glam::{DMat4, DVec3};

use super::WorldGrid;
use crate::config::AloneWindows;
use crate::scene::{Placement, Scene};

/// Which window each instance reads, and how.
#[derive(Clone, Debug, PartialEq)]
pub struct Classes {
    /// Per class: the scene instance whose window is solved.
    pub reps: Vec<usize>,
    /// Per scene instance: its class.
    pub of: Vec<usize>,
}

impl Classes {
    /// Per scene instance: world to the lattice of its class's window, given each class's
    /// world to window lattice `rep_w2l`.
    pub fn lookups(&self, scene: &Scene, rep_w2l: &[DMat4]) -> Vec<DMat4> {
        scene
            .instances
            .iter()
            .zip(&self.of)
            .enumerate()
            .map(|(k, (i, &c))| {
                let rep = self.reps[c];
                if rep == k {
                    rep_w2l[c]
                } else {
                    rep_w2l[c] * scene.instances[rep].to_world() * i.to_world().inverse()
                }
            })
            .collect()
    }
}

/// Bin coordinates of an instance (yaw, scale, then the cell phase per axis) and its distance
/// from their centre, in bins.
fn bins(
    i: &Placement,
    grid: &WorldGrid,
    yaw_step: f64,
    scale_step: f64,
    phase_bins: u32,
) -> (Vec<i64>, f64) {
    let (mut key, mut off) = (Vec::with_capacity(5), 0.0f64);
    // Bin of x (in bins), wrapped into 0..wrap where it is periodic.
    let mut put = |x: f64, wrap: Option<i64>| {
        let r = x.round();
        off += (x - r) * (x - r);
        key.push(wrap.map_or(r as i64, |w| (r as i64).rem_euclid(w)));
    };
    let turns = (360.0 / yaw_step).round().max(1.0);
    put(i.yaw.rem_euclid(360.0) / 360.0 * turns, Some(turns as i64));
    put(i.scale.ln() / (1.0 + scale_step).ln(), None);
    let q: DVec3 = (i.position - grid.origin) / grid.cell;
    for a in 0..3 {
        // Phases wrap: 0.99 of a cell is next to 0.0.
        put(
            (q[a] - q[a].floor()) * phase_bins as f64,
            Some(phase_bins as i64),
        );
    }
    (key, off.sqrt())
}

/// The classes of `scene`'s instances on `grid` under `sharing`.
pub fn classes(scene: &Scene, grid: &WorldGrid, sharing: &AloneWindows) -> Classes {
    let AloneWindows::Shared {
        yaw_step,
        scale_step,
        phase_bins,
    } = *sharing
    else {
        let n = scene.instances.len();
        return Classes {
            reps: (0..n).collect(),
            of: (0..n).collect(),
        };
    };
    // Tilted instances share only with the same tilt, bit for bit.
    type Key = (usize, Option<[u64; 4]>, Vec<i64>);
    let mut index: HashMap<Key, usize> = HashMap::new();
    let mut reps: Vec<(usize, f64)> = Vec::new();
    let mut of = Vec::with_capacity(scene.instances.len());
    for (k, i) in scene.instances.iter().enumerate() {
        let (b, off) = bins(i, grid, yaw_step, scale_step, phase_bins);
        let tilt = i.rotation.as_ref().map(|r| {
            [
                r.axis[0].to_bits(),
                r.axis[1].to_bits(),
                r.axis[2].to_bits(),
                r.angle.to_bits(),
            ]
        });
        let c = *index.entry((i.model, tilt, b)).or_insert_with(|| {
            reps.push((k, f64::INFINITY));
            reps.len() - 1
        });
        // The member nearest the bins' centre (the first of equals) is solved.
        if off < reps[c].1 {
            reps[c] = (k, off);
        }
        of.push(c);
    }
    Classes {
        reps: reps.into_iter().map(|r| r.0).collect(),
        of,
    }
}
