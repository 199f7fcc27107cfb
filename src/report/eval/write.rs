//! eval's outputs: eval.csv (a row per configuration and case, every ratio per band and in
//! luminance), instances.csv, eval.svg (error against run time, with the Pareto front) and
//! eval.md, which leads with each light on its own.

use std::fmt::Write;
use std::path::{Path, PathBuf};

use super::metrics::{without_noise, Metrics, Sums};
use super::{Case, EvalPlan, EvalRow, Light, Noise};
use crate::error::Result;
use crate::io::atomic::write_atomic;
use crate::io::svg::{log_plot, Series};

/// The classes of pixels whose ratios eval reports, by column name.
fn classes(m: &Metrics) -> [(&'static str, &Sums); 8] {
    [
        ("indirect", &m.indirect),
        ("leaf", &m.leaf),
        ("bark", &m.bark),
        ("lit", &m.lit),
        ("shaded", &m.shaded),
        ("ground", &m.ground),
        ("ground_near", &m.ground_near),
        ("direct", &m.direct),
    ]
}

/// `name_ratio,name_r,name_g,name_b,name_pixels` for one class.
fn sums_csv(s: &Sums) -> String {
    let b = s.band_ratios();
    format!(
        "{},{},{},{},{}",
        opt4(s.ratio()),
        opt4(b.map(|b| b[0])),
        opt4(b.map(|b| b[1])),
        opt4(b.map(|b| b[2])),
        s.pixels
    )
}

/// "0.876 (0.68 / 0.89 / 0.77)": luminance, then R / G / B.
pub fn bands(s: &Sums) -> String {
    match (s.ratio(), s.band_ratios()) {
        (Some(l), Some(b)) => format!("{l:.3} ({:.2} / {:.2} / {:.2})", b[0], b[1], b[2]),
        _ => "-".into(),
    }
}

fn noise_of<'a>(noise: &'a [Noise], c: &Case) -> Option<&'a Metrics> {
    noise.iter().find(|n| n.case == *c).map(|n| &n.m)
}

/// Error `f` of `m` with the reference noise `nz` (the same error of a second seed) taken out;
/// None without a noise measurement.
fn noise_out(m: &Metrics, nz: Option<&Metrics>, f: fn(&Metrics) -> f64) -> Option<f64> {
    nz.map(|z| without_noise(f(m), f(z)))
}

