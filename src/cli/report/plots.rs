//! The report's figures, drawn with plotters into both an SVG and a PNG.
//!
//! A [`Figure`] is a grid of [`Panel`]s sharing one categorical x axis (parameter values such
//! as N_pop = 20, 40, … or `half`, or domain names): each panel draws one [`Series`] per line
//! (a domain, or a planner) as means joined by lines with 95 % error bars. Categorical x keeps
//! log-spaced grids evenly spaced and allows values like `half`.
//!
//! Text needs a TrueType font: `$PLAHX_FONT`, else DejaVu Sans or Liberation Sans from the
//! usual system places (Debian: fonts-dejavu-core).

use super::stats::Series;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

pub struct Panel {
    pub title: String,
    pub y_label: String,
    pub series: Vec<Series>,
}

pub struct Figure {
    pub title: String,
    pub x_label: String,
    /// The x axis' categories, in order.
    pub categories: Vec<String>,
    pub panels: Vec<Panel>,
    /// Panels per row.
    pub columns: usize,
}

const FONT: &str = "sans-serif";

impl Figure {
    /// Pixels per panel: 480, or wider when the x axis' category names (13 px text, about
    /// 8 px a character) would otherwise run into each other.
    fn panel_width(&self) -> u32 {
        let longest = self
            .categories
            .iter()
            .map(|c| c.chars().count())
            .max()
            .unwrap_or(0) as u32;
        let axis_and_margins = 100;
        (self.categories.len() as u32 * (8 * longest + 16) + axis_and_margins).max(480)
    }
}

/// Registers a system font with plotters once; the error says where it looked.
fn font() -> Result<(), String> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        let mut candidates: Vec<PathBuf> = std::env::var_os("PLAHX_FONT")
            .map(PathBuf::from)
            .into_iter()
            .collect();
        candidates.extend(
            [
                "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
                "/usr/share/fonts/dejavu/DejaVuSans.ttf",
                "/usr/share/fonts/TTF/DejaVuSans.ttf",
                "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
                "/usr/share/fonts/liberation-sans/LiberationSans-Regular.ttf",
                "/Library/Fonts/Arial.ttf",
            ]
            .map(PathBuf::from),
        );
        let path =
            candidates.iter().find(|p| p.is_file()).ok_or_else(|| {
                format!(
                "no TrueType font for the figures; set PLAHX_FONT to a .ttf file (looked at {})",
                candidates.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
            )
            })?;
        let bytes =
            std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        // plotters keeps fonts for the process's lifetime.
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font(FONT, FontStyle::Normal, bytes)
            .map_err(|_| format!("{} is not a usable TrueType font", path.display()))
    })
    .clone()
}

/// Writes `stem.svg` and `stem.png`.
pub fn write(figure: &Figure, stem: &Path) -> Result<(), String> {
    font()?;
    let rows = figure.panels.len().div_ceil(figure.columns.max(1)).max(1);
    let size = (
        figure.panel_width() * figure.columns.max(1) as u32,
        60 + 340 * rows as u32,
    );
    let svg = stem.with_extension("svg");
    draw(
        SVGBackend::new(&svg, size).into_drawing_area(),
        figure,
        rows,
    )?;
    let png = stem.with_extension("png");
    draw(
        BitMapBackend::new(&png, size).into_drawing_area(),
        figure,
        rows,
    )
}

fn text<E: std::fmt::Display>(e: E) -> String {
    format!("drawing a figure: {e}")
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    f: &Figure,
    rows: usize,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(text)?;
    let root = root.titled(&f.title, (FONT, 24)).map_err(text)?;
    let areas = root.split_evenly((rows, f.columns.max(1)));
    for (area, panel) in areas.iter().zip(&f.panels) {
        panel_chart(area, f, panel)?;
    }
    root.present().map_err(text)
}

