//! `spherebot view`: a run as one self-contained 3-D replay page (HTML).
//!
//! The page embeds the run's chart-free columns as float32 numbers (base64,
//! column-major, in a JSON block) and the script bundle that
//! `scripts/build-viewer.sh` builds from `viewer/` (three.js and the page
//! script, minified, with three.js's licence notice) into
//! `target/viewer/viewer.js`. The bundle is looked up at run time, never
//! compiled in, so building the CLI needs no Node.
//!
//! The page poses the robot from `q_*`, `drive_angle` and `tilt` only. A CSV
//! without `drive_angle` (written before that column existed) is accepted:
//! then drive_angle = spin − swing (docs/model.md: drive_angle = v − α, and
//! swing = spin − drive_angle), noted in the page. The shell radius R and the
//! pendulum length l are fitted to the `pendulum_x/y/z` columns (p = C −
//! l·R_P·e_z with C = (x, y, R)), which checks the pose against the plant's
//! own output, unless given with `--radius` / `--length`.
//!
//! Waypoints come from `--waypoints "x1,y1 x2,y2 …"` and from comment lines
//! of the CSV (`# waypoints: x1,y1 x2,y2 …`, `# arrival_radius: 0.2`), which a
//! controller may write before the header; comment lines are skipped anywhere.

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::Args;
use spherebot_plant::Outputs;

/// The environment variable that names the bundle, as `--bundle` does.
pub const BUNDLE_ENV: &str = "SPHEREBOT_VIEWER_BUNDLE";
/// The command that builds the bundle, for error messages.
pub const BUILD_COMMAND: &str = "scripts/build-viewer.sh";

/// Columns the page needs to pose the robot (`drive_angle` may be replaced, see the module doc).
const POSE: [&str; 9] = ["t", "x", "y", "q_w", "q_x", "q_y", "q_z", "drive_angle", "tilt"];
/// Columns embedded for the readouts, where present.
const READOUTS: [&str; 6] = ["lean", "tau_drive", "tau_steer", "contact_fx", "contact_fy", "contact_fz"];
/// Defaults of docs/model.md, used where the run does not give R and l.
const DEFAULT_R: f64 = 0.3;
const DEFAULT_L: f64 = 0.15;
/// Largest allowed RMS misfit of the pendulum columns to the pose, m.
const FIT_TOLERANCE: f64 = 1e-6;

/// Errors of `spherebot view`.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// The CSV could not be read.
    #[error("cannot read {path}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The CSV is malformed.
    #[error("{path} line {line}: {msg}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        msg: String,
    },
    /// A column the page needs is missing.
    #[error("{path}: no column `{name}` in the header{hint}")]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The column.
        name: &'static str,
        /// What would do instead.
        hint: &'static str,
    },
    /// Bad `--waypoints` or `# waypoints:` text.
    #[error("waypoints `{text}`: {msg} (expected \"x1,y1 x2,y2 …\" in metres)")]
    Waypoints {
        /// The text given.
        text: String,
        /// What is wrong.
        msg: String,
    },
    /// A bad option value.
    #[error("{name} = {value}: {msg}")]
    Option {
        /// The option.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The bound.
        msg: &'static str,
    },
    /// The script bundle has not been built.
    #[error(
        "the 3-D viewer's script bundle is missing (looked for {looked}); build it with `{BUILD_COMMAND}` \
         (run from the repository; it needs Node and npm, which scripts/setup.sh installs), \
         or give its path with --bundle or {BUNDLE_ENV}"
    )]
    BundleMissing {
        /// The paths tried, comma-separated.
        looked: String,
    },
    /// The bundle file is not the viewer's bundle.
    #[error("{path} is not the viewer's script bundle (no `spherebotView` in it); rebuild it with `{BUILD_COMMAND}`")]
    BundleInvalid {
        /// The file.
        path: PathBuf,
    },
    /// The page could not be written.
    #[error("cannot write {path}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

