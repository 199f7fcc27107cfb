//! The sun's direction: from compass azimuth and elevation to a vector, and from the world
//! into an instance's model frame, where its lattice's base directions are chosen.

use glam::DVec3;

/// Unit vector toward the sun at compass azimuth `az` and elevation `el`, degrees.
pub fn sun_direction(az: f64, el: f64) -> DVec3 {
    let (a, e) = (az.to_radians(), el.to_radians());
    DVec3::new(a.sin() * e.cos(), a.cos() * e.cos(), e.sin())
}

/// Direction `travel` (world frame) in the model frame of the instance whose world-to-object
/// rows are `r` (rotation and scale; `select` normalises).
pub fn model_travel(r: &[[f32; 4]; 3], travel: DVec3) -> DVec3 {
    let row = |i: usize| DVec3::new(r[i][0] as f64, r[i][1] as f64, r[i][2] as f64);
    DVec3::new(row(0).dot(travel), row(1).dot(travel), row(2).dot(travel))
}
