//! The master's error type and the FMI status codes.

use std::fmt;
use std::path::PathBuf;

/// An FMI 2.0 status code (`fmi2Status`), as an FMU returned it or passed it to the logger.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Status {
    /// `fmi2OK`.
    Ok,
    /// `fmi2Warning`.
    Warning,
    /// `fmi2Discard`.
    Discard,
    /// `fmi2Error`.
    Error,
    /// `fmi2Fatal`.
    Fatal,
    /// `fmi2Pending`.
    Pending,
    /// A value outside the enumeration (a broken FMU).
    Invalid(u32),
}

impl Status {
    /// The status of a raw `fmi2Status` value.
    pub fn from_raw(s: fmi_sys::fmi2::fmi2Status) -> Status {
        match s {
            0 => Status::Ok,
            1 => Status::Warning,
            2 => Status::Discard,
            3 => Status::Error,
            4 => Status::Fatal,
            5 => Status::Pending,
            other => Status::Invalid(other),
        }
    }

    /// The raw `fmi2Status` value.
    pub fn to_raw(self) -> fmi_sys::fmi2::fmi2Status {
        match self {
            Status::Ok => 0,
            Status::Warning => 1,
            Status::Discard => 2,
            Status::Error => 3,
            Status::Fatal => 4,
            Status::Pending => 5,
            Status::Invalid(s) => s,
        }
    }

    /// Whether the call succeeded (`fmi2OK` or `fmi2Warning`).
    pub fn is_success(self) -> bool {
        matches!(self, Status::Ok | Status::Warning)
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Status::Ok => f.write_str("fmi2OK"),
            Status::Warning => f.write_str("fmi2Warning"),
            Status::Discard => f.write_str("fmi2Discard"),
            Status::Error => f.write_str("fmi2Error"),
            Status::Fatal => f.write_str("fmi2Fatal"),
            Status::Pending => f.write_str("fmi2Pending"),
            Status::Invalid(s) => write!(f, "invalid status {s}"),
        }
    }
}

/// The status named for the FMI version of `function` (`fmi3Error` for an `fmi3*` function).
fn status_name(function: &str, status: Status) -> String {
    let s = status.to_string();
    if function.starts_with("fmi3") {
        s.replacen("fmi2", "fmi3", 1)
    } else {
        s
    }
}

/// One message an FMU passed to the logger callback.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Message {
    /// The status the FMU gave the message.
    pub status: Status,
    /// The log category (empty if the FMU passed none).
    pub category: String,
    /// The formatted text.
    pub text: String,
}

impl fmt::Display for Message {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "[{}] {}", self.status, self.text)
    }
}

/// The messages an error carries, shown after the error text.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Messages(pub Vec<Message>);

impl fmt::Display for Messages {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, m) in self.0.iter().enumerate() {
            f.write_str(if k == 0 { ": " } else { "; " })?;
            f.write_str(&m.text)?;
        }
        Ok(())
    }
}

