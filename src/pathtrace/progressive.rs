//! The reference run: batches of passes over the image's tiles, spread over MPI ranks (tile k
//! on rank k mod N), gathered on rank 0 after each batch, which then writes the state and a
//! checkpoint EXR. A run stops at its sample count or, with a time budget, before the batch
//! that would exceed it; a later run with the same settings resumes from the state.

use std::path::{Path, PathBuf};
use std::time::Instant;

use super::accum::{Accum, RunKey};
use super::{PathSettings, PathTracer};
use crate::config::Layer;
use crate::dist::Comm;
use crate::error::{Error, Result};
use crate::io::atomic::Outputs;
use crate::render::camera::{Camera, Tile};
use crate::render::job::tiles;
use crate::render::output::{stage_frame, ExtraLayer};

const TAG_REF_TILES: i32 = 31;

/// How long a run goes and how often it writes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunPlan {
    /// Samples (passes) per pixel to reach.
    pub spp: u32,
    /// Passes between checkpoints.
    pub checkpoint: u32,
    /// Stop before a batch would end past this many seconds.
    pub time_budget: Option<f64>,
    pub tile: u32,
    /// Ignore (and replace) an existing state.
    pub restart: bool,
}

/// Where the exact state of a run writing `out` lies.
pub fn state_path(out: &Path) -> PathBuf {
    let mut s = out.as_os_str().to_owned();
    s.push(".state");
    PathBuf::from(s)
}

/// Writes the checkpoint, its files committed together: the state, the EXR (beauty, direct,
/// indirect and the standard error per channel) and its sRGB PNG.
pub fn write_outputs(a: &Accum, out: &Path) -> Result<()> {
    let mut files = Outputs::default();
    a.stage(&mut files, &state_path(out))?;
    let (px, se) = a.image();
    let [r, g, b] = se;
    let extra = ExtraLayer {
        name: "stderr",
        channels: vec![("R", r), ("G", g), ("B", b)],
    };
    let layers = [Layer::Direct, Layer::Indirect];
    stage_frame(&mut files, out, &px, &layers, &[extra], true)?;
    files.commit()
}

/// Runs (or resumes) the reference; rank 0 returns the final sums, other ranks None.
/// `on_pass(done, total)` is told on rank 0 as batches complete.
#[allow(clippy::too_many_arguments)]
pub fn run(
    comm: &Comm,
    pt: &mut PathTracer,
    cam: &Camera,
    key: RunKey,
    s: &PathSettings,
    plan: &RunPlan,
    out: &Path,
    on_pass: &mut dyn FnMut(u32, u32),
) -> Result<Option<Accum>> {
    if plan.checkpoint == 0 || plan.spp == 0 {
        return Err(Error::invalid(
            "--spp / --checkpoint",
            format!("{} / {}", plan.spp, plan.checkpoint),
            "both must be at least 1",
        ));
    }
    let mut acc = match plan.restart {
        true => None,
        false => Accum::resume(&state_path(out), &key)?,
    }
    .unwrap_or_else(|| Accum::new(key.clone()));
    let list: Vec<Tile> = tiles(key.width, key.height, plan.tile);
    let mine: Vec<usize> = (comm.rank..list.len()).step_by(comm.size).collect();
    let t0 = Instant::now();
    while acc.passes < plan.spp {
        let tb = Instant::now();
        let k = plan.checkpoint.min(plan.spp - acc.passes);
        for &t in &mine {
            for pass in acc.passes..acc.passes + k {
                let smp = pt.trace_pass(cam, list[t], key.width, key.height, pass, s)?;
                acc.add(list[t], &smp, pass == 0);
            }
        }
        acc.passes += k;
        gather(comm, &mut acc, &list, &mine);
        let mut go_on = vec![0u8];
        if comm.is_root() {
            write_outputs(&acc, out)?;
            on_pass(acc.passes, plan.spp);
            let batch = tb.elapsed().as_secs_f64();
            let next =
                batch * plan.checkpoint.min(plan.spp.saturating_sub(acc.passes)) as f64 / k as f64;
            let within = plan
                .time_budget
                .is_none_or(|b| t0.elapsed().as_secs_f64() + next <= b);
            go_on[0] = (acc.passes < plan.spp && within) as u8;
        }
        comm.broadcast(0, &mut go_on);
        if go_on[0] == 0 {
            break;
        }
    }
    if comm.is_root() && acc.passes > 0 && !out.exists() {
        write_outputs(&acc, out)?;
    }
    Ok(comm.is_root().then_some(acc))
}

/// [`run`] on this process alone, silently: what eval and the tests need.
pub fn run_here(
    pt: &mut PathTracer,
    cam: &Camera,
    key: RunKey,
    s: &PathSettings,
    plan: &RunPlan,
    out: &Path,
) -> Result<Accum> {
    let done = run(&Comm::single(), pt, cam, key, s, plan, out, &mut |_, _| {})?;
    Ok(done.expect("one rank is rank 0"))
}

/// Rank 0 takes every other rank's tiles.
fn gather(comm: &Comm, acc: &mut Accum, list: &[Tile], mine: &[usize]) {
    if comm.size == 1 {
        return;
    }
    if !comm.is_root() {
        let mut msg = Vec::new();
        for &t in mine {
            msg.extend_from_slice(&(t as u32).to_le_bytes());
            msg.extend_from_slice(&acc.tile_bytes(list[t]));
        }
        comm.send(0, TAG_REF_TILES, &msg);
        return;
    }
    for from in 1..comm.size {
        let msg = comm.recv_from(from, TAG_REF_TILES);
        let mut at = 0;
        while at < msg.len() {
            let t = u32::from_le_bytes(msg[at..at + 4].try_into().unwrap()) as usize;
            at += 4;
            let len = Accum::tile_len(list[t]);
            acc.take_tile(list[t], &msg[at..at + len]);
            at += len;
        }
    }
}
