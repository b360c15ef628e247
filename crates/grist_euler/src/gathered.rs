//! The samples of a decomposed run (issue 19): every process sends the particles it owns
//! (and their contact virials when the stress is asked for) to every other, so that each
//! averages the whole bed in ascending id as one process does: the same cell sums to the
//! bit, on every process, whatever the split.
//!
//! An evaluation sends 96 bytes per owned particle (144 with the stress) to every other
//! process, every `nevery` steps: at the book's drum (5,000 beads, `nevery` 500) on 2
//! processes, 240 kB per process per evaluation, under 0.5 kB per step.

use grist_core::ranks::Ranks;

use crate::accumulate::Sample;

/// Words per sample without the virial.
const WORDS: usize = 12;

/// Appends the words of `p` (and of `virial` when `stress`) to `out`.
fn push(out: &mut Vec<u64>, p: &Sample, virial: &[f64; 6], stress: bool) {
    out.push(p.id);
    for q in [p.x, p.v, p.w] {
        out.extend(q.to_array().map(f64::to_bits));
    }
    out.extend([p.r, p.m].map(f64::to_bits));
    if stress {
        out.extend(virial.map(f64::to_bits));
    }
}

/// The sample (and virial) of one row of words.
fn read(w: &[u64], stress: bool) -> (Sample, [f64; 6]) {
    let f = |k: usize| f64::from_bits(w[k]);
    let v = |k: usize| glam::DVec3::new(f(k), f(k + 1), f(k + 2));
    let p = Sample {
        id: w[0],
        x: v(1),
        v: v(4),
        w: v(7),
        r: f(10),
        m: f(11),
    };
    let virial = match stress {
        true => std::array::from_fn(|c| f(WORDS + c)),
        false => [0.0; 6],
    };
    (p, virial)
}

/// Replaces this process's `samples` and `virials` (one per sample when `stress`) by every
/// process's, in rank order (the averaging sorts them by id). A collective.
pub(crate) fn gather(
    ranks: &Ranks,
    samples: &mut Vec<Sample>,
    virials: &mut Vec<[f64; 6]>,
    stress: bool,
) {
    let width = WORDS + if stress { 6 } else { 0 };
    let mut mine = Vec::with_capacity(samples.len() * width);
    for (k, p) in samples.iter().enumerate() {
        push(&mut mine, p, virials.get(k).unwrap_or(&[0.0; 6]), stress);
    }
    samples.clear();
    virials.clear();
    for words in ranks.gather_words(&mine) {
        for row in words.chunks_exact(width) {
            let (p, v) = read(row, stress);
            samples.push(p);
            if stress {
                virials.push(v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;
    use std::sync::Arc;

    /// A sample and its virial come back with the same bits.
    #[test]
    fn a_sample_round_trips() {
        let p = Sample {
            id: 42,
            x: DVec3::new(0.1, -0.2, 1e-300),
            v: DVec3::new(f64::MIN_POSITIVE, 3.0, -0.0),
            w: DVec3::new(7.0, 8.0, 9.5),
            r: 1e-3,
            m: 1.3e-5,
        };
        let virial = [1.0, -2.0, 3.5, 0.25, -0.125, 6.0];
        for stress in [false, true] {
            let mut out = Vec::new();
            push(&mut out, &p, &virial, stress);
            let (q, v) = read(&out, stress);
            assert_eq!(q, p);
            assert_eq!(v, if stress { virial } else { [0.0; 6] });
        }
        let ranks = Ranks::new(Arc::new(grist_core::ranks::Alone), None);
        let (mut samples, mut virials) = (vec![p, Sample { id: 3, ..p }], vec![virial; 2]);
        gather(&ranks, &mut samples, &mut virials, true);
        assert_eq!(samples, vec![p, Sample { id: 3, ..p }]);
        assert_eq!(virials, vec![virial; 2]);
    }
}
