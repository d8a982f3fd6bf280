//! rmw_zenoh's wire format (ROS 2 Jazzy and later, zenoh 1.x) as pure
//! functions: key expressions of topics and services, liveliness tokens of
//! the graph, QoS text, publisher GIDs and the 33-byte sample attachment.
//! The format is described in docs/ros2.md.

use crate::error::IdlError;
use crate::idl::{dds_type_name, Registry, TypeHash};

/// The admin space prefix of liveliness tokens.
pub const ADMIN_SPACE: &str = "@ros2_lv";

/// A ROS name with every `/` replaced by `%`; an empty name is `%`.
pub fn mangle(name: &str) -> String {
    if name.is_empty() {
        "%".to_string()
    } else {
        name.replace('/', "%")
    }
}

/// A fully qualified ROS name with its leading and trailing `/` removed.
pub fn strip_slashes(name: &str) -> &str {
    name.trim_matches('/')
}

/// The type name and hash of an interface, as they appear in key expressions.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TypeInfo {
    /// `pkg::msg::dds_::Name_`.
    pub dds_name: String,
    /// `RIHS01_…`.
    pub hash: TypeHash,
}

impl TypeInfo {
    /// From the registry, for `pkg/msg/Name` or `pkg/srv/Name`.
    pub fn of(reg: &Registry, type_name: &str) -> Result<Self, IdlError> {
        Ok(TypeInfo { dds_name: dds_type_name(type_name)?, hash: reg.type_hash(type_name)? })
    }
}

/// `<domain>/<name>/<type>/<hash>`: the key expression of a topic's samples
/// or of a service's queries. `name` is the fully qualified name (`/robot1/odom`).
pub fn data_key_expr(domain_id: u32, name: &str, ty: &TypeInfo) -> String {
    format!("{domain_id}/{}/{}/{}", strip_slashes(name), ty.dds_name, ty.hash)
}

/// QoS reliability (rmw values).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reliability {
    /// 1.
    Reliable = 1,
    /// 2.
    BestEffort = 2,
}

/// QoS durability (rmw values).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Durability {
    /// 1: late joiners get the last samples.
    TransientLocal = 1,
    /// 2.
    Volatile = 2,
}

/// QoS history (rmw values).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum History {
    /// 1, with a depth.
    KeepLast = 1,
    /// 2.
    KeepAll = 2,
}

/// The QoS fields that the liveliness token carries (deadline, lifespan
/// and liveliness are left at rmw_zenoh's defaults: infinite, AUTOMATIC).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Reliability.
    pub reliability: Reliability,
    /// Durability.
    pub durability: Durability,
    /// History.
    pub history: History,
    /// History depth.
    pub depth: u32,
}

impl Qos {
    /// rmw_zenoh's default: RELIABLE, VOLATILE, KEEP_LAST 42.
    pub const RMW_ZENOH_DEFAULT: Qos = Qos {
        reliability: Reliability::Reliable,
        durability: Durability::Volatile,
        history: History::KeepLast,
        depth: 42,
    };

    /// rclcpp's default for publishers and subscriptions: RELIABLE, VOLATILE, KEEP_LAST 10.
    pub const fn default_depth(depth: u32) -> Qos {
        Qos { depth, ..Self::RMW_ZENOH_DEFAULT }
    }

    /// `TRANSIENT_LOCAL` KEEP_LAST 1 (`robot_description`, `tf_static`).
    pub const LATCHED: Qos = Qos {
        reliability: Reliability::Reliable,
        durability: Durability::TransientLocal,
        history: History::KeepLast,
        depth: 1,
    };

    /// The QoS text of the liveliness token:
    /// `<rel>:<dur>:<hist>,<depth>:<dl_s>,<dl_ns>:<ls_s>,<ls_ns>:<lv>,<lease_s>,<lease_ns>`,
    /// every field empty where it equals rmw_zenoh's default.
    pub fn key_expr(&self) -> String {
        let d = Self::RMW_ZENOH_DEFAULT;
        let opt = |same: bool, v: u32| if same { String::new() } else { v.to_string() };
        format!(
            "{}:{}:{},{}:,:,:,,",
            opt(self.reliability == d.reliability, self.reliability as u32),
            opt(self.durability == d.durability, self.durability as u32),
            opt(self.history == d.history, self.history as u32),
            opt(self.depth == d.depth, self.depth),
        )
    }
}

/// The kind of a graph entity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EntityKind {
    /// `NN`.
    Node,
    /// `MP`.
    Publisher,
    /// `MS`.
    Subscription,
    /// `SS`.
    ServiceServer,
    /// `SC`.
    ServiceClient,
}

