//! Bake units over ranks: every (job, base solution, band) is assigned ahead of time by
//! longest-processing-time first on an estimated cost (nodes x longest edge), the same on every
//! rank. Each rank solves its units and sends each to rank 0 as it is done (without waiting
//! for it to arrive); rank 0 writes a job's file as soon as all its units are in. The files are
//! byte-identical to a single-rank bake, and a run cut short (a lost rank) keeps every job it
//! finished for the rerun. The solves run on a thread beside the main one, which alone calls
//! MPI (docs/distributed.md says why).

use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::sync::Arc;
use std::time::Duration;

use super::{Comm, TAG_UNIT};
use crate::bake::batch::{solve_units, Item};
use crate::bake::jobs::{Job, JobRunner};
use crate::bake::SolveStat;
use crate::cl::Runtime;
use crate::error::{Error, Result};
use crate::solve::{Backend, ConfiguredSolver};

pub struct MpiRunner<'a> {
    pub comm: &'a Comm,
    solver: ConfiguredSolver,
}

impl<'a> MpiRunner<'a> {
    pub fn new(comm: &'a Comm, rt: &Arc<Runtime>) -> Self {
        MpiRunner {
            comm,
            solver: ConfiguredSolver::new(Backend::OpenCl(rt.clone())),
        }
    }
}

/// The runner for this job: over the ranks under mpirun, else here on one stepper.
pub fn runner<'a>(comm: &'a Comm, rt: &Arc<Runtime>) -> Box<dyn JobRunner + 'a> {
    if comm.size > 1 {
        Box::new(MpiRunner::new(comm, rt))
    } else {
        Box::new(crate::bake::jobs::LocalRunner::new(rt))
    }
}

/// `(job, unit)` pairs per rank, longest first onto the least-loaded rank.
pub fn assign(jobs: &[Job], ranks: usize) -> Vec<Vec<(usize, usize)>> {
    let mut all: Vec<(f64, usize, usize)> = jobs
        .iter()
        .enumerate()
        .flat_map(|(j, job)| (0..job.units().len()).map(move |u| (job.unit_cost(), j, u)))
        .collect();
    all.sort_by(|a, b| {
        b.0.partial_cmp(&a.0)
            .unwrap()
            .then((a.1, a.2).cmp(&(b.1, b.2)))
    });
    let mut load = vec![0.0; ranks];
    let mut out = vec![Vec::new(); ranks];
    for (c, j, u) in all {
        let r = (0..ranks)
            .min_by(|&a, &b| load[a].partial_cmp(&load[b]).unwrap().then(a.cmp(&b)))
            .unwrap();
        load[r] += c;
        out[r].push((j, u));
    }
    out
}

/// A solved unit: its field and statistics.
type Solved = (Vec<f32>, SolveStat);

fn encode(job: usize, unit: usize, field: &[f32], s: &SolveStat) -> Vec<u8> {
    let mut v = Vec::with_capacity(40 + 4 * field.len());
    for x in [
        job as u64,
        unit as u64,
        s.solution as u64,
        s.band as u64,
        s.steps as u64,
        s.converged as u64,
    ] {
        v.extend_from_slice(&x.to_le_bytes());
    }
    v.extend_from_slice(&s.residual.to_le_bytes());
    v.extend_from_slice(&s.seconds.to_le_bytes());
    v.extend_from_slice(bytemuck::cast_slice(field));
    v
}

