//! The slots' particle copies in two arrays: where each is and how big ([`Place`], what the
//! overlap test of every listed pair reads), and how it moves ([`Motion`], what the law reads
//! of a touching pair only).
//!
//! One record of both (96 bytes) made the pair pass stream every partner's velocities through
//! the caches whether it touched or not; apart, the test reads 32 bytes of each. On falling
//! beds (no contact) the force phase went from 16.5-23.3 to 13.9-14.1 ns a particle-step at
//! 3·10⁴ beads and from 22.0-30.0 to 18.6-21.2 at 3·10⁶. On the settled bed (most pairs
//! touching) the two builds were within the noise (BENCHMARKS.md, session 32).

use glam::DVec3;

/// A slot's position (m) and radius (m): `repr(C)`, the vector kernel loads it as one row of
/// four `f64`; aligned so that no record spans two cache lines.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
pub(crate) struct Place {
    pub x: DVec3,
    pub r: f64,
}

/// A slot's velocity (m/s), mass (kg), angular velocity (rad/s) and material: `repr(C)`, the
/// vector kernel loads `[v, m]` and `w` as rows of four and three `f64`; one cache line each.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct Motion {
    pub v: DVec3,
    pub m: f64,
    pub w: DVec3,
    pub mat: u16,
}

/// One particle as the contact loop reads it: its [`Place`] and [`Motion`] together (the form
/// saved in restart files, and the one the loops outside the kernel read).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct Body {
    pub x: DVec3,
    pub r: f64,
    pub v: DVec3,
    pub m: f64,
    pub w: DVec3,
    pub mat: u16,
}

/// The particle copies of the slots, in slot order: `place[s]` and `motion[s]` of slot `s`.
/// Saved as one [`Body`] a slot, as before the split.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(from = "Vec<Body>", into = "Vec<Body>")]
pub(crate) struct Bodies {
    pub place: Vec<Place>,
    pub motion: Vec<Motion>,
}

impl Bodies {
    /// Number of slots.
    pub fn len(&self) -> usize {
        self.place.len()
    }

    /// Removes every slot.
    pub fn clear(&mut self) {
        self.place.clear();
        self.motion.clear();
    }

    /// Adds a slot holding `b`.
    pub fn push(&mut self, b: Body) {
        self.place.push(Place { x: b.x, r: b.r });
        self.motion.push(Motion {
            v: b.v,
            m: b.m,
            w: b.w,
            mat: b.mat,
        });
    }

    /// Slot `s` as one record.
    #[inline(always)]
    pub fn get(&self, s: usize) -> Body {
        let (p, m) = (&self.place[s], &self.motion[s]);
        Body {
            x: p.x,
            r: p.r,
            v: m.v,
            m: m.m,
            w: m.w,
            mat: m.mat,
        }
    }

    /// Every slot as one record, in slot order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = Body> + '_ {
        (0..self.len()).map(|s| self.get(s))
    }

    /// Sets the position (m), velocity (m/s) and angular velocity (rad/s) of slot `s`.
    #[inline(always)]
    pub fn set_kinematics(&mut self, s: usize, x: DVec3, v: DVec3, w: DVec3) {
        self.place[s].x = x;
        let m = &mut self.motion[s];
        m.v = v;
        m.w = w;
    }
}

impl From<Vec<Body>> for Bodies {
    fn from(bodies: Vec<Body>) -> Self {
        let mut out = Self::default();
        for b in bodies {
            out.push(b);
        }
        out
    }
}

impl From<Bodies> for Vec<Body> {
    fn from(bodies: Bodies) -> Self {
        bodies.iter().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The records the vector kernel loads as rows: `[x, r]` at the start of a place, `[v, m]`
    /// and `w` at 0 and 4 `f64` into a motion; each record within one cache line.
    #[test]
    fn rows_lie_where_the_kernel_loads_them() {
        assert_eq!(std::mem::offset_of!(Place, r), 24);
        assert_eq!(std::mem::size_of::<Place>(), 32);
        assert_eq!(std::mem::offset_of!(Motion, m), 24);
        assert_eq!(std::mem::offset_of!(Motion, w), 32);
        assert_eq!(std::mem::size_of::<Motion>(), 64);
    }

    /// A slot reads back as pushed, and saved bodies load as they were saved.
    #[test]
    fn slots_round_trip_through_records() {
        let b = Body {
            x: DVec3::new(1.0, 2.0, 3.0),
            r: 0.5,
            v: DVec3::new(-1.0, 0.0, 4.0),
            m: 7.0,
            w: DVec3::new(0.0, 9.0, -2.0),
            mat: 3,
        };
        let mut bodies = Bodies::default();
        bodies.push(Body::default());
        bodies.push(b);
        assert_eq!(bodies.get(1), b);
        let saved: Vec<Body> = bodies.clone().into();
        assert_eq!(Bodies::from(saved), bodies);
        bodies.set_kinematics(0, b.x, b.v, b.w);
        assert_eq!(
            bodies.get(0),
            Body {
                r: 0.0,
                m: 0.0,
                mat: 0,
                ..b
            }
        );
    }
}
