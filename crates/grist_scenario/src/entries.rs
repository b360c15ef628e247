//! The wall and insertion entries of a scenario, checked and converted to the library's
//! walls and insertion commands.

use glam::DVec3;
use grist_core::Region;
use grist_dem::{Insert, PackTarget, RadiusDistribution, Template, Wall};

use crate::{
    compile::Context,
    from_file,
    schema::{InsertDef, RadiusDef, WallDef},
};

/// The wall primitives of the entry `def` at `at` (a box is its six planes), its geometry
/// checked; `None` after reporting a problem.
fn shapes(
    def: &WallDef,
    at: &str,
    id: &str,
    mat: grist_dem::MaterialId,
    cx: &mut Context,
) -> Option<Vec<Wall>> {
    match def {
        WallDef::Mesh {
            file,
            scale,
            rotate,
            translate,
            curvature,
            center,
            ..
        } => {
            if !(0.0..90.0).contains(curvature) {
                cx.problem(
                    format!("{at}.curvature"),
                    format!("must be an angle in [0, 90) degrees, got {curvature}"),
                );
                return None;
            }
            let placement = grist_dem::mesh::placement::Placement {
                scale: *scale,
                rotate: *rotate,
                translate: *translate,
            };
            let mesh = crate::mesh_wall::load(at, file, &placement, cx)?;
            Some(vec![Wall::mesh(
                id,
                mesh.with_curvature(*curvature),
                *center,
                mat,
            )])
        }
        WallDef::Plane { point, normal, .. } => {
            if !(normal.is_finite() && normal.length() > 0.0) {
                cx.problem(
                    format!("{at}.normal"),
                    format!(
                        "must be a finite non-zero vector, got {:?}",
                        normal.to_array()
                    ),
                );
                return None;
            }
            Some(vec![Wall::plane(id, *point, *normal, mat)])
        }
        WallDef::Box { lo, hi, .. } => {
            cx.check(grist_core::check::bounds(at, *lo, *hi))?;
            Some(Wall::cuboid(id, *lo, *hi, mat))
        }
        WallDef::Cylinder {
            axis,
            center,
            radius,
            inside,
            ..
        } => {
            let finite = [center.0, center.1]
                .iter()
                .enumerate()
                .try_for_each(|(k, &c)| {
                    grist_core::check::finite_scalar(&format!("{at}.center[{k}]"), c)
                });
            cx.check(finite)?;
            // `center` is the axis's position in the other two coordinates, in order.
            let mut c = DVec3::ZERO;
            let (a, b) = axis.others();
            c[a] = center.0;
            c[b] = center.1;
            Some(vec![Wall::cylinder(id, *axis, c, *radius, *inside, mat)])
        }
    }
}

pub(crate) fn compile_walls(defs: &[WallDef], cx: &mut Context) -> Vec<Wall> {
    let mut out = Vec::new();
    for (k, def) in defs.iter().enumerate() {
        let at = format!("walls[{k}]");
        let (id, material, velocity, angular_velocity, oscillation) = match def {
            WallDef::Plane {
                id,
                material,
                velocity,
                angular_velocity,
                oscillation,
                ..
            }
            | WallDef::Box {
                id,
                material,
                velocity,
                angular_velocity,
                oscillation,
                ..
            }
            | WallDef::Cylinder {
                id,
                material,
                velocity,
                angular_velocity,
                oscillation,
                ..
            }
            | WallDef::Mesh {
                id,
                material,
                velocity,
                angular_velocity,
                oscillation,
                ..
            } => (id, material, *velocity, *angular_velocity, *oscillation),
        };
        cx.claim_id(&at, id);
        let Some(mat) = cx.material(&format!("{at}.material"), material) else {
            continue;
        };
        let Some(walls) = shapes(def, &at, id, mat, cx) else {
            continue;
        };
        let is_box = matches!(def, WallDef::Box { .. });
        for w in walls {
            let mut w = w.moving(velocity).rotating(angular_velocity);
            w.oscillation = oscillation;
            // A box face's normal is the box's orientation, which has no keyword: the box.
            let field = |name: &str| match is_box && name == "normal" {
                true => at.clone(),
                false => format!("{at}.{name}"),
            };
            let checked = w.validate_as(&field).and_then(|()| {
                if cx.domain_ok {
                    w.check_periodic_as(&cx.domain, &field)
                } else {
                    Ok(())
                }
            });
            if cx.check(checked).is_none() {
                break; // a box's other faces would repeat the problem
            }
            out.push(w);
        }
    }
    out
}

