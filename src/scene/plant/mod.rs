//! Procedural plants: a seeded, deterministic generator of trunks, branches and real leaf
//! polygons, with named presets (presets.rs). Metres, z up, the plant's base at the origin.
//!
//! Growth: the trunk (or several stems) is a chain of segments bent by a random walk and a
//! vertical bias (gravitropism, or droop when negative). Each branch spawns children along its
//! upper part at the golden angle, each turned away from its parent by the level's branching
//! angle, with a length following the crown envelope. Branches are tapered tubes; the last
//! levels carry leaves (blades cupped about the midrib, facing up), or needles.

pub mod export;
pub mod presets;
pub mod preview;

use glam::DVec3;

use crate::random::SplitMix64;
use crate::voxels::mesh::Mesh;

/// A generated plant: vertices with texture coordinates, and per triangle leaf or bark.
#[derive(Clone, Debug, Default)]
pub struct PlantMesh {
    pub positions: Vec<DVec3>,
    /// One (u, v) per position: around and along a branch, across and along a leaf.
    pub uvs: Vec<[f64; 2]>,
    pub triangles: Vec<[u32; 3]>,
    pub leaf: Vec<bool>,
}

impl PlantMesh {
    /// The voxeliser's view: leaves and bark, all of it opaque.
    pub fn to_mesh(&self) -> Mesh {
        Mesh {
            positions: self.positions.clone(),
            triangles: self.triangles.clone(),
            leaf: self.leaf.clone(),
            opacity: vec![1.0; self.triangles.len()],
        }
    }

    pub fn leaf_triangles(&self) -> usize {
        self.leaf.iter().filter(|&&l| l).count()
    }
}

/// How a child's length depends on where it leaves its parent (t in [0, 1] from the base).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Envelope {
    /// Longest in the middle: a rounded broadleaf crown.
    Round,
    /// Longest at the base: a conifer's cone.
    Cone,
}

/// Leaf blade outline.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LeafShape {
    /// Broad, heart-shaped blade (catalpa), `n` outline points per side.
    Heart { n: usize },
    /// Ovate blade, `n` outline points per side.
    Ovate { n: usize },
    /// A needle: a thin quad.
    Needle,
}

/// One branching level (level 0 is the trunk or stems).
#[derive(Clone, Copy, Debug)]
pub struct Level {
    /// Children per branch of this level (on the next level).
    pub children: usize,
    /// Angle between a child and this branch, degrees.
    pub angle: f64,
    /// Child length relative to this branch.
    pub length_ratio: f64,
    /// Children start this far along the branch.
    pub start: f64,
    /// Tube sides.
    pub sides: usize,
    /// Segments per branch.
    pub segments: usize,
}

#[derive(Clone, Debug)]
pub struct Params {
    pub name: &'static str,
    /// Stems from the ground (1: a tree; more: a shrub).
    pub stems: usize,
    /// Spread of the stems from vertical, degrees.
    pub stem_spread: f64,
    pub height: f64,
    pub trunk_radius: f64,
    /// Radius of a child relative to its parent where it starts.
    pub radius_ratio: f64,
    pub levels: Vec<Level>,
    pub envelope: Envelope,
    /// Bend per metre toward +z (negative: droop).
    pub up_bias: f64,
    /// Random bend per segment, radians.
    pub wiggle: f64,
    /// Leaves per metre on branches of level `leaf_level` and deeper.
    pub leaves_per_m: f64,
    pub leaf_level: usize,
    pub leaf_length: f64,
    pub leaf_width: f64,
    /// Angle of the leaf from its twig, degrees.
    pub leaf_angle: f64,
    pub leaf_shape: LeafShape,
    /// Sag of the blade edges relative to its width (cupping about the midrib).
    pub cup: f64,
}

impl Params {
    /// Name of the foliage material in exported OBJ files.
    pub fn leaf_material(&self) -> &'static str {
        match self.leaf_shape {
            LeafShape::Needle => "needles",
            _ => "leaf",
        }
    }
}

struct Branch {
    start: DVec3,
    dir: DVec3,
    length: f64,
    radius: f64,
    level: usize,
}

struct Growth<'a> {
    p: &'a Params,
    rng: SplitMix64,
    out: PlantMesh,
}