fn decode(v: &[u8]) -> (usize, usize, Vec<f32>, SolveStat) {
    let u = |k: usize| u64::from_le_bytes(v[8 * k..8 * k + 8].try_into().unwrap());
    let f = |k: usize| f64::from_le_bytes(v[8 * k..8 * k + 8].try_into().unwrap());
    let field = v[64..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    let stat = SolveStat {
        solution: u(2) as usize,
        band: u(3) as usize,
        steps: u(4) as usize,
        converged: u(5) != 0,
        residual: f(6),
        seconds: f(7),
    };
    (u(0) as usize, u(1) as usize, field, stat)
}

impl JobRunner for MpiRunner<'_> {
    fn writes(&self) -> bool {
        self.comm.is_root()
    }

    fn barrier(&mut self) {
        self.comm.barrier();
    }

    fn part(&self) -> (usize, usize) {
        (self.comm.rank, self.comm.size)
    }

    fn all_gather(&mut self, mine: Vec<u8>) -> Vec<Vec<u8>> {
        self.comm.all_gather(&mine)
    }

    fn run(&mut self, jobs: &[Job], on_unit: &mut dyn FnMut(&str, usize, usize)) -> Result<()> {
        let comm = self.comm;
        // No rank writes before every rank has planned, and all must plan the same jobs.
        comm.barrier();
        // Each job's file and the solutions it solves.
        let mut mine: Vec<u8> = jobs
            .iter()
            .flat_map(|j| format!("{}:{:?}\n", j.path.display(), j.solutions).into_bytes())
            .collect();
        let own = mine.clone();
        comm.broadcast(0, &mut mine);
        if mine != own {
            return Err(Error::Rank {
                rank: comm.rank,
                detail:
                    "ranks disagree on what to bake: is the cache folder the same on every rank?"
                        .into(),
            });
        }
        let plan = assign(jobs, comm.size);
        // This rank's units in plan order (equal shapes run together, so small ones batch).
        let mine = &plan[comm.rank];
        let items: Vec<Item> = mine
            .iter()
            .map(|&(j, u)| {
                let job = &jobs[j];
                (&job.input, &job.settings, job.quantity, job.units()[u])
            })
            .collect();
        // The solves run on a thread of their own, so that this (main) thread can keep MPI's
        // transfers moving while they do: a large field goes by rendezvous, in fragments
        // that move only while both ends are inside MPI, and a rank that looked only between
        // its own units would stall its peer or itself for a whole unit.
        let (tx, rx) = mpsc::channel::<(usize, Solved)>();
        let (solver, rank) = (&mut self.solver, comm.rank);
        std::thread::scope(|s| {
            let solving = s.spawn(move || {
                solve_units(&items, solver, &mut |k, r| {
                    // A closed channel means the main thread has stopped; so do we.
                    tx.send((k, r)).map_err(|_| Error::Rank {
                        rank,
                        detail: "the bake stopped on this rank".into(),
                    })
                })
            });
            let moved = if comm.is_root() {
                let total = plan.iter().map(|p| p.len()).sum();
                gather_on_root(comm, jobs, mine, total, &rx, on_unit)
            } else {
                send_from_worker(comm, mine, &rx)
            };
            drop(rx);
            let solved = solving.join().expect("the solver thread panicked");
            solved.and(moved)
        })?;
        // Files exist for everyone from here on.
        comm.barrier();
        Ok(())
    }
}

/// Rank 0's units as they arrive: a job's file is written as soon as its last unit is in, so
/// a job stopped part-way (a lost rank) leaves every finished job in the cache for the rerun.
struct Gather<'j> {
    jobs: &'j [Job],
    results: Vec<Vec<Option<Solved>>>,
    missing: Vec<usize>,
    done: usize,
    total: usize,
}

impl<'j> Gather<'j> {
    fn new(jobs: &'j [Job], total: usize) -> Self {
        let results: Vec<Vec<Option<Solved>>> =
            jobs.iter().map(|j| vec![None; j.units().len()]).collect();
        Gather {
            missing: results.iter().map(|r| r.len()).collect(),
            results,
            jobs,
            done: 0,
            total,
        }
    }

    fn add(
        &mut self,
        j: usize,
        u: usize,
        r: Solved,
        on_unit: &mut dyn FnMut(&str, usize, usize),
    ) -> Result<()> {
        if self.results[j][u].replace(r).is_some() {
            return Err(Error::Rank {
                rank: 0,
                detail: format!("unit {u} of job {j} arrived twice"),
            });
        }
        self.done += 1;
        self.missing[j] -= 1;
        on_unit(&self.jobs[j].label, self.done, self.total);
        if self.missing[j] == 0 {
            let r = std::mem::take(&mut self.results[j]);
            self.jobs[j].complete(r.into_iter().map(|x| x.expect("every unit")).collect())?;
        }
        Ok(())
    }

    fn add_message(
        &mut self,
        msg: &[u8],
        on_unit: &mut dyn FnMut(&str, usize, usize),
    ) -> Result<()> {
        let (j, u, field, stat) = decode(msg);
        self.add(j, u, (field, stat), on_unit)
    }
}

/// How often the main thread looks at MPI and the solver thread while both are busy.
const POLL: Duration = Duration::from_millis(1);

