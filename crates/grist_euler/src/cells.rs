//! Euler cells as entities: every cell of an averaging system's grid is an entity carrying
//! its grid, index, centre and one component per computed property (for a temporal system,
//! the time mean, with the variances in [`CellVariances`]).

use bevy_ecs::prelude::*;
use glam::{DVec3, UVec3};

pub use crate::property::components::*;
use crate::{
    average::EulerField,
    grid::EulerGrid,
    property::{Layout, Property},
};

/// The averaging system (its grid entity) a cell belongs to.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
pub struct CellOf(pub Entity);

/// The cell's `(i, j, k)`.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
pub struct CellIndex(pub UVec3);

/// The cell's centre, m.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct CellCenter(pub DVec3);

/// Temporal systems: the variance of every component, in the order of the system's
/// properties (`vel` gives three).
#[derive(Component, Clone, Debug, Default, PartialEq)]
pub struct CellVariances(pub Vec<f64>);

/// Bytes one cell costs an averaging system of `properties` (with time averages when
/// `temporal`, with steady-state detection when `steady`): its entity (the components, their
/// change ticks, the entity's row and metadata, with table columns counted at twice their
/// length a doubling `Vec` may reach), its rows in the system's arrays, and what writing it
/// out costs while a dump or a state file is written (the values and their base64 text). The
/// estimate the memory check compares with the cap before any cell is spawned.
pub fn bytes_per_cell(properties: &[Property], temporal: bool, steady: bool) -> f64 {
    use std::mem::size_of;
    let width: usize = properties.iter().map(|p| p.components()).sum();
    let f = size_of::<f64>();
    // Every component carries two change ticks (added, changed).
    let ticks = 2 * size_of::<u32>();
    let mut columns = size_of::<CellOf>()
        + size_of::<CellIndex>()
        + size_of::<CellCenter>()
        + 3 * ticks
        + size_of::<Entity>();
    for p in properties {
        columns += p.components() * f + ticks;
    }
    let mut heap = 0;
    if temporal {
        columns += size_of::<CellVariances>() + ticks;
        // The variances' own allocation, and its allocator header.
        heap += width * f + 16;
    }
    // The entity's location in the world's entity table.
    let meta = 24;
    // The system's arrays: current rows, mass, count, region fraction; time sums and
    // squares, masses; the steady-state test's previous rows, half MSDs and differences.
    let mut arrays = width * f + 3 * f;
    if temporal {
        arrays += 2 * width * f + f;
    }
    if steady {
        arrays += 2 * width * f + width * size_of::<u64>();
    }
    if properties.contains(&Property::Diffusivity) {
        // The windows' sums and masses, and their time-averaged mass.
        arrays += 4 * f + temporal as usize * f;
    }
    // A `.vti` dump or a state file: the values, then their base64 text (4/3 as long).
    let output = width * f + width * f * 4 / 3;
    (2 * columns + heap + meta + arrays + output) as f64
}

/// Spawns one entity per cell of `grid` for the owner entity `owner`, with [`CellOf`],
/// [`CellIndex`], [`CellCenter`], one zeroed component per property of `properties` and,
/// with `variances`, [`CellVariances`].
pub fn spawn_cells(
    world: &mut World,
    owner: Entity,
    grid: &EulerGrid,
    properties: &[Property],
    variances: bool,
) {
    let width: usize = properties.iter().map(|p| p.components()).sum();
    for k in 0..grid.len() {
        let mut e = world.spawn((
            CellOf(owner),
            CellIndex(grid.coords(k)),
            CellCenter(grid.center(k)),
        ));
        for &p in properties {
            insert_zeroed(p, &mut e);
        }
        if variances {
            e.insert(CellVariances(vec![0.0; width]));
        }
    }
}

/// Copies the field's values into its cell entities.
pub(crate) fn write_cells(field: &EulerField, owner: Entity, cells: &mut Query<CellValues>) {
    let variance = field
        .temporal
        .as_ref()
        .map(|t| move |c: usize, k: usize| t.variance(c, k));
    write_values(
        owner,
        &field.grid,
        &field.layout,
        |c, row| field.row_into(c, row),
        variance,
        cells,
    );
}

/// Writes the cells of `owner` from `row(cell, out)`, which fills `out` with the cell's row
/// of `l` (and, where the cells carry [`CellVariances`], from `variance(cell, component)`).
pub fn write_values(
    owner: Entity,
    grid: &EulerGrid,
    l: &Layout,
    row: impl Fn(usize, &mut [f64]),
    variance: Option<impl Fn(usize, usize) -> f64>,
    cells: &mut Query<CellValues>,
) {
    // Offsets looked up once, not per cell.
    let at = l.offsets_by_slot();
    // One cell's row, on the stack (a layout names each property once at most).
    let (mut stack, mut heap) = ([0.0; Layout::MAX_WIDTH], Vec::new());
    let r: &mut [f64] = if l.width <= Layout::MAX_WIDTH {
        &mut stack[..l.width]
    } else {
        heap.resize(l.width, 0.0);
        &mut heap
    };
    for mut cell in cells.iter_mut() {
        if cell.of.0 != owner {
            continue;
        }
        let c = grid.index(cell.index.0);
        row(c, r);
        cell.set_row(&at, r);
        if let (Some(x), Some(variance)) = (&mut cell.variances, &variance) {
            for k in 0..l.width {
                x.0[k] = variance(c, k);
            }
        }
    }
}

/// Writes the cell entities of every averaging system from its field (after the fields were
/// set from a restart file).
pub fn refresh_cells(world: &mut World) {
    let mut state = bevy_ecs::system::SystemState::<(
        Query<(Entity, &EulerField)>,
        Query<CellValues>,
    )>::new(world);
    let Ok((fields, mut cells)) = state.get_mut(world) else {
        return;
    };
    for (owner, field) in &fields {
        write_cells(field, owner, &mut cells);
    }
}
