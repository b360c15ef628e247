//! The processes of a decomposed run (issue 19): who this process is among how many, and the
//! collective operations the systems that work across processes use.
//!
//! The transport is behind [`Comm`], so that the core needs no MPI: the `grist_mpi` crate
//! (cargo feature `mpi` of the `grist` command) implements it over MPI, and [`Alone`] is one
//! process by itself. Every reduction here is exact or order-free (minimum, maximum, logical
//! or, integer and [`ExactSum`] sums, combined in rank order), so its result has the same bits
//! on any number of processes.

use std::sync::Arc;

use bevy_ecs::resource::Resource;
use glam::DVec3;

use crate::exact_sum::ExactSum;

/// A group of processes that exchange bytes (an MPI communicator). Every process must call
/// each collective in the same order.
pub trait Comm: Send + Sync + 'static {
    /// This process's rank, `0..size()`.
    fn rank(&self) -> usize;
    /// How many processes.
    fn size(&self) -> usize;
    /// Every process's `mine`, in rank order, on every process (`MPI_Allgatherv`).
    fn all_gather(&self, mine: &[u8]) -> Vec<Vec<u8>>;
    /// Sends `to[r]` to rank `r` (one buffer per rank, empty for none); returns what each
    /// rank sent to this one, in rank order (`MPI_Alltoallv`).
    fn all_to_all(&self, to: &[Vec<u8>]) -> Vec<Vec<u8>>;
    /// Sends `send[offset of r..][..send_lengths[r]]` (the pieces laid end to end, in rank
    /// order) to rank `r` and fills `recv` with what each rank sent to this one, in rank order,
    /// when every process knows the lengths it receives (`recv_lengths`, summing to
    /// `recv.len()`): `MPI_Alltoallv` into the caller's buffers, without the length exchange
    /// of [`Comm::all_to_all`]. The default goes through [`Comm::all_to_all`].
    fn exchange(
        &self,
        send: &[u8],
        send_lengths: &[usize],
        recv: &mut [u8],
        recv_lengths: &[usize],
    ) {
        let mut at = 0;
        let to: Vec<Vec<u8>> = (send_lengths.iter())
            .map(|&l| {
                at += l;
                send[at - l..at].to_vec()
            })
            .collect();
        let mut at = 0;
        for (got, &l) in self.all_to_all(&to).iter().zip(recv_lengths) {
            assert_eq!(got.len(), l, "a piece of the length every process expects");
            recv[at..at + l].copy_from_slice(got);
            at += l;
        }
    }

    /// Ends every process of the group with exit code `code` (`MPI_Abort`): the way out of a
    /// failure the other processes cannot learn of by a collective.
    fn abort(&self, code: i32) -> !;
}

/// One process by itself.
#[derive(Clone, Copy, Debug, Default)]
pub struct Alone;

impl Comm for Alone {
    fn rank(&self) -> usize {
        0
    }

    fn size(&self) -> usize {
        1
    }

    fn all_gather(&self, mine: &[u8]) -> Vec<Vec<u8>> {
        vec![mine.to_vec()]
    }

    fn all_to_all(&self, to: &[Vec<u8>]) -> Vec<Vec<u8>> {
        to.to_vec()
    }

    fn abort(&self, code: i32) -> ! {
        std::process::exit(code)
    }
}

/// The processes of a decomposed run and the brick grid the user asked for, a resource: its
/// presence makes the DEM core decompose the domain over the processes.
#[derive(Resource, Clone)]
pub struct Ranks {
    /// The transport.
    pub comm: Arc<dyn Comm>,
    /// Bricks along x, y and z (`--procs`), or `None` to choose from the domain's shape.
    pub grid: Option<[usize; 3]>,
    /// What this process has sent through [`Ranks::all_gather`] and [`Ranks::all_to_all`],
    /// and the time it spent in them.
    pub traffic: Arc<Traffic>,
}

/// Bytes and messages a process sent to the others (a message per non-empty buffer to each
/// other rank), and the wall time it spent in the collectives.
#[derive(Debug, Default)]
pub struct Traffic {
    /// Bytes sent.
    pub bytes: std::sync::atomic::AtomicU64,
    /// Messages sent.
    pub messages: std::sync::atomic::AtomicU64,
    /// Wall time inside the collectives, transfer and waiting for the others, ns.
    pub nanos: std::sync::atomic::AtomicU64,
}

