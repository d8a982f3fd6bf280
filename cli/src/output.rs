//! CSV files and PNG plots of runs, shared by `simulate`, `cosim` and `drive`.

use std::io::Write;
use std::path::{Path, PathBuf};

use plotters::prelude::*;
use spherebot_plant::Outputs;

/// Where a run goes, for every command that runs a scenario.
#[derive(clap::Args, Clone, Debug)]
pub struct RunOutput {
    /// Write the run as CSV (`t` and docs/model.md's public names).
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    /// Draw the run as a PNG (path, posture angles, swing rate, contact force).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Write the run as a self-contained 3-D replay page (HTML; see `spherebot view`).
    #[arg(long)]
    pub view: Option<PathBuf>,
    /// Waypoints drawn in the `--view` page (set by a command that has them).
    #[arg(skip)]
    pub waypoints: Vec<(f64, f64)>,
    /// No progress bar and no summary.
    #[arg(long, short)]
    pub quiet: bool,
}

impl RunOutput {
    /// Write the CSV and the plot of `rows`. Called after a failed run too,
    /// so that nothing computed is lost.
    pub fn write(&self, title: &str, rows: &[(f64, Outputs)]) -> Result<(), String> {
        if let Some(p) = &self.out {
            write_csv(p, rows)?;
        }
        if let Some(p) = &self.plot {
            plot(p, title, rows)?;
        }
        if let Some(p) = &self.view {
            crate::view::write_run(p, title, rows, &self.waypoints).map_err(|e| e.to_string())?;
        }
        Ok(())
    }

    /// For an error message: where the rows computed before the failure went.
    pub fn saved_note(&self) -> String {
        self.out.as_ref().map(|p| format!(" (rows up to the failure written to {})", p.display())).unwrap_or_default()
    }

    /// Say which files were written (unless quiet).
    pub fn report(&self) {
        if !self.quiet {
            for p in [&self.out, &self.plot, &self.view].into_iter().flatten() {
                eprintln!("wrote {}", p.display());
            }
        }
    }
}

/// The CSV header: `t` and then docs/model.md's public names, in order.
pub fn csv_header() -> String {
    let mut h = String::from("t");
    for n in Outputs::names() {
        h.push(',');
        h.push_str(n);
    }
    h
}

/// Writes rows as they come; numbers in Rust's shortest round-trip form, so
/// a CSV read back gives the very same f64 values.
pub struct CsvWriter<W: Write> {
    out: W,
}

impl<W: Write> CsvWriter<W> {
    /// Start a CSV (writes the header).
    pub fn new(mut out: W) -> std::io::Result<Self> {
        writeln!(out, "{}", csv_header())?;
        Ok(CsvWriter { out })
    }

    /// One row.
    pub fn row(&mut self, t: f64, o: &Outputs) -> std::io::Result<()> {
        write!(self.out, "{t}")?;
        for v in o.to_array() {
            write!(self.out, ",{v}")?;
        }
        writeln!(self.out)
    }

    /// Flush and finish.
    pub fn finish(mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

/// Write a whole run to a CSV file.
pub fn write_csv(path: &Path, rows: &[(f64, Outputs)]) -> Result<(), String> {
    let f = std::fs::File::create(path).map_err(|e| format!("cannot create {}: {e}", path.display()))?;
    let mut w =
        CsvWriter::new(std::io::BufWriter::new(f)).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    for (t, o) in rows {
        w.row(*t, o).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    w.finish().map_err(|e| format!("cannot write {}: {e}", path.display()))
}

fn range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() || !hi.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-6);
    (lo - pad, hi + pad)
}

/// Plot a run as the paper's figures do: the x–y path, the posture angles
/// over time, and the gimbal swing rate, plus the normal contact force.
pub fn plot(path: &Path, title: &str, rows: &[(f64, Outputs)]) -> Result<(), String> {
    plot_with_waypoints(path, title, rows, &[])
}

/// [`plot`], with `waypoints` (x, y) drawn on the path panel.
pub fn plot_with_waypoints(
    path: &Path,
    title: &str,
    rows: &[(f64, Outputs)],
    waypoints: &[[f64; 2]],
) -> Result<(), String> {
    plot_inner(path, title, rows, waypoints).map_err(|e| format!("cannot draw {}: {e}", path.display()))
}

fn plot_inner(
    path: &Path,
    title: &str,
    rows: &[(f64, Outputs)],
    waypoints: &[[f64; 2]],
) -> Result<(), Box<dyn std::error::Error>> {
    let root = BitMapBackend::new(path, (1400, 1450)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 28))?;
    let panels = root.split_evenly((3, 2));
    let t_end = rows.last().map(|r| r.0).unwrap_or(1.0).max(1e-9);

