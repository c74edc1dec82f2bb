//! `softarm plot shape`: the equilibrium shape of the arm in three orthographic views (front from
//! +z, side from −x, top from +y) and one isometric view, all at one scale \[mm\]: each module's
//! backbone arc, its chamber axes, deformed cross-section rings, tip bodies, the given tracked
//! points and the gravity direction. Several poses overlay in one colour each.

use plotters::coord::Shift;
use plotters::prelude::*;
use softarm::shape::{arm_shape, ArmShape, ShapeOptions};
use softarm::Robot;

use super::poses::Solved;
use super::style::{colour, padded, plot_dims, tint, titled, Figure, Scale};

/// A projection of world points \[mm\] onto a view's screen axes (u right, v up).
#[derive(Debug, Clone, Copy)]
pub struct View {
    /// Panel caption.
    pub caption: &'static str,
    /// Horizontal axis description.
    pub u_label: &'static str,
    /// Vertical axis description.
    pub v_label: &'static str,
    /// Screen right and up as world directions.
    pub right: [f64; 3],
    /// See `right`.
    pub up: [f64; 3],
    /// The vertical axis shows −v (top view: +z points down the page, labelled as z).
    pub v_negated: bool,
    /// Draw axes with ticks (orthographic) or a triad and a scale bar (isometric).
    pub ticks: bool,
}

const S2: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// The four views, in drawing order.
pub const VIEWS: [View; 4] = [
    View {
        caption: "front view (from +z)",
        u_label: "x [mm]",
        v_label: "y [mm]",
        right: [1.0, 0.0, 0.0],
        up: [0.0, 1.0, 0.0],
        v_negated: false,
        ticks: true,
    },
    View {
        caption: "side view (from −x)",
        u_label: "z [mm]",
        v_label: "y [mm]",
        right: [0.0, 0.0, 1.0],
        up: [0.0, 1.0, 0.0],
        v_negated: false,
        ticks: true,
    },
    View {
        caption: "top view (from +y)",
        u_label: "x [mm]",
        v_label: "z [mm] (down the page)",
        right: [1.0, 0.0, 0.0],
        up: [0.0, 0.0, -1.0],
        v_negated: true,
        ticks: true,
    },
    View {
        caption: "isometric view",
        u_label: "",
        v_label: "",
        right: [S2, 0.0, -S2],
        // (−1, 2, −1)/√6
        up: [
            -0.408_248_290_463_863,
            0.816_496_580_927_726,
            -0.408_248_290_463_863,
        ],
        v_negated: false,
        ticks: false,
    },
];

impl View {
    /// Screen coordinates \[mm\] of a world point \[m\].
    pub fn project(&self, p_m: [f64; 3]) -> (f64, f64) {
        let dot = |a: [f64; 3]| (a[0] * p_m[0] + a[1] * p_m[1] + a[2] * p_m[2]) * 1e3;
        (dot(self.right), dot(self.up))
    }
}

/// The shape figure.
pub struct ShapeFigure {
    /// Figure title.
    pub title: String,
    /// Per pose: its id and sampled shape.
    pub poses: Vec<(String, ArmShape, Vec<[f64; 3]>)>,
}

