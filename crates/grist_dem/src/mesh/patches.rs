//! Tangential history per (particle, mesh, contact patch): a particle keeps, for each mesh
//! wall, up to [`PATCHES`] remembered contacts, each its contact point and its history. A
//! touch of this step takes the history of the nearest remembered contact within half a
//! radius of its point, so that a sphere sliding from one triangle onto the next keeps its
//! tangential spring (the patch moved, the contact did not end), as LIGGGHTS carries a
//! history across the triangles of one mesh.

use glam::DVec3;

use super::MeshTouch;

/// Contacts a particle remembers per mesh; a touch beyond them is computed without history.
pub const PATCHES: usize = 4;

/// History columns a particle keeps per mesh: a point (m) and a tangential history (m) per
/// patch.
pub const WIDTH: usize = 2 * PATCHES;

/// Calls `f` with each touch (in the world frame) and the history it continues, then writes the touches' points and updated histories into `row` ([`WIDTH`]
/// columns: point, history, point, history, ...). A remembered patch is continued by at most
/// one touch, the first (nearest) within `0.5 r` of it; a patch with a zero history has
/// nothing to continue and is skipped.
#[inline]
pub fn carry(
    row: &mut [DVec3],
    touches: &[MeshTouch],
    r: f64,
    mut f: impl FnMut(&MeshTouch, &mut DVec3),
) {
    let mut old = [DVec3::ZERO; WIDTH];
    old.copy_from_slice(&row[..WIDTH]);
    row[..WIDTH].fill(DVec3::ZERO);
    let mut taken = [false; PATCHES];
    let reach2 = 0.25 * r * r;
    for (slot, t) in touches.iter().enumerate() {
        let point = t.point;
        let mut best: Option<(usize, f64)> = None;
        for k in 0..PATCHES {
            if taken[k] || old[2 * k + 1] == DVec3::ZERO {
                continue;
            }
            let d2 = (old[2 * k] - point).length_squared();
            if d2 < reach2 && best.is_none_or(|(_, b)| d2 < b) {
                best = Some((k, d2));
            }
        }
        let mut history = match best {
            Some((k, _)) => {
                taken[k] = true;
                old[2 * k + 1]
            }
            None => DVec3::ZERO,
        };
        f(t, &mut history);
        if slot < PATCHES {
            row[2 * slot] = point;
            row[2 * slot + 1] = history;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::closest::Feature;

    fn touch(triangle: u32, point: DVec3) -> MeshTouch {
        MeshTouch {
            triangle,
            feature: Feature::Face,
            point,
            overlap: 1e-5,
            normal: DVec3::Z,
        }
    }

    /// A contact that moves onto the next triangle keeps its history; a new contact far
    /// away starts from zero; an ended contact is forgotten.
    #[test]
    fn a_moving_contact_keeps_its_history_and_a_new_one_starts_at_zero() {
        let mut row = [DVec3::ZERO; WIDTH];
        let h = DVec3::new(1e-6, 0.0, 0.0);
        carry(&mut row, &[touch(0, DVec3::ZERO)], 1e-3, |_, s| *s += h);
        assert_eq!(row[1], h);
        let moved = DVec3::new(1e-4, 0.0, 0.0);
        let far = DVec3::new(5e-3, 0.0, 0.0);
        let mut seen = Vec::new();
        carry(&mut row, &[touch(1, moved), touch(7, far)], 1e-3, |t, s| {
            seen.push((t.triangle, *s));
        });
        assert_eq!(seen, vec![(1, h), (7, DVec3::ZERO)]);
        assert_eq!((row[0], row[2]), (moved, far));
        carry(&mut row, &[], 1e-3, |_, _| {});
        assert!(row.iter().all(|v| *v == DVec3::ZERO));
    }

    /// Two touches near one remembered patch: only the first continues it.
    #[test]
    fn a_patch_is_continued_once() {
        let h = DVec3::new(0.0, 2e-6, 0.0);
        let mut row = [DVec3::ZERO; WIDTH];
        row[1] = h;
        let mut seen = Vec::new();
        let (a, b) = (DVec3::new(1e-5, 0.0, 0.0), DVec3::new(-1e-5, 0.0, 0.0));
        carry(&mut row, &[touch(0, a), touch(1, b)], 1e-3, |t, s| {
            seen.push((t.triangle, *s));
        });
        assert_eq!(seen, vec![(0, h), (1, DVec3::ZERO)]);
    }
}