impl Traffic {
    fn add(&self, bytes: usize, messages: usize) {
        use std::sync::atomic::Ordering::Relaxed;
        self.bytes.fetch_add(bytes as u64, Relaxed);
        self.messages.fetch_add(messages as u64, Relaxed);
    }

    /// Runs the collective `f`, adding its wall time to [`Traffic::nanos`].
    fn timed<T>(&self, f: impl FnOnce() -> T) -> T {
        let start = std::time::Instant::now();
        let out = f();
        let nanos = u64::try_from(start.elapsed().as_nanos()).unwrap_or(u64::MAX);
        self.nanos
            .fetch_add(nanos, std::sync::atomic::Ordering::Relaxed);
        out
    }

    /// `(bytes, messages)` sent so far.
    pub fn totals(&self) -> (u64, u64) {
        use std::sync::atomic::Ordering::Relaxed;
        (self.bytes.load(Relaxed), self.messages.load(Relaxed))
    }

    /// Wall seconds spent in the collectives so far, s.
    pub fn seconds(&self) -> f64 {
        self.nanos.load(std::sync::atomic::Ordering::Relaxed) as f64 * 1e-9
    }
}

impl std::fmt::Debug for Ranks {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ranks")
            .field("rank", &self.rank())
            .field("size", &self.size())
            .field("grid", &self.grid)
            .finish()
    }
}

impl Ranks {
    /// The processes of `comm`, on the brick grid `grid` (or one chosen).
    pub fn new(comm: Arc<dyn Comm>, grid: Option<[usize; 3]>) -> Self {
        Self {
            comm,
            grid,
            traffic: Arc::default(),
        }
    }

    /// [`Comm::all_gather`], counted in [`Ranks::traffic`].
    pub fn all_gather(&self, mine: &[u8]) -> Vec<Vec<u8>> {
        let others = self.size() - 1;
        self.traffic.add(mine.len() * others, others);
        self.traffic.timed(|| self.comm.all_gather(mine))
    }

    /// [`Comm::all_to_all`], counted in [`Ranks::traffic`].
    pub fn all_to_all(&self, to: &[Vec<u8>]) -> Vec<Vec<u8>> {
        let me = self.rank();
        let sent = (to.iter().enumerate()).filter(|(r, b)| *r != me && !b.is_empty());
        let (bytes, messages) = sent.fold((0, 0), |(b, m), (_, buf)| (b + buf.len(), m + 1));
        self.traffic.add(bytes, messages);
        self.traffic.timed(|| self.comm.all_to_all(to))
    }

    /// [`Comm::exchange`], counted in [`Ranks::traffic`].
    pub fn exchange(
        &self,
        send: &[u8],
        send_lengths: &[usize],
        recv: &mut [u8],
        recv_lengths: &[usize],
    ) {
        let me = self.rank();
        let sent = (send_lengths.iter().enumerate()).filter(|(r, l)| *r != me && **l > 0);
        let (bytes, messages) = sent.fold((0, 0), |(b, m), (_, l)| (b + l, m + 1));
        self.traffic.add(bytes, messages);
        (self.traffic).timed(|| (self.comm).exchange(send, send_lengths, recv, recv_lengths));
    }

    /// This process's rank.
    pub fn rank(&self) -> usize {
        self.comm.rank()
    }

    /// How many processes.
    pub fn size(&self) -> usize {
        self.comm.size()
    }

    /// Whether this is the process that writes what is written once (rank 0).
    pub fn is_root(&self) -> bool {
        self.rank() == 0
    }

    /// Every process's `words` (u64), in rank order.
    pub fn gather_words(&self, words: &[u64]) -> Vec<Vec<u64>> {
        let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
        (self.all_gather(&bytes).iter())
            .map(|b| words_of(b))
            .collect()
    }

    /// Whether `flag` holds on any process.
    pub fn any(&self, flag: bool) -> bool {
        self.gather_words(&[u64::from(flag)])
            .iter()
            .any(|w| w[0] != 0)
    }

