//! Summarises the sampled self-diffusivity of steady-state files.
//!
//! Per file, over the cells whose volume fraction exceeds a limit: the window-mass-weighted
//! mean of each component of `D`, of `σ²` and of `τ = D/σ²`, and how many cells have `D`.
//!
//! ```sh
//! cargo run --release --example diffusivity_field -- [--vf 0.3] FILE.state...
//! ```

use grist::euler::Property;
use grist::io::state::SteadyStateFile;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut limit = 0.3;
    if let Some(k) = args.iter().position(|a| a == "--vf") {
        limit = args.get(k + 1).ok_or("--vf needs a value")?.parse()?;
        args.drain(k..k + 2);
    }
    println!(
        "| file | cells (vf > {limit}) | sampled | D_x | D_y | D_z (m²/s) | σ_x² | σ_z² (m²/s²) | τ_x | τ_z (s) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for path in args {
        summarize(&path, limit)?;
    }
    Ok(())
}

/// One line of the table for the state file `path`.
fn summarize(path: &str, limit: f64) -> Result<(), Box<dyn std::error::Error>> {
    let s = SteadyStateFile::read(path.as_ref())?;
    let (t, l) = (&s.temporal, &s.layout);
    let ovf = l.offset(Property::Vf).ok_or("no Vf")?;
    let ovel = l.offset(Property::Vel).ok_or("no Vel")?;
    let od = l.offset(Property::Diffusivity).ok_or("no Diffusivity")?;
    let omsq = l.offset(Property::VelMsq);
    let (mut cells, mut sampled, mut w) = (0, 0, 0.0);
    let (mut d, mut var, mut tau) = ([0.0; 3], [0.0; 2], [0.0; 2]);
    for c in 0..s.grid.len() {
        if t.mean(c, ovf) <= limit {
            continue;
        }
        cells += 1;
        let m = t.window_mass[c];
        if m <= 0.0 {
            continue;
        }
        sampled += 1;
        w += m;
        for (a, d) in d.iter_mut().enumerate() {
            *d += m * t.mean(c, od + a);
        }
        if let Some(o) = omsq {
            for (k, a) in [0usize, 2].into_iter().enumerate() {
                let u = t.mean(c, ovel + a);
                let s2 = (t.mean(c, o + a) - u * u).max(0.0);
                var[k] += m * s2;
                if s2 > 0.0 {
                    tau[k] += m * t.mean(c, od + a) / s2;
                }
            }
        }
    }
    let f = |x: f64| x / w;
    println!(
        "| {path} | {cells} | {sampled} | {:.3e} | {:.3e} | {:.3e} | {:.3e} | {:.3e} | {:.3e} | {:.3e} |",
        f(d[0]),
        f(d[1]),
        f(d[2]),
        f(var[0]),
        f(var[1]),
        f(tau[0]),
        f(tau[1])
    );
    Ok(())
}
