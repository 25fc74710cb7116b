//! PNG figures of traces: panels of line series with titled, labelled axes and legends.
//!
//! Text is drawn with the DejaVu Sans font embedded in the binary (registered once
//! through `plotters`' `ab_glyph` backend), so no system font is needed. Long series are
//! reduced to a min/max envelope per pixel column before drawing: the picture is the
//! same, and a million-sample trace plots as fast as a short one.

mod canvas;
mod picture;

pub use canvas::Canvas;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// One line of a panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry.
    pub label: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates (same length as `x`).
    pub y: Vec<f64>,
}

impl Series {
    /// A series of `x` and `y` reduced to the [`envelope`] that a panel draws of it
    /// ([`BUCKETS`] pixel columns): the picture is the one the whole series gives, and a
    /// long trace is not copied only to be reduced when drawn. The copies of two
    /// 30 001-row columns per line were 41 % of the page faults of `eccentric run` on
    /// the AFC's Fig. 11 scenario.
    pub fn reduced(label: impl Into<String>, x: &[f64], y: &[f64]) -> Series {
        let (x, y) = envelope(x, y, BUCKETS);
        Series {
            label: label.into(),
            x,
            y,
        }
    }
}

/// The buckets of a panel's [`envelope`]: about 2.5 a pixel column of a 640-pixel
/// panel (1.7 of identify's 900), so that the reduction does not show.
pub const BUCKETS: usize = 1500;

/// One panel: a set of series on shared axes.
#[derive(Debug, Clone, PartialEq)]
pub struct PanelPlot {
    /// Caption above the panel.
    pub title: String,
    /// x-axis label, with its unit.
    pub x_label: String,
    /// y-axis label, with its unit.
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
    /// Logarithmic x axis (for frequency responses).
    pub log_x: bool,
    /// Logarithmic y axis (only positive values are drawn).
    pub log_y: bool,
}

/// Why a figure could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot draw {path}: {message}")]
pub struct PlotError {
    /// The file.
    pub path: String,
    /// What failed.
    pub message: String,
}

static FONT: Once = Once::new();

/// Registers the embedded font (once); every figure written with `plotters` needs it.
pub(crate) fn register_font() {
    FONT.call_once(|| {
        // The embedded font is valid; a failure here would only mean blank text.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

const COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// Reduces a series to at most `2 · buckets` points, keeping each bucket's min and max
/// in their order of occurrence, so that peaks survive. A series of at most
/// `2 · buckets` points is its own envelope, so reducing twice is reducing once.
pub fn envelope(x: &[f64], y: &[f64], buckets: usize) -> (Vec<f64>, Vec<f64>) {
    let n = x.len().min(y.len());
    if n <= 2 * buckets || buckets == 0 {
        return (x[..n].to_vec(), y[..n].to_vec());
    }
    let mut ox = Vec::with_capacity(2 * buckets + 2);
    let mut oy = Vec::with_capacity(2 * buckets + 2);
    for b in 0..buckets {
        let lo = b * n / buckets;
        let hi = ((b + 1) * n / buckets).max(lo + 1);
        let (mut imin, mut imax) = (lo, lo);
        for i in lo..hi {
            if y[i] < y[imin] {
                imin = i;
            }
            if y[i] > y[imax] {
                imax = i;
            }
        }
        let (a, c) = if imin <= imax {
            (imin, imax)
        } else {
            (imax, imin)
        };
        ox.push(x[a]);
        oy.push(y[a]);
        if c != a {
            ox.push(x[c]);
            oy.push(y[c]);
        }
    }
    (ox, oy)
}

/// The largest magnitude an axis spans: values beyond are drawn at the edge. Far below
/// `f64::MAX`, so that the padding and plotters' tick arithmetic (`hi − lo`, powers of ten
/// of the span) stay finite.
pub const AXIS_LIMIT: f64 = 1e300;

/// The axis range of `values`: their finite extent (each clamped to `±AXIS_LIMIT`) with
/// 5 % padding, or `(−1, 1)` if none is finite. Always finite, with `lo < hi`.
pub fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .map(|v| v.clamp(-AXIS_LIMIT, AXIS_LIMIT))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    // ≤ 2e300: no overflow, and neither is the padded range.
    let span = hi - lo;
    let (a, b) = if span <= 1e-12 * lo.abs().max(1e-300) {
        let pad = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - pad, hi + pad)
    } else {
        (lo - 0.05 * span, hi + 0.05 * span)
    };
    (a.max(-1.1 * AXIS_LIMIT), b.min(1.1 * AXIS_LIMIT))
}

/// `v` clamped to the drawable range (`None` if it is NaN).
fn drawable(v: f64) -> Option<f64> {
    (!v.is_nan()).then(|| v.clamp(-1.1 * AXIS_LIMIT, 1.1 * AXIS_LIMIT))
}

/// A tick label: `0`, a short decimal (six significant digits at most, float noise
/// such as `0.30000000000000004` rounded away), or `1.5e9` / `2e-14` outside
/// `[1e-3, 1e5)`.
pub fn tick_label(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return if v == 0.0 { "0".into() } else { format!("{v}") };
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        let s = format!("{v:.2e}");
        let (mantissa, exponent) = s.split_once('e').unwrap_or((&s, "0"));
        let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
        return format!("{mantissa}e{exponent}");
    }
    let digits = (5 - a.log10().floor() as i32).clamp(0, 9) as usize;
    let s = format!("{v:.digits$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        s
    };
    if s == "-0" { "0".into() } else { s }
}

