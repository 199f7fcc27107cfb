//! Bake units over ranks: every (job, base solution, band) is assigned ahead of time by
//! longest-processing-time first on an estimated cost (nodes x longest edge), the same on every
//! rank. Each rank solves its units, then sends them to rank 0, which assembles each job and
//! writes it: the files are byte-identical to a single-rank bake. Workers send only when done,
//! so a large message never stalls a rank that still has work.

use std::sync::Arc;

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
        let total: usize = plan.iter().map(|p| p.len()).sum();
        let mut results: Vec<Vec<Option<Solved>>> =
            jobs.iter().map(|j| vec![None; j.units().len()]).collect();
        let mut done = 0;
        let mut outgoing = Vec::new();
        // This rank's units in plan order (equal shapes run together, so small ones batch).
        let mine = &plan[comm.rank];
        let items: Vec<Item> = mine
            .iter()
            .map(|&(j, u)| {
                let job = &jobs[j];
                (&job.input, &job.settings, job.quantity, job.units()[u])
            })
            .collect();
        solve_units(&items, &mut self.solver, &mut |k, r| {
            let (j, u) = mine[k];
            done += 1;
            if comm.is_root() {
                on_unit(&jobs[j].label, done, total);
                results[j][u] = Some(r);
            } else {
                outgoing.push(encode(j, u, &r.0, &r.1));
            }
            Ok(())
        })?;
        if comm.is_root() {
            let expected: usize = plan[1..].iter().map(|p| p.len()).sum();
            for _ in 0..expected {
                let (_, msg) = comm.recv_any(TAG_UNIT);
                let (j, u, field, stat) = decode(&msg);
                done += 1;
                on_unit(&jobs[j].label, done, total);
                results[j][u] = Some((field, stat));
            }
            for (job, r) in jobs.iter().zip(results) {
                let r: Vec<_> = r
                    .into_iter()
                    .map(|x| x.expect("every unit arrived"))
                    .collect();
                job.complete(r)?;
            }
        } else {
            for m in outgoing {
                comm.send(0, TAG_UNIT, &m);
            }
        }
        // Files exist for everyone from here on.
        comm.barrier();
        Ok(())
    }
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