fn panel_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    f: &Figure,
    p: &Panel,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let n = f.categories.len().max(1);
    let (lo, hi) = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().flat_map(|(_, i)| [i.low, i.high]))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
            (a.min(y), b.max(y))
        });
    let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
    let pad = ((hi - lo) * 0.08).max(hi.abs() * 0.05).max(1e-6);
    let y = (if lo >= 0.0 {
        (lo - pad).max(0.0)
    } else {
        lo - pad
    })..(hi + pad);
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, (FONT, 17))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d((0..(n - 1).max(1)).into_segmented(), y)
        .map_err(text)?;
    let categories = &f.categories;
    let formatter = |v: &SegmentValue<usize>| match v {
        SegmentValue::CenterOf(i) => categories.get(*i).cloned().unwrap_or_default(),
        _ => String::new(),
    };
    chart
        .configure_mesh()
        .disable_x_mesh()
        .max_light_lines(2)
        .x_labels(n)
        .x_label_formatter(&formatter)
        .x_desc(&f.x_label)
        .y_desc(&p.y_label)
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 14))
        .draw()
        .map_err(text)?;
    for (k, s) in p.series.iter().enumerate() {
        let color = Palette99::pick(k).to_rgba();
        let at = |label: &str| {
            categories
                .iter()
                .position(|c| c == label)
                .map(SegmentValue::CenterOf)
        };
        let points: Vec<(SegmentValue<usize>, f64)> = s
            .points
            .iter()
            .filter_map(|(v, i)| at(v).map(|x| (x, i.mean)))
            .collect();
        chart
            .draw_series(LineSeries::new(points.clone(), color.stroke_width(2)))
            .map_err(text)?
            .label(&s.group)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
        chart
            .draw_series(s.points.iter().filter_map(|(v, i)| {
                at(v).map(|x| {
                    ErrorBar::new_vertical(x, i.low, i.mean, i.high, color.stroke_width(1), 8)
                })
            }))
            .map_err(text)?;
        chart
            .draw_series(
                points
                    .iter()
                    .map(|p| Circle::new(p.clone(), 3, color.filled())),
            )
            .map_err(text)?;
    }
    if !p.series.is_empty() {
        chart
            .configure_series_labels()
            .label_font((FONT, 12))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(text)?;
    }
    Ok(())
}

/// One horizontal bar of a stacked-bar figure: shares (summing to at most 1) per category.
pub struct Bar {
    pub label: String,
    pub parts: Vec<f64>,
}

/// Writes `stem.svg` and `stem.png`: one horizontal bar per label, one colour per category
/// (the layout of the paper's Fig. 2), with a legend.
pub fn write_stacked_bars(
    title: &str,
    categories: &[String],
    bars: &[Bar],
    stem: &Path,
) -> Result<(), String> {
    font()?;
    let size = (900, 120 + 26 * bars.len().max(1) as u32);
    let svg = stem.with_extension("svg");
    let area = SVGBackend::new(&svg, size).into_drawing_area();
    draw_stacked(area, title, categories, bars)?;
    let png = stem.with_extension("png");
    let area = BitMapBackend::new(&png, size).into_drawing_area();
    draw_stacked(area, title, categories, bars)
}

fn draw_stacked<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    categories: &[String],
    bars: &[Bar],
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(text)?;
    let root = root.titled(title, (FONT, 20)).map_err(text)?;
    // The legend gets its own column, so it never hides a bar.
    let (width, _) = root.dim_in_pixel();
    let (plot, legend) = root.split_horizontally(width.saturating_sub(180));
    let n = bars.len().max(1);
    let mut chart = ChartBuilder::on(&plot)
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(230)
        .build_cartesian_2d(0.0..1.0, (0..n - 1).into_segmented())
        .map_err(text)?;
    let formatter = |v: &SegmentValue<usize>| match v {
        SegmentValue::CenterOf(i) => bars.get(*i).map(|b| b.label.clone()).unwrap_or_default(),
        _ => String::new(),
    };
    chart
        .configure_mesh()
        .disable_y_mesh()
        .y_labels(n)
        .y_label_formatter(&formatter)
        .x_label_formatter(&|x| format!("{:.0} %", x * 100.0))
        .x_desc("share of attempts")
        .label_style((FONT, 12))
        .draw()
        .map_err(text)?;
    for (k, category) in categories.iter().enumerate() {
        let color = Palette99::pick(k).to_rgba();
        let rects = bars.iter().enumerate().filter_map(|(row, b)| {
            let start: f64 = b.parts.iter().take(k).sum();
            let share = *b.parts.get(k)?;
            (share > 0.0).then(|| {
                Rectangle::new(
                    [
                        (start, SegmentValue::Exact(row)),
                        (start + share, SegmentValue::Exact(row + 1)),
                    ],
                    color.filled(),
                )
            })
        });
        chart.draw_series(rects).map_err(text)?;
        let y = 20 + 22 * k as i32;
        legend
            .draw(&Rectangle::new([(8, y), (22, y + 14)], color.filled()))
            .map_err(text)?;
        legend
            .draw(&Text::new(category.as_str(), (30, y), (FONT, 13)))
            .map_err(text)?;
    }
    root.present().map_err(text)
}