    // (a) path of the shell centre on the ground.
    {
        let (x0, x1) = range(rows.iter().map(|r| r.1.x).chain(waypoints.iter().map(|w| w[0])));
        let (y0, y1) = range(rows.iter().map(|r| r.1.y).chain(waypoints.iter().map(|w| w[1])));
        // Equal scales on both axes, so the path's shape is true.
        let span = (x1 - x0).max(y1 - y0);
        let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
        let mut ch = ChartBuilder::on(&panels[0])
            .caption("path of the shell centre", ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(cx - span / 2.0..cx + span / 2.0, cy - span / 2.0..cy + span / 2.0)?;
        ch.configure_mesh().x_desc("x [m]").y_desc("y [m]").draw()?;
        ch.draw_series(LineSeries::new(rows.iter().map(|r| (r.1.x, r.1.y)), BLUE.stroke_width(2)))?;
        if !waypoints.is_empty() {
            ch.draw_series(waypoints.iter().map(|w| Cross::new((w[0], w[1]), 8, MAGENTA.stroke_width(3))))?
                .label("waypoints")
                .legend(|(x, y)| Cross::new((x, y), 6, MAGENTA.stroke_width(3)));
        }
        if let Some(first) = rows.first() {
            ch.draw_series(std::iter::once(Circle::new((first.1.x, first.1.y), 5, GREEN.filled())))?
                .label("start")
                .legend(|(x, y)| Circle::new((x, y), 5, GREEN.filled()));
        }
        if let Some(last) = rows.last() {
            ch.draw_series(std::iter::once(Circle::new((last.1.x, last.1.y), 5, RED.filled())))?
                .label("end")
                .legend(|(x, y)| Circle::new((x, y), 5, RED.filled()));
        }
        ch.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
    }

    type Get = fn(&Outputs) -> f64;
    // (b) posture angles.
    let posture: [(&str, Get, RGBColor); 4] = [
        ("lean u", |o| o.lean, BLUE),
        ("heading phi", |o| o.heading, RED),
        ("swing alpha", |o| o.swing, GREEN),
        ("tilt beta", |o| o.tilt, MAGENTA),
    ];
    time_panel(&panels[1], "posture angles", "angle [rad]", t_end, rows, &posture, None)?;

    // (c) gimbal swing rate.
    let swing: [(&str, Get, RGBColor); 1] = [("swing_rate", |o| o.swing_rate, BLUE)];
    time_panel(&panels[2], "gimbal swing rate", "swing_rate [rad/s]", t_end, rows, &swing, None)?;

    // (d) contact normal force, to judge the model's validity (the axis always shows 0).
    let (lo, hi) = range(rows.iter().map(|r| r.1.contact_fz));
    let normal: [(&str, Get, RGBColor); 1] = [("contact_fz", |o| o.contact_fz, RED)];
    let caption = "normal contact force (must stay > 0)";
    time_panel(&panels[3], caption, "contact_fz [N]", t_end, rows, &normal, Some((lo.min(0.0), hi)))?;

    // (e) the axle direction m = R_S·e_y in world axes (from the quaternion):
    // the 3-D motion, smooth through the pole (m_z = ±1: axle vertical).
    let axle_series: [(&str, Get, RGBColor); 3] = [
        ("m_x", |o| 2.0 * (o.q_x * o.q_y - o.q_w * o.q_z), BLUE),
        ("m_y", |o| 1.0 - 2.0 * (o.q_x * o.q_x + o.q_z * o.q_z), RED),
        ("m_z (1: axle vertical)", |o| 2.0 * (o.q_y * o.q_z + o.q_w * o.q_x), GREEN),
    ];
    time_panel(&panels[4], "axle direction (world)", "component [1]", t_end, rows, &axle_series, Some((-1.05, 1.05)))?;

    // (f) the gimbal IMU: accelerometer (specific force, gimbal axes).
    let imu_series: [(&str, Get, RGBColor); 3] =
        [("imu_ax", |o| o.imu_ax, BLUE), ("imu_ay", |o| o.imu_ay, RED), ("imu_az", |o| o.imu_az, GREEN)];
    time_panel(&panels[5], "gimbal IMU accelerometer", "specific force [m/s2]", t_end, rows, &imu_series, None)?;
    root.present()?;
    Ok(())
}

type Panel<'a> = plotters::drawing::DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// One curve of a panel: its label, how to read it from the outputs, its colour.
type Series<'a> = (&'a str, fn(&Outputs) -> f64, RGBColor);

/// One panel of time series.
fn time_panel(
    area: &Panel<'_>,
    caption: &str,
    y_desc: &str,
    t_end: f64,
    rows: &[(f64, Outputs)],
    series: &[Series<'_>],
    fixed: Option<(f64, f64)>,
) -> Result<(), Box<dyn std::error::Error>> {
    let (lo, hi) = fixed
        .unwrap_or_else(|| range(rows.iter().flat_map(|r| series.iter().map(|s| (s.1)(&r.1)).collect::<Vec<_>>())));
    let mut ch = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, lo..hi)?;
    ch.configure_mesh().x_desc("t [s]").y_desc(y_desc).draw()?;
    for &(name, get, color) in series {
        ch.draw_series(LineSeries::new(rows.iter().map(|r| (r.0, get(&r.1))), color.stroke_width(2)))?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    ch.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
    Ok(())
}
