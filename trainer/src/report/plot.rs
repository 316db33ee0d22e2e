//! Figures a reader can read: a title, labelled axes with tick values, a
//! legend, and a caption line with the conditions the figure was made under.
//! Text is drawn in the embedded DejaVu Sans (`trainer/fonts/`, plotters'
//! `ab_glyph` renderer: no system fonts), so a figure looks the same on every
//! machine. A figure is written as PNG, or as SVG when its file name ends in
//! `.svg` ([`Format`]).
//!
//! One [`Figure`] is one chart: series (lines, dots, steps) on shared axes and
//! horizontal reference lines ([`Figure::mark`]); [`Figure::equal_aspect`] for
//! top views (metres on both axes). [`write_panels`] stacks charts that share
//! a title (a training log's reward, right-foot and fall rates, each on its own
//! axis).

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// A plot that could not be written.
#[derive(Debug, thiserror::Error)]
#[error("plot {path}: {reason}")]
pub struct PlotError {
    /// File.
    pub path: String,
    /// Cause.
    pub reason: String,
}

/// The embedded font (DejaVu Sans, Bitstream Vera licence: `trainer/fonts/LICENSE`).
const FONT: &[u8] = include_bytes!("../../fonts/DejaVuSans.ttf");
/// The family name the figures' text asks for.
const FAMILY: &str = "sans-serif";

/// The palette colours cycle through (orange, blue, green, red, purple, grey,
/// teal, brown): eight, so a figure of the prior and the paper's six methods
/// never repeats a colour.
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(240, 130, 0),
    RGBColor(30, 110, 220),
    RGBColor(40, 160, 60),
    RGBColor(200, 40, 40),
    RGBColor(130, 60, 180),
    RGBColor(90, 90, 90),
    RGBColor(0, 150, 160),
    RGBColor(140, 85, 30),
];

/// The image format of a figure file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Bitmap (PNG).
    Png,
    /// Vector (SVG).
    Svg,
}

impl Format {
    /// `png` or `svg` (a `--format` value).
    pub fn parse(s: &str) -> Option<Format> {
        match s {
            "png" => Some(Format::Png),
            "svg" => Some(Format::Svg),
            _ => None,
        }
    }

    /// The file extension.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Svg => "svg",
        }
    }

    /// The format a file name asks for: SVG for `.svg`, PNG otherwise.
    pub fn of(path: &Path) -> Format {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("svg") => Format::Svg,
            _ => Format::Png,
        }
    }
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// A line through the points.
    Line,
    /// A line with a dot at each point.
    LineDots,
    /// Dots only.
    Dots,
    /// A large dot (e.g. the robot's position in a top view).
    Marker,
}

/// `path` as a caption names it: relative paths as given, an absolute one
/// relative to the current folder when inside it, else by its file name (a
/// figure does not carry the folders of the machine it was drawn on).
pub fn shown(path: &Path) -> String {
    if path.is_relative() {
        return path.display().to_string();
    }
    std::env::current_dir()
        .ok()
        .and_then(|cwd| path.strip_prefix(cwd).ok().map(|r| r.display().to_string()))
        .or_else(|| path.file_name().map(|n| n.to_string_lossy().into_owned()))
        .unwrap_or_else(|| path.display().to_string())
}

/// The most dots an SVG figure draws ([`Figure::write`]): each is one element,
/// and a browser takes seconds to open a file of a hundred thousand.
pub const MAX_SVG_DOTS: usize = 5_000;

/// One series of a chart.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text; empty: no legend entry (e.g. the 2nd to 20th path of a group).
    pub name: String,
    /// Points `(x, y)`; non-finite ones are left out.
    pub points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub style: Style,
    /// Palette index ([`PALETTE`], cycling).
    pub colour: usize,
}

impl Series {
    /// A series of `points` named `name`, drawn in `style` and palette colour `colour`.
    pub fn new(
        name: impl Into<String>,
        points: Vec<(f64, f64)>,
        style: Style,
        colour: usize,
    ) -> Series {
        Series {
            name: name.into(),
            points,
            style,
            colour,
        }
    }
}

/// A horizontal reference line (dashed grey), named in the legend.
#[derive(Clone, Debug, PartialEq)]
pub struct Mark {
    /// Its value on the y axis.
    pub y: f64,
    /// Legend text (empty: none).
    pub name: String,
}

