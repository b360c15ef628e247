//! The law on vector lanes against the scalar law (`Shared::contact`, which calls
//! `ContactModel::force`), bit for bit, on 10⁶ random pairs: overlaps from 0 to 5 % of the
//! smaller radius, every orientation, polydisperse, sticking and sliding histories, both
//! models, with and without rolling friction, across a periodic boundary.

use super::blocks::{gather, load_shear};
use super::lane_law::{self, CoeffLanes};
use super::*;
use crate::contact::lanes::{Lanes, Plain};
use crate::material::{Material, PairCoefficients};
use grist_core::{CounterRng, RngStream};

/// Pairs per test (per model), split over the two materials' combinations.
const PAIRS: usize = 500_000;

fn materials() -> Materials {
    let mut m = Materials::default();
    m.add("glass", crate::material::test_glass());
    m.add(
        "rough",
        Material {
            density: 7800.0,
            youngs_modulus: 2e8,
            poisson_ratio: 0.25,
            restitution: 0.7,
            friction: 0.3,
            rolling_friction: 0.05,
        },
    );
    m
}

/// `PAIRS` random touching pairs: bodies `2p` and `2p + 1`, and a history for each.
fn pairs(domain: &Domain, seed: u64) -> (Vec<Body>, Vec<DVec3>) {
    let mut rng = CounterRng::new(seed, 0, 0, RngStream::User);
    let mut u = move || rng.uniform();
    let (mut bodies, mut shear) = (Vec::new(), Vec::new());
    let size = domain.hi - domain.lo;
    for _ in 0..PAIRS {
        let (ri, rj) = (1e-4 + 4e-4 * u(), 1e-4 + 4e-4 * u());
        let (ci, cj) = ((u() * 2.0) as u16, (u() * 2.0) as u16);
        let normal = loop {
            let d = DVec3::new(u() - 0.5, u() - 0.5, u() - 0.5);
            if d.length() > 1e-3 && d.length() < 0.5 {
                break d.normalize();
            }
        };
        let overlap = 0.05 * ri.min(rj) * u();
        let xi = domain.lo + size * DVec3::new(u(), u(), u());
        let xj = domain.wrap(xi - normal * (ri + rj - overlap));
        let mut body = |x, r: f64, mat| Body {
            x,
            r,
            v: DVec3::new(u() - 0.5, u() - 0.5, u() - 0.5) * 2.0,
            m: 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r,
            w: DVec3::new(u() - 0.5, u() - 0.5, u() - 0.5) * 200.0,
            mat,
        };
        bodies.push(body(xi, ri, ci));
        bodies.push(body(xj, rj, cj));
        // Histories up to twice the overlap: some pairs stick, some slide.
        let h = DVec3::new(u() - 0.5, u() - 0.5, u() - 0.5) * 4.0 * overlap;
        shear.push(if u() < 0.1 { DVec3::ZERO } else { h });
    }
    (bodies, shear)
}

static REACH: crate::contact::wall_reach::WallReach = crate::contact::wall_reach::WallReach::EMPTY;

fn shared<'a>(b: &'a [Body], domain: &Domain, m: &'a Materials, model: ContactModel) -> Shared<'a> {
    Shared {
        b,
        first: &[],
        nbr: &[],
        owner: &[],
        image: domain.image(),
        materials: m,
        walls: &[],
        wall_columns: 0,
        meshes: 0,
        near: None,
        x_build: &[],
        reach: &REACH,
        reach_holds: 0,
        model,
        dt: 2e-6,
    }
}

/// Compares the lanes of `out` and of the history with the scalar results `want` of pairs
/// `g..g + L::N`.
#[inline(always)]
fn check<L: Lanes>(
    out: &lane_law::OutLanes<L>,
    sh: [L; 3],
    want: &[(PairResult, DVec3)],
    g: usize,
) {
    let mut got = [[0.0; 8]; 16];
    let values = [
        out.fi[0],
        out.fi[1],
        out.fi[2],
        out.ti[0],
        out.ti[1],
        out.ti[2],
        out.tj[0],
        out.tj[1],
        out.tj[2],
        out.normal[0],
        out.normal[1],
        out.normal[2],
        out.overlap,
        sh[0],
        sh[1],
        sh[2],
    ];
    for (g, v) in got.iter_mut().zip(values) {
        v.store(g);
    }
    for (l, (o, s)) in want.iter().enumerate() {
        let expect = [
            o.fi.x, o.fi.y, o.fi.z, o.ti.x, o.ti.y, o.ti.z, o.tj.x, o.tj.y, o.tj.z, o.normal.x,
            o.normal.y, o.normal.z, o.overlap, s.x, s.y, s.z,
        ];
        for (c, e) in expect.iter().enumerate() {
            assert_eq!(
                got[c][l].to_bits(),
                e.to_bits(),
                "pair {}: value {c} is {} on the lanes, {e} in the scalar law",
                g + l,
                got[c][l]
            );
        }
    }
}

