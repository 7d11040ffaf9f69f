//! Multi-panel figures with plotters (PNG, an embedded font, no system
//! fonts needed).

use std::path::Path;

use plotters::prelude::*;

/// A line of a panel.
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Colour.
    pub color: RGBColor,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// Line width (px). Keep 1 for dense, switching signals: plotters 0.3
    /// draws wider polylines with miter joins that spike far outside the
    /// panel at sharp zig-zags.
    pub width: u32,
}

impl Series {
    /// A 1-px line in the palette's `k`-th colour.
    pub fn line(label: &str, k: usize, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            color: PALETTE[k % PALETTE.len()],
            points,
            width: 1,
        }
    }
}

/// One panel.
pub struct Panel {
    /// Title above the panel.
    pub title: String,
    /// y-axis label.
    pub y_label: String,
    /// Lines.
    pub series: Vec<Series>,
}

impl Panel {
    /// A panel of `series` titled `title`, its y axis labelled `y`.
    pub fn new(title: &str, y: &str, series: Vec<Series>) -> Self {
        Self {
            title: title.into(),
            y_label: y.into(),
            series,
        }
    }
}

/// Colours for series, distinguishable and print-friendly.
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(150, 150, 150),
];

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

fn register_font() {
    use std::sync::Once;
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // A failure leaves text unrendered, not a crash; it cannot fail for
        // the embedded font.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// Reduces a long series to at most `2·buckets` points, keeping each
/// bucket's minimum and maximum so that chattering stays visible.
pub fn decimate(points: &[(f64, f64)], buckets: usize) -> Vec<(f64, f64)> {
    if points.len() <= 2 * buckets {
        return points.to_vec();
    }
    let per = points.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets);
    for chunk in points.chunks(per) {
        let (mut lo, mut hi) = (chunk[0], chunk[0]);
        for p in chunk {
            if p.1 < lo.1 {
                lo = *p;
            }
            if p.1 > hi.1 {
                hi = *p;
            }
        }
        if lo.0 <= hi.0 {
            out.push(lo);
            out.push(hi);
        } else {
            out.push(hi);
            out.push(lo);
        }
    }
    out
}

/// Draws `panels` stacked vertically into a PNG at `path`.
pub fn render(path: &Path, title: &str, x_label: &str, panels: &[Panel]) -> Result<(), String> {
    register_font();
    let (w, h) = (1500u32, 60 + 330 * panels.len() as u32);
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (head, body) = root.split_vertically(60);
        head.draw(&Text::new(
            title.to_string(),
            (20, 15),
            ("sans-serif", 30).into_font(),
        ))
        .map_err(|e| e.to_string())?;
        let areas = body.split_evenly((panels.len(), 1));
        for (area, panel) in areas.iter().zip(panels) {
            draw_panel(area, panel, x_label)?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    write_png(path, w, h, &rgb).map_err(|e| format!("{}: {e}", path.display()))
}

/// Writes RGB pixels as an indexed-colour PNG with the 256 most frequent
/// colours; the rare ones (the anti-aliased edges of text) map to their
/// nearest palette colour. A plot has a few dozen line and grid colours, so
/// the picture is unchanged to the eye and several times smaller.
fn write_png(path: &Path, w: u32, h: u32, rgb: &[u8]) -> Result<(), String> {
    use std::collections::HashMap;
    let mut count: HashMap<[u8; 3], u32> = HashMap::new();
    for px in rgb.chunks_exact(3) {
        *count.entry([px[0], px[1], px[2]]).or_insert(0) += 1;
    }
    let mut by_freq: Vec<([u8; 3], u32)> = count.into_iter().collect();
    by_freq.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let palette: Vec<[u8; 3]> = by_freq.iter().take(256).map(|(c, _)| *c).collect();
    let mut index: HashMap<[u8; 3], u8> = palette
        .iter()
        .enumerate()
        .map(|(i, c)| (*c, i as u8))
        .collect();
    let nearest = |c: [u8; 3]| {
        let d = |p: &[u8; 3]| {
            (0..3)
                .map(|k| (p[k] as i32 - c[k] as i32).pow(2))
                .sum::<i32>()
        };
        (0..palette.len())
            .min_by_key(|&i| d(&palette[i]))
            .unwrap_or(0) as u8
    };
    let mut pixels = Vec::with_capacity((w * h) as usize);
    for px in rgb.chunks_exact(3) {
        let c = [px[0], px[1], px[2]];
        let i = match index.get(&c) {
            Some(i) => *i,
            None => {
                let i = nearest(c);
                index.insert(c, i);
                i
            }
        };
        pixels.push(i);
    }
    let file = std::fs::File::create(path).map_err(|e| e.to_string())?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Indexed);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_palette(palette.concat());
    enc.set_compression(png::Compression::Best);
    let mut wr = enc.write_header().map_err(|e| e.to_string())?;
    wr.write_image_data(&pixels).map_err(|e| e.to_string())
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    panel: &Panel,
    x_label: &str,
) -> Result<(), String> {
    let all = panel.series.iter().flat_map(|s| s.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in all {
        if x.is_finite() && y.is_finite() {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (0.0, 1.0, -1.0, 1.0);
    }
    if x1 - x0 < 1e-12 {
        x1 = x0 + 1.0;
    }
    let pad = ((y1 - y0) * 0.08).max(1e-6 * y1.abs().max(1.0));
    let (y0, y1) = (y0 - pad, y1 + pad);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 22).into_font())
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(90)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(&panel.y_label)
        .label_style(("sans-serif", 16).into_font())
        .axis_desc_style(("sans-serif", 17).into_font())
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| e.to_string())?;
    for s in &panel.series {
        let color = s.color;
        let style = ShapeStyle::from(&color).stroke_width(s.width);
        chart
            .draw_series(LineSeries::new(decimate(&s.points, 1500), style))
            .map_err(|e| e.to_string())?
            .label(&s.label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3))
            });
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .label_font(("sans-serif", 16).into_font())
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// A series from a closure over rows.
pub fn series<T>(rows: &[T], label: &str, color: RGBColor, f: impl Fn(&T) -> (f64, f64)) -> Series {
    Series {
        label: label.to_string(),
        color,
        points: rows.iter().map(f).collect(),
        width: 1,
    }
}
