//! The structure of Omega, for a fast collision kernel.
//!
//! For i, j >= 1, `Omega_ij + sigma_t delta_ij = sigma_s w_i pn_ij` depends only on whether i
//! and j are axial or edge directions and on the cosine between them (the phase function is
//! a function of n_i.n_j, and the column normalisation D_j only of j's class). So Omega has
//! 14 distinct scattering entries, plus `Omega_i0` (per row class), `sigma_t` and
//! `sigma_a`. The kernel sums photon densities by class first (shared partial sums) and applies
//! the 14 coefficients, about 250 operations per node instead of the dense 361 multiply-adds.
//! [`Coefficients::from_omega`] extracts them and checks that they rebuild Omega exactly; the
//! plain-Rust reference keeps the dense matrix, so the tests compare the two forms.
//!
//! The OpenCL C of the collision is generated from the direction table by
//! [`collide_source`], so no index list is written by hand.

use std::fmt::Write;

use super::d3q19::{is_axial, unit, C, OPP, Q};
use super::oblique::edge_ratio_source;
use super::omega::Omega;
use crate::error::{Error, Result};

/// Coefficient names, in kernel array order (`LB_K_<NAME>` in the prelude).
/// Scattering entries are named by row class, column class (`A` axial, `E` edge) and cosine:
/// 1, S (1/sqrt2), H (1/2), 0, MH, MS, M1 (negative). The kernel adds each class sum on top of
/// a cosine-0 baseline, so apart from the baselines (`AA0`, `AE0`, `EA0`, `EE0`) the array holds
/// differences to the baseline (`D...`), computed here in f64: differencing in the kernel
/// made LLVM pair the coefficient loads into short vectors, which blocked PoCL's work-item
/// vectorisation.
pub const NAMES: [&str; 18] = [
    "AA0", "AE0", "DAA1", "DAAM1", "DAES", "DAEMS", // axial rows
    "EA0", "EE0", "DEE1", "DEEM1", "DEAS", "DEAMS", "DEEH", "DEEMH", // edge rows
    "A_REST", "E_REST", // Omega_i0 for axial / edge rows (w_i under seed, 0 under absorbing)
    "SIGMA_T", "SIGMA_A",
];

/// The 14 distinct scattering classes, as (class name, coefficient, its baseline or None).
const CLASSES: [(&str, &str, Option<&str>); 14] = [
    ("AA0", "AA0", None),
    ("AE0", "AE0", None),
    ("AA1", "DAA1", Some("AA0")),
    ("AAM1", "DAAM1", Some("AA0")),
    ("AES", "DAES", Some("AE0")),
    ("AEMS", "DAEMS", Some("AE0")),
    ("EA0", "EA0", None),
    ("EE0", "EE0", None),
    ("EE1", "DEE1", Some("EE0")),
    ("EEM1", "DEEM1", Some("EE0")),
    ("EAS", "DEAS", Some("EA0")),
    ("EAMS", "DEAMS", Some("EA0")),
    ("EEH", "DEEH", Some("EE0")),
    ("EEMH", "DEEMH", Some("EE0")),
];

pub const COUNT: usize = NAMES.len();

fn k(name: &str) -> usize {
    NAMES
        .iter()
        .position(|n| *n == name)
        .expect("coefficient name")
}

/// Cosine class label between moving directions i and j.
fn cos_label(i: usize, j: usize) -> &'static str {
    let c = unit(i).iter().zip(unit(j)).map(|(a, b)| a * b).sum::<f64>();
    let h = std::f64::consts::FRAC_1_SQRT_2;
    for (v, l) in [
        (1.0, "1"),
        (h, "S"),
        (0.5, "H"),
        (0.0, "0"),
        (-0.5, "MH"),
        (-h, "MS"),
        (-1.0, "M1"),
    ] {
        if (c - v).abs() < 1e-9 {
            return l;
        }
    }
    unreachable!("D3Q19 cosines take seven values")
}

