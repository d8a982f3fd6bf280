//! Project tasks.
//!
//! * `cargo xtask fmu`: build the release cdylib, strip it (binutils `strip`) and write
//!   `target/fmu/SphericalRobot.fmu` (FMI 2.0) and `target/fmu/SphericalRobot-fmi3.fmu`
//!   (FMI 3.0), both holding the same library (it exports both versions' functions).
//! * `cargo xtask model-description`: regenerate `modelDescription/modelDescription.xml` and
//!   `modelDescription/fmi3/modelDescription.xml`.
//! * `cargo xtask bindings`: regenerate the bus's C header `bus/include/spherebot_bus.h` and Python
//!   module `bus/python/spherebot_msgs.py` from `spherebot-proto` (which has no transport).
//! * `cargo xtask docs [--check]`: rewrite the generated blocks of the Markdown pages
//!   (`<!-- generated: NAME -->` … `<!-- end: NAME -->`, see `docs.rs`); `--check` only reports.

mod docs;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

use spherebot_fmu::vars::{documentation_html, model_description_xml, MODEL_IDENTIFIER};

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("xtask lives in the workspace").to_path_buf()
}

fn target_dir() -> PathBuf {
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(d) => {
            let d = PathBuf::from(d);
            if d.is_absolute() {
                d
            } else {
                workspace_root().join(d)
            }
        }
        None => workspace_root().join("target"),
    }
}

/// Where xtask builds the FMU library: apart from the workspace build.
fn xtask_target() -> PathBuf {
    target_dir().join("xtask")
}

fn build_cdylib() -> Result<PathBuf, String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        // In xtask's own target directory (the alias `cargo xtask` builds there
        // too), with the same selection as that `cargo run -p xtask`: these
        // features resolve otherwise than the workspace build's, and sharing
        // `target/release` would overwrite the workspace's unhashed cdylib, so
        // that the next `cargo build`/`cargo test` compiled the FMU crate and
        // everything above it again.
        .args(["build", "--release", "-p", "spherebot-fmu", "-p", "xtask", "--target-dir"])
        .arg(xtask_target())
        .current_dir(workspace_root())
        .status()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    if !status.success() {
        return Err(format!("cargo build --release -p spherebot-fmu -p xtask failed ({status})"));
    }
    let so = xtask_target().join("release").join("libspherebot_fmu.so");
    if !so.exists() {
        return Err(format!("{} was not built", so.display()));
    }
    Ok(so)
}

/// A stripped copy of the built library next to `out`: the release profile keeps line
/// tables for backtraces (6.8 MB, 0.5 MB of it code), which made unzipping dominate
/// loading the FMU. `strip` (binutils) keeps the dynamic symbol table the master needs.
/// No fallback: without `strip` packaging fails rather than ship the debug info.
fn stripped(so: &Path, out: &Path) -> Result<Vec<u8>, String> {
    let tmp = out.with_extension(format!("so.stripped{}", std::process::id()));
    let status = Command::new("strip")
        .arg("--strip-all")
        .arg("-o")
        .arg(&tmp)
        .arg(so)
        .status()
        .map_err(|e| format!("cannot run strip (install binutils): {e}"))?;
    if !status.success() {
        return Err(format!("strip --strip-all {} failed ({status})", so.display()));
    }
    let bytes = std::fs::read(&tmp).map_err(|e| format!("cannot read {}: {e}", tmp.display()));
    let _ = std::fs::remove_file(&tmp);
    bytes
}

/// The FMI version of an archive: its model description, binary folder and documentation.
#[derive(Clone, Copy)]
enum Fmi {
    V2,
    V3,
}

impl Fmi {
    fn model_description(self) -> String {
        match self {
            Fmi::V2 => model_description_xml(),
            Fmi::V3 => spherebot_fmu::fmi3::model_description_xml(),
        }
    }
    fn platform(self) -> &'static str {
        match self {
            Fmi::V2 => "linux64",
            Fmi::V3 => "x86_64-linux",
        }
    }
    fn documentation(self) -> String {
        match self {
            Fmi::V2 => documentation_html(),
            Fmi::V3 => spherebot_fmu::fmi3::documentation_html(),
        }
    }
}

