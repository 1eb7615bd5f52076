//! Dependency-free SVG plots for the scenario report, in the form of the paper's figures.
//!
//! - [`LineChart`]: estimate error against the exploration number, correction traces, contact
//!   force and tracking error over time (lines, markers or steps; optional log-y axis; dashed
//!   [`Reference`] lines such as the paper's force bound).
//! - [`BarChart`]: grouped bars with optional error bars, e.g. the peak force per collision per
//!   condition or the method comparison.
//! - [`Matrix`]: a shaded table with the value printed in every cell, e.g. the decision
//!   confusion matrix.
//! - [`Grid`]: several of the above side by side in one SVG, titled "(a)", "(b)", ...
//!
//! Every chart is [`WIDTH`] x [`HEIGHT`] pixels, coloured with the colour-blind-safe Okabe–Ito
//! [`PALETTE`], and rendered by a `to_svg` method to a self-contained SVG string. The output is
//! deterministic: the same input gives byte-identical SVG (fixed number formatting, no
//! hash-map order). Rendering never panics on data: non-finite points are skipped (a line
//! breaks there), a chart without drawable data shows its frame with "no data", a single value
//! or a zero range gets a padded axis range, and all text is XML-escaped.
//!
//! ```
//! use msp_scenario::plot::{LineChart, Series};
//!
//! let error: Vec<(f64, f64)> = (1..=10).map(|n| (n as f64, 20.0 / n as f64)).collect();
//! let svg = LineChart::new("Estimate error", "exploration number", "error (mm)")
//!     .series(Series::line_points("MSP", error))
//!     .reference(1.0, "1 mm")
//!     .to_svg();
//! assert!(svg.starts_with("<svg"));
//! assert!(svg.contains("Estimate error"));
//! ```

use std::fmt::Write as _;

/// Width of one chart (one panel of a [`Grid`]) in pixels.
pub const WIDTH: f64 = 640.0;
/// Height of one chart (one panel of a [`Grid`]) in pixels.
pub const HEIGHT: f64 = 400.0;

/// The Okabe–Ito colour-blind-safe palette, ordered for contrast on white (yellow last).
///
/// Series and bar groups take colour `i % 8`; from the ninth series on, lines also get a dash
/// pattern so that they stay distinguishable.
pub const PALETTE: [&str; 8] = [
    "#0072B2", // blue
    "#D55E00", // vermillion
    "#009E73", // bluish green
    "#E69F00", // orange
    "#CC79A7", // reddish purple
    "#56B4E9", // sky blue
    "#000000", // black
    "#F0E442", // yellow
];

const FONT_FAMILY: &str = "Helvetica, Arial, sans-serif";
const TITLE_SIZE: f64 = 15.0;
const LABEL_SIZE: f64 = 13.0;
const TICK_SIZE: f64 = 12.0;
const LEGEND_SIZE: f64 = 12.0;
const NOTE_SIZE: f64 = 11.0;
/// Average advance of one character in em, used to estimate text widths.
const CHAR_EM: f64 = 0.62;
const TOP: f64 = 44.0;
const BOTTOM: f64 = 56.0;
const RIGHT: f64 = 20.0;
const GRID_COLOUR: &str = "#e6e6e6";
const REF_COLOUR: &str = "#444444";
const MUTED_COLOUR: &str = "#777777";
const DASHES: [&str; 4] = ["", "7 3", "2 2", "7 3 2 3"];
const LEGEND_ROW: f64 = 18.0;
const LEGEND_MAX_WIDTH: f64 = 230.0;
const MARKER_RADIUS: f64 = 3.2;
/// Rotation of category labels that do not fit horizontally, in degrees.
const ROTATE_DEG: f64 = 35.0;

// ---------------------------------------------------------------------------------------------
// Data types
// ---------------------------------------------------------------------------------------------

/// How a [`Series`] is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mark {
    /// Straight segments between consecutive points.
    #[default]
    Line,
    /// A marker at every point, no line.
    Points,
    /// Segments and markers.
    LinePoints,
    /// A staircase: each value holds until the next point's x ("step-post").
    Step,
}

impl Mark {
    fn has_line(self) -> bool {
        matches!(self, Mark::Line | Mark::LinePoints | Mark::Step)
    }

    fn has_markers(self) -> bool {
        matches!(self, Mark::Points | Mark::LinePoints)
    }
}

/// One named data series of a [`LineChart`].
///
/// Points are drawn in the order given (sort by x for a time trace). A point with a NaN or
/// infinite coordinate is skipped and breaks the line; on a log-y chart so does a point with
/// `y <= 0`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Legend name.
    pub name: String,
    /// `(x, y)` data points.
    pub points: Vec<(f64, f64)>,
    /// How the points are drawn.
    pub mark: Mark,
}

impl Series {
    /// A series drawn with `mark`.
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>, mark: Mark) -> Self {
        Self {
            name: name.into(),
            points,
            mark,
        }
    }

    /// A series drawn as a line ([`Mark::Line`]).
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self::new(name, points, Mark::Line)
    }

    /// A series drawn as markers only ([`Mark::Points`]).
    pub fn scatter(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self::new(name, points, Mark::Points)
    }

    /// A series drawn as a line with markers ([`Mark::LinePoints`]).
    pub fn line_points(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self::new(name, points, Mark::LinePoints)
    }

    /// A series drawn as a staircase ([`Mark::Step`]).
    pub fn step(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self::new(name, points, Mark::Step)
    }
}

/// A horizontal dashed reference line across the plot area with a label, e.g. a bound of the
/// paper such as "F_max = 10 N". The y axis always extends to include it (a non-finite value,
/// or a non-positive one on a log axis, is not drawn).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Reference {
    /// The y value of the line.
    pub value: f64,
    /// Text printed just above the line at its right end.
    pub label: String,
}

impl Reference {
    /// A reference line at `value` labelled `label`.
    pub fn new(value: f64, label: impl Into<String>) -> Self {
        Self {
            value,
            label: label.into(),
        }
    }
}

/// A chart of one or more [`Series`] over a shared x axis, with optional [`Reference`] lines.
///
/// The axes span the data (and the references and [`LineChart::y_include`] values), widened to
/// nice 1-2-5 ticks ([`nice_ticks`]) or, on a log axis, to whole decades. A legend is drawn to
/// the right of the plot area when there is more than one series.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LineChart {
    /// Title above the plot area.
    pub title: String,
    /// Label of the x axis.
    pub x_label: String,
    /// Label of the y axis.
    pub y_label: String,
    /// The data series, drawn in order (later ones on top).
    pub series: Vec<Series>,
    /// Horizontal dashed reference lines.
    pub references: Vec<Reference>,
    /// Logarithmic y axis: only points with `y > 0` are drawn.
    pub log_y: bool,
    /// Extra y values the axis must include (e.g. `0.0` to start an error axis at zero).
    pub y_include: Vec<f64>,
}

impl LineChart {
    /// An empty linear chart with a title and axis labels.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Self::default()
        }
    }

    /// Adds a series.
    #[must_use]
    pub fn series(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }

    /// Adds a dashed reference line at `value`.
    #[must_use]
    pub fn reference(mut self, value: f64, label: impl Into<String>) -> Self {
        self.references.push(Reference::new(value, label));
        self
    }

    /// Switches the y axis to a logarithmic scale.
    #[must_use]
    pub fn log_scale_y(mut self) -> Self {
        self.log_y = true;
        self
    }

    /// Makes the y axis include `value` (e.g. `0.0`).
    #[must_use]
    pub fn include_y(mut self, value: f64) -> Self {
        self.y_include.push(value);
        self
    }

    /// Renders the chart as a standalone SVG document of [`WIDTH`] x [`HEIGHT`] pixels.
    pub fn to_svg(&self) -> String {
        standalone(|out| self.write_body(out, ""))
    }

    fn usable(&self, (x, y): (f64, f64)) -> bool {
        x.is_finite() && y.is_finite() && (!self.log_y || y > 0.0)
    }

    fn write_body(&self, out: &mut String, prefix: &str) {
        write_title(out, WIDTH / 2.0, &format!("{prefix}{}", self.title));
        let points = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .filter(|&p| self.usable(p));
        let (xs, mut ys): (Vec<f64>, Vec<f64>) = points.unzip();
        let show_legend = self.series.len() > 1;
        let legend_w = if show_legend {
            legend_width(self.series.iter().map(|s| s.name.as_str()))
        } else {
            0.0
        };
        if xs.is_empty() {
            let frame = Frame::new(60.0, WIDTH - RIGHT.max(legend_w), BOTTOM);
            write_empty(out, &frame, &self.x_label, &self.y_label);
            return;
        }
        let y_ok = |v: &f64| v.is_finite() && (!self.log_y || *v > 0.0);
        ys.extend(self.references.iter().map(|r| r.value).filter(y_ok));
        ys.extend(self.y_include.iter().copied().filter(y_ok));
        let (y_lo, y_hi) = min_max(&ys);
        let (x_lo, x_hi) = min_max(&xs);
        let (y_lo, y_hi) = if self.log_y {
            (y_lo, y_hi)
        } else {
            headroom(y_lo, y_hi, &self.references)
        };

        let plot_h = HEIGHT - TOP - BOTTOM;
        let y_axis = if self.log_y {
            Axis::log(y_lo, y_hi)
        } else {
            Axis::linear(y_lo, y_hi, tick_target(plot_h, 50.0))
        };
        let left = left_margin(&y_axis.labels);
        let frame = Frame::new(left, WIDTH - RIGHT.max(legend_w), BOTTOM);
        let (x_axis, stride) = fitted_x_axis(x_lo, x_hi, frame.width());
        let sx = x_axis.scale(frame.left, frame.right);
        let sy = y_axis.scale(frame.bottom, frame.top);

        write_x_grid(out, &frame, &x_axis, &sx);
        write_y_grid(out, &frame, &y_axis, &sy);
        for (i, s) in self.series.iter().enumerate() {
            self.write_series(out, i, s, &sx, &sy);
        }
        let obstacles = self.obstacles(&sx, &sy);
        write_references(out, &frame, &self.references, &sy, y_ok, &obstacles);
        write_frame(out, &frame);
        write_x_ticks(out, &frame, &x_axis, &sx, stride);
        write_y_ticks(out, &frame, &y_axis, &sy);
        write_axis_labels(out, &frame, &self.x_label, &self.y_label);
        if show_legend {
            let entries: Vec<LegendEntry<'_>> = self
                .series
                .iter()
                .enumerate()
                .map(|(i, s)| LegendEntry {
                    name: &s.name,
                    index: i,
                    symbol: Symbol::Series(s.mark),
                })
                .collect();
            write_legend(out, &frame, &entries);
        }
    }

    /// Pixel boxes covered by the drawn data, for placing reference labels.
    fn obstacles(&self, sx: &Scale, sy: &Scale) -> Vec<Rect> {
        let mut boxes = Vec::new();
        for s in &self.series {
            let mut prev: Option<(f64, f64)> = None;
            for &p in &s.points {
                if !self.usable(p) {
                    prev = None;
                    continue;
                }
                let q = (sx.map(p.0), sy.map(p.1));
                match prev {
                    Some(a) if s.mark == Mark::Step => {
                        push_segment(&mut boxes, a, (q.0, a.1));
                        push_segment(&mut boxes, (q.0, a.1), q);
                    }
                    Some(a) if s.mark.has_line() => push_segment(&mut boxes, a, q),
                    _ => push_segment(&mut boxes, q, q),
                }
                prev = Some(q);
            }
        }
        boxes
    }

    fn write_series(&self, out: &mut String, index: usize, s: &Series, sx: &Scale, sy: &Scale) {
        let colour = colour(index);
        if s.mark.has_line() {
            let d = line_path(&s.points, s.mark == Mark::Step, sx, sy, |p| self.usable(p));
            if !d.is_empty() {
                let _ = writeln!(
                    out,
                    r#"<path class="series-line" d="{d}" fill="none" stroke="{colour}" stroke-width="1.8" stroke-linejoin="round" stroke-linecap="round"{}/>"#,
                    dash_attr(index)
                );
            }
        }
        if s.mark.has_markers() {
            let mut d = String::new();
            for &p in s.points.iter().filter(|&&p| self.usable(p)) {
                marker_path(&mut d, index, sx.map(p.0), sy.map(p.1), MARKER_RADIUS);
            }
            if !d.is_empty() {
                let _ = writeln!(
                    out,
                    r##"<path class="series-markers" d="{}" fill="{colour}" stroke="#ffffff" stroke-width="0.6"/>"##,
                    d.trim_end()
                );
            }
        }
    }
}

