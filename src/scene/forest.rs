//! Forests: instances from a stem map or a Poisson-disk layout, each with a random yaw, a model
//! (mapped from its species, or drawn from the forest's models) and a scale.

use std::path::Path;

use glam::DVec3;

use super::poisson::poisson_disk;
use super::stem_map::read_stem_map;
use super::Placement;
use crate::config::{ForestDef, ScaleBy, StemColumn};
use crate::error::{Error, Result};
use crate::random::SplitMix64;

/// Where a forest's stems go. `model_index` maps a model name to its index and `model_height`
/// gives a model's height in metres (for scale by height).
pub use super::BYTES_PER_INSTANCE;

/// "X m for trees Y m tall" when several stems lie closer together than a tree is tall (a
/// unit-square or centimetre map read as metres).
fn implausibly_small(p: &[Placement], height: &dyn Fn(usize) -> f64) -> Option<String> {
    if p.len() < 4 {
        return None;
    }
    let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    for i in p {
        lo = lo.min(i.position);
        hi = hi.max(i.position);
    }
    let across = (hi - lo).truncate().max_element();
    let mut h: Vec<f64> = p.iter().map(|i| height(i.model) * i.scale).collect();
    h.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let tall = h[h.len() / 2];
    // Real plots put few stems within one crown's height of each other.
    let per_crown = p.len() as f64 * (tall * tall) / (across * across).max(1e-12);
    (per_crown > 50.0).then(|| format!("{across:.2} m for trees {tall:.1} m tall"))
}