impl ShapeFigure {
    /// Samples every solved pose.
    ///
    /// # Errors
    /// A configuration the shape sampler refuses (cannot happen for a solved pose).
    pub fn new(robot: &Robot, robot_arg: &str, solved: &[Solved]) -> anyhow::Result<ShapeFigure> {
        // 20 chords per arc: within 10 µm of the arc up to θ = 1.5 rad on these arms, and fewer
        // joints for the bitmap backend's thick lines to round.
        let options = ShapeOptions {
            arc_points: 21,
            ..ShapeOptions::default()
        };
        let poses = solved
            .iter()
            .map(|s| {
                let shape = arm_shape(robot, &s.qs, &options)?;
                Ok((s.id.clone(), shape, s.given_points_m.clone()))
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        Ok(ShapeFigure {
            title: format!(
                "Equilibrium shape: robot {robot_arg}, {} pose{}",
                solved.len(),
                if solved.len() == 1 { "" } else { "s" }
            ),
            poses,
        })
    }

    /// Every world point drawn \[m\].
    fn all_points(&self) -> Vec<[f64; 3]> {
        let mut pts = vec![[0.0; 3]];
        for (_, shape, given) in &self.poses {
            for m in &shape.modules {
                pts.extend(&m.backbone_m);
                pts.extend(m.rings_m.iter().flatten());
                pts.extend(&m.tip_bodies_m);
                pts.push(m.tracked_point_m);
            }
            pts.extend(given);
        }
        pts
    }
}

/// Chart margins and label areas at 1000 px (scaled).
const MARGIN: f64 = 10.0;
const X_LABELS: f64 = 42.0;
const Y_LABELS: f64 = 58.0;

/// Line widths at 1000 px: backbone, chamber axis, ring.
pub const BACKBONE_W: f64 = 3.0;
const CHAMBER_W: f64 = 1.5;
const RING_W: f64 = 1.0;

impl Figure for ShapeFigure {
    fn height_px(&self, width_px: u32) -> u32 {
        (width_px as f64 * 0.78).round() as u32
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let s = Scale::of(root);
        let body = titled(root, &self.title)?;
        let (w, _) = body.dim_in_pixel();
        let (panels_area, legend_area) = body.split_horizontally((w as f64 * 0.8) as u32);
        let panels = panels_area.split_evenly((2, 2));

        // One scale for all views: the largest mm per pixel any view needs.
        let pts = self.all_points();
        let mut boxes = Vec::new();
        let mut per_px: f64 = 0.0;
        let mut dims_all = Vec::new();
        for (view, panel) in VIEWS.iter().zip(&panels) {
            let labels = if view.ticks {
                (s.px(X_LABELS), s.px(Y_LABELS))
            } else {
                (0, 0)
            };
            let dims = plot_dims(panel, s.px(MARGIN), labels, (view.caption, &s.caption()))?;
            let (mut u0, mut u1, mut v0, mut v1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
            for p in &pts {
                let (u, v) = view.project(*p);
                u0 = u0.min(u);
                u1 = u1.max(u);
                v0 = v0.min(v);
                v1 = v1.max(v);
            }
            let (u0, u1) = padded(u0, u1, 10.0, 0.08);
            let (v0, v1) = padded(v0, v1, 10.0, 0.08);
            per_px = per_px
                .max((u1 - u0) / dims.0 as f64)
                .max((v1 - v0) / dims.1 as f64);
            boxes.push(((u0, u1), (v0, v1)));
            dims_all.push(dims);
        }

        for (k, (view, panel)) in VIEWS.iter().zip(&panels).enumerate() {
            let (pw, ph) = dims_all[k];
            let ((u0, u1), (v0, v1)) = boxes[k];
            let (cu, cv) = (0.5 * (u0 + u1), 0.5 * (v0 + v1));
            let (hu, hv) = (0.5 * per_px * pw as f64, 0.5 * per_px * ph as f64);
            self.draw_view(panel, view, (cu - hu..cu + hu, cv - hv..cv + hv), s)?;
        }
        self.draw_legend(&legend_area, s)
    }
}

impl ShapeFigure {
    fn draw_view<DB: DrawingBackend>(
        &self,
        panel: &DrawingArea<DB, Shift>,
        view: &View,
        (ur, vr): (std::ops::Range<f64>, std::ops::Range<f64>),
        s: Scale,
    ) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let mut b = ChartBuilder::on(panel);
        b.caption(view.caption, s.caption()).margin(s.px(MARGIN));
        if view.ticks {
            b.x_label_area_size(s.px(X_LABELS))
                .y_label_area_size(s.px(Y_LABELS));
        }
        let mut chart = b.build_cartesian_2d(ur.clone(), vr.clone())?;
        if view.ticks {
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
                    // −0 would print as "-0".
                    format!("{}", if v == 0.0 { 0.0 } else { v })
                })
                .draw()?;
        } else {
            chart.plotting_area().draw(&Rectangle::new(
                [(ur.start, vr.start), (ur.end, vr.end)],
                RGBColor(200, 200, 200).stroke_width(1),
            ))?;
        }

        let proj = |p: &[f64; 3]| view.project(*p);
        for (k, (_, shape, given)) in self.poses.iter().enumerate() {
            let c = colour(k);
            for m in &shape.modules {
                for ring in &m.rings_m {
                    let mut pts: Vec<(f64, f64)> = ring.iter().map(proj).collect();
                    pts.push(pts[0]);
                    chart.draw_series(std::iter::once(PathElement::new(
                        pts,
                        tint(c, 0.45).stroke_width(s.px(RING_W)),
                    )))?;
                }
                for axis in &m.chamber_axes_m {
                    chart.draw_series(LineSeries::new(
                        axis.iter().map(proj),
                        tint(c, 0.55).stroke_width(s.px(CHAMBER_W)),
                    ))?;
                }
                chart.draw_series(LineSeries::new(
                    m.backbone_m.iter().map(proj),
                    c.stroke_width(s.px(BACKBONE_W)),
                ))?;
                chart.draw_series(
                    m.tip_bodies_m
                        .iter()
                        .map(|p| Circle::new(proj(p), s.px(4.0), c.mix(0.9).filled())),
                )?;
            }
            chart.draw_series(
                given
                    .iter()
                    .map(|p| Cross::new(proj(p), s.px(5.0), BLACK.stroke_width(s.px(1.5)))),
            )?;
        }
        // The base.
        chart.draw_series(std::iter::once(TriangleMarker::new(
            proj(&[0.0; 3]),
            s.px(6.0),
            BLACK.filled(),
        )))?;

        let span = (ur.end - ur.start).min(vr.end - vr.start);
        if let Some((_, shape, _)) = self.poses.first() {
            self.draw_gravity(&chart, view, shape.gravity_m_s2, (&ur, &vr), span, s)?;
        }
        if !view.ticks {
            self.draw_triad(&chart, view, (&ur, &vr), span, s)?;
        }
        Ok(())
    }

