//! Running a command on every MPI rank: MPI is set up when mpirun started us, ranks pick their
//! OpenCL device, and any failure (an error or a panic on any rank) ends the whole job with a
//! message naming the rank, instead of leaving the others waiting.

use forestcl::dist::{choose_device, Comm};

/// Runs `f` with the job's communicator; errors and panics on a rank of a multi-rank job abort
/// every rank.
pub fn with_ranks(f: impl FnOnce(&Comm) -> anyhow::Result<()>) -> anyhow::Result<()> {
    let comm = Comm::from_env()?;
    if comm.size == 1 {
        return f(&comm);
    }
    let (rank, size) = (comm.rank, comm.size);
    std::panic::set_hook(Box::new(move |info| {
        eprintln!("forestcl: rank {rank} of {size} panicked: {info}");
        // SAFETY: MPI is initialised; MPI_Abort on the world communicator ends every rank.
        unsafe {
            forestcl::dist::abort_world(70);
        }
    }));
    choose_device(&comm);
    if let Err(e) = f(&comm) {
        eprintln!("forestcl: rank {rank} of {size}: error: {e:#}");
        comm.abort(1);
    }
    Ok(())
}

/// Test hook for failure handling: FORESTCL_FAIL_RANK=k makes rank k fail here.
pub fn injected_failure(comm: &Comm, at: &str) -> anyhow::Result<()> {
    match std::env::var("FORESTCL_FAIL_RANK")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        Some(k) if k == comm.rank => {
            anyhow::bail!("injected failure at {at} (FORESTCL_FAIL_RANK={k})")
        }
        _ => Ok(()),
    }
}