/// One chart: title, axis labels (with units), caption, series, marks.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// Title, above the chart.
    pub title: String,
    /// The x axis's label, with its unit.
    pub x_label: String,
    /// The y axis's label, with its unit.
    pub y_label: String,
    /// The conditions it was made under (policy, seed, contexts), below the chart.
    pub caption: String,
    /// The series, drawn in order (the legend lists the named ones).
    pub series: Vec<Series>,
    /// Horizontal reference lines.
    pub marks: Vec<Mark>,
    /// Equal scales on both axes (top views).
    pub equal_aspect: bool,
    /// Image size in pixels.
    pub size: (u32, u32),
}

impl Figure {
    /// An empty 900 × 560 chart.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Figure {
        Figure {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            caption: String::new(),
            series: Vec::new(),
            marks: Vec::new(),
            equal_aspect: false,
            size: (900, 560),
        }
    }

    /// With this caption (one line, or several separated by `\n`).
    pub fn caption(mut self, caption: impl Into<String>) -> Figure {
        self.caption = caption.into();
        self
    }

    /// With one more series.
    pub fn with(mut self, series: Series) -> Figure {
        self.series.push(series);
        self
    }

    /// With a horizontal reference line at `y`.
    pub fn mark(mut self, y: f64, name: impl Into<String>) -> Figure {
        self.marks.push(Mark {
            y,
            name: name.into(),
        });
        self
    }

    /// With equal scales on both axes.
    pub fn equal_aspect(mut self) -> Figure {
        self.equal_aspect = true;
        self
    }

    /// Writes the figure to `path` (SVG for `.svg`, else PNG). An SVG keeps one
    /// element per dot, so a scatter of more than [`MAX_SVG_DOTS`] dots is
    /// drawn thinned in SVG ([`Figure::thinned`], said in its caption); a PNG
    /// draws every dot.
    pub fn write(&self, path: &Path) -> Result<(), PlotError> {
        let thinned;
        let fig = if Format::of(path) == Format::Svg {
            thinned = self.thinned(MAX_SVG_DOTS);
            &thinned
        } else {
            self
        };
        let (w, h) = fig.size;
        render(path, (w, h), |root| {
            let area = titled(&root, &fig.title, &fig.caption)?;
            chart(&area, fig)
        })
    }

    /// This figure with at most about `max` dots: when its dot series
    /// ([`Style::Dots`]) hold more, every k-th point of each is kept (k the
    /// smallest that fits; a series keeps its first point) and a caption line
    /// says so. Lines and markers are kept whole.
    pub fn thinned(&self, max: usize) -> Figure {
        let dots: usize = self
            .series
            .iter()
            .filter(|s| s.style == Style::Dots)
            .map(|s| s.points.len())
            .sum();
        if dots <= max || max == 0 {
            return self.clone();
        }
        let k = dots.div_ceil(max);
        let mut out = self.clone();
        for s in out.series.iter_mut().filter(|s| s.style == Style::Dots) {
            s.points = s.points.iter().copied().step_by(k).collect();
        }
        let note = format!("(SVG: one dot in {k} of {dots} drawn; the PNG draws all)");
        out.caption = if out.caption.is_empty() {
            note
        } else {
            format!("{}\n{note}", out.caption)
        };
        out
    }
}

/// Charts stacked top to bottom under one title and caption (each panel's own
/// title is drawn small, above it), `panel_height` pixels each.
pub fn write_panels(
    title: &str,
    caption: &str,
    panels: &[Figure],
    width: u32,
    panel_height: u32,
    path: &Path,
) -> Result<(), PlotError> {
    let h = 70 + panel_height * panels.len().max(1) as u32;
    render(path, (width, h), |root| {
        let area = titled(&root, title, caption)?;
        let parts = area.split_evenly((panels.len().max(1), 1));
        for (p, fig) in parts.iter().zip(panels) {
            let inner = p
                .titled(&fig.title, (FAMILY, 16).into_font())
                .map_err(|e| e.to_string())?;
            chart(&inner, fig)?;
        }
        Ok(())
    })
}

/// Registers the embedded font once.
fn font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is compiled in and parses (tested): nothing to report.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