/// Rank 0: its own units from the solver thread and the workers' from MPI, each into the
/// [`Gather`] as it arrives, until every unit of the plan is in (or this rank's solver failed).
fn gather_on_root(
    comm: &Comm,
    jobs: &[Job],
    mine: &[(usize, usize)],
    total: usize,
    rx: &Receiver<(usize, Solved)>,
    on_unit: &mut dyn FnMut(&str, usize, usize),
) -> Result<()> {
    let mut gather = Gather::new(jobs, total);
    // One buffer per unit to come from elsewhere: buffers must outlive their requests' scope.
    let mut bufs: Vec<Vec<u8>> = vec![Vec::new(); total - mine.len()];
    mpi::request::scope(|scope| {
        let mut slots = bufs.iter_mut();
        let mut receiving = Vec::new();
        let mut failed: Option<Error> = None;
        let (mut own, mut solver_done) = (0, false);
        while failed.is_none() && !(solver_done && gather.done == total) {
            match rx.recv_timeout(POLL) {
                Ok((k, r)) => {
                    own += 1;
                    let (j, u) = mine[k];
                    failed = gather.add(j, u, r, on_unit).err();
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => {
                    solver_done = true;
                    if own < mine.len() {
                        break; // the solver's error is returned by the caller
                    }
                    std::thread::sleep(POLL);
                }
            }
            while let Some((msg, bytes)) = comm.probe_any(TAG_UNIT) {
                let slot = slots.next().expect("no more units than planned");
                slot.resize(bytes, 0);
                receiving.push(msg.immediate_matched_receive_into(scope, &mut slot[..]));
            }
            let mut still = Vec::with_capacity(receiving.len());
            for r in receiving {
                match r.test_with_data() {
                    Ok((_, data)) if failed.is_none() => {
                        failed = gather.add_message(data, on_unit).err();
                    }
                    Ok(_) => {}
                    Err(r) => still.push(r),
                }
            }
            receiving = still;
        }
        // Transfers under way finish before the scope ends (their senders keep going).
        for r in receiving {
            r.wait();
        }
        failed.map_or(Ok(()), Err)
    })
}

/// A worker: each unit the solver thread hands over goes to rank 0 by a non-blocking send at
/// once, and the sends under way are kept moving while the solver works. Every send completes
/// before this returns (rank 0 receives until it has every unit).
fn send_from_worker(
    comm: &Comm,
    mine: &[(usize, usize)],
    rx: &Receiver<(usize, Solved)>,
) -> Result<()> {
    let mut bufs: Vec<Vec<u8>> = vec![Vec::new(); mine.len()];
    mpi::request::scope(|scope| {
        let mut slots = bufs.iter_mut();
        let mut sending = Vec::new();
        loop {
            match rx.recv_timeout(POLL) {
                Ok((k, r)) => {
                    let (j, u) = mine[k];
                    let slot = slots.next().expect("one buffer per unit");
                    *slot = encode(j, u, &r.0, &r.1);
                    let slot: &Vec<u8> = slot;
                    sending.push(comm.immediate_send(scope, 0, TAG_UNIT, &slot[..]));
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
            sending = std::mem::take(&mut sending)
                .into_iter()
                .filter_map(|s| s.test().err())
                .collect();
        }
        for s in sending {
            s.wait();
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn assignment_balances_and_covers_every_unit() {
        use crate::bake::jobs::Job;
        use crate::bake::{BakeInput, Quantity};
        use crate::config::BakeSettings;
        use crate::lattice::grid::Dims;
        let job = |n: usize| Job {
            label: "t".into(),
            input: BakeInput {
                model: "m".into(),
                dims: Dims::cube(n).unwrap(),
                nu: vec![0.0; n * n * n],
                wood_share: None,
                model_to_lattice: glam::Mat4::IDENTITY,
            },
            settings: BakeSettings::default(),
            quantity: Quantity::Scattered,
            path: "x".into(),
            solutions: (0..19).collect(),
            durable: true,
        };
        let jobs = vec![job(16), job(8), job(12)];
        let a = super::assign(&jobs, 3);
        let mut all: Vec<_> = a.iter().flatten().cloned().collect();
        all.sort();
        assert_eq!(all.len(), 3 * 57);
        all.dedup();
        assert_eq!(all.len(), 3 * 57);
        let load: Vec<f64> = a
            .iter()
            .map(|p| p.iter().map(|&(j, _)| jobs[j].unit_cost()).sum())
            .collect();
        let (lo, hi) = (
            load.iter().cloned().fold(f64::MAX, f64::min),
            load.iter().cloned().fold(0.0, f64::max),
        );
        assert!(hi / lo < 1.05, "{load:?}");
    }
}
