//! Shared styling of the figures, the compiled-in font and the output backends.
//!
//! A figure implements [`Figure`] once, generic over the plotters backend; [`save`] picks the
//! SVG or the bitmap backend from the extension of the output path, renders in memory and writes
//! the file (so an unwritable path is a plain I/O error naming the path, and nothing half-drawn
//! is left behind).

use std::io::Write;
use std::path::Path;
use std::sync::OnceLock;

use anyhow::Context;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

use crate::input::{malformed, Malformed};
use crate::output::Output;

/// The font family every text uses (registered by [`register`]).
pub const FONT: &str = "sans-serif";

/// DejaVu Sans (Bitstream Vera licence, see `assets/fonts/LICENSE-DejaVu.txt`), subset to Latin,
/// Greek, sub/superscripts, arrows and mathematical operators.
static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Registers the shipped font as [`FONT`] (idempotent). plotters' `ab_glyph` text fails with
/// "font unavailable" until a font is registered.
pub fn register() -> anyhow::Result<()> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok());
    anyhow::ensure!(ok, "the compiled-in font could not be loaded");
    Ok(())
}

/// Output format, from the extension of the path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Scalable vector graphics.
    Svg,
    /// Portable network graphics (RGB).
    Png,
}

/// The format of `path` by its extension (case-insensitive).
pub fn format_of(path: &Path) -> Result<Format, Malformed> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("svg") => Ok(Format::Svg),
        Some("png") => Ok(Format::Png),
        Some(other) => Err(malformed!(
            "--out {}: unknown extension .{other} (use .svg or .png)",
            path.display()
        )),
        None => Err(malformed!(
            "--out {}: no extension (use .svg or .png)",
            path.display()
        )),
    }
}

/// Smallest and largest accepted `--width-px`.
pub const WIDTH_RANGE: (u32, u32) = (200, 8000);

/// Checks `--width-px`.
pub fn check_width(width_px: u32) -> Result<u32, Malformed> {
    if (WIDTH_RANGE.0..=WIDTH_RANGE.1).contains(&width_px) {
        Ok(width_px)
    } else {
        Err(malformed!(
            "--width-px {width_px}: must be between {} and {}",
            WIDTH_RANGE.0,
            WIDTH_RANGE.1
        ))
    }
}

/// A figure that can be drawn on any plotters backend.
pub trait Figure {
    /// Height for a given width \[px\].
    fn height_px(&self, width_px: u32) -> u32;
    /// Draws the figure on `root` (already filled white).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static;
}

/// Checks the output path before any computation: a known extension, not one of `inputs`, a
/// directory where its temporary file can be created ([`Output::create`]).
pub fn prepare_output(path: &Path, inputs: &[&Path]) -> anyhow::Result<Output> {
    format_of(path)?;
    Output::create(Some(path), inputs)
}

/// Renders `figure` `width_px` wide in the format of `path`'s extension and writes it whole to
/// `out` (the output [`prepare_output`] made for `path`).
pub fn save(
    figure: &impl Figure,
    mut out: Output,
    path: &Path,
    width_px: u32,
) -> anyhow::Result<()> {
    register()?;
    let format = format_of(path)?;
    let size = (width_px, figure.height_px(width_px));
    let bytes = match format {
        Format::Svg => {
            let mut text = String::new();
            {
                let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
                root.fill(&WHITE)?;
                figure.draw(&root)?;
                root.present()?;
            }
            text.into_bytes()
        }
        Format::Png => {
            let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
            {
                let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
                root.fill(&WHITE)?;
                figure.draw(&root)?;
                root.present()?;
            }
            encode_png(&rgb, size)?
        }
    };
    out.write_all(&bytes)?;
    out.commit()
}

/// RGB8 pixels → PNG bytes (best compression: the README keeps small PNGs).
fn encode_png(rgb: &[u8], (w, h): (u32, u32)) -> anyhow::Result<Vec<u8>> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Best);
        let mut writer = enc.write_header().context("encoding the PNG")?;
        writer.write_image_data(rgb).context("encoding the PNG")?;
    }
    Ok(out)
}