/// One group of a [`BarChart`]: a value per category, drawn in one colour, with optional
/// symmetric error bars (e.g. one standard deviation).
///
/// A missing (`values` shorter than the categories) or non-finite value draws no bar; a
/// missing, non-finite or negative error draws no error bar.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BarGroup {
    /// Legend name.
    pub name: String,
    /// One value per category, in the chart's category order.
    pub values: Vec<f64>,
    /// Optional half-lengths of the error bars, one per category.
    pub errors: Option<Vec<f64>>,
}

impl BarGroup {
    /// A group without error bars.
    pub fn new(name: impl Into<String>, values: Vec<f64>) -> Self {
        Self {
            name: name.into(),
            values,
            errors: None,
        }
    }

    /// Adds error bars of half-length `errors[i]` to category `i`.
    #[must_use]
    pub fn with_errors(mut self, errors: Vec<f64>) -> Self {
        self.errors = Some(errors);
        self
    }

    fn value(&self, category: usize) -> Option<f64> {
        self.values.get(category).copied().filter(|v| v.is_finite())
    }

    fn error(&self, category: usize) -> Option<f64> {
        self.errors
            .as_ref()
            .and_then(|e| e.get(category).copied())
            .filter(|e| e.is_finite() && *e >= 0.0)
    }
}

/// Grouped bars: per category one bar per [`BarGroup`], starting at zero, with optional
/// [`Reference`] lines. Category labels that do not fit under their bars are rotated.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BarChart {
    /// Title above the plot area.
    pub title: String,
    /// Label of the value (y) axis.
    pub y_label: String,
    /// Optional label under the category axis (empty: none).
    pub x_label: String,
    /// Category names along the x axis.
    pub categories: Vec<String>,
    /// The groups; each one has its own colour and legend entry.
    pub groups: Vec<BarGroup>,
    /// Horizontal dashed reference lines.
    pub references: Vec<Reference>,
}

impl BarChart {
    /// A chart with a title, a value-axis label and the categories, without groups yet.
    pub fn new(
        title: impl Into<String>,
        y_label: impl Into<String>,
        categories: impl IntoIterator<Item = impl Into<String>>,
    ) -> Self {
        Self {
            title: title.into(),
            y_label: y_label.into(),
            categories: categories.into_iter().map(Into::into).collect(),
            ..Self::default()
        }
    }

    /// Adds a group of bars.
    #[must_use]
    pub fn group(mut self, g: BarGroup) -> Self {
        self.groups.push(g);
        self
    }

    /// Adds a dashed reference line at `value`.
    #[must_use]
    pub fn reference(mut self, value: f64, label: impl Into<String>) -> Self {
        self.references.push(Reference::new(value, label));
        self
    }

    /// Sets the label under the category axis.
    #[must_use]
    pub fn with_x_label(mut self, label: impl Into<String>) -> Self {
        self.x_label = label.into();
        self
    }

    /// Renders the chart as a standalone SVG document of [`WIDTH`] x [`HEIGHT`] pixels.
    pub fn to_svg(&self) -> String {
        standalone(|out| self.write_body(out, ""))
    }

    fn write_body(&self, out: &mut String, prefix: &str) {
        write_title(out, WIDTH / 2.0, &format!("{prefix}{}", self.title));
        let n_cat = self.categories.len();
        let show_legend = self.groups.len() > 1;
        let legend_w = if show_legend {
            legend_width(self.groups.iter().map(|g| g.name.as_str()))
        } else {
            0.0
        };
        let right = WIDTH - RIGHT.max(legend_w);
        let mut ys = vec![0.0];
        for g in &self.groups {
            for c in 0..n_cat {
                if let Some(v) = g.value(c) {
                    ys.push(v);
                    if let Some(e) = g.error(c) {
                        ys.extend([v - e, v + e].into_iter().filter(|y| y.is_finite()));
                    }
                }
            }
        }
        if ys.len() == 1 {
            let frame = Frame::new(60.0, right, BOTTOM);
            write_empty(out, &frame, &self.x_label, &self.y_label);
            return;
        }
        ys.extend(
            self.references
                .iter()
                .map(|r| r.value)
                .filter(|v| v.is_finite()),
        );
        let (y_lo, y_hi) = min_max(&ys);
        let (y_lo, y_hi) = headroom(y_lo, y_hi, &self.references);

        // The category labels decide the bottom margin, which decides the y ticks.
        let left_guess = 70.0;
        let band_guess = (right - left_guess) / n_cat as f64;
        let labels = CategoryLabels::fit(&self.categories, band_guess, !self.x_label.is_empty());
        let plot_h = HEIGHT - TOP - labels.bottom;
        let y_axis = Axis::linear(y_lo, y_hi, tick_target(plot_h, 50.0));
        let frame = Frame::new(left_margin(&y_axis.labels), right, labels.bottom);
        let sy = y_axis.scale(frame.bottom, frame.top);
        let band = frame.width() / n_cat as f64;

        write_y_grid(out, &frame, &y_axis, &sy);
        let mut obstacles: Vec<Rect> = Vec::new();
        let n_groups = self.groups.len().max(1) as f64;
        let bar_w = band * 0.8 / n_groups;
        let zero = sy.map(0.0);
        for (gi, g) in self.groups.iter().enumerate() {
            let colour = colour(gi);
            for c in 0..n_cat {
                let Some(v) = g.value(c) else { continue };
                let x = frame.left + band * (c as f64 + 0.1) + bar_w * gi as f64;
                let y = sy.map(v);
                obstacles.push((x, y.min(zero), x + bar_w, y.max(zero)));
                let _ = writeln!(
                    out,
                    r#"<rect class="bar" x="{}" y="{}" width="{}" height="{}" fill="{colour}"/>"#,
                    num(x),
                    num(y.min(zero)),
                    num(bar_w),
                    num((zero - y).abs())
                );
                if let Some(e) = g.error(c) {
                    let cx = x + bar_w / 2.0;
                    let cap = (bar_w * 0.25).min(6.0);
                    let (y0, y1) = (sy.map(v - e), sy.map(v + e));
                    obstacles.push((cx - cap, y0.min(y1), cx + cap, y0.max(y1)));
                    let _ = writeln!(
                        out,
                        r##"<path class="error-bar" d="M{x0},{y0} H{x1} M{cx},{y0} V{y1} M{x0},{y1} H{x1}" fill="none" stroke="#000000" stroke-width="1.2"/>"##,
                        x0 = num(cx - cap),
                        x1 = num(cx + cap),
                        cx = num(cx),
                        y0 = num(y0),
                        y1 = num(y1),
                    );
                }
            }
        }
        if zero > frame.top + 0.5 && zero < frame.bottom - 0.5 {
            write_line(
                out,
                (frame.left, zero),
                (frame.right, zero),
                "#000000",
                1.0,
                "",
            );
        }
        write_references(
            out,
            &frame,
            &self.references,
            &sy,
            |v| v.is_finite(),
            &obstacles,
        );
        write_frame(out, &frame);
        write_y_ticks(out, &frame, &y_axis, &sy);
        for (c, name) in self.categories.iter().enumerate() {
            let cx = frame.left + band * (c as f64 + 0.5);
            write_line(
                out,
                (cx, frame.bottom),
                (cx, frame.bottom + 5.0),
                "#000000",
                1.0,
                "",
            );
            labels.write(out, name, cx, frame.bottom);
        }
        write_axis_labels(out, &frame, &self.x_label, &self.y_label);
        if show_legend {
            let entries: Vec<LegendEntry<'_>> = self
                .groups
                .iter()
                .enumerate()
                .map(|(i, g)| LegendEntry {
                    name: &g.name,
                    index: i,
                    symbol: Symbol::Swatch,
                })
                .collect();
            write_legend(out, &frame, &entries);
        }
    }
}

/// A shaded table: `cells[r][c]` is printed in the cell of row `r` and column `c`, whose shade
/// goes from white (the smaller of 0 and the minimum) to blue (the maximum). E.g. the decision
/// confusion matrix with the true decision as rows and the chosen one as columns.
///
/// The labels set the size: a missing or non-finite cell shows "n/a", cells beyond the labels
/// are not drawn.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Matrix {
    /// Title above the table.
    pub title: String,
    /// Name of what the rows are (printed vertically at the left).
    pub row_label: String,
    /// Name of what the columns are (printed under the table).
    pub col_label: String,
    /// Row names, top to bottom.
    pub rows: Vec<String>,
    /// Column names, left to right.
    pub cols: Vec<String>,
    /// Values, `cells[row][col]`.
    pub cells: Vec<Vec<f64>>,
}

impl Matrix {
    /// A matrix with its labels and cells.
    pub fn new(
        title: impl Into<String>,
        row_label: impl Into<String>,
        col_label: impl Into<String>,
        rows: impl IntoIterator<Item = impl Into<String>>,
        cols: impl IntoIterator<Item = impl Into<String>>,
        cells: Vec<Vec<f64>>,
    ) -> Self {
        Self {
            title: title.into(),
            row_label: row_label.into(),
            col_label: col_label.into(),
            rows: rows.into_iter().map(Into::into).collect(),
            cols: cols.into_iter().map(Into::into).collect(),
            cells,
        }
    }

    /// Renders the matrix as a standalone SVG document of [`WIDTH`] x [`HEIGHT`] pixels.
    pub fn to_svg(&self) -> String {
        standalone(|out| self.write_body(out, ""))
    }

    fn cell(&self, r: usize, c: usize) -> Option<f64> {
        self.cells
            .get(r)
            .and_then(|row| row.get(c))
            .copied()
            .filter(|v| v.is_finite())
    }

