//! Unit tests of the contact kernel: forces sum to zero, opposite reactions, the same bits
//! on any number of threads.

use super::*;
use crate::contact::neighbor::{Gathered, rebuild};
use grist_core::{CounterRng, RngStream};

/// A dense random bed (many contacts) with random velocities and spins, periodic along
/// x if asked.
fn bed(periodic: bool) -> (ContactState, Domain) {
    let domain = Domain::new(DVec3::ZERO, DVec3::splat(0.004), [periodic, false, false]);
    let mut rng = CounterRng::new(11, 0, 0, RngStream::User);
    let mut u = move || rng.uniform();
    let rows: Vec<Gathered> = (0..400u64)
        .map(|id| Gathered {
            entity: bevy_ecs::entity::Entity::PLACEHOLDER,
            id,
            x: DVec3::new(u(), u(), u()) * 0.004,
            v: DVec3::new(u() - 0.5, u() - 0.5, u() - 0.5) * 0.2,
            w: DVec3::new(u() - 0.5, u() - 0.5, u() - 0.5) * 50.0,
            r: 2.5e-4,
            m: 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * 2.5e-4f64.powi(3),
            mat: 0,
            old_slot: u32::MAX,
        })
        .collect();
    let mut state = ContactState::default();
    rebuild(&mut state, &rows, &domain, 1e-4, 0, Threads(1)).unwrap();
    (state, domain)
}

fn materials() -> Materials {
    let mut m = Materials::default();
    m.add("glass", crate::material::test_glass());
    m
}

/// Newton's third law over the whole bed: the contact forces sum to zero, to round-off
/// of the largest force.
#[test]
fn pair_forces_sum_to_zero() {
    let m = materials();
    let (mut state, domain) = bed(false);
    let model = ContactModel::HertzMindlin;
    compute_forces::<false>(&mut state, &domain, &m, &[], model, 1e-6, Threads(1));
    let f: Vec<DVec3> = (0..state.len()).map(|s| state.force_of(s).0).collect();
    let touching = f.iter().filter(|f| **f != DVec3::ZERO).count();
    assert!(
        touching > 100,
        "{touching} particles touch: too few to test"
    );
    let scale = f.iter().map(|f| f.length()).fold(0.0, f64::max);
    let sum: DVec3 = f.iter().sum();
    assert!(
        sum.length() < 1e-12 * scale * state.len() as f64,
        "Σf = {sum}"
    );
}

/// Two equal spheres sliding past each other: opposite forces and equal torques, both
/// `-r·n × f_t` about each centre (the lever arm is the radius, as in LIGGGHTS), to the
/// bit; the torque is perpendicular to the normal and to the tangential force.
#[test]
fn a_sliding_pair_gets_opposite_forces_and_equal_torques() {
    let m = materials();
    let domain = Domain::new(DVec3::splat(-0.01), DVec3::splat(0.01), [false; 3]);
    let r = 2.5e-4;
    let row = |id: u64, x: f64, vy: f64| Gathered {
        entity: bevy_ecs::entity::Entity::PLACEHOLDER,
        id,
        x: DVec3::new(x, 0.0, 0.0),
        v: DVec3::new(0.0, vy, 0.0),
        w: DVec3::ZERO,
        r,
        m: 1e-7,
        mat: 0,
        old_slot: u32::MAX,
    };
    let rows = [row(0, -0.99 * r, 0.05), row(1, 0.99 * r, -0.05)];
    let mut state = ContactState::default();
    rebuild(&mut state, &rows, &domain, 1e-4, 0, Threads(1)).unwrap();
    let model = ContactModel::HertzMindlin;
    for _ in 0..5 {
        compute_forces::<false>(&mut state, &domain, &m, &[], model, 1e-7, Threads(1));
    }
    let ((f0, t0), (f1, t1)) = (state.force_of(0), state.force_of(1));
    let (f, t) = ([f0, f1], [t0, t1]);
    assert_eq!(f[0], -f[1]);
    assert!(f[0].y != 0.0 && f[0].x != 0.0, "{f:?}");
    assert!(t[0].z != 0.0 && t[0].x == 0.0 && t[0].y == 0.0, "{t:?}");
    assert_eq!(t[0], t[1]);
}

/// The forces, torques and tangential histories are the same bits on one and two
/// threads (the crossing pairs of the chunks are summed in slot order).
#[test]
fn forces_are_the_same_bits_on_one_and_two_threads() {
    Threads(2).init_pool();
    let m = materials();
    let (mut one, domain) = bed(true);
    let mut two = one.clone();
    let model = ContactModel::HertzMindlin;
    for _ in 0..3 {
        compute_forces::<true>(&mut one, &domain, &m, &[], model, 1e-6, Threads(1));
        compute_forces::<true>(&mut two, &domain, &m, &[], model, 1e-6, Threads(2));
    }
    let bits = |v: &[DVec3]| {
        v.iter()
            .map(|x| x.to_array().map(f64::to_bits))
            .collect::<Vec<_>>()
    };
    let forces = |s: &ContactState| {
        (0..s.len())
            .map(|k| <[DVec3; 2]>::from(s.force_of(k)).map(|x| x.to_array().map(f64::to_bits)))
            .collect::<Vec<_>>()
    };
    assert_eq!(forces(&one), forces(&two));
    assert_eq!(bits(&one.shear), bits(&two.shear));
    let virial = |s: &ContactState| {
        s.virial
            .iter()
            .map(|w| w.map(f64::to_bits))
            .collect::<Vec<_>>()
    };
    assert_eq!(virial(&one), virial(&two));
}
