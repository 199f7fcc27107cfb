//! `forestcl info`: platforms and devices, and which one would be used.

use clap::Args;
use forestcl::cl::list_devices;
use forestcl::cl::runtime::{choose, DEVICE_ENV};

#[derive(Args)]
pub struct InfoArgs {
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn run(a: InfoArgs) -> anyhow::Result<()> {
    let devices = list_devices()?;
    let sel = std::env::var(DEVICE_ENV).ok();
    let chosen = choose(&devices, sel.as_deref())?;
    // Without a program only OpenCL 3.0 devices report their group multiple; a runtime also
    // asks a built kernel (cl::runtime).
    let shapes =
        forestcl::cl::shape::Shapes::choose(chosen.facts(), forestcl::cl::shape::forced()?);
    if a.json {
        println!(
            "{}",
            serde_json::json!({ "devices": devices, "selected": chosen.index, "kernels": shapes })
        );
        return Ok(());
    }
    for d in &devices {
        let mark = if d.index == chosen.index { "*" } else { " " };
        println!(
            "{mark} {}  [{}:{}] {} | {} | {} | {} compute units, {:.1} GiB, max work-group {}",
            d.index,
            d.platform_index,
            d.device_index,
            d.platform,
            d.name,
            d.version,
            d.compute_units,
            d.global_mem_bytes as f64 / (1u64 << 30) as f64,
            d.max_work_group_size
        );
    }
    println!("(* = selected; choose with --device or {DEVICE_ENV})");
    println!("kernels on {}: {shapes}", chosen.name);
    Ok(())
}
