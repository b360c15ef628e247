//! The sampled `Diffusivity` against a known one: contact-free particles moved by a rigid
//! rotation plus an Ornstein–Uhlenbeck velocity fluctuation of given `σ` and `τ` (so
//! `D = σ²τ`), advanced exactly (`grist_steady::fluctuation`), sampled by a `TemporalAverage`.

use bevy_ecs::prelude::{Component, Entity, Query, Res, ResMut, Resource};
use grist::euler::diffusivity::DiffusivityReference;
use grist::euler::{
    CellSize, Deposition, EulerConfig, EulerField, EulerPlugin, Property, TemporalConfig,
    VolumeCorrection,
};
use grist::prelude::*;
use grist::steady::fluctuation::OuStep;
use rand_distr::{Distribution, StandardNormal};

mod common;

/// The imposed motion: rotation `omega` (rad/s) about the y axis through the origin, and a
/// fluctuation of `sigma` (m/s) and `tau` (s) per component.
#[derive(Resource, Clone, Copy)]
struct Imposed {
    omega: f64,
    sigma: f64,
    tau: f64,
    /// `σ` (m/s) and `τ` (s) of a fluctuation that all particles share (0: none).
    common: (f64, f64),
}

/// The shared fluctuation's velocity, m/s.
#[derive(Resource, Clone, Copy, Default)]
struct Common(DVec3);

/// A particle's velocity fluctuation, m/s.
#[derive(Component, Clone, Copy)]
struct Fluctuation(DVec3);

fn normal3(rng: &mut CounterRng) -> DVec3 {
    DVec3::new(
        StandardNormal.sample(rng),
        StandardNormal.sample(rng),
        StandardNormal.sample(rng),
    )
}

fn mean_flow(omega: f64, x: DVec3) -> DVec3 {
    DVec3::new(omega * x.z, 0.0, -omega * x.x)
}

/// Sets each particle's force so that its next drift is the mean flow plus the exact OU
/// displacement of this step (velocity Verlet: `x_{n+1} = x_n + dt·v_target`).
fn impose(
    mut particles: Query<(
        &ParticleId,
        &Position,
        &Velocity,
        &Mass,
        &mut Force,
        &mut Fluctuation,
    )>,
    imposed: Res<Imposed>,
    clock: Res<SimClock>,
    mut common: ResMut<Common>,
) {
    let dt = clock.dt;
    let step = OuStep::new(DVec3::splat(imposed.sigma), DVec3::splat(imposed.tau), dt);
    let (sigma_c, tau_c) = imposed.common;
    let shared = OuStep::new(DVec3::splat(sigma_c), DVec3::splat(tau_c), dt);
    let mut rng = CounterRng::new(4, 0, clock.step, RngStream::User);
    let (v_c, dx_c) = shared.advance(common.0, normal3(&mut rng), normal3(&mut rng));
    common.0 = v_c;
    for (id, x, v, m, mut f, mut fl) in &mut particles {
        let mut rng = CounterRng::new(3, id.0, clock.step, RngStream::User);
        let (n1, n2) = (normal3(&mut rng), normal3(&mut rng));
        let (v_new, dx) = step.advance(fl.0, n1, n2);
        fl.0 = v_new;
        let target = mean_flow(imposed.omega, x.0) + (dx + dx_c) / dt;
        f.0 += (target - v.0) * m.0 / dt;
    }
}

struct ImposePlugin(Imposed);

impl SimPlugin for ImposePlugin {
    fn build(&self, sim: &mut Simulation) -> Result<(), SimError> {
        sim.world_mut().insert_resource(self.0);
        let sigma_c = self.0.common.0;
        let mut rng = CounterRng::new(5, 0, 0, RngStream::User);
        sim.world_mut()
            .insert_resource(Common(sigma_c * normal3(&mut rng)));
        sim.add_systems_in(SimStep, StepSystems::PostForce, impose);
        Ok(())
    }
}

/// 16,000 particles filling a disc of radius 45 mm turning at 2 rad/s, sampled on the square
/// of 60 mm inside it (uniformly filled at all times, so that each cell's mean velocity is the
/// flow at its centre), `σ = 0.01 m/s`,
/// `τ = 2 ms` (`D = 2e-7 m²/s`), windows of 100 τ (the estimate is low by about τ/T = 1 %),
/// 3 s with a memory of 500 evaluations (1 s, so that the first windows, measured against a
/// mean flow of a few samples, are forgotten): in each of the 2 × 2 cells and per component the
/// sampled diffusivity is `σ²τ` within 5 % (measured: within 3 %). Without the mean flow subtracted along the paths the
/// rotation alone would give ~1e-4 m²/s.
#[test]
fn sampled_diffusivity_is_sigma_squared_tau_on_a_rotating_flow() {
    let imposed = rotating((0.0, 0.0));
    let exact = imposed.sigma * imposed.sigma * imposed.tau;
    for (c, a, d) in sampled(imposed, None) {
        let rel = d / exact - 1.0;
        println!("cell {c} component {a}: D = {d:.4e} m²/s ({rel:+.3} against σ²τ)");
        assert!(
            rel.abs() < 0.05,
            "cell {c}, component {a}: {d:e} against {exact:e}"
        );
    }
}

