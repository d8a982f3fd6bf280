//! An FMU on disk: an `.fmu` archive (unpacked to a temporary directory that
//! lives as long as the FMU and its instances) or an unpacked directory.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};

use crate::description::ModelDescription;
use crate::error::{Error, Result};
use crate::ffi::{Interface, Library};
use crate::fmi2::{Instance, InstanceConfig};

/// A temporary directory, removed on drop.
#[derive(Debug)]
struct TempDir(PathBuf);

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The FMI 2.0 platform folder under `binaries/` and the library extension.
pub fn platform() -> (&'static str, &'static str) {
    if cfg!(target_os = "windows") {
        (if cfg!(target_pointer_width = "64") { "win64" } else { "win32" }, "dll")
    } else if cfg!(target_os = "macos") {
        (if cfg!(target_pointer_width = "64") { "darwin64" } else { "darwin32" }, "dylib")
    } else {
        (if cfg!(target_pointer_width = "64") { "linux64" } else { "linux32" }, "so")
    }
}

/// `file:///abs/path` for a directory, percent-encoding what a URI needs.
pub fn file_uri(p: &Path) -> String {
    let mut u = String::from("file://");
    for b in p.to_string_lossy().bytes() {
        if b.is_ascii_alphanumeric() || b"/-._~".contains(&b) {
            u.push(b as char);
        } else {
            u.push_str(&format!("%{b:02X}"));
        }
    }
    u
}

/// An opened FMU: its directory and model description; the library is loaded on first use.
#[derive(Debug)]
pub struct Fmu {
    dir: PathBuf,
    temp: Option<Arc<TempDir>>,
    description: Arc<ModelDescription>,
    cs: OnceLock<Arc<Library>>,
}

impl Fmu {
    /// Open an `.fmu` archive (unpacked into a fresh temporary directory) or an unpacked FMU
    /// directory, and read its model description.
    pub fn open(path: impl AsRef<Path>) -> Result<Fmu> {
        let path = path.as_ref();
        let meta = std::fs::metadata(path).map_err(|source| Error::Io { path: path.into(), source })?;
        let (dir, temp) = if meta.is_dir() {
            (path.to_path_buf(), None)
        } else {
            let f = std::fs::File::open(path).map_err(|source| Error::Io { path: path.into(), source })?;
            let mut zip = zip::ZipArchive::new(f).map_err(|source| Error::Zip { path: path.into(), source })?;
            static N: AtomicU64 = AtomicU64::new(0);
            let nanos =
                std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0);
            let dir = std::env::temp_dir().join(format!(
                "spherebot-fmu-{}-{nanos}-{}",
                std::process::id(),
                N.fetch_add(1, Ordering::Relaxed)
            ));
            let temp = TempDir(dir.clone());
            zip.extract(&dir).map_err(|source| Error::Zip { path: path.into(), source })?;
            (dir, Some(Arc::new(temp)))
        };
        let dir = std::path::absolute(&dir).map_err(|source| Error::Io { path: dir.clone(), source })?;
        let md_path = dir.join("modelDescription.xml");
        let xml = std::fs::read_to_string(&md_path).map_err(|source| Error::Io { path: md_path.clone(), source })?;
        let description =
            ModelDescription::parse(&xml).map_err(|source| Error::Description { path: md_path, source })?;
        Ok(Fmu { dir, temp, description: Arc::new(description), cs: OnceLock::new() })
    }

    /// The (unpacked) FMU directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The model description.
    pub fn description(&self) -> &ModelDescription {
        &self.description
    }

    /// The `file:` URI of the `resources` directory, as passed to `fmi2Instantiate`.
    pub fn resource_uri(&self) -> String {
        file_uri(&self.dir.join("resources"))
    }

    /// The path of the binary for `model_identifier` on this platform.
    pub fn binary(&self, model_identifier: &str) -> PathBuf {
        let (platform, ext) = platform();
        self.dir.join("binaries").join(platform).join(format!("{model_identifier}.{ext}"))
    }

    /// The Co-Simulation library, loaded once.
    pub fn co_simulation_library(&self) -> Result<Arc<Library>> {
        if let Some(l) = self.cs.get() {
            return Ok(l.clone());
        }
        let cs = self.description.co_simulation.as_ref().ok_or(Error::NoInterface("Co-Simulation"))?;
        let so = self.binary(&cs.model_identifier);
        if !so.is_file() {
            return Err(Error::NoBinary { path: so });
        }
        let lib = Library::load(&so)?;
        Ok(self.cs.get_or_init(|| lib).clone())
    }

    /// The instance configuration this FMU's Co-Simulation interface needs (GUID, resources);
    /// change fields before [`Fmu::instantiate`] to test how the FMU refuses bad ones.
    pub fn co_simulation_config(&self, name: &str) -> InstanceConfig {
        InstanceConfig {
            name: name.into(),
            guid: self.description.guid.clone(),
            resource_uri: Some(self.resource_uri()),
            interface: Interface::CoSimulation,
            visible: false,
            logging_on: false,
        }
    }

    /// Instantiate with `cfg` (its interface's library), the model description attached.
    pub fn instantiate(&self, cfg: &InstanceConfig) -> Result<Instance> {
        let lib = self.co_simulation_library()?;
        let inst = Instance::instantiate(&lib, cfg)?.with_description(self.description.clone());
        Ok(match &self.temp {
            Some(t) => inst.keep_alive(t.clone()),
            None => inst,
        })
    }

    /// Instantiate the Co-Simulation interface as `name`.
    pub fn instantiate_co_simulation(&self, name: &str) -> Result<Instance> {
        self.instantiate(&self.co_simulation_config(name))
    }
}
