//! Which processes a `grist run` is decomposed over: under an MPI launcher in a build with
//! the `mpi` feature, every process `mpirun` started; with `--procs` alone, this one process
//! (the decomposed code path on one process); otherwise none (the ordinary run).

use std::sync::Arc;

use grist_core::{SimError, bricks::Bricks, ranks::Ranks};

/// MPI while the run lasts (finalised when dropped), in a build with the `mpi` feature.
pub struct Session {
    /// The processes of the run, if it is decomposed.
    pub ranks: Option<Ranks>,
    #[cfg(feature = "mpi")]
    _mpi: Option<crate::mpi_world::Mpi>,
}

/// Whether an MPI launcher started this process among more than one.
fn launched_among_many() -> bool {
    ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "MPI_LOCALNRANKS"]
        .iter()
        .filter_map(|v| std::env::var(v).ok())
        .any(|n| n.trim().parse::<usize>().is_ok_and(|n| n > 1))
}

/// The processes for a run given `--procs` (`PXxPYxPZ`, if any); errors name `--procs`.
pub fn session(procs: Option<&str>) -> Result<Session, SimError> {
    let grid = match procs {
        Some(text) => Some(Bricks::parse_grid(text).map_err(|m| SimError::config("--procs", m))?),
        None => None,
    };
    #[cfg(feature = "mpi")]
    if crate::mpi_world::launched() {
        let mpi = crate::mpi_world::init();
        let ranks = Ranks::new(Arc::new(crate::mpi_world::MpiWorld), grid);
        return Ok(Session {
            ranks: Some(ranks),
            _mpi: mpi,
        });
    }
    if launched_among_many() {
        return Err(SimError::config(
            "mpirun",
            "this grist was built without the `mpi` feature, so each process would run the whole scenario: build it with `cargo build --release --features mpi`",
        ));
    }
    let ranks = grid.map(|grid| Ranks::new(Arc::new(grist_core::ranks::Alone), Some(grid)));
    Ok(Session {
        ranks,
        #[cfg(feature = "mpi")]
        _mpi: None,
    })
}
