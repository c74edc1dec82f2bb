//! `softarm plot workspace`: the point cloud of a `softarm workspace` CSV in the front, side and
//! top views (one scale \[mm\]), coloured by module.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::shape::VIEWS;
use super::style::{colour, padded, plot_dims, titled, Figure, Scale};
use crate::input::{excerpt, malformed, read_text, Limits, Malformed};

const MARGIN: f64 = 12.0;
const X_LABELS: f64 = 45.0;
const Y_LABELS: f64 = 60.0;

/// The workspace figure.
pub struct WorkspaceFigure {
    /// Figure title.
    pub title: String,
    /// Per module: its tracked points \[m\].
    pub modules: Vec<Vec<[f64; 3]>>,
}

impl WorkspaceFigure {
    /// Reads a `softarm workspace` CSV (`sample,module,…,x_mm,y_mm,z_mm`) through the bounded
    /// reader: rows, cells and the file are limited as for a tracker log (a 10⁶-sample
    /// workspace of a two-module arm is about 200 MB), so input without line breaks fails at
    /// once.
    ///
    /// # Errors
    /// [`Malformed`] naming file, line and column (with a short excerpt of a bad value) for an
    /// unreadable file, a missing column, a number that is not finite or a module out of range.
    pub fn from_csv(robot: &str, path: &str) -> Result<WorkspaceFigure, Malformed> {
        let text = read_text(Path::new(path), "workspace CSV", Limits::LOG)?;
        let mut rdr = csv::ReaderBuilder::new()
            .flexible(true)
            .from_reader(text.as_bytes());
        let headers = rdr
            .headers()
            .map_err(|e| malformed!("{path}: line 1: {e}"))?
            .clone();
        let col = |name: &'static str| {
            headers
                .iter()
                .position(|h| h.trim() == name)
                .map(|k| (k, name))
                .ok_or_else(|| malformed!("{path}: line 1: no column {name}"))
        };
        let cols = [col("module")?, col("x_mm")?, col("y_mm")?, col("z_mm")?];
        let mut modules: Vec<Vec<[f64; 3]>> = Vec::new();
        let mut rec = csv::StringRecord::new();
        loop {
            match rdr.read_record(&mut rec) {
                Ok(true) => {}
                Ok(false) => break,
                Err(e) => {
                    let line = e.position().map_or(0, |p| p.line());
                    return Err(malformed!("{path}: line {line}: {e}"));
                }
            }
            let line = rec.position().map_or(0, |p| p.line());
            let num = |(c, name): (usize, &str)| -> Result<f64, Malformed> {
                let cell = rec.get(c).unwrap_or("").trim();
                match cell.parse::<f64>() {
                    Ok(v) if v.is_finite() => Ok(v),
                    _ => Err(malformed!(
                        "{path}: line {line}, column {name}: {} is not a finite number",
                        excerpt(cell)
                    )),
                }
            };
            let m = num(cols[0])?;
            if !(m.fract() == 0.0 && (1.0..=64.0).contains(&m)) {
                return Err(malformed!(
                    "{path}: line {line}, column module: {} is not a module number 1..=64",
                    excerpt(rec.get(cols[0].0).unwrap_or(""))
                ));
            }
            let m = m as usize;
            if modules.len() < m {
                modules.resize(m, Vec::new());
            }
            modules[m - 1].push([
                num(cols[1])? / 1e3,
                num(cols[2])? / 1e3,
                num(cols[3])? / 1e3,
            ]);
        }
        if modules.iter().all(Vec::is_empty) {
            return Err(malformed!("{path}: no sample"));
        }
        Ok(WorkspaceFigure {
            title: format!("Workspace of {robot}: tracked points within the pressure bounds"),
            modules,
        })
    }
}

