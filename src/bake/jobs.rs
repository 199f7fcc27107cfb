//! Bake jobs: what is missing from the cache, as self-contained work (a lattice input, its
//! settings, what to store, where). A runner makes every job's file exist, on this process
//! ([`LocalRunner`]) or spread over MPI ranks (dist::MpiRunner); the file is the same either
//! way, so everything after a runner simply loads from the cache.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::batch::{solve_units, Item};
use super::{assemble, plan, Bake, BakeInput, Quantity, SolveStat, Unit};
use crate::cl::Runtime;
use crate::config::BakeSettings;
use crate::error::{Error, Result};
use crate::solve::{Backend, ConfiguredSolver};

#[derive(Clone)]
pub struct Job {
    /// What the progress bar shows ("catalpa", "global grid").
    pub label: String,
    pub input: BakeInput,
    pub settings: BakeSettings,
    pub quantity: Quantity,
    pub path: PathBuf,
    /// The base solutions to solve: all the settings plan, or those a scene reaches that the
    /// cached bake at `path` lacks.
    pub solutions: Vec<usize>,
    /// Whether `path` is synced to disk when written: false for staged parts that a merge
    /// consumes (the global grid's), which a crash at worst leaves to be solved again.
    pub durable: bool,
}

impl Job {
    pub fn units(&self) -> Vec<Unit> {
        plan(&self.settings).only(&self.solutions).units()
    }

    /// Writes the job's file from its units' results (in [`Job::units`] order), merged with
    /// the solutions already cached at its path.
    pub fn complete(&self, results: Vec<(Vec<f32>, SolveStat)>) -> Result<()> {
        let new = assemble(
            &self.input,
            &self.settings,
            self.quantity,
            &self.solutions,
            results,
        )?;
        // Farm tasks sharing a cache may add different solutions to one file at once: the
        // read, merge and write hold the cache folder's lock, so neither loses the other's.
        let _lock = merge_lock(&self.path)?;
        let bake = match Bake::load_expecting(&self.path, &self.input, &self.settings) {
            Ok(old) => old.merge(new)?,
            Err(_) => new,
        };
        // Tests widen the window between reading and writing (FORESTCL_TEST_MERGE_PAUSE_MS).
        if let Some(ms) = std::env::var("FORESTCL_TEST_MERGE_PAUSE_MS")
            .ok()
            .and_then(|v| v.parse::<u64>().ok())
        {
            std::thread::sleep(std::time::Duration::from_millis(ms));
        }
        if self.durable {
            bake.save(&self.path)
        } else {
            super::file::write_unsynced(&self.path, &bake.header, &bake.payload)
        }
    }

    /// Relative cost of one unit: nodes times the longest edge (steps grow with it).
    pub fn unit_cost(&self) -> f64 {
        let d = self.input.dims;
        d.nodes() as f64 * d.nx.max(d.ny).max(d.nz) as f64
    }
}

/// The exclusive lock of the folder holding `path` (released when the file is dropped, or by
/// the system when the process dies).
pub(crate) fn merge_lock(path: &Path) -> Result<std::fs::File> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
    let lock = dir.unwrap_or(Path::new(".")).join(".merge.lock");
    if let Some(d) = dir {
        std::fs::create_dir_all(d).map_err(|e| Error::io(d, e))?;
    }
    let f = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&lock)
        .map_err(|e| Error::io(&lock, e))?;
    f.lock().map_err(|e| Error::io(&lock, e))?;
    Ok(f)
}

pub trait JobRunner {
    /// Runs `jobs`; `on_unit(label, done, total)` is told as units finish (where they run).
    fn run(&mut self, jobs: &[Job], on_unit: &mut dyn FnMut(&str, usize, usize)) -> Result<()>;

    /// Whether this process writes shared files (under MPI, rank 0 only).
    fn writes(&self) -> bool {
        true
    }

    /// Waits until every process of the runner gets here (under MPI, a barrier): after the
    /// writer's files are complete, before the others read them.
    fn barrier(&mut self) {}

    /// This process's index among the runner's processes, and their number.
    fn part(&self) -> (usize, usize) {
        (0, 1)
    }

    /// Every process's bytes on every process, in process order: for work other than bake
    /// units that the processes split (the global grid's layout).
    fn all_gather(&mut self, mine: Vec<u8>) -> Vec<Vec<u8>> {
        vec![mine]
    }
}

/// Runs every unit here, in order, on one reused OpenCL stepper.
pub struct LocalRunner {
    solver: ConfiguredSolver,
}

impl LocalRunner {
    pub fn new(rt: &Arc<Runtime>) -> Self {
        LocalRunner {
            solver: ConfiguredSolver::new(Backend::OpenCl(rt.clone())),
        }
    }
}

impl JobRunner for LocalRunner {
    fn run(&mut self, jobs: &[Job], on_unit: &mut dyn FnMut(&str, usize, usize)) -> Result<()> {
        for job in jobs {
            job.settings.validate()?;
        }
        // Every unit in job order (small ones batched); a job completes with its last unit.
        let owner: Vec<(usize, Unit)> = jobs
            .iter()
            .enumerate()
            .flat_map(|(j, job)| job.units().into_iter().map(move |u| (j, u)))
            .collect();
        let items: Vec<Item> = owner
            .iter()
            .map(|&(j, u)| (&jobs[j].input, &jobs[j].settings, jobs[j].quantity, u))
            .collect();
        let mut results: Vec<Vec<(Vec<f32>, SolveStat)>> =
            jobs.iter().map(|_| Vec::new()).collect();
        let total = items.len();
        solve_units(&items, &mut self.solver, &mut |k, r| {
            let j = owner[k].0;
            results[j].push(r);
            on_unit(&jobs[j].label, k + 1, total);
            match results[j].len() == jobs[j].units().len() {
                true => jobs[j].complete(std::mem::take(&mut results[j])),
                false => Ok(()),
            }
        })
    }
}