/// Every pair through the lanes of `L`, against the scalar law.
#[inline(always)]
fn compare<L: Lanes>(s: &Shared, shear: &[DVec3]) -> usize {
    let mut sliding = 0;
    for g in (0..PAIRS).step_by(L::N) {
        let (i, j, k): (Vec<usize>, Vec<usize>, Vec<usize>) = (0..L::N)
            .map(|l| (2 * (g + l), 2 * (g + l) + 1, g + l))
            .fold(Default::default(), |(mut a, mut b, mut c), (x, y, z)| {
                a.push(x);
                b.push(y);
                c.push(z);
                (a, b, c)
            });
        let mut want = Vec::with_capacity(L::N);
        let mut coeff: Vec<&PairCoefficients> = Vec::with_capacity(L::N);
        for l in 0..L::N {
            let mut h = shear[k[l]];
            let o = s.contact(i[l], j[l], &mut h).expect("every pair touches");
            sliding += (h.length() < shear[k[l]].length() * 0.999) as usize;
            want.push((o, h));
            coeff.push(s.materials.pair(s.b[i[l]].mat, s.b[j[l]].mat));
        }
        let p = gather::<L>(s, &i, &j);
        let mut sh = load_shear::<L>(shear, &k);
        let c = CoeffLanes::of(&coeff);
        let out = lane_law::contact(s.model, &p, &c, &mut sh, s.dt);
        check(&out, sh, &want, g);
    }
    sliding
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn compare_avx2(s: &Shared, shear: &[DVec3]) -> usize {
    compare::<crate::contact::lanes::avx2::F64x4>(s, shear)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl")]
fn compare_avx512(s: &Shared, shear: &[DVec3]) -> usize {
    compare::<crate::contact::lanes::avx512::F64x8>(s, shear)
}

fn models() -> [ContactModel; 2] {
    [
        ContactModel::HertzMindlin,
        ContactModel::Hooke {
            characteristic_velocity: 0.5,
        },
    ]
}

#[test]
fn lanes_give_the_scalar_law_bits_on_random_pairs() {
    let m = materials();
    let domain = Domain::new(DVec3::ZERO, DVec3::splat(0.004), [true, false, true]);
    for (seed, model) in models().into_iter().enumerate() {
        let (bodies, shear) = pairs(&domain, 40 + seed as u64);
        let s = shared(&bodies, &domain, &m, model);
        let sliding = compare::<Plain<4>>(&s, &shear);
        assert!(
            sliding > PAIRS / 20 && sliding < PAIRS * 19 / 20,
            "{model:?}: {sliding} of {PAIRS} pairs slide: both outcomes must be tested"
        );
        #[cfg(target_arch = "x86_64")]
        if KernelPath::Avx2.supported() {
            // SAFETY: the CPU has AVX2.
            #[allow(unsafe_code)]
            unsafe {
                compare_avx2(&s, &shear)
            };
        }
        #[cfg(target_arch = "x86_64")]
        if KernelPath::Avx512.supported() {
            // SAFETY: the CPU has AVX-512F and VL.
            #[allow(unsafe_code)]
            unsafe {
                compare_avx512(&s, &shear)
            };
        }
    }
}

/// `Lanes::compress` and `Lanes::compress_range` on `L` (the compaction's lists): every mask
/// of every source length, against picking the set lanes one by one.
fn compress_every_mask<L: Lanes>() {
    let src: Vec<u32> = (0..L::N as u32).map(|l| 100 + 7 * l).collect();
    for len in 1..=L::N {
        for bits in 0..(1u32 << len) {
            let set = |l: &usize| bits >> l & 1 == 1;
            let want: Vec<u32> = (0..len).filter(set).map(|l| src[l]).collect();
            let mut out = [0u32; 8];
            L::compress(bits, &src[..len], &mut out);
            assert_eq!(out[..want.len()], want, "{} lanes, {bits:b} of {len}", L::N);
            let want: Vec<u32> = (0..len).filter(set).map(|l| 40 + l as u32).collect();
            let mut out = [0u32; 8];
            L::compress_range(bits, 40, &mut out);
            assert_eq!(out[..want.len()], want, "range, {} lanes, {bits:b}", L::N);
        }
    }
}

#[test]
fn compress_keeps_the_set_lanes_in_order() {
    compress_every_mask::<Plain<4>>();
    compress_every_mask::<Plain<8>>();
    #[cfg(target_arch = "x86_64")]
    if KernelPath::Avx2.supported() {
        compress_every_mask::<crate::contact::lanes::avx2::F64x4>();
    }
    #[cfg(target_arch = "x86_64")]
    if KernelPath::Avx512.supported() {
        compress_every_mask::<crate::contact::lanes::avx512::F64x8>();
    }
}