/// Smallest positive abscissa of the series, the start of a logarithmic x axis.
fn x_min_positive(series: &[(String, Vec<f64>, Vec<f64>)]) -> f64 {
    series
        .iter()
        .flat_map(|s| s.1.iter().copied())
        .filter(|v| *v > 0.0 && v.is_finite())
        .fold(f64::INFINITY, f64::min)
}

/// Smallest positive ordinate of the series, the floor of a logarithmic axis.
fn y_min_positive(series: &[(String, Vec<f64>, Vec<f64>)]) -> f64 {
    series
        .iter()
        .flat_map(|s| s.2.iter().copied())
        .filter(|v| *v > 0.0 && v.is_finite())
        .fold(f64::INFINITY, f64::min)
}

fn draw_panel(area: &DrawingArea<Canvas<'_>, Shift>, panel: &PanelPlot) -> Result<(), String> {
    let e = |x: &dyn std::fmt::Display| x.to_string();
    let series: Vec<(String, Vec<f64>, Vec<f64>)> = panel
        .series
        .iter()
        .map(|s| {
            let (x, y) = envelope(&s.x, &s.y, BUCKETS);
            (s.label.clone(), x, y)
        })
        .collect();
    let (x0, x1) = if panel.log_x {
        // A logarithmic axis spans the data's positive range, unpadded (a linear 5 %
        // pad would reach zero and below).
        let xs = || series.iter().flat_map(|s| s.1.iter().copied());
        let lo = xs()
            .filter(|v| *v > 0.0 && v.is_finite())
            .fold(f64::INFINITY, f64::min);
        let hi = xs()
            .filter(|v| v.is_finite())
            .fold(f64::NEG_INFINITY, f64::max);
        if lo < hi { (lo, hi) } else { range(xs()) }
    } else {
        range(series.iter().flat_map(|s| s.1.iter().copied()))
    };
    let (y0, y1) = range(series.iter().flat_map(|s| s.2.iter().copied()));
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(&panel.title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(72);
    // Tick labels: on a linear axis, values within 1e-9 of the span from zero are zero
    // (float noise of the tick positions); on a logarithmic axis, only 1, 2 and 5 times a
    // power of ten are labelled.
    let (xspan, yspan) = (x1 - x0, y1 - y0);
    let lin_x = move |v: &f64| tick_label(if v.abs() < 1e-9 * xspan { 0.0 } else { *v });
    let lin_y = move |v: &f64| tick_label(if v.abs() < 1e-9 * yspan { 0.0 } else { *v });
    let log_tick = |v: &f64| {
        let m = *v / 10f64.powf((v.log10() + 1e-9).floor());
        if [1.0, 2.0, 5.0].iter().any(|k| (m - k).abs() < 1e-6) {
            tick_label(*v)
        } else {
            String::new()
        }
    };
    macro_rules! finish {
        ($chart:expr, $fx:expr, $fy:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(panel.x_label.as_str())
                .y_desc(panel.y_label.as_str())
                .x_label_formatter(&$fx)
                .y_label_formatter(&$fy)
                .label_style(("sans-serif", 14))
                .axis_desc_style(("sans-serif", 16))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(|x| e(&x))?;
            for (i, (label, x, y)) in series.iter().enumerate() {
                let colour = COLOURS[i % COLOURS.len()];
                // One thin path: plotters draws a path of width 1 as the line from each
                // point to the next (`DrawingBackend::draw_path`), the same pixels as
                // separate segments, without an element, an allocation and two
                // translations a segment. Wider lines would be polygons, whose joins are
                // not capped on the inner side: a polyline that reverses within a pixel
                // column (a bursting or noisy trace) would spike far outside the panel,
                // and wide steep lines are drawn outside the chart (plotters issues #347,
                // #549), so the width stays 1.
                // Non-finite rows are left out; huge finite values are clamped to the
                // axis limit (drawn at the panel's edge).
                let points: Vec<(f64, f64)> = x
                    .iter()
                    .zip(y)
                    .filter(|(a, b)| a.is_finite() && b.is_finite())
                    .filter_map(|(a, b)| Some((drawable(*a)?, drawable(*b)?)))
                    .collect();
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        points,
                        colour.stroke_width(1),
                    )))
                    .map_err(|x| e(&x))?
                    .label(label.as_str())
                    .legend(move |(lx, ly)| {
                        PathElement::new(vec![(lx, ly), (lx + 20, ly)], colour.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.4))
                .label_font(("sans-serif", 14))
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(|x| e(&x))?;
        }};
    }
    // A logarithmic range with finite ends: with no positive value (no data at all, the
    // floor is +∞) plotters' search for key points over an infinite range never ends.
    let positive = |lo: f64, hi: f64| {
        let lo = if lo > 0.0 && lo.is_finite() {
            lo
        } else {
            let top = if hi.is_finite() { hi.abs() } else { 1.0 };
            top.max(1e-300) * 1e-6
        };
        (
            lo,
            if hi > lo && hi.is_finite() {
                hi
            } else {
                lo * 10.0
            },
        )
    };
    match (panel.log_x, panel.log_y) {
        (false, false) => finish!(
            builder
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(|x| e(&x))?,
            lin_x,
            lin_y
        ),
        (true, false) => {
            let (a, b) = positive(x_min_positive(&series), x1);
            finish!(
                builder
                    .build_cartesian_2d((a..b).log_scale(), y0..y1)
                    .map_err(|x| e(&x))?,
                log_tick,
                lin_y
            )
        }
        (false, true) => {
            let (c, d) = positive(y_min_positive(&series), y1);
            finish!(
                builder
                    .build_cartesian_2d(x0..x1, (c..d).log_scale())
                    .map_err(|x| e(&x))?,
                lin_x,
                log_tick
            )
        }
        (true, true) => {
            let (a, b) = positive(x_min_positive(&series), x1);
            let (c, d) = positive(y_min_positive(&series), y1);
            finish!(
                builder
                    .build_cartesian_2d((a..b).log_scale(), (c..d).log_scale())
                    .map_err(|x| e(&x))?,
                log_tick,
                log_tick
            )
        }
    }
    Ok(())
}

