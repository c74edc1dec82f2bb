//! `softarm plot section`: a module's initial cross-section and its deformed image under Rivlin's
//! flexure map (MODEL.md §3, [`softarm::shape::SectionMap`]): the body outline, the passage and the
//! chamber discs moved and stretched, with the strain-energy density `(E/6)(I1 − 3)` as a colour
//! map over the body (the chamber walls are the chamber model's and are drawn grey).

use plotters::coord::Shift;
use plotters::prelude::*;
use softarm::kinematics::Arc;
use softarm::math::Vec3;
use softarm::shape::{in_section, SectionMap, SectionOutlines};
use softarm::Robot;

use super::poses::Solved;
use super::style::{equal_aspect, plot_dims, titled, Figure, Scale};

/// Points per outline circle.
const CIRCLE_POINTS: usize = 180;
/// Polar cells of the colour map: radial × angular.
pub const CELLS: (usize, usize) = (20, 96);

/// One coloured cell of the deformed section.
#[derive(Debug, Clone)]
pub struct Cell {
    /// Corners in the deformed section plane \[mm\].
    pub corners: Vec<(f64, f64)>,
    /// Energy density at the cell centre \[kJ/m³\].
    pub density_kj_m3: f64,
}

/// The section figure.
pub struct SectionFigure {
    /// Figure title.
    pub title: String,
    /// Initial outlines \[m\].
    pub initial: SectionOutlines,
    /// Deformed outlines \[m\].
    pub deformed: SectionOutlines,
    /// Colour-map cells (in Ω only).
    pub cells: Vec<Cell>,
    /// Density range \[kJ/m³\].
    pub range: (f64, f64),
    /// Half-width of the square view \[mm\].
    pub half_mm: f64,
    /// Direction towards the centre of curvature in (X, Z), if bent.
    pub towards_centre: Option<[f64; 2]>,
    /// Notes under the panels.
    pub notes: Vec<String>,
}

impl SectionFigure {
    /// The section of module `n` (0-based) at the solved pose.
    ///
    /// # Errors
    /// A configuration that folds the section (cannot happen for a solved pose).
    pub fn new(
        robot: &Robot,
        robot_arg: &str,
        n: usize,
        pose: &Solved,
    ) -> anyhow::Result<SectionFigure> {
        let m = &robot.modules()[n];
        let q = Vec3::from(pose.qs[n]);
        let map = SectionMap::new(m, &q).map_err(|e| e.in_module(softarm::ModuleIndex::new(n)))?;
        let initial = SectionOutlines::new(m, CIRCLE_POINTS);
        let deformed = initial.deformed(&map);
        let (nr, nt) = CELLS;
        let (r0, r1) = (m.passage_radius_m(), m.outer_radius_m());
        let mut cells = Vec::new();
        let polar = |r: f64, t: f64| [r * t.cos(), r * t.sin()];
        let mm = |p: [f64; 2]| (p[0] * 1e3, p[1] * 1e3);
        for i in 0..nr {
            for j in 0..nt {
                let (ra, rb) = (
                    r0 + (r1 - r0) * i as f64 / nr as f64,
                    r0 + (r1 - r0) * (i + 1) as f64 / nr as f64,
                );
                let (ta, tb) = (
                    2.0 * std::f64::consts::PI * j as f64 / nt as f64,
                    2.0 * std::f64::consts::PI * (j + 1) as f64 / nt as f64,
                );
                // A cell reaching into Ω is kept (the chamber discs are drawn over it), its
                // density taken at its centre, or at a corner in Ω when the centre is not.
                let corners_m = [(ra, ta), (rb, ta), (rb, tb), (ra, tb)].map(|(r, t)| polar(r, t));
                let centre = polar(0.5 * (ra + rb), 0.5 * (ta + tb));
                let Some(probe) = std::iter::once(centre)
                    .chain(corners_m)
                    .find(|&p| in_section(m, p))
                else {
                    continue;
                };
                let Some(w) = map.energy_density_pa(m.youngs_modulus_pa(), probe) else {
                    continue;
                };
                let corners = corners_m
                    .iter()
                    .filter_map(|&p| map.map(p).map(mm))
                    .collect();
                cells.push(Cell {
                    corners,
                    density_kj_m3: w / 1e3,
                });
            }
        }
        let (lo, hi) = cells.iter().fold((f64::MAX, f64::MIN), |(a, b), c| {
            (a.min(c.density_kj_m3), b.max(c.density_kj_m3))
        });
        let range = if hi > lo { (lo, hi) } else { (lo, lo + 1e-9) };
        let extent = initial
            .outer
            .iter()
            .chain(&deformed.outer)
            .map(|p| p[0].abs().max(p[1].abs()))
            .fold(0.0, f64::max);
        let arc = Arc::from_q(&q);
        let towards_centre = (arc.kappa_per_m * m.outer_radius_m() > 1e-6).then_some(map.direction);
        let channels: Vec<String> = pose.pressures_pa[n]
            .iter()
            .map(|p| format!("{:.2}", p / 1e3))
            .collect();
        Ok(SectionFigure {
            title: format!(
                "Cross-section of module {} (Rivlin's flexure map): robot {robot_arg}, pose {}",
                n + 1,
                pose.id
            ),
            initial,
            deformed,
            cells,
            range,
            half_mm: extent * 1e3 * 1.12,
            towards_centre,
            notes: vec![
                format!(
                    "κ = {:.3} 1/m, φ = {:.1}°, l = {:.2} mm, λ1 = l/l_i = {:.4}; channel pressures {} kPa",
                    arc.kappa_per_m,
                    arc.phi_rad.to_degrees(),
                    arc.length_m * 1e3,
                    map.lambda1,
                    channels.join(", ")
                ),
                "Section coordinates X, Z of the module frame (plane strain: the transverse coordinate is kept, x* = 2x/(λ1(1 + √(1 + 2κx/λ1))))".to_string(),
            ],
        })
    }
}