fn class(i: usize) -> &'static str {
    if is_axial(i) {
        "A"
    } else {
        "E"
    }
}

/// Name of the coefficient for entry (i, j), i, j >= 1.
fn entry_name(i: usize, j: usize) -> String {
    format!("{}{}{}", class(i), class(j), cos_label(i, j))
}

#[derive(Clone, Debug, PartialEq)]
pub struct Coefficients(pub [f64; COUNT]);

impl Coefficients {
    pub fn from_omega(o: &Omega) -> Result<Self> {
        let st = o.medium.sigma_t();
        let mut c = [0.0; COUNT];
        c[k("SIGMA_T")] = st;
        c[k("SIGMA_A")] = o.m[0][1];
        c[k("A_REST")] = o.m[1][0];
        c[k("E_REST")] = o.m[7][0];
        let scat = |i: usize, j: usize| o.m[i][j] + if i == j { st } else { 0.0 };
        let mut class_value = std::collections::HashMap::new();
        for i in [1, 7] {
            for j in 1..Q {
                class_value.insert(entry_name(i, j), scat(i, j));
            }
        }
        for (class, coef, base) in CLASSES {
            c[k(coef)] = class_value[class] - base.map(|b| class_value[b]).unwrap_or(0.0);
        }
        let coef = Coefficients(c);
        // Every entry of Omega must be what the coefficients say.
        let rebuilt = coef.rebuild();
        let scale = o.m.iter().flatten().fold(1e-300f64, |m, v| m.max(v.abs()));
        for i in 0..Q {
            for j in 0..Q {
                if (rebuilt[i][j] - o.m[i][j]).abs() > 1e-12 * scale {
                    return Err(Error::invalid(
                        "Omega",
                        format!("entry ({i}, {j}) = {}", o.m[i][j]),
                        "does not have the lattice-symmetric structure the kernel assumes",
                    ));
                }
            }
        }
        Ok(coef)
    }

    /// The dense matrix these coefficients stand for.
    pub fn rebuild(&self) -> [[f64; Q]; Q] {
        let c = &self.0;
        let mut m = [[0.0; Q]; Q];
        m[0][0] = -1.0;
        for j in 1..Q {
            m[0][j] = c[k("SIGMA_A")];
        }
        for i in 1..Q {
            m[i][0] = c[k(if is_axial(i) { "A_REST" } else { "E_REST" })];
            for j in 1..Q {
                m[i][j] = self.class_value(&entry_name(i, j));
            }
            m[i][i] -= c[k("SIGMA_T")];
        }
        m
    }

    /// Value of scattering class `class` (e.g. `EEH`).
    fn class_value(&self, class: &str) -> f64 {
        let (_, coef, base) = CLASSES
            .iter()
            .find(|(n, _, _)| *n == class)
            .expect("scattering class");
        self.0[k(coef)] + base.map(|b| self.0[k(b)]).unwrap_or(0.0)
    }

    pub fn to_f32(&self) -> [f32; COUNT] {
        self.0.map(|v| v as f32)
    }

    /// The kernel's two-material array ([`K_MIXED`]): `self` then `second - self`, differenced
    /// in f64.
    pub fn mixture(&self, second: &Coefficients) -> Vec<f32> {
        let mut v: Vec<f32> = self.to_f32().to_vec();
        v.extend(second.0.iter().zip(&self.0).map(|(b, a)| (b - a) as f32));
        v
    }
}

/// `#define LB_K_<NAME> <index>` lines.
pub fn index_defines() -> String {
    let mut s = format!("#define LB_NCOEF {COUNT}\n");
    for (i, n) in NAMES.iter().enumerate() {
        let _ = writeln!(s, "#define LB_K_{n} {i}");
    }
    s
}

/// Axes (0..3) along which direction j moves, with signs.
fn comps(j: usize) -> Vec<(usize, i32)> {
    (0..3)
        .filter(|&a| C[j][a] != 0)
        .map(|a| (a, C[j][a]))
        .collect()
}

fn sign_name(s: i32) -> &'static str {
    if s > 0 {
        "p"
    } else {
        "m"
    }
}