pub fn forest_placements(
    def: &ForestDef,
    which: usize,
    dir: &Path,
    model_index: &dyn Fn(&str) -> Option<usize>,
    model_height: &dyn Fn(usize) -> f64,
    warnings: &mut Vec<String>,
) -> Result<Vec<Placement>> {
    let name = format!("forest[{which}]");
    let invalid = |what: &str, value: String, why: &str| {
        Error::invalid(&format!("{name}.{what}"), value, why)
    };
    if def.models.is_empty() && def.stem_map.as_ref().is_none_or(|s| s.species.is_empty()) {
        return Err(invalid("models", "[]".into(), "name at least one model"));
    }
    let pool: Vec<usize> = def
        .models
        .iter()
        .map(|m| {
            model_index(m)
                .ok_or_else(|| invalid("models", format!("{m:?}"), "no model of that name"))
        })
        .collect::<Result<_>>()?;
    let mut rng = SplitMix64(def.seed ^ 0xF0_2E57 ^ ((which as u64) << 32));
    let draw = |rng: &mut SplitMix64| -> Result<usize> {
        pool.get((rng.uniform() * pool.len() as f64) as usize % pool.len().max(1))
            .copied()
            .ok_or_else(|| {
                invalid(
                    "models",
                    "[]".into(),
                    "stems of unmapped species need models to draw from",
                )
            })
    };
    let mut out = Vec::new();
    match (&def.stem_map, &def.poisson) {
        (Some(sm), None) => {
            let path = dir.join(&sm.file);
            let mut columns = sm.columns.clone();
            if let Some(c) = &sm.species_column {
                if columns
                    .insert(StemColumn::Species, c.clone())
                    .is_some_and(|o| &o != c)
                {
                    return Err(invalid(
                        "stem_map.species_column",
                        format!("{c:?}"),
                        "differs from columns.species: give one",
                    ));
                }
            }
            let map = read_stem_map(&path, &columns)?;
            let metres = match (sm.units, sm.scale) {
                (Some(_), Some(_)) => {
                    return Err(invalid(
                        "stem_map.scale",
                        format!("{:?}", sm.scale),
                        "give units or scale, not both",
                    ))
                }
                (Some(u), None) => u.metres(),
                (None, Some(s)) if s > 0.0 && s.is_finite() => s,
                (None, Some(s)) => {
                    return Err(invalid(
                        "stem_map.scale",
                        s.to_string(),
                        "must be a positive number",
                    ))
                }
                (None, None) => 1.0,
            };
            if sm.offset.iter().any(|v| !v.is_finite()) || def.offset.iter().any(|v| !v.is_finite())
            {
                return Err(invalid(
                    "stem_map.offset",
                    format!("{:?}", sm.offset),
                    "must be finite",
                ));
            }
            if !sm.species.is_empty() && !map.has.contains_key(&StemColumn::Species) {
                return Err(Error::bad_file(
                    &path,
                    format!(
                        "{name}.stem_map.species maps species, but the file has no species column (columns: {}); name it with species_column",
                        map.header.join(", ")
                    ),
                ));
            }
            let seen: std::collections::BTreeSet<&str> = map
                .stems
                .iter()
                .filter_map(|s| s.species.as_deref())
                .collect();
            for sp in sm.species.keys().filter(|s| !seen.contains(s.as_str())) {
                warnings.push(format!(
                    "{name}.stem_map.species.{sp:?} is never used: no stem of {} has that species",
                    sm.file.display()
                ));
            }
            let scale_by = sm
                .scale_by
                .unwrap_or(if map.has.contains_key(&StemColumn::Height) {
                    ScaleBy::Height
                } else if map.has.contains_key(&StemColumn::Dbh) {
                    ScaleBy::Dbh
                } else {
                    ScaleBy::None
                });
            if !(sm.reference_dbh_cm.is_finite() && sm.reference_dbh_cm > 0.0) {
                return Err(invalid(
                    "stem_map.reference_dbh_cm",
                    sm.reference_dbh_cm.to_string(),
                    "must be positive",
                ));
            }
            for (species, m) in &sm.species {
                if model_index(m).is_none() {
                    return Err(invalid(
                        &format!("stem_map.species.{species}"),
                        format!("{m:?}"),
                        "no model of that name",
                    ));
                }
            }
            for stem in &map.stems {
                let model = match stem.species.as_ref().and_then(|s| sm.species.get(s)) {
                    Some(m) => model_index(m).expect("checked above"),
                    None => draw(&mut rng)?,
                };
                let at = |what: &str| Error::bad_file(&path, format!("line {}: {what}", stem.line));
                let scale = match scale_by {
                    ScaleBy::Height => {
                        stem.height_m.ok_or_else(|| at("no height to scale by"))?
                            / model_height(model)
                    }
                    ScaleBy::Dbh => {
                        stem.dbh_cm.ok_or_else(|| at("no dbh to scale by"))? / sm.reference_dbh_cm
                    }
                    ScaleBy::None => 1.0,
                };
                if !(scale > 0.0 && scale.is_finite()) {
                    return Err(at(&format!("scale {scale} from this stem is not positive")));
                }
                out.push(Placement {
                    model,
                    position: DVec3::new(
                        stem.x * metres + sm.offset[0] + def.offset[0],
                        stem.y * metres + sm.offset[1] + def.offset[1],
                        0.0,
                    ),
                    yaw: rng.uniform() * 360.0,
                    rotation: None,
                    scale,
                    origin: format!("{name}, {} line {}", sm.file.display(), stem.line),
                });
            }
            if let Some(w) = implausibly_small(&out, model_height) {
                warnings.push(format!(
                    "{name}: the stems of {} lie within {w}: are its coordinates in metres? set [forest.stem_map] units or scale",
                    sm.file.display()
                ));
            }
        }
        (None, Some(p)) => {
            let [lo, hi] = p.area;
            let ok = p.min_distance.is_finite()
                && p.min_distance > 0.0
                && hi[0] > lo[0]
                && hi[1] > lo[1];
            if !ok {
                return Err(invalid(
                    "poisson",
                    format!("area {:?}, min_distance {}", p.area, p.min_distance),
                    "needs an area with x1 > x0, y1 > y0 and min_distance > 0",
                ));
            }
            if !(p.scale[0] > 0.0 && p.scale[1] >= p.scale[0]) {
                return Err(invalid(
                    "poisson.scale",
                    format!("{:?}", p.scale),
                    "needs 0 < min <= max",
                ));
            }
            // A maximal packing puts about 0.68 / (pi r^2 / 4) stems on each square metre.
            let area = (hi[0] - lo[0]) * (hi[1] - lo[1]);
            let fits = 0.9 * area / (std::f64::consts::PI * p.min_distance.powi(2) / 4.0);
            let stems = fits.min(p.max_count.map_or(f64::MAX, |m| m as f64));
            crate::budget::check(
                &format!(
                    "{name}.poisson: about {stems:.3e} stems ({:.0} m^2 at min_distance {} m)",
                    area, p.min_distance
                ),
                stems * BYTES_PER_INSTANCE,
                "raise min_distance, shrink the area or set max_count",
            )?;
            let pts = poisson_disk(
                lo,
                hi,
                p.min_distance,
                &mut rng,
                p.max_count.unwrap_or(usize::MAX),
            );
            for (k, q) in pts.iter().enumerate() {
                let model = draw(&mut rng)?;
                out.push(Placement {
                    model,
                    position: DVec3::new(q[0] + def.offset[0], q[1] + def.offset[1], 0.0),
                    yaw: rng.uniform() * 360.0,
                    rotation: None,
                    scale: p.scale[0] + (p.scale[1] - p.scale[0]) * rng.uniform(),
                    origin: format!("{name}, poisson stem {k}"),
                });
            }
        }
        _ => {
            return Err(invalid(
                "stem_map/poisson",
                "both or neither".into(),
                "give exactly one of [forest.stem_map] or [forest.poisson]",
            ))
        }
    }
    Ok(out)
}