    fn write_body(&self, out: &mut String, prefix: &str) {
        write_title(out, WIDTH / 2.0, &format!("{prefix}{}", self.title));
        let (nr, nc) = (self.rows.len(), self.cols.len());
        if nr == 0 || nc == 0 {
            let frame = Frame::new(60.0, WIDTH - RIGHT, BOTTOM);
            write_empty(out, &frame, &self.col_label, &self.row_label);
            return;
        }
        let row_names: Vec<String> = self.rows.iter().map(|r| truncate(r, 24)).collect();
        let row_w = row_names
            .iter()
            .map(|r| text_width(r, TICK_SIZE))
            .fold(0.0, f64::max);
        let area_left = 30.0 + row_w + 8.0;
        let area_w = WIDTH - RIGHT - area_left;
        let labels = CategoryLabels::fit(&self.cols, area_w / nc as f64, true);
        let area_h = HEIGHT - TOP - labels.bottom;
        let cell = (area_w / nc as f64).min(area_h / nr as f64);
        let grid_w = cell * nc as f64;
        let grid_h = cell * nr as f64;
        let left = area_left + (area_w - grid_w) / 2.0;
        let top = TOP + (area_h - grid_h) / 2.0;
        let frame = Frame {
            left,
            right: left + grid_w,
            top,
            bottom: top + grid_h,
        };

        let finite: Vec<f64> = (0..nr)
            .flat_map(|r| (0..nc).filter_map(move |c| self.cell(r, c)))
            .collect();
        let (lo, hi) = if finite.is_empty() {
            (0.0, 0.0)
        } else {
            let (lo, hi) = min_max(&finite);
            (lo.min(0.0), hi)
        };
        let font = (cell * 0.3).clamp(9.0, 16.0);
        for r in 0..nr {
            for c in 0..nc {
                let x = left + cell * c as f64;
                let y = top + cell * r as f64;
                let (fill, ink, text) = match self.cell(r, c) {
                    Some(v) => {
                        let t = if hi > lo { (v - lo) / (hi - lo) } else { 0.0 };
                        let ink = if t > 0.55 { "#ffffff" } else { "#000000" };
                        (shade(t), ink, format_value(v))
                    }
                    None => ("#f2f2f2".to_string(), MUTED_COLOUR, "n/a".to_string()),
                };
                let _ = writeln!(
                    out,
                    r##"<rect class="cell" x="{}" y="{}" width="{w}" height="{w}" fill="{fill}" stroke="#bbbbbb" stroke-width="0.8"/>"##,
                    num(x),
                    num(y),
                    w = num(cell),
                );
                write_text(
                    out,
                    (x + cell / 2.0, y + cell / 2.0 + 0.35 * font),
                    font,
                    "middle",
                    &format!(r#"class="cell-value" fill="{ink}""#),
                    &text,
                );
            }
        }
        let _ = writeln!(
            out,
            r##"<rect x="{}" y="{}" width="{}" height="{}" fill="none" stroke="#555555" stroke-width="1"/>"##,
            num(left),
            num(top),
            num(grid_w),
            num(grid_h)
        );
        for (r, name) in row_names.iter().enumerate() {
            let cy = top + cell * (r as f64 + 0.5) + 0.35 * TICK_SIZE;
            write_text(out, (left - 8.0, cy), TICK_SIZE, "end", "", name);
        }
        for (c, name) in self.cols.iter().enumerate() {
            labels.write(out, name, left + cell * (c as f64 + 0.5), frame.bottom);
        }
        if !self.col_label.is_empty() {
            write_text(
                out,
                ((frame.left + frame.right) / 2.0, HEIGHT - 14.0),
                LABEL_SIZE,
                "middle",
                "",
                &self.col_label,
            );
        }
        if !self.row_label.is_empty() {
            let x = (left - row_w - 22.0).max(16.0);
            let y = (frame.top + frame.bottom) / 2.0;
            write_text(
                out,
                (x, y),
                LABEL_SIZE,
                "middle",
                &format!(r#"transform="rotate(-90 {} {})""#, num(x), num(y)),
                &self.row_label,
            );
        }
    }
}

/// One panel of a [`Grid`].
#[derive(Debug, Clone, PartialEq)]
pub enum Panel {
    /// A line chart.
    Line(LineChart),
    /// A bar chart.
    Bar(BarChart),
    /// A matrix.
    Matrix(Matrix),
}

impl From<LineChart> for Panel {
    fn from(c: LineChart) -> Self {
        Panel::Line(c)
    }
}

impl From<BarChart> for Panel {
    fn from(c: BarChart) -> Self {
        Panel::Bar(c)
    }
}

impl From<Matrix> for Panel {
    fn from(m: Matrix) -> Self {
        Panel::Matrix(m)
    }
}

impl Panel {
    fn write_body(&self, out: &mut String, prefix: &str) {
        match self {
            Panel::Line(c) => c.write_body(out, prefix),
            Panel::Bar(c) => c.write_body(out, prefix),
            Panel::Matrix(m) => m.write_body(out, prefix),
        }
    }
}

/// Several panels in one SVG, filled row by row, `cols` per row, each [`WIDTH`] x [`HEIGHT`]
/// pixels, with an optional overall title. With `letters` set, the panel titles are prefixed
/// "(a) ", "(b) ", ... as in the paper's figures.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// Overall title above the panels (empty: none).
    pub title: String,
    /// Panels per row (0 is read as 1).
    pub cols: usize,
    /// The panels, row by row.
    pub panels: Vec<Panel>,
    /// Prefix each panel title with "(a) ", "(b) ", ...
    pub letters: bool,
}

impl Grid {
    /// An empty grid with `cols` panels per row and panel letters on.
    pub fn new(title: impl Into<String>, cols: usize) -> Self {
        Self {
            title: title.into(),
            cols,
            panels: Vec::new(),
            letters: true,
        }
    }

    /// Adds a panel (a [`LineChart`], [`BarChart`] or [`Matrix`]).
    #[must_use]
    pub fn panel(mut self, p: impl Into<Panel>) -> Self {
        self.panels.push(p.into());
        self
    }

    /// Renders all panels as one SVG document of `cols * WIDTH` by `rows * HEIGHT` pixels
    /// (plus a band for the title). An empty grid renders one "no data" panel.
    pub fn to_svg(&self) -> String {
        let n = self.panels.len();
        let cols = self.cols.clamp(1, n.max(1));
        let rows = n.div_ceil(cols).max(1);
        let band = if self.title.is_empty() { 0.0 } else { 32.0 };
        let width = WIDTH * cols as f64;
        let height = HEIGHT * rows as f64 + band;
        let mut out = String::new();
        svg_open(&mut out, width, height);
        if !self.title.is_empty() {
            let _ = writeln!(
                out,
                r#"<text x="{}" y="22" font-size="17" font-weight="bold" text-anchor="middle">{}</text>"#,
                num(width / 2.0),
                escape(&self.title)
            );
        }
        if n == 0 {
            let frame = Frame::new(60.0, WIDTH - RIGHT, BOTTOM);
            let _ = writeln!(out, r#"<g transform="translate(0 {})">"#, num(band));
            write_empty(&mut out, &frame, "", "");
            out.push_str("</g>\n");
        }
        for (i, p) in self.panels.iter().enumerate() {
            let x = WIDTH * (i % cols) as f64;
            let y = band + HEIGHT * (i / cols) as f64;
            let _ = writeln!(out, r#"<g transform="translate({} {})">"#, num(x), num(y));
            let prefix = if self.letters {
                format!("({}) ", panel_letter(i))
            } else {
                String::new()
            };
            p.write_body(&mut out, &prefix);
            out.push_str("</g>\n");
        }
        out.push_str("</svg>\n");
        out
    }
}

/// "a", "b", ..., "z", "aa", "ab", ...
fn panel_letter(mut i: usize) -> String {
    let mut s = Vec::new();
    loop {
        s.push(b'a' + (i % 26) as u8);
        if i < 26 {
            break;
        }
        i = i / 26 - 1;
    }
    s.reverse();
    String::from_utf8_lossy(&s).into_owned()
}

// ---------------------------------------------------------------------------------------------
// Ticks, ranges and scales
// ---------------------------------------------------------------------------------------------

/// Nice axis ticks: an arithmetic sequence with step `m * 10^k` (`m` in 1, 2, 5) whose first
/// tick is at or below `lo` and last tick at or above `hi`, with a count near `target`. Of the
/// candidate steps around `(hi - lo) / target` the one minimising `|count - target|` plus twice
/// the relative axis length beyond the data wins (a tie goes to the larger step).
///
/// The bounds may come in either order. A zero (or relatively negligible) range is padded by
/// 10 % of its magnitude (by 1 around zero). Tick values are computed as `integer / 10^-k`, so
/// they are the doubles nearest the decimal values (`0.3`, not `0.30000000000000004`).
/// Non-finite bounds give no ticks; a range too wide or too fine for such a sequence gives the
/// two bounds.
///
/// ```
/// use msp_scenario::plot::nice_ticks;
///
/// assert_eq!(nice_ticks(0.0, 1.0, 5), vec![0.0, 0.2, 0.4, 0.6, 0.8, 1.0]);
/// assert_eq!(nice_ticks(3.0, 97.0, 5), vec![0.0, 20.0, 40.0, 60.0, 80.0, 100.0]);
/// ```
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) {
        return Vec::new();
    }
    let (lo, hi) = pad_range(lo.min(hi), lo.max(hi));
    match nice_step(lo, hi, target) {
        Some(step) => step.values(),
        None => vec![lo, hi],
    }
}

/// Formats a value for display: up to three decimals with trailing zeros trimmed (`0.3`,
/// `12`, `2.5`), scientific notation below `1e-3` or from `1e6` on (`2.5e-5`), `"n/a"` for a
/// non-finite value. Deterministic, and never prints `-0`.
pub fn format_value(v: f64) -> String {
    if !v.is_finite() {
        return "n/a".to_string();
    }
    let a = v.abs();
    if a == 0.0 {
        return "0".to_string();
    }
    if !(1e-3..1e6).contains(&a) {
        let s = format!("{v:.3e}");
        return match s.split_once('e') {
            Some((mantissa, exp)) => format!("{}e{exp}", trim_zeros(mantissa)),
            None => s,
        };
    }
    trim_zeros(&format!("{v:.3}"))
}

/// A 1-2-5 tick step `mantissa * 10^exp` and the integer multiples `first..=last` of it that
/// cover a range.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Step {
    first: i64,
    last: i64,
    mantissa: i64,
    exp: i32,
}

impl Step {
    fn new(lo: f64, hi: f64, mantissa: i64, exp: i32) -> Option<Self> {
        let size = scaled(mantissa, exp);
        if !(size.is_finite() && size > 0.0) {
            return None;
        }
        let (q0, q1) = (lo / size, hi / size);
        if !(q0.abs() <= 1e15 && q1.abs() <= 1e15) {
            return None;
        }
        let first = snap(q0, f64::floor) as i64;
        let last = (snap(q1, f64::ceil) as i64).max(first + 1);
        let step = Self {
            first,
            last,
            mantissa,
            exp,
        };
        let representable = step.value(first).is_finite() && step.value(last).is_finite();
        (last - first <= 10_000 && representable).then_some(step)
    }

    fn count(&self) -> i64 {
        self.last - self.first + 1
    }

    fn size(&self) -> f64 {
        scaled(self.mantissa, self.exp)
    }

    fn value(&self, i: i64) -> f64 {
        scaled(i * self.mantissa, self.exp)
    }

    fn values(&self) -> Vec<f64> {
        (self.first..=self.last).map(|i| self.value(i)).collect()
    }

    fn decimals(&self) -> usize {
        usize::try_from(-self.exp).unwrap_or(0)
    }
}

/// `n * 10^exp` as the double nearest that decimal value (parsed, so exact to the last bit
/// also where powers of ten are not representable); NaN if it cannot be formed.
fn scaled(n: i64, exp: i32) -> f64 {
    format!("{n}e{exp}").parse().unwrap_or(f64::NAN)
}

/// Rounds `q` to the nearest integer when it is within rounding error of it, else applies
/// `f` (floor or ceil).
fn snap(q: f64, f: fn(f64) -> f64) -> f64 {
    let r = q.round();
    if (q - r).abs() <= 1e-9 + q.abs() * 4e-16 {
        r
    } else {
        f(q)
    }
}

fn nice_step(lo: f64, hi: f64, target: usize) -> Option<Step> {
    let target = target.max(1) as f64;
    let raw = hi / target - lo / target;
    if !(raw.is_finite() && raw > 0.0) {
        return None;
    }
    let k = raw.log10().floor() as i32;
    let mut best: Option<(f64, Step)> = None;
    for exp in [k + 1, k, k - 1] {
        for mantissa in [5, 2, 1] {
            let Some(step) = Step::new(lo, hi, mantissa, exp) else {
                continue;
            };
            // Distance from the wanted count, plus a penalty for axis space beyond the data.
            let covered = (step.value(step.last) / 2.0 - step.value(step.first) / 2.0)
                / (hi / 2.0 - lo / 2.0);
            let score = (step.count() as f64 - target).abs() + 2.0 * (covered - 1.0);
            if best.as_ref().is_none_or(|(b, _)| score < *b) {
                best = Some((score, step));
            }
        }
    }
    best.map(|(_, s)| s)
}