/// Writes eval.csv, instances.csv, eval.svg and eval.md into `dir`.
pub fn write(
    dir: &Path,
    title: &str,
    rows: &[EvalRow],
    noise: &[Noise],
    p: &EvalPlan,
) -> Result<PathBuf> {
    let mut csv = String::from("config,light,elevation,bake_s,bake_measured,frame_s,bake_mb,split,indirect_rmse,indirect_rmse_8x8,beauty_rmse,beauty_rmse_8x8,indirect_rmse_8x8_noise_out,beauty_rmse_noise_out,beauty_rmse_8x8_noise_out,ratio_below_noise,rmse_8x8_below_noise");
    for (name, _) in classes(&Metrics::default()) {
        let _ = write!(
            csv,
            ",{name}_ratio,{name}_r,{name}_g,{name}_b,{name}_pixels"
        );
    }
    csv.push('\n');
    let mut inst = String::from("config,light,elevation,instance,indirect_ratio,r,g,b,pixels\n");
    let line = |csv: &mut String, head: String, m: &Metrics, nz: Option<&Metrics>| {
        let out = |f: fn(&Metrics) -> f64| opt4(noise_out(m, nz, f));
        let _ = write!(
            csv,
            "{head},{:.4},{:.4},{:.4},{:.4},{},{},{}",
            m.indirect_rmse,
            m.indirect_rmse_8x8,
            m.beauty_rmse,
            m.beauty_rmse_8x8,
            out(|z| z.indirect_rmse_8x8),
            out(|z| z.beauty_rmse),
            out(|z| z.beauty_rmse_8x8),
        );
        let below_ratio =
            nz.map(|n| (m.indirect_ratio() - 1.0).abs() <= (n.indirect_ratio() - 1.0).abs());
        let below_rmse = nz.map(|n| m.indirect_rmse_8x8 <= n.indirect_rmse_8x8);
        let opt = |b: Option<bool>| b.map(|b| b.to_string()).unwrap_or_default();
        let _ = write!(csv, ",{},{}", opt(below_ratio), opt(below_rmse));
        for (_, s) in classes(m) {
            let _ = write!(csv, ",{}", sums_csv(s));
        }
        csv.push('\n');
    };
    for r in rows {
        let head = format!(
            "{},{},{},{:.3},{},{:.4},{:.2},{}",
            r.config,
            r.case.light.label(),
            r.case.elevation,
            r.bake_s,
            r.bake_measured,
            r.frame_s,
            r.bake_mb,
            r.split
        );
        line(&mut csv, head, &r.m, noise_of(noise, &r.case));
        for (k, s) in &r.m.per_instance {
            let _ = writeln!(
                inst,
                "{},{},{},{k},{}",
                r.config,
                r.case.light.label(),
                r.case.elevation,
                sums_csv(s)
            );
        }
    }
    for n in noise {
        let head = format!(
            "reference noise (seed 2 vs 1),{},{},0,false,0,0,false",
            n.case.light.label(),
            n.case.elevation
        );
        line(&mut csv, head, &n.m, None);
    }
    let csv_path = dir.join("eval.csv");
    write_atomic(&csv_path, csv.as_bytes())?;
    write_atomic(&dir.join("instances.csv"), inst.as_bytes())?;
    let pts = cost_and_error(rows);
    let front = pareto(&pts);
    write_svg(dir, title, &pts, &front)?;
    let md = markdown(title, rows, noise, p, &pts, &front);
    write_atomic(&dir.join("eval.md"), md.as_bytes())?;
    Ok(csv_path)
}

fn write_svg(dir: &Path, title: &str, pts: &[(String, f64, f64)], front: &[String]) -> Result<()> {
    let mut on: Vec<(f64, f64)> = pts
        .iter()
        .filter(|p| front.contains(&p.0))
        .map(|p| (p.1, p.2))
        .collect();
    on.sort_by(|a, b| a.0.total_cmp(&b.0));
    let svg = log_plot(
        title,
        "seconds: bake + one frame (mean over cases)",
        "indirect RMSE on 8 x 8 blocks / mean",
        &[
            Series {
                label: "configurations",
                colour: "#2471a3",
                points: pts.iter().map(|p| (p.1, p.2)).collect(),
                dots: true,
            },
            Series {
                label: "Pareto front",
                colour: "#c0392b",
                points: on,
                dots: false,
            },
        ],
    );
    write_atomic(&dir.join("eval.svg"), svg.as_bytes())
}

