//! `softarm plot validation`: per trial and channel, measured versus predicted pressure (grouped
//! bars, test trials shaded, like the paper's Fig. 4) and the tip position error per trial, with
//! the mean errors of [`softarm::validation`] in the legend.
//!
//! Predicted pressures are inverse statics at the measured positions; tip errors are forward
//! statics from the measured pressures (`softarm validate`'s two measures). When the data file
//! is a real STIFF-FLOP log (its name contains `stiff-flop-noload` or `stiff-flop-load1`), the
//! figure carries the data's acknowledgement. Over each trial's tip bars the figure writes the
//! trial's conditions: pressurised channels and the measured force's magnitude.

use plotters::coord::Shift;
use plotters::prelude::*;
use softarm::statics::ForwardOptions;
use softarm::validation::{aggregate, trial_errors_all, ModuleErrors, PRESSURISED_ABOVE_KPA};
use softarm::Split;

use super::style::{colour, footnote, tint, titled, Figure, Scale};
use crate::import_cmd::ACKNOWLEDGEMENT;
use crate::input::Malformed;
use crate::robot_cmd::load_arm;
use crate::validate_cmd::load_dataset;

/// One trial's bars.
#[derive(Debug, Clone)]
pub struct TrialBars {
    /// Trial id.
    pub id: String,
    /// Its split.
    pub split: Split,
    /// Measured pressures per module \[kPa\].
    pub measured_kpa: Vec<[f64; 3]>,
    /// Model pressures per module \[kPa\] (`None`: inverse statics failed).
    pub model_kpa: Option<Vec<[f64; 3]>>,
    /// Tip errors per module \[mm\] (`None`: forward statics failed).
    pub tip_mm: Option<Vec<f64>>,
    /// Per module, the number of pressurised channels (above
    /// [`PRESSURISED_ABOVE_KPA`]).
    pub channels: Vec<usize>,
    /// Per module, the magnitude of the measured force \[N\] (0 without a load).
    pub force_n: Vec<f64>,
}

impl TrialBars {
    /// The trial's conditions as drawn over its tip-error bars: pressurised channels per module
    /// ("2ch", modules joined by "/") and, with a measured force, its largest magnitude ("0.80 N").
    pub fn conditions(&self) -> String {
        let ch: Vec<String> = self.channels.iter().map(|c| format!("{c}ch")).collect();
        let f = self.force_n.iter().copied().fold(0.0, f64::max);
        if f > 0.0 {
            format!("{} {f:.2} N", ch.join("/"))
        } else {
            ch.join("/")
        }
    }
}

/// The validation figure.
pub struct ValidationFigure {
    /// Figure title.
    pub title: String,
    /// Per trial, data-set order.
    pub trials: Vec<TrialBars>,
    /// Mean errors per module: train, test, all.
    pub groups: [Vec<ModuleErrors>; 3],
    /// Caption lines under the figure.
    pub captions: Vec<String>,
}

impl ValidationFigure {
    /// Computes both measures for every trial of `data`.
    ///
    /// # Errors
    /// Malformed robot or data set (exit 2).
    pub fn new(robot_arg: &str, data: &str, captions: &[String]) -> anyhow::Result<Self> {
        let arm = load_arm(robot_arg)?;
        let ds = load_dataset(data)?;
        ds.check_against(arm.robot(), data)
            .map_err(|e| Malformed(e.to_string()))?;
        let errors = trial_errors_all(&arm, &ds, &ForwardOptions::default())
            .map_err(|e| Malformed(format!("{data}: {e}")))?;
        let n = arm.module_count();
        let groups = [
            aggregate(&errors, n, |s| s == Split::Train),
            aggregate(&errors, n, |s| s == Split::Test),
            aggregate(&errors, n, |_| true),
        ];
        let trials = ds
            .rows
            .iter()
            .zip(&errors)
            .map(|(t, e)| TrialBars {
                id: t.id.clone(),
                split: t.split,
                measured_kpa: t
                    .modules
                    .iter()
                    .map(|m| m.pressures_pa.map(|p| p / 1e3))
                    .collect(),
                model_kpa: arm
                    .inverse_statics(&t.positions_world_m(), &t.loads(arm.robot()))
                    .ok()
                    .map(|s| {
                        s.modules
                            .iter()
                            .map(|m| m.pressures_pa.map(|p| p / 1e3))
                            .collect()
                    }),
                tip_mm: e.tip_mm.clone(),
                channels: (0..t.modules.len())
                    .map(|m| t.pressurised_channels(m, PRESSURISED_ABOVE_KPA * 1e3))
                    .collect(),
                force_n: (0..t.modules.len())
                    .map(|m| t.force_magnitude_n(m))
                    .collect(),
            })
            .collect();
        let file = std::path::Path::new(data)
            .file_name()
            .map_or(data.to_string(), |f| f.to_string_lossy().into_owned());
        let mut lines = vec![
            format!("Data: {file}; model: robot {robot_arg}."),
            "Model pressures: inverse statics at the measured positions; tip error: forward statics from the measured pressures.".to_string(),
            format!("Over each trial's tip bars: pressurised channels (above {PRESSURISED_ABOVE_KPA} kPa) and the measured force's magnitude."),
        ];
        lines.extend(captions.iter().cloned());
        if data.contains("stiff-flop-noload") || data.contains("stiff-flop-load1") {
            lines.extend(ACKNOWLEDGEMENT.lines().map(str::to_string));
        }
        Ok(ValidationFigure {
            title: format!("Validation: robot {robot_arg} on {file}"),
            trials,
            groups,
            captions: lines,
        })
    }