/// Opens `path` in its format, runs `draw` on the whole canvas, writes it.
fn render(
    path: &Path,
    size: (u32, u32),
    draw: impl Fn(DrawingArea<DynBackend<'_>, Shift>) -> Result<(), String>,
) -> Result<(), PlotError> {
    font();
    let err = |reason: String| PlotError {
        path: path.display().to_string(),
        reason,
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty())
        && !dir.is_dir()
    {
        return Err(err(format!("folder {} does not exist", dir.display())));
    }
    let backend = match Format::of(path) {
        Format::Png => DynBackend::Png(BitMapBackend::new(path, size)),
        Format::Svg => DynBackend::Svg(SVGBackend::new(path, size)),
    };
    let root = backend.into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    draw(root.clone()).map_err(err)?;
    root.present().map_err(|e| err(e.to_string()))
}

/// The title above and the caption below; returns the area between.
fn titled<'a>(
    root: &DrawingArea<DynBackend<'a>, Shift>,
    title: &str,
    caption: &str,
) -> Result<DrawingArea<DynBackend<'a>, Shift>, String> {
    let area = root
        .titled(title, (FAMILY, 22).into_font())
        .map_err(|e| e.to_string())?;
    let (w, h) = area.dim_in_pixel();
    let style = (FAMILY, 13).into_font().color(&RGBColor(70, 70, 70));
    // `\n` separates lines; a line wider than the figure is wrapped at spaces
    // (12 pixels of margin each side) rather than cut off at its right edge.
    let measure = |text: &str| {
        area.estimate_text_size(text, &style)
            .map_or(u32::MAX, |(tw, _)| tw)
    };
    let lines = wrap(caption, w.saturating_sub(24), measure);
    // One 16-pixel band per caption line.
    let (main, bottom) = area.split_vertically(h as i32 - 10 - 16 * lines.len().max(1) as i32);
    for (i, line) in lines.iter().enumerate() {
        bottom
            .draw_text(line, &style, (12, 4 + 16 * i as i32))
            .map_err(|e| e.to_string())?;
    }
    Ok(main)
}

/// `text`'s lines (split at `\n`), each wrapped greedily at spaces so that
/// `width(line) <= max`; a single word wider than `max` keeps a line of its own.
fn wrap(text: &str, max: u32, width: impl Fn(&str) -> u32) -> Vec<String> {
    let mut out = Vec::new();
    for line in text.lines() {
        let mut current = String::new();
        for word in line.split(' ') {
            let joined = if current.is_empty() {
                word.to_string()
            } else {
                format!("{current} {word}")
            };
            if current.is_empty() || width(&joined) <= max {
                current = joined;
            } else {
                out.push(std::mem::replace(&mut current, word.to_string()));
            }
        }
        out.push(current);
    }
    out
}

/// The x and y ranges of a figure's finite points and marks, padded.
fn ranges(fig: &Figure, plot_px: (f64, f64)) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (x, y) in fig.series.iter().flat_map(|s| s.points.iter()) {
        if x.is_finite() && y.is_finite() {
            (x0, x1, y0, y1) = (x0.min(*x), x1.max(*x), y0.min(*y), y1.max(*y));
        }
    }
    for m in fig.marks.iter().filter(|m| m.y.is_finite()) {
        (y0, y1) = (y0.min(m.y), y1.max(m.y));
    }
    if !x0.is_finite() {
        (x0, x1) = (0.0, 1.0);
    }
    if !y0.is_finite() {
        (y0, y1) = (0.0, 1.0);
    }
    let pad = |a: f64, b: f64| {
        let d = if b - a > 1e-12 {
            (b - a) * 0.05
        } else {
            a.abs().max(1.0) * 0.05
        };
        (a - d, b + d)
    };
    let ((x0, x1), (y0, y1)) = (pad(x0, x1), pad(y0, y1));
    if !fig.equal_aspect {
        return ((x0, x1), (y0, y1));
    }
    // metres per pixel the same on both axes: widen the tighter one
    let s = ((x1 - x0) / plot_px.0).max((y1 - y0) / plot_px.1);
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let (hx, hy) = (s * plot_px.0 / 2.0, s * plot_px.1 / 2.0);
    ((cx - hx, cx + hx), (cy - hy, cy + hy))
}