/// Options of `spherebot view`.
#[derive(Args, Debug)]
pub struct ViewArgs {
    /// The CSV of a run, as `simulate`, `cosim`, `drive` and `control` write it.
    pub csv: PathBuf,
    /// The page to write: one self-contained HTML file (no server, no network).
    #[arg(long, short)]
    pub out: PathBuf,
    /// Waypoints to draw, "x1,y1 x2,y2 …" (m), after any in the CSV's `# waypoints:` line.
    #[arg(long, allow_hyphen_values = true)]
    pub waypoints: Option<String>,
    /// Radius of the circle drawn round each waypoint, m (default: the CSV's `# arrival_radius:`, else 0.2).
    #[arg(long)]
    pub arrival_radius: Option<f64>,
    /// Shell radius R, m (default: fitted to the pendulum columns, else 0.3).
    #[arg(long)]
    pub radius: Option<f64>,
    /// Pendulum length l, m (default: fitted to the pendulum columns, else 0.15).
    #[arg(long)]
    pub length: Option<f64>,
    /// The page title (default: the CSV's file name).
    #[arg(long)]
    pub title: Option<String>,
    /// The script bundle (default: $SPHEREBOT_VIEWER_BUNDLE, else target/viewer/viewer.js of the build).
    #[arg(long)]
    pub bundle: Option<PathBuf>,
}

/// A run as named columns.
#[derive(Debug, Clone, Default)]
pub struct Table {
    names: Vec<String>,
    cols: Vec<Vec<f64>>,
}

impl Table {
    /// The rows of a run held in memory (what `simulate` and the others write as CSV).
    pub fn from_rows(rows: &[(f64, Outputs)]) -> Table {
        let mut names = vec!["t".to_string()];
        names.extend(Outputs::names().map(str::to_string));
        let mut cols = vec![Vec::with_capacity(rows.len()); names.len()];
        for (t, o) in rows {
            cols[0].push(*t);
            for (k, v) in o.to_array().iter().enumerate() {
                cols[k + 1].push(*v);
            }
        }
        Table { names, cols }
    }

    fn col(&self, name: &str) -> Option<&[f64]> {
        self.names.iter().position(|n| n == name).map(|k| self.cols[k].as_slice())
    }

    fn rows(&self) -> usize {
        self.cols.first().map_or(0, Vec::len)
    }
}

/// What a CSV's comment lines say.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Meta {
    /// `# waypoints: x1,y1 x2,y2 …`
    pub waypoints: Vec<(f64, f64)>,
    /// `# arrival_radius: r`
    pub arrival_radius: Option<f64>,
}

/// Parse "x1,y1 x2,y2 …" (spaces or semicolons between points).
pub fn parse_waypoints(text: &str) -> Result<Vec<(f64, f64)>, ViewError> {
    let err = |msg: String| ViewError::Waypoints { text: text.to_string(), msg };
    let mut out = Vec::new();
    for point in text.split(|c: char| c.is_whitespace() || c == ';').filter(|s| !s.is_empty()) {
        let (a, b) = point.split_once(',').ok_or_else(|| err(format!("`{point}` is not x,y")))?;
        let parse = |s: &str| {
            s.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| err(format!("`{s}` is not a finite number")))
        };
        out.push((parse(a)?, parse(b)?));
    }
    Ok(out)
}

/// Read a run's CSV: a header line of names, then rows of numbers; `#` lines anywhere are comments.
pub fn read_table(path: &Path) -> Result<(Table, Meta), ViewError> {
    let text = std::fs::read_to_string(path).map_err(|source| ViewError::Read { path: path.into(), source })?;
    parse_table(&text, path)
}