fn write_fmu(so: &Path, out: &Path, fmi: Fmi) -> Result<(), String> {
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    let so_bytes = stripped(so, out)?;
    // Write to a temporary name and rename, so a reader never sees half a zip.
    let tmp = out.with_extension(format!("fmu.tmp{}", std::process::id()));
    let file = std::fs::File::create(&tmp).map_err(|e| format!("cannot create {}: {e}", tmp.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    // The binary is stored, not deflated: masters unzip the archive on every
    // load, and inflating the binary was most of that cost (the archive stays
    // well under 1.5 MB either way). Text entries are deflated.
    use zip::CompressionMethod::{Deflated, Stored};
    let entries: [(String, &[u8], u32, zip::CompressionMethod); 3] = [
        ("modelDescription.xml".into(), fmi.model_description().into_bytes().leak(), 0o644, Deflated),
        (format!("binaries/{}/{MODEL_IDENTIFIER}.so", fmi.platform()), &so_bytes, 0o755, Stored),
        ("documentation/index.html".into(), fmi.documentation().into_bytes().leak(), 0o644, Deflated),
    ];
    for (name, bytes, mode, method) in entries {
        let opts = zip::write::SimpleFileOptions::default().compression_method(method).unix_permissions(mode);
        zip.start_file(name.as_str(), opts).map_err(|e| format!("zip {name}: {e}"))?;
        zip.write_all(bytes).map_err(|e| format!("zip {name}: {e}"))?;
    }
    zip.finish().map_err(|e| format!("cannot finish {}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, out).map_err(|e| format!("cannot rename {} to {}: {e}", tmp.display(), out.display()))?;
    Ok(())
}

fn run(args: &[String]) -> Result<(), String> {
    match args.first().map(String::as_str) {
        Some("fmu") => {
            let so = build_cdylib()?;
            let out = target_dir().join("fmu").join(format!("{MODEL_IDENTIFIER}.fmu"));
            write_fmu(&so, &out, Fmi::V2)?;
            eprintln!("wrote {}", out.display());
            let out = target_dir().join("fmu").join(format!("{MODEL_IDENTIFIER}-fmi3.fmu"));
            write_fmu(&so, &out, Fmi::V3)?;
            eprintln!("wrote {}", out.display());
            Ok(())
        }
        Some("model-description") => {
            let out = workspace_root().join("modelDescription").join("modelDescription.xml");
            std::fs::create_dir_all(out.parent().expect("has a parent")).map_err(|e| e.to_string())?;
            std::fs::write(&out, model_description_xml())
                .map_err(|e| format!("cannot write {}: {e}", out.display()))?;
            eprintln!("wrote {}", out.display());
            let out = workspace_root().join("modelDescription").join("fmi3").join("modelDescription.xml");
            std::fs::create_dir_all(out.parent().expect("has a parent")).map_err(|e| e.to_string())?;
            std::fs::write(&out, spherebot_fmu::fmi3::model_description_xml())
                .map_err(|e| format!("cannot write {}: {e}", out.display()))?;
            eprintln!("wrote {}", out.display());
            Ok(())
        }
        Some("bindings") => {
            use spherebot_proto::bindings::{c_header, python_module, C_HEADER_PATH, PYTHON_MODULE_PATH};
            for (rel, text) in [(C_HEADER_PATH, c_header()), (PYTHON_MODULE_PATH, python_module())] {
                let path = workspace_root().join(rel);
                std::fs::write(&path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
                eprintln!("wrote {}", path.display());
            }
            Ok(())
        }
        Some("docs") => {
            let check = args.get(1).map(String::as_str) == Some("--check");
            let changed = docs::update(&workspace_root(), check)?;
            for page in &changed {
                eprintln!("{} {page}", if check { "out of date:" } else { "wrote" });
            }
            if check && !changed.is_empty() {
                return Err("generated blocks are out of date: run `cargo xtask docs`".into());
            }
            Ok(())
        }
        _ => Err("usage: cargo xtask fmu | model-description | bindings | docs [--check]".into()),
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
