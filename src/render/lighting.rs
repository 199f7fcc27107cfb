//! Baked lighting on the device: every model's bake in one payload buffer with a table saying
//! where each lies, and per frame, per instance, the three base solutions and weights that
//! relight it for the sun (the paper's section 3.1), found in the instance's own frame.

use glam::DVec3;

use super::layout::{RtBake, RtLight, CODEC_HAAR16, CODEC_HAAR32, CODEC_PLAIN};
use crate::accel::Accel;
use crate::bake::file::flux_slot;
use crate::compress::Precision;
use crate::config::LightingDef;
use crate::error::{Error, Result};
use crate::lattice::basis::select;
use crate::lattice::d3q19::is_axial;
use crate::lattice::sun::model_travel;
use crate::pipeline::BakeData;

/// Irradiance on a plane per unit density of an isotropic D3Q19 field: of 18 equal f_i, the
/// 5 that cross a plane from one side carry 5/18 of the density across it at unit normal speed.
pub const DENSITY_TO_IRRADIANCE: f64 = 5.0 / 18.0;
pub use super::layout::OPEN_SKY;

pub struct BakeSet {
    pub table: Vec<RtBake>,
    /// Plain bakes' fields per model in the device layout of [`plain_device_layout`] (empty
    /// after `tables_only`).
    pub payload: Vec<f32>,
    /// Compressed bakes' block indices and entries, and their coefficient words.
    pub ctable: Vec<u32>,
    pub cvalues: Vec<u32>,
    /// Per model, the base solutions its bake holds (index = payload slot); empty: no bake.
    pub solutions: Vec<Vec<usize>>,
}

impl BakeSet {
    /// The set without its data (payload and coefficients), once the device holds them.
    pub fn tables_only(self) -> BakeSet {
        BakeSet {
            payload: Vec::new(),
            ctable: Vec::new(),
            cvalues: Vec::new(),
            ..self
        }
    }
}

fn too_big(what: &str, n: usize) -> Error {
    Error::invalid(
        what,
        format!("{n} words"),
        "exceed the 2^32 one device buffer can index; use smaller lattices or compress",
    )
}

/// A plain bake's payload, [slot][band][node] as the bake file holds it (slots: the
/// solutions, then with `moments` their flux axes at `bake::file::flux_slot`), laid out for
/// the shading kernel: per solution, node after node, each node's floats together (its
/// bands, then its flux x, y and z bands). A fragment's sample of a solution then reads
/// a few cache lines per corner instead of one per field (kernels/bake_sample.cl,
/// `rt_plain_at`). Appended to `out`.
pub fn plain_device_layout(
    payload: &[f32],
    (nodes, solutions, bands, moments): (usize, usize, usize, bool),
    out: &mut Vec<f32>,
) {
    let axes = if moments { 3 } else { 0 };
    let per = bands * (1 + axes);
    assert_eq!(payload.len(), solutions * per * nodes, "plain payload size");
    let field = |slot: usize, band: usize| &payload[(slot * bands + band) * nodes..][..nodes];
    let start = out.len();
    out.resize(start + payload.len(), 0.0);
    for s in 0..solutions {
        let group = &mut out[start + s * nodes * per..][..nodes * per];
        for c in 0..per {
            let (slot, band) = match c / bands {
                0 => (s, c % bands),
                a => (flux_slot(solutions, s, a - 1), c % bands),
            };
            for (node, v) in field(slot, band).iter().enumerate() {
                group[node * per + c] = *v;
            }
        }
    }
}