fn parse_table(text: &str, path: &Path) -> Result<(Table, Meta), ViewError> {
    let csv_err = |line: usize, msg: String| ViewError::Csv { path: path.into(), line, msg };
    let mut meta = Meta::default();
    let mut table: Option<Table> = None;
    for (k, line) in text.lines().enumerate() {
        let lineno = k + 1;
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        if let Some(comment) = line.strip_prefix('#') {
            if let Some((key, value)) = comment.split_once(':') {
                match key.trim() {
                    "waypoints" => meta.waypoints.extend(parse_waypoints(value)?),
                    "arrival_radius" => {
                        let r = value.trim().parse::<f64>().ok().filter(|r| r.is_finite() && *r > 0.0);
                        meta.arrival_radius =
                            Some(r.ok_or_else(|| {
                                csv_err(lineno, format!("arrival_radius `{}` is not > 0", value.trim()))
                            })?);
                    }
                    _ => {}
                }
            }
            continue;
        }
        match &mut table {
            None => {
                let names: Vec<String> = line.split(',').map(|s| s.trim().to_string()).collect();
                if names.first().map(String::as_str) != Some("t") {
                    return Err(csv_err(lineno, format!("the header must start with `t`, found `{line}`")));
                }
                table = Some(Table { cols: vec![Vec::new(); names.len()], names });
            }
            Some(tab) => {
                let mut n = 0;
                for (j, field) in line.split(',').enumerate() {
                    if j >= tab.names.len() {
                        return Err(csv_err(lineno, format!("more than the header's {} columns", tab.names.len())));
                    }
                    let v: f64 = field
                        .trim()
                        .parse()
                        .map_err(|e| csv_err(lineno, format!("column `{}`: `{field}`: {e}", tab.names[j])))?;
                    if !v.is_finite() {
                        return Err(csv_err(lineno, format!("column `{}` is {v}", tab.names[j])));
                    }
                    tab.cols[j].push(v);
                    n += 1;
                }
                if n != tab.names.len() {
                    return Err(csv_err(lineno, format!("{n} columns, the header has {}", tab.names.len())));
                }
            }
        }
    }
    let table = table.ok_or_else(|| csv_err(1, "no header line".into()))?;
    if table.rows() == 0 {
        return Err(csv_err(1, "no rows".into()));
    }
    Ok((table, meta))
}

/// How a page is made.
#[derive(Debug, Clone, Default)]
pub struct ViewOptions {
    /// The page title.
    pub title: String,
    /// Waypoints to draw, m.
    pub waypoints: Vec<(f64, f64)>,
    /// Circle round each waypoint, m (default 0.2).
    pub arrival_radius: Option<f64>,
    /// Shell radius R (default: fitted, else 0.3 m).
    pub radius: Option<f64>,
    /// Pendulum length l (default: fitted, else 0.15 m).
    pub length: Option<f64>,
    /// The bundle (default: see [`find_bundle`]).
    pub bundle: Option<PathBuf>,
}

/// What was written.
#[derive(Debug, Clone)]
pub struct PageSummary {
    /// Bytes of the page.
    pub bytes: usize,
    /// Rows embedded.
    pub rows: usize,
    /// Notes shown in the page (fallbacks used), also printed by the CLI.
    pub notes: Vec<String>,
}

