//! A frame's tiles over ranks, then gathered on rank 0. Static: rank r takes tiles r, r + N,
//! r + 2N... (interleaved, so expensive regions spread). Dynamic: rank 0 hands out tiles one at
//! a time between its own; each worker keeps one request in flight while it renders. Either
//! way the image is the single-rank image exactly: sampling depends only on (pixel, sample,
//! seed).

use super::{Comm, TAG_TILES, TAG_TILE_GRANT, TAG_TILE_REQUEST};
use crate::error::Result;
use crate::render::camera::Tile;
use crate::render::frame::Timing;
use crate::render::job::{FrameSpec, Prepared};
use crate::render::pixels::Pixels;

/// How tiles are shared among ranks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Schedule {
    /// Interleaved, fixed ahead.
    Static,
    /// Handed out by rank 0.
    Dynamic,
}

const DONE: u32 = u32::MAX;

/// Renders frame `f` over all ranks. Rank 0 gets the whole image; other ranks get None.
/// `on_tile` is called on rank 0 as tiles complete anywhere.
pub fn render_frame(
    comm: &Comm,
    prep: &mut Prepared,
    f: &FrameSpec,
    tiles: &[Tile],
    schedule: Schedule,
    on_tile: &mut dyn FnMut(usize),
) -> Result<Option<(Pixels, Timing)>> {
    if comm.size == 1 {
        return prep.render(f, tiles, on_tile).map(Some);
    }
    let sun_up = prep.set_frame(f)?;
    let mut timing = Timing::default();
    let mut mine: Vec<(u32, Pixels)> = Vec::new();
    let render = |k: usize, timing: &mut Timing| -> Result<Pixels> {
        let (px, tm) = prep.render_tile(f, tiles[k], sun_up)?;
        *timing += tm;
        Ok(px)
    };
    match schedule {
        Schedule::Static => {
            for k in (comm.rank..tiles.len()).step_by(comm.size) {
                mine.push((k as u32, render(k, &mut timing)?));
            }
        }
        Schedule::Dynamic if comm.is_root() => {
            let mut next = 0usize;
            let mut finished = 0;
            let grant = |next: &mut usize, to: usize| {
                let k = if *next < tiles.len() {
                    *next += 1;
                    (*next - 1) as u32
                } else {
                    DONE
                };
                comm.send(to, TAG_TILE_GRANT, &k.to_le_bytes());
                k == DONE
            };
            while next < tiles.len() {
                while let Some((from, _)) = comm.try_recv_any(TAG_TILE_REQUEST) {
                    finished += grant(&mut next, from) as usize;
                }
                if next < tiles.len() {
                    next += 1;
                    mine.push(((next - 1) as u32, render(next - 1, &mut timing)?));
                }
            }
            // Each worker has one request in flight at the end; answer until all are told.
            while finished < comm.size - 1 {
                let (from, _) = comm.recv_any(TAG_TILE_REQUEST);
                finished += grant(&mut next, from) as usize;
            }
        }
        Schedule::Dynamic => {
            comm.send(0, TAG_TILE_REQUEST, &[]);
            let mut k =
                u32::from_le_bytes(comm.recv_from(0, TAG_TILE_GRANT)[..4].try_into().unwrap());
            while k != DONE {
                comm.send(0, TAG_TILE_REQUEST, &[]);
                mine.push((k, render(k as usize, &mut timing)?));
                k = u32::from_le_bytes(comm.recv_from(0, TAG_TILE_GRANT)[..4].try_into().unwrap());
            }
        }
    }
    if !comm.is_root() {
        let mut msg = Vec::new();
        for (k, px) in &mine {
            msg.extend_from_slice(&k.to_le_bytes());
            msg.extend_from_slice(bytemuck::cast_slice(&px.data));
        }
        comm.send(0, TAG_TILES, &msg);
        return Ok(None);
    }
    let mut img = Pixels::new(f.width, f.height);
    for (k, px) in &mine {
        img.paste(tiles[*k as usize], px);
        on_tile(*k as usize);
    }
    let ch = crate::render::layout::SHADE_CHANNELS;
    for _ in 1..comm.size {
        let (_, msg) = comm.recv_any(TAG_TILES);
        let mut at = 0;
        while at < msg.len() {
            let k = u32::from_le_bytes(msg[at..at + 4].try_into().unwrap()) as usize;
            at += 4;
            let t = tiles[k];
            let len = (t.w * t.h) as usize * ch * 4;
            let data: Vec<f32> = msg[at..at + len]
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                .collect();
            at += len;
            img.paste(
                t,
                &Pixels {
                    w: t.w,
                    h: t.h,
                    data,
                },
            );
            on_tile(k);
        }
    }
    Ok(Some((img, timing)))
}