/// Draws one chart (mesh with tick labels and axis labels, series, marks,
/// legend) into `area`.
fn chart(area: &DrawingArea<DynBackend<'_>, Shift>, fig: &Figure) -> Result<(), String> {
    let (w, h) = area.dim_in_pixel();
    let (xl, yl, margin) = (48u32, 78u32, 14u32);
    let plot_px = (
        (w.saturating_sub(yl + 2 * margin)).max(1) as f64,
        (h.saturating_sub(xl + 2 * margin)).max(1) as f64,
    );
    let ((x0, x1), (y0, y1)) = ranges(fig, plot_px);
    let mut c = ChartBuilder::on(area)
        .margin(margin)
        .x_label_area_size(xl)
        .y_label_area_size(yl)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    c.configure_mesh()
        .x_desc(fig.x_label.as_str())
        .y_desc(fig.y_label.as_str())
        .label_style((FAMILY, 13).into_font())
        .axis_desc_style((FAMILY, 15).into_font())
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(215, 215, 215))
        .x_labels(8)
        .y_labels(8)
        .draw()
        .map_err(|e| e.to_string())?;
    let grey = RGBColor(120, 120, 120);
    let mut named = false;
    for m in fig.marks.iter().filter(|m| m.y.is_finite()) {
        let s = c
            .draw_series(DashedLineSeries::new(
                vec![(x0, m.y), (x1, m.y)],
                8,
                6,
                grey.stroke_width(1),
            ))
            .map_err(|e| e.to_string())?;
        if !m.name.is_empty() {
            named = true;
            s.label(m.name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], grey));
        }
    }
    for s in &fig.series {
        let colour = PALETTE[s.colour % PALETTE.len()];
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect();
        if pts.is_empty() {
            continue;
        }
        let drawn = match s.style {
            Style::Line | Style::LineDots => {
                if s.style == Style::LineDots {
                    c.draw_series(pts.iter().map(|p| Circle::new(*p, 3, colour.filled())))
                        .map_err(|e| e.to_string())?;
                }
                c.draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
                    .map_err(|e| e.to_string())?
            }
            Style::Dots | Style::Marker => {
                let r = if s.style == Style::Marker { 7 } else { 4 };
                c.draw_series(pts.iter().map(|p| Circle::new(*p, r, colour.filled())))
                    .map_err(|e| e.to_string())?
            }
        };
        if !s.name.is_empty() {
            named = true;
            let dot = matches!(s.style, Style::Dots | Style::Marker);
            drawn
                .label(s.name.as_str())
                .legend(move |(x, y)| -> DynElement<'static, _, _> {
                    if dot {
                        Circle::new((x + 9, y), 4, colour.filled()).into_dyn()
                    } else {
                        PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                            .into_dyn()
                    }
                });
        }
    }
    if named {
        c.configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font((FAMILY, 13).into_font())
            .draw()
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// One legend entry of a [`top_view`]: its name, palette colour and the
/// `[t, x, y, z]` paths drawn in it.
pub type PathGroup<'a> = (&'a str, usize, &'a [Vec<[f64; 4]>]);

/// A top view of ball paths: groups of `[t, x, y, z]` paths, each group one
/// colour and one legend entry (`(name, colour, paths)`), the robot's ball
/// spot (the origin) as a marker, each path's end as a dot; metres on equal
/// axes, +x the kick direction.
pub fn top_view(
    title: &str,
    caption: &str,
    groups: &[PathGroup<'_>],
    path: &Path,
) -> Result<(), PlotError> {
    let mut fig = Figure::new(
        title,
        "x, along the kick direction (m)",
        "y, to the left (m)",
    )
    .caption(caption)
    .equal_aspect()
    .with(Series::new(
        "ball spot (robot)",
        vec![(0.0, 0.0)],
        Style::Marker,
        5,
    ));
    for (name, colour, paths) in groups {
        for (i, p) in paths.iter().enumerate() {
            let pts: Vec<(f64, f64)> = p.iter().map(|s| (s[1], s[2])).collect();
            let end = pts.last().copied();
            let label = if i == 0 { *name } else { "" };
            fig = fig.with(Series::new(label, pts, Style::Line, *colour));
            if let Some(e) = end {
                fig = fig.with(Series::new("", vec![e], Style::Dots, *colour));
            }
        }
    }
    fig.write(path)
}

/// Overlaid histograms (outlines) of groups `(name, values)` over one shared
/// range split into `bins`; heights are fractions of each group, so groups of
/// different sizes compare. Group `i` in palette colour `i`.
pub fn histogram_series(groups: &[(String, Vec<f64>)], bins: usize) -> Vec<Series> {
    let bins = bins.max(1);
    let (lo, hi) = groups
        .iter()
        .flat_map(|g| g.1.iter())
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| {
            (a.0.min(*v), a.1.max(*v))
        });
    let (lo, hi) = if lo.is_finite() {
        (lo, hi.max(lo + 1e-9))
    } else {
        (0.0, 1.0)
    };
    let width = (hi - lo) / bins as f64;
    groups
        .iter()
        .enumerate()
        .map(|(i, (name, g))| {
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
            Series::new(name.clone(), steps, Style::Line, i)
        })
        .collect()
}

/// The two drawing backends behind one type.
mod dynamic {
    use plotters::prelude::{BitMapBackend, DrawingBackend, SVGBackend};
    use plotters_backend::{
        BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind,
    };

    /// The two backends behind one type, so that each figure is drawn by one
    /// function whatever the format.
    pub enum DynBackend<'a> {
        /// PNG.
        Png(BitMapBackend<'a>),
        /// SVG.
        Svg(SVGBackend<'a>),
    }

    /// An error of either backend.
    #[derive(Debug)]
    pub struct BackendError(String);

    impl std::fmt::Display for BackendError {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str(&self.0)
        }
    }

    impl std::error::Error for BackendError {}

    fn be<E: std::error::Error + Send + Sync>(
        e: DrawingErrorKind<E>,
    ) -> DrawingErrorKind<BackendError> {
        match e {
            DrawingErrorKind::DrawingError(e) => {
                DrawingErrorKind::DrawingError(BackendError(e.to_string()))
            }
            DrawingErrorKind::FontError(f) => DrawingErrorKind::FontError(f),
        }
    }

    macro_rules! both {
        ($self:ident, $b:ident => $e:expr) => {
            match $self {
                DynBackend::Png($b) => $e.map_err(be),
                DynBackend::Svg($b) => $e.map_err(be),
            }
        };
    }

    impl DrawingBackend for DynBackend<'_> {
        type ErrorType = BackendError;

        fn get_size(&self) -> (u32, u32) {
            match self {
                DynBackend::Png(b) => b.get_size(),
                DynBackend::Svg(b) => b.get_size(),
            }
        }

        fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<BackendError>> {
            both!(self, b => b.ensure_prepared())
        }

        fn present(&mut self) -> Result<(), DrawingErrorKind<BackendError>> {
            both!(self, b => b.present())
        }

        fn draw_pixel(
            &mut self,
            point: BackendCoord,
            color: BackendColor,
        ) -> Result<(), DrawingErrorKind<BackendError>> {
            both!(self, b => b.draw_pixel(point, color))
        }

        fn draw_line<S: BackendStyle>(
            &mut self,
            from: BackendCoord,
            to: BackendCoord,
            style: &S,
        ) -> Result<(), DrawingErrorKind<BackendError>> {
            both!(self, b => b.draw_line(from, to, style))
        }

        fn draw_rect<S: BackendStyle>(
            &mut self,
            upper_left: BackendCoord,
            bottom_right: BackendCoord,
            style: &S,
            fill: bool,
        ) -> Result<(), DrawingErrorKind<BackendError>> {
            both!(self, b => b.draw_rect(upper_left, bottom_right, style, fill))
        }

        fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
            &mut self,
            path: I,
            style: &S,
        ) -> Result<(), DrawingErrorKind<BackendError>> {
            both!(self, b => b.draw_path(path, style))
        }

        fn draw_circle<S: BackendStyle>(
            &mut self,
            center: BackendCoord,
            radius: u32,
            style: &S,
            fill: bool,
        ) -> Result<(), DrawingErrorKind<BackendError>> {
            both!(self, b => b.draw_circle(center, radius, style, fill))
        }

        fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
            &mut self,
            vert: I,
            style: &S,
        ) -> Result<(), DrawingErrorKind<BackendError>> {
            both!(self, b => b.fill_polygon(vert, style))
        }

        fn draw_text<TStyle: BackendTextStyle>(
            &mut self,
            text: &str,
            style: &TStyle,
            pos: BackendCoord,
        ) -> Result<(), DrawingErrorKind<BackendError>> {
            both!(self, b => b.draw_text(text, style, pos))
        }

        fn estimate_text_size<TStyle: BackendTextStyle>(
            &self,
            text: &str,
            style: &TStyle,
        ) -> Result<(u32, u32), DrawingErrorKind<BackendError>> {
            match self {
                DynBackend::Png(b) => b.estimate_text_size(text, style).map_err(be),
                DynBackend::Svg(b) => b.estimate_text_size(text, style).map_err(be),
            }
        }
    }
}
use dynamic::DynBackend;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn captions_name_no_folder_of_the_machine() {
        assert_eq!(shown(Path::new("policies/prior.bkp")), "policies/prior.bkp");
        let cwd = std::env::current_dir().unwrap();
        assert_eq!(shown(&cwd.join("policies/prior.bkp")), "policies/prior.bkp");
        assert_eq!(
            shown(Path::new("/elsewhere/x/banana_kick.bkp")),
            "banana_kick.bkp"
        );
    }

    #[test]
    fn a_dense_scatter_is_thinned_in_svg_only_and_says_so() {
        let dots: Vec<(f64, f64)> = (0..10).map(|i| (i as f64, 0.0)).collect();
        let fig = Figure::new("t", "x", "y")
            .caption("c")
            .with(Series::new("a", dots.clone(), Style::Dots, 0))
            .with(Series::new("b", dots[..5].to_vec(), Style::Dots, 1))
            .with(Series::new("l", dots.clone(), Style::Line, 2));
        // 15 dots, at most 6: every 3rd point of each dot series.
        let t = fig.thinned(6);
        assert_eq!(
            t.series[0].points,
            vec![(0.0, 0.0), (3.0, 0.0), (6.0, 0.0), (9.0, 0.0)]
        );
        assert_eq!(t.series[1].points, vec![(0.0, 0.0), (3.0, 0.0)]);
        assert_eq!(t.series[2].points, dots, "lines are kept whole");
        assert_eq!(
            t.caption,
            "c\n(SVG: one dot in 3 of 15 drawn; the PNG draws all)"
        );
        assert_eq!(fig.thinned(15), fig, "within the limit: unchanged");
        let dir = std::env::temp_dir().join(format!("bk-thin-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let many: Vec<(f64, f64)> = (0..(3 * MAX_SVG_DOTS))
            .map(|i| (i as f64, (i % 7) as f64))
            .collect();
        let big = Figure::new("t", "x", "y").with(Series::new("a", many, Style::Dots, 0));
        big.write(&dir.join("f.svg")).unwrap();
        let svg = std::fs::read_to_string(dir.join("f.svg")).unwrap();
        assert!(
            svg.matches("<circle").count() <= MAX_SVG_DOTS + 10,
            "{}",
            svg.matches("<circle").count()
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    fn dir() -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("bk-plot-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// Pixels in the rectangle that are not the white background.
    fn ink(img: &image::RgbImage, x: std::ops::Range<u32>, y: std::ops::Range<u32>) -> usize {
        y.flat_map(|j| x.clone().map(move |i| (i, j)))
            .filter(|&(i, j)| img.get_pixel(i, j).0 != [255, 255, 255])
            .count()
    }

    #[test]
    fn the_prior_and_six_methods_get_seven_distinct_colours() {
        let c: Vec<_> = (0..7).map(|i| PALETTE[i % PALETTE.len()]).collect();
        for i in 0..c.len() {
            for j in 0..i {
                assert_ne!(c[i], c[j], "series {i} and {j} share a colour");
            }
        }
    }

    #[test]
    fn a_long_caption_line_wraps_at_spaces_and_keeps_every_word() {
        let chars = |t: &str| t.chars().count() as u32;
        assert_eq!(
            wrap("aa bb cc dd\neeeeeeeee f", 5, chars),
            ["aa bb", "cc dd", "eeeeeeeee", "f"]
        );
        assert_eq!(wrap("short", 80, chars), ["short"]);
        // Rendered: a caption three times the figure's width takes three or
        // more bands, and nothing is drawn in the right margin.
        let d = dir();
        let p = d.join("long-caption.png");
        let long = "word ".repeat(120);
        Figure::new("T", "x", "y")
            .caption(long.trim_end())
            .with(Series::new(
                "",
                vec![(0.0, 0.0), (1.0, 1.0)],
                Style::Line,
                0,
            ))
            .write(&p)
            .unwrap();
        let img = image::open(&p).unwrap().to_rgb8();
        for band in [504..520, 520..536, 536..552] {
            assert!(
                ink(&img, 0..400, band.clone()) > 50,
                "caption band {band:?}"
            );
        }
        assert_eq!(ink(&img, 892..900, 490..560), 0, "right margin");
    }

    #[test]
    fn the_embedded_font_parses() {
        assert!(ab_glyph::FontRef::try_from_slice(FONT).is_ok());
    }

    #[test]
    fn a_figure_has_text_in_its_title_axes_legend_and_caption() {
        let d = dir();
        let p = d.join("chart.png");
        let fig = Figure::new("Title text", "time (s)", "height (m)")
            .caption("policy x.bkp, seed 1, 16 contexts")
            .with(Series::new(
                "rapier",
                (0..20)
                    .map(|i| (i as f64 * 0.1, (i as f64).sin()))
                    .collect(),
                Style::Line,
                0,
            ))
            .with(Series::new(
                "MuJoCo",
                vec![(0.0, 0.5), (1.9, -0.5)],
                Style::LineDots,
                1,
            ))
            .mark(0.8, "target");
        fig.write(&p).unwrap();
        let img = image::open(&p).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (900, 560));
        // title band, y-axis label band (left), x-axis labels (bottom), caption
        assert!(ink(&img, 300..600, 0..30) > 200, "title");
        assert!(ink(&img, 0..40, 150..400) > 100, "y label");
        assert!(ink(&img, 300..600, 480..530) > 200, "x ticks and label");
        assert!(ink(&img, 0..300, 536..560) > 150, "caption");
        // an empty figure has no legend: fewer dark pixels in the legend corner
        let bare = d.join("bare.png");
        Figure::new("Title text", "time (s)", "height (m)")
            .caption("policy x.bkp, seed 1, 16 contexts")
            .with(Series::new(
                "",
                vec![(0.0, -1.0), (1.9, 1.0)],
                Style::Line,
                0,
            ))
            .write(&bare)
            .unwrap();
        let bare = image::open(&bare).unwrap().to_rgb8();
        let corner = |im: &image::RgbImage| ink(im, 700..890, 45..130);
        assert!(corner(&img) > corner(&bare) + 100, "legend");
    }

    #[test]
    fn svg_by_extension_and_panels_and_helpers() {
        let d = dir();
        let p = d.join("chart.svg");
        Figure::new("An SVG", "x (m)", "y (m)")
            .with(Series::new(
                "a",
                vec![(0.0, 0.0), (1.0, 1.0)],
                Style::Line,
                0,
            ))
            .write(&p)
            .unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.starts_with("<svg") && text.contains("An SVG") && text.contains("x (m)"));
        let panel = |t: &str| {
            Figure::new(t, "iteration", "%").with(Series::new(
                "",
                vec![(0.0, 1.0), (9.0, 3.0)],
                Style::Line,
                2,
            ))
        };
        let p = d.join("panels.png");
        write_panels(
            "Training",
            "run x",
            &[panel("falls"), panel("right foot")],
            900,
            220,
            &p,
        )
        .unwrap();
        let img = image::open(&p).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (900, 70 + 440));
        let a: Vec<[f64; 4]> = (0..30)
            .map(|i| [0.0, i as f64 * 0.3, (i as f64 * 0.1).sin(), 0.1])
            .collect();
        let p = d.join("top.png");
        top_view(
            "Top view",
            "20 kicks",
            &[("prior", 1, &[a.clone()][..]), ("kick", 0, &[a][..])],
            &p,
        )
        .unwrap();
        let h = histogram_series(
            &[
                ("a".into(), vec![0.1, 0.2, 0.2, 0.9]),
                ("b".into(), vec![0.5]),
            ],
            4,
        );
        // fractions of each group: a has 3 of 4 in the first bin's neighbourhood
        assert_eq!(h.len(), 2);
        assert!((h[1].points.iter().map(|p| p.1).fold(0.0, f64::max) - 1.0).abs() < 1e-12);
        assert!((h[0].points[1].1 - 0.75).abs() < 1e-12, "{:?}", h[0].points);
        let e = Figure::new("t", "x", "y")
            .write(&d.join("missing/x.png"))
            .unwrap_err();
        assert!(e.to_string().contains("does not exist"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