/// A malformed or unsupported model description.
#[derive(Debug, thiserror::Error)]
pub enum DescriptionError {
    /// Not well-formed XML.
    #[error("not well-formed XML")]
    Xml(#[from] roxmltree::Error),
    /// The root element is not `fmiModelDescription`.
    #[error("the root element is `{0}`, not `fmiModelDescription`")]
    Root(String),
    /// A required attribute is missing.
    #[error("<{element}> has no `{attribute}` attribute")]
    MissingAttribute {
        /// The element.
        element: String,
        /// The attribute.
        attribute: &'static str,
    },
    /// An attribute has a value outside its type or enumeration.
    #[error("<{element}> attribute `{attribute}` = \"{value}\" is invalid")]
    BadAttribute {
        /// The element.
        element: String,
        /// The attribute.
        attribute: &'static str,
        /// The value found.
        value: String,
    },
    /// A `ScalarVariable` without a type element.
    #[error("variable `{0}` has no Real, Integer, Boolean, String or Enumeration element")]
    NoType(String),
    /// Two variables with one name.
    #[error("variable name `{0}` is declared twice")]
    DuplicateName(String),
    /// An FMI version this master does not read.
    #[error("fmiVersion \"{0}\" is not supported (this master reads FMI 2.0 and 3.0)")]
    UnsupportedVersion(String),
    /// An attribute refers to a variable that does not exist.
    #[error("<{element}> attribute `{attribute}` = {value} refers to no variable")]
    BadReference {
        /// The element (or variable name).
        element: String,
        /// The attribute.
        attribute: &'static str,
        /// The value found.
        value: u32,
    },
    /// A state derivative in the model structure whose variable has no `derivative` attribute.
    #[error("<{element}> lists `{variable}`, which is not the derivative of any state")]
    NotADerivative {
        /// The model-structure element.
        element: String,
        /// The variable.
        variable: String,
    },
    /// Neither `CoSimulation` nor `ModelExchange` is declared.
    #[error("neither <CoSimulation> nor <ModelExchange> is declared")]
    NoInterface,
}

/// Everything that can go wrong in the master.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file or directory could not be read.
    #[error("cannot read {}", path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The archive is not a readable zip file.
    #[error("cannot unpack {}", path.display())]
    Zip {
        /// The archive.
        path: PathBuf,
        /// The cause.
        #[source]
        source: zip::result::ZipError,
    },
    /// The model description is malformed or unsupported.
    #[error("invalid model description {}", path.display())]
    Description {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: DescriptionError,
    },
    /// The FMU has no binary for this platform.
    #[error("the FMU has no binary {} for this platform", path.display())]
    NoBinary {
        /// The path looked for.
        path: PathBuf,
    },
    /// The shared library could not be loaded.
    #[error("cannot load {}", path.display())]
    Load {
        /// The library.
        path: PathBuf,
        /// The cause.
        #[source]
        source: libloading::Error,
    },
    /// The shared library lacks a function its interface requires.
    #[error("{} does not export `{function}`", path.display())]
    MissingFunction {
        /// The library.
        path: PathBuf,
        /// The function.
        function: &'static str,
        /// The cause.
        #[source]
        source: libloading::Error,
    },
    /// An FMI 2.0 call on an FMI 3.0 FMU or the other way round.
    #[error("the FMU is FMI {actual}, not FMI {expected}")]
    WrongVersion {
        /// The version the call needs.
        expected: &'static str,
        /// The FMU's version.
        actual: &'static str,
    },
    /// The model description declares no interface of this kind.
    #[error("the FMU has no {0} interface")]
    NoInterface(&'static str),
    /// `fmi2Instantiate` (or an `fmi3Instantiate*`) returned NULL.
    #[error("{function} of `{instance}` failed{messages}")]
    Instantiate {
        /// The function (`fmi2Instantiate`, `fmi3InstantiateCoSimulation`, ...).
        function: &'static str,
        /// The instance name.
        instance: String,
        /// What the FMU logged during the call.
        messages: Messages,
    },
    /// An FMI function returned a status other than OK or Warning.
    #[error("{function} of `{instance}` returned {}{messages}", status_name(function, *status))]
    Call {
        /// The FMI function.
        function: &'static str,
        /// The instance name.
        instance: String,
        /// The status it returned.
        status: Status,
        /// What the FMU logged during the call.
        messages: Messages,
    },
    /// No variable of this name in the model description.
    #[error("the FMU has no variable `{0}`")]
    UnknownVariable(String),
    /// A variable used as the wrong base type.
    #[error("variable `{name}` is {actual:?}, not {expected:?}")]
    WrongType {
        /// The variable.
        name: String,
        /// Its base type.
        actual: crate::BaseType,
        /// The base type the call needs.
        expected: crate::BaseType,
    },
    /// Value-reference and value slices of different lengths.
    #[error("{function}: {references} value references but {values} values")]
    LengthMismatch {
        /// The FMI function.
        function: &'static str,
        /// Number of value references.
        references: usize,
        /// Number of values.
        values: usize,
    },
    /// A string argument contains a NUL byte.
    #[error("{what} contains a NUL byte")]
    Nul {
        /// Which argument.
        what: &'static str,
        /// The cause.
        #[source]
        source: std::ffi::NulError,
    },
    /// The FMU returned a null or non-UTF-8 string.
    #[error("{function} returned an invalid string for value reference {vr}")]
    BadString {
        /// The FMI function.
        function: &'static str,
        /// The value reference.
        vr: u32,
    },
    /// An FMU state used with an instance it does not belong to.
    #[error("the FMU state belongs to another instance")]
    ForeignState,
    /// A slice whose length is not the number the model description declares.
    #[error("{function}: {len} values given, the FMU has {expected}")]
    WrongCount {
        /// The FMI function.
        function: &'static str,
        /// Values given.
        len: usize,
        /// Values the model description declares.
        expected: usize,
    },
    /// An FMU state that was moved or freed.
    #[error("the FMU state is empty")]
    EmptyState,
}

impl Error {
    /// The FMI status behind this error, if an FMI function returned one.
    pub fn status(&self) -> Option<Status> {
        match self {
            Error::Call { status, .. } => Some(*status),
            _ => None,
        }
    }

    /// The messages the FMU logged during the failing call (empty for other errors).
    pub fn messages(&self) -> &[Message] {
        match self {
            Error::Call { messages, .. } | Error::Instantiate { messages, .. } => &messages.0,
            _ => &[],
        }
    }
}

/// The master's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
