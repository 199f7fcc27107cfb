//! The coarse global grid's bakes in the cache: the forest's and every window's alone, in one
//! grid file (global::file), found there or baked by the job runner, then assembled into a
//! [`GlobalGrid`]. Jobs stage each problem's bake in its own file; the writing process merges
//! them into the grid file, under the cache's lock, and removes them.

use std::path::{Path, PathBuf};
use std::time::Instant;

use super::cache::Cache;
use super::plain::holds;
use crate::bake::jobs::{merge_lock, Job, JobRunner};
use crate::bake::{key, Bake, BakeInput};
use crate::config::BakeSettings;
use crate::error::{Error, Result};
use crate::global::{file, layout_shared, GlobalGrid, Layout, Shares, COARSE_QUANTITY};
use crate::scene::Scene;

/// A job runner's processes as sharers of the layout.
struct Split<'r>(&'r mut dyn JobRunner);

impl Shares for Split<'_> {
    fn part(&self) -> (usize, usize) {
        self.0.part()
    }
    fn all(&mut self, mine: Vec<u8>) -> Vec<Vec<u8>> {
        self.0.all_gather(mine)
    }
}

fn staged(path: &Path, input: &BakeInput, s: &BakeSettings) -> Option<Bake> {
    Bake::load_expecting(path, input, s)
        .ok()
        .filter(|b| b.header.quantity == COARSE_QUANTITY)
}

/// Per problem of `layout`, its bake in the grid file at `path`, if the file holds one under
/// the problem's key; with only the solutions in `keep` where given (what frames sample; a
/// merge reads everything, so that nothing is lost when the file is rewritten).
fn from_grid(path: &Path, layout: &Layout, keep: Option<&[usize]>) -> Vec<Option<Bake>> {
    let mut held: Vec<Bake> = if path.exists() {
        file::read_solutions(path, keep).unwrap_or_default()
    } else {
        Vec::new()
    };
    layout
        .problems
        .iter()
        .map(|(i, s)| {
            let k = key(i, s);
            let at = held
                .iter()
                .position(|b| b.header.key == k && b.header.quantity == COARSE_QUANTITY)?;
            Some(held.swap_remove(at))
        })
        .collect()
}

/// `found` (from the grid file) merged with what the staged files beside it hold: the parts
/// solved since the last merge, including those of a run cut short (a lost rank), so that a
/// rerun does not solve them again.
fn with_staged(
    found: Vec<Option<Bake>>,
    layout: &Layout,
    stage: &[PathBuf],
) -> Result<Vec<Option<Bake>>> {
    found
        .into_iter()
        .zip(&layout.problems)
        .zip(stage)
        .map(|((held, (i, s)), p)| match (staged(p, i, s), held) {
            (Some(n), Some(h)) => n.merge(h).map(Some),
            (n, h) => Ok(h.or(n)),
        })
        .collect()
}

/// Merges the staged bakes into the grid file (with what it already holds for these
/// problems), writes it and removes the staged files; under the cache's lock, so processes
/// sharing a cache lose none of each other's solves.
fn merge_into_grid(grid: &Path, layout: &Layout, stage: &[PathBuf]) -> Result<()> {
    let _lock = merge_lock(grid)?;
    let bakes = with_staged(from_grid(grid, layout, None), layout, stage)?;
    let all: Vec<&Bake> = bakes.iter().flatten().collect();
    file::write(grid, &all)?;
    for p in stage {
        if p.exists() {
            std::fs::remove_file(p).map_err(|e| Error::io(p, e))?;
        }
    }
    Ok(())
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
    // The ranks split the instances' splats, the layout's one large cost.
    let layout = layout_shared(scene, inputs, &mut Split(runner))?;
    let g = &layout.grid;
    // Named by the world grid and the models, not by the instances: moving a few trees finds
    // the same file and re-solves only their windows and the forest. (Two scenes of the same
    // models over the same ground share the name; each rewrites it with its own problems.)
    let models: Vec<String> = inputs
        .iter()
        .map(|i| format!("{}:{}", i.model, i.content_hash().0))
        .collect();
    let grid = cache.grid(&format!(
        "{:?}|{:?}|{}|{}",
        g.dims,
        g.origin,
        g.cell,
        models.join(",")
    ));
    let stage: Vec<_> = layout
        .problems
        .iter()
        .map(|(i, s)| cache.coarse(i, s))
        .collect();
    // Every rank reads the cache before any rank writes to it (the runner's first barrier),
    // so all plan the same jobs.
    let mut found = with_staged(from_grid(&grid, &layout, Some(need)), &layout, &stage)?;
    let mut jobs = Vec::new();
    for (((i, s), p), f) in layout.problems.iter().zip(&stage).zip(&found) {
        let have = f.as_ref().map_or(&[][..], |b| &b.header.solutions[..]);
        let missing = crate::bake::plan(s)
            .only(need)
            .solutions
            .into_iter()
            .filter(|j| !have.contains(j))
            .collect::<Vec<_>>();
        if !missing.is_empty() {
            jobs.push(Job {
                label: "global grid".into(),
                input: i.clone(),
                settings: s.clone(),
                quantity: COARSE_QUANTITY,
                path: p.clone(),
                solutions: missing,
                durable: false,
            });
        }
    }
    // Windows of one shape in a row: runs of them are solved in batches (bake::batch), and a
    // stepper keeps its device buffers and queue between lattices of equal dims (reset).
    jobs.sort_by_key(|j| std::cmp::Reverse(j.input.dims.as_array()));
    let solves = jobs.iter().map(|j| j.units().len()).sum();
    if !jobs.is_empty() {
        runner.run(&jobs, on_unit)?;
        // Every rank reaches the barrier, the writer's error included, before any returns.
        let merged = if runner.writes() {
            merge_into_grid(&grid, &layout, &stage)
        } else {
            Ok(())
        };
        runner.barrier();
        merged?;
        found = from_grid(&grid, &layout, Some(need));
    }
    let mut bakes = Vec::with_capacity(found.len());
    for f in found {
        bakes.push(f.filter(|b| holds(&b.header.solutions, need)).ok_or_else(|| {
            Error::bad_file(
                &grid,
                "global grid missing or incomplete after baking (is the cache shared by all ranks?)",
            )
        })?);
    }
    let mut bakes = bakes.into_iter();
    let world = bakes.next().expect("the forest's bake");
    Ok(GlobalGrid {
        grid: layout.grid,
        nu: layout.nu,
        world,
        windows: layout.regions.into_iter().zip(bakes).collect(),
        alone: layout.alone,
        seconds: t.elapsed().as_secs_f64(),
        solves,
    })
}
