//! MPI distribution (rsmpi over Open MPI). Ranks split bake units and image tiles; rank 0
//! gathers and writes. Without mpirun the binary is one rank and MPI is not initialised at all.
//!
//! Rules: every message is bytes with a tag; MPI is called from the main thread only (rayon
//! and PoCL threads never touch it: `Threading::Funneled`); a failing rank calls MPI_Abort so
//! no rank waits forever. Who writes: a file every rank would write alike (a bake in the
//! cache, a frame's image, a contact sheet) is written by rank 0 alone; animation frames are
//! written by the rank that rendered them, each its own files. Every output goes to a
//! temporary name and is renamed when complete.
//!
//! - bake.rs: bake units over ranks, assembled on rank 0 (and the runner choice);
//! - tiles.rs: a frame's tiles over ranks, gathered on rank 0;
//! - frames.rs: an animation's frames over ranks.

pub mod bake;
pub mod frames;
pub mod tiles;

use mpi::topology::{Communicator, SimpleCommunicator};
use mpi::traits::*;

use crate::error::{Error, Result};

pub const TAG_UNIT: i32 = 11;
pub const TAG_TILE_REQUEST: i32 = 21;
pub const TAG_TILE_GRANT: i32 = 22;
pub const TAG_TILES: i32 = 23;

/// The ranks of this job.
pub struct Comm {
    world: Option<SimpleCommunicator>,
    _universe: Option<mpi::environment::Universe>,
    pub rank: usize,
    pub size: usize,
    /// Rank among the ranks on this node, and how many share it.
    pub local_rank: usize,
    pub local_size: usize,
}

/// True when started by an MPI launcher (mpirun, srun with PMI/PMIx).
pub fn launched_by_mpi() -> bool {
    [
        "OMPI_COMM_WORLD_SIZE",
        "PMI_SIZE",
        "PMIX_RANK",
        "SLURM_PMIX_MAPPING_SERV",
    ]
    .iter()
    .any(|v| std::env::var_os(v).is_some())
}

impl Comm {
    /// One rank, no MPI.
    pub fn single() -> Self {
        Comm {
            world: None,
            _universe: None,
            rank: 0,
            size: 1,
            local_rank: 0,
            local_size: 1,
        }
    }

    /// MPI when launched by mpirun, else a single rank.
    pub fn from_env() -> Result<Self> {
        if !launched_by_mpi() {
            return Ok(Self::single());
        }
        let (universe, _) =
            mpi::initialize_with_threading(mpi::Threading::Funneled).ok_or_else(|| Error::Mpi {
                detail: "initialisation failed: MPI was already initialised in this process".into(),
            })?;
        let world = universe.world();
        let local = world.split_shared(world.rank());
        Ok(Comm {
            rank: world.rank() as usize,
            size: world.size() as usize,
            local_rank: local.rank() as usize,
            local_size: local.size() as usize,
            world: Some(world),
            _universe: Some(universe),
        })
    }

    pub fn is_root(&self) -> bool {
        self.rank == 0
    }

    fn w(&self) -> &SimpleCommunicator {
        self.world
            .as_ref()
            .expect("point-to-point calls need more than one rank")
    }

    pub fn barrier(&self) {
        if let Some(w) = &self.world {
            w.barrier();
        }
    }

    /// Ends the whole job: every rank stops, mpirun exits non-zero.
    pub fn abort(&self, code: i32) -> ! {
        match &self.world {
            Some(w) if self.size > 1 => w.abort(code),
            _ => std::process::exit(code),
        }
    }

    pub fn send(&self, to: usize, tag: i32, bytes: &[u8]) {
        self.w()
            .process_at_rank(to as i32)
            .send_with_tag(bytes, tag);
    }

