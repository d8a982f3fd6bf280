//! Error types of the crate.

/// A definition file could not be read as an interface definition.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum IdlError {
    /// A path is not `pkg/msg/Name.msg`, `pkg/srv/Name.srv` or `pkg/action/Name.action`.
    #[error("interface file path {0:?} is not pkg/msg/Name.msg, pkg/srv/Name.srv or pkg/action/Name.action")]
    BadPath(String),
    /// A line could not be parsed.
    #[error("{type_name} line {line}: {reason}")]
    Syntax {
        /// The type being parsed.
        type_name: String,
        /// 1-based line (0: the whole file).
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A nested type is not defined.
    #[error("{type_name} uses {missing}, which is not defined")]
    Unresolved {
        /// The type that uses it.
        type_name: String,
        /// The missing type.
        missing: String,
    },
    /// A type name is not known.
    #[error("unknown interface type {0:?}")]
    UnknownType(String),
}

/// A CDR payload could not be decoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CdrError {
    /// Shorter than the 4-byte encapsulation header.
    #[error("CDR payload of {0} bytes is shorter than the 4-byte encapsulation header")]
    NoHeader(usize),
    /// Not `00 01` (CDR little endian).
    #[error("unsupported CDR encapsulation {0:02x} {1:02x} (only 00 01, CDR little endian, is read)")]
    Encapsulation(u8, u8),
    /// The data ends inside a field.
    #[error("CDR field {field}: needs {needed} bytes at offset {offset}, {available} left")]
    Truncated {
        /// Field being read.
        field: &'static str,
        /// Offset after the header.
        offset: usize,
        /// Bytes needed.
        needed: usize,
        /// Bytes left.
        available: usize,
    },
    /// A string length of 0 (CDR strings carry their NUL) or without its NUL.
    #[error("CDR string {field}: length {len} at offset {offset} is not a NUL-terminated string")]
    BadString {
        /// Field being read.
        field: &'static str,
        /// Offset after the header.
        offset: usize,
        /// Declared length.
        len: u32,
    },
    /// A string is not UTF-8.
    #[error("CDR string {field} is not UTF-8")]
    NotUtf8 {
        /// Field being read.
        field: &'static str,
    },
    /// A sequence claims more elements than the bytes left can hold.
    #[error("CDR sequence {field}: {count} elements cannot fit in the {available} bytes left")]
    SequenceTooLong {
        /// Field being read.
        field: &'static str,
        /// Declared count.
        count: u32,
        /// Bytes left.
        available: usize,
    },
    /// Bytes left after the message, beyond alignment padding.
    #[error("{0} bytes left after the end of the message")]
    Trailing(usize),
    /// A bounded field holds more than its bound.
    #[error("CDR field {field}: {len} elements exceed the bound {bound}")]
    Bound {
        /// Field being read.
        field: &'static str,
        /// Found.
        len: usize,
        /// The bound.
        bound: usize,
    },
}

/// An MCAP recording could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The MCAP writer failed (I/O included).
    #[error("MCAP: {0}")]
    Mcap(#[from] mcap::McapError),
    /// Opening the file failed.
    #[error("cannot create {path}: {source}")]
    Create {
        /// The path.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// A schema could not be built.
    #[error(transparent)]
    Idl(#[from] IdlError),
    /// A time is negative or not finite.
    #[error("recording time {0} s is not a finite time >= 0")]
    BadTime(f64),
    /// A sample or name could not be mapped to messages.
    #[error(transparent)]
    Mapping(#[from] MappingError),
}

/// A plant sample cannot be mapped to messages.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MappingError {
    /// A value is NaN or infinite.
    #[error("plant output {field} = {value} is not finite")]
    NotFinite {
        /// The public name.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// The quaternion is far from unit norm.
    #[error("shell quaternion norm {0} is not 1 (tolerance 1e-6)")]
    NotUnit(f64),
    /// A robot name is not a valid ROS name token.
    #[error("robot name {0:?} is not a ROS name (letters, digits, '_', not starting with a digit)")]
    BadName(String),
    /// Time is negative or beyond the range of builtin_interfaces/Time.
    #[error("time {0} s is outside builtin_interfaces/Time (0 ..= 2^31 s)")]
    BadTime(f64),
}

/// An effort command (`std_msgs/Float64MultiArray` on `effort_controller/commands`) is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CommandError {
    /// The payload is not a Float64MultiArray in CDR.
    #[error("effort command: {0}")]
    Cdr(#[from] CdrError),
    /// Not exactly `[tau_drive, tau_steer]`.
    #[error("effort command has {0} values, expected 2 ([tau_drive, tau_steer])")]
    Length(usize),
    /// A torque is NaN or infinite.
    #[error("effort command {field} = {value} is not finite")]
    NotFinite {
        /// `tau_drive` or `tau_steer`.
        field: &'static str,
        /// The value.
        value: f64,
    },
}