/// Draws `panels` in a grid of `columns` columns under `title` and writes a PNG.
pub fn write_png(
    path: &Path,
    title: &str,
    panels: &[PanelPlot],
    columns: usize,
) -> Result<(), PlotError> {
    register_font();
    let err = |message: String| PlotError {
        path: path.display().to_string(),
        message,
    };
    let columns = columns.clamp(1, panels.len().max(1));
    let rows = panels.len().div_ceil(columns).max(1);
    let (w, h) = (640 * columns as u32, 60 + 420 * rows as u32);
    render_png(path, (w, h), |root| {
        root.fill(&WHITE).map_err(|x| err(x.to_string()))?;
        let (head, body) = root.split_vertically(60);
        head.titled(title, ("sans-serif", 26))
            .map_err(|x| err(x.to_string()))?;
        let areas = body.split_evenly((rows, columns));
        for (area, panel) in areas.iter().zip(panels) {
            draw_panel(area, panel).map_err(err)?;
        }
        root.present().map_err(|x| err(x.to_string()))
    })
}

/// Draws into an RGB picture of `size` with `draw` and writes it to `path` as a PNG
/// ([`encode_png`]).
pub(crate) fn render_png(
    path: &Path,
    (w, h): (u32, u32),
    draw: impl FnOnce(&DrawingArea<Canvas<'_>, Shift>) -> Result<(), PlotError>,
) -> Result<(), PlotError> {
    let mut rgb = picture::Picture::zeroed(3 * w as usize * h as usize);
    draw(&Canvas::with_buffer(&mut rgb, (w, h)).into_drawing_area())?;
    encode_png(path, &rgb, w, h).map_err(|e| PlotError {
        path: path.display().to_string(),
        message: e.to_string(),
    })
}

/// The RGB picture as a PNG, encoded for speed: one filter for every row and the fast
/// deflate. plotters' own path (`image`'s encoder) tried the five filters on every row;
/// on the AEC's four-panel figure (1280 × 900) that took 5.3 ms for 304 KB, `Paeth` on
/// every row 3.6 ms for 309 KB (`Up` 4.5 ms for 1021 KB; the default deflate 30 ms for
/// 80 KB), the same pixels.
fn encode_png(path: &Path, rgb: &[u8], w: u32, h: u32) -> Result<(), png::EncodingError> {
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut encoder = png::Encoder::new(file, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Fast);
    encoder.set_filter(png::FilterType::Paeth);
    encoder.set_adaptive_filter(png::AdaptiveFilterType::NonAdaptive);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelope_keeps_extremes_in_order() {
        let x: Vec<f64> = (0..10_000).map(|i| i as f64).collect();
        let mut y: Vec<f64> = x.iter().map(|v| (v * 0.01).sin()).collect();
        y[5_000] = 7.0;
        y[7_000] = -9.0;
        let (ex, ey) = envelope(&x, &y, 100);
        assert!(ex.len() <= 200);
        assert!(ey.contains(&7.0) && ey.contains(&-9.0));
        assert!(
            ex.windows(2).all(|w| w[0] < w[1]),
            "abscissae stay increasing"
        );
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick_label(0.0), "0");
        assert_eq!(tick_label(-0.0), "0");
        assert_eq!(tick_label(0.1 + 0.2), "0.3");
        assert_eq!(tick_label(30.0), "30");
        assert_eq!(tick_label(-2.5), "-2.5");
        assert_eq!(tick_label(0.9999999999), "1");
        assert_eq!(tick_label(1e9), "1e9");
        assert_eq!(tick_label(-1.5e9), "-1.5e9");
        assert_eq!(tick_label(1.0000000000000002e-14), "1e-14");
        assert_eq!(tick_label(0.0012), "0.0012");
        assert_eq!(tick_label(12345.6), "12345.6");
    }

    /// Issue 11: a command of 1.78e308 made the 5 % padding overflow to ±∞ and plotters'
    /// tick search never end. The range stays finite and ordered for any values.
    #[test]
    fn ranges_stay_finite_for_any_values() {
        for values in [
            vec![1.78e308, -1.78e308],
            vec![f64::MAX, 0.0],
            vec![f64::MIN, f64::NAN, f64::INFINITY],
            vec![f64::MAX],
            vec![5e-324, 0.0],
            vec![],
        ] {
            let (lo, hi) = range(values.iter().copied());
            assert!(
                lo.is_finite() && hi.is_finite() && lo < hi,
                "{values:?}: {lo} {hi}"
            );
            assert!((hi - lo).is_finite(), "{values:?}");
        }
    }

    /// The figure of a trace that reaches ±1.78e308 (and holds NaN and ∞) is drawn, and
    /// quickly: the test would hang on the old padding.
    #[test]
    fn draws_a_trace_near_the_largest_double() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("huge.png");
        let x: Vec<f64> = (0..200).map(|i| i as f64 * 0.01).collect();
        let mut y: Vec<f64> = x.iter().map(|v| v.sin()).collect();
        y[50] = 1.78e308;
        y[51] = -1.78e308;
        y[52] = f64::NAN;
        y[53] = f64::INFINITY;
        let panel = PanelPlot {
            title: "Huge".into(),
            x_label: "t [s]".into(),
            y_label: "u [N m]".into(),
            series: vec![Series {
                label: "u".into(),
                x,
                y,
            }],
            log_x: false,
            log_y: false,
        };
        let start = std::time::Instant::now();
        write_png(&path, "Figure", &[panel], 1).unwrap();
        assert!(start.elapsed().as_secs() < 60);
        assert!(std::fs::metadata(&path).unwrap().len() > 1000);
    }

    /// Logarithmic axes over series with no point (the suite's ripple-by-speed chart of a
    /// folder without constant-speed cases) or none positive: an empty chart, quickly
    /// (the range was +∞ and plotters looped, filling the memory).
    #[test]
    fn log_axes_without_positive_data_draw_an_empty_chart() {
        let dir = tempfile::tempdir().unwrap();
        for (name, y) in [("empty", vec![]), ("negative", vec![-1.0, 0.0])] {
            let path = dir.path().join(format!("{name}.png"));
            let panel = PanelPlot {
                title: "Empty".into(),
                x_label: "v".into(),
                y_label: "rms".into(),
                series: vec![Series {
                    label: "m".into(),
                    x: (0..y.len()).map(|i| -(i as f64)).collect(),
                    y,
                }],
                log_x: true,
                log_y: true,
            };
            let (tx, rx) = std::sync::mpsc::channel();
            let p = path.clone();
            std::thread::spawn(move || tx.send(write_png(&p, "Figure", &[panel], 1).is_ok()));
            let drawn = rx.recv_timeout(std::time::Duration::from_secs(60));
            assert_eq!(drawn, Ok(true), "{name}: not drawn within a minute");
            assert!(std::fs::metadata(&path).unwrap().len() > 1000);
        }
    }

    #[test]
    fn writes_a_non_blank_png() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.png");
        let x: Vec<f64> = (0..500).map(|i| i as f64 * 0.01).collect();
        let panel = PanelPlot {
            title: "Panel".into(),
            x_label: "t [s]".into(),
            y_label: "v [rad/s]".into(),
            series: vec![Series {
                label: "sin".into(),
                y: x.iter().map(|v| v.sin()).collect(),
                x: x.clone(),
            }],
            log_x: false,
            log_y: false,
        };
        write_png(&path, "Figure", &[panel.clone(), panel], 2).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        // A page with text and a line compresses far less than a blank one.
        assert!(bytes.len() > 20_000, "{} bytes", bytes.len());
    }

    #[test]
    fn a_reduced_series_draws_the_picture_of_the_whole_one() {
        // A long, bursting trace (30 001 rows, a sweep with spikes): drawn from all its
        // rows and from `Series::reduced`, the two files are the same bytes.
        let x: Vec<f64> = (0..30_001).map(|i| i as f64 * 1e-3).collect();
        let y: Vec<f64> = x
            .iter()
            .enumerate()
            .map(|(i, t)| (t * (3.0 + t)).sin() + if i % 997 == 0 { 4.0 } else { 0.0 })
            .collect();
        let panel = |series: Series| PanelPlot {
            title: "Panel".into(),
            x_label: "t [s]".into(),
            y_label: "y [m/s²]".into(),
            series: vec![series],
            log_x: false,
            log_y: false,
        };
        let whole = panel(Series {
            label: "y".into(),
            x: x.clone(),
            y: y.clone(),
        });
        let reduced = panel(Series::reduced("y", &x, &y));
        assert!(reduced.series[0].x.len() <= 2 * BUCKETS);
        let again = envelope(&reduced.series[0].x, &reduced.series[0].y, BUCKETS);
        assert_eq!(
            again,
            (reduced.series[0].x.clone(), reduced.series[0].y.clone())
        );
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.png"), dir.path().join("b.png"));
        write_png(&a, "Figure", &[whole], 1).unwrap();
        write_png(&b, "Figure", &[reduced], 1).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    }
}