/// Widens a zero or negligible range `[lo, hi]` (`lo <= hi`) so that it can be drawn.
fn pad_range(lo: f64, hi: f64) -> (f64, f64) {
    let span = hi - lo;
    let magnitude = lo.abs().max(hi.abs());
    if span > magnitude * 1e-12 {
        return (lo, hi);
    }
    let c = lo / 2.0 + hi / 2.0;
    let pad = if c == 0.0 { 1.0 } else { c.abs() * 0.1 };
    ((c - pad).max(-f64::MAX), (c + pad).min(f64::MAX))
}

/// Minimum and maximum of a non-empty slice of finite values.
fn min_max(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        })
}

/// Ticks of one axis, their labels and the data range the axis spans.
#[derive(Debug, Clone, PartialEq)]
struct Axis {
    domain: (f64, f64),
    ticks: Vec<f64>,
    labels: Vec<String>,
    log: bool,
}

impl Axis {
    /// A linear axis over `[lo, hi]` with about `target` nice ticks.
    fn linear(lo: f64, hi: f64, target: usize) -> Self {
        let (lo, hi) = pad_range(lo, hi);
        let Some(step) = nice_step(lo, hi, target) else {
            return Self {
                domain: (lo, hi),
                ticks: vec![lo, hi],
                labels: vec![format_value(lo), format_value(hi)],
                log: false,
            };
        };
        let ticks = step.values();
        let largest = ticks.iter().fold(0.0, |m: f64, t| m.max(t.abs()));
        let scientific = largest >= 1e6 || step.size() < 1e-4;
        let labels = ticks
            .iter()
            .map(|&t| {
                if t == 0.0 {
                    "0".to_string()
                } else if scientific {
                    format!("{t:e}")
                } else {
                    fixed(t, step.decimals())
                }
            })
            .collect();
        let first = ticks.first().copied().unwrap_or(lo);
        let last = ticks.last().copied().unwrap_or(hi);
        Self {
            domain: (first.min(lo), last.max(hi)),
            ticks,
            labels,
            log: false,
        }
    }

    /// A log axis over positive `[lo, hi]`, spanning whole decades; ticks at the decades (every
    /// few decades for a wide range) and at 2 and 5 times them for a narrow one.
    fn log(lo: f64, hi: f64) -> Self {
        // The data range itself, for a domain that covers it even beyond the clamped decades.
        let (data_lo, data_hi) = (lo, hi);
        let (mut lo, mut hi) = (lo.max(f64::MIN_POSITIVE), hi.max(f64::MIN_POSITIVE));
        if hi <= lo * (1.0 + 1e-9) {
            lo /= 10f64.sqrt();
            hi *= 10f64.sqrt();
        }
        let mut e0 = lo.log10().floor() as i32;
        if scaled(1, e0 + 1) <= lo {
            e0 += 1;
        }
        let mut e1 = hi.log10().ceil() as i32;
        if scaled(1, e1 - 1) >= hi {
            e1 -= 1;
        }
        let e0 = e0.clamp(-307, 307);
        let e1 = e1.clamp(e0 + 1, 308);
        let n = e1 - e0;
        let stride = if n <= 8 { 1 } else { (n + 5) / 6 };
        let e1 = (e0 + (n + stride - 1) / stride * stride).min(308);
        let mut ticks: Vec<(i64, i32)> = Vec::new();
        let mut e = e0;
        while e <= e1 {
            ticks.push((1, e));
            if n <= 2 && e < e1 {
                ticks.extend([(2, e), (5, e)]);
            }
            e += stride;
        }
        let labels = ticks.iter().map(|&(m, e)| log_label(m, e)).collect();
        Self {
            domain: (
                scaled(1, e0).min(data_lo.max(f64::MIN_POSITIVE * f64::EPSILON)),
                scaled(1, e1).max(data_hi),
            ),
            ticks: ticks.iter().map(|&(m, e)| scaled(m, e)).collect(),
            labels,
            log: true,
        }
    }

    fn scale(&self, p0: f64, p1: f64) -> Scale {
        Scale::new(self.domain, (p0, p1), self.log)
    }
}

fn log_label(m: i64, e: i32) -> String {
    if (-4..=5).contains(&e) {
        fixed(scaled(m, e), usize::try_from(-e).unwrap_or(0))
    } else {
        format!("{m}e{e}")
    }
}

/// Maps data values of a domain linearly (or linearly in `log10`) onto a pixel range.
///
/// `map(domain.0) == range.0` and `map(domain.1) == range.1` exactly; the y axis uses a range
/// from the bottom pixel to the top one. Never divides by zero: a degenerate domain maps
/// everything to the middle of the range, and a non-finite result (e.g. `log10` of a
/// non-positive value) to the middle as well.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Scale {
    d0: f64,
    d1: f64,
    p0: f64,
    p1: f64,
    log: bool,
}

impl Scale {
    fn new(domain: (f64, f64), range: (f64, f64), log: bool) -> Self {
        let (d0, d1) = if log {
            (domain.0.log10(), domain.1.log10())
        } else {
            domain
        };
        Self {
            d0,
            d1,
            p0: range.0,
            p1: range.1,
            log,
        }
    }

    fn map(&self, v: f64) -> f64 {
        let v = if self.log { v.log10() } else { v };
        // Halves keep `d1 - d0` finite for domains near +-f64::MAX.
        let den = self.d1 * 0.5 - self.d0 * 0.5;
        let mid = self.p0 * 0.5 + self.p1 * 0.5;
        if !(den.is_finite() && den != 0.0) {
            return mid;
        }
        let t = (v * 0.5 - self.d0 * 0.5) / den;
        let p = self.p0 + t * (self.p1 - self.p0);
        if p.is_finite() { p } else { mid }
    }
}

/// About one tick per `spacing` pixels, 2 to 10.
fn tick_target(pixels: f64, spacing: f64) -> usize {
    (pixels / spacing).clamp(2.0, 10.0) as usize
}

/// The x axis with as many ticks as fit without their labels overlapping, and the label
/// stride (1: every tick labelled) if even the fewest ticks overlap.
fn fitted_x_axis(lo: f64, hi: f64, width: f64) -> (Axis, usize) {
    let mut target = tick_target(width, 70.0);
    loop {
        let axis = Axis::linear(lo, hi, target);
        let scale = axis.scale(0.0, width);
        let stride = label_stride(&axis, &scale);
        if stride == 1 || target <= 2 {
            return (axis, stride);
        }
        target -= 1;
    }
}

/// The smallest stride at which every labelled tick has room for its label.
fn label_stride(axis: &Axis, scale: &Scale) -> usize {
    let n = axis.ticks.len();
    for stride in 1..=n.max(1) {
        let fits = (stride..n).step_by(stride).all(|i| {
            let gap = (scale.map(axis.ticks[i]) - scale.map(axis.ticks[i - stride])).abs();
            let need = (text_width(&axis.labels[i], TICK_SIZE)
                + text_width(&axis.labels[i - stride], TICK_SIZE))
                / 2.0
                + 8.0;
            gap >= need
        });
        if fits {
            return stride;
        }
    }
    n.max(1)
}

/// Left margin that holds the y tick labels and the rotated y-axis label.
fn left_margin(labels: &[String]) -> f64 {
    let w = labels
        .iter()
        .map(|l| text_width(l, TICK_SIZE))
        .fold(0.0, f64::max);
    (w + 40.0).max(56.0)
}

// ---------------------------------------------------------------------------------------------
// Drawing
// ---------------------------------------------------------------------------------------------

/// The plot area in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Frame {
    left: f64,
    right: f64,
    top: f64,
    bottom: f64,
}

impl Frame {
    fn new(left: f64, right: f64, bottom_margin: f64) -> Self {
        Self {
            left,
            right: right.max(left + 40.0),
            top: TOP,
            bottom: HEIGHT - bottom_margin,
        }
    }

    fn width(&self) -> f64 {
        self.right - self.left
    }
}

fn standalone(body: impl FnOnce(&mut String)) -> String {
    let mut out = String::new();
    svg_open(&mut out, WIDTH, HEIGHT);
    body(&mut out);
    out.push_str("</svg>\n");
    out
}

fn svg_open(out: &mut String, width: f64, height: f64) {
    let (w, h) = (num(width), num(height));
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="{FONT_FAMILY}" font-size="{TICK_SIZE}">"#
    );
    let _ = writeln!(out, r##"<rect width="{w}" height="{h}" fill="#ffffff"/>"##);
}

fn write_title(out: &mut String, cx: f64, title: &str) {
    if !title.is_empty() {
        write_text(
            out,
            (cx, 26.0),
            TITLE_SIZE,
            "middle",
            r#"font-weight="bold""#,
            &truncate(title, 80),
        );
    }
}

fn write_text(out: &mut String, (x, y): (f64, f64), size: f64, anchor: &str, extra: &str, s: &str) {
    let sep = if extra.is_empty() { "" } else { " " };
    let _ = writeln!(
        out,
        r#"<text x="{}" y="{}" font-size="{}" text-anchor="{anchor}"{sep}{extra}>{}</text>"#,
        num(x),
        num(y),
        num(size),
        escape(s)
    );
}