/// A perceptually ordered colour map (viridis, 9 anchors, linear in between); `t ∈ [0, 1]`.
pub fn viridis(t: f64) -> RGBColor {
    const A: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    let t = t.clamp(0.0, 1.0) * (A.len() - 1) as f64;
    let k = (t.floor() as usize).min(A.len() - 2);
    let f = t - k as f64;
    let mix = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
    RGBColor(
        mix(A[k].0, A[k + 1].0),
        mix(A[k].1, A[k + 1].1),
        mix(A[k].2, A[k + 1].2),
    )
}

const WALL: RGBColor = RGBColor(190, 190, 190);
const OUTLINE: RGBColor = RGBColor(20, 20, 20);
const INITIAL: RGBColor = RGBColor(120, 120, 120);

fn mm_closed(v: &[[f64; 2]]) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = v.iter().map(|p| (p[0] * 1e3, p[1] * 1e3)).collect();
    if let Some(&first) = out.first() {
        out.push(first);
    }
    out
}

impl Figure for SectionFigure {
    fn height_px(&self, width_px: u32) -> u32 {
        (width_px as f64 * 0.56).round() as u32
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let s = Scale::of(root);
        let body = titled(root, &self.title)?;
        let (w, h) = body.dim_in_pixel();
        let (upper, lower) = body.split_vertically(h.saturating_sub(s.px(80.0)));
        let (left, rest) = upper.split_horizontally((w as f64 * 0.42) as u32);
        let (right, bar) = rest.split_horizontally((w as f64 * 0.42) as u32);
        let r = self.half_mm;

        for (k, panel) in [&left, &right].into_iter().enumerate() {
            let caption = if k == 0 {
                "initial section"
            } else {
                "deformed section, colour: (E/6)(I1 − 3)"
            };
            // One scale on both axes.
            let labels = (s.px(42.0), s.px(52.0));
            let dims = plot_dims(panel, s.px(8.0), labels, (caption, &s.caption()))?;
            let ((x0, x1), (z0, z1)) = equal_aspect((-r, r), (-r, r), dims);
            let mut chart = ChartBuilder::on(panel)
                .caption(caption, s.caption())
                .margin(s.px(8.0))
                .x_label_area_size(labels.0)
                .y_label_area_size(labels.1)
                .build_cartesian_2d(x0..x1, z0..z1)?;
            chart
                .configure_mesh()
                .x_desc("X [mm]")
                .y_desc("Z [mm]")
                .label_style(s.small())
                .axis_desc_style(s.label())
                .light_line_style(RGBColor(240, 240, 240))
                .bold_line_style(RGBColor(220, 220, 220))
                .x_labels(5)
                .y_labels(5)
                .draw()?;
            let outlines = if k == 0 {
                &self.initial
            } else {
                &self.deformed
            };
            if k == 0 {
                chart.draw_series(std::iter::once(Polygon::new(
                    mm_closed(&outlines.outer),
                    RGBColor(250, 235, 215).filled(),
                )))?;
                if let Some(p) = &outlines.passage {
                    chart
                        .draw_series(std::iter::once(Polygon::new(mm_closed(p), WHITE.filled())))?;
                }
            } else {
                let (lo, hi) = self.range;
                chart.draw_series(self.cells.iter().map(|c| {
                    let t = (c.density_kj_m3 - lo) / (hi - lo);
                    Polygon::new(c.corners.clone(), viridis(t).filled())
                }))?;
            }
            for (outer, inner) in outlines.chamber_outer.iter().zip(&outlines.chamber_inner) {
                chart.draw_series(std::iter::once(Polygon::new(
                    mm_closed(outer),
                    WALL.filled(),
                )))?;
                chart.draw_series(std::iter::once(Polygon::new(
                    mm_closed(inner),
                    WHITE.filled(),
                )))?;
            }
            let line = OUTLINE.stroke_width(s.px(1.5));
            chart.draw_series(std::iter::once(PathElement::new(
                mm_closed(&outlines.outer),
                line,
            )))?;
            if let Some(p) = &outlines.passage {
                chart.draw_series(std::iter::once(PathElement::new(mm_closed(p), line)))?;
            }
            for c in outlines.chamber_outer.iter().chain(&outlines.chamber_inner) {
                chart.draw_series(std::iter::once(PathElement::new(
                    mm_closed(c),
                    OUTLINE.stroke_width(s.px(1.0)),
                )))?;
            }
            if k == 1 {
                // The initial outline for comparison, dashed.
                let pts = mm_closed(&self.initial.outer);
                let dashes = pts
                    .windows(2)
                    .step_by(2)
                    .map(|w| PathElement::new(vec![w[0], w[1]], INITIAL.stroke_width(s.px(1.5))));
                chart.draw_series(dashes)?;
                if let Some(d) = self.towards_centre {
                    let (a, b) = ((0.0, 0.0), (d[0] * 0.45 * r, d[1] * 0.45 * r));
                    let style = RED.stroke_width(s.px(2.0));
                    chart.draw_series(std::iter::once(PathElement::new(vec![a, b], style)))?;
                    chart.draw_series(std::iter::once(Circle::new(b, s.px(4.0), RED.filled())))?;
                    chart.draw_series(std::iter::once(Text::new(
                        "to the centre of curvature".to_string(),
                        (b.0 * 1.05, b.1 * 1.05 + 0.04 * r),
                        s.small().color(&RED),
                    )))?;
                }
            }
        }
        self.draw_colour_bar(&bar, s)?;
        self.draw_legend(&lower, s)
    }
}