impl Figure for WorkspaceFigure {
    fn height_px(&self, width_px: u32) -> u32 {
        (width_px as f64 * 0.78).round() as u32
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let s = Scale::of(root);
        let body = titled(root, &self.title)?;
        let panels = body.split_evenly((2, 2));
        let pts: Vec<[f64; 3]> = self.modules.iter().flatten().copied().collect();
        // One scale for the three views.
        let mut per_px: f64 = 0.0;
        let mut boxes = Vec::new();
        for (view, panel) in VIEWS[..3].iter().zip(&panels) {
            let labels = (s.px(X_LABELS), s.px(Y_LABELS));
            let dims = plot_dims(panel, s.px(MARGIN), labels, (view.caption, &s.caption()))?;
            let (mut u0, mut u1, mut v0, mut v1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
            for p in &pts {
                let (u, v) = view.project(*p);
                u0 = u0.min(u);
                u1 = u1.max(u);
                v0 = v0.min(v);
                v1 = v1.max(v);
            }
            let (u0, u1) = padded(u0, u1, 10.0, 0.06);
            let (v0, v1) = padded(v0, v1, 10.0, 0.06);
            per_px = per_px
                .max((u1 - u0) / dims.0 as f64)
                .max((v1 - v0) / dims.1 as f64);
            boxes.push(((u0, u1), (v0, v1), dims));
        }
        for (k, (view, panel)) in VIEWS[..3].iter().zip(&panels).enumerate() {
            let ((u0, u1), (v0, v1), (pw, ph)) = boxes[k];
            let (cu, cv) = (0.5 * (u0 + u1), 0.5 * (v0 + v1));
            let (hu, hv) = (0.5 * per_px * pw as f64, 0.5 * per_px * ph as f64);
            let mut chart = ChartBuilder::on(panel)
                .caption(view.caption, s.caption())
                .margin(s.px(MARGIN))
                .x_label_area_size(s.px(X_LABELS))
                .y_label_area_size(s.px(Y_LABELS))
                .build_cartesian_2d(cu - hu..cu + hu, cv - hv..cv + hv)?;
            let neg = view.v_negated;
            chart
                .configure_mesh()
                .x_desc(view.u_label)
                .y_desc(view.v_label)
                .label_style(s.small())
                .axis_desc_style(s.label())
                .light_line_style(RGBColor(235, 235, 235))
                .bold_line_style(RGBColor(215, 215, 215))
                .x_labels(6)
                .y_labels(6)
                .y_label_formatter(&|v| {
                    let v = if neg { -*v } else { *v };
                    format!("{}", if v == 0.0 { 0.0 } else { v })
                })
                .draw()?;
            for (m, points) in self.modules.iter().enumerate() {
                let c = colour(m).mix(0.35).filled();
                chart.draw_series(
                    points
                        .iter()
                        .map(|p| Circle::new(view.project(*p), s.px(1.5), c)),
                )?;
            }
            chart.draw_series(std::iter::once(TriangleMarker::new(
                view.project([0.0; 3]),
                s.px(6.0),
                BLACK.filled(),
            )))?;
        }
        // The legend in the fourth panel.
        let legend = &panels[3];
        for (m, points) in self.modules.iter().enumerate() {
            let y = s.i(60.0 + 28.0 * m as f64);
            legend.draw(&Circle::new((s.i(40.0), y), s.px(6.0), colour(m).filled()))?;
            legend.draw(&Text::new(
                format!("module {} tracked point ({} samples)", m + 1, points.len()),
                (s.i(56.0), y - s.i(8.0)),
                s.label(),
            ))?;
        }
        legend.draw(&TriangleMarker::new(
            (s.i(40.0), s.i(60.0 + 28.0 * self.modules.len() as f64)),
            s.px(6.0),
            BLACK.filled(),
        ))?;
        legend.draw(&Text::new(
            "base (world origin)",
            (s.i(56.0), s.i(52.0 + 28.0 * self.modules.len() as f64)),
            s.label(),
        ))?;
        Ok(())
    }
}
