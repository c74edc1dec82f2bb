//! `softarm plot actuator`: the free-chamber actuator law `p(λ1) = (dW_C/dλ1)/(dv_C/dλ1)` of one
//! chamber (MODEL.md §4), braided and simplified (λ2 = 1) on one chart — the curves of
//! `softarm actuator`.

use plotters::coord::Shift;
use plotters::prelude::*;
use softarm::chamber::ChamberGeometry;
use softarm::ChamberModel;

use super::style::{colour, padded, titled, Figure, Scale};
use crate::actuator::parse_range;
use crate::energy::module_index;
use crate::input::malformed;
use crate::robot_cmd::load;

/// One model's curve: runs of consecutive valid points (a point outside the model's domain
/// breaks the curve) \[(λ1, kPa)\].
pub struct Curve {
    /// Legend text.
    pub name: String,
    /// Valid runs.
    pub runs: Vec<Vec<(f64, f64)>>,
}

/// The actuator figure.
pub struct ActuatorFigure {
    /// Figure title.
    pub title: String,
    /// Braided, then simplified.
    pub curves: Vec<Curve>,
    /// Stretch range.
    pub stretch: (f64, f64),
    /// A line describing the chamber.
    pub note: String,
}

impl ActuatorFigure {
    /// Computes both curves over the stretches `FIRST:LAST:STEP`.
    ///
    /// # Errors
    /// Malformed arguments (module, chamber, range); a curve with no valid point at all.
    pub fn new(
        robot_arg: &str,
        module: usize,
        chamber: usize,
        stretch: &str,
    ) -> anyhow::Result<ActuatorFigure> {
        let robot = load(robot_arg)?;
        let n = module_index(robot_arg, module, robot.modules().len())?;
        let m = &robot.modules()[n];
        if chamber == 0 || chamber > m.chambers().len() {
            return Err(malformed!(
                "--chamber {chamber}: module {module} of robot {robot_arg} has {} chamber(s), numbered from 1",
                m.chambers().len()
            )
            .into());
        }
        let stretches = parse_range(stretch)?;
        let ch = &m.chambers()[chamber - 1];
        let mut curves = Vec::new();
        for (model, name) in [
            (ChamberModel::Braided, "braided chamber"),
            (ChamberModel::Simplified, "simplified chamber (λ2 = 1)"),
        ] {
            let g = ChamberGeometry::new(ch, m.length_m(), m.youngs_modulus_pa(), model)
                .with_material(m.material());
            let mut runs = vec![vec![]];
            let mut invalid = 0;
            for &l in &stretches {
                match g.free_pressure(l) {
                    Ok(p) if p.is_finite() => runs.last_mut().unwrap().push((l, p / 1e3)),
                    _ => {
                        invalid += 1;
                        if !runs.last().unwrap().is_empty() {
                            runs.push(vec![]);
                        }
                    }
                }
            }
            runs.retain(|r| !r.is_empty());
            if runs.is_empty() {
                anyhow::bail!("the {name} model is outside its domain at every stretch of --stretch {stretch}");
            }
            let name = if invalid > 0 {
                format!("{name} ({invalid} points outside the domain)")
            } else {
                name.to_string()
            };
            curves.push(Curve { name, runs });
        }
        Ok(ActuatorFigure {
            title: format!(
                "Free-chamber actuator law: robot {robot_arg}, module {module}, chamber {chamber}"
            ),
            curves,
            stretch: (stretches[0], *stretches.last().unwrap()),
            note: format!(
                "r_ii = {:.2} mm, r_oi = {:.2} mm, γ0 = {:.1}°, l_i = {:.1} mm, E = {:.1} kPa; p = (dW_C/dλ1)/(dv_C/dλ1)",
                ch.inner_radius_m() * 1e3,
                ch.outer_radius_m() * 1e3,
                ch.braid_angle_rad().to_degrees(),
                m.length_m() * 1e3,
                m.youngs_modulus_pa() / 1e3
            ),
        })
    }
}

impl Figure for ActuatorFigure {
    fn height_px(&self, width_px: u32) -> u32 {
        (width_px as f64 * 0.62).round() as u32
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let s = Scale::of(root);
        let area = titled(root, &self.title)?;
        let pts = self.curves.iter().flat_map(|c| c.runs.iter().flatten());
        let (mut p0, mut p1) = (0.0f64, f64::MIN);
        for &(_, p) in pts {
            p0 = p0.min(p);
            p1 = p1.max(p);
        }
        let (p0, p1) = padded(p0, p1, 1e-3, 0.05);
        let (l0, l1) = padded(self.stretch.0, self.stretch.1, 1e-3, 0.0);
        let mut chart = ChartBuilder::on(&area)
            .caption(&self.note, s.small())
            .margin(s.px(14.0))
            .x_label_area_size(s.px(48.0))
            .y_label_area_size(s.px(70.0))
            .build_cartesian_2d(l0..l1, p0..p1)?;
        chart
            .configure_mesh()
            .x_desc("axial stretch λ1 [–]")
            .y_desc("pressure p [kPa]")
            .label_style(s.small())
            .axis_desc_style(s.label())
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(215, 215, 215))
            .draw()?;
        for (k, c) in self.curves.iter().enumerate() {
            let style = colour(k).stroke_width(s.px(if k == 0 { 3.0 } else { 2.0 }));
            for (r, run) in c.runs.iter().enumerate() {
                let series = chart.draw_series(LineSeries::new(run.iter().copied(), style))?;
                if r == 0 {
                    let len = s.i(30.0);
                    series
                        .label(c.name.clone())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + len, y)], style));
                }
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .label_font(s.small())
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .legend_area_size(s.px(40.0))
            .draw()?;
        Ok(())
    }
}