fn write_line(
    out: &mut String,
    (x1, y1): (f64, f64),
    (x2, y2): (f64, f64),
    stroke: &str,
    width: f64,
    dash: &str,
) {
    let dash = if dash.is_empty() {
        String::new()
    } else {
        format!(r#" stroke-dasharray="{dash}""#)
    };
    let _ = writeln!(
        out,
        r#"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="{stroke}" stroke-width="{}"{dash}/>"#,
        num(x1),
        num(y1),
        num(x2),
        num(y2),
        num(width)
    );
}

fn write_frame(out: &mut String, f: &Frame) {
    let _ = writeln!(
        out,
        r##"<rect class="frame" x="{}" y="{}" width="{}" height="{}" fill="none" stroke="#000000" stroke-width="1"/>"##,
        num(f.left),
        num(f.top),
        num(f.width()),
        num(f.bottom - f.top)
    );
}

fn write_empty(out: &mut String, f: &Frame, x_label: &str, y_label: &str) {
    write_frame(out, f);
    write_text(
        out,
        ((f.left + f.right) / 2.0, (f.top + f.bottom) / 2.0 + 5.0),
        14.0,
        "middle",
        &format!(r#"class="no-data" fill="{MUTED_COLOUR}""#),
        "no data",
    );
    write_axis_labels(out, f, x_label, y_label);
}

fn write_axis_labels(out: &mut String, f: &Frame, x_label: &str, y_label: &str) {
    if !x_label.is_empty() {
        write_text(
            out,
            ((f.left + f.right) / 2.0, HEIGHT - 14.0),
            LABEL_SIZE,
            "middle",
            "",
            &truncate(x_label, 80),
        );
    }
    if !y_label.is_empty() {
        let (x, y) = (18.0, (f.top + f.bottom) / 2.0);
        write_text(
            out,
            (x, y),
            LABEL_SIZE,
            "middle",
            &format!(r#"transform="rotate(-90 {} {})""#, num(x), num(y)),
            &truncate(y_label, 45),
        );
    }
}

fn write_x_grid(out: &mut String, f: &Frame, axis: &Axis, sx: &Scale) {
    for &t in &axis.ticks {
        let x = sx.map(t);
        write_line(out, (x, f.top), (x, f.bottom), GRID_COLOUR, 1.0, "");
    }
}

fn write_y_grid(out: &mut String, f: &Frame, axis: &Axis, sy: &Scale) {
    for &t in &axis.ticks {
        let y = sy.map(t);
        write_line(out, (f.left, y), (f.right, y), GRID_COLOUR, 1.0, "");
    }
}

fn write_x_ticks(out: &mut String, f: &Frame, axis: &Axis, sx: &Scale, stride: usize) {
    for (i, (&t, label)) in axis.ticks.iter().zip(&axis.labels).enumerate() {
        let x = sx.map(t);
        let labelled = i % stride.max(1) == 0;
        let len = if labelled { 5.0 } else { 3.0 };
        write_line(out, (x, f.bottom), (x, f.bottom + len), "#000000", 1.0, "");
        if labelled {
            write_text(
                out,
                (x, f.bottom + 19.0),
                TICK_SIZE,
                "middle",
                r#"class="x-tick""#,
                label,
            );
        }
    }
}

fn write_y_ticks(out: &mut String, f: &Frame, axis: &Axis, sy: &Scale) {
    for (&t, label) in axis.ticks.iter().zip(&axis.labels) {
        let y = sy.map(t);
        write_line(out, (f.left - 5.0, y), (f.left, y), "#000000", 1.0, "");
        write_text(
            out,
            (f.left - 8.0, y + 0.35 * TICK_SIZE),
            TICK_SIZE,
            "end",
            r#"class="y-tick""#,
            label,
        );
    }
}

/// A pixel box `(x0, y0, x1, y1)` with `x0 <= x1`, `y0 <= y1`.
type Rect = (f64, f64, f64, f64);

fn overlap(a: &Rect, b: &Rect) -> f64 {
    let w = (a.2.min(b.2) - a.0.max(b.0)).max(0.0);
    let h = (a.3.min(b.3) - a.1.max(b.1)).max(0.0);
    w * h
}

/// Covers the segment `a`-`b` with small boxes about 3 px apart (a point if `a == b`).
fn push_segment(boxes: &mut Vec<Rect>, a: (f64, f64), b: (f64, f64)) {
    let len = (b.0 - a.0).hypot(b.1 - a.1);
    let n = if len.is_finite() {
        ((len / 3.0).ceil() as usize).clamp(1, 400)
    } else {
        1
    };
    for k in 0..=n {
        let t = k as f64 / n as f64;
        let (x, y) = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
        boxes.push((x - 1.5, y - 1.5, x + 1.5, y + 1.5));
    }
}

/// Extends a linear range by 2 % at an end where a reference line lies, so that the line
/// does not merge with the frame.
fn headroom(lo: f64, hi: f64, refs: &[Reference]) -> (f64, f64) {
    let pad = (hi / 2.0 - lo / 2.0) * 0.04;
    let at = |end: f64| refs.iter().any(|r| r.value == end);
    let lo = if at(lo) { lo - pad } else { lo };
    let hi = if at(hi) { hi + pad } else { hi };
    (lo.max(-f64::MAX), hi.min(f64::MAX))
}

/// Draws the dashed reference lines over the data, each label at whichever end of its line,
/// above or below it, covers the least data (`obstacles`) and, first of all, does not cover
/// an earlier label.
fn write_references(
    out: &mut String,
    f: &Frame,
    refs: &[Reference],
    sy: &Scale,
    ok: impl Fn(&f64) -> bool,
    obstacles: &[Rect],
) {
    let mut placed: Vec<Rect> = Vec::new();
    for r in refs.iter().filter(|r| ok(&r.value)) {
        let y = sy.map(r.value);
        let _ = writeln!(
            out,
            r#"<line class="reference" x1="{}" y1="{y}" x2="{}" y2="{y}" stroke="{REF_COLOUR}" stroke-width="1.3" stroke-dasharray="6 4"/>"#,
            num(f.left),
            num(f.right),
            y = num(y)
        );
        if r.label.is_empty() {
            continue;
        }
        let label = truncate(&r.label, 40);
        let w = text_width(&label, NOTE_SIZE);
        let above = y - 4.0;
        let below = y + NOTE_SIZE + 2.0;
        let mut candidates: Vec<(f64, f64, &str)> = Vec::new();
        for baseline in [above, below] {
            if baseline - NOTE_SIZE >= f.top && baseline + 3.0 <= f.bottom {
                candidates.push((f.right - 5.0, baseline, "end"));
                candidates.push((f.left + 5.0, baseline, "start"));
            }
        }
        if candidates.is_empty() {
            candidates.push((f.right - 5.0, above, "end"));
        }
        let boxed = |&(x, baseline, anchor): &(f64, f64, &str)| -> Rect {
            let x0 = if anchor == "end" { x - w } else { x };
            (
                x0 - 2.0,
                baseline - NOTE_SIZE + 1.0,
                x0 + w + 2.0,
                baseline + 3.0,
            )
        };
        let mut best = candidates[0];
        let mut best_cost = f64::INFINITY;
        for c in &candidates {
            let b = boxed(c);
            let on_labels: f64 = placed.iter().map(|o| overlap(&b, o)).sum();
            let on_data: f64 = obstacles.iter().map(|o| overlap(&b, o)).sum();
            let cost = 1e6 * on_labels + on_data;
            if cost < best_cost {
                best_cost = cost;
                best = *c;
            }
        }
        let b = boxed(&best);
        placed.push(b);
        let _ = writeln!(
            out,
            r##"<rect x="{}" y="{}" width="{}" height="{}" fill="#ffffff" fill-opacity="0.85"/>"##,
            num(b.0),
            num(b.1),
            num(b.2 - b.0),
            num(b.3 - b.1)
        );
        write_text(
            out,
            (best.0, best.1),
            NOTE_SIZE,
            best.2,
            &format!(r#"class="reference-label" fill="{REF_COLOUR}""#),
            &label,
        );
    }
}

/// The `d` of a line through the usable points: a new subpath (`M`) after every skipped point;
/// a subpath of a single point becomes a dot (zero-length segment with round caps).
fn line_path(
    points: &[(f64, f64)],
    step: bool,
    sx: &Scale,
    sy: &Scale,
    usable: impl Fn((f64, f64)) -> bool,
) -> String {
    let mut d = String::new();
    let mut run = 0usize;
    for &p in points {
        if !usable(p) {
            if run == 1 {
                d.push_str(" h0");
            }
            run = 0;
            continue;
        }
        let (x, y) = (num(sx.map(p.0)), num(sy.map(p.1)));
        let sep = if d.is_empty() { "" } else { " " };
        let _ = match (run, step) {
            (0, _) => write!(d, "{sep}M{x},{y}"),
            (_, true) => write!(d, " H{x} V{y}"),
            (_, false) => write!(d, " L{x},{y}"),
        };
        run += 1;
    }
    if run == 1 {
        d.push_str(" h0");
    }
    d
}

/// Appends the marker of series `index` (circle, square, triangle, diamond) at `(x, y)`.
fn marker_path(d: &mut String, index: usize, x: f64, y: f64, r: f64) {
    let _ = match index % 4 {
        0 => write!(
            d,
            "M{},{} a{r},{r} 0 1,0 {},0 a{r},{r} 0 1,0 {},0 Z ",
            num(x - r),
            num(y),
            num(2.0 * r),
            num(-2.0 * r),
            r = num(r)
        ),
        1 => {
            let s = r * 0.9;
            write!(
                d,
                "M{},{} h{w} v{w} h-{w} Z ",
                num(x - s),
                num(y - s),
                w = num(2.0 * s)
            )
        }
        2 => {
            let s = r * 1.2;
            write!(
                d,
                "M{},{} L{},{} L{},{} Z ",
                num(x),
                num(y - s),
                num(x + s),
                num(y + s * 0.75),
                num(x - s),
                num(y + s * 0.75)
            )
        }
        _ => {
            let s = r * 1.25;
            write!(
                d,
                "M{},{} L{},{} L{},{} L{},{} Z ",
                num(x),
                num(y - s),
                num(x + s),
                num(y),
                num(x),
                num(y + s),
                num(x - s),
                num(y)
            )
        }
    };
}

#[derive(Debug, Clone, Copy)]
enum Symbol {
    Series(Mark),
    Swatch,
}

#[derive(Debug, Clone, Copy)]
struct LegendEntry<'a> {
    name: &'a str,
    index: usize,
    symbol: Symbol,
}

/// Characters of a legend name that fit in the widest legend.
const LEGEND_CHARS: usize = ((LEGEND_MAX_WIDTH - LEGEND_PAD) / (LEGEND_SIZE * CHAR_EM)) as usize;
/// Legend width beside its text: gap to the plot, symbol, gap to the text, right margin.
const LEGEND_PAD: f64 = 12.0 + 30.0 + 14.0;

/// Width reserved right of the plot area for a legend of these names.
fn legend_width<'a>(names: impl Iterator<Item = &'a str>) -> f64 {
    let w = names
        .map(|n| text_width(&truncate(n, LEGEND_CHARS), LEGEND_SIZE))
        .fold(0.0, f64::max);
    (w + LEGEND_PAD).clamp(80.0, LEGEND_MAX_WIDTH)
}

/// The legend, right of the plot area, top-aligned with it.
fn write_legend(out: &mut String, f: &Frame, entries: &[LegendEntry<'_>]) {
    let x = f.right + 12.0;
    let capacity = (((f.bottom - f.top) / LEGEND_ROW) as usize).max(1);
    let shown = if entries.len() > capacity {
        capacity - 1
    } else {
        entries.len()
    };
    out.push_str("<g class=\"legend\">\n");
    for (row, e) in entries.iter().take(shown).enumerate() {
        let cy = f.top + 8.0 + LEGEND_ROW * row as f64;
        let colour = colour(e.index);
        match e.symbol {
            Symbol::Swatch => {
                let _ = writeln!(
                    out,
                    r#"<rect x="{}" y="{}" width="14" height="11" fill="{colour}"/>"#,
                    num(x + 5.0),
                    num(cy - 5.5)
                );
            }
            Symbol::Series(mark) => {
                if mark.has_line() {
                    let _ = writeln!(
                        out,
                        r#"<line x1="{}" y1="{y}" x2="{}" y2="{y}" stroke="{colour}" stroke-width="1.8"{}/>"#,
                        num(x),
                        num(x + 24.0),
                        dash_attr(e.index),
                        y = num(cy)
                    );
                }
                if mark.has_markers() {
                    let mut d = String::new();
                    marker_path(&mut d, e.index, x + 12.0, cy, MARKER_RADIUS);
                    let _ = writeln!(
                        out,
                        r##"<path d="{}" fill="{colour}" stroke="#ffffff" stroke-width="0.6"/>"##,
                        d.trim_end()
                    );
                }
            }
        }
        write_text(
            out,
            (x + 30.0, cy + 0.35 * LEGEND_SIZE),
            LEGEND_SIZE,
            "start",
            "",
            &truncate(e.name, LEGEND_CHARS),
        );
    }
    if shown < entries.len() {
        let cy = f.top + 8.0 + LEGEND_ROW * shown as f64;
        write_text(
            out,
            (x, cy + 0.35 * LEGEND_SIZE),
            LEGEND_SIZE,
            "start",
            &format!(r#"fill="{MUTED_COLOUR}""#),
            &format!("+{} more", entries.len() - shown),
        );
    }
    out.push_str("</g>\n");
}

/// How category names are set under their bands: horizontal when they fit, else rotated.
#[derive(Debug, Clone, Copy)]
struct CategoryLabels {
    rotated: bool,
    max_chars: usize,
    /// The bottom margin these labels (and the axis label, if any) need.
    bottom: f64,
}

impl CategoryLabels {
    fn fit(names: &[String], band: f64, axis_label: bool) -> Self {
        let widest = names
            .iter()
            .map(|n| text_width(n, TICK_SIZE))
            .fold(0.0, f64::max);
        let extra = if axis_label { 22.0 } else { 0.0 };
        if widest <= band - 4.0 {
            return Self {
                rotated: false,
                max_chars: usize::MAX,
                bottom: BOTTOM.max(34.0 + extra),
            };
        }
        let max_chars = 22;
        let (sin, cos) = ROTATE_DEG.to_radians().sin_cos();
        let w = widest.min(text_width(&"m".repeat(max_chars), TICK_SIZE));
        Self {
            rotated: true,
            max_chars,
            bottom: (18.0 + w * sin + TICK_SIZE * cos + extra).max(BOTTOM),
        }
    }

    fn write(&self, out: &mut String, name: &str, cx: f64, bottom: f64) {
        let name = truncate(name, self.max_chars);
        if self.rotated {
            let (x, y) = (cx + 4.0, bottom + 14.0);
            write_text(
                out,
                (x, y),
                TICK_SIZE,
                "end",
                &format!(
                    r#"class="category" transform="rotate(-{ROTATE_DEG} {} {})""#,
                    num(x),
                    num(y)
                ),
                &name,
            );
        } else {
            write_text(
                out,
                (cx, bottom + 19.0),
                TICK_SIZE,
                "middle",
                r#"class="category""#,
                &name,
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Small helpers
// ---------------------------------------------------------------------------------------------

fn colour(index: usize) -> &'static str {
    PALETTE[index % PALETTE.len()]
}

/// Dash pattern for series `index`: solid for the first eight, then cycling patterns.
fn dash_attr(index: usize) -> String {
    let dash = DASHES[(index / PALETTE.len()) % DASHES.len()];
    if dash.is_empty() {
        String::new()
    } else {
        format!(r#" stroke-dasharray="{dash}""#)
    }
}

/// White (`t = 0`) to Okabe–Ito blue (`t = 1`).
fn shade(t: f64) -> String {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mix = |to: f64| (255.0 + (to - 255.0) * t).round() as u8;
    format!("#{:02x}{:02x}{:02x}", mix(0.0), mix(114.0), mix(178.0))
}

/// Estimated rendered width of `s` at font size `size`.
fn text_width(s: &str, size: f64) -> f64 {
    s.chars().count() as f64 * size * CHAR_EM
}

/// `s` cut to `max` characters, with an ellipsis when cut.
fn truncate(s: &str, max: usize) -> String {
    if s.chars().count() <= max {
        return s.to_string();
    }
    let mut t: String = s.chars().take(max.saturating_sub(1)).collect();
    t.push('…');
    t
}

/// A pixel coordinate: two decimals, trailing zeros trimmed, never `-0`, `0` if non-finite.
fn num(v: f64) -> String {
    if !v.is_finite() {
        return "0".to_string();
    }
    trim_zeros(&format!("{v:.2}"))
}

/// `v` with exactly `decimals` decimals, never `-0`.
fn fixed(v: f64, decimals: usize) -> String {
    unsign_zero(format!("{v:.decimals$}"))
}

fn trim_zeros(s: &str) -> String {
    let t = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    };
    unsign_zero(t.to_string())
}

fn unsign_zero(s: String) -> String {
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => s,
    }
}

/// Escapes XML text and attribute content (`& < > " '`) and drops the control characters
/// XML 1.0 forbids.
fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\t' | '\n' | '\r' => out.push(' '),
            c if c.is_control() => {}
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Checks that `svg` is one well-formed element tree: every start tag closed in order,
    /// self-closing tags allowed, attributes quoted, text free of raw `<` and of `&` that does
    /// not start an entity. Returns the element names in document order.
    fn check_xml(svg: &str) -> Vec<String> {
        let mut stack: Vec<String> = Vec::new();
        let mut names = Vec::new();
        let mut roots = 0;
        let mut rest = svg;
        while let Some(open) = rest.find('<') {
            check_text(&rest[..open]);
            rest = &rest[open..];
            let close = rest.find('>').expect("unterminated tag");
            let tag = &rest[1..close];
            rest = &rest[close + 1..];
            if let Some(name) = tag.strip_prefix('/') {
                let top = stack.pop().expect("close tag without open tag");
                assert_eq!(top, name.trim(), "mismatched close tag");
                continue;
            }
            assert!(!tag.starts_with('?') && !tag.starts_with('!'), "{tag}");
            let self_closing = tag.ends_with('/');
            let body = tag.trim_end_matches('/');
            let name: String = body
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '-' || *c == ':')
                .collect();
            assert!(!name.is_empty(), "empty tag name in <{tag}>");
            check_attributes(&body[name.len()..]);
            if stack.is_empty() {
                roots += 1;
            }
            names.push(name.clone());
            if !self_closing {
                stack.push(name);
            }
        }
        check_text(rest);
        assert!(rest.trim().is_empty(), "text after the root");
        assert!(stack.is_empty(), "unclosed tags {stack:?}");
        assert_eq!(roots, 1, "exactly one root element");
        names
    }

    fn check_text(text: &str) {
        assert!(!text.contains('>'), "raw > in text {text:?}");
        let mut parts = text.split('&');
        parts.next();
        for p in parts {
            let entity = p.split(';').next().unwrap_or("");
            assert!(
                ["amp", "lt", "gt", "quot", "apos"].contains(&entity) && p.contains(';'),
                "bad entity in {text:?}"
            );
        }
    }

    fn check_attributes(mut s: &str) {
        loop {
            s = s.trim_start();
            if s.is_empty() {
                return;
            }
            let eq = s.find('=').expect("attribute without value");
            let name = &s[..eq];
            assert!(
                !name.is_empty()
                    && name
                        .chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == ':'),
                "bad attribute name {name:?}"
            );
            s = &s[eq + 1..];
            assert!(s.starts_with('"'), "unquoted attribute {name}");
            let end = s[1..].find('"').expect("unterminated attribute") + 1;
            let value = &s[1..end];
            assert!(!value.contains('<'), "raw < in attribute");
            check_text(value);
            s = &s[end + 1..];
        }
    }

    /// The values of attribute `attr` of every element carrying `class="{class}"`.
    fn attr_of_class(svg: &str, class: &str, attr: &str) -> Vec<String> {
        let marker = format!(r#"class="{class}""#);
        svg.lines()
            .filter(|l| l.contains(&marker))
            .filter_map(|l| {
                let key = format!(r#" {attr}=""#);
                let start = l.find(&key)? + key.len();
                let end = l[start..].find('"')? + start;
                Some(l[start..end].to_string())
            })
            .collect()
    }

    /// The texts of every `<text>` element carrying `class="{class}"`.
    fn texts_of_class(svg: &str, class: &str) -> Vec<String> {
        let marker = format!(r#"class="{class}""#);
        svg.lines()
            .filter(|l| l.starts_with("<text") && l.contains(&marker))
            .filter_map(|l| {
                let start = l.find('>')? + 1;
                let end = l.rfind("</text>")?;
                Some(l[start..end].to_string())
            })
            .collect()
    }

    fn is_nice_step(step: f64) -> bool {
        let k = step.log10().floor();
        let m = step / 10f64.powf(k);
        [1.0, 2.0, 5.0, 10.0].iter().any(|n| (m - n).abs() < 1e-9)
    }

    fn sample_line_chart() -> LineChart {
        let a: Vec<(f64, f64)> = (0..20)
            .map(|i| (i as f64, (i as f64 * 0.4).sin() * 5.0))
            .collect();
        let b: Vec<(f64, f64)> = (0..20).map(|i| (i as f64, 0.3 * i as f64)).collect();
        LineChart::new("Force <F> & \"torque\"", "time (s)", "force (N)")
            .series(Series::line("sine", a))
            .series(Series::line_points("ramp", b))
            .reference(4.0, "F_max = 4 N")
    }

    #[test]
    fn nice_ticks_are_1_2_5_steps_that_cover_the_range() {
        let cases = [
            (0.0, 1.0, 5),
            (3.0, 97.0, 5),
            (-0.37, 0.52, 6),
            (0.001, 0.0093, 4),
            (1234.0, 98765.0, 7),
            (-5e-7, -1e-7, 5),
            (0.1, 0.7, 6),
            (17.0, 17.4, 3),
            (-1e300, 1e300, 5),
        ];
        for (lo, hi, target) in cases {
            let t = nice_ticks(lo, hi, target);
            assert!(t.len() >= 2, "{lo} {hi}: {t:?}");
            let step = t[1] - t[0];
            assert!(is_nice_step(step), "step {step} of {t:?}");
            for w in t.windows(2) {
                assert!(((w[1] - w[0]) - step).abs() <= step * 1e-9, "{t:?}");
            }
            let tol = (hi - lo).abs() * 1e-9;
            assert!(t[0] <= lo + tol && *t.last().unwrap() >= hi - tol, "{t:?}");
            // One step beyond the range at most on each side.
            assert!(t[0] > lo - step && *t.last().unwrap() < hi + step, "{t:?}");
            let n = t.len() as f64;
            let target = target as f64;
            assert!(
                n >= target / 2.0 && n <= target * 2.0 + 1.0,
                "{n} for {target}"
            );
        }
    }

    #[test]
    fn nice_ticks_give_clean_decimals_and_exact_values() {
        assert_eq!(nice_ticks(0.0, 1.0, 5), vec![0.0, 0.2, 0.4, 0.6, 0.8, 1.0]);
        assert_eq!(
            nice_ticks(0.1, 0.7, 7),
            vec![0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]
        );
        assert_eq!(nice_ticks(97.0, 3.0, 5), nice_ticks(3.0, 97.0, 5));
        let labels = Axis::linear(0.0, 0.9, 9).labels;
        assert_eq!(labels[3], "0.3");
        assert!(labels.iter().all(|l| l.len() <= 4), "{labels:?}");
        assert_eq!(
            Axis::linear(-2.0, 2.0, 5).labels,
            ["-2", "-1", "0", "1", "2"]
        );
        assert_eq!(Axis::linear(0.0, 2e-5, 5).labels[1], "5e-6");
    }

    #[test]
    fn nice_ticks_pad_degenerate_ranges_and_refuse_non_finite() {
        let t = nice_ticks(5.0, 5.0, 5);
        assert!(
            t.len() >= 2 && t[0] < 5.0 && *t.last().unwrap() > 5.0,
            "{t:?}"
        );
        let t = nice_ticks(0.0, 0.0, 5);
        assert!(t[0] <= -1.0 && *t.last().unwrap() >= 1.0, "{t:?}");
        assert!(nice_ticks(f64::NAN, 1.0, 5).is_empty());
        assert!(nice_ticks(0.0, f64::INFINITY, 5).is_empty());
        assert!(nice_ticks(0.0, 1.0, 0).len() >= 2);
    }

    #[test]
    fn log_axis_spans_decades() {
        let a = Axis::log(0.03, 250.0);
        assert_eq!(a.domain, (0.01, 1000.0));
        assert_eq!(a.labels, ["0.01", "0.1", "1", "10", "100", "1000"]);
        let narrow = Axis::log(2.0, 30.0);
        assert_eq!(narrow.labels, ["1", "2", "5", "10", "20", "50", "100"]);
        let single = Axis::log(100.0, 100.0);
        assert!(single.domain.0 < 100.0 && single.domain.1 > 100.0);
        let wide = Axis::log(1e-12, 1e12);
        assert!(wide.ticks.len() <= 10, "{:?}", wide.labels);
        assert_eq!(wide.labels[0], "1e-12");
    }

    #[test]
    fn scale_maps_domain_ends_to_pixel_ends() {
        let s = Scale::new((-2.0, 8.0), (70.0, 620.0), false);
        assert_eq!(s.map(-2.0), 70.0);
        assert_eq!(s.map(8.0), 620.0);
        assert!((s.map(3.0) - 345.0).abs() < 1e-9);
        // Inverted y range: larger values go up.
        let y = Scale::new((0.0, 10.0), (344.0, 44.0), false);
        assert_eq!(y.map(0.0), 344.0);
        assert_eq!(y.map(10.0), 44.0);
        assert!(y.map(7.0) < y.map(6.0));
        let log = Scale::new((1.0, 1000.0), (0.0, 300.0), true);
        assert!((log.map(10.0) - 100.0).abs() < 1e-9);
        assert!((log.map(1000.0) - 300.0).abs() < 1e-9);
        // Degenerate or non-finite input never yields NaN.
        let flat = Scale::new((1.0, 1.0), (0.0, 100.0), false);
        assert_eq!(flat.map(1.0), 50.0);
        assert_eq!(log.map(-1.0), 150.0);
        let huge = Scale::new((-f64::MAX, f64::MAX), (0.0, 100.0), false);
        assert!((huge.map(0.0) - 50.0).abs() < 1e-9);
    }

    #[test]
    fn chart_points_land_on_plot_edges() {
        // Data spanning the axis range: the first marker's circle starts r left of the frame's
        // left edge at its bottom, the last one ends r right of its right edge.
        let chart = LineChart::new("t", "x", "y").series(Series::scatter(
            "s",
            vec![(0.0, 0.0), (5.0, 2.0), (10.0, 10.0)],
        ));
        let svg = chart.to_svg();
        let frame_x: f64 = attr_of_class(&svg, "frame", "x")[0].parse().unwrap();
        let frame_w: f64 = attr_of_class(&svg, "frame", "width")[0].parse().unwrap();
        let frame_y: f64 = attr_of_class(&svg, "frame", "y")[0].parse().unwrap();
        let frame_h: f64 = attr_of_class(&svg, "frame", "height")[0].parse().unwrap();
        let d = &attr_of_class(&svg, "series-markers", "d")[0];
        let starts: Vec<(f64, f64)> = d
            .split('M')
            .skip(1)
            .map(|seg| {
                let xy = seg.split_whitespace().next().unwrap();
                let (x, y) = xy.split_once(',').unwrap();
                (x.parse().unwrap(), y.parse().unwrap())
            })
            .collect();
        let r = MARKER_RADIUS;
        assert!(
            (starts[0].0 + r - frame_x).abs() < 0.01,
            "{starts:?} {frame_x}"
        );
        assert!((starts[0].1 - (frame_y + frame_h)).abs() < 0.01);
        assert!((starts[2].0 + r - (frame_x + frame_w)).abs() < 0.01);
        assert!((starts[2].1 - frame_y).abs() < 0.01);
        assert_eq!(texts_of_class(&svg, "y-tick").last().unwrap(), "10");
        // A reference line at the top of the range gets headroom instead of merging with the
        // frame: the axis goes on to the next tick and y = 10 sits at 10 / top of the height.
        let svg = chart.reference(10.0, "bound").to_svg();
        let top: f64 = texts_of_class(&svg, "y-tick")
            .last()
            .unwrap()
            .parse()
            .unwrap();
        assert!(top > 10.0, "{top}");
        let d = &attr_of_class(&svg, "series-markers", "d")[0];
        let last = d
            .rsplit('M')
            .next()
            .unwrap()
            .split_whitespace()
            .next()
            .unwrap();
        let y: f64 = last.split_once(',').unwrap().1.parse().unwrap();
        let expected = frame_y + frame_h * (1.0 - 10.0 / top);
        assert!((y - expected).abs() < 0.01, "{y} vs {expected}");
    }

    #[test]
    fn text_is_xml_escaped() {
        assert_eq!(escape(r#"a&b<c>d"e'f"#), "a&amp;b&lt;c&gt;d&quot;e&apos;f");
        assert_eq!(escape("x\u{0}y\tz"), "xy z");
        let svg = sample_line_chart().to_svg();
        assert!(svg.contains("Force &lt;F&gt; &amp; &quot;torque&quot;"));
        assert!(!svg.contains("<F>"));
        check_xml(&svg);
        let m = Matrix::new("<m>", "r&", "c'", ["<a>"], ["\"b\""], vec![vec![1.0]]);
        let svg = m.to_svg();
        check_xml(&svg);
        assert!(svg.contains("&lt;a&gt;") && svg.contains("&quot;b&quot;"));
    }

    #[test]
    fn nan_breaks_a_line_into_two_segments() {
        let pts = vec![
            (0.0, 1.0),
            (1.0, 2.0),
            (2.0, f64::NAN),
            (3.0, 3.0),
            (f64::INFINITY, 1.0),
            (4.0, 2.0),
            (5.0, 1.0),
        ];
        let svg = LineChart::new("t", "x", "y")
            .series(Series::line("s", pts))
            .to_svg();
        let d = attr_of_class(&svg, "series-line", "d");
        assert_eq!(d.len(), 1);
        // Three runs: [0,1], [3] (a dot) and [4,5].
        assert_eq!(d[0].matches('M').count(), 3, "{}", d[0]);
        assert_eq!(d[0].matches('L').count(), 2, "{}", d[0]);
        assert_eq!(d[0].matches("h0").count(), 1, "{}", d[0]);
        assert!(!svg.contains("NaN") && !svg.contains("inf"));
        check_xml(&svg);
    }

    #[test]
    fn step_series_draws_a_staircase() {
        let svg = LineChart::new("t", "x", "y")
            .series(Series::step("s", vec![(0.0, 0.0), (1.0, 1.0), (2.0, 0.5)]))
            .to_svg();
        let d = &attr_of_class(&svg, "series-line", "d")[0];
        assert_eq!(d.matches('H').count(), 2, "{d}");
        assert_eq!(d.matches('V').count(), 2, "{d}");
        assert!(!d.contains('L'));
    }

    #[test]
    fn log_y_drops_non_positive_points() {
        let svg = LineChart::new("t", "x", "y")
            .series(Series::line(
                "s",
                vec![
                    (0.0, 1.0),
                    (1.0, 10.0),
                    (2.0, 0.0),
                    (3.0, -5.0),
                    (4.0, 100.0),
                ],
            ))
            .reference(-1.0, "never drawn")
            .log_scale_y()
            .to_svg();
        let d = &attr_of_class(&svg, "series-line", "d")[0];
        assert_eq!(d.matches('M').count(), 2, "{d}");
        assert!(!svg.contains("never drawn"));
        assert_eq!(
            texts_of_class(&svg, "y-tick"),
            ["1", "2", "5", "10", "20", "50", "100"]
        );
        check_xml(&svg);
    }

    #[test]
    fn empty_charts_render_no_data() {
        let empty = LineChart::new("Empty", "x", "y");
        let all_nan = LineChart::new("NaN", "x", "y")
            .series(Series::line("a", vec![(f64::NAN, 1.0), (2.0, f64::NAN)]))
            .series(Series::line("b", vec![]));
        let log_negative = LineChart::new("Log", "x", "y")
            .series(Series::line("a", vec![(1.0, -1.0)]))
            .log_scale_y();
        let bars = BarChart::new("Bars", "N", ["a", "b"]).group(BarGroup::new("g", vec![f64::NAN]));
        let no_categories =
            BarChart::new("Bars", "N", Vec::<String>::new()).group(BarGroup::new("g", vec![1.0]));
        let matrix = Matrix::new("M", "r", "c", Vec::<String>::new(), ["x"], vec![]);
        let grid = Grid::new("G", 2);
        for svg in [
            empty.to_svg(),
            all_nan.to_svg(),
            log_negative.to_svg(),
            bars.to_svg(),
            no_categories.to_svg(),
            matrix.to_svg(),
            grid.to_svg(),
        ] {
            assert_eq!(texts_of_class(&svg, "no-data"), ["no data"], "{svg}");
            assert!(svg.contains(r#"class="frame""#));
            check_xml(&svg);
        }
    }

    #[test]
    fn single_point_and_flat_series_get_padded_axes() {
        for pts in [
            vec![(3.0, 7.0)],
            vec![(1.0, 2.0), (5.0, 2.0)],
            vec![(0.0, 0.0)],
        ] {
            let svg = LineChart::new("t", "x", "y")
                .series(Series::scatter("s", pts.clone()))
                .to_svg();
            check_xml(&svg);
            let ys = texts_of_class(&svg, "y-tick");
            let xs = texts_of_class(&svg, "x-tick");
            assert!(ys.len() >= 2 && xs.len() >= 2, "{ys:?} {xs:?}");
            let lo: f64 = ys[0].parse().unwrap();
            let hi: f64 = ys.last().unwrap().parse().unwrap();
            assert!(lo < pts[0].1 && hi > pts[0].1, "{ys:?}");
            assert!(!svg.contains("NaN"));
        }
    }

    #[test]
    fn tick_labels_are_clean_and_do_not_overlap() {
        let svg = LineChart::new("t", "x", "y")
            .series(Series::line(
                "s",
                (0..=30)
                    .map(|i| (i as f64 * 0.1, i as f64 * 0.01))
                    .collect(),
            ))
            .to_svg();
        for label in texts_of_class(&svg, "y-tick")
            .iter()
            .chain(&texts_of_class(&svg, "x-tick"))
        {
            assert!(label.len() <= 5, "{label}");
        }
        // Wide labels: the x axis thins out its ticks until the labels fit.
        let chart = LineChart::new("t", "x", "y").series(Series::line(
            "s",
            vec![(1_234_567.0, 0.0), (1_234_567.9, 1.0)],
        ));
        let svg = chart.to_svg();
        let xs: Vec<f64> = attr_of_class(&svg, "x-tick", "x")
            .iter()
            .map(|x| x.parse().unwrap())
            .collect();
        let labels = texts_of_class(&svg, "x-tick");
        for (i, w) in xs.windows(2).enumerate() {
            let need =
                (text_width(&labels[i], TICK_SIZE) + text_width(&labels[i + 1], TICK_SIZE)) / 2.0;
            assert!(w[1] - w[0] >= need, "{labels:?} at {xs:?}");
        }
    }

    #[test]
    fn legend_only_with_several_series_and_right_of_the_plot() {
        let one = LineChart::new("t", "x", "y")
            .series(Series::line("only", vec![(0.0, 0.0), (1.0, 1.0)]))
            .to_svg();
        assert!(!one.contains("legend"));
        let two = sample_line_chart().to_svg();
        assert!(two.contains(r#"<g class="legend">"#));
        let frame_x: f64 = attr_of_class(&two, "frame", "x")[0].parse().unwrap();
        let frame_w: f64 = attr_of_class(&two, "frame", "width")[0].parse().unwrap();
        let legend = &two[two.find(r#"<g class="legend">"#).unwrap()..];
        let first_x: f64 = legend
            .split(r#"x=""#)
            .nth(1)
            .and_then(|s| s.split('"').next())
            .unwrap()
            .parse()
            .unwrap();
        assert!(first_x > frame_x + frame_w, "{first_x}");
        let bars_one = BarChart::new("t", "y", ["a"])
            .group(BarGroup::new("g", vec![1.0]))
            .to_svg();
        assert!(!bars_one.contains("legend"));
    }

    #[test]
    fn bar_heights_are_proportional_to_values() {
        let chart = BarChart::new("Peak force", "force (N)", ["free", "tilted", "offset"])
            .group(BarGroup::new("MSP", vec![2.0, 4.0, 8.0]))
            .group(BarGroup::new("spiral", vec![3.0, f64::NAN]).with_errors(vec![0.5, 1.0]))
            .reference(10.0, "10 N");
        let svg = chart.to_svg();
        check_xml(&svg);
        let heights: Vec<f64> = attr_of_class(&svg, "bar", "height")
            .iter()
            .map(|h| h.parse().unwrap())
            .collect();
        // 3 MSP bars + 1 spiral bar (NaN and missing values draw nothing).
        assert_eq!(heights.len(), 4, "{heights:?}");
        assert!((heights[1] / heights[0] - 2.0).abs() < 0.01, "{heights:?}");
        assert!((heights[2] / heights[0] - 4.0).abs() < 0.01, "{heights:?}");
        assert!((heights[3] / heights[0] - 1.5).abs() < 0.01, "{heights:?}");
        // Bars stand on the zero line at the bottom of the frame.
        let ys: Vec<f64> = attr_of_class(&svg, "bar", "y")
            .iter()
            .map(|y| y.parse().unwrap())
            .collect();
        let bottom: f64 = attr_of_class(&svg, "frame", "y")[0].parse::<f64>().unwrap()
            + attr_of_class(&svg, "frame", "height")[0]
                .parse::<f64>()
                .unwrap();
        for (y, h) in ys.iter().zip(&heights) {
            assert!((y + h - bottom).abs() < 0.02, "{y} + {h} vs {bottom}");
        }
        assert_eq!(attr_of_class(&svg, "error-bar", "d").len(), 1);
        assert_eq!(
            texts_of_class(&svg, "category"),
            ["free", "tilted", "offset"]
        );
        assert!(svg.contains(r#"class="reference""#));
    }

    #[test]
    fn negative_bars_hang_from_zero() {
        let svg = BarChart::new("t", "y", ["a", "b"])
            .group(BarGroup::new("g", vec![-2.0, 4.0]))
            .to_svg();
        let ys: Vec<f64> = attr_of_class(&svg, "bar", "y")
            .iter()
            .map(|y| y.parse().unwrap())
            .collect();
        let hs: Vec<f64> = attr_of_class(&svg, "bar", "height")
            .iter()
            .map(|h| h.parse().unwrap())
            .collect();
        // The negative bar starts where the positive one ends: at the zero line.
        assert!((ys[0] - (ys[1] + hs[1])).abs() < 0.02);
        assert!((hs[1] / hs[0] - 2.0).abs() < 0.01);
    }

    #[test]
    fn long_category_labels_are_rotated() {
        let names = [
            "a very long condition name",
            "another long condition",
            "third one",
        ];
        let svg = BarChart::new("t", "y", names)
            .group(BarGroup::new("g", vec![1.0, 2.0, 3.0]))
            .to_svg();
        check_xml(&svg);
        assert_eq!(attr_of_class(&svg, "category", "transform").len(), 3);
    }

    #[test]
    fn matrix_cells_carry_their_values() {
        let m = Matrix::new(
            "Decisions",
            "true",
            "chosen",
            ["explore", "insert"],
            ["explore", "insert"],
            vec![vec![41.0, 3.0], vec![0.0, f64::NAN]],
        );
        let svg = m.to_svg();
        check_xml(&svg);
        assert_eq!(texts_of_class(&svg, "cell-value"), ["41", "3", "0", "n/a"]);
        let fills = attr_of_class(&svg, "cell", "fill");
        assert_eq!(fills[0], "#0072b2");
        assert_eq!(fills[2], "#ffffff");
        // Ragged rows: missing cells are n/a, not a panic.
        let ragged = Matrix::new("r", "", "", ["a", "b"], ["x", "y"], vec![vec![1.5]]);
        assert_eq!(
            texts_of_class(&ragged.to_svg(), "cell-value"),
            ["1.5", "n/a", "n/a", "n/a"]
        );
    }

    #[test]
    fn grid_places_panels_with_letters() {
        let grid = Grid::new("Figure 7", 2)
            .panel(sample_line_chart())
            .panel(BarChart::new("bars", "y", ["a"]).group(BarGroup::new("g", vec![1.0])))
            .panel(Matrix::new("m", "r", "c", ["a"], ["b"], vec![vec![2.0]]));
        let svg = grid.to_svg();
        check_xml(&svg);
        assert!(
            svg.starts_with(r#"<svg xmlns="http://www.w3.org/2000/svg" width="1280" height="832""#)
        );
        assert!(svg.contains("(a) Force") && svg.contains("(b) bars") && svg.contains("(c) m"));
        assert!(svg.contains(r#"<g transform="translate(640 32)">"#));
        assert!(svg.contains(r#"<g transform="translate(0 432)">"#));
        assert_eq!(panel_letter(25), "z");
        assert_eq!(panel_letter(26), "aa");
    }

    #[test]
    fn output_is_well_formed_and_deterministic() {
        let chart = sample_line_chart();
        let a = chart.to_svg();
        assert_eq!(a, chart.clone().to_svg());
        let names = check_xml(&a);
        assert_eq!(names[0], "svg");
        assert!(names.iter().any(|n| n == "path"));
        let bars = BarChart::new("b", "y", ["x", "y"])
            .group(BarGroup::new("g1", vec![1.0, 2.0]).with_errors(vec![0.1, 0.2]))
            .group(BarGroup::new("g2", vec![2.0, 1.0]));
        assert_eq!(bars.to_svg(), bars.clone().to_svg());
        check_xml(&bars.to_svg());
    }

    #[test]
    fn many_series_cycle_colours_and_truncate_the_legend() {
        let mut chart = LineChart::new("t", "x", "y");
        for i in 0..30 {
            let name = format!("series number {i} with a long descriptive name");
            chart = chart.series(Series::line(
                name,
                vec![(0.0, i as f64), (1.0, i as f64 + 1.0)],
            ));
        }
        let svg = chart.to_svg();
        check_xml(&svg);
        assert!(svg.contains("more</text>"));
        assert!(svg.contains(r#"stroke-dasharray="7 3""#));
        assert!(svg.contains('…'));
    }

    #[test]
    fn numbers_are_formatted_compactly() {
        assert_eq!(format_value(0.1 + 0.2), "0.3");
        assert_eq!(format_value(12.0), "12");
        assert_eq!(format_value(-0.0), "0");
        assert_eq!(format_value(2.5e-5), "2.5e-5");
        assert_eq!(format_value(3.0e7), "3e7");
        assert_eq!(format_value(f64::NAN), "n/a");
        assert_eq!(num(-0.001), "0");
        assert_eq!(num(12.5), "12.5");
        assert_eq!(fixed(-0.0001, 2), "0.00");
    }

    #[test]
    fn extreme_values_do_not_panic_or_leak_non_finite_numbers() {
        let pts = vec![(-f64::MAX, f64::MAX), (f64::MAX, -f64::MAX), (0.0, 1e-300)];
        for chart in [
            LineChart::new("t", "x", "y").series(Series::line_points("s", pts.clone())),
            LineChart::new("t", "x", "y")
                .series(Series::line_points("s", pts.clone()))
                .log_scale_y(),
            LineChart::new("t", "x", "y").series(Series::line("s", vec![(1e-320, 5e-324)])),
        ] {
            let svg = chart.to_svg();
            check_xml(&svg);
            assert!(!svg.contains("NaN") && !svg.contains("inf"), "{svg}");
        }
        let bars = BarChart::new("t", "y", ["a"])
            .group(BarGroup::new("g", vec![f64::MAX]).with_errors(vec![f64::MAX]));
        let svg = bars.to_svg();
        check_xml(&svg);
        assert!(!svg.contains("NaN") && !svg.contains("inf"));
    }

    #[test]
    fn reference_labels_avoid_data_and_each_other() {
        // Data hugs the right end just above the line: the label moves to the left end.
        let pts: Vec<(f64, f64)> = (0..=10)
            .map(|i| (i as f64, if i > 6 { 1.3 } else { 9.0 }))
            .collect();
        let svg = LineChart::new("t", "x", "y")
            .series(Series::line("s", pts))
            .reference(1.0, "bound")
            .include_y(0.0)
            .to_svg();
        let frame_x: f64 = attr_of_class(&svg, "frame", "x")[0].parse().unwrap();
        assert_eq!(
            attr_of_class(&svg, "reference-label", "text-anchor"),
            ["start"]
        );
        let x: f64 = attr_of_class(&svg, "reference-label", "x")[0]
            .parse()
            .unwrap();
        assert!((x - frame_x - 5.0).abs() < 0.01);
        // Two references a pixel apart: their labels take different places.
        let svg = LineChart::new("t", "x", "y")
            .series(Series::line("s", vec![(0.0, 0.0), (1.0, 100.0)]))
            .reference(50.0, "a")
            .reference(50.2, "b")
            .to_svg();
        let xs = attr_of_class(&svg, "reference-label", "x");
        let ys = attr_of_class(&svg, "reference-label", "y");
        assert_eq!(xs.len(), 2);
        assert!(xs[0] != xs[1] || ys[0] != ys[1], "{xs:?} {ys:?}");
    }

    /// Every number in the geometry attributes and path data of `svg`.
    fn coordinates(svg: &str) -> Vec<f64> {
        let mut out = Vec::new();
        for attr in ["x", "y", "x1", "y1", "x2", "y2", "width", "height", "d"] {
            let key = format!(r#" {attr}=""#);
            for part in svg.split(&key).skip(1) {
                let value = part.split('"').next().unwrap();
                out.extend(
                    value
                        .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e'))
                        .filter_map(|t| t.parse::<f64>().ok()),
                );
            }
        }
        out
    }

    /// A small deterministic generator (64-bit LCG), so the crate needs no dependencies.
    struct Lcg(u64);

    impl Lcg {
        fn next(&mut self) -> u64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            self.0 >> 11
        }

        fn below(&mut self, n: u64) -> u64 {
            self.next() % n
        }

        /// Mostly ordinary values, sometimes NaN, infinities, zero, tiny or huge ones.
        fn value(&mut self) -> f64 {
            match self.below(20) {
                0 => f64::NAN,
                1 => f64::INFINITY,
                2 => f64::NEG_INFINITY,
                3 => 0.0,
                4 => 1e-300,
                5 => -1e300,
                6 => f64::MAX,
                _ => {
                    (self.next() as f64 / (1u64 << 53) as f64 - 0.5)
                        * 10f64.powi(self.below(9) as i32 - 4)
                }
            }
        }
    }

    #[test]
    fn random_charts_stay_well_formed_and_finite() {
        let mut rng = Lcg(7);
        let marks = [Mark::Line, Mark::Points, Mark::LinePoints, Mark::Step];
        for case in 0..300 {
            let mut chart = LineChart::new(format!("case {case} <&>"), "x", "y");
            chart.log_y = rng.below(3) == 0;
            for s in 0..rng.below(4) {
                let n = rng.below(12) as usize;
                let pts = (0..n).map(|_| (rng.value(), rng.value())).collect();
                chart = chart.series(Series::new(
                    format!("s{s}"),
                    pts,
                    marks[rng.below(4) as usize],
                ));
            }
            for _ in 0..rng.below(3) {
                chart = chart.reference(rng.value(), "ref");
            }
            let groups = rng.below(3);
            let mut bars = BarChart::new("b", "y", ["a", "b", "c"]);
            for g in 0..groups {
                let values = (0..rng.below(4)).map(|_| rng.value()).collect();
                let errors = (0..3).map(|_| rng.value()).collect();
                bars = bars.group(BarGroup::new(format!("g{g}"), values).with_errors(errors));
            }
            let cells = (0..rng.below(4))
                .map(|_| (0..rng.below(4)).map(|_| rng.value()).collect())
                .collect();
            let matrix = Matrix::new("m", "r", "c", ["a", "b"], ["x", "y", "z"], cells);
            let grid = Grid::new("g", 2)
                .panel(chart.clone())
                .panel(bars.clone())
                .panel(matrix.clone());
            for svg in [
                chart.to_svg(),
                bars.to_svg(),
                matrix.to_svg(),
                grid.to_svg(),
            ] {
                check_xml(&svg);
                assert!(
                    !svg.contains("NaN") && !svg.contains("inf"),
                    "case {case}: {svg}"
                );
                for v in coordinates(&svg) {
                    assert!(
                        (-10.0..=2.0 * WIDTH + 10.0).contains(&v),
                        "case {case}: {v} in {}",
                        svg.lines()
                            .filter(|l| l.contains(&format!("{v}")))
                            .collect::<Vec<_>>()
                            .join("\n")
                    );
                }
            }
        }
    }
}