/// OpenCL C macro `LB_COLLIDE(T, LOAD, NU, K, EMIT)`: `o = max(0, f + nu Omega f)` from class
/// sums, on values of type `T` (`float`, or `float8` for explicit lanes), where `LOAD(i)`
/// yields `f_i`, `K(c)` coefficient `c` ([`K_UNIFORM`] or [`K_MIXED`]) and `EMIT(i, o_i)`
/// consumes each result. Inputs and outputs are scalars, not private arrays: LLVM's SLP pass packs
/// consecutive private-array stores into short vectors, which stops PoCL from vectorising
/// across work-items.
///
/// `G_<plane>_<axis><sign>`: the two edge densities in `plane` (the pair of axes it spans) with
/// that sign on `axis`; `E_<axis><sign>`: the four edges with that sign on `axis`.
pub fn collide_source() -> String {
    as_macro(
        "LB_COLLIDE(T, LOAD, NU, K, EMIT)",
        &update_body(Update::Collide),
    )
}

/// OpenCL C macro `LB_SCATTER(T, LOAD, NU, K, EMIT)` for the transport sweep (solve/sweep):
/// the same class sums, but `EMIT(0, f_0)` gives f_0's local fixed point (`sigma_a` times the
/// weighted moving sum where `NU > 0`, else f_0 unchanged) and `EMIT(i, s_i)` the scattering
/// source of direction i: everything [`collide_source`] adds to `f_i` except its own term,
/// `s_i = sum_{j != i} nu_j Omega_ij f_j`, with the new f_0. The own terms are taken out of the
/// class sums symbolically, so s_i carries rounding at the scale of the scattered light, not of
/// the beam. No clamp: the sweep clamps `a_i f_i + s_i`.
pub fn scatter_source() -> String {
    as_macro(
        "LB_SCATTER(T, LOAD, NU, K, EMIT)",
        &update_body(Update::Scatter),
    )
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Update {
    Collide,
    Scatter,
}

fn update_body(mode: Update) -> String {
    let ax = ["x", "y", "z"];
    let edges: Vec<usize> = (7..Q).collect();
    let plane_name = |a: usize, b: usize| format!("{}{}", ax[a.min(b)], ax[a.max(b)]);
    let g_name = |a: usize, b: usize, axis: usize, s: i32| {
        format!("G_{}_{}{}", plane_name(a, b), ax[axis], sign_name(s))
    };
    // A select, not fmax(): PoCL leaves fmax as a call, which stops vectorisation.
    let mut s = String::new();
    // Edge inputs enter the scattering sums weighted by their own density, nu RHO, and
    // leave with that loss (lattice/oblique.rs): f_e stands for RHO u_e in the sums below.
    let _ = writeln!(s, "    const T RHO = {};", edge_ratio_source("(NU)"));
    for i in 0..Q {
        if i == 0 || is_axial(i) {
            let _ = writeln!(s, "    const T f{i} = LOAD({i});");
        } else {
            let _ = writeln!(s, "    const T u{i} = LOAD({i});");
            let _ = writeln!(s, "    const T f{i} = u{i} * RHO;");
        }
    }
    let axials: Vec<String> = (1..7).map(|i| format!("f{i}")).collect();
    let _ = writeln!(s, "    const T T_A = {};", axials.join(" + "));
    // Group sums over the 12 (plane, axis, sign) groups.
    let mut groups: Vec<(String, Vec<usize>)> = Vec::new();
    for &j in &edges {
        let c = comps(j);
        for &(axis, sg) in &c {
            let name = g_name(c[0].0, c[1].0, axis, sg);
            match groups.iter_mut().find(|(n, _)| *n == name) {
                Some((_, v)) => v.push(j),
                None => groups.push((name, vec![j])),
            }
        }
    }
    for (name, js) in &groups {
        let _ = writeln!(s, "    const T {name} = f{} + f{};", js[0], js[1]);
    }
    // E_<axis><sign> = sum of the two group sums of that axis and sign (two planes).
    for a in 0..3 {
        for sg in [1, -1] {
            let parts: Vec<&String> = groups
                .iter()
                .filter(|(n, _)| n.ends_with(&format!("_{}{}", ax[a], sign_name(sg))))
                .map(|(n, _)| n)
                .collect();
            let name = format!("E_{}{}", ax[a], sign_name(sg));
            let _ = writeln!(s, "    const T {name} = {} + {};", parts[0], parts[1]);
        }
    }
    // All 12 edges: the 8 with an x component, and the 4 of the yz plane.
    let _ = writeln!(
        s,
        "    const T T_E = E_xp + E_xm + {} + {};",
        g_name(1, 2, 1, 1),
        g_name(1, 2, 1, -1)
    );
    // Each coefficient read once into a local: with K_MIXED every read is a multiply-add.
    for n in NAMES {
        let _ = writeln!(s, "    const T k_{n} = K(LB_K_{n});");
    }
    s.push_str("    const T base_a = k_AA0 * T_A + k_AE0 * T_E;\n");
    s.push_str("    const T base_e = k_EA0 * T_A + k_EE0 * T_E;\n");
    if mode == Update::Scatter {
        s.push_str("    const T f0n = (NU) > 0.0f ? k_SIGMA_A * (T_A + T_E) : f0;\n");
        s.push_str("    EMIT(0, f0n);\n");
    } else {
        s.push_str("    const T keep = 1.0f - (NU) * k_SIGMA_T;\n");
        s.push_str("    EMIT(0, lb_pos(f0 * (1.0f - (NU)) + (NU) * (k_SIGMA_A * (T_A + T_E))));\n");
    }
    let d = |a: &str| format!("k_{a}");
    for i in 1..Q {
        let c = comps(i);
        let opp = OPP[i];
        let acc = if is_axial(i) {
            let (a, sg) = c[0];
            format!(
                "base_a + {} * f{i} + {} * f{opp} + {} * E_{}{} + {} * E_{}{}",
                d("DAA1"),
                d("DAAM1"),
                d("DAES"),
                ax[a],
                sign_name(sg),
                d("DAEMS"),
                ax[a],
                sign_name(-sg)
            )
        } else {
            let ((a, sa), (b, sb)) = (c[0], c[1]);
            let third = 3 - a - b;
            let axial = |axis: usize, s: i32| 1 + 2 * axis + if s > 0 { 0 } else { 1 };
            format!(
                "base_e + {} * f{i} + {} * f{opp} + {} * (f{} + f{}) + {} * (f{} + f{}) + {} * ({} + {}) + {} * ({} + {})",
                d("DEE1"),
                d("DEEM1"),
                d("DEAS"),
                axial(a, sa),
                axial(b, sb),
                d("DEAMS"),
                axial(a, -sa),
                axial(b, -sb),
                d("DEEH"),
                g_name(a, third, a, sa),
                g_name(b, third, b, sb),
                d("DEEMH"),
                g_name(a, third, a, -sa),
                g_name(b, third, b, -sb)
            )
        };
        let rest = if is_axial(i) { "A_REST" } else { "E_REST" };
        if mode == Update::Scatter {
            // f_i's own share of the sums above: the cosine-1 entry of its class.
            let own = if is_axial(i) {
                "(k_AA0 + k_DAA1)"
            } else {
                "(k_EE0 + k_DEE1)"
            };
            let _ = writeln!(
                s,
                "    EMIT({i}, (NU) * ({acc} - {own} * f{i} + k_{rest} * f0n));"
            );
            continue;
        }
        // An edge keeps u_e, less nu RHO sigma_t u_e: f_e keep + (1 - RHO) u_e.
        let own = if is_axial(i) {
            String::new()
        } else {
            format!(" + (1.0f - RHO) * u{i}")
        };
        let _ = writeln!(
            s,
            "    EMIT({i}, lb_pos(f{i} * keep + (NU) * ({acc} + k_{rest} * f0){own}));"
        );
    }
    s
}

/// OpenCL C macro `LB_COLLIDE_DENSE(T, LOAD, NU, K, EMIT)`: the same update with `K(c)` entry
/// `c` of the dense row-major Omega, for a general matrix and as the benchmark's baseline.
pub fn collide_dense_source() -> String {
    let mut s = String::new();
    for i in 0..Q {
        let _ = writeln!(s, "    const T f{i} = LOAD({i});");
    }
    // Column j weighted by its direction's density (lattice/oblique.rs).
    let _ = writeln!(s, "    const T NUE = (NU) * {};", edge_ratio_source("(NU)"));
    let nu_of = |j: usize| if j == 0 || is_axial(j) { "(NU)" } else { "NUE" };
    for i in 0..Q {
        let off: Vec<String> = (0..Q)
            .filter(|&j| j != i)
            .map(|j| format!("{} * K({}) * f{j}", nu_of(j), i * Q + j))
            .collect();
        let _ = writeln!(
            s,
            "    EMIT({i}, lb_pos(f{i} * (1.0f + {} * K({})) + ({})));",
            nu_of(i),
            i * Q + i,
            off.join(" + ")
        );
    }
    as_macro("LB_COLLIDE_DENSE(T, LOAD, NU, K, EMIT)", &s)
}

/// Wraps statement lines into a multi-line `#define` with its own scope.
fn as_macro(head: &str, body: &str) -> String {
    let mut m = format!("#define {head} {{ \\\n");
    for line in body.lines() {
        m.push_str(line);
        m.push_str(" \\\n");
    }
    m.push_str("}\n");
    m
}

/// Coefficient access for one material: `k` is the kernel's coefficient argument.
pub const K_UNIFORM: &str = "#define LB_K_UNIFORM(c) k[c]\n";

/// Coefficient access for a two-material node: `k` holds the first material's coefficients
/// then the second's minus the first's ([`Coefficients::mixture`]); `wood` is the node's share
/// of interactions with the second. Omega is linear in its coefficients, so this is the
/// collision of `(1 - wood) Omega_1 + wood Omega_2`: interactions meet either material in
/// proportion, each scattering with its own phase function.
pub const K_MIXED: &str = "#define LB_K_MIXED(c) (k[c] + wood * k[LB_NCOEF + (c)])\n";

/// Non-negative part, as a component-wise select (fmax() stays a call in PoCL).
pub const POS_DEFINE: &str = "#define lb_pos(v) ((v) > 0.0f ? (v) : 0.0f)\n";

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::omega::{Medium, Transport};

    #[test]
    fn coefficients_rebuild_omega_for_all_variants() {
        for g in [-1.0, -0.6, 0.0, 0.45, 0.999, 1.0] {
            for t in [Transport::Seed, Transport::Absorbing] {
                let o = Omega::new(Medium::new(0.6, 0.3, g).unwrap(), t, 1.0).unwrap();
                let c = Coefficients::from_omega(&o).unwrap();
                let r = c.rebuild();
                for i in 0..Q {
                    for j in 0..Q {
                        assert!((r[i][j] - o.m[i][j]).abs() < 1e-14);
                    }
                }
            }
        }
    }

    #[test]
    fn all_fourteen_scattering_classes_occur() {
        let mut seen: Vec<String> = Vec::new();
        for i in 1..Q {
            for j in 1..Q {
                let n = entry_name(i, j);
                if !seen.contains(&n) {
                    seen.push(n);
                }
            }
        }
        seen.sort();
        let mut want: Vec<String> = CLASSES.iter().map(|c| c.0.to_string()).collect();
        want.sort();
        assert_eq!(seen, want);
    }

    #[test]
    fn a_non_symmetric_matrix_is_refused() {
        let mut o = Omega::new(Medium::new(0.6, 0.3, 0.2).unwrap(), Transport::Seed, 1.0).unwrap();
        o.m[3][8] += 0.01;
        assert!(Coefficients::from_omega(&o).is_err());
    }
}
