//! The plot of a sweep: success rate (0 to 1) against the uncertainty level
//! X, one line per strategy through its cells' rates, each cell's Wilson
//! 95 % interval a translucent bar of the strategy's colour. Strategies
//! are shifted sideways by a little (1.2 % of the axis each) so that
//! their bars do not hide one another; the shift is drawn, not data.
//!
//! SVG by plotters' SVG backend (no font library needed): each strategy's
//! line is one `<polyline>` of stroke width 2 (the axes' and ticks' are 1),
//! each cell's rate a `<circle>`, intervals and the legend's keys `<rect>`s.

use plotters::prelude::*;

use super::report::SweepReport;
use super::SweepError;

/// Line colours, one per strategy in order (then repeated).
const COLOURS: [RGBColor; 4] =
    [RGBColor(31, 119, 180), RGBColor(214, 39, 40), RGBColor(44, 160, 44), RGBColor(148, 103, 189)];

/// Plot size, pixels.
const SIZE: (u32, u32) = (800, 500);

fn plot_error<E: std::fmt::Debug>(e: E) -> SweepError {
    SweepError::Plot(format!("{e:?}"))
}

/// The SVG text of the plot of `report`.
pub fn plot_svg(report: &SweepReport) -> Result<String, SweepError> {
    let s = &report.settings;
    let (lo, hi) =
        s.levels.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &l| (a.min(l), b.max(l)));
    let span = if hi > lo { hi - lo } else { 1.0 };
    let (x0, x1) = (lo - 0.08 * span, hi + 0.08 * span);
    let width = x1 - x0;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        let title =
            format!("{} task {}: success rate, Wilson 95 % ({} trials per point)", s.scene, s.task, s.trials);
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(x0..x1, 0.0..1.0)
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .light_line_style(TRANSPARENT)
            .x_desc("uncertainty level X")
            .y_desc("success rate")
            .draw()
            .map_err(plot_error)?;
        let n = s.strategies.len() as f64;
        for (i, &strategy) in s.strategies.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            let shift = (i as f64 - (n - 1.0) / 2.0) * 0.012 * width;
            let of: Vec<_> =
                report.results.iter().filter(|c| c.strategy == strategy && c.trials > 0).collect();
            let half = 0.008 * width;
            chart
                .draw_series(of.iter().map(|c| {
                    let x = c.level + shift;
                    Rectangle::new([(x - half, c.ci_low), (x + half, c.ci_high)], colour.mix(0.3).filled())
                }))
                .map_err(plot_error)?;
            let points: Vec<(f64, f64)> = of.iter().map(|c| (c.level + shift, c.success_rate)).collect();
            chart
                .draw_series(points.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                .map_err(plot_error)?;
            chart
                .draw_series(LineSeries::new(points, colour.stroke_width(2)))
                .map_err(plot_error)?
                .label(strategy.name())
                .legend(move |(x, y)| Rectangle::new([(x, y - 3), (x + 18, y + 3)], colour.filled()));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerLeft)
            .draw()
            .map_err(plot_error)?;
        root.present().map_err(plot_error)?;
    }
    Ok(svg)
}