/// As above, with a second fluctuation that every particle shares (`σ = 2 mm/s`,
/// `τ = 50 ms`, `D = 2e-7 m²/s`, slow against the evaluations so that the trapezoidal rule
/// follows it): measured against the neighbours, `D` is the particles' own `σ²τ` within 5 %
/// (the shared motion is in every other particle's `v − u(x)`); against the mean flow it holds
/// the shared motion too (expected `σ²τ + σ_c²τ_c (1 − τ_c/T)` = 3.5e-7 m²/s; asserted above
/// 1.3 σ²τ).
#[test]
fn against_the_neighbours_the_shared_motion_is_left_out() {
    let imposed = rotating((0.002, 0.05));
    let exact = imposed.sigma * imposed.sigma * imposed.tau;
    let own = sampled(imposed, Some(DiffusivityReference::Neighbours));
    let all = sampled(imposed, None);
    for ((c, a, d), (_, _, d_all)) in own.into_iter().zip(all) {
        let rel = d / exact - 1.0;
        println!(
            "cell {c} component {a}: neighbours {d:.4e} ({rel:+.3} against σ²τ), mean flow {d_all:.4e} m²/s"
        );
        assert!(
            rel.abs() < 0.05,
            "cell {c}, component {a}: {d:e} against {exact:e}"
        );
        assert!(d_all > 1.3 * exact, "cell {c}, component {a}: {d_all:e}");
    }
}

/// Rotation at 2 rad/s, `σ = 0.01 m/s`, `τ = 2 ms` per particle, and the shared fluctuation
/// `common` (`σ`, `τ`).
fn rotating(common: (f64, f64)) -> Imposed {
    Imposed {
        omega: 2.0,
        sigma: 0.01,
        tau: 2e-3,
        common,
    }
}

/// The sampled diffusivity (cell, component, m²/s) of the imposed motion, with the
/// reference `reference`.
fn sampled(imposed: Imposed, reference: Option<DiffusivityReference>) -> Vec<(usize, usize, f64)> {
    let (materials, glass) = common::materials(common::bead(0.5, 0.5));
    let mut rng = CounterRng::new(1, 0, 0, RngStream::Insertion);
    let mut list = Vec::new();
    while list.len() < 16_000 {
        let (a, b, y) = (rng.uniform(), rng.uniform(), rng.uniform());
        let x = DVec3::new(0.09 * a - 0.045, 0.03 * y, 0.09 * b - 0.045);
        if x.x.hypot(x.z) < 0.045 {
            list.push(ParticleSpec::new(x, 1e-4, glass));
        }
    }
    let dt = imposed.tau / 10.0;
    let mut sim = Simulation::builder()
        .dt(dt)
        .domain(Domain::new(
            DVec3::new(-0.05, 0.0, -0.05),
            DVec3::new(0.05, 0.03, 0.05),
            [false, true, false],
        ))
        .plugin(DemPlugin {
            materials,
            walls: vec![],
            insert: vec![Insert::Particles(list)],
        })
        .plugin(ImposePlugin(imposed))
        .plugin(EulerPlugin(EulerConfig {
            id: "d".into(),
            nevery: 10,
            cell_size: CellSize::Absolute(0.03),
            region: Some(grist::dem::Region::Box {
                lo: DVec3::new(-0.03, 0.0, -0.03),
                hi: DVec3::new(0.03, 0.03, 0.03),
            }),
            properties: vec![Property::Vf, Property::Vel, Property::Diffusivity],
            deposition: Deposition::Center,
            cell_volume_correction: VolumeCorrection::Off,
            temporal: Some(TemporalConfig {
                weighting_factor: 2e-3,
                favre: None,
            }),
            steady: None,
            display_proposed_values: false,
            diffusivity_window: Some(100.0 * imposed.tau),
            diffusivity_reference: reference,
        }))
        .build()
        .unwrap();
    let world = sim.world_mut();
    let particles: Vec<(Entity, u64)> = world
        .query::<(Entity, &ParticleId)>()
        .iter(world)
        .map(|(e, id)| (e, id.0))
        .collect();
    for (e, id) in particles {
        let mut rng = CounterRng::new(2, id, 0, RngStream::User);
        let v0 = imposed.sigma * normal3(&mut rng);
        world.entity_mut(e).insert(Fluctuation(v0));
    }
    sim.run((3.0 / dt).round() as u64).unwrap();
    let world = sim.world_mut();
    let field = world
        .query::<&EulerField>()
        .iter(world)
        .next()
        .expect("the averaging system");
    let t = field.temporal.as_ref().unwrap();
    let o = field.layout.offset(Property::Diffusivity).unwrap();
    assert_eq!(field.grid.len(), 4);
    (0..field.grid.len())
        .flat_map(|c| (0..3).map(move |a| (c, a)))
        .map(|(c, a)| (c, a, t.mean(c, o + a)))
        .collect()
}
