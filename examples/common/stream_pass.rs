//! A pure memory stream the size of a bed, as the machine's own reference for a bed's step:
//! a STREAM triad `a = b + 3·c` over three arrays that hold the bed's footprint between them.
//! Timed in the same rounds as the beds, its ratio between two sizes is what this machine's
//! memory gives a pass with no arithmetic to hide behind, in the same minutes as the steps.

use std::time::Instant;

/// Three arrays of `f64` holding `bytes` per particle of a bed of `n` particles between them,
/// and the seconds of each timed pass.
pub struct StreamPass {
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    /// Seconds of each timed pass.
    pub seconds: Vec<f64>,
}

impl StreamPass {
    /// The stream for a bed of `n` particles at `bytes` per particle (24 bytes an element:
    /// one `f64` in each array).
    pub fn for_bed(n: usize, bytes: f64) -> Self {
        let len = ((n as f64 * bytes / 24.0) as usize).max(1);
        Self {
            a: vec![0.0; len],
            b: vec![1.0; len],
            c: vec![2.0; len],
            seconds: Vec::new(),
        }
    }

    /// One pass untimed (so that a stream that fits the caches finds itself in them, as the
    /// bed's untimed steps do), then one pass timed.
    pub fn timed_pass(&mut self) {
        self.pass();
        let start = Instant::now();
        self.pass();
        self.seconds.push(start.elapsed().as_secs_f64());
    }

    /// `a = b + 3·c` over the arrays.
    fn pass(&mut self) {
        for ((a, b), c) in self.a.iter_mut().zip(&self.b).zip(&self.c) {
            *a = b + 3.0 * c;
        }
        std::hint::black_box(&mut self.a);
    }
}
