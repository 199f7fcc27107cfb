//! A plant as Wavefront OBJ + MTL that other tools open: positions, texture coordinates, and
//! two materials (bark, and leaf or needles), with diffuse colours from the built-in optics.

use std::fmt::Write as _;
use std::path::Path;

use super::PlantMesh;
use crate::error::Result;
use crate::io::atomic::Outputs;
use crate::scene::optics::{default_bands, BARK_ALBEDO};

/// Writes `path` (OBJ) and the MTL beside it, both atomically. `leaf_material` names the
/// foliage material (our loader takes names with leaf/needle/foliage for leaves).
pub fn write_obj(mesh: &PlantMesh, leaf_material: &str, path: &Path) -> Result<()> {
    let mtl_path = path.with_extension("mtl");
    let mtl_name = mtl_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    // Leaf colour: the reflectance of the built-in bands (red, green, blue).
    let bands = default_bands();
    let r = |name: &str| {
        bands
            .iter()
            .find(|b| b.name == name)
            .map(|b| b.reflectance)
            .unwrap_or(0.1)
    };
    let mut mtl = String::from("# forestcl procedural plant\n");
    let _ = writeln!(
        mtl,
        "newmtl bark\nKd {0:.4} {0:.4} {0:.4}\nKs 0 0 0\nd 1\nillum 1\n",
        BARK_ALBEDO
    );
    let _ = writeln!(
        mtl,
        "newmtl {leaf_material}\nKd {:.5} {:.5} {:.5}\nKs 0.02 0.02 0.02\nd 1\nillum 2",
        r("red"),
        r("green"),
        r("blue")
    );
    let mut obj = String::with_capacity(mesh.positions.len() * 60 + mesh.triangles.len() * 30);
    let _ = writeln!(
        obj,
        "# forestcl procedural plant: {} triangles ({} leaf), metres, z up\nmtllib {mtl_name}",
        mesh.triangles.len(),
        mesh.leaf_triangles()
    );
    for p in &mesh.positions {
        let _ = writeln!(obj, "v {:.6} {:.6} {:.6}", p.x, p.y, p.z);
    }
    for t in &mesh.uvs {
        let _ = writeln!(obj, "vt {:.5} {:.5}", t[0], t[1]);
    }
    for (leaf, name) in [(false, "bark"), (true, leaf_material)] {
        let _ = writeln!(obj, "g {name}\nusemtl {name}");
        for (t, tri) in mesh.triangles.iter().enumerate() {
            if mesh.leaf[t] == leaf {
                let [a, b, c] = tri.map(|i| i + 1);
                let _ = writeln!(obj, "f {a}/{a} {b}/{b} {c}/{c}");
            }
        }
    }
    let mut out = Outputs::default();
    out.stage(path, obj.as_bytes())?;
    out.stage(&mtl_path, mtl.as_bytes())?;
    out.commit()
}
