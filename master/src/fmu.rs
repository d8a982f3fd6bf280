//! An FMU on disk: an `.fmu` archive (unpacked to a temporary directory that
//! lives as long as the FMU and its instances) or an unpacked directory.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};

use crate::description::{FmiVersion, ModelDescription};
use crate::error::{Error, Result};
use crate::ffi::{Interface, Library};
use crate::ffi3::{Interface3, Library3};
use crate::fmi2::{Instance, InstanceConfig};
use crate::fmi3::{Instance3, InstanceConfig3};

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

/// The FMI 3.0 platform tuple under `binaries/` (`x86_64-linux`, `aarch64-darwin`, ...) and the
/// library extension.
pub fn platform3() -> (String, &'static str) {
    // Rust's architecture names are the FMI 3 ones for x86_64, aarch64, x86.
    let arch = std::env::consts::ARCH;
    let (os, ext) = if cfg!(target_os = "windows") {
        ("windows", "dll")
    } else if cfg!(target_os = "macos") {
        ("darwin", "dylib")
    } else {
        ("linux", "so")
    };
    (format!("{arch}-{os}"), ext)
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
    me: OnceLock<Arc<Library>>,
    lib3: OnceLock<Arc<Library3>>,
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
        Ok(Fmu {
            dir,
            temp,
            description: Arc::new(description),
            cs: OnceLock::new(),
            me: OnceLock::new(),
            lib3: OnceLock::new(),
        })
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

    /// The FMI version of the model description.
    pub fn version(&self) -> FmiVersion {
        self.description.fmi_version
    }

    /// The path of the binary for `model_identifier` on this platform (FMI 2: `binaries/linux64`,
    /// FMI 3: `binaries/x86_64-linux`, and so on).
    pub fn binary(&self, model_identifier: &str) -> PathBuf {
        let (platform, ext) = match self.description.fmi_version {
            FmiVersion::V2 => {
                let (p, e) = platform();
                (p.to_string(), e)
            }
            FmiVersion::V3 => platform3(),
        };
        self.dir.join("binaries").join(platform).join(format!("{model_identifier}.{ext}"))
    }

    /// The FMI 2.0 library of `interface`, loaded once (one load if both interfaces name the
    /// same binary).
    fn library2(&self, interface: Interface) -> Result<Arc<Library>> {
        if self.description.fmi_version != FmiVersion::V2 {
            return Err(Error::WrongVersion { expected: "2.0", actual: "3.0" });
        }
        let (slot, other, decl, other_decl, what) = match interface {
            Interface::CoSimulation => {
                (&self.cs, &self.me, &self.description.co_simulation, &self.description.model_exchange, "Co-Simulation")
            }
            Interface::ModelExchange => (
                &self.me,
                &self.cs,
                &self.description.model_exchange,
                &self.description.co_simulation,
                "Model Exchange",
            ),
        };
        if let Some(l) = slot.get() {
            return Ok(l.clone());
        }
        let i = decl.as_ref().ok_or(Error::NoInterface(what))?;
        if let (Some(o), Some(l)) = (other_decl, other.get()) {
            if o.model_identifier == i.model_identifier {
                return Ok(slot.get_or_init(|| l.clone()).clone());
            }
        }
        let so = self.binary(&i.model_identifier);
        if !so.is_file() {
            return Err(Error::NoBinary { path: so });
        }
        let lib = Library::load(&so)?;
        Ok(slot.get_or_init(|| lib).clone())
    }

    /// The FMI 3.0 library, loaded once (the Co-Simulation binary, or Model Exchange's if only
    /// that is declared; this master expects both interfaces in one binary if both are declared).
    pub fn library3(&self) -> Result<Arc<Library3>> {
        if self.description.fmi_version != FmiVersion::V3 {
            return Err(Error::WrongVersion { expected: "3.0", actual: "2.0" });
        }
        if let Some(l) = self.lib3.get() {
            return Ok(l.clone());
        }
        let md = &self.description;
        let i = md.co_simulation.as_ref().or(md.model_exchange.as_ref()).ok_or(Error::NoInterface("FMI 3.0"))?;
        let so = self.binary(&i.model_identifier);
        if !so.is_file() {
            return Err(Error::NoBinary { path: so });
        }
        let lib = Library3::load(&so)?;
        Ok(self.lib3.get_or_init(|| lib).clone())
    }

    /// The `resourcePath` of FMI 3.0: the absolute path of `resources/`, with a trailing
    /// separator.
    pub fn resource_path(&self) -> String {
        let mut p = self.dir.join("resources").to_string_lossy().into_owned();
        p.push(std::path::MAIN_SEPARATOR);
        p
    }

    /// The FMI 3.0 instance configuration for `interface` (token, resources); change fields
    /// before [`Fmu::instantiate3`] to test how the FMU refuses bad ones.
    pub fn config3(&self, name: &str, interface: Interface3) -> InstanceConfig3 {
        InstanceConfig3 {
            name: name.into(),
            token: self.description.guid.clone(),
            resource_path: Some(self.resource_path()),
            interface,
            visible: false,
            logging_on: false,
        }
    }

    /// Instantiate an FMI 3.0 interface with `cfg`, the model description attached.
    pub fn instantiate3(&self, cfg: &InstanceConfig3) -> Result<Instance3> {
        let what = match cfg.interface {
            Interface3::CoSimulation => (&self.description.co_simulation, "Co-Simulation"),
            Interface3::ModelExchange => (&self.description.model_exchange, "Model Exchange"),
        };
        if what.0.is_none() {
            return Err(Error::NoInterface(what.1));
        }
        let lib = self.library3()?;
        let inst = Instance3::instantiate(&lib, cfg)?.with_description(self.description.clone());
        Ok(match &self.temp {
            Some(t) => inst.keep_alive(t.clone()),
            None => inst,
        })
    }

    /// The Model Exchange library (FMI 2.0), loaded once.
    pub fn model_exchange_library(&self) -> Result<Arc<Library>> {
        self.library2(Interface::ModelExchange)
    }

    /// The FMI 2.0 Model Exchange configuration (see [`Fmu::co_simulation_config`]).
    pub fn model_exchange_config(&self, name: &str) -> InstanceConfig {
        InstanceConfig { interface: Interface::ModelExchange, ..self.co_simulation_config(name) }
    }

    /// Instantiate the FMI 2.0 Model Exchange interface as `name`.
    pub fn instantiate_model_exchange(&self, name: &str) -> Result<Instance> {
        self.instantiate(&self.model_exchange_config(name))
    }

    /// The Co-Simulation library (FMI 2.0), loaded once.
    pub fn co_simulation_library(&self) -> Result<Arc<Library>> {
        self.library2(Interface::CoSimulation)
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

    /// Instantiate (FMI 2.0) with `cfg` (its interface's library), the model description
    /// attached.
    pub fn instantiate(&self, cfg: &InstanceConfig) -> Result<Instance> {
        let lib = self.library2(cfg.interface)?;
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