impl SectionFigure {
    fn draw_colour_bar<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        s: Scale,
    ) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let (lo, hi) = self.range;
        let (w, _) = area.dim_in_pixel();
        let mut chart = ChartBuilder::on(area)
            .caption("energy density", s.caption())
            .margin(s.px(8.0))
            .margin_top(s.px(20.0))
            .margin_right(w.saturating_sub(s.px(120.0)))
            .margin_bottom(s.px(50.0))
            .y_label_area_size(s.px(70.0))
            .build_cartesian_2d(0.0..1.0, lo..hi)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .disable_x_axis()
            .disable_y_mesh()
            .y_desc("(E/6)(I1 − 3) [kJ/m³]")
            .label_style(s.small())
            .axis_desc_style(s.label())
            .y_labels(6)
            .draw()?;
        let steps = 64;
        chart.draw_series((0..steps).map(|k| {
            let (a, b) = (k as f64 / steps as f64, (k + 1) as f64 / steps as f64);
            Rectangle::new(
                [(0.0, lo + a * (hi - lo)), (1.0, lo + b * (hi - lo))],
                viridis(0.5 * (a + b)).filled(),
            )
        }))?;
        Ok(())
    }

    fn draw_legend<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        s: Scale,
    ) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let y = s.i(12.0);
        let mut x = s.i(20.0);
        let gap = s.i(30.0);
        let text = |x: i32, t: &str| Text::new(t.to_string(), (x, y - s.i(7.0)), s.small());
        let sample = s.i(28.0);
        area.draw(&PathElement::new(
            vec![(x, y), (x + sample, y)],
            OUTLINE.stroke_width(s.px(1.5)),
        ))?;
        area.draw(&text(x + sample + s.i(6.0), "body and passage outlines"))?;
        x += sample + s.i(190.0) + gap;
        area.draw(&PathElement::new(
            vec![(x, y), (x + s.i(8.0), y)],
            INITIAL.stroke_width(s.px(1.5)),
        ))?;
        area.draw(&PathElement::new(
            vec![(x + s.i(14.0), y), (x + sample, y)],
            INITIAL.stroke_width(s.px(1.5)),
        ))?;
        area.draw(&text(x + sample + s.i(6.0), "initial outline (dashed)"))?;
        x += sample + s.i(170.0) + gap;
        area.draw(&Rectangle::new(
            [(x, y - s.i(6.0)), (x + sample, y + s.i(6.0))],
            WALL.filled(),
        ))?;
        area.draw(&text(
            x + sample + s.i(6.0),
            "chamber walls (chamber model), white: lumen",
        ))?;
        for (k, note) in self.notes.iter().enumerate() {
            area.draw(&Text::new(
                note.clone(),
                (s.i(20.0), y + s.i(16.0) + s.i(20.0) * k as i32),
                s.small(),
            ))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_ends() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(2.0), viridis(1.0));
    }
}
