//! The opaque fraction of a leaf card's triangle, exactly: the triangle is rasterised in texel
//! space and each texel whose alpha passes the renderer's test (nearest texel, alpha >= 0.5,
//! wrapping texture coordinates) adds the area it shares with the triangle. Texels wholly
//! inside the triangle are counted a row at a time from prefix sums, and only texels on the
//! triangle's edges are clipped, so a triangle costs O(rows + perimeter in texels).

use std::path::Path;

use crate::error::{Error, Result};

/// A texture's alpha test, thresholded once.
pub struct OpaqueMask {
    w: usize,
    h: usize,
    /// Whether the image has an alpha channel (else its grey level is the alpha).
    pub from_alpha: bool,
    /// Per row: opaque texels before column j, j = 0..=w.
    prefix: Vec<u32>,
}

type P2 = [f64; 2];

fn area(p: &[P2]) -> f64 {
    let n = p.len();
    0.5 * (0..n)
        .map(|i| {
            let (a, b) = (p[i], p[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        .abs()
}

/// Keeps the part of convex polygon `p` with coordinate `axis` on the `keep_below` side of `c`.
fn clip(p: &[P2], axis: usize, c: f64, keep_below: bool) -> Vec<P2> {
    let inside = |q: &P2| {
        if keep_below {
            q[axis] <= c
        } else {
            q[axis] >= c
        }
    };
    let mut out = Vec::with_capacity(p.len() + 2);
    for i in 0..p.len() {
        let (a, b) = (p[i], p[(i + 1) % p.len()]);
        if inside(&a) {
            out.push(a);
        }
        if inside(&a) != inside(&b) {
            let t = (c - a[axis]) / (b[axis] - a[axis]);
            out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
        }
    }
    out
}

/// The x-extent of triangle `t` on the horizontal line `y` (None if the line misses it).
fn span(t: &[P2; 3], y: f64) -> Option<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for i in 0..3 {
        let (a, b) = (t[i], t[(i + 1) % 3]);
        let (ya, yb) = (a[1].min(b[1]), a[1].max(b[1]));
        if y < ya || y > yb {
            continue;
        }
        // A horizontal edge on the line contributes both ends.
        let xs = if yb == ya {
            [a[0], b[0]]
        } else {
            [a[0] + (y - a[1]) / (b[1] - a[1]) * (b[0] - a[0]); 2]
        };
        lo = lo.min(xs[0].min(xs[1]));
        hi = hi.max(xs[0].max(xs[1]));
    }
    (lo <= hi).then_some((lo, hi))
}

/// Texels along a triangle's side beyond which it is sampled rather than rasterised.
const MAX_SPAN: f64 = 65536.0;

impl OpaqueMask {
    /// The fraction of `n (n + 1) / 2` regular sample points of texel-space triangle `t` that
    /// fall on opaque texels.
    fn sampled(&self, t: &[P2; 3], n: usize) -> f64 {
        let (mut hit, mut all) = (0usize, 0usize);
        for i in 0..n {
            for j in 0..n - i {
                let (a, b) = (
                    (i as f64 + 1.0 / 3.0) / n as f64,
                    (j as f64 + 1.0 / 3.0) / n as f64,
                );
                let c = 1.0 - a - b;
                let x = a * t[0][0] + b * t[1][0] + c * t[2][0];
                let y = a * t[0][1] + b * t[1][1] + c * t[2][1];
                all += 1;
                hit += self.opaque(x.floor() as i64, y.floor() as i64) as usize;
            }
        }
        hit as f64 / all as f64
    }

    /// `opaque(x, y)`: texel (x, y) passes the alpha test (y = 0 is the image's top row).
    pub fn new(w: usize, h: usize, opaque: impl Fn(usize, usize) -> bool) -> Self {
        let mut prefix = Vec::with_capacity(h * (w + 1));
        for y in 0..h {
            let mut c = 0u32;
            prefix.push(0);
            for x in 0..w {
                c += opaque(x, y) as u32;
                prefix.push(c);
            }
        }
        OpaqueMask {
            w,
            h,
            from_alpha: true,
            prefix,
        }
    }

    /// A cut-out texture's mask: alpha >= 0.5 at the nearest texel, as the renderer tests it
    /// (the grey level for an image without alpha, e.g. a map_d).
    pub fn load(path: &Path) -> Result<Self> {
        let img = image::open(path)
            .map_err(|e| Error::bad_file(path, format!("cannot read texture: {e}")))?;
        let from_alpha = img.color().has_alpha();
        let (w, h) = (img.width(), img.height());
        crate::budget::check(
            &format!("texture {} ({w}x{h})", path.display()),
            (w as f64 * h as f64) * 8.0,
            "use a smaller texture",
        )?;
        let img = img.to_rgba8();
        let mut m = OpaqueMask::new(w as usize, h as usize, |x, y| {
            let p = img.get_pixel(x as u32, y as u32).0;
            let a = if from_alpha {
                p[3] as f64 / 255.0
            } else {
                (p[0] as f64 + p[1] as f64 + p[2] as f64) / (3.0 * 255.0)
            };
            a >= 0.5
        });
        m.from_alpha = from_alpha;
        Ok(m)
    }

    /// The fraction of `n (n + 1) / 2` regular sample points of the UV triangle on opaque
    /// texels: the estimate [`OpaqueMask::coverage`] makes exact, for comparisons.
    pub fn coverage_sampled(&self, uv: [[f64; 2]; 3], n: usize) -> f64 {
        self.sampled(
            &uv.map(|p| [p[0] * self.w as f64, -p[1] * self.h as f64]),
            n,
        )
    }

    /// Whether any texel fails the alpha test (a cut-out, not an opaque colour texture).
    pub fn has_holes(&self) -> bool {
        (0..self.h).any(|y| self.prefix[y * (self.w + 1) + self.w] < self.w as u32)
    }

    fn row(&self, y: i64) -> &[u32] {
        let y = y.rem_euclid(self.h as i64) as usize;
        &self.prefix[y * (self.w + 1)..(y + 1) * (self.w + 1)]
    }

    fn opaque(&self, x: i64, y: i64) -> bool {
        let r = self.row(y);
        let x = x.rem_euclid(self.w as i64) as usize;
        r[x + 1] > r[x]
    }

    /// Opaque texels in columns [a, b) of row `y`, wrapping.
    fn count(&self, y: i64, a: i64, b: i64) -> f64 {
        if b <= a {
            return 0.0;
        }
        let w = self.w as i64;
        let r = self.row(y);
        let at = |x: i64| -> i64 {
            // Opaque texels in columns [0, x) of the unwrapped row.
            let (q, m) = (x.div_euclid(w), x.rem_euclid(w) as usize);
            q * r[self.w] as i64 + r[m] as i64
        };
        (at(b) - at(a)) as f64
    }

    /// Opaque fraction of the triangle with texture coordinates `uv` (OBJ: v = 0 at the
    /// bottom). A triangle of zero area in texture space takes its centroid's texel.
    pub fn coverage(&self, uv: [[f64; 2]; 3]) -> f64 {
        // Texel space: x = u w, y = (1 - v) h, taken modulo the size.
        let t: [P2; 3] = uv.map(|p| [p[0] * self.w as f64, -p[1] * self.h as f64]);
        let total = area(&t);
        if total <= 1e-12 || !total.is_finite() {
            let c = [
                (t[0][0] + t[1][0] + t[2][0]) / 3.0,
                (t[0][1] + t[1][1] + t[2][1]) / 3.0,
            ];
            return self.opaque(c[0].floor() as i64, c[1].floor() as i64) as u8 as f64;
        }
        let (ylo, yhi) = (
            t.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min),
            t.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max),
        );
        let xspan = t.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max)
            - t.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
        if yhi - ylo > MAX_SPAN || xspan > MAX_SPAN {
            // Texture coordinates repeating thousands of times: sample instead.
            return self.sampled(&t, 256);
        }
        let mut covered = 0.0;
        for r in ylo.floor() as i64..yhi.ceil() as i64 {
            let (y0, y1) = (r as f64, r as f64 + 1.0);
            let band = clip(&clip(&t, 1, y0, false), 1, y1, true);
            if band.len() < 3 {
                continue;
            }
            let xmin = band.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
            let xmax = band.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max);
            let (c0, c1) = (xmin.floor() as i64, xmax.ceil() as i64);
            // Columns wholly inside the triangle over the band's full height.
            let (mut f0, mut f1) = (c0, c0);
            if ylo <= y0 && yhi >= y1 {
                if let (Some(a), Some(b)) = (span(&t, y0), span(&t, y1)) {
                    let (lo, hi) = (a.0.max(b.0).ceil() as i64, a.1.min(b.1).floor() as i64);
                    if hi > lo {
                        (f0, f1) = (lo, hi);
                        covered += self.count(r, lo, hi);
                    }
                }
            }
            for c in (c0..c1).filter(|&c| c < f0 || c >= f1) {
                if self.opaque(c, r) {
                    let x0 = c as f64;
                    let cell = clip(&clip(&band, 0, x0, false), 0, x0 + 1.0, true);
                    if cell.len() >= 3 {
                        covered += area(&cell);
                    }
                }
            }
        }
        (covered / total).clamp(0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sampled(m: &OpaqueMask, uv: [[f64; 2]; 3], n: usize) -> f64 {
        m.coverage_sampled(uv, n)
    }

    #[test]
    fn coverage_is_exact_for_a_half_plane_and_matches_dense_sampling() {
        // Opaque left half: a card triangle (0,0), (1,0), (0,1) has 3/4 of its area at u < 1/2.
        let half = OpaqueMask::new(64, 64, |x, _| x < 32);
        let c = half.coverage([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]);
        assert!((c - 0.75).abs() < 1e-12, "{c}");
        assert_eq!(half.coverage([[0.0, 0.0], [0.4, 0.0], [0.0, 0.4]]), 1.0);
        // Wrapping: the same card shifted by whole textures.
        let w = half.coverage([[3.0, -2.0], [4.0, -2.0], [3.0, -1.0]]);
        assert!((w - 0.75).abs() < 1e-12, "{w}");
        // A leaf-like blob with a ragged edge, triangles at odd angles.
        let blob = OpaqueMask::new(97, 61, |x, y| {
            let (u, v) = (x as f64 / 97.0 - 0.5, y as f64 / 61.0 - 0.5);
            u * u / 0.16 + v * v / 0.09 + 0.02 * (((x * 7 + y * 3) % 5) as f64) < 1.0
        });
        let mut g = crate::random::SplitMix64(11);
        for _ in 0..20 {
            let uv = [0; 3].map(|_| [g.uniform() * 1.4 - 0.2, g.uniform() * 1.4 - 0.2]);
            let exact = blob.coverage(uv);
            let dense = sampled(&blob, uv, 1500);
            assert!((exact - dense).abs() < 2e-3, "{exact} vs {dense}");
        }
    }
}
