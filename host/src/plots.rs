//! Figures like the paper's Fig. 2–5, for one or several runs overlaid on the same axes.
//!
//! * `task_positions`: each task axis vs time, desired (dashed grey) and each run (solid);
//! * `task_errors`: `x^d − x` per task axis vs time;
//! * `error_norms`: `‖e_k‖` per task vs time (left) and the accumulated norms (right).
//!
//! Each is written as PNG and SVG. Text is laid out with `ab_glyph` (no system fontconfig) in
//! DejaVu Sans, embedded in the binary by the `dejavu` crate so figures work on a machine with no
//! fonts installed; `$HMPC_FONT` names another TrueType file to use instead.

use crate::run::Run;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const RUN_COLOURS: [RGBColor; 4] = [
    RGBColor(200, 30, 30),
    RGBColor(30, 80, 200),
    RGBColor(20, 140, 60),
    RGBColor(150, 60, 170),
];
const DESIRED: RGBColor = RGBColor(110, 110, 110);

static FONT: OnceLock<Result<(), String>> = OnceLock::new();

/// Registers the figure font once: `$HMPC_FONT` if set, else the embedded DejaVu Sans.
/// `Err` names the file that could not be used.
pub fn ensure_font() -> Result<(), String> {
    FONT.get_or_init(|| {
        let bytes: &'static [u8] = match std::env::var("HMPC_FONT") {
            Ok(path) if !path.is_empty() => {
                let bytes = std::fs::read(&path)
                    .map_err(|e| format!("HMPC_FONT={path}: cannot read the font: {e}"))?;
                Box::leak(bytes.into_boxed_slice())
            }
            _ => dejavu::sans::regular(),
        };
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
            .map_err(|_| "the figure font is not a usable TrueType font".to_string())
    })
    .clone()
}

fn colour(i: usize) -> RGBColor {
    RUN_COLOURS[i % RUN_COLOURS.len()]
}

type DrawResult = Result<(), String>;

/// One line: label, colour, dashed, points.
type Series = (String, RGBColor, bool, Vec<(f64, f64)>);

fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

fn time_range(runs: &[&Run]) -> (f64, f64) {
    let end = runs
        .iter()
        .flat_map(|r| r.samples.last().map(|s| s.t))
        .fold(0.0f64, f64::max);
    (0.0, if end > 0.0 { end } else { 1.0 })
}

fn padded(lo: f64, hi: f64) -> (f64, f64) {
    let span = (hi - lo).abs().max(1e-6);
    (lo - 0.08 * span, hi + 0.08 * span)
}

/// One time-series panel: `series` = (label, colour, dashed, points).
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    y_label: &str,
    t_range: (f64, f64),
    series: &[Series],
) -> DrawResult {
    panel_xy(area, title, "time t [s]", y_label, t_range, series)
}

/// One panel of `series` over `x_range`.
fn panel_xy<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    t_range: (f64, f64),
    series: &[Series],
) -> DrawResult {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (_, _, _, pts) in series {
        for &(_, y) in pts {
            if y.is_finite() {
                lo = lo.min(y);
                hi = hi.max(y);
            }
        }
    }
    if !lo.is_finite() {
        (lo, hi) = (0.0, 1.0);
    }
    let (lo, hi) = padded(lo, hi);
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(38)
        .y_label_area_size(62)
        .build_cartesian_2d(t_range.0..t_range.1, lo..hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err)?;
    for (label, c, dashed, pts) in series {
        let style = ShapeStyle::from(*c).stroke_width(2);
        let legend_style = style;
        if *dashed {
            chart
                .draw_series(DashedLineSeries::new(pts.iter().copied(), 6, 4, style))
                .map_err(err)?
                .label(label.as_str())
                .legend(move |(x, y)| {
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(0, 0), (7, 0)], legend_style)
                        + PathElement::new(vec![(11, 0), (18, 0)], legend_style)
                });
        } else {
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), style))
                .map_err(err)?
                .label(label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], legend_style));
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(err)?;
    Ok(())
}

/// Panels of a run's per-axis figures: one row per task, one column per axis of the widest.
fn grid(run: &Run) -> (usize, usize) {
    let rows = run.axis_names.iter().map(Vec::len).max().unwrap_or(0);
    (run.task_names.len().max(1), rows.max(1))
}

