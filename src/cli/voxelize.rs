//! `forestcl voxelize MODEL|--preset NAME --size N --out DIR`: a model's density and per-band optics on its
//! lattice, as .npy files for inspection, with a JSON summary. Empty nodes hold zeros.

use std::path::PathBuf;

use clap::Args;
use forestcl::config::{MaterialKind, ModelDef};
use forestcl::io::{atomic::Outputs, npy::stage_f32};
use forestcl::scene::load::load_model;
use forestcl::scene::obj::UpAxis;
use forestcl::scene::optics::{default_bands, mix};
use forestcl::voxels::voxelize::voxelize;

#[derive(Args)]
pub struct VoxelizeArgs {
    /// Wavefront OBJ file (with its MTL and textures beside it).
    #[arg(required_unless_present = "preset", conflicts_with = "preset")]
    model: Option<PathBuf>,
    /// A procedural plant instead of an OBJ (catalpa, conifer, shrub, sapling, small).
    #[arg(long)]
    preset: Option<String>,
    /// Seed of the procedural plant.
    #[arg(long, value_parser = super::values::whole::<u64>, default_value_t = 1)]
    seed: u64,
    /// Nodes on the model's longest edge, one empty node of padding included on each side.
    #[arg(long, value_parser = super::values::count::<usize>, default_value_t = 128)]
    size: usize,
    /// The model's up axis.
    #[arg(long, value_enum, default_value = "y")]
    up: UpAxis,
    /// Model units to metres.
    #[arg(long, value_parser = super::values::positive, default_value_t = 1.0)]
    scale: f64,
    /// Leaf or wood per material, overriding the name and alpha-map rules, e.g.
    /// `--materials Twig=leaf,Trunk=wood` (names are case-sensitive).
    #[arg(long, value_delimiter = ',', value_parser = parse_material)]
    materials: Vec<(String, MaterialKind)>,
    /// Output folder: nu.npy, wood_share.npy, sigma_s_<band>.npy, sigma_a_<band>.npy, g_<band>.npy,
    /// voxels.json.
    #[arg(long)]
    out: PathBuf,
}

fn parse_material(s: &str) -> Result<(String, MaterialKind), String> {
    let (name, kind) = s
        .rsplit_once('=')
        .ok_or_else(|| format!("expected NAME=leaf or NAME=wood, got {s:?}"))?;
    let kind = match kind.trim() {
        "leaf" => MaterialKind::Leaf,
        "wood" => MaterialKind::Wood,
        k => return Err(format!("{k:?} is neither leaf nor wood (in {s:?})")),
    };
    Ok((name.trim().to_string(), kind))
}

pub fn run(a: VoxelizeArgs) -> anyhow::Result<()> {
    if !(a.scale > 0.0 && a.scale.is_finite()) {
        anyhow::bail!("invalid --scale {}: must be a positive number", a.scale);
    }
    let up = a.up;
    let def = ModelDef {
        name: "model".into(),
        obj: a.model.clone(),
        preset: a.preset.clone(),
        seed: a.seed,
        up,
        scale: a.scale,
        materials: a.materials.iter().cloned().collect(),
        optics: None,
        material_optics: Default::default(),
        lattice: None,
        leaf_colour: Default::default(),
        shading: Default::default(),
    };
    let model = load_model(&def, std::path::Path::new("."))?;
    let label = match (&a.model, &a.preset) {
        (Some(p), _) => p.display().to_string(),
        (_, Some(p)) => format!("preset {p} (seed {})", a.seed),
        _ => unreachable!("clap requires one"),
    };
    for w in model.warnings(&label) {
        eprintln!("warning: {w}");
    }
    let vox = voxelize(&model.mesh, a.size)?;
    let frame = vox.frame;
    let d = frame.dims;
    let shape = d.as_array();
    // Every file of the folder is committed together, or none.
    let mut files = Outputs::default();
    stage_f32(&mut files, &a.out.join("nu.npy"), &shape, &vox.nu)?;
    let share = vox
        .wood_share
        .clone()
        .unwrap_or_else(|| vec![0.0; d.nodes()]);
    stage_f32(&mut files, &a.out.join("wood_share.npy"), &shape, &share)?;
    for band in default_bands() {
        let mut fields = [
            vec![0.0f32; d.nodes()],
            vec![0.0f32; d.nodes()],
            vec![0.0f32; d.nodes()],
        ];
        for k in (0..d.nodes()).filter(|&k| vox.nu[k] > 0.0) {
            let (s, ab, g) = mix(&band, share[k] as f64)?;
            fields[0][k] = s as f32;
            fields[1][k] = ab as f32;
            fields[2][k] = g as f32;
        }
        for (name, f) in ["sigma_s", "sigma_a", "g"].iter().zip(&fields) {
            stage_f32(
                &mut files,
                &a.out.join(format!("{name}_{}.npy", band.name)),
                &shape,
                f,
            )?;
        }
    }
    let (leaf_area, clip_s) = (vox.leaf_area, vox.clip_seconds);
    let summary = serde_json::json!({
        "model": label,
        "dims": shape,
        "lambda_m": frame.lambda,
        "model_to_lattice": frame.model_to_lattice().to_cols_array(),
        "triangles": model.mesh.triangles.len(),
        "materials": model.materials,
        "leaf_area_m2": model.mesh.leaf_area(),
        "clipped_leaf_area_m2": leaf_area,
        "wood_area_m2": vox.wood_area,
        "clip_seconds": clip_s,
    });
    files.stage(
        &a.out.join("voxels.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    files.commit()?;
    println!(
        "{}: {} triangles on {}x{}x{} nodes of {:.4} m; leaf area {:.3} m^2 (clipped {:.3}), {:.3} s; wrote {}",
        label,
        model.mesh.triangles.len(),
        d.nx,
        d.ny,
        d.nz,
        frame.lambda,
        model.mesh.leaf_area(),
        leaf_area,
        clip_s,
        a.out.display()
    );
    Ok(())
}