fn markdown(
    title: &str,
    rows: &[EvalRow],
    noise: &[Noise],
    p: &EvalPlan,
    pts: &[(String, f64, f64)],
    front: &[String],
) -> String {
    let mut md = format!(
        "# {title}\n\nReference: {} paths per pixel, at most {} bounces, {} x {}. Ratios are render over reference, in luminance with R / G / B in brackets, on pixels where both see the same plant (the ground: the same ground). RMSEs are relative to the reference's mean; \"noise out\" takes the reference's own noise (a second seed) out in quadrature.\n",
        p.spp, p.max_depth, p.width, p.height
    );
    let Some(first) = rows.first().map(|r| r.config.clone()) else {
        return md;
    };
    let _ = write!(
        md,
        "\n## Each light on its own ({first})\n\n| light | indirect ratio | 8 x 8 blocks (noise out) | sunlit / shaded | leaf / bark | ground near plants | ground, whole frame | beauty RMSE per pixel (noise out) |\n|---|---|---|---|---|---|---|---|\n"
    );
    for r in rows.iter().filter(|r| r.config == first) {
        let nz = noise_of(noise, &r.case);
        let out = |f: fn(&Metrics) -> f64| match noise_out(&r.m, nz, f) {
            Some(o) => format!("{:.3} ({o:.3})", f(&r.m)),
            None => format!("{:.3}", f(&r.m)),
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} / {} | {} / {} | {} | {} | {} |",
            light_name(&r.case),
            bands(&r.m.indirect),
            out(|z| z.indirect_rmse_8x8),
            opt3(r.m.lit.ratio()),
            opt3(r.m.shaded.ratio()),
            opt3(r.m.leaf.ratio()),
            opt3(r.m.bark.ratio()),
            bands(&r.m.ground_near),
            bands(&r.m.ground),
            out(|z| z.beauty_rmse),
        );
    }
    let part = format!("{first} (ground part)");
    let alone = format!("{first} (no ground)");
    if rows.iter().any(|r| r.config == part) {
        md += "\n## The ground's part and the plant alone\n\nThe ground's part is the scene with the ground minus the scene without it, in render and reference alike; the plant alone is the scene without the ground in both. Under the sky the ground's part is negative where the ground hides more of the lower sky than it reflects back; its ratio is still render over reference.\n\n| light | the ground's part: indirect ratio | the plant alone: indirect ratio | the ground's share of the reference's indirect light (R / G / B) |\n|---|---|---|---|\n";
        for r in rows.iter().filter(|r| r.config == part) {
            let a = rows.iter().find(|a| a.config == alone && a.case == r.case);
            let w = rows.iter().find(|w| w.config == first && w.case == r.case);
            let share = match w.map(|w| w.m.indirect.reference) {
                Some(t) => {
                    let g = r.m.indirect.reference;
                    format!(
                        "{:.2} / {:.2} / {:.2}",
                        g[0] / t[0].max(1e-30),
                        g[1] / t[1].max(1e-30),
                        g[2] / t[2].max(1e-30)
                    )
                }
                None => "-".into(),
            };
            let _ = writeln!(
                md,
                "| {} | {} | {} | {share} |",
                light_name(&r.case),
                bands(&r.m.indirect),
                a.map(|a| bands(&a.m.indirect))
                    .unwrap_or_else(|| "-".into()),
            );
        }
    }
    md += "\n## Configurations\n\nPer configuration and light, means over the light's elevations; the indirect ratio per elevation.\n\n| config | light | bake s | frame s | indirect ratio per elevation | R / G / B | lit / shaded | indirect RMSE 8x8 | beauty RMSE (noise out) | beauty RMSE 8x8 (noise out) | Pareto |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (name, _, _) in pts {
        for light in Light::ALL {
            let mine: Vec<&EvalRow> = rows
                .iter()
                .filter(|r| &r.config == name && r.case.light == light)
                .collect();
            if mine.is_empty() {
                continue;
            }
            let k = mine.len() as f64;
            let avg = |f: &dyn Fn(&EvalRow) -> f64| mine.iter().map(|r| f(r)).sum::<f64>() / k;
            let per_el: Vec<String> = mine
                .iter()
                .map(|r| format!("{:.3}", r.m.indirect_ratio()))
                .collect();
            let band = |c: usize| avg(&|r| r.m.indirect.band_ratios().map_or(0.0, |b| b[c]));
            let out = |f: fn(&Metrics) -> f64| {
                avg(&|r| noise_out(&r.m, noise_of(noise, &r.case), f).unwrap_or(f(&r.m)))
            };
            let _ = writeln!(
                md,
                "| {name} | {} | {:.1} | {:.3} | {} | {:.2} / {:.2} / {:.2} | {} / {} | {:.3} | {:.3} | {:.3} | {} |",
                light.label(),
                avg(&|r| r.bake_s),
                avg(&|r| r.frame_s),
                per_el.join(" / "),
                band(0),
                band(1),
                band(2),
                opt3(mean_of(&mine, |r| r.m.lit.ratio())),
                opt3(mean_of(&mine, |r| r.m.shaded.ratio())),
                avg(&|r| r.m.indirect_rmse_8x8),
                out(|m| m.beauty_rmse),
                out(|m| m.beauty_rmse_8x8),
                if front.contains(name) { "yes" } else { "" }
            );
        }
    }
    md += "\n| reference noise (seed 2 vs seed 1) | indirect ratio | indirect RMSE 8x8 | beauty RMSE | beauty RMSE 8x8 |\n|---|---|---|---|---|\n";
    for n in noise {
        let _ = writeln!(
            md,
            "| {} | {:.3} | {:.3} | {:.3} | {:.3} |",
            light_name(&n.case),
            n.m.indirect_ratio(),
            n.m.indirect_rmse_8x8,
            n.m.beauty_rmse,
            n.m.beauty_rmse_8x8
        );
    }
    md += "\nErrors at or below the reference noise are flagged in eval.csv (`*_below_noise`): they cannot be told from zero at this sample count.\n";
    md
}