/// The particles one insertion makes: radius, material (by name), group (by name), velocity.
fn template(
    cx: &mut Context,
    at: &str,
    rad: &RadiusDef,
    material: &str,
    group: &Option<String>,
    velocity: DVec3,
) -> Option<Template> {
    let material = cx.material(&format!("{at}.material"), material)?;
    let mut t = Template::new(radius(rad), material);
    t.group = cx.group(group.as_deref());
    t.velocity = velocity;
    Some(t)
}

fn radius(def: &RadiusDef) -> RadiusDistribution {
    match def {
        RadiusDef::Constant(r) => RadiusDistribution::Constant(*r),
        RadiusDef::Uniform(lo, hi) => RadiusDistribution::Uniform(*lo, *hi),
        RadiusDef::Normal(mean, sd, lo, hi) => RadiusDistribution::Normal {
            mean: *mean,
            sd: *sd,
            lo: *lo,
            hi: *hi,
        },
        RadiusDef::Discrete(list) => RadiusDistribution::Discrete(list.clone()),
    }
}

/// Checks that `region` lies inside the domain (to a relative 1e-9 of its size).
fn check_inside(at: &str, region: &Region, cx: &mut Context) -> bool {
    if !cx.domain_ok {
        return true;
    }
    let (lo, hi) = region.bounds();
    let d = cx.domain;
    let tol = 1e-9 * d.length().max_element();
    let inside = (0..3).all(|a| lo[a] >= d.lo[a] - tol && hi[a] <= d.hi[a] + tol);
    if !inside && lo.is_finite() && hi.is_finite() {
        cx.problem(
            format!("{at}.region"),
            format!(
                "reaches outside `domain`: region spans {:?}..{:?} m, domain {:?}..{:?} m",
                lo.to_array(),
                hi.to_array(),
                d.lo.to_array(),
                d.hi.to_array()
            ),
        );
    }
    inside
}

pub(crate) fn compile_insert(k: usize, def: &InsertDef, cx: &mut Context) -> Option<Insert> {
    let at = format!("insert[{k}]");
    let insert = match def {
        InsertDef::Pack {
            region: r,
            count,
            volume_fraction,
            radius: rad,
            material,
            group,
            velocity,
            max_attempts,
        } => {
            let template = template(cx, &at, rad, material, group, *velocity)?;
            let target = match (count, volume_fraction) {
                (Some(n), None) => PackTarget::Count(*n),
                (None, Some(f)) => PackTarget::VolumeFraction(*f),
                _ => {
                    cx.problem(
                        at.clone(),
                        "give exactly one of `count` or `volume_fraction`",
                    );
                    return None;
                }
            };
            Insert::Pack {
                region: r.clone(),
                target,
                template,
                max_attempts: *max_attempts,
            }
        }
        InsertDef::Lattice {
            region: r,
            spacing,
            radius: rad,
            material,
            group,
            velocity,
        } => {
            let template = template(cx, &at, rad, material, group, *velocity)?;
            Insert::Lattice {
                region: r.clone(),
                spacing: *spacing,
                template,
            }
        }
        InsertDef::Pour {
            region: r,
            rate,
            until,
            radius: rad,
            material,
            group,
            velocity,
        } => {
            let template = template(cx, &at, rad, material, group, *velocity)?;
            Insert::Pour {
                region: r.clone(),
                rate: *rate,
                until: *until,
                template,
            }
        }
        InsertDef::FromFile {
            path,
            material,
            group,
        } => {
            let material = cx.material(&format!("{at}.material"), material)?;
            let group = cx.group(group.as_deref());
            let file = cx.base_dir.join(path);
            let list =
                from_file::read_particles(&file, &format!("{at}.path"), material, group, cx)?;
            Insert::Particles(list)
        }
    };
    cx.check(insert.validate(k, &cx.materials))?;
    check_room(&at, &insert, cx)?;
    Some(insert)
}

/// A region insertion's region lies inside the domain, and a `Pack` of `count` particles
/// can fit in it (below a volume fraction of 0.6).
fn check_room(at: &str, insert: &Insert, cx: &mut Context) -> Option<()> {
    if let Insert::Pack { region, .. }
    | Insert::Lattice { region, .. }
    | Insert::Pour { region, .. } = insert
        && !check_inside(at, region, cx)
    {
        return None;
    }
    if let Insert::Pack {
        region,
        target: PackTarget::Count(n),
        template,
        ..
    } = insert
    {
        let fraction = *n as f64 * template.radius.mean_volume() / region.volume();
        if fraction > 0.6 {
            cx.problem(
                format!("{at}.count"),
                format!(
                    "{n} particles cannot fit: they would fill a volume fraction {fraction:.3} of the region, above the random close packing limit (about 0.64; random insertion jams near 0.35)"
                ),
            );
            return None;
        }
    }
    Some(())
}