    /// The sum of `n` over the processes.
    pub fn sum_u64(&self, n: u64) -> u64 {
        self.gather_words(&[n]).iter().map(|w| w[0]).sum()
    }

    /// The exact sum of the processes' partial sums.
    pub fn sum_exact(&self, part: &ExactSum) -> ExactSum {
        let mut total = [part.clone()];
        self.sum_exact_each(&mut total);
        let [total] = total;
        total
    }

    /// Replaces each of `parts` (every process passing as many) by its exact sum over the
    /// processes, in one collective.
    pub fn sum_exact_each(&self, parts: &mut [ExactSum]) {
        let words: Vec<u64> = parts.iter().flat_map(ExactSum::to_words).collect();
        let width = words.len() / parts.len().max(1);
        parts.fill(ExactSum::default());
        for all in self.gather_words(&words) {
            for (total, w) in parts.iter_mut().zip(all.chunks_exact(width.max(1))) {
                total.merge(&ExactSum::from_words(w));
            }
        }
    }

    /// The elementwise sum of every process's `counts` (of equal length): integer, so the
    /// same on any number of processes.
    pub fn sum_counts(&self, counts: &mut [u64]) {
        let all = self.gather_words(counts);
        counts.fill(0);
        for words in &all {
            for (c, w) in counts.iter_mut().zip(words) {
                *c = c.wrapping_add(*w);
            }
        }
    }

    /// The elementwise minimum of `lo` and maximum of `hi` (m), and the maximum of `r` and the
    /// sum of `n` over the processes: a bounding box, the largest radius and a count.
    pub fn extent(&self, lo: DVec3, hi: DVec3, r: f64, n: u64) -> (DVec3, DVec3, f64, u64) {
        let mut words: Vec<u64> = (lo.to_array().into_iter())
            .chain(hi.to_array())
            .chain([r])
            .map(f64::to_bits)
            .collect();
        words.push(n);
        let all = self.gather_words(&words);
        let f = |w: &[u64], k: usize| f64::from_bits(w[k]);
        let v = |w: &[u64], k: usize| DVec3::new(f(w, k), f(w, k + 1), f(w, k + 2));
        all.iter().fold(
            (DVec3::INFINITY, DVec3::NEG_INFINITY, 0.0, 0),
            |(lo, hi, r, n), w| (lo.min(v(w, 0)), hi.max(v(w, 3)), r.max(f(w, 6)), n + w[7]),
        )
    }
}

/// Whether this process of `world` writes what a run writes once (tables, state files, the
/// CSV of a recorder): the only process, or rank 0 of a decomposed run.
pub fn writes_once(world: &bevy_ecs::world::World) -> bool {
    world.get_resource::<Ranks>().is_none_or(Ranks::is_root)
}

/// The little-endian `u64` words of `bytes` (a length not a multiple of 8 drops the rest).
pub fn words_of(bytes: &[u8]) -> Vec<u64> {
    bytes
        .chunks_exact(8)
        .map(|c| u64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One process by itself: its reductions are its own values.
    #[test]
    fn alone_reduces_to_its_own_values() {
        let r = Ranks::new(Arc::new(Alone), None);
        assert!(r.is_root() && r.size() == 1);
        assert!(r.any(true) && !r.any(false));
        assert_eq!(r.sum_u64(7), 7);
        let mut counts = [3, 0, 5];
        r.sum_counts(&mut counts);
        assert_eq!(counts, [3, 0, 5]);
        let mut s = ExactSum::default();
        s.add(0.1);
        s.add(-3.5);
        assert_eq!(r.sum_exact(&s).value(), s.value());
        let mut each = [s.clone(), ExactSum::default()];
        r.sum_exact_each(&mut each);
        assert_eq!((each[0].value(), each[1].value()), (s.value(), 0.0));
        let (lo, hi, rm, n) = r.extent(DVec3::ONE, DVec3::splat(2.0), 0.5, 3);
        assert_eq!((lo, hi, rm, n), (DVec3::ONE, DVec3::splat(2.0), 0.5, 3));
        let mut got = [0u8; 5];
        r.exchange(b"ghost", &[5], &mut got, &[5]);
        assert_eq!(&got, b"ghost");
    }
}