    fn modules(&self) -> usize {
        self.trials.first().map_or(0, |t| t.measured_kpa.len())
    }
}

/// Shading of the test trials.
const TEST_SHADE: RGBColor = RGBColor(232, 232, 240);

/// "x.xx" or "–" for NaN (no trial computed in the group).
fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.2}")
    } else {
        "–".into()
    }
}

impl Figure for ValidationFigure {
    fn height_px(&self, width_px: u32) -> u32 {
        (width_px as f64 * 0.72).round() as u32
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let s = Scale::of(root);
        let body = titled(root, &self.title)?;
        let (w, h) = body.dim_in_pixel();
        let foot = s.px(20.0 + 17.0 * self.captions.len() as f64);
        let (main, bottom) = body.split_vertically(h.saturating_sub(foot));
        let (charts, legend) = main.split_horizontally((w as f64 * 0.74) as u32);
        let (_, ch) = charts.dim_in_pixel();
        let (top, low) = charts.split_vertically((ch as f64 * 0.6) as u32);
        let nt = self.trials.len();
        let nm = self.modules();
        let x_range = 0.5..nt as f64 + 0.5;
        let labels: Vec<String> = self
            .trials
            .iter()
            .map(|t| format!("{} {}", t.id, t.split.as_str()).trim().to_string())
            .collect();
        let formatter = |x: &f64| {
            let k = x.round();
            if (x - k).abs() < 1e-9 && k >= 1.0 && k as usize <= labels.len() {
                labels[k as usize - 1].clone()
            } else {
                String::new()
            }
        };

        // Pressures.
        let pmax = self
            .trials
            .iter()
            .flat_map(|t| {
                t.measured_kpa
                    .iter()
                    .flatten()
                    .chain(t.model_kpa.iter().flatten().flatten())
            })
            .fold(1.0f64, |a, &b| a.max(b));
        let pmin = self
            .trials
            .iter()
            .flat_map(|t| {
                t.measured_kpa
                    .iter()
                    .flatten()
                    .chain(t.model_kpa.iter().flatten().flatten())
            })
            .fold(0.0f64, |a, &b| a.min(b));
        let mut chart = ChartBuilder::on(&top)
            .caption(
                "pressure per trial and channel: measured vs model",
                s.caption(),
            )
            .margin(s.px(10.0))
            .x_label_area_size(s.px(40.0))
            .y_label_area_size(s.px(64.0))
            .build_cartesian_2d(x_range.clone(), (pmin * 1.08)..(pmax * 1.08))?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(nt.max(1))
            .x_label_formatter(&formatter)
            .x_desc("trial (split)")
            .y_desc("gauge pressure [kPa]")
            .label_style(s.small())
            .axis_desc_style(s.label())
            .light_line_style(RGBColor(240, 240, 240))
            .bold_line_style(RGBColor(220, 220, 220))
            .draw()?;
        self.shade_tests(&mut chart, pmin * 1.08, pmax * 1.08)?;
        let bars = (nm * 3 * 2).max(1) as f64;
        let bw = 0.84 / bars;
        for (i, t) in self.trials.iter().enumerate() {
            let x0 = (i + 1) as f64 - 0.42;
            for m in 0..nm {
                for k in 0..3 {
                    let slot = ((m * 3 + k) * 2) as f64;
                    let c = colour(k);
                    let xa = x0 + slot * bw;
                    chart.draw_series(std::iter::once(Rectangle::new(
                        [(xa, 0.0), (xa + bw, t.measured_kpa[m][k])],
                        c.filled(),
                    )))?;
                    match &t.model_kpa {
                        Some(p) => {
                            let r = [(xa + bw, 0.0), (xa + 2.0 * bw, p[m][k])];
                            chart.draw_series(std::iter::once(Rectangle::new(
                                r,
                                tint(c, 0.6).filled(),
                            )))?;
                            chart.draw_series(std::iter::once(Rectangle::new(
                                r,
                                c.stroke_width(s.px(1.0)),
                            )))?;
                        }
                        None => {
                            chart.draw_series(std::iter::once(Text::new(
                                "×".to_string(),
                                (xa + bw, pmax * 0.05),
                                s.small(),
                            )))?;
                        }
                    }
                }
            }
        }

        // Tip errors.
        let tmax = self
            .trials
            .iter()
            .flat_map(|t| t.tip_mm.iter().flatten())
            .fold(1.0f64, |a, &b| a.max(b));
        let mut chart = ChartBuilder::on(&low)
            .caption(
                "tip position error per trial (forward statics)",
                s.caption(),
            )
            .margin(s.px(10.0))
            .x_label_area_size(s.px(40.0))
            .y_label_area_size(s.px(64.0))
            .build_cartesian_2d(x_range, 0.0..tmax * 1.2)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(nt.max(1))
            .x_label_formatter(&formatter)
            .x_desc("trial (split)")
            .y_desc("tip error [mm]")
            .label_style(s.small())
            .axis_desc_style(s.label())
            .light_line_style(RGBColor(240, 240, 240))
            .bold_line_style(RGBColor(220, 220, 220))
            .draw()?;
        self.shade_tests(&mut chart, 0.0, tmax * 1.2)?;
        let bw = 0.6 / nm.max(1) as f64;
        for (i, t) in self.trials.iter().enumerate() {
            let x0 = (i + 1) as f64 - 0.3;
            for m in 0..nm {
                let xa = x0 + m as f64 * bw;
                match &t.tip_mm {
                    Some(e) => {
                        chart.draw_series(std::iter::once(Rectangle::new(
                            [(xa, 0.0), (xa + bw, e[m])],
                            colour(3 + m).filled(),
                        )))?;
                    }
                    None => {
                        chart.draw_series(std::iter::once(Text::new(
                            "×".to_string(),
                            (xa, tmax * 0.05),
                            s.small(),
                        )))?;
                    }
                }
            }
            let top = t
                .tip_mm
                .as_ref()
                .map_or(0.0, |e| e.iter().copied().fold(0.0, f64::max));
            chart.draw_series(std::iter::once(Text::new(
                t.conditions(),
                (x0, top + tmax * 0.1),
                s.small(),
            )))?;
        }
        self.draw_legend(&legend, s)?;
        let refs: Vec<&str> = self.captions.iter().map(String::as_str).collect();
        footnote(&bottom, &refs)
    }
}

