//! The coarse global grid's bakes in the cache: the forest's and every instance's alone,
//! found (and read once) or baked by the job runner, then assembled into a [`GlobalGrid`].

use std::time::Instant;

use super::cache::Cache;
use super::plain::holds;
use crate::bake::jobs::{Job, JobRunner};
use crate::bake::{Bake, BakeInput, Quantity};
use crate::config::BakeSettings;
use crate::error::{Error, Result};
use crate::global::{layout, GlobalGrid};
use crate::scene::Scene;

fn cached(path: &std::path::Path, input: &BakeInput, s: &BakeSettings) -> Option<Bake> {
    Bake::load_expecting(path, input, s)
        .ok()
        .filter(|b| b.header.quantity == Quantity::Total)
}

/// Lays out the grid, bakes (with `runner`) the coarse solutions `need` (Reach::coarse) that
/// the cache lacks, merged into what it holds, and loads them all; `inputs` are the models'
/// fine lattices, in scene order.
pub fn build(
    scene: &Scene,
    inputs: &[BakeInput],
    need: &[usize],
    cache: &Cache,
    runner: &mut dyn JobRunner,
    on_unit: &mut dyn FnMut(&str, usize, usize),
) -> Result<GlobalGrid> {
    let t = Instant::now();
    let layout = layout(scene, inputs)?;
    let paths: Vec<_> = layout
        .problems
        .iter()
        .map(|(i, s)| cache.coarse(i, s))
        .collect();
    let mut found: Vec<Option<Bake>> = Vec::new();
    let mut jobs = Vec::new();
    for ((i, s), p) in layout.problems.iter().zip(&paths) {
        let f = cached(p, i, s);
        let have = f.as_ref().map_or(&[][..], |b| &b.header.solutions[..]);
        let missing = crate::bake::plan(s)
            .only(need)
            .solutions
            .into_iter()
            .filter(|j| !have.contains(j))
            .collect::<Vec<_>>();
        if missing.is_empty() {
            found.push(f);
        } else {
            jobs.push(Job {
                label: "global grid".into(),
                input: i.clone(),
                settings: s.clone(),
                quantity: Quantity::Total,
                path: p.clone(),
                solutions: missing,
            });
            found.push(None);
        }
    }
    runner.run(&jobs, on_unit)?;
    let solves = jobs.iter().map(|j| j.units().len()).sum();
    let mut bakes = Vec::new();
    for (((i, s), p), f) in layout.problems.iter().zip(&paths).zip(found) {
        bakes.push(match f {
            Some(b) => b,
            None => cached(p, i, s)
                .filter(|b| holds(&b.header.solutions, need))
                .ok_or_else(|| {
                Error::bad_file(
                    p,
                    "coarse bake missing or unusable after baking (is the cache shared by all ranks?)",
                )
            })?,
        });
    }
    let mut bakes = bakes.into_iter();
    let world = bakes.next().expect("the forest's bake");
    Ok(GlobalGrid {
        grid: layout.grid,
        nu: layout.nu,
        world,
        alone: layout.regions.into_iter().zip(bakes).collect(),
        seconds: t.elapsed().as_secs_f64(),
        solves,
    })
}