impl EntityKind {
    /// The two-letter code.
    pub fn code(self) -> &'static str {
        match self {
            EntityKind::Node => "NN",
            EntityKind::Publisher => "MP",
            EntityKind::Subscription => "MS",
            EntityKind::ServiceServer => "SS",
            EntityKind::ServiceClient => "SC",
        }
    }
}

/// The node part of every liveliness token.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeInfo {
    /// `ROS_DOMAIN_ID`.
    pub domain_id: u32,
    /// The Zenoh session id as text (`session.zid().to_string()`).
    pub session_id: String,
    /// The node's id within the session (decimal counter).
    pub node_id: u64,
    /// The security enclave ("" for none).
    pub enclave: String,
    /// The namespace, e.g. `/robot1` (`/` for the root).
    pub namespace: String,
    /// The node name.
    pub name: String,
}

impl NodeInfo {
    fn prefix(&self, entity_id: u64, kind: EntityKind) -> String {
        // rmw_zenoh mangles the namespace; the root namespace "/" becomes "%".
        let ns = if self.namespace == "/" { String::new() } else { self.namespace.clone() };
        format!(
            "{ADMIN_SPACE}/{}/{}/{}/{}/{}/{}/{}/{}",
            self.domain_id,
            self.session_id,
            self.node_id,
            entity_id,
            kind.code(),
            mangle(&self.enclave),
            mangle(&ns),
            mangle(&self.name)
        )
    }

    /// The node's own token: `@ros2_lv/<domain>/<zid>/<nid>/<nid>/NN/<enclave>/<ns>/<name>`.
    pub fn node_token(&self) -> String {
        self.prefix(self.node_id, EntityKind::Node)
    }

    /// A publisher's, subscription's or service's token:
    /// the node part, then `<topic>/<type>/<hash>/<qos>` (topic mangled).
    pub fn entity_token(&self, entity_id: u64, kind: EntityKind, name: &str, ty: &TypeInfo, qos: &Qos) -> String {
        format!("{}/{}/{}/{}/{}", self.prefix(entity_id, kind), mangle(name), ty.dds_name, ty.hash, qos.key_expr())
    }
}

/// The GID rmw_zenoh gives an entity: XXH3-128 of its liveliness token,
/// the low 64 bits then the high 64 bits, each little endian.
pub fn gid(liveliness_token: &str) -> [u8; 16] {
    let h = xxhash_rust::xxh3::xxh3_128(liveliness_token.as_bytes());
    let mut g = [0u8; 16];
    g[..8].copy_from_slice(&(h as u64).to_le_bytes());
    g[8..].copy_from_slice(&((h >> 64) as u64).to_le_bytes());
    g
}

/// Length of the attachment.
pub const ATTACHMENT_LEN: usize = 33;

/// The attachment every rmw_zenoh sample and query carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Attachment {
    /// Sequence number, from 1 per publisher.
    pub sequence_number: i64,
    /// Source timestamp, ns since the Unix epoch.
    pub source_timestamp: i64,
    /// The publisher's (or client's) GID.
    pub gid: [u8; 16],
}

/// An attachment could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AttachmentError {
    /// Not 33 bytes.
    #[error("rmw_zenoh attachment has {0} bytes, expected 33")]
    Length(usize),
    /// The GID length byte is not 16.
    #[error("rmw_zenoh attachment GID length {0}, expected 16")]
    GidLength(u8),
}

impl Attachment {
    /// The 33 bytes: i64 LE sequence number, i64 LE timestamp, the byte 16
    /// (LEB128 length of the GID), the 16 GID bytes (zenoh-ext's
    /// serialization of `(i64, i64, [u8; 16])`).
    pub fn to_bytes(&self) -> [u8; ATTACHMENT_LEN] {
        let mut b = [0u8; ATTACHMENT_LEN];
        b[..8].copy_from_slice(&self.sequence_number.to_le_bytes());
        b[8..16].copy_from_slice(&self.source_timestamp.to_le_bytes());
        b[16] = 16;
        b[17..].copy_from_slice(&self.gid);
        b
    }

    /// Read the 33 bytes.
    pub fn from_bytes(b: &[u8]) -> Result<Self, AttachmentError> {
        if b.len() != ATTACHMENT_LEN {
            return Err(AttachmentError::Length(b.len()));
        }
        if b[16] != 16 {
            return Err(AttachmentError::GidLength(b[16]));
        }
        let mut s = [0u8; 8];
        s.copy_from_slice(&b[..8]);
        let mut t = [0u8; 8];
        t.copy_from_slice(&b[8..16]);
        let mut gid = [0u8; 16];
        gid.copy_from_slice(&b[17..]);
        Ok(Attachment { sequence_number: i64::from_le_bytes(s), source_timestamp: i64::from_le_bytes(t), gid })
    }
}
