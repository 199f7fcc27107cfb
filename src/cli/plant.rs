//! `forestcl plant --preset NAME --seed S -o tree.obj`: a procedural plant as OBJ + MTL, with a
//! PNG preview (front and top views) beside it.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use forestcl::scene::plant::{export::write_obj, generate, presets, preview};

#[derive(Args)]
pub struct PlantArgs {
    /// One of: catalpa, conifer, shrub, sapling, small.
    #[arg(long)]
    preset: String,
    /// Seed: the same preset and seed always give the same plant.
    #[arg(long, value_parser = super::values::whole::<u64>, default_value_t = 1)]
    seed: u64,
    /// Output OBJ; the MTL and `<name>.preview.png` are written beside it.
    #[arg(short, long)]
    out: PathBuf,
    /// Skip the PNG preview.
    #[arg(long)]
    no_preview: bool,
}

pub fn run(a: PlantArgs) -> anyhow::Result<()> {
    let params = presets::preset(&a.preset)?;
    let t = Instant::now();
    let mesh = generate(&params, a.seed);
    let gen_s = t.elapsed().as_secs_f64();
    write_obj(&mesh, params.leaf_material(), &a.out)?;
    let m = mesh.to_mesh();
    let (lo, hi) = m.bounds().expect("a plant has triangles");
    println!(
        "{} (seed {}): {} triangles ({} leaf), {:.1} x {:.1} x {:.1} m, leaf area {:.1} m^2, generated in {:.2} s",
        a.preset,
        a.seed,
        mesh.triangles.len(),
        mesh.leaf_triangles(),
        hi.x - lo.x,
        hi.y - lo.y,
        hi.z - lo.z,
        m.leaf_area(),
        gen_s
    );
    let mut wrote = vec![
        a.out.display().to_string(),
        a.out.with_extension("mtl").display().to_string(),
    ];
    if !a.no_preview {
        let png = a.out.with_extension("preview.png");
        preview::write(&mesh, 512, &png)?;
        wrote.push(png.display().to_string());
    }
    println!("wrote {}", wrote.join(", "));
    Ok(())
}