/// Generates the plant `p` from `seed`; the same (preset, seed) always gives the same mesh.
pub fn generate(p: &Params, seed: u64) -> PlantMesh {
    let mut g = Growth {
        p,
        rng: SplitMix64(seed ^ xxhash_rust::xxh3::xxh3_64(p.name.as_bytes())),
        out: PlantMesh::default(),
    };
    for s in 0..p.stems {
        let (tilt, az) = if p.stems == 1 {
            (0.0, 0.0)
        } else {
            (
                p.stem_spread.to_radians() * (0.5 + 0.5 * g.rng.uniform()),
                s as f64 * GOLDEN + g.rng.uniform() * 0.3,
            )
        };
        let dir = DVec3::new(tilt.sin() * az.cos(), tilt.sin() * az.sin(), tilt.cos());
        let offset = if p.stems == 1 {
            DVec3::ZERO
        } else {
            DVec3::new(az.cos(), az.sin(), 0.0) * p.trunk_radius * 2.0
        };
        let length = p.height
            * if p.stems == 1 {
                1.0
            } else {
                0.8 + 0.2 * g.rng.uniform()
            };
        g.grow(Branch {
            start: offset,
            dir,
            length,
            radius: p.trunk_radius,
            level: 0,
        });
    }
    g.out
}

const GOLDEN: f64 = 2.399_963_229_728_653; // 137.5 degrees