    /// Starts sending `bytes` to `to` and returns at once; the send belongs to `scope`, so
    /// it must be waited for (or found complete) before the scope ends.
    pub fn immediate_send<'a, S: mpi::request::Scope<'a>>(
        &self,
        scope: S,
        to: usize,
        tag: i32,
        bytes: &'a [u8],
    ) -> mpi::request::Request<'a, [u8], S> {
        self.w()
            .process_at_rank(to as i32)
            .immediate_send_with_tag(scope, bytes, tag)
    }

    pub fn recv_any(&self, tag: i32) -> (usize, Vec<u8>) {
        let (v, st) = self.w().any_process().receive_vec_with_tag::<u8>(tag);
        (st.source_rank() as usize, v)
    }

    pub fn recv_from(&self, from: usize, tag: i32) -> Vec<u8> {
        self.w()
            .process_at_rank(from as i32)
            .receive_vec_with_tag::<u8>(tag)
            .0
    }

    /// The next message with `tag` from any rank, if one has arrived, matched (no other
    /// receive can take it) and with its length in bytes; receive it with
    /// `Message::immediate_matched_receive_into`.
    pub fn probe_any(&self, tag: i32) -> Option<(mpi::point_to_point::Message, usize)> {
        let (msg, st) = self
            .w()
            .any_process()
            .immediate_matched_probe_with_tag(tag)?;
        Some((msg, st.count(u8::equivalent_datatype()) as usize))
    }

    /// A message with `tag` if one is waiting.
    pub fn try_recv_any(&self, tag: i32) -> Option<(usize, Vec<u8>)> {
        self.w().any_process().immediate_probe_with_tag(tag)?;
        Some(self.recv_any(tag))
    }

    /// Every rank's bytes on every rank, in rank order (any lengths).
    pub fn all_gather(&self, mine: &[u8]) -> Vec<Vec<u8>> {
        let Some(w) = &self.world else {
            return vec![mine.to_vec()];
        };
        let mut lens = vec![0i32; self.size];
        let len = i32::try_from(mine.len()).expect("under 2 GB per rank");
        w.all_gather_into(&len, &mut lens[..]);
        let displs: Vec<i32> = lens
            .iter()
            .scan(0i32, |at, &n| {
                let d = *at;
                *at += n;
                Some(d)
            })
            .collect();
        let mut all = vec![0u8; lens.iter().map(|&n| n as usize).sum()];
        {
            let mut part = mpi::datatype::PartitionMut::new(&mut all[..], &lens[..], &displs[..]);
            w.all_gather_varcount_into(mine, &mut part);
        }
        lens.iter()
            .zip(&displs)
            .map(|(&n, &d)| all[d as usize..(d + n) as usize].to_vec())
            .collect()
    }

    /// Rank `root`'s bytes on every rank.
    pub fn broadcast(&self, root: usize, bytes: &mut Vec<u8>) {
        let Some(w) = &self.world else { return };
        let r = w.process_at_rank(root as i32);
        let mut len = bytes.len() as u64;
        r.broadcast_into(&mut len);
        bytes.resize(len as usize, 0);
        if len > 0 {
            r.broadcast_into(&mut bytes[..]);
        }
    }
}

/// With several OpenCL devices on a node and no FORESTCL_DEVICE, rank k of the node takes
/// device k modulo their number, among the node's accelerators where it has any (a CPU
/// device beside four GPUs is left out). Call before the OpenCL runtime is first used.
pub fn choose_device(comm: &Comm) {
    if comm.local_size < 2 || std::env::var_os(crate::cl::runtime::DEVICE_ENV).is_some() {
        return;
    }
    if let Ok(devs) = crate::cl::list_devices() {
        let pool = crate::cl::runtime::rank_pool(&devs);
        if pool.len() > 1 {
            let d = pool[comm.local_rank % pool.len()];
            std::env::set_var(crate::cl::runtime::DEVICE_ENV, d.index.to_string());
        }
    }
}

/// MPI_Abort on the world communicator, for panic hooks that hold no [`Comm`].
///
/// # Safety
/// MPI must be initialised.
pub unsafe fn abort_world(code: i32) -> ! {
    mpi::ffi::MPI_Abort(mpi::ffi::RSMPI_COMM_WORLD, code);
    std::process::exit(code)
}
