//! Thread count and the chunked parallel loop used by the inner loops.
//!
//! Results never depend on the thread count: every loop writes disjoint outputs and every
//! reduction runs in a fixed order, so 1 and N threads give identical bits.

use bevy_ecs::{batching::BatchingStrategy, resource::Resource};
use bevy_tasks::{ComputeTaskPool, TaskPoolBuilder};

/// The batching for `par_iter_mut` over particles: one batch per thread, since waking a worker
/// costs tens of microseconds on a virtual machine and smaller batches only add wake-ups.
pub fn one_batch_per_thread() -> BatchingStrategy {
    BatchingStrategy::new().batches_per_thread(1)
}

/// Items per thread below which light passes stay serial (see [`Threads::parallel_pass`]).
pub const LIGHT_PASS_ITEMS_PER_THREAD: usize = 200_000;

/// Number of threads the inner loops of the systems use (1 = serial, no task pool).
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct Threads(pub usize);

impl Default for Threads {
    fn default() -> Self {
        Self(1)
    }
}

impl Threads {
    /// Whether loops run serially.
    pub fn is_serial(self) -> bool {
        self.0 <= 1
    }

    /// Whether a light per-particle pass over `items` entities (a few flops and a few
    /// components each, such as a Verlet kick) is worth a parallel query: waking the workers
    /// costs tens of microseconds on a virtual machine, and a pass over 30,000 particles was
    /// measured twice as slow on two threads as on one (`examples/profile_step.rs`).
    pub fn parallel_pass(self, items: usize) -> bool {
        !self.is_serial() && items >= LIGHT_PASS_ITEMS_PER_THREAD * self.0
    }

    /// Makes sure the process-global compute pool exists with at least `self.0` threads
    /// (the pool is created once per process; later calls cannot grow it).
    pub fn init_pool(self) {
        if self.is_serial() {
            return;
        }
        let available = std::thread::available_parallelism().map_or(1, |n| n.get());
        let n = self.0.max(available);
        ComputeTaskPool::get_or_init(|| TaskPoolBuilder::new().num_threads(n).build());
    }

    /// Runs `work` on every item of `items` (each an independent, disjoint unit of work),
    /// spread over the compute pool, or serially in order when single-threaded or when there
    /// is one item. Takes an iterator, so that a caller splitting its arrays each step need
    /// not collect the pieces.
    pub fn run_chunks<T: Send>(self, items: impl IntoIterator<Item = T>, work: impl Fn(T) + Sync) {
        let mut items = items.into_iter();
        if self.is_serial() {
            items.for_each(work);
            return;
        }
        let Some(first) = items.next() else {
            return;
        };
        let Some(second) = items.next() else {
            work(first);
            return;
        };
        let work = &work;
        ComputeTaskPool::get().scope(|s| {
            for item in [first, second].into_iter().chain(items) {
                s.spawn(async move { work(item) });
            }
        });
    }

    /// Splits `0..n` into contiguous ranges, about `chunks_per_thread` per thread, balanced by
    /// the cumulative `weight` (a prefix array of length `n + 1`, for example CSR offsets).
    pub fn balanced_ranges(self, prefix: &[u32], chunks_per_thread: usize) -> Vec<(usize, usize)> {
        let n = prefix.len().saturating_sub(1);
        let chunks = if self.is_serial() {
            1
        } else {
            (self.0 * chunks_per_thread).min(n.max(1))
        };
        let total = prefix[n] as u64 + n as u64;
        let mut ranges = Vec::with_capacity(chunks);
        let mut start = 0;
        for c in 1..=chunks {
            let target = total * c as u64 / chunks as u64;
            let mut end = start;
            while end < n && (prefix[end] as u64 + end as u64) < target {
                end += 1;
            }
            if c == chunks {
                end = n;
            }
            if end > start {
                ranges.push((start, end));
            }
            start = end;
        }
        ranges
    }
}
