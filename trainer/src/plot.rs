//! PNG plots without fonts (plotters' bitmap backend): top views of ball paths
//! and training curves. Axes are drawn as a grid whose spacing the caller
//! reports in text (the command prints it next to the file name).

use plotters::prelude::*;
use std::path::Path;

/// A plot that could not be written.
#[derive(Debug, thiserror::Error)]
#[error("plot {path}: {reason}")]
pub struct PlotError {
    /// File.
    pub path: String,
    /// Cause.
    pub reason: String,
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(240, 130, 0),
    RGBColor(30, 110, 220),
    RGBColor(40, 160, 60),
    RGBColor(200, 40, 40),
    RGBColor(130, 60, 180),
    RGBColor(90, 90, 90),
];

/// Top view of ball paths (`[t, x, y, z]` samples), x to the right, y up, equal
/// scales, a grid every `grid_m` metres, the origin (the robot) as a blue dot,
/// each path's end as a dot. Colours cycle through a fixed palette.
pub fn top_view(paths: &[Vec<[f64; 4]>], grid_m: f64, png: &Path) -> Result<(), PlotError> {
    let colors: Vec<usize> = (0..paths.len()).collect();
    top_view_colored(paths, &colors, grid_m, png)
}

/// [`top_view`] with path `i` drawn in palette colour `colors[i]` (e.g. 0 for
/// one group, 1 for another).
pub fn top_view_colored(
    paths: &[Vec<[f64; 4]>],
    colors: &[usize],
    grid_m: f64,
    png: &Path,
) -> Result<(), PlotError> {
    let err = |e: String| PlotError {
        path: png.display().to_string(),
        reason: e,
    };
    let (w, h) = (900i32, 560i32);
    let root = BitMapBackend::new(png, (w as u32, h as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let (mut x0, mut x1, mut y0, mut y1) = (0.0f64, 1.0f64, -0.5f64, 0.5f64);
    for p in paths.iter().flatten() {
        if p[1].is_finite() && p[2].is_finite() {
            x0 = x0.min(p[1]);
            x1 = x1.max(p[1]);
            y0 = y0.min(p[2]);
            y1 = y1.max(p[2]);
        }
    }
    let span = ((x1 - x0) / (w - 80) as f64).max((y1 - y0) / (h - 80) as f64) * 1.1;
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let px = |x: f64, y: f64| {
        (
            (w as f64 / 2.0 + (x - cx) / span) as i32,
            (h as f64 / 2.0 - (y - cy) / span) as i32,
        )
    };
    let grey = RGBColor(225, 225, 225);
    let step = grid_m.max(1e-3);
    let lines = |from: f64, to: f64| {
        let mut v = Vec::new();
        let mut g = (from / step).floor() * step - step;
        while g <= to + step && v.len() < 500 {
            v.push(g);
            g += step;
        }
        v
    };
    for g in lines(x0, x1) {
        root.draw(&PathElement::new(
            vec![px(g, y0 - 10.0), px(g, y1 + 10.0)],
            grey,
        ))
        .map_err(|e| err(e.to_string()))?;
    }
    for g in lines(y0, y1) {
        root.draw(&PathElement::new(
            vec![px(x0 - 10.0, g), px(x1 + 10.0, g)],
            grey,
        ))
        .map_err(|e| err(e.to_string()))?;
    }
    root.draw(&Circle::new(px(0.0, 0.0), 6, BLUE.filled()))
        .map_err(|e| err(e.to_string()))?;
    for (i, path) in paths.iter().enumerate() {
        let c = PALETTE[colors.get(i).copied().unwrap_or(i) % PALETTE.len()];
        let pts: Vec<(i32, i32)> = path
            .iter()
            .filter(|p| p[1].is_finite() && p[2].is_finite())
            .map(|p| px(p[1], p[2]))
            .collect();
        if let Some(end) = pts.last().copied() {
            root.draw(&PathElement::new(pts, c.stroke_width(2)))
                .map_err(|e| err(e.to_string()))?;
            root.draw(&Circle::new(end, 5, c.filled()))
                .map_err(|e| err(e.to_string()))?;
        }
    }
    root.present().map_err(|e| err(e.to_string()))
}

/// Curves `(x, y)` each scaled to its own range (min at the bottom, max at the
/// top), on a 10 × 10 grid: for the shape of a training log.
pub fn curves(series: &[Vec<(f64, f64)>], png: &Path) -> Result<(), PlotError> {
    lines(series, Style::PerSeries, &[], png)
}

/// Curves on one shared x and y range (so they compare), each in its palette
/// colour, with points drawn as dots, and horizontal reference lines at the
/// values in `marks` (dashed grey). Grid: 10 × 10 over the range.
pub fn shared_curves(
    series: &[Vec<(f64, f64)>],
    marks: &[f64],
    png: &Path,
) -> Result<(), PlotError> {
    lines(series, Style::Shared, marks, png)
}

/// How [`lines`] draws its series.
#[derive(Clone, Copy, PartialEq)]
enum Style {
    /// Each series on its own range, a line.
    PerSeries,
    /// One shared range, a line with a dot at each point.
    Shared,
    /// One shared range, dots only.
    Dots,
}

fn lines(
    series: &[Vec<(f64, f64)>],
    style: Style,
    marks: &[f64],
    png: &Path,
) -> Result<(), PlotError> {
    let shared = style != Style::PerSeries;
    let err = |e: String| PlotError {
        path: png.display().to_string(),
        reason: e,
    };
    let (w, h, m) = (900i32, 500i32, 30i32);
    let root = grid_canvas(png, w, h, m)?;
    let finite = |s: &Vec<(f64, f64)>| -> Vec<(f64, f64)> {
        s.iter()
            .copied()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect()
    };
    let range = |pts: &[(f64, f64)]| {
        pts.iter().fold(
            (
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            ),
            |a, p| (a.0.min(p.0), a.1.max(p.0), a.2.min(p.1), a.3.max(p.1)),
        )
    };
    let all: Vec<(f64, f64)> = series
        .iter()
        .flat_map(finite)
        .chain(marks.iter().map(|&m| (f64::NAN, m)))
        .collect();
    let xs: Vec<(f64, f64)> = all.iter().copied().filter(|p| p.0.is_finite()).collect();
    let (gx0, gx1, _, _) = range(&xs);
    let (_, _, gy0, gy1) = range(&all);
    if shared && gy1.is_finite() {
        for &mk in marks {
            let y = h - m - ((mk - gy0) * (h - 2 * m) as f64 / (gy1 - gy0).max(1e-12)) as i32;
            let mut x = m;
            while x < w - m {
                root.draw(&PathElement::new(
                    vec![(x, y), ((x + 8).min(w - m), y)],
                    RGBColor(120, 120, 120),
                ))
                .map_err(|e| err(e.to_string()))?;
                x += 16;
            }
        }
    }
    for (i, s) in series.iter().enumerate() {
        let pts = finite(s);
        if pts.is_empty() || (!shared && pts.len() < 2) {
            continue;
        }
        let (xa, xb, ya, yb) = if shared {
            (gx0, gx1, gy0, gy1)
        } else {
            range(&pts)
        };
        let sx = (w - 2 * m) as f64 / (xb - xa).max(1e-12);
        let sy = (h - 2 * m) as f64 / (yb - ya).max(1e-12);
        let px: Vec<(i32, i32)> = pts
            .iter()
            .map(|p| {
                (
                    m + ((p.0 - xa) * sx) as i32,
                    h - m - ((p.1 - ya) * sy) as i32,
                )
            })
            .collect();
        let c = PALETTE[i % PALETTE.len()];
        if shared {
            let radius = if style == Style::Dots { 6 } else { 4 };
            for &p in &px {
                root.draw(&Circle::new(p, radius, c.filled()))
                    .map_err(|e| err(e.to_string()))?;
            }
        }
        if style != Style::Dots {
            root.draw(&PathElement::new(px, c.stroke_width(2)))
                .map_err(|e| err(e.to_string()))?;
        }
    }
    root.present().map_err(|e| err(e.to_string()))
}

/// A white `w × h` canvas with a 10 × 10 grey grid inside margin `m`.
fn grid_canvas(
    png: &Path,
    w: i32,
    h: i32,
    m: i32,
) -> Result<DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>, PlotError> {
    let err = |e: String| PlotError {
        path: png.display().to_string(),
        reason: e,
    };
    let root = BitMapBackend::new(png, (w as u32, h as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let grey = RGBColor(225, 225, 225);
    for k in 0..=10 {
        let x = m + (w - 2 * m) * k / 10;
        let y = m + (h - 2 * m) * k / 10;
        root.draw(&PathElement::new(vec![(x, m), (x, h - m)], grey))
            .map_err(|e| err(e.to_string()))?;
        root.draw(&PathElement::new(vec![(m, y), (w - m, y)], grey))
            .map_err(|e| err(e.to_string()))?;
    }
    Ok(root)
}

/// Points `(x, y, colour)` on shared axes (10 × 10 grid over their range), for
/// scatter diagrams such as accepted (colour 2) vs rejected (colour 3) candidates.
pub fn scatter(points: &[(f64, f64, usize)], png: &Path) -> Result<(), PlotError> {
    let mut by_colour = vec![Vec::new(); PALETTE.len()];
    for p in points {
        by_colour[p.2 % PALETTE.len()].push((p.0, p.1));
    }
    lines(&by_colour, Style::Dots, &[], png)
}

/// Overlaid histograms (outlines) of each group of values over one shared range
/// split into `bins`, heights as fractions of each group (so groups of different
/// sizes compare); group `i` in palette colour `i`.
pub fn histograms(groups: &[Vec<f64>], bins: usize, png: &Path) -> Result<(), PlotError> {
    let bins = bins.max(1);
    let vals: Vec<f64> = groups
        .iter()
        .flatten()
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    let (lo, hi) = vals
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| {
            (a.0.min(*v), a.1.max(*v))
        });
    let (lo, hi) = if lo.is_finite() {
        (lo, hi.max(lo + 1e-9))
    } else {
        (0.0, 1.0)
    };
    let width = (hi - lo) / bins as f64;
    let series: Vec<Vec<(f64, f64)>> = groups
        .iter()
        .map(|g| {
            let mut counts = vec![0usize; bins];
            for v in g.iter().filter(|v| v.is_finite()) {
                counts[(((v - lo) / width) as usize).min(bins - 1)] += 1;
            }
            let n = g.len().max(1) as f64;
            let mut steps = vec![(lo, 0.0)];
            for (b, &c) in counts.iter().enumerate() {
                let (x0, x1) = (lo + b as f64 * width, lo + (b + 1) as f64 * width);
                steps.push((x0, c as f64 / n));
                steps.push((x1, c as f64 / n));
            }
            steps.push((hi, 0.0));
            steps
        })
        .collect();
    lines(&series, Style::Shared, &[0.0], png)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plots_are_pngs() {
        let dir = std::env::temp_dir().join(format!("bk-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let a: Vec<[f64; 4]> = (0..50)
            .map(|i| [0.0, i as f64 * 0.4, (i as f64 * 0.1).sin(), 0.1])
            .collect();
        top_view(&[a.clone(), a], 1.0, &dir.join("t.png")).unwrap();
        curves(
            &[(0..20).map(|i| (i as f64, (i * i) as f64)).collect()],
            &dir.join("c.png"),
        )
        .unwrap();
        shared_curves(&[vec![(0.0, 1.0), (1.0, 2.0)]], &[1.5], &dir.join("s.png")).unwrap();
        scatter(&[(0.1, 1.0, 2), (0.3, 0.5, 3)], &dir.join("d.png")).unwrap();
        histograms(
            &[vec![0.1, 0.2, 0.2, 0.9], vec![0.5]],
            10,
            &dir.join("h.png"),
        )
        .unwrap();
        top_view_colored(
            &[vec![[0.0, 0.0, 0.0, 0.1], [0.1, 5.0, 0.4, 0.1]]],
            &[1],
            1.0,
            &dir.join("v.png"),
        )
        .unwrap();
        for f in ["t.png", "c.png", "s.png", "d.png", "h.png", "v.png"] {
            let b = std::fs::read(dir.join(f)).unwrap();
            assert_eq!(&b[1..4], b"PNG");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