type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

impl ValidationFigure {
    /// Shades the test trials' columns.
    fn shade_tests<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
        lo: f64,
        hi: f64,
    ) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        chart.draw_series(
            self.trials
                .iter()
                .enumerate()
                .filter(|(_, t)| t.split == Split::Test)
                .map(|(i, _)| {
                    let x = (i + 1) as f64;
                    Rectangle::new([(x - 0.5, lo), (x + 0.5, hi)], TEST_SHADE.filled())
                }),
        )?;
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
        let x = s.i(8.0);
        let mut y = s.i(40.0);
        let step = s.i(22.0);
        let sw = s.i(18.0);
        let text = |x: i32, y: i32, t: String| Text::new(t, (x, y - s.i(7.0)), s.small());
        area.draw(&Text::new("Legend".to_string(), (x, y - step), s.caption()))?;
        for k in 0..3 {
            let c = colour(k);
            area.draw(&Rectangle::new(
                [(x, y - s.i(6.0)), (x + sw, y + s.i(6.0))],
                c.filled(),
            ))?;
            area.draw(&text(x + sw + s.i(6.0), y, format!("p{} measured", k + 1)))?;
            y += step;
            let r = [(x, y - s.i(6.0)), (x + sw, y + s.i(6.0))];
            area.draw(&Rectangle::new(r, tint(c, 0.6).filled()))?;
            area.draw(&Rectangle::new(r, c.stroke_width(s.px(1.0))))?;
            area.draw(&text(x + sw + s.i(6.0), y, format!("p{} model", k + 1)))?;
            y += step;
        }
        area.draw(&Rectangle::new(
            [(x, y - s.i(6.0)), (x + sw, y + s.i(6.0))],
            TEST_SHADE.filled(),
        ))?;
        area.draw(&text(x + sw + s.i(6.0), y, "test trials (shaded)".into()))?;
        y += step;
        area.draw(&text(x, y, "×: statics failed".into()))?;
        y += step;
        let [train, test, all] = &self.groups;
        for m in 0..self.modules() {
            area.draw(&Rectangle::new(
                [(x, y - s.i(6.0)), (x + sw, y + s.i(6.0))],
                colour(3 + m).filled(),
            ))?;
            area.draw(&text(
                x + sw + s.i(6.0),
                y,
                format!("module {} tip error", m + 1),
            ))?;
            y += step;
            let means = [
                format!("mean |Δp| [kPa]: train {}", num(train[m].pressure_mae_kpa)),
                format!(
                    "  test {}, all {}",
                    num(test[m].pressure_mae_kpa),
                    num(all[m].pressure_mae_kpa)
                ),
                format!("mean tip error [mm]: train {}", num(train[m].tip_mae_mm)),
                format!(
                    "  test {}, all {}",
                    num(test[m].tip_mae_mm),
                    num(all[m].tip_mae_mm)
                ),
            ];
            for line in means {
                area.draw(&text(x, y, line))?;
                y += step;
            }
        }
        Ok(())
    }
}