impl Growth<'_> {
    fn jitter(&mut self, amount: f64) -> f64 {
        (self.rng.uniform() * 2.0 - 1.0) * amount
    }

    fn grow(&mut self, b: Branch) {
        let p = self.p;
        let lv = p.levels[b.level.min(p.levels.len() - 1)];
        let seg = lv.segments.max(1);
        let dl = b.length / seg as f64;
        // The branch's centre line.
        let mut pts = vec![b.start];
        let mut dirs = vec![b.dir];
        let mut d = b.dir;
        // Trunks and stems stay straighter than branches.
        let wiggle = if b.level == 0 {
            0.3 * p.wiggle
        } else {
            p.wiggle
        };
        for _ in 0..seg {
            let last = *pts.last().unwrap();
            pts.push(last + d * dl);
            let bend = DVec3::new(
                self.jitter(wiggle),
                self.jitter(wiggle),
                self.jitter(wiggle),
            );
            d = (d + DVec3::Z * p.up_bias * dl + bend).normalize_or(d);
            dirs.push(d);
        }
        let radius_at = |t: f64| b.radius * (1.0 - 0.7 * t);
        self.tube(&pts, &dirs, &radius_at, lv.sides.max(3));
        let last_level = b.level + 1 >= p.levels.len();
        if !last_level && lv.children > 0 {
            let mut az = self.rng.uniform() * std::f64::consts::TAU;
            for c in 0..lv.children {
                let t = lv.start + (1.0 - lv.start) * (c as f64 + 0.5) / lv.children as f64;
                let t = (t + self.jitter(0.3 / lv.children as f64)).clamp(lv.start, 1.0);
                az += GOLDEN;
                let (at, along) = sample(&pts, &dirs, t);
                let angle = (lv.angle + self.jitter(10.0)).to_radians();
                let dir = turn(along, angle, az);
                let shape = match p.envelope {
                    Envelope::Round => 0.35 + 0.65 * (std::f64::consts::PI * (0.2 + 0.8 * t)).sin(),
                    Envelope::Cone => 1.0 - 0.85 * t,
                };
                let length = b.length * lv.length_ratio * shape * (0.85 + 0.3 * self.rng.uniform());
                self.grow(Branch {
                    start: at,
                    dir,
                    length,
                    radius: radius_at(t) * p.radius_ratio,
                    level: b.level + 1,
                });
            }
        }
        if b.level >= p.leaf_level {
            let n = (b.length * p.leaves_per_m).round() as usize;
            let mut az = self.rng.uniform() * std::f64::consts::TAU;
            for k in 0..n {
                let t = 0.15 + 0.85 * (k as f64 + 0.5) / n as f64;
                az += GOLDEN;
                let (at, along) = sample(&pts, &dirs, t);
                let angle = (p.leaf_angle + self.jitter(15.0)).to_radians();
                let size = 0.8 + 0.4 * self.rng.uniform();
                self.leaf(at, turn(along, angle, az), size);
            }
        }
    }

    /// A tapered tube along `pts`, with a frame carried along by parallel transport.
    fn tube(&mut self, pts: &[DVec3], dirs: &[DVec3], radius: &dyn Fn(f64) -> f64, sides: usize) {
        let out = &mut self.out;
        let base = out.positions.len() as u32;
        let mut normal = any_perpendicular(dirs[0]);
        for (k, (&c, &d)) in pts.iter().zip(dirs).enumerate() {
            normal = (normal - d * normal.dot(d)).normalize_or(any_perpendicular(d));
            let binormal = d.cross(normal);
            let t = k as f64 / (pts.len() - 1) as f64;
            let r = radius(t);
            for s in 0..sides {
                let a = s as f64 / sides as f64 * std::f64::consts::TAU;
                out.positions
                    .push(c + (normal * a.cos() + binormal * a.sin()) * r);
                out.uvs.push([s as f64 / sides as f64, t]);
            }
        }
        let ring = sides as u32;
        for k in 0..(pts.len() - 1) as u32 {
            for s in 0..ring {
                let (a, b) = (base + k * ring + s, base + k * ring + (s + 1) % ring);
                let (c, d) = (a + ring, b + ring);
                out.triangles.extend([[a, b, d], [a, d, c]]);
                out.leaf.extend([false, false]);
            }
        }
    }

    /// A leaf blade from `at` along `dir`, facing up as far as its direction allows.
    fn leaf(&mut self, at: DVec3, dir: DVec3, size: f64) {
        let p = self.p;
        let (len, wid) = (p.leaf_length * size, p.leaf_width * size);
        let side = {
            let s = dir.cross(DVec3::Z);
            let s = s.normalize_or(any_perpendicular(dir));
            // Random roll about the midrib.
            let roll = self.jitter(0.5);
            let up = dir.cross(s);
            (s * roll.cos() + up * roll.sin()).normalize()
        };
        let normal = side.cross(dir);
        let normal = if normal.z < 0.0 { -normal } else { normal };
        // Outline in blade coordinates (x along the midrib in [0, 1], y across in [-1/2, 1/2]).
        let outline: Vec<[f64; 2]> = match p.leaf_shape {
            LeafShape::Needle => vec![[0.0, -0.5], [1.0, -0.5], [1.0, 0.5], [0.0, 0.5]],
            LeafShape::Heart { n } | LeafShape::Ovate { n } => {
                let heart = matches!(p.leaf_shape, LeafShape::Heart { .. });
                let mut o = vec![[0.0, 0.0]];
                let half: Vec<[f64; 2]> = (1..=n)
                    .map(|i| {
                        let x = i as f64 / (n + 1) as f64;
                        // Widest near a third of the length; a heart's lobes reach back.
                        let w = if heart {
                            0.5 * (std::f64::consts::PI * x.powf(0.75)).sin().powf(0.8)
                        } else {
                            0.5 * (std::f64::consts::PI * x).sin()
                        };
                        [x, w]
                    })
                    .collect();
                o.extend(half.iter().copied());
                o.push([1.0, 0.0]);
                o.extend(half.iter().rev().map(|&[x, w]| [x, -w]));
                o
            }
        };
        let out = &mut self.out;
        let base = out.positions.len() as u32;
        for &[x, y] in &outline {
            let sag = -p.cup * wid * (2.0 * y) * (2.0 * y);
            out.positions
                .push(at + dir * (x * len) + side * (y * wid) + normal * sag);
            out.uvs.push([y + 0.5, x]);
        }
        let n = outline.len() as u32;
        if p.leaf_shape == LeafShape::Needle {
            out.triangles
                .extend([[base, base + 1, base + 2], [base, base + 2, base + 3]]);
            out.leaf.extend([true, true]);
        } else {
            // Fan from the petiole.
            for k in 1..n - 1 {
                out.triangles.push([base, base + k, base + k + 1]);
                out.leaf.push(true);
            }
        }
    }
}

/// Point and direction at fraction `t` along a polyline.
fn sample(pts: &[DVec3], dirs: &[DVec3], t: f64) -> (DVec3, DVec3) {
    let f = t.clamp(0.0, 1.0) * (pts.len() - 1) as f64;
    let k = (f.floor() as usize).min(pts.len() - 2);
    let u = f - k as f64;
    (
        pts[k].lerp(pts[k + 1], u),
        dirs[k].lerp(dirs[k + 1], u).normalize_or(dirs[k]),
    )
}

/// `d` turned away from itself by `angle`, toward azimuth `az` about it.
fn turn(d: DVec3, angle: f64, az: f64) -> DVec3 {
    let n = any_perpendicular(d);
    let b = d.cross(n);
    let away = n * az.cos() + b * az.sin();
    (d * angle.cos() + away * angle.sin()).normalize()
}

/// A unit vector perpendicular to `d`, stable for every direction.
fn any_perpendicular(d: DVec3) -> DVec3 {
    let helper = if d.x.abs() < 0.6 { DVec3::X } else { DVec3::Y };
    d.cross(helper).normalize()
}