/// "sun only, elevation 20", "sky only", "sun + sky, elevation 50".
fn light_name(c: &Case) -> String {
    match c.light {
        Light::Sun => format!("sun only, elevation {}", c.elevation),
        Light::Sky => "sky only".into(),
        Light::Mixed => format!("sun + sky, elevation {}", c.elevation),
    }
}

/// Per configuration (splits left out): mean over its rows of (bake + frame seconds, 8 x 8
/// indirect error), in grid order.
fn cost_and_error(rows: &[EvalRow]) -> Vec<(String, f64, f64)> {
    let mut out: Vec<(String, f64, f64, usize)> = Vec::new();
    for r in rows.iter().filter(|r| !r.split) {
        let i = match out.iter().position(|o| o.0 == r.config) {
            Some(i) => i,
            None => {
                out.push((r.config.clone(), 0.0, 0.0, 0));
                out.len() - 1
            }
        };
        let o = &mut out[i];
        (o.1, o.2, o.3) = (
            o.1 + r.bake_s + r.frame_s,
            o.2 + r.m.indirect_rmse_8x8,
            o.3 + 1,
        );
    }
    out.into_iter()
        .map(|(name, cost, err, k)| (name, cost / k as f64, err / k as f64))
        .collect()
}

/// The configurations no other beats in both run time and error.
pub fn pareto(points: &[(String, f64, f64)]) -> Vec<String> {
    points
        .iter()
        .filter(|a| {
            !points
                .iter()
                .any(|b| b.1 <= a.1 && b.2 <= a.2 && (b.1 < a.1 || b.2 < a.2))
        })
        .map(|a| a.0.clone())
        .collect()
}

/// Mean of the rows' values that exist.
fn mean_of(rows: &[&EvalRow], f: fn(&EvalRow) -> Option<f64>) -> Option<f64> {
    let v: Vec<f64> = rows.iter().filter_map(|r| f(r)).collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

fn opt4(v: Option<f64>) -> String {
    v.map(|v| format!("{v:.4}")).unwrap_or_default()
}

/// A ratio to three decimals, "-" where there is none.
pub fn opt3(v: Option<f64>) -> String {
    v.map(|v| format!("{v:.3}")).unwrap_or_else(|| "-".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pareto_keeps_only_the_undominated() {
        let p = |n: &str, c: f64, e: f64| (n.to_string(), c, e);
        let pts = [
            p("a", 1.0, 0.5),
            p("b", 2.0, 0.2),
            p("c", 3.0, 0.3),
            p("d", 0.5, 0.9),
        ];
        assert_eq!(pareto(&pts), ["a", "b", "d"]);
    }

    #[test]
    fn bands_read_luminance_then_red_green_blue() {
        let s = Sums {
            render: [1.0, 2.0, 3.0],
            reference: [2.0, 2.0, 2.0],
            pixels: 4,
        };
        assert!(bands(&s).ends_with("(0.50 / 1.00 / 1.50)"), "{}", bands(&s));
        assert_eq!(bands(&Sums::default()), "-");
    }
}
