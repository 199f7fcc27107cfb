//! Shared by the benchmarks: medians and the machine's memory-bandwidth roofline.
#![allow(dead_code, clippy::needless_range_loop)]

use std::time::Instant;

use rayon::prelude::*;

pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

/// Triad a = b + s c over arrays far larger than the caches: GB/s counting 3 streams.
pub fn stream_triad() -> f64 {
    let n = 32 << 20;
    let b = vec![1.0f32; n];
    let c = vec![2.0f32; n];
    let mut a = vec![0.0f32; n];
    let mut t = Vec::new();
    for _ in 0..7 {
        let s = Instant::now();
        a.par_chunks_mut(1 << 16)
            .zip(b.par_chunks(1 << 16))
            .zip(c.par_chunks(1 << 16))
            .for_each(|((a, b), c)| {
                for i in 0..a.len() {
                    a[i] = b[i] + 3.0 * c[i];
                }
            });
        t.push(s.elapsed().as_secs_f64());
        std::hint::black_box(&a);
    }
    3.0 * 4.0 * n as f64 / median(t) / 1e9
}