    /// The gravity direction: an arrow near the upper right, or ⊙/⊗ when along the line of sight.
    fn draw_gravity<DB: DrawingBackend>(
        &self,
        chart: &ChartContext<
            DB,
            Cartesian2d<
                plotters::coord::types::RangedCoordf64,
                plotters::coord::types::RangedCoordf64,
            >,
        >,
        view: &View,
        g: [f64; 3],
        (ur, vr): (&std::ops::Range<f64>, &std::ops::Range<f64>),
        span: f64,
        s: Scale,
    ) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let norm = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
        if norm == 0.0 {
            return Ok(());
        }
        let (gu, gv) = view.project(g.map(|x| x / norm * 1e-3));
        let c = (ur.end - 0.1 * span, vr.end - 0.14 * span);
        let colour = RGBColor(90, 90, 90);
        let area = chart.plotting_area();
        if gu.hypot(gv) < 0.2 {
            // Along the line of sight: towards the viewer (⊙) or away (⊗).
            let toward = {
                let n = cross(view.right, view.up);
                n[0] * g[0] + n[1] * g[1] + n[2] * g[2] > 0.0
            };
            area.draw(&Text::new(
                format!("g {}", if toward { "⊙" } else { "⊗" }),
                c,
                s.label().color(&colour),
            ))?;
            return Ok(());
        }
        let len = 0.1 * span / gu.hypot(gv);
        let tip = (c.0 + gu * len, c.1 + gv * len);
        area.draw(&PathElement::new(
            vec![c, tip],
            colour.stroke_width(s.px(2.0)),
        ))?;
        // Arrow head: two short strokes back from the tip.
        let (du, dv) = (gu * len * 0.3, gv * len * 0.3);
        for sign in [1.0, -1.0] {
            let back = (tip.0 - du + sign * 0.5 * dv, tip.1 - dv - sign * 0.5 * du);
            area.draw(&PathElement::new(
                vec![tip, back],
                colour.stroke_width(s.px(2.0)),
            ))?;
        }
        area.draw(&Text::new(
            "g".to_string(),
            (c.0 + 0.02 * span, c.1 + 0.02 * span),
            s.label().color(&colour),
        ))?;
        Ok(())
    }

    /// World axes triad and a scale bar (isometric view).
    fn draw_triad<DB: DrawingBackend>(
        &self,
        chart: &ChartContext<
            DB,
            Cartesian2d<
                plotters::coord::types::RangedCoordf64,
                plotters::coord::types::RangedCoordf64,
            >,
        >,
        view: &View,
        (ur, vr): (&std::ops::Range<f64>, &std::ops::Range<f64>),
        span: f64,
        s: Scale,
    ) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let area = chart.plotting_area();
        let o = (ur.start + 0.12 * span, vr.start + 0.14 * span);
        let len = 0.09 * span;
        for (k, name) in ["x", "y", "z"].iter().enumerate() {
            let mut e = [0.0; 3];
            e[k] = 1e-3;
            let (du, dv) = view.project(e);
            let tip = (o.0 + du * len, o.1 + dv * len);
            area.draw(&PathElement::new(
                vec![o, tip],
                BLACK.stroke_width(s.px(1.5)),
            ))?;
            area.draw(&Text::new(
                name.to_string(),
                (tip.0 + du * 0.02 * span, tip.1 + dv * 0.02 * span),
                s.label(),
            ))?;
        }
        // A round scale bar of about a fifth of the view.
        let bar = nice_length(0.2 * span);
        let y = vr.start + 0.05 * span;
        let x0 = ur.end - 0.06 * span - bar;
        area.draw(&PathElement::new(
            vec![(x0, y), (x0 + bar, y)],
            BLACK.stroke_width(s.px(5.0)),
        ))?;
        area.draw(&Text::new(
            format!("{} mm", bar),
            (x0, y + 0.045 * span),
            s.small(),
        ))?;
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
        let mut y = s.i(50.0);
        let step = s.i(24.0);
        let x = s.i(10.0);
        let sample = s.i(30.0);
        area.draw(&Text::new("Legend".to_string(), (x, y - step), s.caption()))?;
        let line = |area: &DrawingArea<DB, Shift>, y: i32, style: ShapeStyle, text: &str| {
            area.draw(&PathElement::new(vec![(x, y), (x + sample, y)], style))?;
            area.draw(&Text::new(
                text.to_string(),
                (x + sample + s.i(8.0), y - s.i(7.0)),
                s.small(),
            ))
        };
        for (k, (id, _, _)) in self.poses.iter().enumerate().take(12) {
            line(
                area,
                y,
                colour(k).stroke_width(s.px(BACKBONE_W)),
                &format!("pose {id}: backbone"),
            )?;
            y += step;
        }
        if self.poses.len() > 12 {
            area.draw(&Text::new(
                format!("… {} more poses", self.poses.len() - 12),
                (x, y - s.i(7.0)),
                s.small(),
            ))?;
            y += step;
        }
        let grey = RGBColor(90, 90, 90);
        line(
            area,
            y,
            tint(grey, 0.45).stroke_width(s.px(CHAMBER_W)),
            "chamber axes",
        )?;
        y += step;
        line(
            area,
            y,
            tint(grey, 0.45).stroke_width(s.px(RING_W)),
            "cross-sections (deformed)",
        )?;
        y += step;
        area.draw(&Circle::new((x + sample / 2, y), s.px(4.0), grey.filled()))?;
        area.draw(&Text::new(
            "tip bodies (centre of mass)".to_string(),
            (x + sample + s.i(8.0), y - s.i(7.0)),
            s.small(),
        ))?;
        y += step;
        if self.poses.iter().any(|(_, _, g)| !g.is_empty()) {
            area.draw(&Cross::new(
                (x + sample / 2, y),
                s.px(5.0),
                BLACK.stroke_width(s.px(1.5)),
            ))?;
            area.draw(&Text::new(
                "tracked points (given)".to_string(),
                (x + sample + s.i(8.0), y - s.i(7.0)),
                s.small(),
            ))?;
            y += step;
        }
        area.draw(&TriangleMarker::new(
            (x + sample / 2, y),
            s.px(6.0),
            BLACK.filled(),
        ))?;
        area.draw(&Text::new(
            "base (world origin)".to_string(),
            (x + sample + s.i(8.0), y - s.i(7.0)),
            s.small(),
        ))?;
        y += step;
        area.draw(&Text::new(
            "g: gravity direction".to_string(),
            (x, y - s.i(7.0)),
            s.small(),
        ))?;
        y += step;
        area.draw(&Text::new(
            "all views at one scale".to_string(),
            (x, y - s.i(7.0)),
            s.small(),
        ))?;
        Ok(())
    }
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The largest 1, 2 or 5 × 10^k not above `x` (x > 0).
pub fn nice_length(x: f64) -> f64 {
    let e = 10f64.powf(x.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * e)
        .find(|&v| v <= x)
        .unwrap_or(e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn views_are_right_handed_and_orthonormal() {
        for v in VIEWS {
            let n = cross(v.right, v.up);
            let len = |a: [f64; 3]| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
            let dot = v.right[0] * v.up[0] + v.right[1] * v.up[1] + v.right[2] * v.up[2];
            assert!((len(v.right) - 1.0).abs() < 1e-12 && (len(v.up) - 1.0).abs() < 1e-12);
            assert!(
                dot.abs() < 1e-12 && (len(n) - 1.0).abs() < 1e-12,
                "{}",
                v.caption
            );
        }
        // Front view: the viewer is at +z; side: at −x; top: at +y.
        assert_eq!(cross(VIEWS[0].right, VIEWS[0].up), [0.0, 0.0, 1.0]);
        assert_eq!(cross(VIEWS[1].right, VIEWS[1].up), [-1.0, 0.0, 0.0]);
        assert_eq!(cross(VIEWS[2].right, VIEWS[2].up), [0.0, 1.0, 0.0]);
    }

    #[test]
    fn nice_lengths() {
        assert_eq!(nice_length(23.0), 20.0);
        assert_eq!(nice_length(9.9), 5.0);
        assert_eq!(nice_length(1.0), 1.0);
        assert_eq!(nice_length(0.7), 0.5);
    }
}