/// The bundle: `explicit`, else $SPHEREBOT_VIEWER_BUNDLE, else
/// `target/viewer/viewer.js` of the target directory holding this executable,
/// of this source tree, or of the working directory.
pub fn find_bundle(explicit: Option<&Path>) -> Result<PathBuf, ViewError> {
    let mut looked = Vec::new();
    if let Some(p) = explicit {
        looked.push(p.to_path_buf());
    } else if let Some(p) = std::env::var_os(BUNDLE_ENV) {
        looked.push(PathBuf::from(p));
    } else {
        if let Some(target) = std::env::current_exe().ok().and_then(|e| e.parent()?.parent().map(Path::to_path_buf)) {
            looked.push(target.join("viewer/viewer.js"));
        }
        looked.push(Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/viewer/viewer.js"));
        looked.push(PathBuf::from("target/viewer/viewer.js"));
    }
    if let Some(found) = looked.iter().find(|p| p.is_file()) {
        return Ok(found.clone());
    }
    Err(ViewError::BundleMissing {
        looked: looked.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "),
    })
}

/// Least-squares fit of R and l to the pendulum columns, with the RMS misfit:
/// p = (x, y, R) − l·d, d = R_P·e_z, R_P = R_S·Ry(−drive_angle)·Rx(tilt).
fn fit_geometry(x: &[f64], y: &[f64], q: [&[f64]; 4], da: &[f64], tilt: &[f64], p: [&[f64]; 3]) -> (f64, f64, f64) {
    // Unknowns (l, R): −d_x·l = p_x − x, −d_y·l = p_y − y, −d_z·l + R = p_z.
    let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let n = x.len();
    let mut ds = Vec::with_capacity(n);
    for i in 0..n {
        let d = pendulum_axis([q[0][i], q[1][i], q[2][i], q[3][i]], da[i], tilt[i]);
        let (ex, ey, ez) = (p[0][i] - x[i], p[1][i] - y[i], p[2][i]);
        a11 += d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        a12 += -d[2];
        a22 += 1.0;
        b1 += -d[0] * ex - d[1] * ey - d[2] * ez;
        b2 += ez;
        ds.push(d);
    }
    let det = a11 * a22 - a12 * a12;
    let l = (b1 * a22 - a12 * b2) / det;
    let r = (a11 * b2 - a12 * b1) / det;
    let mut sq = 0.0;
    for (i, d) in ds.iter().enumerate() {
        let e = [p[0][i] - (x[i] - l * d[0]), p[1][i] - (y[i] - l * d[1]), p[2][i] - (r - l * d[2])];
        sq += e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
    }
    (r, l, (sq / n as f64).sqrt())
}

/// R_S·Ry(−drive_angle)·Rx(tilt)·e_z, with R_S the rotation of the unit quaternion (w, x, y, z).
fn pendulum_axis(q: [f64; 4], drive_angle: f64, tilt: f64) -> [f64; 3] {
    let v = [0.0, -tilt.sin(), tilt.cos()]; // Rx(tilt)·e_z
    let (s, c) = (-drive_angle).sin_cos();
    let v = [c * v[0] + s * v[2], v[1], -s * v[0] + c * v[2]]; // Ry(−drive_angle)·v
    let norm = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    let (w, u) = (q[0] / norm, [q[1] / norm, q[2] / norm, q[3] / norm]);
    // v' = v + 2w(u×v) + 2u×(u×v)
    let cross =
        |a: [f64; 3], b: [f64; 3]| [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let uv = cross(u, v);
    let uuv = cross(u, uv);
    [v[0] + 2.0 * (w * uv[0] + uuv[0]), v[1] + 2.0 * (w * uv[1] + uuv[1]), v[2] + 2.0 * (w * uv[2] + uuv[2])]
}

const B64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

fn base64(bytes: &[u8]) -> String {
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                s.push(B64[((n >> (18 - 6 * k)) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// A JSON string literal that is also safe inside a `<script>` element.
fn json_string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '<' | '>' | '&' => out.push_str(&format!("\\u{:04x}", c as u32)),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn html_text(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

fn check_positive(name: &'static str, v: Option<f64>) -> Result<(), ViewError> {
    match v {
        Some(value) if !(value.is_finite() && value > 0.0) => {
            Err(ViewError::Option { name, value, msg: "must be finite and > 0" })
        }
        _ => Ok(()),
    }
}

/// Make the page's HTML from a run.
pub fn render_page(table: &Table, opts: &ViewOptions, source: &Path) -> Result<(String, PageSummary), ViewError> {
    check_positive("--radius", opts.radius)?;
    check_positive("--length", opts.length)?;
    check_positive("--arrival-radius", opts.arrival_radius)?;
    let missing = |name: &'static str, hint: &'static str| ViewError::MissingColumn { path: source.into(), name, hint };
    let mut notes = Vec::new();
    let n = table.rows();
    let need = |name: &'static str| table.col(name).ok_or_else(|| missing(name, ""));
    let (t, x, y, tilt) = (need("t")?, need("x")?, need("y")?, need("tilt")?);
    let q = [need("q_w")?, need("q_x")?, need("q_y")?, need("q_z")?];
    let fallback;
    let drive_angle: &[f64] = match table.col("drive_angle") {
        Some(c) => c,
        None => {
            let hint = " (and no `spin` and `swing` to compute it as spin − swing)";
            let (spin, swing) = (
                table.col("spin").ok_or_else(|| missing("drive_angle", hint))?,
                table.col("swing").ok_or_else(|| missing("drive_angle", hint))?,
            );
            fallback = spin.iter().zip(swing).map(|(s, a)| s - a).collect::<Vec<f64>>();
            notes.push(
                "no drive_angle column: drive_angle = spin − swing (docs/model.md), a CSV from before that column"
                    .into(),
            );
            &fallback
        }
    };
    for i in 0..n {
        let norm = (q[0][i].powi(2) + q[1][i].powi(2) + q[2][i].powi(2) + q[3][i].powi(2)).sqrt();
        if (norm - 1.0).abs() > 1e-6 {
            return Err(ViewError::Csv {
                path: source.into(),
                line: i + 2,
                msg: format!("|q| = {norm}: q_w, q_x, q_y, q_z is not a unit quaternion"),
            });
        }
        if i > 0 && t[i] < t[i - 1] {
            return Err(ViewError::Csv {
                path: source.into(),
                line: i + 2,
                msg: format!("t = {} goes back from {}", t[i], t[i - 1]),
            });
        }
    }

    // R and l: given, else fitted to the pendulum columns, else docs/model.md's defaults.
    let (mut radius, mut length) = (opts.radius, opts.length);
    if radius.is_none() || length.is_none() {
        match (table.col("pendulum_x"), table.col("pendulum_y"), table.col("pendulum_z")) {
            (Some(px), Some(py), Some(pz)) => {
                let (r, l, rms) = fit_geometry(x, y, q, drive_angle, tilt, [px, py, pz]);
                if rms <= FIT_TOLERANCE && r.is_finite() && l.is_finite() && l > 0.0 && l < r {
                    radius = radius.or(Some(r));
                    length = length.or(Some(l));
                } else {
                    notes.push(format!(
                        "the pendulum columns do not fit the pose from q, drive_angle, tilt (R = {r:.4} m, l = {l:.4} m, \
                         RMS misfit {rms:.2e} m): R and l are docs/model.md's defaults unless given"
                    ));
                }
            }
            _ => notes.push("no pendulum columns: R and l are docs/model.md's defaults unless given".into()),
        }
    }
    let radius = radius.unwrap_or(DEFAULT_R);
    let length = length.unwrap_or(DEFAULT_L);

    // The columns, float32, column-major, little-endian.
    let mut names: Vec<&str> = POSE.to_vec();
    let mut cols: Vec<&[f64]> = vec![t, x, y, q[0], q[1], q[2], q[3], drive_angle, tilt];
    for name in READOUTS {
        if let Some(c) = table.col(name) {
            names.push(name);
            cols.push(c);
        }
    }
    let mut bytes = Vec::with_capacity(4 * n * cols.len());
    for c in &cols {
        for v in *c {
            bytes.extend_from_slice(&(*v as f32).to_le_bytes());
        }
    }
    let bundle_path = find_bundle(opts.bundle.as_deref())?;
    let bundle = std::fs::read_to_string(&bundle_path)
        .map_err(|source| ViewError::Read { path: bundle_path.clone(), source })?;
    if !bundle.contains("spherebotView") {
        return Err(ViewError::BundleInvalid { path: bundle_path });
    }

    let waypoints = opts.waypoints.iter().map(|(a, b)| format!("[{a},{b}]")).collect::<Vec<_>>().join(",");
    let json = format!(
        "{{\"version\":1,\"title\":{},\"radius\":{radius},\"length\":{length},\"notes\":[{}],\"columns\":[{}],\
         \"rows\":{n},\"waypoints\":[{waypoints}],\"arrival_radius\":{},\"data\":\"{}\"}}",
        json_string(&opts.title),
        notes.iter().map(|s| json_string(s)).collect::<Vec<_>>().join(","),
        names.iter().map(|s| json_string(s)).collect::<Vec<_>>().join(","),
        opts.arrival_radius.unwrap_or(0.2),
        base64(&bytes),
    );
    // A `</script` inside the bundle would end its element; `<\/script` means the same in JS.
    let bundle = bundle.replace("</script", "<\\/script");
    let html = format!(
        "<!doctype html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <meta name=\"generator\" content=\"spherebot view {}\">\n<title>{}</title>\n</head>\n<body>\n\
         <script id=\"spherebot-data\" type=\"application/json\">{json}</script>\n<script>\n{bundle}\n</script>\n\
         </body>\n</html>\n",
        env!("CARGO_PKG_VERSION"),
        html_text(&opts.title),
    );
    let summary = PageSummary { bytes: html.len(), rows: n, notes };
    Ok((html, summary))
}

/// Write the page of a run to `path`.
pub fn write_page(path: &Path, table: &Table, opts: &ViewOptions, source: &Path) -> Result<PageSummary, ViewError> {
    let (html, summary) = render_page(table, opts, source)?;
    let write_err = |source| ViewError::Write { path: path.into(), source };
    let mut f = std::fs::File::create(path).map_err(write_err)?;
    f.write_all(html.as_bytes()).map_err(write_err)?;
    Ok(summary)
}

/// Write the page of a run held in memory (`--view` of `simulate` and the others).
pub fn write_run(
    path: &Path,
    title: &str,
    rows: &[(f64, Outputs)],
    waypoints: &[(f64, f64)],
) -> Result<PageSummary, ViewError> {
    let opts = ViewOptions { title: title.to_string(), waypoints: waypoints.to_vec(), ..ViewOptions::default() };
    write_page(path, &Table::from_rows(rows), &opts, Path::new("(the run)"))
}

/// Run `spherebot view`.
pub fn run(a: ViewArgs) -> crate::CliResult {
    let (table, meta) = read_table(&a.csv)?;
    let mut waypoints = meta.waypoints;
    if let Some(w) = &a.waypoints {
        waypoints.extend(parse_waypoints(w)?);
    }
    let title = a.title.clone().unwrap_or_else(|| {
        a.csv.file_name().map(|s| format!("spherebot: {}", s.to_string_lossy())).unwrap_or_else(|| "spherebot".into())
    });
    let opts = ViewOptions {
        title,
        waypoints,
        arrival_radius: a.arrival_radius.or(meta.arrival_radius),
        radius: a.radius,
        length: a.length,
        bundle: a.bundle.clone(),
    };
    let summary = write_page(&a.out, &table, &opts, &a.csv)?;
    for note in &summary.notes {
        eprintln!("note: {note}");
    }
    eprintln!("wrote {} ({} rows, {} bytes)", a.out.display(), summary.rows, summary.bytes);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        // RFC 4648, section 10.
        for (raw, enc) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(raw.as_bytes()), enc);
        }
    }

    #[test]
    fn waypoints_parse_and_reject() {
        assert_eq!(parse_waypoints("3,0 3,3  0,3;0,0").unwrap(), vec![(3.0, 0.0), (3.0, 3.0), (0.0, 3.0), (0.0, 0.0)]);
        assert_eq!(parse_waypoints("-3,0").unwrap(), vec![(-3.0, 0.0)]);
        assert!(parse_waypoints("3 0").is_err());
        assert!(parse_waypoints("3,x").is_err());
        assert!(parse_waypoints("nan,1").is_err());
    }

    #[test]
    fn csv_comments_give_waypoints_and_bad_rows_are_named() {
        let p = Path::new("r.csv");
        let (t, m) = parse_table("# waypoints: 1,2 3,4\n# arrival_radius: 0.3\nt,x\n0,1\n0.5,2\n", p).unwrap();
        assert_eq!(m.waypoints, vec![(1.0, 2.0), (3.0, 4.0)]);
        assert_eq!(m.arrival_radius, Some(0.3));
        assert_eq!(t.col("x").unwrap(), &[1.0, 2.0]);
        let e = parse_table("t,x\n0,1\n0.5\n", p).unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("1 columns"), "{e}");
        let e = parse_table("t,x\n0,NaN\n", p).unwrap_err().to_string();
        assert!(e.contains("column `x`"), "{e}");
    }

    #[test]
    fn a_missing_bundle_says_how_to_build_it() {
        let e = find_bundle(Some(Path::new("/nonexistent/viewer.js"))).unwrap_err().to_string();
        assert!(e.contains("scripts/build-viewer.sh") && e.contains("/nonexistent/viewer.js"), "{e}");
    }

    #[test]
    fn a_csv_without_drive_angle_uses_spin_minus_swing_and_says_so() {
        let dir = std::env::temp_dir().join(format!("spherebot-view-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let bundle = dir.join("viewer.js");
        std::fs::write(&bundle, "window.spherebotView = 1; var s = '</script>';").unwrap();
        let csv = "t,x,y,spin,swing,tilt,q_w,q_x,q_y,q_z\n0,0,0,0.5,0.25,0,1,0,0,0\n0.1,0.1,0,1.5,0.5,0,1,0,0,0\n";
        let (table, _) = parse_table(csv, Path::new("old.csv")).unwrap();
        let opts = ViewOptions { title: "a <b>".into(), bundle: Some(bundle), ..ViewOptions::default() };
        let (html, summary) = render_page(&table, &opts, Path::new("old.csv")).unwrap();
        assert!(summary.notes.iter().any(|n| n.contains("spin − swing")), "{:?}", summary.notes);
        assert!(summary.notes.iter().any(|n| n.contains("no pendulum columns")), "{:?}", summary.notes);
        // The embedded drive_angle column is spin − swing: 0.25 and 1.0 as float32, column 8 of 9
        // (t, x, y, q_w, q_x, q_y, q_z, drive_angle, tilt; column-major).
        let start = html.find("\"data\":\"").unwrap() + 8;
        let data = &html[start..start + html[start..].find('"').unwrap()];
        let expect: Vec<u8> =
            [0.0f32, 0.1, 0.0, 0.1, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.25, 1.0, 0.0, 0.0]
                .iter()
                .flat_map(|v| v.to_le_bytes())
                .collect();
        assert_eq!(data, base64(&expect));
        assert!(html.contains("<title>a &lt;b&gt;</title>") && html.contains("a \\u003cb\\u003e"));
        assert!(html.contains("'<\\/script>'") && html.matches("</script>").count() == 2);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// The pose convention (R_P = R_S·Ry(−drive_angle)·Rx(tilt), bob at l along −z)
    /// against the plant's own pendulum_x/y/z over paper-fig3: the fit gives
    /// docs/model.md's R and l with a misfit at rounding level. A wrong sign of
    /// drive_angle or tilt, or a wrong quaternion order, fails here.
    #[test]
    fn pose_convention_fits_the_plants_pendulum_output() {
        let mut sc = spherebot_plant::Scenario::builtin("paper-fig3").unwrap();
        sc.duration = 4.0;
        let mut rows = Vec::new();
        sc.run(|t, o| rows.push((t, *o)), |_| {}).unwrap();
        let tab = Table::from_rows(&rows);
        let c = |n| tab.col(n).unwrap();
        let da: Vec<f64> = match tab.col("drive_angle") {
            Some(d) => d.to_vec(),
            None => c("spin").iter().zip(c("swing")).map(|(s, a)| s - a).collect(),
        };
        let fit = |da: &[f64]| {
            let q = [c("q_w"), c("q_x"), c("q_y"), c("q_z")];
            fit_geometry(c("x"), c("y"), q, da, c("tilt"), [c("pendulum_x"), c("pendulum_y"), c("pendulum_z")])
        };
        let (r, l, rms) = fit(&da);
        assert!((r - sc.params.R).abs() < 1e-9, "R = {r}");
        assert!((l - sc.params.l).abs() < 1e-9, "l = {l}");
        assert!(rms < 1e-9, "misfit {rms}");
        // And the same pose with the drive angle negated does not fit.
        let wrong: Vec<f64> = da.iter().map(|d| -d).collect();
        let (_, _, rms_wrong) = fit(&wrong);
        assert!(rms_wrong > 1e-3, "a wrong pose fits too: {rms_wrong}");
    }
}
