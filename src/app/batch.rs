//! Batches of independent runs: on every core of this machine (rayon, capped
//! by `--jobs`), and split into slices (`--shard I/N`) so that a batch
//! engine of one's own (a Slurm job array, a Kubernetes indexed Job) runs a
//! big batch on many machines, each slice writing its own files, which a
//! merge then joins.

use std::fmt;
use std::str::FromStr;

/// The slice of a batch one process runs: the jobs whose index `k` has
/// `k mod count == index`. Indices start at 0, as Slurm's
/// `SLURM_ARRAY_TASK_ID` (for `--array=0-N`) and Kubernetes'
/// `JOB_COMPLETION_INDEX` do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This slice, 0 ≤ index < count.
    pub index: usize,
    /// Number of slices, ≥ 1.
    pub count: usize,
}

impl Shard {
    /// The whole batch in one slice.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Whether job `job` belongs to this slice.
    pub fn owns(&self, job: usize) -> bool {
        job % self.count == self.index
    }
}

impl Default for Shard {
    fn default() -> Self {
        Shard::ALL
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// Why a `--shard` value was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    #[error("--shard takes I/N (slice I of N, 0 ≤ I < N), got {0:?}")]
    Syntax(String),
    #[error("--shard {index}/{count}: the slice index must be below the number of slices (0 ≤ I < N)")]
    OutOfRange { index: usize, count: usize },
    #[error("--shard {index}/0: there must be at least one slice")]
    NoSlices { index: usize },
}

impl FromStr for Shard {
    type Err = ShardError;
    fn from_str(text: &str) -> Result<Shard, ShardError> {
        let syntax = || ShardError::Syntax(text.to_string());
        let (index, count) = text.split_once('/').ok_or_else(syntax)?;
        let index: usize = index.trim().parse().map_err(|_| syntax())?;
        let count: usize = count.trim().parse().map_err(|_| syntax())?;
        if count == 0 {
            return Err(ShardError::NoSlices { index });
        }
        if index >= count {
            return Err(ShardError::OutOfRange { index, count });
        }
        Ok(Shard { index, count })
    }
}

/// How a batch is spread.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BatchSettings {
    /// Worker threads; `None`: one per core.
    pub jobs: Option<usize>,
    /// The slice of the batch this process runs.
    pub shard: Shard,
}

/// Why a batch could not run.
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    #[error("--jobs must be at least 1")]
    NoJobs,
    #[error("cannot start the worker threads: {0}")]
    Pool(#[from] rayon::ThreadPoolBuildError),
}

/// Runs `run` on this slice's jobs (their index into `jobs` and the job),
/// spread over the worker threads, and returns (index, result) in job
/// order. `done` is called as each job finishes, from its worker thread.
///
/// # Errors
/// [`BatchError`] when the worker threads cannot be made.
pub fn run_batch<J, R, F, D>(jobs: &[J], settings: &BatchSettings, run: F, done: D) -> Result<Vec<(usize, R)>, BatchError>
where
    J: Sync,
    R: Send,
    F: Fn(usize, &J) -> R + Sync,
    D: Fn(usize, &R) + Sync,
{
    use rayon::prelude::*;
    let threads = match settings.jobs {
        Some(0) => return Err(BatchError::NoJobs),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    let mine: Vec<usize> = (0..jobs.len()).filter(|&k| settings.shard.owns(k)).collect();
    Ok(pool.install(|| {
        mine.par_iter()
            .map(|&k| {
                let result = run(k, &jobs[k]);
                done(k, &result);
                (k, result)
            })
            .collect()
    }))
}

/// Worker threads a batch with these settings uses.
pub fn thread_count(settings: &BatchSettings) -> usize {
    settings.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_refuse() {
        assert_eq!("1/4".parse::<Shard>(), Ok(Shard { index: 1, count: 4 }));
        assert!(matches!("3/2".parse::<Shard>(), Err(ShardError::OutOfRange { index: 3, count: 2 })));
        assert!(matches!("2/2".parse::<Shard>(), Err(ShardError::OutOfRange { .. })));
        assert!(matches!("0/0".parse::<Shard>(), Err(ShardError::NoSlices { .. })));
        assert!(matches!("1".parse::<Shard>(), Err(ShardError::Syntax(_))));
        assert!(matches!("-1/2".parse::<Shard>(), Err(ShardError::Syntax(_))));
    }

    #[test]
    fn slices_cover_every_job_once() {
        let count = 3;
        for job in 0..10 {
            let owners = (0..count).filter(|&index| Shard { index, count }.owns(job)).count();
            assert_eq!(owners, 1, "job {job}");
        }
    }

    #[test]
    fn a_batch_returns_its_slice_in_job_order() {
        let jobs: Vec<u64> = (0..7).collect();
        let settings = BatchSettings { jobs: Some(2), shard: Shard { index: 1, count: 2 } };
        let results = run_batch(&jobs, &settings, |_, &j| j * j, |_, _| {}).unwrap();
        assert_eq!(results, vec![(1, 1), (3, 9), (5, 25)]);
        assert!(matches!(run_batch(&jobs, &BatchSettings { jobs: Some(0), ..settings }, |_, &j| j, |_, _| {}), Err(BatchError::NoJobs)));
    }
}
