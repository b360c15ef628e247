//! Grist's processes over MPI (cargo feature `mpi`): [`MpiWorld`] is the [`Comm`] of `MPI_COMM_WORLD`, through the
//! `mpi` crate (rsmpi) over the system's MPI library (Debian: `libopenmpi-dev`, and
//! `libclang-dev` to generate the bindings).
//!
//! [`init`] initialises MPI once per process and keeps it until the returned guard is
//! dropped (which finalises it). Every collective is issued by the thread that steps the
//! simulation, one at a time (`MPI_THREAD_SERIALIZED`).

use grist_core::ranks::Comm;
use mpi::Count;
use mpi::datatype::{Partition, PartitionMut};
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;

/// MPI, initialised: finalised when dropped. Keep it for the whole run.
pub struct Mpi {
    _universe: mpi::environment::Universe,
}

/// Initialises MPI; `None` if it was initialised before.
pub fn init() -> Option<Mpi> {
    let (universe, _level) = mpi::initialize_with_threading(mpi::Threading::Serialized)?;
    Some(Mpi {
        _universe: universe,
    })
}

/// Whether this process was started by an MPI launcher (`mpirun`, `mpiexec`, `srun`): the
/// variables Open MPI, MPICH and Slurm set.
pub fn launched() -> bool {
    [
        "OMPI_COMM_WORLD_SIZE",
        "PMI_SIZE",
        "PMIX_RANK",
        "SLURM_PROCID",
    ]
    .iter()
    .any(|v| std::env::var_os(v).is_some())
}

/// The processes of `MPI_COMM_WORLD` (MPI must be initialised, by [`init`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct MpiWorld;

impl MpiWorld {
    fn world() -> SimpleCommunicator {
        SimpleCommunicator::world()
    }
}

/// Counts (as MPI's `int`) and displacements of buffers of `lengths` bytes.
fn layout(lengths: &[usize]) -> (Vec<Count>, Vec<Count>) {
    let counts: Vec<Count> = lengths
        .iter()
        .map(|&l| Count::try_from(l).expect("a message under 2 GiB"))
        .collect();
    let displs = counts
        .iter()
        .scan(0, |at, &c| {
            let d = *at;
            *at += c;
            Some(d)
        })
        .collect();
    (counts, displs)
}

/// `bytes` and one more: a buffer with a real address even when `bytes` is empty.
fn padded(bytes: &[u8]) -> Vec<u8> {
    let mut v = Vec::with_capacity(bytes.len() + 1);
    v.extend_from_slice(bytes);
    v.push(0);
    v
}

/// `buffer` cut into consecutive pieces of `lengths` bytes.
fn split(buffer: &[u8], lengths: &[usize]) -> Vec<Vec<u8>> {
    let mut at = 0;
    lengths
        .iter()
        .map(|&l| {
            let piece = buffer[at..at + l].to_vec();
            at += l;
            piece
        })
        .collect()
}

impl Comm for MpiWorld {
    fn rank(&self) -> usize {
        Self::world().rank() as usize
    }

    fn size(&self) -> usize {
        Self::world().size() as usize
    }

    fn all_gather(&self, mine: &[u8]) -> Vec<Vec<u8>> {
        let world = Self::world();
        let mut lengths = vec![0u64; world.size() as usize];
        world.all_gather_into(&(mine.len() as u64), &mut lengths[..]);
        let lengths: Vec<usize> = lengths.iter().map(|&l| l as usize).collect();
        let (counts, displs) = layout(&lengths);
        let total = lengths.iter().sum();
        // One byte more than needed: an empty Vec's dangling pointer is 0x1, which Open MPI
        // takes for `MPI_IN_PLACE`.
        let mut all = vec![0u8; total + 1];
        let mut recv = PartitionMut::new(&mut all[..total], counts, &displs[..]);
        let mine = padded(mine);
        world.all_gather_varcount_into(&mine[..mine.len() - 1], &mut recv);
        split(&all, &lengths)
    }

    fn all_to_all(&self, to: &[Vec<u8>]) -> Vec<Vec<u8>> {
        let world = Self::world();
        let sending: Vec<u64> = to.iter().map(|b| b.len() as u64).collect();
        let mut receiving = vec![0u64; to.len()];
        world.all_to_all_into(&sending[..], &mut receiving[..]);
        let send_lengths: Vec<usize> = to.iter().map(Vec::len).collect();
        let recv_lengths: Vec<usize> = receiving.iter().map(|&l| l as usize).collect();
        let (sc, sd) = layout(&send_lengths);
        let (rc, rd) = layout(&recv_lengths);
        let flat = padded(&to.concat());
        let total = recv_lengths.iter().sum();
        let mut all = vec![0u8; total + 1];
        let send = Partition::new(&flat[..flat.len() - 1], sc, &sd[..]);
        let mut recv = PartitionMut::new(&mut all[..total], rc, &rd[..]);
        world.all_to_all_varcount_into(&send, &mut recv);
        split(&all, &recv_lengths)
    }

    fn exchange(
        &self,
        send: &[u8],
        send_lengths: &[usize],
        recv: &mut [u8],
        recv_lengths: &[usize],
    ) {
        let world = Self::world();
        let (sc, sd) = layout(send_lengths);
        let (rc, rd) = layout(recv_lengths);
        // An empty Vec's dangling pointer is 0x1, which Open MPI takes for `MPI_IN_PLACE`: an
        // empty side is an empty slice of a real one-byte buffer instead.
        let (mut none_in, none_out) = ([0u8; 1], [0u8; 1]);
        let send = if send.is_empty() {
            &none_out[..0]
        } else {
            send
        };
        let recv = if recv.is_empty() {
            &mut none_in[..0]
        } else {
            recv
        };
        let send = Partition::new(send, sc, &sd[..]);
        let mut recv = PartitionMut::new(recv, rc, &rd[..]);
        world.all_to_all_varcount_into(&send, &mut recv);
    }

    fn abort(&self, code: i32) -> ! {
        Self::world().abort(code)
    }
}