/// Sizes that scale with the figure width (everything is laid out for 1000 px and scaled).
#[derive(Debug, Clone, Copy)]
pub struct Scale(pub f64);

impl Scale {
    /// The scale of a drawing area of `width_px`.
    pub fn of<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>) -> Scale {
        Scale(root.dim_in_pixel().0 as f64 / 1000.0)
    }
    /// `v` px at 1000 px width, scaled.
    pub fn px(&self, v: f64) -> u32 {
        (v * self.0).round().max(1.0) as u32
    }
    /// Same, as i32 (drawing offsets).
    pub fn i(&self, v: f64) -> i32 {
        self.px(v) as i32
    }
    /// Font size \[px\] of a text `px` high at 1000 px width, scaled: a whole, even number of
    /// pixels. plotters' bitmap text places each glyph at `size/2 + top` truncated towards zero,
    /// which rounds tall glyphs down and glyphs below mid-height (`.`, `,`) up when `size/2` has a
    /// fraction: a decimal point then sits a pixel above the baseline, a raised dot at small
    /// sizes. With `size/2` whole every glyph shares the baseline.
    pub fn font_px(&self, px: f64) -> f64 {
        2.0 * (0.5 * px * self.0).round().max(2.0)
    }
    /// Title font.
    pub fn title(&self) -> TextStyle<'static> {
        (FONT, self.font_px(22.0)).into_font().color(&BLACK)
    }
    /// Panel caption font.
    pub fn caption(&self) -> TextStyle<'static> {
        (FONT, self.font_px(17.0)).into_font().color(&BLACK)
    }
    /// Axis description font.
    pub fn label(&self) -> TextStyle<'static> {
        (FONT, self.font_px(15.0)).into_font().color(&BLACK)
    }
    /// Tick labels, legend, notes.
    pub fn small(&self) -> TextStyle<'static> {
        (FONT, self.font_px(13.0)).into_font().color(&BLACK)
    }
}

/// Series colours (colour-blind-safe Okabe–Ito order, then greys).
pub const COLOURS: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(120, 120, 120),
    RGBColor(0, 0, 0),
];

/// The k-th series colour (cycling).
pub fn colour(k: usize) -> RGBColor {
    COLOURS[k % COLOURS.len()]
}

/// A lighter tint of `c` (t = 0: c, t = 1: white).
pub fn tint(c: RGBColor, t: f64) -> RGBColor {
    let f = |v: u8| (v as f64 + (255.0 - v as f64) * t).round() as u8;
    RGBColor(f(c.0), f(c.1), f(c.2))
}

/// Writes a title centred at the top of `root`; returns the area below it.
pub fn titled<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> anyhow::Result<DrawingArea<DB, Shift>>
where
    DB::ErrorType: 'static,
{
    let s = Scale::of(root);
    Ok(root.titled(title, s.title())?)
}

/// Widens `lo..hi` so that the span is at least `min_span`, then pads by `pad` of the span.
pub fn padded(lo: f64, hi: f64, min_span: f64, pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (lo, hi);
    if !(hi - lo >= min_span) {
        let mid = 0.5 * (lo + hi);
        lo = mid - 0.5 * min_span;
        hi = mid + 0.5 * min_span;
    }
    let p = pad * (hi - lo);
    (lo - p, hi + p)
}

/// Ranges `(u, v)` with equal scale (mm per pixel) for a plotting area of `w × h` px that contain
/// the boxes `u0..u1`, `v0..v1`, centred.
pub fn equal_aspect(
    (u0, u1): (f64, f64),
    (v0, v1): (f64, f64),
    (w, h): (u32, u32),
) -> ((f64, f64), (f64, f64)) {
    let per_px = ((u1 - u0) / w as f64).max((v1 - v0) / h as f64);
    let (cu, cv) = (0.5 * (u0 + u1), 0.5 * (v0 + v1));
    let (hu, hv) = (0.5 * per_px * w as f64, 0.5 * per_px * h as f64);
    ((cu - hu, cu + hu), (cv - hv, cv + hv))
}