fn draw_positions<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, runs: &[&Run]) -> DrawResult {
    root.fill(&WHITE).map_err(err)?;
    let t_range = time_range(runs);
    let Some(first) = runs.first() else {
        return root.present().map_err(err);
    };
    let (tasks, rows) = grid(first);
    let cells = root.split_evenly((tasks, rows));
    for (idx, cell) in cells.iter().enumerate() {
        let (k, r) = (idx / rows, idx % rows);
        let Some(&axis) = first.axis_names[k].get(r) else {
            continue; // a task with fewer axes than the widest
        };
        let mut series = vec![(
            "desired".to_string(),
            DESIRED,
            true,
            first
                .samples
                .iter()
                .map(|s| (s.t, s.desired[k][r]))
                .collect(),
        )];
        for (i, run) in runs.iter().enumerate() {
            series.push((
                run.controller.clone(),
                colour(i),
                false,
                run.samples.iter().map(|s| (s.t, s.actual[k][r])).collect(),
            ));
        }
        let title = format!("{} {axis}: position", first.task_names[k]);
        panel(cell, &title, &format!("{axis} [m]"), t_range, &series)?;
    }
    root.present().map_err(err)
}

fn draw_errors<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, runs: &[&Run]) -> DrawResult {
    root.fill(&WHITE).map_err(err)?;
    let t_range = time_range(runs);
    let Some(first) = runs.first() else {
        return root.present().map_err(err);
    };
    let (tasks, rows) = grid(first);
    let cells = root.split_evenly((tasks, rows));
    for (idx, cell) in cells.iter().enumerate() {
        let (k, r) = (idx / rows, idx % rows);
        let Some(&axis) = first.axis_names[k].get(r) else {
            continue; // a task with fewer axes than the widest
        };
        let series: Vec<_> = runs
            .iter()
            .enumerate()
            .map(|(i, run)| {
                (
                    run.controller.clone(),
                    colour(i),
                    false,
                    run.samples.iter().map(|s| (s.t, s.error()[k][r])).collect(),
                )
            })
            .collect();
        let title = format!("{} {axis}: error x_d - x", first.task_names[k]);
        panel(cell, &title, &format!("error {axis} [m]"), t_range, &series)?;
    }
    root.present().map_err(err)
}

fn draw_norms<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, runs: &[&Run]) -> DrawResult {
    root.fill(&WHITE).map_err(err)?;
    let t_range = time_range(runs);
    let cells = root.split_evenly((1, 2));
    let mut norms = Vec::new();
    let mut accumulated = Vec::new();
    for (i, run) in runs.iter().enumerate() {
        for k in 0..run.task_names.len() {
            norms.push((
                format!("{} ‖e_{}‖", run.controller, run.task_names[k]),
                colour(i),
                k > 0,
                run.samples
                    .iter()
                    .map(|s| (s.t, s.error_norm()[k]))
                    .collect(),
            ));
        }
        let mut total = 0.0;
        accumulated.push((
            format!(
                "{} Σ({})",
                run.controller,
                run.task_names
                    .iter()
                    .map(|n| format!("‖e_{n}‖"))
                    .collect::<Vec<_>>()
                    .join("+")
            ),
            colour(i),
            false,
            run.samples
                .iter()
                .map(|s| {
                    total += s.error_norm().iter().sum::<f64>();
                    (s.t, total)
                })
                .collect(),
        ));
    }
    if let [left, right] = cells.as_slice() {
        panel(left, "task error norms", "‖e‖ [m]", t_range, &norms)?;
        panel(
            right,
            "accumulated error norms",
            "accumulated ‖e‖ [m]",
            t_range,
            &accumulated,
        )?;
    }
    root.present().map_err(err)
}

type Drawer = fn(&[&Run], &Path, (u32, u32)) -> DrawResult;

#[allow(clippy::too_many_arguments)]
fn figure(
    dir: &Path,
    name: &str,
    size: (u32, u32),
    runs: &[&Run],
    png: Drawer,
    svg: Drawer,
    written: &mut Vec<PathBuf>,
    errors: &mut Vec<String>,
) {
    let svg_path = dir.join(format!("{name}.svg"));
    match ensure_font().and_then(|()| svg(runs, &svg_path, size)) {
        Ok(()) => written.push(svg_path),
        Err(e) => errors.push(format!("{}: {e}", svg_path.display())),
    }
    let png_path = dir.join(format!("{name}.png"));
    match ensure_font().and_then(|()| png(runs, &png_path, size)) {
        Ok(()) => written.push(png_path),
        Err(e) => errors.push(format!("{}: {e}", png_path.display())),
    }
}

