//! The order in which a packing's particles are spawned: by position, so that entity storage
//! (and the particle ids, given in spawn order) follow space.
//!
//! Every per-particle pass that works in entity order (the gather into the contact buffers,
//! the force scatter, Euler averaging) then touches the cell-ordered contact buffers and the
//! cell rows almost in sequence instead of at random; as LIGGGHTS' `atom_modify sort`, done
//! once at insertion. Particles keep their neighbours while a bed settles, so the order lasts.

use glam::DVec3;

/// Sorts `points` (centre, radius) into row-major order of cubic bins of edge `bin` (m) from
/// `lo`: x fastest, then y, then z, as the neighbour grid orders its cells. Stable, so points in
/// one bin keep their placement order.
pub(super) fn sort_by_bin(points: &mut [(DVec3, f64)], lo: DVec3, bin: f64) {
    let inv = if bin.is_finite() && bin > 0.0 {
        1.0 / bin
    } else {
        return;
    };
    let key = |x: DVec3| {
        let c = ((x - lo) * inv).floor().max(DVec3::ZERO);
        // Bins along each axis fit in 21 bits for any region a packing fills in practice;
        // clamping only merges far bins, it never breaks the sort.
        let c = c.min(DVec3::splat(((1u64 << 21) - 1) as f64));
        ((c.z as u64) << 42) | ((c.y as u64) << 21) | c.x as u64
    };
    points.sort_by_cached_key(|&(x, _)| key(x));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_in_row_major_order_and_placement_order_within_a_bin() {
        let mut p = vec![
            (DVec3::new(0.5, 0.5, 1.5), 1.0),
            (DVec3::new(1.5, 0.5, 0.5), 2.0),
            (DVec3::new(0.2, 1.5, 0.5), 3.0),
            (DVec3::new(0.5, 0.5, 0.5), 4.0),
            (DVec3::new(0.1, 0.1, 0.1), 5.0),
        ];
        sort_by_bin(&mut p, DVec3::ZERO, 1.0);
        let tags: Vec<f64> = p.iter().map(|q| q.1).collect();
        assert_eq!(tags, [4.0, 5.0, 2.0, 3.0, 1.0]);
    }
}