/// Puts the models' bakes (None: the model has none) into the device's buffers.
pub fn bake_set(bakes: &[Option<&BakeData>]) -> Result<BakeSet> {
    let mut set = BakeSet {
        table: Vec::new(),
        payload: Vec::new(),
        ctable: Vec::new(),
        cvalues: Vec::new(),
        solutions: Vec::new(),
    };
    for b in bakes {
        let Some(b) = b else {
            set.table.push(RtBake {
                ground: [-1.0; 3],
                ..RtBake::default()
            });
            set.solutions.push(Vec::new());
            continue;
        };
        let h = b.header();
        if h.dims.iter().any(|&d| d < 2) {
            return Err(Error::invalid(
                "bake dims",
                format!("{:?}", h.dims),
                "need at least 2 nodes per axis",
            ));
        }
        let m = glam::Mat4::from_cols_array(&h.model_to_lattice);
        let row = |i: usize| m.row(i).to_array();
        // Which solved band serves r, g and b: by name, else in order (grey: band 0).
        let band = |name: &str, k: usize| -> u32 {
            if h.solved_bands == 1 {
                return 0;
            }
            h.bands
                .iter()
                .position(|b| b.name == name)
                .unwrap_or(k.min(h.solved_bands - 1)) as u32
        };
        let mut t = RtBake {
            m2l: [row(0), row(1), row(2)],
            dims: [
                h.dims[0] as u32,
                h.dims[1] as u32,
                h.dims[2] as u32,
                h.nodes() as u32,
            ],
            bands: h.solved_bands as u32,
            rgb_band: [band("red", 0), band("green", 1), band("blue", 2)],
            moments: if h.moments {
                h.solutions.len() as u32
            } else {
                0
            },
            ground: [-1.0; 3],
            ..RtBake::default()
        };
        if let Some(g) = &h.ground {
            for c in 0..3 {
                let a = g.get(t.rgb_band[c] as usize).copied().unwrap_or(0.0);
                t.ground[c] = crate::bake::lattice_ground_albedo(a) as f32;
            }
        }
        match b {
            BakeData::Plain(p) => {
                if set.payload.len() + p.payload.len() > u32::MAX as usize {
                    return Err(too_big("plain bakes", set.payload.len() + p.payload.len()));
                }
                t.codec = CODEC_PLAIN;
                t.offset = set.payload.len() as u32;
                let shape = (h.nodes(), h.solutions.len(), h.solved_bands, h.moments);
                plain_device_layout(&p.payload, shape, &mut set.payload);
            }
            BakeData::Compressed(c) => {
                let n = set.ctable.len() + c.index.len() + c.entries.len();
                if n > u32::MAX as usize {
                    return Err(too_big("compressed bake tables", n));
                }
                let per_word = c.codec.precision.per_word();
                let codec = match c.codec.precision {
                    Precision::F32 => CODEC_HAAR32,
                    Precision::F16 => CODEC_HAAR16,
                };
                if per_word * (set.cvalues.len() + c.words.len()) > u32::MAX as usize {
                    return Err(too_big(
                        "compressed coefficients",
                        set.cvalues.len() + c.words.len(),
                    ));
                }
                t.codec = codec;
                t.blocks = [
                    c.blocks[0] as u32,
                    c.blocks[1] as u32,
                    c.blocks[2] as u32,
                    c.slots() as u32,
                ];
                t.offset = set.ctable.len() as u32;
                set.ctable.extend_from_slice(&c.index);
                t.entries = set.ctable.len() as u32;
                set.ctable.extend_from_slice(&c.entries);
                // Each model's coefficients start on a word, counted in its own units.
                t.values = (per_word * set.cvalues.len()) as u32;
                set.cvalues.extend_from_slice(&c.words);
            }
        }
        set.table.push(t);
        set.solutions.push(h.solutions.clone());
    }
    // Device buffers may not be empty.
    for v in [&mut set.ctable, &mut set.cvalues] {
        if v.is_empty() {
            v.push(0);
        }
    }
    if set.payload.is_empty() {
        set.payload.push(0.0);
    }
    Ok(set)
}

/// Per instance (TLAS order): blend for photons travelling along `-to_sun`, in each instance's
/// model frame (rotation undone), with the scene's lighting scales folded in.
pub fn instance_lights(
    accel: &Accel,
    set: &BakeSet,
    to_sun: DVec3,
    sun_up: bool,
    lighting: &LightingDef,
) -> Result<Vec<RtLight>> {
    let travel = -to_sun.normalize();
    accel
        .instances
        .iter()
        .map(|inst| {
            let sols = &set.solutions[inst.model as usize];
            let slot = |j: usize| {
                sols.iter()
                    .position(|&s| s == j)
                    .map(|p| p as i32)
                    .unwrap_or(-1)
            };
            let mut l = RtLight {
                slot: [-1; 4],
                w: [0.0; 4],
            };
            if sols.is_empty() {
                return Ok(l);
            }
            if sun_up && lighting.indirect > 0.0 {
                let d = model_travel(&inst.world_to_object, travel);
                let b = select(d.to_array())?;
                for k in 0..3 {
                    let j = b.indices[k];
                    let speed = if is_axial(j) {
                        1.0
                    } else {
                        std::f64::consts::SQRT_2
                    };
                    l.slot[k] = slot(j);
                    if l.slot[k] < 0 {
                        // Never dropped silently: the bake was made for other suns.
                        return Err(Error::invalid(
                            "sun",
                            format!("direction {travel:.3}"),
                            &format!(
                                "model {}'s bake lacks base solution B_{j}, which this sun selects: bake with this sun in the reach (pipeline::reach::Reach)",
                                inst.model
                            ),
                        ));
                    }
                    l.w[k] =
                        (b.weights[k] / speed * DENSITY_TO_IRRADIANCE * lighting.indirect) as f32;
                }
            }
            if lighting.ambient > 0.0 {
                l.slot[3] = slot(0);
                l.w[3] = if l.slot[3] >= 0 {
                    (lighting.ambient / OPEN_SKY) as f32
                } else {
                    0.0
                };
            }
            Ok(l)
        })
        .collect()
}