/// The plotting-area size \[px\] of a `ChartBuilder` on `panel` with equal `margin` on every
/// side, the given label areas and caption: the margins come off first, then the caption (its
/// height plus twice `min(height/2, 5)`), then the label areas (plotters' layout).
pub fn plot_dims<DB: DrawingBackend>(
    panel: &DrawingArea<DB, Shift>,
    margin: u32,
    (x_labels, y_labels): (u32, u32),
    caption: (&str, &TextStyle),
) -> anyhow::Result<(u32, u32)>
where
    DB::ErrorType: 'static,
{
    let (w, h) = panel.dim_in_pixel();
    let th = panel.estimate_text_size(caption.0, caption.1)?.1;
    let cap = th + 2 * (th / 2).min(5);
    Ok((
        w.saturating_sub(2 * margin + y_labels).max(10),
        h.saturating_sub(2 * margin + cap + x_labels).max(10),
    ))
}

/// A note (small text) at the bottom left of `area`.
pub fn footnote<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    lines: &[&str],
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let s = Scale::of(area);
    let h = area.dim_in_pixel().1 as i32;
    let step = s.i(17.0);
    for (k, line) in lines.iter().rev().enumerate() {
        area.draw(&Text::new(
            line.to_string(),
            (s.i(12.0), h - s.i(8.0) - step * (k as i32 + 1)),
            s.small(),
        ))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_by_extension() {
        assert_eq!(format_of(Path::new("a/b.SVG")).unwrap(), Format::Svg);
        assert_eq!(format_of(Path::new("b.png")).unwrap(), Format::Png);
        let e = format_of(Path::new("b.jpg")).unwrap_err();
        assert!(e.0.contains("unknown extension .jpg"), "{e}");
        assert!(format_of(Path::new("b")).is_err());
    }

    /// The dark pixels (x, y) of `text` drawn in `style` on a white bitmap.
    fn ink(text: &str, style: &TextStyle<'_>) -> Vec<(usize, usize)> {
        let (w, h) = (400usize, 300usize);
        let mut rgb = vec![0u8; w * h * 3];
        {
            let root =
                BitMapBackend::with_buffer(&mut rgb, (w as u32, h as u32)).into_drawing_area();
            root.fill(&WHITE).unwrap();
            root.draw_text(text, style, (10, 10)).unwrap();
            root.present().unwrap();
        }
        (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| rgb[(y * w + x) * 3] < 200)
            .collect()
    }

    #[test]
    fn decimal_points_sit_on_the_baseline_in_bitmaps() {
        register().unwrap();
        for width_px in [640, 800, 1000, 1234, 1500, 2000, 3000] {
            let scale = Scale(width_px as f64 / 1000.0);
            for (name, style) in [
                ("title", scale.title()),
                ("caption", scale.caption()),
                ("label", scale.label()),
                ("small", scale.small()),
            ] {
                // The point is the ink of "1." that "1" does not have.
                let one = ink("1", &style);
                let dot: Vec<(usize, usize)> = ink("1.", &style)
                    .into_iter()
                    .filter(|p| !one.contains(p))
                    .collect();
                assert!(
                    !dot.is_empty(),
                    "{name} at {width_px} px: no decimal point drawn"
                );
                let bottom = |ps: &[(usize, usize)]| ps.iter().map(|p| p.1).max().unwrap();
                let top = |ps: &[(usize, usize)]| ps.iter().map(|p| p.1).min().unwrap();
                assert_eq!(
                    bottom(&dot),
                    bottom(&one),
                    "{name} at {width_px} px (font {} px): the point's lowest row is not the digit's",
                    scale.font_px(13.0)
                );
                assert!(
                    2 * top(&dot) > top(&one) + bottom(&one),
                    "{name} at {width_px} px: the point reaches above mid-height"
                );
            }
        }
    }

    #[test]
    fn equal_aspect_ranges_have_one_scale() {
        let ((u0, u1), (v0, v1)) = equal_aspect((0.0, 10.0), (0.0, 40.0), (400, 400));
        assert!(((u1 - u0) / 400.0 - (v1 - v0) / 400.0).abs() < 1e-12);
        assert!(u0 <= 0.0 && u1 >= 10.0 && v0 <= 0.0 && v1 >= 40.0);
        assert_eq!(padded(1.0, 1.0, 2.0, 0.0), (0.0, 2.0));
    }
}