macro_rules! drawers {
    ($draw:ident) => {
        (
            |runs: &[&Run], path: &Path, size: (u32, u32)| {
                $draw(BitMapBackend::new(path, size).into_drawing_area(), runs)
            },
            |runs: &[&Run], path: &Path, size: (u32, u32)| {
                $draw(SVGBackend::new(path, size).into_drawing_area(), runs)
            },
        )
    };
}

/// Writes `task_positions`, `task_errors` and `error_norms` as PNG and SVG into `dir`, with
/// every run in `runs` overlaid (e.g. WBC and MPC). Returns the files written; if any figure
/// failed, the error lists each failure (the others are still written).
pub fn write_figures(runs: &[&Run], dir: &Path) -> Result<Vec<PathBuf>, String> {
    if runs.is_empty() {
        return Err("no runs to plot".into());
    }
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut written = Vec::new();
    let mut errors = Vec::new();
    let (p_png, p_svg) = drawers!(draw_positions);
    figure(
        dir,
        "task_positions",
        (1100, 800),
        runs,
        p_png,
        p_svg,
        &mut written,
        &mut errors,
    );
    let (e_png, e_svg) = drawers!(draw_errors);
    figure(
        dir,
        "task_errors",
        (1100, 800),
        runs,
        e_png,
        e_svg,
        &mut written,
        &mut errors,
    );
    let (n_png, n_svg) = drawers!(draw_norms);
    figure(
        dir,
        "error_norms",
        (1200, 500),
        runs,
        n_png,
        n_svg,
        &mut written,
        &mut errors,
    );
    if errors.is_empty() {
        Ok(written)
    } else {
        Err(errors.join("; "))
    }
}

/// The robustness study's figure (`robustness.png`, `.svg`): accumulated error against payload
/// and against mass scale, hierarchy held against measurement noise, one line per controller,
/// each axis swept with the others at nominal.
pub fn write_study_figure(study: &crate::study::Study, dir: &Path) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut written = Vec::new();
    let svg = dir.join("robustness.svg");
    ensure_font()?;
    draw_study(
        SVGBackend::new(&svg, (1500, 450)).into_drawing_area(),
        study,
    )
    .map_err(|e| format!("{}: {e}", svg.display()))?;
    written.push(svg);
    let png = dir.join("robustness.png");
    draw_study(
        BitMapBackend::new(&png, (1500, 450)).into_drawing_area(),
        study,
    )
    .map_err(|e| format!("{}: {e}", png.display()))?;
    written.push(png);
    Ok(written)
}

fn draw_study<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    study: &crate::study::Study,
) -> DrawResult {
    use crate::study::Axis;
    root.fill(&WHITE).map_err(err)?;
    let cells = root.split_evenly((1, 3));
    let value = |axis: Axis, p: &crate::study::Point| match axis {
        Axis::Payload => p.payload,
        Axis::MassScale => p.mass_scale,
        Axis::Noise => p.noise[0],
        Axis::TorqueLimit => p.torque_scale.unwrap_or(0.0),
    };
    let panels = [
        (
            Axis::Payload,
            "accumulated error vs payload",
            "payload at the top task [kg]",
            false,
        ),
        (
            Axis::MassScale,
            "accumulated error vs mass scale",
            "plant mass / model mass",
            false,
        ),
        (
            Axis::Noise,
            "hierarchy held vs noise",
            "sigma_q [rad] (sigma_qd = 10 sigma_q)",
            true,
        ),
    ];
    for (cell, (axis, title, x_label, held)) in cells.iter().zip(panels) {
        let sweep = study.sweep(axis);
        let mut series = Vec::new();
        for (i, name) in ["wbc", "mpc"].iter().enumerate() {
            let pts: Vec<(f64, f64)> = sweep
                .iter()
                .filter_map(|(p, outs)| {
                    let r = outs[i].result.as_ref().ok()?;
                    let y = if held {
                        r.hierarchy_held_fraction
                    } else {
                        r.accumulated_error_norm
                    };
                    Some((value(axis, p), y))
                })
                .collect();
            series.push((name.to_string(), colour(i), false, pts));
        }
        let (lo, hi) = sweep
            .iter()
            .map(|(p, _)| value(axis, p))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                (l.min(v), h.max(v))
            });
        let range = if lo < hi {
            (lo, hi)
        } else {
            (lo - 1.0, lo + 1.0)
        };
        let y_label = if held {
            "hierarchy held (share of samples)"
        } else {
            "accumulated ||e|| [m]"
        };
        panel_xy(cell, title, x_label, y_label, range, &series)?;
    }
    root.present().map_err(err)
}
